"""Sweeps on a LocalCluster of 2 CPU processes and on an external scheduler: the grid's
table, a failing run, Ctrl-C and --resume, collect to CSV and parquet."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from warpgel.cli import main
from warpgel.io import hdf5
from warpgel.sweep import Sweep, collect_rows, read_manifest, run_one, run_sweep, write_table

from .helpers import R, grid_sweep

ROOT = Path(__file__).resolve().parents[2]


def bonds_expected(path, eps):
    """Structure pairs closer than (1 + eps) 2 R (minimum image in the periodic box): the
    bond stage's rule, counted here by brute force from the relaxed positions."""
    s = hdf5.read_structure(path)
    d = s.positions[:, None, :] - s.positions[None, :, :]
    d -= s.box.L * np.round(d / s.box.L)
    r = np.linalg.norm(d, axis=-1)
    i, j = np.triu_indices(s.n, 1)
    return int(np.count_nonzero(r[i, j] < (1 + eps) * 2 * R))


def check_grid_table(out: Path, table: list[dict]):
    assert len(table) == 4
    assert [(t["relax.kn"], t["bond.eps"]) for t in table] == [
        (500.0, 0.0),
        (500.0, 0.2),
        (2000.0, 0.0),
        (2000.0, 0.2),
    ]
    for t in table:
        assert t["status"] == "done" and t["error"] is None
        relaxed = out / t["id"] / "00_relax.h5"
        assert t["n_bonds"] == bonds_expected(relaxed, t["bond.eps"]) > 0
        assert t["z_bonds"] == pytest.approx(2 * t["n_bonds"] / 40)  # z = 2 M / N
        assert hdf5.read(relaxed)["params"]["kn"] == t["relax.kn"]
    # a wider tolerance can only add pairs
    assert table[1]["n_bonds"] > table[0]["n_bonds"] and table[3]["n_bonds"] > table[2]["n_bonds"]


def test_grid_on_a_local_cluster_of_two_processes(tmp_path, packing, capsys):
    (tmp_path / "grid.toml").write_text(grid_sweep(packing))
    rc = main(
        ["sweep", str(tmp_path / "grid.toml"), "-o", str(tmp_path / "out"), "--workers", "2", "--no-progress"]
    )
    assert rc == 0 and "4 runs: 4 done, 0 failed" in capsys.readouterr().out
    out = tmp_path / "out"
    m = read_manifest(out)
    assert m["cluster"]["workers"] == ["cpu-0", "cpu-1"] and m["counts"] == {
        "done": 4,
        "failed": 0,
        "pending": 0,
    }
    assert {r["worker"]["name"] for r in m["runs"]} <= {"cpu-0", "cpu-1"}
    assert all(r["device"]["alias"] == "cpu" and r["wall_time_s"] > 0 for r in m["runs"])
    assert all((out / r["id"] / "run.json").exists() for r in m["runs"])
    check_grid_table(out, collect_rows(out))
    # the table files, read back as a user would
    assert main(["sweep", "collect", str(out), "-o", str(tmp_path / "t.csv")]) == 0
    with open(tmp_path / "t.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and [float(r["bond.eps"]) for r in rows] == [0.0, 0.2, 0.0, 0.2]
    import pyarrow.parquet as pq

    write_table(tmp_path / "t.parquet", collect_rows(out))
    t = pq.read_table(tmp_path / "t.parquet").to_pydict()
    assert t["relax.kn"] == [500.0, 500.0, 2000.0, 2000.0] and t["n_bonds"] == [
        int(r["n_bonds"]) for r in rows
    ]
    # a second run into the same folder needs --resume, which then has nothing to do
    assert main(["sweep", str(tmp_path / "grid.toml"), "-o", str(out), "--workers", "2"]) == 2
    assert "pass --resume" in capsys.readouterr().err


def probe_sweep(packing, plugin, log, hold="", fail="[false, false, false, false]"):
    return f"""
[sweep]
name = "probe"
combine = "zip"
imports = ["{plugin}"]
[pipeline]
device = "cpu"
[[stage]]
type = "sweep_probe"
input = "{packing}"
[stage.params]
log = "{log}"
[[axis]]
param = "sweep_probe.tag"
values = [0, 1, 2, 3]
[[axis]]
param = "sweep_probe.hold"
values = ["", "{hold}", "{hold}", "{hold}"]
[[axis]]
param = "sweep_probe.fail"
values = {fail}
"""


def test_a_failing_run_is_recorded_and_the_others_finish(tmp_path, packing, probe_stage, capsys):
    log = tmp_path / "calls.log"
    text = probe_sweep(packing, probe_stage, log, fail="[false, true, false, false]")
    (tmp_path / "probe.toml").write_text(text)
    rc = main(
        [
            "sweep",
            str(tmp_path / "probe.toml"),
            "-o",
            str(tmp_path / "out"),
            "--workers",
            "2",
            "--no-progress",
        ]
    )
    assert rc == 1
    out = capsys.readouterr().out
    assert "3 done, 1 failed" in out and "RuntimeError: deliberate failure of run 1" in out
    m = read_manifest(tmp_path / "out")
    assert [r["status"] for r in m["runs"]] == ["done", "failed", "done", "done"]
    bad = m["runs"][1]
    assert bad["error"] == "RuntimeError: deliberate failure of run 1" and bad["worker"]["name"] in (
        "cpu-0",
        "cpu-1",
    )
    assert "Traceback" in (tmp_path / "out" / bad["id"] / "error.log").read_text()
    table = collect_rows(tmp_path / "out")
    assert [t["tag"] for t in table] == [0, None, 2, 3] and table[1]["status"] == "failed"
    assert sorted(int(line.split()[0]) for line in log.read_text().splitlines()) == [0, 1, 2, 3]


def test_run_one_without_dask(tmp_path, packing):
    s = Sweep.from_toml(_write(tmp_path / "g.toml", grid_sweep(packing)))
    run = s.runs[0]
    spec = {
        "id": run.id,
        "index": 0,
        "params": run.params,
        "config": run.config,
        "base": str(tmp_path),
        "out_dir": str(tmp_path / "o" / run.id),
        "device": "cpu",
        "imports": [],
    }
    rec = run_one(spec)
    assert rec["status"] == "done" and rec["worker"]["name"] is None and rec["worker"]["pid"] == os.getpid()
    assert [o["file"] for o in rec["outputs"]] == ["00_relax.h5", "01_bond.h5", "02_analyze.json"]
    assert json.loads((tmp_path / "o" / run.id / "run.json").read_text())["status"] == "done"


def _write(path, text):
    path.write_text(text)
    return path


def _wait_for(pred, timeout, what):
    t0 = time.monotonic()
    while not pred():
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.1)


def _env():
    return {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}


def test_ctrl_c_keeps_finished_runs_and_resume_does_not_recompute_them(tmp_path, packing, probe_stage):
    log, hold = tmp_path / "calls.log", tmp_path / "hold"
    hold.write_text("runs 1-3 wait while this file exists")
    sweep_file = _write(tmp_path / "probe.toml", probe_sweep(packing, probe_stage, log, hold=hold))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "warpgel", "sweep", str(sweep_file), "-o", str(out), "--workers", "2"]
    proc = subprocess.Popen(
        cmd, env=_env(), start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    try:
        first = Sweep.from_toml(sweep_file).runs[0].id
        _wait_for(lambda: (out / first / "run.json").exists(), 90, "the first run")
        _wait_for(lambda: log.exists() and len(log.read_text().splitlines()) >= 2, 30, "a held run")
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the whole foreground process group
        # a worker inside a Warp kernel compile (cold cache, as on a clean CI clone) handles
        # the signal only when the compile returns: allow for that (seen once: > 60 s)
        _, err = proc.communicate(timeout=240)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err.decode()[-2000:]
    assert "warpgel: interrupted" in err.decode()
    _wait_for(lambda: not _group_alive(proc.pid), 90, "the worker processes to end")
    m = read_manifest(out)
    assert m["runs"][0]["status"] == "done" and all(r["status"] == "pending" for r in m["runs"][1:])
    done_file = out / first / "00_sweep_probe.h5"
    stamp = done_file.stat().st_mtime_ns
    assert hdf5.read(done_file)["results"]["tag"] == 0
    hold.unlink()
    m = run_sweep(Sweep.from_toml(sweep_file), out, workers=2, resume=True, progress=False)
    assert [r["status"] for r in m["runs"]] == ["done"] * 4
    assert done_file.stat().st_mtime_ns == stamp  # not rewritten
    starts = [int(line.split()[0]) for line in log.read_text().splitlines()]
    assert starts.count(0) == 1  # the finished run ran once
    assert sorted(set(starts)) == [0, 1, 2, 3]


def _group_alive(pgid):
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def test_the_same_sweep_file_on_an_external_scheduler(tmp_path, packing):
    """`dask scheduler` + `dask worker` processes on loopback; the sweep file unchanged."""
    sched_file = tmp_path / "scheduler.json"
    dask = [sys.executable, "-m", "dask"]
    procs = [
        subprocess.Popen(
            [
                *dask,
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--no-dashboard",
                "--scheduler-file",
                str(sched_file),
            ],
            env=_env(),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
    ]
    try:
        _wait_for(sched_file.exists, 60, "the scheduler file")
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        procs.append(
            subprocess.Popen(
                [
                    *dask,
                    "worker",
                    address,
                    "--nworkers",
                    "2",
                    "--nthreads",
                    "1",
                    "--no-dashboard",
                    "--name",
                    "ext",
                    "--local-directory",
                    str(tmp_path / "dask-worker"),
                ],
                env=_env(),
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
            )
        )
        (tmp_path / "grid.toml").write_text(grid_sweep(packing))
        out = tmp_path / "out"
        rc = main(
            ["sweep", str(tmp_path / "grid.toml"), "-o", str(out), "--scheduler", address, "--no-progress"]
        )
        assert rc == 0
        m = read_manifest(out)
        assert m["cluster"]["scheduler"] == address
        names = {r["worker"]["name"] for r in m["runs"]}
        assert names and all(n.startswith("ext") for n in names)
        check_grid_table(out, collect_rows(out))
    finally:
        for p in reversed(procs):
            os.killpg(p.pid, signal.SIGTERM)
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()


def test_scheduler_errors(tmp_path, packing, capsys):
    (tmp_path / "grid.toml").write_text(grid_sweep(packing))
    args = ["sweep", str(tmp_path / "grid.toml"), "-o", str(tmp_path / "o")]
    assert main([*args, "--scheduler", "tcp://127.0.0.1:9", "--workers", "2"]) == 2
    assert "--workers and --runs-per-gpu shape the local cluster" in capsys.readouterr().err
    assert main([*args, "--scheduler", "nowhere"]) == 2
    assert "give tcp://host:port or an existing scheduler file" in capsys.readouterr().err
    assert main(["sweep", "collect", str(tmp_path / "o"), "-o", "t.csv", "--workers", "2"]) == 2
    assert "--workers: only for running a sweep" in capsys.readouterr().err
    assert main(["sweep", "collect", str(tmp_path), "-o", "t.csv"]) == 2
    assert "no sweep manifest" in capsys.readouterr().err


def test_collect_prefixes_a_result_two_stages_share(tmp_path, packing):
    """Two relax stages both report `steps`: their columns are relax0.steps and relax1.steps;
    names only one stage has keep their own (n_bonds)."""
    from warpgel.sweep import driver

    text = f"""
[pipeline]
device = "cpu"
[[stage]]
type = "relax"
input = "{packing}"
[stage.params]
max_steps = 300
[[stage]]
type = "relax"
[stage.params]
max_steps = 200
[[stage]]
type = "bond"
[[axis]]
param = "relax1.max_steps"
values = [100, 200]
"""
    s = Sweep.from_toml(_write(tmp_path / "two.toml", text))
    out = tmp_path / "out"
    recs = []
    for run in s.runs:
        spec = {
            "id": run.id,
            "index": run.index,
            "params": run.params,
            "config": run.config,
            "base": str(tmp_path),
            "out_dir": str(out / run.id),
            "device": "cpu",
            "imports": [],
        }
        recs.append(run_one(spec))
    m = {
        "runs": [driver._entry(r, rec) for r, rec in zip(s.runs, recs, strict=True)],
        "axes": s.describe_axes(),
    }
    driver.write_manifest(out, m)
    table = collect_rows(out)
    assert [t["relax1.max_steps"] for t in table] == [100, 200]
    for t in table:
        assert "steps" not in t and 0 < t["relax1.steps"] <= t["relax1.max_steps"]
        assert t["relax0.steps"] <= 300 and t["n_bonds"] >= 0
    assert list(table[0]) == list(table[1])  # the same columns in every row
