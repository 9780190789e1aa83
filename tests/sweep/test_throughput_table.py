"""benchmarks/sweep_throughput.py compares the result tables of its settings (K runs per card,
CPU worker counts): runs that differ only in where, how fast and in how many pieces they ran
must compare equal, and any result must still be compared."""

from tests.engine.helpers import benchmark

ROW = {
    "run": 3, "status": "done", "vem.n": 0.5, "pipeline.seed": 1, "q_i": 1.0521, "z_i": 4.15,
    "beta": 0.753, "rebuilds": 1235, "steps_total": 457598,
    "wall_time_s": 25.9, "wall_time_growth_s": 24.1, "steps_per_s": 18990.0,
    "graph_captures": 10, "uncaptured_steps": 638, "worker": {"name": "gpu0-3"},
}  # fmt: skip


def test_timing_and_resume_pieces_do_not_count():
    bench = benchmark("sweep_throughput")
    # the same run on 8 workers, cut by --budget once and resumed (one more graph capture)
    other = dict(ROW, wall_time_s=69.4, wall_time_growth_s=66.0, steps_per_s=6933.0,
                 graph_captures=11, uncaptured_steps=702, worker={"name": "gpu0-0"})  # fmt: skip
    assert bench.comparable([ROW]) == bench.comparable([other])


def test_every_result_is_still_compared():
    bench = benchmark("sweep_throughput")
    kept = bench.comparable([ROW])[0]
    for col in ("q_i", "z_i", "beta", "rebuilds", "steps_total", "vem.n", "pipeline.seed"):
        assert col in kept
        changed = dict(ROW, **{col: ROW[col] + 1})
        assert bench.comparable([changed]) != bench.comparable([ROW]), col
