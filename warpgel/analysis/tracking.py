"""Particle tracking for stacked data (.txyz), after Crocker and Grier (thesis appendix A.1).

Positions of consecutive frames are linked into trajectories. A particle may move at most
``max_displacement`` [m] between the frame where it was last seen and the current one, and
may be missing for up to ``memory`` frames (the thesis' "maximum stack skip"). Among all
sets of links allowed by these rules, the one of least total cost is chosen globally per
frame: a link costs its squared displacement, and a trajectory left without a successor or
a position left without a predecessor costs max_displacement^2 each. Since every allowed
link is cheaper than leaving both its ends unlinked, linking is preferred, and ambiguous
clusters of candidates ("subnetworks") are resolved by the minimum total squared
displacement, not greedily. The optimum is found by a sparse minimum-weight full bipartite
matching (scipy) on the candidate graph padded with "unlinked" nodes.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import min_weight_full_bipartite_matching
from scipy.spatial import cKDTree

from warpgel.box import Box
from warpgel.errors import InputError
from warpgel.structure import Structure


def _frames_from(data) -> tuple[list[np.ndarray], list[int]]:
    """Normalise the accepted inputs to (list of (N_t, 3) arrays, frame numbers)."""
    if isinstance(data, np.ndarray) and data.ndim == 2 and data.shape[1] == 4:
        stack = data[:, 0]
        if not np.all(np.isfinite(stack)) or np.any(stack != np.round(stack)):
            raise InputError("stacked data: the first column (stack number) must hold integers")
        stack = stack.astype(np.int64)
        nums = np.unique(stack)
        return [data[stack == k, 1:4] for k in nums], nums.tolist()
    if isinstance(data, np.ndarray) and data.ndim == 3 and data.shape[2] == 3:
        return [data[k] for k in range(data.shape[0])], list(range(data.shape[0]))
    frames = []
    for k, f in enumerate(data):
        a = f.positions if isinstance(f, Structure) else np.asarray(f, dtype=np.float64)
        a = a.reshape(-1, 3) if a.size == 0 else a
        if a.ndim != 2 or a.shape[1] != 3:
            raise InputError(f"frame {k}: positions must have shape (N, 3), got {a.shape}")
        frames.append(a)
    return frames, list(range(len(frames)))


class ParticleTracker:
    """Link particle positions frame to frame (Crocker-Grier style, global minimum per frame).

    Parameters
    ----------
    max_displacement: largest distance [m] a particle may travel between the frame where it
        was last seen and the frame it is linked in.
    memory: number of consecutive frames a particle may be missing and still be linked
        (0: links only between consecutive frames).
    box: optional warpgel.Box; displacements then use the minimum image on its periodic axes.

    ``compute(frames)`` accepts a list of (N_t, 3) arrays [m] (an empty array is a frame in
    which nothing was found), a list of Structures (their boxes are used when ``box`` is
    None), a (T, N, 3) array, or stacked .txyz data as an (M, 4) array (stack number, x, y, z)
    in which the stack number is the frame number (missing numbers are missing frames).

    Results:
    ``labels``: per frame, the trajectory id of each input position (input order).
    ``trajectories``: (M, 5) array of rows (particle_id, frame, x, y, z), sorted by id then
        frame.
    ``n_trajectories``: number of trajectories; ``frames``: frame numbers.
    """

    def __init__(self, max_displacement: float, memory: int = 0, box: Box | None = None):
        if not (np.isfinite(max_displacement) and max_displacement > 0):
            raise InputError(f"max_displacement must be positive, got {max_displacement}")
        if int(memory) < 0 or int(memory) != memory:
            raise InputError(f"memory must be a non-negative integer, got {memory}")
        self.max_displacement = float(max_displacement)
        self.memory = int(memory)
        self.box = box
        self._done = False

    def compute(self, frames) -> ParticleTracker:
        box = self.box
        if box is None and isinstance(frames, list | tuple) and frames and isinstance(frames[0], Structure):
            box = frames[0].box
        pos, nums = _frames_from(frames)
        if not pos:
            raise InputError("particle tracking needs at least one frame")
        for k, a in enumerate(pos):
            if not np.all(np.isfinite(a)):
                raise InputError(f"frame {nums[k]}: positions contain NaN or infinite values")
        if box is not None:
            pos = [box.wrap(a) for a in pos]
        D = self.max_displacement
        D2 = D * D
        labels = []
        # State of every trajectory: last position and last frame number where seen.
        last_pos = np.zeros((0, 3))
        last_frame = np.zeros(0, dtype=np.int64)
        n_traj = 0
        for a, t in zip(pos, nums, strict=True):
            alive = np.flatnonzero(t - last_frame - 1 <= self.memory)
            lab = np.full(a.shape[0], -1, dtype=np.int64)
            if alive.size and a.shape[0]:
                ti, pj, d2 = self._candidates(last_pos[alive], a, box)
                if ti.size:
                    link_t, link_p = self._assign(alive.size, a.shape[0], ti, pj, d2, D2)
                    lab[link_p] = alive[link_t]
            new = np.flatnonzero(lab < 0)
            lab[new] = n_traj + np.arange(new.size)
            n_traj += new.size
            last_pos = np.concatenate([last_pos, np.zeros((new.size, 3))])
            last_frame = np.concatenate([last_frame, np.full(new.size, t, dtype=np.int64)])
            last_pos[lab] = a
            last_frame[lab] = t
            labels.append(lab)
        self._labels = labels
        self._frames = nums
        self._n = n_traj
        rows = [
            np.column_stack([lab, np.full(lab.size, t), a])
            for lab, t, a in zip(labels, nums, pos, strict=True)
        ]
        tr = np.concatenate(rows) if rows else np.zeros((0, 5))
        self._traj = tr[np.lexsort((tr[:, 1], tr[:, 0]))]
        self._done = True
        return self

    def _candidates(self, old: np.ndarray, new: np.ndarray, box: Box | None):
        """Pairs (old i, new j, squared distance) within max_displacement (minimum image)."""
        D = self.max_displacement
        if box is None:
            t_old, t_new = cKDTree(old), cKDTree(new)
        else:
            # cKDTree's boxsize is periodic on every axis: give closed axes a span no
            # displacement can wrap around.
            lo = np.minimum(old.min(axis=0), new.min(axis=0))
            size = np.where(box.periodic, box.L, 0.0)
            span = np.maximum(old.max(axis=0), new.max(axis=0)) - lo + 4.0 * D + 1.0
            shift = np.where(box.periodic, 0.0, lo - 2.0 * D)
            size = np.where(box.periodic, size, span)
            o, n_ = old - shift, new - shift
            t_old, t_new = cKDTree(o, boxsize=size), cKDTree(n_, boxsize=size)
        sd = t_old.sparse_distance_matrix(t_new, D, output_type="coo_matrix")
        return sd.row.astype(np.int64), sd.col.astype(np.int64), sd.data.astype(np.float64) ** 2

    @staticmethod
    def _assign(m: int, n: int, ti, pj, d2, D2):
        """Least-cost links: rows = m trajectories + n 'new' slots, cols = n positions + m 'end' slots."""
        # Every full matching has m + n edges, so a constant offset (1) keeps the optimum and
        # keeps zero costs from vanishing in the sparse matrix. Costs are in units of D^2.
        c = d2 / D2 + 1.0
        rows = np.concatenate([ti, np.arange(m), m + np.arange(n), m + pj])
        cols = np.concatenate([pj, n + np.arange(m), np.arange(n), n + ti])
        w = np.concatenate([c, np.full(m, 2.0), np.full(n, 2.0), np.ones(ti.size)])
        g = coo_matrix((w, (rows, cols)), shape=(m + n, n + m)).tocsr()
        row_of, col_of = min_weight_full_bipartite_matching(g)
        linked = (row_of < m) & (col_of < n)
        return row_of[linked], col_of[linked]

    def _need(self):
        if not self._done:
            raise InputError("ParticleTracker: call compute(frames) first")

    @property
    def labels(self) -> list[np.ndarray]:
        self._need()
        return [lab.copy() for lab in self._labels]

    @property
    def trajectories(self) -> np.ndarray:
        self._need()
        return self._traj.copy()

    @property
    def n_trajectories(self) -> int:
        self._need()
        return self._n

    @property
    def frames(self) -> list[int]:
        self._need()
        return list(self._frames)

    def trajectory(self, particle_id: int) -> np.ndarray:
        """Rows (frame, x, y, z) of one trajectory."""
        self._need()
        return self._traj[self._traj[:, 0] == particle_id, 1:].copy()

    def report(self) -> dict:
        """JSON-able summary: frame count, trajectory count and lengths."""
        self._need()
        lengths = (
            np.bincount(self._traj[:, 0].astype(np.int64), minlength=self._n) if self._n else np.zeros(0)
        )
        return {
            "n_frames": len(self._frames),
            "n_trajectories": int(self._n),
            "mean_length": float(lengths.mean()) if lengths.size else 0.0,
            "max_displacement": self.max_displacement,
            "memory": self.memory,
        }
