"""Distributed SPH over MPI ranks: slabs of cell planes along x, halo particles, migration,
load balance by particle count, and the gathers that give every global quantity the serial
bits.

Ownership: rank r owns the particles with ``cuts[r-1] <= x < cuts[r]`` (x cuts [m] on cell
planes, chosen so that the ranks hold nearly equal particle counts). Between steps a rank
holds only its own particles, sorted by their global id (the particle's index in the serial
arrays, which never reorder). Each step starts with the migration of the particles that
crossed a cut; the cuts are re-drawn from the particle count per plane when the largest
rank holds more than ``imbalance`` times the mean.

Every force evaluation reproduces the serial one for the owned particles, bit for bit:

1. the cells are those of the whole particle set (bounds reduced over the ranks, min and
   max being exact in any order), and so are the cell counts (an integer sum);
2. the pair-once chunks of :func:`~.equations.rates` are planned from the global counts
   (:func:`~.equations.pair_plan_of_counts`), exactly as the serial run cuts them;
3. each rank takes the chunks that hold its own particles' slots (and the earlier chunks
   whose buffers reach them), plus ``halo`` whole cell planes on each side: every slot a
   chunk touches and every neighbour whose density or stress it reads;
4. the owners send those planes' particles (one all-to-all); the rank sorts what it holds
   by global id, so the stable counting sort of the cells gives the serial slot order,
   and its slots are the serial ones shifted by one offset;
5. the serial kernels run on the held particles with the shifted chunk plan; the rates
   of the owned particles are kept, the halo's are dropped.

Global sums (energies, momentum, body loads) are taken over arrays gathered in global-id
order, with the serial expressions; minima and maxima (time step) are reduced directly.
Rigid bodies are integrated on every rank from the same gathered loads; the rigid and fixed
particles they touch are held in a compact set replicated on each rank.
"""
from __future__ import annotations

import contextlib

import numpy as np

from ..errors import ModelRangeError
from ..parallel.comm import allreduce_array
from . import equations
from .bodies import RIGID
from .neighbours import _bin, _bounds, cell_geometry, cell_geometry_of_bounds, cell_list
from .particles import FIXED

# the model's per-particle arrays between steps (they move with their particle)
PER_PARTICLE = ("pos", "vel", "mass", "rho", "u", "p", "c", "T", "s", "ftype", "kind", "ftype_eos", "acc", "dudt",
                "drhodt", "dvx", "phimax", "grad_v", "sigma", "phi", "dsdt", "ds", "gradc")
# columns of a halo particle: position (3), velocity (3), U, ρ, m, P, c, T, global id, kind, fluid type
_NCOL = 15


def _planes_of(cid, geo):
    ncell = geo[2]
    return cid // (int(ncell[1]) * int(ncell[2]))


def balanced_cuts(plane_counts: np.ndarray, x0: float, width: float, size: int) -> np.ndarray:
    """x [m] of the ``size − 1`` cuts on plane boundaries (planes ``width`` [m] wide from
    ``x0``) that split the particles of ``plane_counts`` most evenly."""
    cum = np.cumsum(plane_counts)
    total = cum[-1] if cum.size else 0
    out = np.empty(size - 1)
    for r in range(1, size):
        b = int(np.searchsorted(cum, r * total / size, side="left")) + 1
        out[r - 1] = x0 + b * width
    return out


def _intervals(a: int, b: int, nx: int, periodic: bool) -> list[tuple[int, int]]:
    """Plane intervals (inclusive) of the planes ``a..b`` (may leave ``[0, nx)``): wrapped
    on a periodic axis, clipped on a closed one; all planes when they cover the axis."""
    if b - a + 1 >= nx:
        return [(0, nx - 1)]
    if not periodic:
        return [(max(a, 0), min(b, nx - 1))]
    out = [(max(a, 0), min(b, nx - 1))]
    if a < 0:
        out.append((nx + a, nx - 1))
    if b > nx - 1:
        out.append((0, b - nx))
    return out


def _in(planes: np.ndarray, intervals) -> np.ndarray:
    m = np.zeros(planes.shape[0], bool)
    for a, b in intervals:
        m |= (planes >= a) & (planes <= b)
    return m


class SlabDecomposition:
    """This rank's share of a distributed SPH run (see the module docstring).

    Parameters
    ----------
    comm : the run's MPI communicator
    model : the :class:`~mesosteel.sph.model.SPH` model, fully set up (every rank holds
        the whole particle set at this point)
    imbalance : re-cut when the largest rank holds more than this times the mean count
    """

    def __init__(self, comm, model, imbalance: float):
        self.comm = comm
        self.size, self.rank = comm.size, comm.rank
        self.imbalance = float(imbalance)
        # a rate reads the density of its neighbours (one plane), which reads theirs (two);
        # the multiphase stress adds one more level
        self.halo = 3 if model.multiphase else 2
        self.cuts = np.zeros(self.size - 1)
        self.n_global = 0
        self.recuts = 0
        self.migrated = 0  # particles received from other ranks by migration
        self._last = None  # (geometry, particles per plane) of the last evaluation
        # (particles per rank, whether any left its slab) at the last evaluated positions,
        # which are those of the next migration (None: ask the ranks)
        self._pending = None
        self.halo_particles = 0  # received at the last evaluation

    # --- distribution ----------------------------------------------------------------
    def distribute(self, model) -> None:
        """Keep this rank's particles of the full set every rank holds (set-up, restart)."""
        n = model.pos.shape[0]
        self.n_global = n
        geo = cell_geometry(model.pos, model.support, model.lo, model.hi, model.periodic)
        cid, _, _ = _bin(np.ascontiguousarray(model.pos), geo[0], geo[3], geo[2])
        counts = np.bincount(_planes_of(cid, geo), minlength=int(geo[2][0]))
        self.cuts = balanced_cuts(counts, float(geo[0][0]), float(geo[3][0]), self.size)
        self._pending = None
        own = np.nonzero(self.owner(model.pos[:, 0]) == self.rank)[0]
        bodies = model.bodies
        if isinstance(bodies, DistributedBodies):
            bodies = bodies.inner
        model.bodies = DistributedBodies(bodies, model, self.comm)
        for k in PER_PARTICLE:
            setattr(model, k, np.ascontiguousarray(getattr(model, k)[own]))
        model.gid = own.astype(np.int64)
        model._nl = None
        if self.rank != 0:  # event counts are per rank from here on; rank 0 carries the past
            model.n_reflections = 0
            model.n_capped = 0

    def undistribute(self, model) -> None:
        """Every rank holds the whole particle set again, in global-id order (to load a
        checkpoint into, which does not hold the constant arrays; then :meth:`distribute`)."""
        parts = self.comm.allgather({k: getattr(model, k) for k in PER_PARTICLE + ("gid",)})
        order = np.argsort(np.concatenate([p["gid"] for p in parts]), kind="stable")
        for k in PER_PARTICLE:
            setattr(model, k, np.ascontiguousarray(np.concatenate([p[k] for p in parts])[order]))
        if isinstance(model.bodies, DistributedBodies):
            model.bodies = model.bodies.state_inner()

    def owner(self, x: np.ndarray) -> np.ndarray:
        return np.searchsorted(self.cuts, x, side="right")

    def _leaving(self, pos: np.ndarray) -> np.ndarray:
        return self.owner(pos[:, 0]) != self.rank

    # --- migration and balance ---------------------------------------------------------
    def migrate(self, model) -> None:
        """Send the particles that crossed a cut to their new owner (re-cutting first if the
        counts are out of balance)."""
        if self._pending is None:
            info = np.array(self.comm.allgather((model.pos.shape[0], int(self._leaving(model.pos).any()))))
            self._pending = (info[:, 0], bool(info[:, 1].any()))
        counts, leaving = self._pending
        self._pending = None
        if self._last is not None and counts.max() > self.imbalance * max(counts.mean(), 1.0):
            geo, per_plane = self._last
            cuts = balanced_cuts(per_plane, float(geo[0][0]), float(geo[3][0]), self.size)
            # the counts the new cuts would give (cuts on plane boundaries): re-cut only if better
            x = float(geo[0][0]) + float(geo[3][0]) * (np.arange(per_plane.shape[0]) + 0.5)
            new = np.bincount(np.searchsorted(cuts, x, side="right"), weights=per_plane, minlength=self.size)
            if new.max() < counts.max():
                self.cuts = cuts
                self.recuts += 1
                leaving = True
        if not leaving:
            return
        dest = self.owner(model.pos[:, 0])
        leave = dest != self.rank
        names = PER_PARTICLE + ("gid",)
        out = [None] * self.size
        for q in range(self.size):
            if q != self.rank:
                sel = np.nonzero(dest == q)[0]
                out[q] = {k: getattr(model, k)[sel] for k in names} if sel.size else None
        got = [g for g in self.comm.alltoall(out) if g is not None]
        self.migrated += int(sum(g["gid"].shape[0] for g in got))
        stay = ~leave
        for k in names:
            parts = [getattr(model, k)[stay]] + [g[k] for g in got]
            setattr(model, k, np.concatenate(parts))
        order = np.argsort(model.gid, kind="stable")
        for k in names:
            setattr(model, k, np.ascontiguousarray(getattr(model, k)[order]))

    # --- one force evaluation ----------------------------------------------------------
    def evaluate(self, model, pos, vel, u, rho, summation) -> None:
        """:meth:`SPH._evaluate_on` for the owned particles at ``pos, vel, u, rho`` (owned
        arrays; ``rho`` updated in place), with the serial bits."""
        comm = self.comm
        n_own = pos.shape[0]
        if n_own:
            pmin, pmax = _bounds(pos)
        else:
            pmin, pmax = np.full(3, np.inf), np.full(3, -np.inf)
        b = allreduce_array(comm, np.concatenate([pmin, -pmax]), "min")
        geo = cell_geometry_of_bounds(b[:3], -b[3:], self.n_global, model.support, model.lo, model.hi,
                                      model.periodic)
        ncell = geo[2]
        nx, per = int(ncell[0]), int(ncell[1]) * int(ncell[2])
        ntot = nx * per
        cid, _, _ = _bin(pos, geo[0], geo[3], ncell)
        planes = cid // per
        # one integer sum: the cell counts, and in this rank's own slots its plane range,
        # particle count and whether any particle left its slab (for the next migration)
        buf = np.zeros(ntot + 4 * self.size + 1, np.int64)
        buf[:ntot] = np.bincount(cid, minlength=ntot)
        if n_own:
            buf[ntot + 4 * self.rank:ntot + 4 * self.rank + 4] = (planes.min(), planes.max(), 1, n_own)
        buf[-1] = int(self._leaving(pos).any())
        buf = allreduce_array(comm, buf, "sum")
        start = np.zeros(ntot + 1, np.int64)
        np.cumsum(buf[:ntot], out=start[1:])
        ranks = buf[ntot:-1].reshape(self.size, 4)
        self._pending = (ranks[:, 3].copy(), bool(buf[-1]))
        pstart = start[::per]
        self._last = (geo, np.diff(pstart))
        bounds, ext, boff, kmin, dmax = equations.pair_plan_of_counts(start, ncell, self.n_global)
        wanted, spans = [], []
        for pa, pb, has, _ in ranks:
            if not has:
                wanted.append([])
                spans.append(None)
                continue
            s0, s1 = start[pa * per], start[(pb + 1) * per]
            j0 = int(np.searchsorted(bounds, s0, side="right")) - 1
            j1 = int(np.searchsorted(bounds, s1 - 1, side="right")) - 1
            ka = int(kmin[j0])
            qa = int(np.searchsorted(pstart, bounds[ka], side="right")) - 1
            qb = int(np.searchsorted(pstart, bounds[j1 + 1] - 1, side="right")) - 1
            wanted.append(_intervals(qa - self.halo, qb + self.halo, nx, bool(model.periodic[0])))
            spans.append((ka, j1, qa))
        mine = wanted[self.rank]
        cols = self._pack(model, pos, vel, u, rho)
        out = [None] * self.size
        for q in range(self.size):
            if q != self.rank and wanted[q]:
                sel = _in(planes, wanted[q])
                out[q] = cols[sel] if sel.any() else None
        got = [g for g in comm.alltoall(out) if g is not None]
        self.halo_particles = int(sum(g.shape[0] for g in got))
        if not n_own:
            return
        ka, j1, qa = spans[self.rank]
        held = np.concatenate([cols] + got) if got else cols
        held = held[np.argsort(held[:, 12], kind="stable")]
        H = self._unpack(model, held)
        cl = cell_list(H.pos, model.support, model.lo, model.hi, model.periodic, geometry=geo)
        lc = np.diff(cl.start[::per])
        for a, bb in mine:
            if not np.array_equal(lc[a:bb + 1], np.diff(pstart)[a:bb + 1]):
                raise RuntimeError(f"rank {self.rank}: incomplete halo planes {a}..{bb}")
        g0 = start[qa * per] - cl.start[qa * per]
        plan = (np.ascontiguousarray(bounds[ka:j1 + 2] - g0), np.ascontiguousarray(ext[ka:j1 + 1] - g0),
                np.ascontiguousarray(boff[ka:j1 + 2] - boff[ka]), np.ascontiguousarray(np.maximum(kmin[ka:j1 + 1] - ka, 0)),
                dmax)
        model._evaluate_on(H, H.pos, H.vel, H.u, H.rho, summation, cl=cl, plan=plan, geo=geo)
        idx = np.searchsorted(H.gid, model.gid)
        rho[:] = H.rho[idx]
        for k in ("p", "c", "T", "acc", "dudt", "drhodt", "dvx", "phimax", "grad_v", "sigma", "phi", "gradc", "dsdt"):
            if getattr(H, k) is not None:
                getattr(model, k)[:] = getattr(H, k)[idx]

    @staticmethod
    def _pack(model, pos, vel, u, rho) -> np.ndarray:
        n = pos.shape[0]
        cols = np.empty((n, _NCOL))
        cols[:, 0:3] = pos
        cols[:, 3:6] = vel
        cols[:, 6] = u
        cols[:, 7] = rho
        cols[:, 8] = model.mass
        cols[:, 9] = model.p
        cols[:, 10] = model.c
        cols[:, 11] = model.T
        cols[:, 12] = model.gid
        cols[:, 13] = model.kind
        cols[:, 14] = model.ftype_eos
        return cols

    @staticmethod
    def _unpack(model, held: np.ndarray):
        from types import SimpleNamespace

        n = held.shape[0]
        c = np.ascontiguousarray
        tensors = model.multiphase or model.viscous  # the stress passes' arrays, else unused
        return SimpleNamespace(
            pos=c(held[:, 0:3]), vel=c(held[:, 3:6]), u=c(held[:, 6]), rho=c(held[:, 7]), mass=c(held[:, 8]),
            p=c(held[:, 9]), c=c(held[:, 10]), T=c(held[:, 11]), gid=held[:, 12].astype(np.int64),
            kind=held[:, 13].astype(np.int8), ftype_eos=held[:, 14].astype(np.int64),
            acc=np.zeros((n, 3)), dudt=np.zeros(n), drhodt=np.zeros(n), dvx=np.zeros((n, 3)), phimax=np.zeros(n),
            grad_v=np.zeros((n, 3, 3)) if tensors else None, sigma=np.zeros((n, 3, 3)) if tensors else None,
            phi=np.zeros(n), gradc=np.zeros((n, 3)) if model.colour_type >= 0 else None, dsdt=np.zeros(n))

    def stats(self, model) -> dict:
        """Counts of the decomposition, summed or extreme over the ranks (collective)."""
        own = np.array(self.comm.allgather(model.pos.shape[0]))
        halo = np.array(self.comm.allgather(self.halo_particles))
        return {"ranks": self.size, "particles_per_rank": own.tolist(), "halo_particles_per_rank": halo.tolist(),
                "migrated": int(sum(self.comm.allgather(self.migrated))), "recuts": int(self.recuts),
                "cuts_m": [float(c) for c in self.cuts]}

    # --- reductions ----------------------------------------------------------------------
    def min(self, *values: float) -> list[float]:
        return [float(v) for v in allreduce_array(self.comm, np.array(values, float), "min")]

    def max(self, *values: float) -> list[float]:
        return [float(v) for v in allreduce_array(self.comm, np.array(values, float), "max")]

    @contextlib.contextmanager
    def global_view(self, model, names=PER_PARTICLE):
        """On rank 0, the model's per-particle ``names`` replaced by the whole set's (global-id
        order) and its event counts by their totals, for the serial bookkeeping code;
        yields whether this is rank 0 (the others hold nothing new)."""
        comm = self.comm
        counts = allreduce_array(comm, np.array([model.n_reflections, model.n_capped], np.int64), "sum")
        parts = comm.gather({k: getattr(model, k) for k in names + ("gid",)}, root=0)
        if self.rank != 0:
            yield False
            return
        order = np.argsort(np.concatenate([p["gid"] for p in parts]), kind="stable")
        saved = {k: getattr(model, k) for k in names}
        saved_scalars = (model.n_reflections, model.n_capped, model._nl, model._cells_pos, model._geo)
        try:
            for k in names:
                setattr(model, k, np.ascontiguousarray(np.concatenate([p[k] for p in parts])[order]))
            model.n_reflections, model.n_capped = int(counts[0]), int(counts[1])
            model._nl, model._cells_pos, model._geo = None, model.pos, None
            yield True
        finally:
            for k, v in saved.items():
                setattr(model, k, v)
            model.n_reflections, model.n_capped, model._nl, model._cells_pos, model._geo = saved_scalars

    def check(self, model, found: list) -> None:
        """Raise on every rank the serial run's first range error: ``found`` lists this
        rank's (check number, global id, value, field, what) of the first bad particle per
        check; the lowest check, then the lowest id wins."""
        allf = [f for part in self.comm.allgather(found) for f in part]
        if allf:
            _, gid, value, name, what = min(allf, key=lambda f: (f[0], f[1]))
            raise ModelRangeError(name, (gid,), model.step, value=value, **({"what": what} if what else {}))


class DistributedBodies:
    """The rigid bodies of a distributed run: every rank integrates every body from the
    same loads. The bodies work on a compact set of the rigid and fixed particles (global-id
    order, replicated on every rank: their positions come from the bodies, the fixed ones
    never move); the owners copy their rigid particles' positions and velocities from it,
    and the fluid forces on the rigid particles are gathered into it in global-id order.
    Everything else is the serial :class:`~.bodies.RigidBodies` (``inner``)."""

    def __init__(self, inner, model, comm):
        self.inner = inner
        self.model = model
        self.comm = comm
        kind = model.kind  # full arrays at this point
        self.n_full = kind.shape[0]
        full_bid = inner.bid if inner.bid.shape[0] == self.n_full else np.full(self.n_full, -1, np.int64)
        full_r0 = inner.r0 if inner.r0.shape[0] == self.n_full else np.zeros((self.n_full, 3))
        self.cgid = np.nonzero((kind == RIGID) | (kind == FIXED))[0] if inner.n else np.zeros(0, np.int64)
        inner.bid = np.ascontiguousarray(full_bid[self.cgid])
        inner.r0 = np.ascontiguousarray(full_r0[self.cgid])
        self.ckind = kind[self.cgid].copy()
        self.cpos = model.pos[self.cgid].copy()
        self.cmass = model.mass[self.cgid].copy()
        self.cvh = np.zeros((self.cgid.shape[0], 3))
        self.cvp = np.zeros((self.cgid.shape[0], 3))

    def __getattr__(self, name):
        return getattr(self.inner, name)

    @property
    def bid(self) -> np.ndarray:
        """Body index of every particle (global-id order, −1 for the others)."""
        out = np.full(self.n_full, -1, np.int64)
        out[self.cgid] = self.inner.bid
        return out

    def _mine(self):
        """(owned rigid particles, their compact index)."""
        loc = np.nonzero(self.model.kind == RIGID)[0]
        return loc, np.searchsorted(self.cgid, self.model.gid[loc])

    def kick_drift(self, hdt, dt, pos, vh, vp) -> None:
        if not self.inner.n:
            return
        self.inner.kick_drift(hdt, dt, self.cpos, self.cvh, self.cvp)
        loc, ci = self._mine()
        pos[loc], vh[loc], vp[loc] = self.cpos[ci], self.cvh[ci], self.cvp[ci]

    def loads(self, pos, vel, mass, acc, kind) -> None:
        loc, ci = self._mine()
        parts = self.comm.allgather((ci, acc[loc]))
        cacc = np.zeros((self.cgid.shape[0], 3))
        for c, a in parts:
            cacc[c] = a
        self.inner.loads(self.cpos, self.cvp, self.cmass, cacc, self.ckind)

    def kick(self, hdt, vel) -> None:
        if not self.inner.n:
            return
        cv = np.zeros((self.cgid.shape[0], 3))
        self.inner.kick(hdt, cv)
        loc, ci = self._mine()
        vel[loc] = cv[ci]

    def state_inner(self):
        """The serial bodies (``bid``, ``r0`` over the whole particle set)."""
        self.inner.load_state_arrays(self.state_arrays())
        return self.inner

    def state_arrays(self) -> dict[str, np.ndarray]:
        out = self.inner.state_arrays()
        out["body.bid"] = self.bid
        r0 = np.zeros((self.n_full, 3))
        r0[self.cgid] = self.inner.r0
        out["body.r0"] = r0
        return out
