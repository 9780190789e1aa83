"""Brownian dynamics kernels: DLVO pair force, irreversible bonding, overdamped Langevin step.

All gather-form (thread i writes only particle i and slot row i), float64 state.

DLVO force along the centre line of two equal spheres (positive = repulsive), the same
formulas as warpgel/dlvo.py:

    F_vdw(r) = -A_H d0^6 / (6 r^3 (r^2 - d0^2)^2)     for r >= r_cap = d0 + min_gap
             = F_vdw(r_cap)                          below (regularised, constant attraction)
    F_el(r)  = kappa V_el(d0) exp(-kappa (r - d0))

Each pair once: `dlvo_pairs` (a thread per pair-table entry) evaluates the force of every
unbonded candidate pair within the cut-off from canonical (min id, max id) arithmetic into
f_pair, stored as the force on the pair's first particle C.pa (so the gather reads one index,
not two, to know its sign); `dlvo_gather` (a thread per particle) adds them in candidate-row
order. The sum and its order are those of a per-particle loop that evaluates each pair from
both sides, so the two forms agree to the bit; the pair pass halves the evaluations and
gives the GPU a thread per pair (at N = 8 000 a thread per particle walking ~14 candidates
was latency-bound: 38.9 us of a 57.7 us BD step on an H100). The gather issues its three
loads of an entry (state, force, first particle) together, before it branches on them.

Bonding: an unbonded pair whose surface gap falls below `bond_gap` has reached the primary
minimum and becomes an engine contact bond: its pair thread writes the pair state (OPEN |
BONDED | NEW_BOND), then each of its two particles' threads claims its slot (claim_slot).
NEW_BOND tells "bonded in this step" from "bonded before" (the pair pass clears it). Bonded
pairs feel only the engine's bond spring (their DLVO force is skipped).

Noise: counter-based, state = rand_init(int32(rand_init(seed, step_i)), id_i) with step_i a per-
particle step counter advanced by the integrator (all entries equal the global BD step) and id_i
the particle's id (its label, P.label: a spatial re-sort moves no draw), so the draws depend on
(seed, step, particle) only, never on thread scheduling, launch chunking or storage order.
"""

import warp as wp

from .contacts import BONDED, CAND, NEW_BOND, OPEN, claim_slot, partner
from .integrate import commit_position, external_force, finite
from .regcap import step_kernel
from .space import min_image
from .tables import Candidates, ContactRows, Particles, candidate, label_of

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)


@wp.struct
class DLVOParams:
    """DLVO and bonding parameters of one stage (SI)."""

    hamaker: wp.float64  # A_H [J]
    d0: wp.float64  # particle diameter [m]
    el: wp.float64  # V_el at contact [J]
    kappa: wp.float64  # inverse Debye length [1/m]
    r_cap: wp.float64  # d0 + min_gap [m]: vdW capped below
    f_cap: wp.float64  # F_vdw(r_cap) [N] (< 0)
    r_cut: wp.float64  # centre-distance cutoff [m]
    bond_gap: wp.float64  # surface gap below which a pair bonds [m]
    bonding: wp.int32  # 1: bond pairs reaching the primary minimum


@wp.func
def vdw_force(r: wp.float64, d0: wp.float64, a: wp.float64) -> wp.float64:
    s = (r - d0) * (r + d0)
    d3 = d0 * d0 * d0
    return -a * d3 * d3 / (wp.float64(6.0) * r * r * r * s * s)


@wp.func
def dlvo_force(r: wp.float64, p: DLVOParams) -> wp.float64:
    """Regularised DLVO force [N] at centre distance r (positive = repulsive)."""
    fv = wp.float64(0.0)
    if p.hamaker > wp.float64(0.0):
        if r < p.r_cap:
            fv = p.f_cap
        else:
            fv = vdw_force(r, p.d0, p.hamaker)
    fe = p.kappa * p.el * wp.exp(-p.kappa * (r - p.d0))
    return fv + fe


@wp.kernel
def eval_dlvo_force(
    r: wp.array(dtype=wp.float64), params: wp.array(dtype=DLVOParams), out: wp.array(dtype=wp.float64)
):
    """Tabulate dlvo_force (tests: the Warp function equals the numpy one)."""
    i = wp.tid()
    out[i] = dlvo_force(r[i], params[0])


@step_kernel
def dlvo_pairs(
    P: Particles,
    C: ContactRows,
    L: wp.vec3d,
    periodic: wp.vec3i,
    params: wp.array(dtype=DLVOParams),
    f_pair: wp.array(dtype=wp.vec3d),
):
    """DLVO pass 1, one thread per pair-table entry p (each pair once): f_pair[p] <- the DLVO
    force on C.pa[p] from its partner (zero unless p is an unbonded candidate pair within the
    cut-off), evaluated from the lower id a to the higher b; a pair reaching the primary
    minimum becomes a bond here (OPEN | BONDED | NEW_BOND, written by this one thread), its
    slots are claimed in pass 2."""
    q = wp.tid()
    zero = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
    f_pair[q] = zero
    if C.pa[q] < 0:
        return
    st = int(C.state[q])
    if (st & CAND) == 0:
        return
    p = params[0]
    a = wp.min(C.pa[q], C.pb[q])
    b = wp.max(C.pa[q], C.pb[q])
    d = min_image(P.x[b] - P.x[a], L, periodic)
    r = wp.length(d)
    if r < p.r_cut and r > wp.float64(0.0):
        if (st & OPEN) != 0 and (st & BONDED) != 0:
            return  # a bond: the engine's bond spring only (NEW_BOND is clear before this pass)
        if p.bonding != 0 and r - (P.radius[a] + P.radius[b]) < p.bond_gap:
            C.state[q] = wp.int8(st | OPEN | BONDED | NEW_BOND)
        else:
            F = dlvo_force(r, p)
            n = d / r  # from a towards b
            v = n * F  # the force on b
            if C.pa[q] == a:
                v = -v  # exact: the gather's a - v is a + (-v) to the bit
            f_pair[q] = v


@wp.func
def dlvo_sum(
    N: Candidates, C: ContactRows, f_pair: wp.array(dtype=wp.vec3d), status: wp.array(dtype=wp.int32), i: int
):
    """The DLVO force on particle i: its pairs' f_pair in candidate-row order (partner-id
    order: the sum's order never depends on the rebuild or the thread schedule); each pair
    bonded in pass 1 takes its slot in row i (claim_slot, in the same order)."""
    zero = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
    fi = zero
    for k in range(N.count[i]):
        q = candidate(N, i, k)
        if q < 0:
            continue
        st = int(C.state[q])  # the entry's three loads, issued before any branch on them
        v = f_pair[q]
        first = C.pa[q]
        if (st & NEW_BOND) != 0:
            claim_slot(C, i, q, status)
        elif v[0] != wp.float64(0.0) or v[1] != wp.float64(0.0) or v[2] != wp.float64(0.0):  # 0: no force
            if i == first:
                fi = fi + v
            else:
                fi = fi - v
    return fi


@step_kernel
def dlvo_gather(
    P: Particles,
    N: Candidates,
    C: ContactRows,
    f_pair: wp.array(dtype=wp.vec3d),
    status: wp.array(dtype=wp.int32),
):
    """DLVO pass 2, thread i: P.f[i] += dlvo_sum (its pairs' forces in candidate-row order)."""
    i = wp.tid()
    P.f[i] = P.f[i] + dlvo_sum(N, C, f_pair, status, i)


@wp.struct
class Langevin:
    """The scalars of a Brownian step (BrownianIntegrator): noise seed, kT [J], viscosity eta
    [Pa s], time step dt [s], rotation (0/1: integrate spins), noise scale [-]."""

    seed: wp.int32
    kT: wp.float64
    eta: wp.float64
    dt: wp.float64
    rotation: wp.int32
    noise: wp.float64


@wp.func
def bd_step(
    P: Particles,
    N: Candidates,
    counter: wp.array(dtype=wp.int32),
    s: Langevin,
    half_skin: wp.float64,
    L: wp.vec3d,
    periodic: wp.vec3i,
    rebuild: wp.array(dtype=wp.int32),
    status: wp.array(dtype=wp.int32),
    i: int,
):
    """Euler-Maruyama step of particle i (bd_integrate)."""
    step = counter[i]
    counter[i] = step + 1
    state = wp.rand_init(wp.int32(wp.rand_init(s.seed, step)), label_of(P, i))
    a = P.radius[i]
    pi = wp.float64(3.141592653589793)
    kT = s.kT
    eta = s.eta
    dt = s.dt
    noise = s.noise
    dx = P.v[i] * dt
    if P.motion[i] == wp.int8(0):
        gamma = wp.float64(6.0) * pi * eta * a
        amp = noise * wp.sqrt(wp.float64(2.0) * kT * dt / gamma)
        xi = wp.vec3d(wp.float64(wp.randn(state)), wp.float64(wp.randn(state)), wp.float64(wp.randn(state)))
        dx = (P.f[i] + external_force(P, i)) * (dt / gamma) + xi * amp
        P.v[i] = dx / dt
        if s.rotation != 0:
            gr = wp.float64(8.0) * pi * eta * a * a * a
            ar = noise * wp.sqrt(wp.float64(2.0) * kT * dt / gr)
            xr = wp.vec3d(
                wp.float64(wp.randn(state)), wp.float64(wp.randn(state)), wp.float64(wp.randn(state))
            )
            P.w[i] = P.t[i] / gr + xr * (ar / dt)
    xn = P.x[i] + dx
    ok = finite(xn) and finite(dx)
    commit_position(i, xn, ok, P, N, half_skin, L, periodic, rebuild, status)


@wp.kernel
def bd_integrate(
    P: Particles,
    N: Candidates,
    counter: wp.array(dtype=wp.int32),
    s: Langevin,
    half_skin: wp.float64,
    L: wp.vec3d,
    periodic: wp.vec3i,
    rebuild: wp.array(dtype=wp.int32),
    status: wp.array(dtype=wp.int32),
):
    """Euler-Maruyama step of dx = F/(6 pi eta a) dt + sqrt(2 D dt) xi, D = kT/(6 pi eta a).

    v (and w) are set to the step's displacement (rotation) over dt, which the engine's shear
    springs integrate. rotation != 0 also integrates spins: w = T/(8 pi eta a^3) + noise.
    noise scales the Brownian term (1 = physical, 0 = deterministic drift only).
    """
    bd_step(P, N, counter, s, half_skin, L, periodic, rebuild, status, wp.tid())


@step_kernel
def dlvo_gather_bd(
    P: Particles,
    N: Candidates,
    C: ContactRows,
    f_pair: wp.array(dtype=wp.vec3d),
    counter: wp.array(dtype=wp.int32),
    s: Langevin,
    half_skin: wp.float64,
    L: wp.vec3d,
    periodic: wp.vec3i,
    rebuild: wp.array(dtype=wp.int32),
    status: wp.array(dtype=wp.int32),
):
    """dlvo_gather then bd_integrate for particle i in one thread: the same operations, one
    launch and one pass over the particle less. No race: thread i reads only the pair table
    (written by dlvo_pairs before) and its own particle, and writes its own particle and row."""
    i = wp.tid()
    P.f[i] = P.f[i] + dlvo_sum(N, C, f_pair, status, i)
    bd_step(P, N, counter, s, half_skin, L, periodic, rebuild, status, i)


@wp.kernel
def bond_bending(
    P: Particles,
    C: ContactRows,
    owner: wp.array2d(dtype=wp.int32),
    theta: wp.array2d(dtype=wp.vec3d),
    k_r: wp.float64,
    dt: wp.float64,
):
    """Add the bending/twisting moment -k_r theta of every bond to t[i] (rigid aggregates).

    theta[i, s] is the relative rotation w_a - w_b of the canonical pair (a, b) = (min, max)
    integrated since the bond formed [rad], carried along with the pair's mean spin; the
    moment -k_r theta acts on a and +k_r theta on b (a pure couple: no net torque). owner[i, s]
    holds the partner theta belongs to; a new or ended bond resets it. Thread i writes only
    slot row i of theta / owner and P.t[i]; both particles of a bond repeat the same
    arithmetic (one copy per slot, as the slot rows keep each bond in both particles' rows).
    """
    i = wp.tid()
    zero = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
    ti = zero
    for s in range(C.slot.shape[1]):
        q = C.slot[i, s]
        j = int(-1)
        bonded = False
        if q >= 0:
            j = partner(C, q, i)
            bonded = (int(C.state[q]) & BONDED) != 0
        if bonded:
            a = wp.min(i, j)
            b = wp.max(i, j)
            th = theta[i, s]
            if owner[i, s] != j:
                th = zero
                owner[i, s] = j
            wm = wp.float64(0.5) * (P.w[a] + P.w[b])
            th = th + wp.cross(wm, th) * dt + (P.w[a] - P.w[b]) * dt
            theta[i, s] = th
            if i == a:
                ti = ti - th * k_r
            else:
                ti = ti + th * k_r
        elif owner[i, s] != -1:
            owner[i, s] = -1
            theta[i, s] = zero
    P.t[i] = P.t[i] + ti
