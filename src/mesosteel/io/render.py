"""3D pictures of a grid run: the φ = 0.5 isosurface, coloured by the ids the run carries
(variant, plate or sub-unit, sheaf, parent grain), with the grain boundaries, and a slice of
the carbon field where the run has one (``mesosteel render DIR``).

It reads only what a run directory holds, so serial, distributed and restarted runs are
rendered alike: the output files ``fields/fields_*.h5`` (:mod:`mesosteel.io.frames`), the
per-plate tables ``plates.csv`` (martensite) or ``subunits.csv`` (bainite), whose
``plate_id`` is the plate's value of the ``grain_id`` field, and ``case.toml`` for the number
of austenite grains (ids 1..n; 0 marks grain boundaries and domain faces).

The isosurface is scikit-image's marching cubes (:func:`isosurface`); the picture is drawn
by matplotlib's mplot3d with the Agg backend (no display needed), one shaded
``Poly3DCollection`` of plates and boundaries so that they are depth-sorted together.
Coordinates of the picture are cell indices (the cell size is in the title).
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MesosteelError
from ..model import GridFrame
from .atomic import atomic_write
from .frames import list_outputs, load_frame
from .preview import _figure as _plt

#: what ``--colour-by`` accepts: the column of the plate table it reads
COLOUR_COLUMNS = {"variant": "variant", "plate": "plate_id", "subunit": "plate_id", "sheaf": "sheaf",
                  "grain": "parent_grain"}
_LABELS = {"variant": "variant", "plate_id": "plate", "sheaf": "sheaf", "parent_grain": "parent grain"}
_BACKGROUND = "white"


class RenderError(MesosteelError):
    """A run or an option that ``render`` cannot draw (bad input: exit code 2)."""

    exit_code = 2


@dataclass
class Mesh:
    """A triangle mesh: ``verts`` (n, 3) in the frame's length unit, ``faces`` (m, 3)."""

    verts: np.ndarray
    faces: np.ndarray

    @property
    def area(self) -> float:
        """Total area of the triangles [length unit²]."""
        from skimage.measure import mesh_surface_area

        return float(mesh_surface_area(self.verts, self.faces)) if len(self.faces) else 0.0

    def centroids(self) -> np.ndarray:
        return self.verts[self.faces].mean(axis=1)


def isosurface(frame: GridFrame, field: str = "phi", level: float = 0.5, step_size: int = 1) -> Mesh:
    """The ``level`` isosurface of a 3D cell field by marching cubes, closed at the domain
    faces (the field is padded with one layer of its minimum). Vertices are in the frame's
    length unit, cell ``(i, j, k)`` having its centre at ``origin + (i + ½) Δ``."""
    from skimage.measure import marching_cubes

    a = np.asarray(frame.fields[field], dtype=float)
    lo, hi = float(a.min()), float(a.max())
    if not lo < level < hi:
        return Mesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))
    padded = np.pad(a, 1, mode="constant", constant_values=min(lo, level - 1.0))
    dx = np.asarray(frame.spacing, dtype=float)
    verts, faces, _normals, _vals = marching_cubes(padded, level, spacing=tuple(dx), step_size=step_size,
                                                   allow_degenerate=False)
    origin = np.asarray(frame.origin or (0.0,) * 3, dtype=float)
    verts = verts - 0.5 * dx + origin  # padded index 1 is cell 0, centre at ½ Δ
    # wound so that the right-hand normal points out (to lower values), as shading expects
    return Mesh(verts, np.ascontiguousarray(faces[:, ::-1], dtype=np.int64))


def boundary_indicator(grain_id: np.ndarray) -> np.ndarray:
    """1.0 on the grain-boundary cells inside the domain (``grain_id == 0`` away from the
    domain faces, which carry 0 as well), else 0.0."""
    gb = (np.asarray(grain_id) == 0).astype(float)
    inner = np.zeros_like(gb)
    inner[1:-1, 1:-1, 1:-1] = gb[1:-1, 1:-1, 1:-1]
    return inner


def nearest_plate_ids(frame: GridFrame, points: np.ndarray, n_grains: int) -> np.ndarray:
    """The ``grain_id`` of the plate cell nearest to each point (plate ids are above
    ``n_grains``); -1 where the frame has no plate cell."""
    from scipy.ndimage import distance_transform_edt

    ids = np.asarray(frame.fields["grain_id"]).astype(np.int64)
    plate = ids > n_grains
    if not plate.any():
        return np.full(len(points), -1, dtype=np.int64)
    _, nearest = distance_transform_edt(~plate, return_indices=True)
    origin = np.asarray(frame.origin or (0.0,) * 3, dtype=float)
    cell = np.floor((points - origin) / np.asarray(frame.spacing, dtype=float)).astype(np.int64)
    cell = np.clip(cell, 0, np.array(ids.shape) - 1)
    near = tuple(nearest[d][cell[:, 0], cell[:, 1], cell[:, 2]] for d in range(3))
    return ids[near]


# ----------------------------------------------------------------------------------------
def _read_table(run_dir: Path) -> tuple[dict[int, dict[str, int]], str]:
    """The plate table of a run, ``{plate_id: {column: value}}``, and what a plate is
    called ("plate" or "sub-unit"); empty if the run wrote none."""
    for name, word in (("subunits.csv", "sub-unit"), ("plates.csv", "plate")):
        p = run_dir / name
        if p.is_file():
            with p.open(newline="") as f:
                rows = list(csv.DictReader(f))
            cols = [c for c in COLOUR_COLUMNS.values() if rows and c in rows[0]]
            return {int(r["plate_id"]): {c: int(float(r[c])) for c in cols} for r in rows}, word
    return {}, "plate"


def _n_grains(run_dir: Path, grain_id: np.ndarray) -> int:
    from ..config import read_toml

    case = run_dir / "case.toml"
    if case.is_file():
        n = read_toml(case).get("microstructure", {}).get("grains")
        if n is not None:
            return int(n)
    return int(np.asarray(grain_id).max())  # no plates known: every id is a grain


@dataclass
class RunFrame:
    """One output of a run, with what the renderer needs to name and colour it."""

    run_dir: Path
    frame: GridFrame
    step: int
    time: float
    time_unit: str
    table: dict[int, dict[str, int]]
    plate_word: str
    n_grains: int

    def colourings(self) -> list[str]:
        """The ``--colour-by`` choices this run supports."""
        if "grain_id" not in self.frame.fields:
            return []
        cols = set(next(iter(self.table.values()), {})) | {"plate_id"}
        return [k for k, c in COLOUR_COLUMNS.items() if c in cols and k != "subunit"]


def open_run(run_dir, step: int | None = None) -> RunFrame:
    """The output of ``run_dir`` at ``step`` (default: the last), checked to be a 3D grid."""
    import json

    run_dir = Path(run_dir)
    files = list_outputs(run_dir)
    if not files:
        raise RenderError(f"{run_dir}: no outputs (fields/*.h5); is it the --out DIR of a run?")
    if files[0].parent.name != "fields":
        raise RenderError(f"{run_dir}: a particle run; render draws grid runs, use `mesosteel plot {run_dir}`")
    path = files[-1]
    if step is not None:
        match = [f for f in files if int(f.stem.split("_")[-1]) == step]
        if not match:
            raise RenderError(f"--step {step}: no output at that step; outputs are at steps "
                              + ", ".join(str(int(f.stem.split("_")[-1])) for f in files))
        path = match[0]
    frame, st, time = load_frame(path)
    if len(frame.shape) != 3:
        raise RenderError(f"{run_dir}: a 2D run; render draws 3D grids, use `mesosteel plot {run_dir}` for 2D")
    summary = run_dir / "summary.json"
    s = json.loads(summary.read_text()) if summary.is_file() else {}
    table, word = _read_table(run_dir)
    n = _n_grains(run_dir, frame.fields["grain_id"]) if "grain_id" in frame.fields else 0
    return RunFrame(run_dir, frame, st, time, s.get("time_unit", ""), table, word, n)


# ----------------------------------------------------------------------------------------
def _palette(n: int) -> np.ndarray:
    """``n`` distinct RGBA colours (matplotlib's qualitative tables, cycled)."""
    import matplotlib

    base = np.vstack([matplotlib.colormaps[c](np.arange(20)) for c in ("tab20", "tab20b")])
    # the saturated half of tab20 first; not its greys (14, 15), the grain boundaries' colour
    order = np.r_[0:14:2, 16:20:2, 1:14:2, 17:20:2, 20:40]
    return base[order][np.arange(n) % len(order)]


def _light(elev: float, azim: float):
    """A light above and to the left of the viewer (matplotlib's azimuth counts clockwise
    from +y, the view's anticlockwise from +x)."""
    from matplotlib.colors import LightSource

    return LightSource(azdeg=90.0 - (azim + 40.0), altdeg=min(elev + 35.0, 85.0))


def _draw_box(ax, shape) -> None:
    nx, ny, nz = shape
    for a in (0, nx):
        for b in (0, ny):
            ax.plot([a, a], [b, b], [0, nz], color="0.6", lw=0.6)
    for a in (0, nx):
        for c in (0, nz):
            ax.plot([a, a], [0, ny], [c, c], color="0.6", lw=0.6)
    for b in (0, ny):
        for c in (0, nz):
            ax.plot([0, nx], [b, b], [c, c], color="0.6", lw=0.6)


def face_values(rf: RunFrame, mesh: Mesh, colour_by: str) -> np.ndarray:
    """The value of ``colour_by`` (a :data:`COLOUR_COLUMNS` key) on each face of ``mesh``:
    from the plate nearest to the face, through the plate table (-1: unknown)."""
    ids = nearest_plate_ids(rf.frame, mesh.centroids(), rf.n_grains)
    col = COLOUR_COLUMNS[colour_by]
    if col == "plate_id":
        return ids
    lookup = {pid: row.get(col, -1) for pid, row in rf.table.items()}
    return np.array([lookup.get(int(i), -1) for i in ids], dtype=np.int64)


def render_isosurface(path: Path, rf: RunFrame, colour_by: str | None, *, field: str = "phi",
                      level: float = 0.5, elev: float = 25.0, azim: float = -60.0,
                      slice_plane: tuple[int, int] | None = None, dpi: int = 120) -> tuple[Path, Mesh]:
    """One PNG of the ``level`` isosurface of ``field``, faces coloured by ``colour_by``
    (None: one colour), the interior grain boundaries translucent grey, the domain box and,
    if given, the outline of the slice ``(axis, index)``. Returns the path and the mesh."""
    from matplotlib.patches import Patch
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    plt = _plt()
    frame = rf.frame
    shape = frame.shape
    step_size = max(1, max(shape) // 128)  # about 128 cells across at most: seconds to draw
    mesh = isosurface(frame, field, level, step_size=step_size)
    dx = np.asarray(frame.spacing, dtype=float)
    origin = np.asarray(frame.origin or (0.0,) * 3, dtype=float)
    tris = (mesh.verts[mesh.faces] - origin) / dx  # in cells

    legend = []
    if colour_by is not None and len(mesh.faces):
        vals = face_values(rf, mesh, colour_by)
        uniq = np.unique(vals)
        colours = _palette(len(uniq))
        colours[uniq == -1] = (0.55, 0.55, 0.55, 1.0)
        face_rgba = colours[np.searchsorted(uniq, vals)]
        word = rf.plate_word if COLOUR_COLUMNS[colour_by] == "plate_id" else _LABELS[COLOUR_COLUMNS[colour_by]]
        shown = [u for u in uniq if u != -1]
        legend = [Patch(color=colours[np.searchsorted(uniq, u)], label=f"{word} {u}") for u in shown[:24]]
        if len(shown) > 24:
            legend.append(Patch(color="white", label=f"... {len(shown) - 24} more"))
    else:
        face_rgba = np.tile(np.array([[0.85, 0.45, 0.2, 1.0]]), (len(mesh.faces), 1))

    polys, rgba = [tris], [face_rgba]
    if "grain_id" in frame.fields and rf.n_grains > 1:
        from scipy.ndimage import gaussian_filter

        # the one-cell boundary layer, smoothed over a cell: a smooth sheet instead of a staircase
        smooth = gaussian_filter(boundary_indicator(frame.fields["grain_id"]), 1.0)
        gb = GridFrame(fields={"gb": smooth}, spacing=frame.spacing, origin=frame.origin,
                       length_unit=frame.length_unit)
        gmesh = isosurface(gb, "gb", 0.2, step_size=step_size)
        if len(gmesh.faces):
            polys.append((gmesh.verts[gmesh.faces] - origin) / dx)
            rgba.append(np.tile(np.array([[0.5, 0.5, 0.55, 0.12]]), (len(gmesh.faces), 1)))
            legend.append(Patch(color=(0.5, 0.5, 0.55, 0.4), label="grain boundary"))

    fig = plt.figure(figsize=(8.0, 6.4), dpi=dpi)
    fig.patch.set_facecolor(_BACKGROUND)
    ax = fig.add_subplot(projection="3d", computed_zorder=False)
    allp = np.concatenate(polys) if polys else np.zeros((0, 3, 3))
    if len(allp):
        face = np.concatenate(rgba)
        coll = Poly3DCollection(allp, facecolors=face, edgecolors=face, linewidths=0.0, shade=True,
                                lightsource=_light(elev, azim))
        ax.add_collection3d(coll)
    _draw_box(ax, shape)
    if slice_plane is not None:
        axis, index = slice_plane
        c = index + 0.5
        corners = {0: [(c, 0, 0), (c, shape[1], 0), (c, shape[1], shape[2]), (c, 0, shape[2])],
                   1: [(0, c, 0), (shape[0], c, 0), (shape[0], c, shape[2]), (0, c, shape[2])],
                   2: [(0, 0, c), (shape[0], 0, c), (shape[0], shape[1], c), (0, shape[1], c)]}[axis]
        q = np.array(corners + corners[:1], dtype=float)
        ax.plot(q[:, 0], q[:, 1], q[:, 2], color="k", lw=0.8, ls="--")
        legend.append(plt.Line2D([], [], color="k", lw=0.8, ls="--", label=f"carbon slice {'xyz'[axis]} = {index}"))
    ax.set_xlim(0, shape[0])
    ax.set_ylim(0, shape[1])
    ax.set_zlim(0, shape[2])
    ax.set_box_aspect(shape)
    ax.view_init(elev=elev, azim=azim)
    for name, setter in zip("xyz", (ax.set_xlabel, ax.set_ylabel, ax.set_zlabel)):
        setter(f"{name} [cells]")
    unit = frame.length_unit
    cell = f"Δx = {dx[0]:.3g} {unit}" if unit != "grid" else "grid units"
    named = rf.plate_word if colour_by == "plate" else colour_by
    what = f"{field} = {level:g}" + (f", coloured by {named}" if colour_by else "")
    tu = f" {rf.time_unit}" if rf.time_unit else ""
    ax.set_title(f"{what}\nstep {rf.step}, t = {rf.time:.4g}{tu}, {shape[0]}×{shape[1]}×{shape[2]} cells, {cell}",
                 fontsize=9)
    ncol = 1 if len(legend) <= 13 else 2
    if legend:
        ax.legend(handles=legend, loc="upper left", bbox_to_anchor=(1.06, 1.0), fontsize=7, frameon=False, ncol=ncol)
    fig.subplots_adjust(left=0.0, right=(0.78 if ncol == 1 else 0.66) if legend else 0.98, bottom=0.02, top=0.92)
    with atomic_write(path) as tmp:
        fig.savefig(tmp, format="png", facecolor=fig.get_facecolor())
    plt.close(fig)
    return Path(path), mesh


def densest_plane(phi: np.ndarray, axis: int = 2, level: float = 0.5) -> int:
    """The index of the plane normal to ``axis`` with the most cells above ``level`` (the
    mid-plane when none is)."""
    count = (np.asarray(phi) > level).sum(axis=tuple(d for d in range(3) if d != axis))
    return int(np.argmax(count)) if count.any() else phi.shape[axis] // 2


def render_slice(path: Path, rf: RunFrame, field: str, axis: int, index: int, *, level_field: str = "phi",
                 level: float = 0.5, dpi: int = 120) -> Path:
    """A PNG of ``field`` on the plane ``axis = index`` with a colour bar, the
    ``level_field = level`` contour (black) and the grain boundaries (white)."""
    from matplotlib.patches import Patch

    plt = _plt()
    frame = rf.frame
    take = lambda a: np.take(np.asarray(a, dtype=float), index, axis=axis)  # noqa: E731
    sl = take(frame.fields[field])
    u, v = [d for d in range(3) if d != axis]
    fig, ax = plt.subplots(figsize=(5.6, 4.6), dpi=dpi)
    ext = [0, sl.shape[0], 0, sl.shape[1]]
    im = ax.imshow(sl.T, origin="lower", extent=ext, cmap="viridis", interpolation="nearest")
    xs, ys = np.arange(sl.shape[0]) + 0.5, np.arange(sl.shape[1]) + 0.5
    handles = []
    if level_field in frame.fields:
        lv = take(frame.fields[level_field])
        if lv.min() < level < lv.max():
            ax.contour(xs, ys, lv.T, levels=[level], colors="k", linewidths=0.8)
            handles.append(plt.Line2D([], [], color="k", lw=0.8, label=f"{level_field} = {level:g}"))
    if "grain_id" in frame.fields and rf.n_grains > 1:
        gb = take(boundary_indicator(frame.fields["grain_id"]))
        if gb.any():
            ax.imshow(np.ma.masked_equal(gb, 0.0).T, origin="lower", extent=ext, cmap="gray_r", vmin=0, vmax=4,
                      alpha=0.7, interpolation="nearest")
            handles.append(Patch(color="0.8", label="grain boundary"))
    unit = frame.units.get(field, "")
    fig.colorbar(im, ax=ax, label=field + (f" [{unit}]" if unit else ""))
    ax.set_xlabel(f"{'xyz'[u]} [cells]")
    ax.set_ylabel(f"{'xyz'[v]} [cells]")
    if handles:
        leg = ax.legend(handles=handles, loc="upper right", fontsize=7, framealpha=0.6)
        leg.get_frame().set_facecolor("0.7")
    tu = f" {rf.time_unit}" if rf.time_unit else ""
    ax.set_title(f"{field} on {'xyz'[axis]} = {index}, step {rf.step}, t = {rf.time:.4g}{tu}", fontsize=9)
    fig.tight_layout()
    with atomic_write(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return Path(path)


def parse_slice(text: str | None, shape, phi: np.ndarray | None) -> tuple[int, int]:
    """``"z"``, ``"y=12"`` ... as ``(axis, index)``; no index: the plane with the most
    φ > 0.5 cells."""
    text = (text or "z").strip().lower()
    name, _, idx = text.partition("=")
    if name not in ("x", "y", "z"):
        raise RenderError(f"--slice {text}: give an axis x, y or z, optionally =INDEX (e.g. z=16)")
    axis = "xyz".index(name)
    if not idx:
        return axis, densest_plane(phi, axis) if phi is not None else shape[axis] // 2
    try:
        index = int(idx)
    except ValueError:
        raise RenderError(f"--slice {text}: the index must be an integer (e.g. z=16)") from None
    if not 0 <= index < shape[axis]:
        raise RenderError(f"--slice {text}: index out of the grid (0..{shape[axis] - 1})")
    return axis, index


def render_run(run_dir, *, step: int | None = None, colour_by: str | None = None, out=None,
               elev: float = 25.0, azim: float = -60.0, field: str = "phi", level: float = 0.5,
               slice_spec: str | None = None, carbon: str = "c", dpi: int = 120) -> list[Path]:
    """Write the 3D pictures of one output of ``run_dir`` into ``out`` (default
    ``DIR/render/``): ``FIELD_COLOUR_STEP.png`` per colouring (``colour_by``: a
    :data:`COLOUR_COLUMNS` key, ``"all"``, or None for the run's first: sheaf for bainite,
    variant for martensite) and, where the run has carbon, ``c_slice_STEP.png``."""
    rf = open_run(run_dir, step)
    frame = rf.frame
    if field not in frame.fields:
        raise RenderError(f"--field {field}: not in this run's outputs; choose one of {', '.join(frame.fields)}")
    choices = rf.colourings()
    colour_by = "plate" if colour_by == "subunit" else colour_by
    if colour_by is None:
        wanted = [next(c for c in ("sheaf", "variant", "plate") if c in choices)] if choices else [None]
    elif colour_by == "all":
        wanted = choices or [None]
    elif colour_by == "none":
        wanted = [None]
    elif colour_by not in choices:
        have = ", ".join(choices + ["none"]) if choices else "none (this run carries no plate ids)"
        raise RenderError(f"--colour-by {colour_by}: not available for this run; choose one of {have}")
    else:
        wanted = [colour_by]
    folder = Path(out) if out else rf.run_dir / "render"
    has_c = carbon in frame.fields
    plane = parse_slice(slice_spec, frame.shape, frame.fields.get("phi")) if has_c else None
    written = []
    for cb in wanted:
        p, _ = render_isosurface(folder / f"{field}_{cb or 'plain'}_{rf.step:08d}.png", rf, cb, field=field,
                                 level=level, elev=elev, azim=azim, slice_plane=plane, dpi=dpi)
        written.append(p)
    if has_c:
        written.append(render_slice(folder / f"{carbon}_slice_{rf.step:08d}.png", rf, carbon, *plane, dpi=dpi))
    return written


# ----------------------------------------------------------------------------------------
def _cmd_render(args) -> int:
    paths = render_run(args.dir, step=args.step, colour_by=args.colour_by, out=args.out, elev=args.elev,
                       azim=args.azim, field=args.field, level=args.level, slice_spec=args.slice, dpi=args.dpi)
    for p in paths:
        print(f"wrote {p}")
    return 0


def register(subparsers) -> None:
    """``mesosteel render DIR``."""
    r = subparsers.add_parser("render", help="3D pictures of a 3D grid run: the phi = 0.5 isosurface coloured by "
                                             "variant/plate/sheaf/grain, grain boundaries, a carbon slice (PNG)")
    r.add_argument("dir", help="a run directory (serial, distributed or restarted)")
    r.add_argument("--step", type=int, help="which output (default: the last)")
    r.add_argument("--colour-by", "--color-by", dest="colour_by",
                   choices=sorted(COLOUR_COLUMNS) + ["all", "none"],
                   help="colour the isosurface by this id (default: sheaf for bainite, variant for martensite; "
                        "all: one picture each)")
    r.add_argument("--out", help="output folder (default DIR/render/)")
    r.add_argument("--elev", type=float, default=25.0, help="view elevation [degrees]")
    r.add_argument("--azim", type=float, default=-60.0, help="view azimuth [degrees]")
    r.add_argument("--field", default="phi", help="field of the isosurface (default phi)")
    r.add_argument("--level", type=float, default=0.5, help="isosurface level (default 0.5)")
    r.add_argument("--slice", metavar="AXIS[=INDEX]",
                   help="carbon slice plane, e.g. z or z=16 (default: the z plane with the most phi > 0.5)")
    r.add_argument("--dpi", type=int, default=120, help="resolution of the PNGs (default 120)")
    r.set_defaults(func=_cmd_render)
