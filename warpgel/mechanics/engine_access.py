"""The one place where the mechanics touch Simulation device arrays directly.

Everything else in warpgel.mechanics uses the public Simulation API. The kernels launched
here take the engine's tables (`sim.ctx.particles`, `sim.ctx.contacts`: kernels/tables.py
structs) and write only the velocities of prescribed plate particles (`set_plate_velocity`).

Engine hooks that would make this module unnecessary are listed in docs/mechanics.md
("Engine hooks"): `sim.particle_stress_device()`, a prescribed-velocity update that keeps
captured graphs (now `sim.set_group_velocity(ids, v)`, used here), and `sim.set_box(L, affine=True)`.
"""

from __future__ import annotations

import numpy as np
import warp as wp

N_PARTIALS = 256  # rows of partial sums per reduction (fixed: results do not depend on the device)


def _kernels():
    from ..kernels import plates, spheres, stress

    return plates, spheres, stress


class DeviceProbe:
    """Device buffers and launches for one Simulation (make a new one after replacing `sim`).

    group: (N,) int labels (-1 none, 0..G-1) in particle-id order, e.g. sample / lower plate /
    upper plate. The device copies follow the engine's storage order (a spatial re-sort,
    `Simulation(resort=k)`, permutes the arrays; ids are labels): `_sync` re-derives them
    whenever that order changed.
    """

    def __init__(self, sim, group: np.ndarray):
        group = np.asarray(group, dtype=np.int32).reshape(sim.n)
        self.sim = sim
        self.n_groups = int(group.max()) + 1 if group.size else 0
        self._group_ids = group.copy()  # id order
        self._perm = False  # storage order the device copies were made for (False: none yet)
        self._sync()
        d = sim.device
        self.sigma_v = wp.zeros(sim.n, dtype=wp.mat33d, device=d)
        self.parts = int(min(N_PARTIALS, max(sim.n, 1)))
        g = max(self.n_groups, 1)
        self.part_f = wp.zeros((self.parts, g), dtype=wp.vec3d, device=d)
        self.part_m = wp.zeros((self.parts, g), dtype=wp.mat33d, device=d)
        self.out_f = wp.zeros(g, dtype=wp.vec3d, device=d)
        self.out_m = wp.zeros(g, dtype=wp.mat33d, device=d)
        self._spheres = None

    def _sync(self) -> None:
        """Group labels and member indices in the current storage order (after a re-sort)."""
        st = self.sim.state
        if self._perm is st.perm:
            return
        d = self.sim.device
        group = st.stored(self._group_ids)
        self.group = wp.array(group, dtype=wp.int32, device=d)
        self._ids = {
            k: wp.array(np.flatnonzero(group == k).astype(np.int32), dtype=wp.int32, device=d)
            for k in range(self.n_groups)
        }  # storage indices
        self._perm = st.perm

    # ------------------------------------------------------------------ stress per particle
    def particle_stress_volume(self) -> wp.array:
        """sigma_i V_i = sum_c (x_c - x_i) (x) F_c [N m] of every particle, on the device (in
        storage order)."""
        _, _, stress = _kernels()
        s = self.sim
        wp.launch(
            stress.particle_stress,
            s.n,
            inputs=[s.ctx.particles, s.ctx.contacts, s.ctx.L, s.ctx.periodic],
            outputs=[self.sigma_v],
            device=s.device,
        )
        return self.sigma_v

    # ------------------------------------------------------------------ group sums
    def group_forces(self) -> np.ndarray:
        """(G, 3) contact force [N] summed over each group, at the current positions."""
        plates, _, _ = _kernels()
        s = self.sim
        self._sync()
        wp.launch(
            plates.group_force_partials,
            self.parts,
            inputs=[s.ctx.particles, s.ctx.contacts, s.ctx.L, s.ctx.periodic, self.group, s.n],
            outputs=[self.part_f],
            device=s.device,
        )
        wp.launch(
            plates.reduce_vectors,
            self.part_f.shape[1],
            inputs=[self.part_f],
            outputs=[self.out_f],
            device=s.device,
        )
        return self.out_f.numpy().astype(np.float64)[: self.n_groups]

    def group_stress_volume(self, sigma_v: wp.array | None = None) -> np.ndarray:
        """(G, 3, 3) sum of sigma_i V_i [N m] over each group (Love sums); sigma_v: the array of
        `particle_stress_volume()` if already computed for the current state."""
        plates, _, _ = _kernels()
        s = self.sim
        self._sync()
        sv = self.particle_stress_volume() if sigma_v is None else sigma_v
        wp.launch(
            plates.group_matrix_partials,
            self.parts,
            inputs=[sv, self.group, s.n],
            outputs=[self.part_m],
            device=s.device,
        )
        wp.launch(
            plates.reduce_matrices,
            self.part_m.shape[1],
            inputs=[self.part_m],
            outputs=[self.out_m],
            device=s.device,
        )
        return self.out_m.numpy().astype(np.float64)[: self.n_groups]

    # ------------------------------------------------------------------ plate velocity
    def set_plate_velocity(self, group: int, velocity) -> None:
        """Prescribed velocity [m/s] of every particle of `group` (already marked prescribed by
        `sim.set_prescribed`), through `Simulation.set_group_velocity`: written on the device
        between runs, captured graphs stay valid."""
        self._sync()
        self.sim.set_group_velocity(self._ids[group], velocity)

    # ------------------------------------------------------------------ measurement spheres
    def sphere_sums(self, centres, radii, kinds, sigma_v: wp.array | None = None):
        """Per sphere: sum of sigma_p V_p (M, 3, 3) [N m] over selected centres inside, and
        (M, 3) = (sum V_p inside [m^3], solid volume inside [m^3], particles inside)."""
        _, spheres, _ = _kernels()
        s = self.sim
        m = len(centres)
        key = (m, tuple(np.asarray(centres).ravel()), tuple(np.asarray(radii).ravel()))
        if self._spheres is None or self._spheres[0] != key:
            d = s.device
            self._spheres = (
                key,
                wp.array(np.asarray(centres, dtype=np.float64), dtype=wp.vec3d, device=d),
                wp.array(np.asarray(radii, dtype=np.float64), dtype=wp.float64, device=d),
                wp.zeros((m, self.parts), dtype=wp.mat33d, device=d),
                wp.zeros((m, self.parts), dtype=wp.vec3d, device=d),
                wp.zeros(m, dtype=wp.mat33d, device=d),
                wp.zeros(m, dtype=wp.vec3d, device=d),
            )
        _, c, r, ps, pv, os_, ov = self._spheres
        mask = 0
        for k in kinds:
            mask |= 1 << int(k)
        sv = self.particle_stress_volume() if sigma_v is None else sigma_v
        wp.launch(
            spheres.sphere_partials,
            (m, self.parts),
            inputs=[s.ctx.particles, sv, c, r, s.ctx.L, s.ctx.periodic, mask, s.n],
            outputs=[ps, pv],
            device=s.device,
        )
        wp.launch(spheres.sphere_reduce, m, inputs=[ps, pv], outputs=[os_, ov], device=s.device)
        return os_.numpy().astype(np.float64), ov.numpy().astype(np.float64)


def stiffnesses(sim) -> tuple[np.ndarray, np.ndarray]:
    """Per-particle normal and shear stiffness kn, ks [N/m] as resolved by the engine (host copies,
    in particle-id order)."""
    st = sim.state
    return st.public(st.per_particle("kn")), st.public(st.per_particle("ks"))
