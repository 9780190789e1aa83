"""Observables of a live Simulation (SI): energies, unbalanced force, contacts, coordination,
bond gaps, stress, and the on-device relaxation reduction behind `Simulation.observe`.

Each reads the stored state (positions, contact rows of the last force evaluation) and
never changes it; each costs one or a few launches and one device->host copy.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import warp as wp

from ..errors import InputError
from ..structure import Structure
from .contacts import kind_mask


def resolve_eps(eps: float, tolerance, where: str) -> float:
    """The contact tolerance eps; the old keyword tolerance= still works, with a warning."""
    if tolerance is None:
        return float(eps)
    warnings.warn(f"{where}(tolerance=...) is deprecated: use eps=", DeprecationWarning, stacklevel=3)
    return float(tolerance)


def _zeros(sim, shape, dtype):
    return wp.zeros(shape, dtype=dtype, device=sim.device)


def _host(sim, a: wp.array) -> np.ndarray:
    """A per-particle device array on the host, in id order."""
    return sim.state.public(a.numpy())


def mirror(sim):
    """The mirror rows (partner, fs, bond) in id order with partner ids (warpgel/engine/
    contacts.py; after a spatial re-sort, rows and partners are renamed and fs is turned
    to the lower id)."""
    part, fs, bond = sim.table.mirror()
    st = sim.state
    if st.perm is None:
        return part, fs, bond
    lab = st.perm
    j = np.where(part >= 0, part, 0)
    i = np.arange(sim.n)[:, None]
    flip = (part >= 0) & ((lab[i] < lab[j]) != (i < j))
    fs = np.where(flip[..., None], -fs, fs)
    part = np.where(part >= 0, lab[j], -1).astype(np.int32)
    r = st.rank_host
    return part[r], fs[r], bond[r]


def kinetic_energy(sim) -> tuple[float, float]:
    """(translational, rotational) kinetic energy [J] of the half-step velocities."""
    from ..kernels import observe as ko

    ke_t, ke_r = _zeros(sim, sim.n, wp.float64), _zeros(sim, sim.n, wp.float64)
    wp.launch(ko.kinetic, sim.n, inputs=[sim.ctx.particles, ke_t, ke_r], device=sim.device)
    return float(np.sum(_host(sim, ke_t))), float(np.sum(_host(sim, ke_r)))


def contact_state(sim):
    """Per particle: half its contacts' strain energy [J], sum |F_contact| [N], number of
    force-carrying contacts."""
    from ..kernels import observe as ko

    ctx = sim.ctx
    strain, fsum = _zeros(sim, sim.n, wp.float64), _zeros(sim, sim.n, wp.float64)
    nc = _zeros(sim, sim.n, wp.int32)
    wp.launch(
        ko.contact_observables,
        sim.n,
        inputs=[ctx.particles, ctx.contacts, ctx.L, ctx.periodic, strain, fsum, nc],
        device=sim.device,
    )
    return _host(sim, strain), _host(sim, fsum), _host(sim, nc)


def strain_energy(sim) -> float:
    """Elastic energy stored in contacts and bonds [J]: sum Fn^2/(2 kn_pair) + |Fs|^2/(2 ks_pair)."""
    return float(np.sum(contact_state(sim)[0]))


def unbalanced_force_ratio(sim) -> float:
    """Mean |net force| over free particles / mean |contact force| over contacts.

    The net force is that of the last step (contacts + terms + external). Returns inf if no
    contact carries force.
    """
    _, fsum, nc = contact_state(sim)
    free = _host(sim, sim.state.motion) == 0
    fnet = np.linalg.norm(sim.forces + sim.state.public(sim.state.external_forces()), axis=1)[free]
    total_c = nc.sum()
    if total_c == 0:
        return math.inf
    mean_c = fsum.sum() / total_c
    return float(fnet.mean() / mean_c) if mean_c > 0 else math.inf


def _slots(part: np.ndarray, mask: np.ndarray):
    """(i, s, j) of the mirror-row slots selected by `mask` (N, slots) with partner j > i."""
    i, s = np.nonzero(mask & (part >= 0))
    j = part[i, s]
    keep = i < j
    return i[keep], s[keep], j[keep]


def contacts(sim) -> dict:
    """Contact list (each contact once, i < j): i, j, normal_force [N] (+ compression),
    shear_force (M, 3) [N, on i], overlap [m] (negative = gap), bonded (bool).

    The list holds the contacts active at the last force evaluation (with their stored
    shear force); overlap and normal force are evaluated at the current positions.
    """
    from ..kernels import observe as ko

    ctx = sim.ctx
    shape = (sim.n, sim.n_slots)
    fn, ov = _zeros(sim, shape, wp.float64), _zeros(sim, shape, wp.float64)
    wp.launch(
        ko.export_contacts,
        sim.n,
        inputs=[ctx.particles, ctx.contacts, ctx.L, ctx.periodic, fn, ov],
        device=sim.device,
    )
    part, fs, bond = mirror(sim)
    i, s, j = _slots(part, np.ones(shape, dtype=bool))
    return {
        "i": i.astype(np.int64),
        "j": j.astype(np.int64),
        "normal_force": _host(sim, fn)[i, s],
        "shear_force": fs[i, s],
        "overlap": _host(sim, ov)[i, s],
        "bonded": bond[i, s] != 0,
    }


def bond_gaps(sim) -> np.ndarray:
    """Surface gaps [m] of all bonds (each once; negative = interpenetration)."""
    from ..kernels import observe as ko

    ctx = sim.ctx
    g = _zeros(sim, (sim.n, sim.n_slots), wp.float64)
    wp.launch(
        ko.pair_gaps, sim.n, inputs=[ctx.particles, ctx.contacts, ctx.L, ctx.periodic, g], device=sim.device
    )
    part, _, bond = mirror(sim)
    i, s, _ = _slots(part, bond != 0)
    return _host(sim, g)[i, s]


METHODS = ("auto", "device", "host")


def coordination_numbers(sim, eps: float = 0.01, kinds=(0,), method: str = "auto") -> np.ndarray:
    """Coordination numbers of the particles of the given kinds (None: all), in index order:
    neighbours of those kinds with centre distance < (1 + eps)(r_i + r_j) (thesis
    d_eps = (1 + eps) 2 r_S).

    Two paths, the same count: "device" counts among the candidate rows (one launch, no
    transfer but the result); it needs the rows to hold every pair within the tolerance:
    they do at any time for 2 eps r_max <= reach (e.g. any DLVO cutoff >= 1.5 d0), and right
    after a rebuild for 2 eps r_max <= reach + skin, so in that case the device path
    rebuilds first (a rebuild changes no result: rows are id-sorted). "host" finds the
    pairs with warpgel.analysis (find_pairs on a hash grid) and applies the same criterion.
    "auto" (default) takes the device path when it can, else the host path. (Void
    expansion counts z every growth cycle: on the GPU the host path took ~8 ms per cycle at
    N = 12 000, a rebuild 0.7 ms.)
    """
    if method not in METHODS:
        raise InputError(f"coordination method must be one of {', '.join(METHODS)}, got {method!r}")
    eps = float(eps)
    if not (eps >= 0 and math.isfinite(eps)):
        raise InputError(f"contact tolerance eps must be finite and >= 0, got {eps}")
    need = 2.0 * eps * float(np.max(sim.radii))  # the largest gap within the tolerance [m]
    covered = need <= sim.reach  # every such pair is a candidate at any time
    fresh = need <= sim.reach + sim.skin  # ... right after a rebuild
    if method == "device" and not fresh:
        raise InputError(
            f"the device coordination count needs reach + skin >= 2 eps r_max = {need:.4g} m "
            f"(reach + skin is {sim.reach + sim.skin:.4g} m)"
        )
    sel = np.ones(sim.n, dtype=bool) if kinds is None else np.isin(sim.kinds, np.asarray(kinds))
    if method == "host" or (method == "auto" and not fresh):
        return _host_coordination(sim, eps, sel)
    if not covered:
        sim.request_rebuild()  # rows of every pair with gap < reach + skin (done on the host)
    return _device_coordination(sim, eps, kind_mask(kinds))[sel]


def _device_coordination(sim, eps: float, mask: int) -> np.ndarray:
    from ..kernels import observe as ko

    sim.update_neighbors()  # candidates pending (e.g. before the first step)
    ctx = sim.ctx
    out = _zeros(sim, sim.n, wp.int32)
    wp.launch(
        ko.contact_counts,
        sim.n,
        inputs=[ctx.particles, ctx.candidates, ctx.contacts, ctx.L, ctx.periodic, 1.0 + eps, int(mask), out],
        device=sim.device,
    )
    return _host(sim, out)


def _host_coordination(sim, eps: float, sel: np.ndarray) -> np.ndarray:
    from ..analysis.neighbors import find_pairs

    xs, rs = sim.positions[sel], sim.radii[sel]
    z = np.zeros(xs.shape[0])
    if xs.shape[0] < 2:
        return z
    pairs = find_pairs(Structure(xs, rs, sim.box), tolerance=eps, device=sim.device)
    # the engine's criterion (strict), on the minimum-image vectors of the search
    ok = np.linalg.norm(pairs.vectors, axis=1) < (1 + eps) * (rs[pairs.i] + rs[pairs.j])
    z += np.bincount(pairs.i[ok], minlength=xs.shape[0]) + np.bincount(pairs.j[ok], minlength=xs.shape[0])
    return z


def unbonded_in_shell(sim, r_lo: float, r_hi: float) -> int | None:
    """Number of unbonded pairs with centre distance r_lo < r <= r_hi [m], counted on the
    device among the candidate rows (one launch, the per-particle counts copied back); None
    when the rows need not hold every such pair (r_hi > 2 r_min + reach): the caller then
    searches on the host."""
    from ..kernels import observe as ko

    r_lo, r_hi = float(r_lo), float(r_hi)
    if not (0 <= r_lo <= r_hi and math.isfinite(r_hi)):
        raise InputError(f"shell radii must satisfy 0 <= r_lo <= r_hi < inf, got {r_lo}, {r_hi}")
    if sim.n < 2 or r_hi > 2.0 * float(np.min(sim.radii)) + sim.reach:
        return None
    sim.update_neighbors()  # candidates pending (e.g. before the first step)
    ctx = sim.ctx
    out = _zeros(sim, sim.n, wp.int32)
    args = [ctx.particles, ctx.candidates, ctx.contacts, ctx.L, ctx.periodic, r_lo, r_hi, out]
    wp.launch(ko.unbonded_in_shell, sim.n, inputs=args, device=sim.device)
    return int(_host(sim, out).sum())


def coordination(sim, eps: float = 0.01, kinds=(0,)) -> float:
    """Mean coordination number of the particles of the given kinds (0 if there are none)."""
    z = coordination_numbers(sim, eps, kinds)
    return float(z.mean()) if z.size else 0.0


def particle_stress(sim) -> np.ndarray:
    """Per-particle stress tensors (N, 3, 3) [Pa], tension positive: (1/V_i) sum x_c (x) F_c."""
    from ..kernels import stress as kst

    ctx = sim.ctx
    out = _zeros(sim, sim.n, wp.mat33d)
    wp.launch(
        kst.particle_stress,
        sim.n,
        inputs=[ctx.particles, ctx.contacts, ctx.L, ctx.periodic, out],
        device=sim.device,
    )
    r = sim.radii
    return _host(sim, out).astype(np.float64) / (4.0 / 3.0 * np.pi * r**3)[:, None, None]


def stress(sim) -> np.ndarray:
    """Average stress of the box (3, 3) [Pa]: sum_i V_i sigma_i / V_box (tension positive)."""
    r = sim.radii
    vol = 4.0 / 3.0 * np.pi * r**3
    return np.einsum("i,ijk->jk", vol, particle_stress(sim)) / sim.box.volume


def probe_rows(n: int) -> int:
    """Partial-sum rows of the relaxation reduction for n particles: one particle per row up
    to 8192, then 8192 rows up to 16 particles per row, then n / 16 rows (5.5 B per particle)."""
    n = max(int(n), 1)
    return min(n, max(8192, -(-n // 16)))


def fold_levels(rows: int, device) -> list:
    """Buffers (rows_k, NCOL) of the fold: `rows` partial rows, then ceil(rows_k / FAN_IN)
    per level down to one row."""
    from ..kernels import relax as kr

    levels = [wp.zeros((rows, kr.NCOL), dtype=wp.float64, device=device)]
    while levels[-1].shape[0] > 1:
        levels.append(
            wp.zeros((-(-levels[-1].shape[0] // kr.FAN_IN), kr.NCOL), dtype=wp.float64, device=device)
        )
    return levels


def fold(levels: list) -> None:
    """Enqueue the fold of levels[0] down to levels[-1] (kernels/relax.py relax_fold)."""
    from ..kernels import relax as kr

    for inp, out in zip(levels[:-1], levels[1:], strict=True):
        wp.launch(kr.relax_fold, out.shape, inputs=[inp, kr.FAN_IN], outputs=[out], device=out.device)


class Probe:
    """Device buffers of the relaxation reduction (kernels/relax.py), owned by a Simulation:
    P = probe_rows(N) rows of partial sums, folded FAN_IN rows at a time down to the (NCOL,)
    result."""

    def __init__(self, n: int, device: str):
        self.n_partials = probe_rows(n)
        self.levels = fold_levels(self.n_partials, device)  # levels[0]: the partial rows

    @property
    def result(self) -> wp.array:
        """The reduced row, shape (1, NCOL), on the device."""
        return self.levels[-1]

    def launch(self, ctx, kinds=None) -> None:
        """Enqueue the reduction of the particles of the given kinds into `result` (no copy;
        capturable)."""
        from ..kernels import relax as kr

        wp.launch(
            kr.relax_partials,
            self.n_partials,
            inputs=[ctx.particles, ctx.contacts, ctx.L, ctx.periodic, kind_mask(kinds), int(ctx.n)],
            outputs=[self.levels[0]],
            device=ctx.device,
        )
        fold(self.levels)

    def read(self) -> np.ndarray:
        """The (NCOL,) vector of the last reduction (one small copy)."""
        from ..kernels import relax as kr

        return self.result.numpy().reshape(kr.NCOL).astype(np.float64)

    def reduce(self, ctx, kinds=None) -> np.ndarray:
        """The (NCOL,) vector for the particles of the given kinds (one small copy)."""
        self.launch(ctx, kinds)
        return self.read()


class Observables:
    """The observables of a Simulation as methods (the functions above). Needs `ctx`,
    `state`, `table` and the Simulation's host accessors."""

    def bonds(self) -> np.ndarray:
        """Intact bonds as (M, 2) int32 pairs (i < j), in row-major slot order of i."""
        return self.table.bonds(mirror(self))

    @property
    def n_bonds(self) -> int:
        return self.table.n_bonds()

    @property
    def broken_bonds(self) -> dict:
        """Bonds broken so far: {'tensile': n, 'shear': n}."""
        s = self.status.named()
        return {"tensile": s["BROKEN_TENSILE"], "shear": s["BROKEN_SHEAR"]}

    def kinetic_energy(self) -> tuple[float, float]:
        """(translational, rotational) kinetic energy [J] of the half-step velocities."""
        return kinetic_energy(self)

    def strain_energy(self) -> float:
        """Elastic energy stored in contacts and bonds [J]."""
        return strain_energy(self)

    def unbalanced_force_ratio(self) -> float:
        """Mean |net force| over free particles / mean |contact force| (inf without contacts)."""
        return unbalanced_force_ratio(self)

    def contacts(self) -> dict:
        """Contact list: i, j, normal_force, shear_force, overlap, bonded (observables.contacts)."""
        return contacts(self)

    def coordination(self, eps: float = 0.01, kinds=(0,), *, tolerance: float | None = None) -> float:
        """Mean coordination number of the given kinds (observables.coordination_numbers)."""
        return coordination(self, resolve_eps(eps, tolerance, "coordination"), kinds)

    def coordination_numbers(
        self, eps: float = 0.01, kinds=(0,), *, method: str = "auto", tolerance: float | None = None
    ) -> np.ndarray:
        """Per-particle coordination numbers of the given kinds (None: all): neighbours closer
        than (1 + eps)(r_i + r_j); the device or host path as observables.coordination_numbers
        states."""
        eps = resolve_eps(eps, tolerance, "coordination_numbers")
        return coordination_numbers(self, eps, kinds, method)

    def bond_gaps(self) -> np.ndarray:
        """Surface gaps [m] of all bonds (each once; negative = interpenetration)."""
        return bond_gaps(self)

    def unbonded_in_shell(self, r_lo: float, r_hi: float) -> int | None:
        """Unbonded pairs with r_lo < r <= r_hi [m], on the device (None: rows too short;
        observables.unbonded_in_shell)."""
        return unbonded_in_shell(self, r_lo, r_hi)

    def particle_stress(self) -> np.ndarray:
        """Per-particle stress tensors (N, 3, 3) [Pa], tension positive."""
        return particle_stress(self)

    def stress(self) -> np.ndarray:
        """Average stress of the box (3, 3) [Pa] (tension positive)."""
        return stress(self)

    def observe(self, kinds=None) -> np.ndarray:
        """The relaxation observables (kernels/relax.py columns, NCOL floats) of the particles
        of the given kinds (None: all), reduced on the device in a fixed order (one small copy)."""
        return self.probe.reduce(self.ctx, kinds)

    @property
    def probe(self) -> Probe:
        """The device buffers of `observe` (for device loops: Probe.launch, Probe.result)."""
        if self._probe is None:
            self._probe = Probe(self.n, self.device)
        return self._probe

    def structure(self, mask=None) -> Structure:
        """Current configuration (optionally a subset) as a Structure with intact bonds."""
        s = Structure(self.positions, self.radii, self.box, self.kinds, self.bonds())
        return s if mask is None else s.select(mask)
