"""`mesosteel render`: the φ = 0.5 isosurface of 3D grid runs, checked against analytic
surfaces (a sphere, a tilted oblate-spheroid plate), its colouring by the plate table, the
picture not blank, and the refusals (2D, particles, an id the run does not carry).

Area tolerance: marching cubes interpolates the level set linearly between cell centres, so
the triangulated area of a smooth closed surface differs from the exact one by O((Δx/ρ)²),
ρ the smallest radius of curvature: well under 1 % for the sizes here (sphere R = 10 cells:
−0.3 %; spheroid 14 × 14 × 4 cells: −0.7 %). 2 % leaves room for that and still fails on any
error of the scale (Δx), the padding or the origin, which change the area by tens of %.
"""
from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from PIL import Image

import mesosteel
from mesosteel.cli import main
from mesosteel.io.frames import write_frame
from mesosteel.io.render import face_values, isosurface, open_run, render_isosurface, render_run
from mesosteel.model import GridFrame, ParticleFrame

DX = 2.5e-9  # m, a cell of the martensite/bainite grids' order


def _centres(n):
    i = (np.arange(n) + 0.5) * DX
    return np.meshgrid(i, i, i, indexing="ij")


def _diffuse(signed_distance_cells, width_cells=1.5):
    """φ of a diffuse interface, 0.5 exactly where the signed distance is 0 (tanh profile)."""
    return 0.5 * (1.0 - np.tanh(signed_distance_cells / width_cells))


def _write_run(folder, fields, step=0, plates=None, grains=None):
    """A run directory with one output written through the real writer, and optionally the
    plate table and the case's grain count."""
    write_frame(folder / "fields" / f"fields_{step:08d}.h5",
                GridFrame(fields=fields, spacing=(DX,) * len(next(iter(fields.values())).shape)), step, 0.0)
    if plates:
        with (folder / "plates.csv").open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(plates[0]))
            w.writeheader()
            w.writerows(plates)
    if grains:
        (folder / "case.toml").write_text(f'model = "martensite"\n[microstructure]\ngrains = {grains}\n')
    return folder


def _coloured_fraction(png):
    """Fraction of the picture's pixels that are saturated (the surfaces; axes, labels and
    the background are grey or white)."""
    a = np.asarray(Image.open(png).convert("RGB"), dtype=float) / 255.0
    return float(((a.max(axis=2) - a.min(axis=2)) > 0.15).mean())


def _closed(mesh):
    e = np.sort(np.concatenate([mesh.faces[:, [0, 1]], mesh.faces[:, [1, 2]], mesh.faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return bool(np.all(counts == 2))


def test_sphere_area_centre_and_picture(tmp_path):
    n, R = 32, 10.0
    X, Y, Z = _centres(n)
    c = 0.5 * n * DX
    r_cells = np.sqrt((X - c) ** 2 + (Y - c) ** 2 + (Z - c) ** 2) / DX
    run = _write_run(tmp_path, {"phi": _diffuse(r_cells - R)})
    rf = open_run(run)
    png, mesh = render_isosurface(tmp_path / "sphere.png", rf, None)
    exact = 4.0 * math.pi * (R * DX) ** 2
    assert mesh.area == pytest.approx(exact, rel=0.02)
    # the surface sits where the sphere is: vertex centroid at the centre (to 0.05 cell),
    # every vertex at distance R (to 0.1 cell: linear interpolation of a curved profile)
    assert np.allclose(mesh.verts.mean(axis=0), c, atol=0.05 * DX)
    assert np.abs(np.linalg.norm(mesh.verts - c, axis=1) / DX - R).max() < 0.1
    # closed (each edge shared by two triangles) and drawn, in colour
    assert _closed(mesh)
    assert _coloured_fraction(png) > 0.02
    # through the command line: the same picture file, no carbon slice (no carbon field)
    assert main(["render", str(run), "--out", str(tmp_path / "cli")]) == 0
    assert [p.name for p in (tmp_path / "cli").iterdir()] == ["phi_plain_00000000.png"]


def test_tilted_plate_area():
    """An oblate spheroid (semi-axes 14, 14, 4 cells) rotated 35° about (1, 1, 0)."""
    n, a, b = 40, 14.0, 4.0
    X, Y, Z = _centres(n)
    c = 0.5 * n * DX
    axis = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    th = math.radians(35.0)
    rot = np.eye(3) + math.sin(th) * K + (1 - math.cos(th)) * K @ K
    p = (np.stack([X - c, Y - c, Z - c], axis=-1) / DX) @ rot  # plate frame, cells
    rho = np.sqrt((p[..., 0] / a) ** 2 + (p[..., 1] / a) ** 2 + (p[..., 2] / b) ** 2)
    mesh = isosurface(GridFrame(fields={"phi": _diffuse((rho - 1.0) * b)}, spacing=(DX,) * 3))
    e = math.sqrt(1.0 - (b / a) ** 2)
    exact = 2.0 * math.pi * (a * DX) ** 2 * (1.0 + (1.0 - e * e) / e * math.atanh(e))
    assert mesh.area == pytest.approx(exact, rel=0.02)


def test_colour_by_plate_table(tmp_path):
    """Two plates (ids 3 and 4) in two grains (ids 1, 2; boundary plane 0): every face of
    the isosurface takes the variant, plate and grain of its own plate from plates.csv."""
    n = 32
    X, Y, Z = _centres(n)
    ids = np.where(X < 0.5 * n * DX, 1.0, 2.0)
    ids[n // 2] = 0.0
    ids[0], ids[-1], ids[:, 0], ids[:, -1], ids[:, :, 0], ids[:, :, -1] = 0, 0, 0, 0, 0, 0
    phi = np.zeros((n, n, n))
    for pid, x0 in ((3, 8), (4, 24)):
        r = np.sqrt((X - x0 * DX) ** 2 + (Y - 16 * DX) ** 2 + (Z - 16 * DX) ** 2) / DX
        phi = np.maximum(phi, _diffuse(r - 5.0))
        ids[r < 7.0] = pid
    plates = [{"plate_id": 3, "parent_grain": 1, "variant": 17, "volume_cells": 500},
              {"plate_id": 4, "parent_grain": 2, "variant": 5, "volume_cells": 500}]
    run = _write_run(tmp_path, {"phi": phi, "grain_id": ids}, step=40, plates=plates, grains=2)
    rf = open_run(run)
    assert rf.n_grains == 2 and rf.colourings() == ["variant", "plate", "grain"]
    mesh = isosurface(rf.frame)
    left = mesh.centroids()[:, 0] < 0.5 * n * DX
    assert left.any() and (~left).any()
    for key, want in (("variant", (17, 5)), ("plate", (3, 4)), ("grain", (1, 2))):
        v = face_values(rf, mesh, key)
        assert np.all(v[left] == want[0]) and np.all(v[~left] == want[1])
    paths = render_run(run, colour_by="all", out=tmp_path / "pics", azim=30.0, elev=10.0)
    assert [p.name for p in paths] == [f"phi_{k}_00000040.png" for k in ("variant", "plate", "grain")]
    assert all(_coloured_fraction(p) > 0.01 for p in paths)


def test_refusals(tmp_path, capsys):
    flat = _write_run(tmp_path / "flat", {"phi": np.random.default_rng(0).random((8, 8))})
    assert main(["render", str(flat)]) == 2
    err = capsys.readouterr().err
    assert "2D run" in err and "mesosteel plot" in err and err.count("\n") == 1
    write_frame(tmp_path / "sph" / "particles" / "particles_00000000.h5",
                ParticleFrame(np.zeros((4, 3)), {"density": np.ones(4)}), 0, 0.0)
    assert main(["render", str(tmp_path / "sph")]) == 2
    assert "mesosteel plot" in capsys.readouterr().err
    cube = _write_run(tmp_path / "cube", {"phi": np.pad(np.ones((4, 4, 4)), 2)})
    assert main(["render", str(cube), "--colour-by", "sheaf"]) == 2
    assert "--colour-by sheaf" in capsys.readouterr().err
    assert main(["render", str(cube), "--step", "3"]) == 2
    assert "outputs are at steps 0" in capsys.readouterr().err


@pytest.fixture(scope="module")
def bainite_run(tmp_path_factory):
    """The shipped two-grain bainite case, small (24³, 300 steps: boundary nuclei grown into
    sub-units), run and then continued from its checkpoint (a restarted run)."""
    out = tmp_path_factory.mktemp("bainite") / "run"
    over = {"grid.shape": [24, 24, 24], "run.output_every": 150, "run.checkpoint_every": 150,
            "nucleation.boundary_every": 20, "autocatalysis.every": 100, "run.previews": "none"}
    mesosteel.run("bainite_two_grains", out=out, steps=150, overrides=over, progress=False)
    mesosteel.run(restart=out, steps=300, progress=False)
    return out


def test_render_a_restarted_bainite_run(bainite_run, tmp_path):
    paths = render_run(bainite_run, colour_by="all", out=tmp_path)
    names = [p.name for p in paths]
    assert names == [f"phi_{k}_00000300.png" for k in ("variant", "plate", "sheaf", "grain")] + ["c_slice_00000300.png"]
    assert all(_coloured_fraction(p) > 0.005 for p in paths)
    rf = open_run(bainite_run)
    assert rf.plate_word == "sub-unit" and rf.n_grains == 2
    mesh = isosurface(rf.frame)
    assert _closed(mesh)  # closed also where sub-units meet the domain faces
    # every sheaf the table has grown shows on the surface
    sheaves = set(np.unique(face_values(rf, mesh, "sheaf"))) - {-1}
    with (bainite_run / "sheaves.csv").open() as f:
        assert sheaves == {int(r["sheaf"]) for r in csv.DictReader(f)}


def test_render_bad_slice(bainite_run, tmp_path, capsys):
    assert main(["render", str(bainite_run), "--slice", "w=2", "--out", str(tmp_path)]) == 2
    assert "--slice w=2" in capsys.readouterr().err
    assert main(["render", str(bainite_run), "--slice", "x=3", "--colour-by", "none", "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c_slice_00000300.png", "phi_plain_00000300.png"]
