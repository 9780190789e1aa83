"""Particle tracking of stacked frames (thesis appendix A.1, Crocker-Grier style linking)."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from warpgel import Box, Structure
from warpgel.analysis.tracking import ParticleTracker
from warpgel.errors import InputError


def walks(rng, m=12, frames=8, step=0.04, L=None):
    """Random walks from a jittered lattice (spacing 1): true positions (T, N, 3)."""
    g = np.stack(np.meshgrid(*[np.arange(m)] * 3, indexing="ij"), -1).reshape(-1, 3) + 0.5
    x = g + rng.uniform(-0.1, 0.1, g.shape)
    out = []
    for _ in range(frames):
        x = x + rng.normal(0.0, step, x.shape)
        out.append(np.mod(x, L) if L else x.copy())
    return np.array(out)


def shuffled(rng, true):
    perms = [rng.permutation(true.shape[1]) for _ in range(true.shape[0])]
    return [true[t][p] for t, p in enumerate(perms)], perms


def ids_of(tracker, perms, t):
    """Trajectory id of each true particle in frame t."""
    ids = np.empty_like(perms[t])
    ids[perms[t]] = tracker.labels[t]
    return ids


def assert_identities(tracker, perms, frames):
    """Every trajectory id maps to one true particle in every listed frame."""
    ids = ids_of(tracker, perms, frames[0])
    for t in frames:
        np.testing.assert_array_equal(tracker.labels[t], ids[perms[t]], err_msg=f"frame {t}")


def test_shuffled_walks_with_a_missing_frame_recovered(rng):
    L = 12.0
    true = walks(rng, L=L)
    frames, perms = shuffled(rng, true)
    frames[3] = np.zeros((0, 3))  # nothing detected in frame 3
    tr = ParticleTracker(0.4, memory=1, box=Box(L)).compute(frames)
    assert tr.n_trajectories == true.shape[1]
    assert_identities(tr, perms, [t for t in range(len(frames)) if t != 3])
    traj = tr.trajectories
    assert traj.shape == (true.shape[1] * (len(frames) - 1), 5)
    # Rows (id, frame, x, y, z) sorted by id, then frame, with the input coordinates.
    assert np.all(np.diff(traj[:, 0]) >= 0)
    one = tr.trajectory(int(traj[0, 0]))
    assert one[:, 0].tolist() == [0, 1, 2, 4, 5, 6, 7]
    p = int(np.flatnonzero(ids_of(tr, perms, 0) == traj[0, 0])[0])
    np.testing.assert_allclose(one[:, 1:], true[[0, 1, 2, 4, 5, 6, 7], p])


def test_without_memory_the_gap_starts_new_trajectories(rng):
    true = walks(rng, m=5, frames=4)
    frames, perms = shuffled(rng, true)
    frames[2] = np.zeros((0, 3))
    tr = ParticleTracker(0.4, memory=0).compute(frames)
    n = true.shape[1]
    assert tr.n_trajectories == 2 * n
    assert_identities(tr, perms, [0, 1])
    assert_identities(tr, perms, [3])
    assert set(tr.labels[3]).isdisjoint(tr.labels[0])


def test_global_minimum_beats_greedy_linking():
    # Greedy nearest-first would link B (x = 1.0) to 0.6 (distance 0.4) and strand A and 1.5.
    # The least total squared displacement links A -> 0.6 and B -> 1.5.
    frames = [np.array([[0.0, 0, 0], [1.0, 0, 0]]), np.array([[1.5, 0, 0], [0.6, 0, 0]])]
    tr = ParticleTracker(0.7).compute(frames)
    assert tr.labels[0].tolist() == [0, 1]
    assert tr.labels[1].tolist() == [1, 0]


def test_links_are_the_least_cost_choice(rng):
    # Brute force over every partial matching of 4 old and 4 new positions: the tracker's
    # links must reach the least cost (d^2 per link, D^2 per unlinked end).
    D = 0.5
    for _ in range(40):
        old, new = rng.random((4, 3)) * 0.8, rng.random((4, 3)) * 0.8
        tr = ParticleTracker(D).compute([old, new])
        lab = tr.labels[1]
        links = [(int(lab[j]), j) for j in range(4) if lab[j] < 4]
        assert len({i for i, _ in links}) == len(links)

        def cost(pairs, old=old, new=new):
            d2 = sum(np.sum((old[i] - new[j]) ** 2) for i, j in pairs)
            return d2 + (8 - 2 * len(pairs)) * D**2

        best = np.inf
        for k in range(5):
            for olds in itertools.combinations(range(4), k):
                for news in itertools.permutations(range(4), k):
                    pairs = list(zip(olds, news, strict=True))
                    if all(np.linalg.norm(old[i] - new[j]) <= D for i, j in pairs):
                        best = min(best, cost(pairs))
        assert cost(links) == pytest.approx(best, rel=1e-12, abs=1e-15)


def test_links_across_periodic_faces():
    frames = [np.array([[9.95, 5.0, 5.0], [3.0, 3.0, 3.0]]), np.array([[3.05, 3.0, 3.0], [0.05, 5.0, 5.0]])]
    tr = ParticleTracker(0.2, box=Box(10.0)).compute(frames)
    assert tr.labels[1].tolist() == [1, 0]
    # Without the periodic box the face-crossing particle is a new one.
    tr = ParticleTracker(0.2).compute(frames)
    assert tr.labels[1].tolist() == [1, 2]
    # A closed axis does not wrap.
    tr = ParticleTracker(0.2, box=Box(10.0, (False, True, True))).compute(frames)
    assert tr.labels[1].tolist() == [1, 2]


def test_stacked_txyz_rows_and_structures(rng):
    true = walks(rng, m=4, frames=5)
    rows = [np.column_stack([np.full(true.shape[1], s), true[t]]) for t, s in enumerate([0, 1, 2, 4, 5])]
    stacked = np.concatenate(rows)[rng.permutation(5 * true.shape[1])]
    tr = ParticleTracker(0.4, memory=1).compute(stacked)
    assert tr.frames == [0, 1, 2, 4, 5]
    assert tr.n_trajectories == true.shape[1]
    # Gap of two stack numbers (3 missing) with memory 0: everything restarts at stack 4.
    assert ParticleTracker(0.4, memory=0).compute(stacked).n_trajectories == 2 * true.shape[1]
    # A list of Structures and a (T, N, 3) array give the same links.
    box = Box(100.0)
    a = ParticleTracker(0.4).compute([Structure(f + 50.0, 0.1, box) for f in true])
    b = ParticleTracker(0.4).compute(true)
    assert all(np.array_equal(p, q) for p, q in zip(a.labels, b.labels, strict=True))
    assert a.report()["n_trajectories"] == true.shape[1]


def test_errors():
    with pytest.raises(InputError):
        ParticleTracker(0.0)
    with pytest.raises(InputError):
        ParticleTracker(1.0, memory=-1)
    with pytest.raises(InputError):
        ParticleTracker(1.0).compute([np.zeros((3, 2))])
    with pytest.raises(InputError):
        ParticleTracker(1.0).compute(np.array([[0.5, 0, 0, 0]]))
    with pytest.raises(InputError):
        _ = ParticleTracker(1.0).labels


@settings(max_examples=10, deadline=None, derandomize=True)
@given(
    shift=st.tuples(*[st.floats(-30.0, 30.0, allow_nan=False)] * 3),
    seed=st.integers(0, 2**32 - 1),
)
def test_property_periodic_shift_and_permutation(shift, seed):
    rng = np.random.default_rng(seed)
    L = 5.0
    true = walks(rng, m=5, frames=4, L=L)
    box = Box(L)
    a = ParticleTracker(0.4, box=box).compute(list(true))
    perms = [rng.permutation(true.shape[1]) for _ in range(true.shape[0])]
    b = ParticleTracker(0.4, box=box).compute(
        [f[p] + np.asarray(shift) for f, p in zip(true, perms, strict=True)]
    )
    # Same trajectories up to renaming: map b's ids onto a's through the first frame.
    rename = np.empty(true.shape[1], dtype=np.int64)
    rename[b.labels[0]] = a.labels[0][perms[0]]
    for t in range(true.shape[0]):
        np.testing.assert_array_equal(rename[b.labels[t]], a.labels[t][perms[t]])
