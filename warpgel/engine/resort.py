"""Spatial re-sort during a run: the device arrays reordered along a Morton curve, ids kept.

Particles that wander (long BD or VEM runs) lose the memory locality the generators gave
them (warpgel/ordering.py). `resort(sim)` stores the particles in the Morton order of cells
of edge 2 r_max of their current positions; their ids stay what they were: every public
accessor, bonds(), contacts(), structure() and checkpoints keep the id order
(ParticleState.public / device). It runs on the host between chunks, every
`sim.resort_every` neighbour rebuilds (0: never, the default) or on request.

What moves: every per-particle array (state, candidate rows and the rebuild reference, slot
rows and their fill, host copies), the label / rank maps; pair-table entries keep their ids,
their particles are renamed, and a pair whose two particles swap storage order has its
history negated (fs is the shear force on the particle stored first). Force terms and the
integrator move per-particle state through an optional `reorder(order, flipped)` hook
(BondBending, BrownianIntegrator).

Why it changes no result: the contact law is antisymmetric to the bit under swapping the
pair (kernels/contact_law.py evaluates differences, negations and symmetric sums only), each
particle still sums its contacts in slot order and its candidates in id order (the rows are
re-ordered by label after a rebuild: kernels/neighbors.sort_rows_by_label), the Brownian
noise is drawn per id and the relaxation reduction visits ids in a fixed order. A CPU run
with re-sorting is therefore bit-identical, in id order, to one without
(tests/engine/test_resort.py). Code that indexes device arrays directly maps ids through
`state.stored` / `state.public` / `state.rank_host` (warpgel/mechanics/engine_access.py
re-derives its group arrays after a re-sort; protocols/relax.py reads kn in id order).
"""

from __future__ import annotations

import numpy as np
import warp as wp

from ..ordering import morton_order
from .state import ParticleState

PER_PARTICLE = {  # component -> device arrays whose first axis is the particle
    "state": tuple(n for n in ParticleState.ARRAYS if n not in ("label", "rank")),  # labels: below
    "neighbors": ("x_ref",),  # the candidate rows (CSR): NeighborList.reorder
    "table": ("slot", "fill", "touched"),
}


def _permute(arr: wp.array, order: np.ndarray) -> None:
    if arr.shape[0] != len(order):  # f_ext while none is set (one zero)
        return
    arr.assign(np.ascontiguousarray(arr.numpy()[order]))


def reorder(sim, order: np.ndarray) -> None:
    """Store the particle now at order[k] at k (host work; module docstring)."""
    order = np.asarray(order, dtype=np.int64)
    st, t = sim.state, sim.table
    new = np.empty_like(order)
    new[order] = np.arange(len(order))  # old storage index -> new one
    for part, names in PER_PARTICLE.items():
        comp = getattr(sim, part)
        for name in names:
            _permute(getattr(comp, name), order)
    sim.neighbors.reorder(order)
    st.rho = np.ascontiguousarray(np.broadcast_to(st.rho, (sim.n,))[order])
    st.kind_host = st.kind_host[order]
    if getattr(st, "_stiff_host", None) is not None:
        st._stiff_host = st._stiff_host[order]
    label = (np.arange(sim.n) if st.perm is None else st.perm)[order]
    rank = np.empty_like(label)
    rank[label] = np.arange(sim.n)
    identity = bool(np.all(label == np.arange(sim.n)))
    st.perm, st.rank_host = (None, None) if identity else (label, rank)
    st.set_labels(None if identity else label)  # one zero each while stored in id order
    flipped = _rename_pairs(t, new)
    for dep in (*sim.force_terms, sim.integrator):
        hook = getattr(dep, "reorder", None)
        if callable(hook):
            hook(order, flipped, sim)
    sim._invalidate()


def _rename_pairs(table, new: np.ndarray) -> np.ndarray:
    """Pair entries renamed to the new storage indices, kept canonical (a < b); returns the
    mask of entries whose particles swapped (their shear force is negated)."""
    a, b = table.pair_a.numpy(), table.pair_b.numpy()
    live = a >= 0
    na, nb = a.copy(), b.copy()
    na[live], nb[live] = new[a[live]], new[b[live]]
    flipped = live & (na > nb)
    na[flipped], nb[flipped] = nb[flipped], na[flipped]
    table.pair_a.assign(na)
    table.pair_b.assign(nb)
    if np.any(flipped):
        fs = table.pair_fs.numpy()
        fs[flipped] = -fs[flipped]
        table.pair_fs.assign(fs)
    return flipped


def resort(sim) -> None:
    """Re-sort along the Morton curve of cells of edge 2 r_max of the current positions."""
    x = sim.state.x.numpy()
    cell = 2.0 * float(sim.state.radius.numpy().max())
    reorder(sim, morton_order(x, sim.box, cell))


def unsort(sim) -> None:
    """Store every particle at its id again (before a checkpoint is written or loaded)."""
    if sim.state.perm is not None:
        reorder(sim, sim.state.rank_host.copy())
