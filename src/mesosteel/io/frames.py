"""HDF5 files of one output time (grid fields or particles) and their XDMF time series.

Grid datasets are stored transposed, shape ``(nz, ny, nx)`` (x varies fastest), which is
the layout XDMF/VTK expect; :func:`read_frame` transposes back to ``[i, j, k]``.
Particle files hold ``positions`` (N, 3; z = 0 in 2D) and one dataset per attribute.
"""
from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from ..model import GridFrame, ParticleFrame
from .atomic import atomic_h5, atomic_write_text


def frame_kind(frame) -> str:
    return "fields" if isinstance(frame, GridFrame) else "particles"


def write_frame(path: Path, frame: GridFrame | ParticleFrame, step: int, time: float) -> None:
    """Write one output time atomically."""
    with atomic_h5(path) as f:
        f.attrs["step"] = step
        f.attrs["time"] = time
        f.attrs["length_unit"] = frame.length_unit
        if isinstance(frame, GridFrame):
            f.attrs["kind"] = "fields"
            f.attrs["spacing"] = np.asarray(frame.spacing, dtype=float)
            origin = frame.origin or (0.0,) * len(frame.spacing)
            f.attrs["origin"] = np.asarray(origin, dtype=float)
            for name, arr in frame.fields.items():
                d = f.create_dataset(name, data=np.ascontiguousarray(np.asarray(arr).T))
                if name in frame.units:
                    d.attrs["unit"] = frame.units[name]
        else:
            f.attrs["kind"] = "particles"
            pos = np.asarray(frame.positions, dtype=float)
            f.attrs["dim"] = pos.shape[1]
            pos3 = np.zeros((pos.shape[0], 3))
            pos3[:, : pos.shape[1]] = pos
            f.create_dataset("positions", data=pos3)
            for name, arr in frame.attributes.items():
                a = np.asarray(arr)
                if a.ndim == 2 and a.shape[1] < 3:
                    a3 = np.zeros((a.shape[0], 3), dtype=a.dtype)
                    a3[:, : a.shape[1]] = a
                    a = a3
                d = f.create_dataset(name, data=a)
                if name in frame.units:
                    d.attrs["unit"] = frame.units[name]


def read_frame(path: Path) -> dict:
    """Read an output file back: ``{"step", "time", "fields" or "positions"/"attributes"}``;
    grid arrays indexed ``[i, j(, k)]``."""
    out: dict = {}
    with h5py.File(path, "r") as f:
        out["step"] = int(f.attrs["step"])
        out["time"] = float(f.attrs["time"])
        if f.attrs["kind"] == "fields":
            out["spacing"] = tuple(f.attrs["spacing"])
            out["fields"] = {k: f[k][...].T for k in f.keys()}
        else:
            dim = int(f.attrs["dim"])
            out["positions"] = f["positions"][:, :dim]
            out["attributes"] = {k: f[k][...] for k in f.keys() if k != "positions"}
    return out


def load_frame(path: Path):
    """Read an output file back as a ``(GridFrame | ParticleFrame, step, time)`` triple."""
    with h5py.File(path, "r") as f:
        step, time, unit = int(f.attrs["step"]), float(f.attrs["time"]), str(f.attrs["length_unit"])
        units = {k: str(f[k].attrs["unit"]) for k in f.keys() if "unit" in f[k].attrs}
        if f.attrs["kind"] == "fields":
            frame = GridFrame(fields={k: f[k][...].T for k in f.keys()}, spacing=tuple(f.attrs["spacing"]),
                              origin=tuple(f.attrs["origin"]), length_unit=unit, units=units)
        else:
            dim = int(f.attrs["dim"])
            attrs = {}
            for k in f.keys():
                if k == "positions":
                    continue
                a = f[k][...]
                attrs[k] = a[:, :dim] if a.ndim == 2 else a
            frame = ParticleFrame(positions=f["positions"][:, :dim], attributes=attrs, length_unit=unit, units=units)
    return frame, step, time


def list_outputs(run_dir: Path) -> list[Path]:
    """The output files of a run directory, in step order (fields or particles)."""
    run_dir = Path(run_dir)
    files = sorted((run_dir / "fields").glob("fields_*.h5")) or sorted((run_dir / "particles").glob("particles_*.h5"))
    return files


def _xdmf_type(arr: np.ndarray) -> tuple[str, int]:
    if arr.dtype.kind == "f":
        return "Float", arr.dtype.itemsize
    if arr.dtype.kind in "iu":
        return ("Int" if arr.dtype.kind == "i" else "UInt"), arr.dtype.itemsize
    raise TypeError(f"cannot describe dtype {arr.dtype} in XDMF")


#: the XDMF block of each HDF5 file described so far, by (file, its modification time and
#: size, relpath, time): a run rewrites its series at every output, and reading every
#: earlier file again made a run's outputs cost O(outputs²)
_BLOCKS: dict[tuple, str] = {}
_BLOCKS_MAX = 65536


def _block(base: Path, rel: str, time: float) -> str:
    fn = base / rel
    st = fn.stat()
    key = (str(fn.resolve()), st.st_ino, st.st_mtime_ns, st.st_size, rel, float(time))
    xml = _BLOCKS.get(key)
    if xml is None:
        with h5py.File(fn, "r") as f:
            xml = _grid_xml(f, rel, time) if f.attrs["kind"] == "fields" else _particles_xml(f, rel, time)
        if len(_BLOCKS) >= _BLOCKS_MAX:
            _BLOCKS.clear()
        _BLOCKS[key] = xml
    return xml


def write_xdmf(path: Path, entries: list[tuple[int, float, str]]) -> None:
    """Write the XDMF time series of the HDF5 files ``entries`` = [(step, time, relpath)].

    The structure of each file is read from the file itself (once: a file's block is kept
    while the file is unchanged).
    """
    base = path.parent
    body = "\n".join(_block(base, rel, time) for _, time, rel in entries)
    text = (
        '<?xml version="1.0" ?>\n'
        '<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>\n'
        '<Xdmf Version="3.0">\n  <Domain>\n'
        '    <Grid Name="TimeSeries" GridType="Collection" CollectionType="Temporal">\n'
        f"{body}\n"
        "    </Grid>\n  </Domain>\n</Xdmf>\n"
    )
    atomic_write_text(path, text)


def _attr_xml(f, name: str, rel: str, center: str, n_lead: tuple[int, ...]) -> str:
    d = f[name]
    typ, prec = _xdmf_type(d)
    shape = d.shape if len(d.shape) >= len(n_lead) else tuple(n_lead)
    kind = "Scalar" if len(shape) == len(n_lead) else ("Vector" if shape[-1] == 3 else "Tensor")
    dims = " ".join(str(s) for s in shape)
    return (
        f'        <Attribute Name="{name}" AttributeType="{kind}" Center="{center}">\n'
        f'          <DataItem Dimensions="{dims}" NumberType="{typ}" Precision="{prec}" Format="HDF">{rel}:/{name}</DataItem>\n'
        "        </Attribute>"
    )


def _grid_xml(f, rel: str, time: float) -> str:
    spacing = list(f.attrs["spacing"])
    origin = list(f.attrs["origin"])
    names = [k for k in f.keys()]
    shape = f[names[0]].shape  # (nz, ny, nx) or (ny, nx)
    if len(shape) == 2:
        # a 2D grid is written as a 3D grid one cell thick: readers (VTK, ParaView) then
        # keep x and y as they are (they place a 2DCoRectMesh in the y-z plane)
        shape = (1,) + tuple(shape)
        spacing = spacing + [spacing[0]]
        origin = origin + [0.0]
    ndims = " ".join(str(s + 1) for s in shape)  # one node per cell corner; fields are cell data
    rev_sp = " ".join(repr(float(s)) for s in reversed(spacing))
    rev_or = " ".join(repr(float(o)) for o in reversed(origin))
    attrs = "\n".join(_attr_xml(f, n, rel, "Cell", shape) for n in names)
    return (
        f'      <Grid Name="step{int(f.attrs["step"])}" GridType="Uniform">\n'
        f'        <Time Value="{float(time)!r}"/>\n'
        f'        <Topology TopologyType="3DCoRectMesh" Dimensions="{ndims}"/>\n'
        '        <Geometry GeometryType="ORIGIN_DXDYDZ">\n'
        f'          <DataItem Dimensions="3" NumberType="Float" Precision="8" Format="XML">{rev_or}</DataItem>\n'
        f'          <DataItem Dimensions="3" NumberType="Float" Precision="8" Format="XML">{rev_sp}</DataItem>\n'
        "        </Geometry>\n"
        f"{attrs}\n"
        "      </Grid>"
    )


def _particles_xml(f, rel: str, time: float) -> str:
    n = f["positions"].shape[0]
    names = [k for k in f.keys() if k != "positions"]
    attrs = "\n".join(_attr_xml(f, k, rel, "Node", (n,)) for k in names)
    return (
        f'      <Grid Name="step{int(f.attrs["step"])}" GridType="Uniform">\n'
        f'        <Time Value="{float(time)!r}"/>\n'
        f'        <Topology TopologyType="Polyvertex" NumberOfElements="{n}" NodesPerElement="1"/>\n'
        '        <Geometry GeometryType="XYZ">\n'
        f'          <DataItem Dimensions="{n} 3" NumberType="Float" Precision="8" Format="HDF">{rel}:/positions</DataItem>\n'
        "        </Geometry>\n"
        f"{attrs}\n"
        "      </Grid>"
    )
