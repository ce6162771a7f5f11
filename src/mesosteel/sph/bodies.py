"""Rigid bodies made of SPH particles (floating solids): their state, the forces of the
liquid on them, gravity, a linear spring–dashpot contact, and the rigid-body step.

A body is a set of particles of kind ``RIGID`` (3). In the SPH sums they are boundary
particles like the fixed ones (they take part in the density, pressure and viscous sums
with the velocity of the body at their position, so the liquid sees a moving no-slip
wall), but the rate kernels also accumulate the acceleration of each rigid particle
from its **fluid** neighbours only. Every SPH pair force is antisymmetric, so the force of
the liquid on a body, ``F = Σ_{i∈body} m_i a_i``, is exactly minus the force of the body
on the liquid (to round-off; tested) — the floating-body scheme of Monaghan (2005) and of
DualSPHysics (Crespo et al. 2015). Buoyancy is not added: it is the pressure of the liquid
on the body. The body's own inertia uses the solid density:
``M = ρ_s Σ V_i`` and ``I = ρ_s Σ V_i (|r_i|² 1 − r_i r_iᵀ)`` over the particle volumes
``V_i`` (the lattice cell of each particle).

Contact (``[contact]``): each rigid particle is a sphere (disc) of diameter
``distance_m``; where two of them from different bodies, a rigid and a fixed particle, or
a rigid particle and a closed box face overlap by δ > 0, the pair feels the normal force
``f = max(0, k δ − γ v_n)`` (linear spring–dashpot, Cundall & Strack 1979), with
``γ = 2 ζ sqrt(m_eff k)``, ``ζ = −ln e / sqrt(π² + ln² e)`` from the coefficient of
restitution e and ``m_eff`` the reduced mass of the two bodies. Default k makes the
contact time ``π sqrt(M_min/k)`` 60 acoustic time steps of the liquid.

Time integration: velocity Verlet on the bodies in step with the particles' Verlet
(half kick of V and ω, drift of X and the orientation Q by the rotation ω Δt (Rodrigues),
forces at the new state, half kick). Units SI; 2D bodies rotate about z.
"""
from __future__ import annotations

import numba as nb
import numpy as np
from pydantic import Field

from ..config import StrictModel
from .neighbours import min_image

RIGID = 3


class ContactConfig(StrictModel):
    """The ``[contact]`` section: spring–dashpot contact of rigid bodies."""

    distance_m: float | None = Field(None, gt=0, description="contact diameter of a rigid particle [m] "
                                     "(default: the smallest rigid block spacing)")
    stiffness_N_m: float | None = Field(None, gt=0, description="spring constant per particle pair [N/m; N/m per "
                                        "unit length in 2D] (default: contact time = 60 acoustic steps)")
    restitution: float = Field(0.5, gt=0, le=1, description="coefficient of restitution e of a normal impact")


def faxen_settling_velocity(radius_m: float, half_width_m: float, viscosity_Pa_s: float, delta_rho_kg_m3: float,
                            g_m_s2: float) -> float:
    """Stokes settling speed [m/s] of a cylinder (2D disc) of radius a midway between two
    parallel walls 2l apart, moving parallel to them: weight − buoyancy Δρ g π a² equals
    Faxén's drag 4π μ U / (ln(l/a) − 0.9157 + 1.7244 (a/l)² − 1.7302 (a/l)⁴ + 2.4056 (a/l)⁶
    − 4.5913 (a/l)⁸) (Faxén 1946; Happel & Brenner, *Low Reynolds number hydrodynamics*,
    1965, §7-4), valid for a/l ≲ 0.5 and l U/ν ≲ 1. In an unbounded 2D liquid there is no
    Stokes solution (Stokes' paradox): the walls set the drag."""
    r = radius_m / half_width_m
    den = np.log(1.0 / r) - 0.9157 + 1.7244 * r**2 - 1.7302 * r**4 + 2.4056 * r**6 - 4.5913 * r**8
    return float(delta_rho_kg_m3 * g_m_s2 * np.pi * radius_m**2 * den / (4.0 * np.pi * viscosity_Pa_s))


def rotation(axis_angle: np.ndarray) -> np.ndarray:
    """Rotation matrix of the rotation vector ``axis_angle`` [rad] (Rodrigues)."""
    th = float(np.linalg.norm(axis_angle))
    if th == 0.0:
        return np.eye(3)
    k = axis_angle / th
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(th) * K + (1.0 - np.cos(th)) * (K @ K)


@nb.njit(cache=True)
def _contact(pos, vel, bid, cand, n_rigid_first, dist, k, zeta, bmass, lo, hi, closed, length, periodic,
             force, torque, centre):
    """Spring–dashpot forces and torques on the bodies (added to ``force``, ``torque``).

    ``cand`` lists the particles that can touch: first the ``n_rigid_first`` rigid ones,
    then fixed ones (infinite mass). Pairs rigid–rigid (different bodies, each pair once)
    and rigid–fixed within ``dist``; rigid particles within dist/2 of a ``closed`` box
    face. Returns the number of touching pairs, and of those between two bodies."""
    lx, ly, lz = length[0], length[1], length[2]
    px, py, pz = periodic[0], periodic[1], periodic[2]
    ntouch = 0
    nbody = 0
    for a in range(n_rigid_first):
        i = cand[a]
        bi = bid[i]
        for c in range(a + 1, cand.shape[0]):
            j = cand[c]
            bj = bid[j] if c < n_rigid_first else -1
            if c < n_rigid_first and bj == bi:
                continue
            dx = min_image(pos[i, 0] - pos[j, 0], lx, px)
            dy = min_image(pos[i, 1] - pos[j, 1], ly, py)
            dz = min_image(pos[i, 2] - pos[j, 2], lz, pz)
            r2 = dx * dx + dy * dy + dz * dz
            if r2 >= dist * dist or r2 == 0.0:
                continue
            r = np.sqrt(r2)
            nx, ny, nz = dx / r, dy / r, dz / r
            vn = (vel[i, 0] - vel[j, 0]) * nx + (vel[i, 1] - vel[j, 1]) * ny + (vel[i, 2] - vel[j, 2]) * nz
            mi = bmass[bi]
            meff = mi if bj < 0 else mi * bmass[bj] / (mi + bmass[bj])
            f = k * (dist - r) - 2.0 * zeta * np.sqrt(meff * k) * vn
            if f <= 0.0:
                continue
            ntouch += 1
            _apply(pos, i, bi, f * nx, f * ny, f * nz, force, torque, centre, length, periodic)
            if bj >= 0:
                nbody += 1
                _apply(pos, j, bj, -f * nx, -f * ny, -f * nz, force, torque, centre, length, periodic)
        # closed box faces (planes), the particle's contact radius dist/2
        for ax in range(3):
            if not closed[ax]:
                continue
            for side in range(2):
                gap = pos[i, ax] - lo[ax] if side == 0 else hi[ax] - pos[i, ax]
                over = 0.5 * dist - gap
                if over <= 0.0:
                    continue
                sgn = 1.0 if side == 0 else -1.0
                vn = sgn * vel[i, ax]
                f = k * over - 2.0 * zeta * np.sqrt(bmass[bi] * k) * vn
                if f <= 0.0:
                    continue
                ntouch += 1
                fx = sgn * f if ax == 0 else 0.0
                fy = sgn * f if ax == 1 else 0.0
                fz = sgn * f if ax == 2 else 0.0
                _apply(pos, i, bi, fx, fy, fz, force, torque, centre, length, periodic)
    return ntouch, nbody


@nb.njit(cache=True)
def _apply(pos, i, b, fx, fy, fz, force, torque, centre, length, periodic):
    rx = min_image(pos[i, 0] - centre[b, 0], length[0], periodic[0])
    ry = min_image(pos[i, 1] - centre[b, 1], length[1], periodic[1])
    rz = min_image(pos[i, 2] - centre[b, 2], length[2], periodic[2])
    force[b, 0] += fx
    force[b, 1] += fy
    force[b, 2] += fz
    torque[b, 0] += ry * fz - rz * fy
    torque[b, 1] += rz * fx - rx * fz
    torque[b, 2] += rx * fy - ry * fx


@nb.njit(cache=True)
def _fluid_loads(members, start, pos, mass, acc, centre, length, periodic, force, torque):
    """Σ m_i a_i and Σ r_i × m_i a_i over each body's particles (fixed order)."""
    for b in range(start.shape[0] - 1):
        fx = fy = fz = tx = ty = tz = 0.0
        for q in range(start[b], start[b + 1]):
            i = members[q]
            ax, ay, az = mass[i] * acc[i, 0], mass[i] * acc[i, 1], mass[i] * acc[i, 2]
            rx = min_image(pos[i, 0] - centre[b, 0], length[0], periodic[0])
            ry = min_image(pos[i, 1] - centre[b, 1], length[1], periodic[1])
            rz = min_image(pos[i, 2] - centre[b, 2], length[2], periodic[2])
            fx += ax
            fy += ay
            fz += az
            tx += ry * az - rz * ay
            ty += rz * ax - rx * az
            tz += rx * ay - ry * ax
        force[b, 0], force[b, 1], force[b, 2] = fx, fy, fz
        torque[b, 0], torque[b, 1], torque[b, 2] = tx, ty, tz


class RigidBodies:
    """The rigid bodies of an SPH run (see the module docstring).

    Per body: centre of mass ``X`` [m], velocity ``V`` [m/s], orientation ``Q`` (3×3),
    angular velocity ``W`` [rad/s] (world frame), mass ``M`` [kg; per unit length in 2D],
    body-frame inertia ``I0`` [kg m²], total force ``F`` [N] and torque ``T`` [N m] of the
    last evaluation, and the part of the force that came from the liquid, ``F_fluid``.
    Per particle: ``bid`` (body index, −1 for the others) and ``r0`` (offset from the
    centre of mass in the body frame [m])."""

    def __init__(self, dim: int, lo, hi, closed, length, periodic, gravity, contact: ContactConfig | None):
        self.dim = dim
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)
        self.closed = np.asarray(closed, bool)
        self.length, self.periodic = np.asarray(length, float), np.asarray(periodic, bool)
        self.gravity = np.asarray(gravity, float)
        self.contact = contact or ContactConfig()
        self.n_touch = 0
        self._touching_bodies = 0
        self.collisions = 0
        z3 = np.zeros((0, 3))
        self.X, self.V, self.W, self.F, self.T, self.F_fluid = (z3.copy() for _ in range(6))
        self.Q = np.zeros((0, 3, 3))
        self.I0 = np.zeros((0, 3, 3))
        self.M = np.zeros(0)
        self.names: list[str] = []
        self.bid = np.zeros(0, np.int64)
        self.r0 = z3.copy()
        self.dist = 0.0
        self.k = 0.0
        e = self.contact.restitution
        self.zeta = 0.0 if e >= 1.0 else -np.log(e) / np.sqrt(np.pi**2 + np.log(e) ** 2)

    # --- set-up ------------------------------------------------------------------------
    @property
    def n(self) -> int:
        return int(self.M.shape[0])

    def _rel(self, d: np.ndarray) -> np.ndarray:
        """Minimum-image separations (rows)."""
        L = self.length
        return np.where(self.periodic, d - L * np.round(d / np.where(L > 0, L, 1.0)), d)

    def _mass_properties(self, p: np.ndarray, m: np.ndarray, Q: np.ndarray):
        """Mass M, centre X (unwrapped), body-frame offsets r0 = Qᵀ(x − X) and body-frame
        inertia I0 = Σ m (|r0|² 1 − r0 r0ᵀ) of particles at ``p`` with masses ``m``
        (2D: rotation about z only, the in-plane part kept out of the solve)."""
        rel = self._rel(p - p[0])
        M = float(m.sum())
        com_rel = (m[:, None] * rel).sum(0) / M
        r0 = (rel - com_rel) @ Q  # Qᵀ r, row-wise
        I0 = np.einsum("i,ij,ik->jk", m, r0, r0)
        I0 = np.trace(I0) * np.eye(3) - I0
        if self.dim == 2:
            I0[2, :2] = I0[:2, 2] = 0.0
        return M, p[0] + com_rel, r0, I0

    def add(self, name: str, idx: np.ndarray, pos: np.ndarray, vol: np.ndarray, density_kg_m3: float,
            vel: np.ndarray | None = None, n_particles: int | None = None) -> int:
        """A new body from the particles ``idx`` (positions ``pos`` [m], cell volumes ``vol``
        [m^3]) with the solid density ``density_kg_m3``; returns its index."""
        n = n_particles if n_particles is not None else pos.shape[0]
        if self.bid.shape[0] < n:
            self.bid = np.concatenate([self.bid, np.full(n - self.bid.shape[0], -1, np.int64)])
            self.r0 = np.concatenate([self.r0, np.zeros((n - self.r0.shape[0], 3))])
        M, X, r, I0 = self._mass_properties(pos[idx], density_kg_m3 * vol[idx], np.eye(3))
        b = self.n
        self.bid[idx] = b
        self.r0[idx] = r
        V = np.zeros(3) if vel is None else np.asarray(vel, float)
        self.X = np.vstack([self.X, self._wrap(X)[None]])
        self.V = np.vstack([self.V, V[None]])
        self.W = np.vstack([self.W, np.zeros((1, 3))])
        self.F = np.vstack([self.F, (M * self.gravity)[None]])
        self.T = np.vstack([self.T, np.zeros((1, 3))])
        self.F_fluid = np.vstack([self.F_fluid, np.zeros((1, 3))])
        self.Q = np.concatenate([self.Q, np.eye(3)[None]])
        self.I0 = np.concatenate([self.I0, I0[None]])
        self.M = np.append(self.M, M)
        self.names.append(name)
        return b

    def members(self, b: int) -> np.ndarray:
        """Particle indices of body ``b``."""
        return np.nonzero(self.bid == b)[0]

    def set_members(self, b: int, idx: np.ndarray, pos: np.ndarray, vol: np.ndarray, density_kg_m3: float,
                    momentum_change: np.ndarray | None = None) -> np.ndarray:
        """Body ``b`` is now made of the particles ``idx`` (grown, melted or merged): its mass,
        centre of mass and inertia are recomputed from their current positions, the
        orientation kept; the momentum is the old one plus ``momentum_change`` [kg m/s]
        (e.g. that of the liquid it absorbed), the angular velocity is kept. Returns the
        shift of the centre of mass [m]."""
        self.bid[self.members(b)] = -1
        M, X, r0, I0 = self._mass_properties(pos[idx], density_kg_m3 * vol[idx], self.Q[b])
        shift = self._rel(X - self.X[b])
        P = self.M[b] * (self.V[b] + np.cross(self.W[b], shift))
        if momentum_change is not None:
            P = P + momentum_change
        self.bid[idx] = b
        self.r0[idx] = r0
        self.X[b] = self._wrap(X)
        self.M[b] = M
        self.V[b] = P / M
        self.I0[b] = I0
        return shift

    def remove(self, b: int) -> None:
        """Drop body ``b`` (its particles must have been released: bid = −1)."""
        keep = np.arange(self.n) != b
        for k in ("X", "V", "W", "F", "T", "F_fluid", "Q", "I0", "M"):
            setattr(self, k, getattr(self, k)[keep])
        del self.names[b]
        self.bid[self.bid == b] = -1
        self.bid[self.bid > b] -= 1

    def finish_setup(self, spacing_m: float, sound_speed_m_s: float, h_m: float) -> None:
        """Contact diameter and stiffness (defaults from the spacing and the liquid's
        acoustic time step 0.25 h/c)."""
        c = self.contact
        self.dist = c.distance_m if c.distance_m is not None else spacing_m
        if c.stiffness_N_m is not None:
            self.k = c.stiffness_N_m
        elif self.n:
            t_c = 60 * 0.25 * h_m / max(sound_speed_m_s, 1e-300)
            self.k = float(self.M.min()) * (np.pi / t_c) ** 2

    def dt_limit(self) -> float:
        """Δt ≤ contact time / 20 [s] (inf without bodies)."""
        if not self.n or self.k <= 0:
            return np.inf
        return np.pi * np.sqrt(float(self.M.min()) / self.k) / 20.0

    def _wrap(self, X):
        L = self.length
        return np.where(self.periodic, self.lo + np.mod(X - self.lo, np.where(L > 0, L, 1.0)), X)

    # --- kinematics --------------------------------------------------------------------
    def _members(self):
        idx = np.nonzero(self.bid >= 0)[0]
        order = np.argsort(self.bid[idx], kind="stable")
        members = idx[order]
        start = np.searchsorted(self.bid[members], np.arange(self.n + 1))
        return members, start.astype(np.int64)

    def place(self, pos: np.ndarray | None, vel: np.ndarray, X=None, V=None, W=None, Q=None) -> None:
        """Write the members' positions (unless ``pos`` is None) and velocities from a body
        state (default: the current one): x = X + Q r0, v = V + ω × (x − X)."""
        X = self.X if X is None else X
        V = self.V if V is None else V
        W = self.W if W is None else W
        Q = self.Q if Q is None else Q
        on = self.bid >= 0
        if not on.any():
            return
        b = self.bid[on]
        r = np.einsum("nij,nj->ni", Q[b], self.r0[on])
        if pos is not None:
            pos[on] = self._wrap(X[b] + r)
        vel[on] = V[b] + np.cross(W[b], r)

    def _accel(self, F, T, Q, W):
        """Linear and angular accelerations from force and torque (Euler's equations)."""
        A = F / self.M[:, None]
        alpha = np.zeros_like(W)
        for b in range(self.n):
            I = Q[b] @ self.I0[b] @ Q[b].T
            rhs = T[b] - np.cross(W[b], I @ W[b])
            if self.dim == 2:
                alpha[b, 2] = rhs[2] / I[2, 2] if I[2, 2] > 0 else 0.0
            else:
                alpha[b] = np.linalg.solve(I, rhs)
        return A, alpha

    def kick_drift(self, hdt: float, dt: float, pos: np.ndarray, vh: np.ndarray, vp: np.ndarray) -> None:
        """First half of the Verlet step: half kick with the last forces, drift; writes the
        members' new positions (``pos``), half-step (``vh``) and predicted (``vp``)
        velocities."""
        if not self.n:
            return
        A, alpha = self._accel(self.F, self.T, self.Q, self.W)
        self.V = self.V + hdt * A
        self.W = self.W + hdt * alpha
        self.X = self._wrap(self.X + dt * self.V)
        Q = np.empty_like(self.Q)
        for b in range(self.n):
            q = rotation(dt * self.W[b]) @ self.Q[b]
            u, _, vt = np.linalg.svd(q)  # keep it orthonormal
            Q[b] = u @ vt
        self.Q = Q
        self.place(pos, vh)
        self.place(None, vp, V=self.V + hdt * A, W=self.W + hdt * alpha)

    def loads(self, pos, vel, mass, acc, kind) -> None:
        """Forces and torques at the current state: the liquid's (Σ m a over each body's
        particles, from the rate kernels), gravity M g and contact (with the other bodies,
        the fixed particles and the closed box faces)."""
        members, start = self._members()
        F = np.zeros((self.n, 3))
        T = np.zeros((self.n, 3))
        _fluid_loads(members, start, pos, mass, acc, self.X, self.length, self.periodic, F, T)
        self.F_fluid = F.copy()
        F += self.M[:, None] * self.gravity[None, :]
        if self.k > 0:
            fixed_idx = np.nonzero(kind == 1)[0]
            cand = np.concatenate([members, self._near_fixed(pos, members, fixed_idx)]).astype(np.int64)
            nt, nb_ = _contact(pos, vel, self.bid, cand, members.shape[0], self.dist, self.k, self.zeta,
                               self.M, self.lo, self.hi, self.closed, self.length, self.periodic, F, T, self.X)
            if nb_ > 0 and self._touching_bodies == 0:
                self.collisions += 1  # a new body-body contact begins
            self.n_touch, self._touching_bodies = int(nt), int(nb_)
        if self.dim == 2:
            F[:, 2] = 0.0
            T[:, :2] = 0.0
        self.F, self.T = F, T

    def _near_fixed(self, pos, members, fixed_idx):
        if fixed_idx.size == 0 or members.size == 0:
            return fixed_idx[:0]
        lo = pos[members].min(0) - self.dist
        hi = pos[members].max(0) + self.dist
        if self.periodic.any():  # a body may straddle the periodic boundary: keep all
            return fixed_idx
        p = pos[fixed_idx]
        keep = np.all((p >= lo) & (p <= hi), axis=1)
        return fixed_idx[keep]

    def kick(self, hdt: float, vel: np.ndarray) -> None:
        """Second half kick with the new forces; writes the members' velocities."""
        if not self.n:
            return
        A, alpha = self._accel(self.F, self.T, self.Q, self.W)
        self.V = self.V + hdt * A
        self.W = self.W + hdt * alpha
        self.place(None, vel)

    # --- bookkeeping -------------------------------------------------------------------
    def kinetic_energy(self) -> float:
        e = 0.5 * float((self.M * (self.V**2).sum(1)).sum())
        for b in range(self.n):
            I = self.Q[b] @ self.I0[b] @ self.Q[b].T
            e += 0.5 * float(self.W[b] @ I @ self.W[b])
        return e

    def potential_energy(self) -> float:
        return -float((self.M * (self.X @ self.gravity)).sum()) + 0.0

    def momentum(self) -> np.ndarray:
        return (self.M[:, None] * self.V).sum(0)

    def angle(self) -> np.ndarray:
        """2D: rotation angle about z of each body [rad]."""
        return np.arctan2(self.Q[:, 1, 0], self.Q[:, 0, 0])

    _STATE = ("X", "V", "W", "F", "T", "F_fluid", "Q", "I0", "M", "bid", "r0")

    def state_arrays(self) -> dict[str, np.ndarray]:
        out = {f"body.{k}": np.asarray(getattr(self, k)).copy() for k in self._STATE}
        out["body.scalars"] = np.array([self.dist, self.k, float(self.n_touch), float(self._touching_bodies),
                                        float(self.collisions)])
        return out

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        for k in self._STATE:
            a = np.asarray(arrays[f"body.{k}"])
            setattr(self, k, np.ascontiguousarray(a, dtype=np.int64 if k == "bid" else np.float64))
        sc = np.asarray(arrays["body.scalars"])
        self.dist, self.k, self.n_touch = float(sc[0]), float(sc[1]), int(sc[2])
        self._touching_bodies, self.collisions = int(sc[3]), int(sc[4])
        while len(self.names) < self.n:
            self.names.append(f"body{len(self.names)}")
        del self.names[self.n:]
