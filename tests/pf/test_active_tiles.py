"""The active-tile update of the martensite and bainite models is the dense update, bit for
bit: every shipped martensite and bainite case (its documented small variant) gives the same
fields and tables with and without tiles, also when the state is written to from outside
between steps and across a checkpoint restart; and the tile bookkeeping itself (the
neighbourhood of a changed tile, outside writes, halo planes) on hand-made flags.

The 2-rank runs are in ``tests/parallel/test_mpi_active_tiles.py``.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import mesosteel
from mesosteel.config import load_case
from mesosteel.io.frames import read_frame
from mesosteel.pf.tiles import ActiveTiles
from mesosteel.registry import get_model_class

ROOT = Path(__file__).resolve().parents[2]
CASES = sorted(p for p in (ROOT / "cases").glob("*.toml") if p.stem.startswith(("martensite_", "bainite_")))
FIELDS = ("phi", "ids", "dforce", "c", "labels", "base_ids")
#: cases whose small variant fills every tile at once (24 nuclei in 48 x 36 x 24 cells): run
#: at twice the size, so that the comparison includes skipped tiles
LARGER = {name: {"grid.shape": [96, 72, 48]} for name in ("martensite_24_variants", "martensite_24_variants_stress")}
#: the superbainite's many nuclei on 16^3 (64 tiles of 4^3) reach every tile: its own 32^3
LARGER["bainite_superbainite"] = {"grid.shape": [32, 32, 32]}


def small_overrides(path: Path) -> dict:
    """The overrides of the case header's "Small variant for tests" line."""
    m = re.search(r"Small variant for tests:(.*)", path.read_text())
    assert m, path.name
    out = {}
    for item in re.findall(r"--set (\S+)", m.group(1)):
        k, v = item.split("=", 1)
        out[k] = eval(v)  # numbers and lists of numbers only
    return out


def _model(path, tiled: bool, extra=None):
    ov = small_overrides(path)
    ov.update({"phase_field.active_tiles": tiled, "phase_field.tile_cells": 4})
    ov.update(extra or {})
    case = load_case(path, ov)
    return get_model_class(case.model)(case), case


def _advance(model, steps, chunk=7, poke=None):
    """Advance in chunks (each ``advance`` call resumes the tile flags), optionally writing
    into the state between two chunks with ``poke(model)``."""
    done = 0
    while done < steps:
        n = min(chunk, steps - done)
        model.advance(n)
        done += n
        if poke is not None and done == chunk:
            poke(model)


def assert_same_state(a, b):
    for name in FIELDS:
        if hasattr(a, name):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
    for name in a._TABLES:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    for k, v in a.record.table(a._SERIES).items():
        assert np.array_equal(v, b.record.table(b._SERIES)[k], equal_nan=True), k
    assert (a.step, a.time, a.n_plates) == (b.step, b.time, b.n_plates)


def test_every_plate_case_is_covered():
    names = {p.stem for p in CASES}
    assert {"martensite_single_plate", "martensite_two_grains", "bainite_two_grains", "bainite_two_sheaves",
            "bainite_appendix_e"} <= names
    assert len(CASES) >= 13


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.stem)
def test_tiled_update_is_the_dense_update(path):
    dense, case = _model(path, False, LARGER.get(path.stem))
    tiled, _ = _model(path, True, LARGER.get(path.stem))
    steps = case.run.steps
    _advance(dense, steps)
    _advance(tiled, steps)
    assert_same_state(dense, tiled)
    assert tiled.n_plates >= 1  # something grew: the comparison is not of two empty grids
    T = tiled.tiles
    # tiles were skipped: the test compares a sparse update, not a dense one in disguise
    # (the 24-variant cases fill most tiles within their 20 steps: 92 % updated)
    assert T.tile_updates < 0.95 * T.refreshes * T.n_tiles, (T.tile_updates, T.refreshes, T.n_tiles)


@pytest.mark.parametrize("name", ["martensite_two_grains", "bainite_two_sheaves"])
def test_tiles_that_do_not_divide_the_grid(name):
    """Partial tiles at the far faces (30 x 37 x 26 cells, 8^3 tiles)."""
    path = ROOT / "cases" / f"{name}.toml"
    extra = {"grid.shape": [30, 37, 26], "phase_field.tile_cells": 8}
    dense, case = _model(path, False, extra)
    tiled, _ = _model(path, True, extra)
    _advance(dense, case.run.steps)
    _advance(tiled, case.run.steps)
    assert_same_state(dense, tiled)


@pytest.mark.parametrize("name", ["martensite_single_plate", "bainite_two_sheaves"])
def test_outside_write_between_steps_is_seen(name):
    """A write into φ far from any plate between two ``advance`` calls (as a user or a test
    may do) is updated as in the dense model: the tiles of the write become active."""
    path = ROOT / "cases" / f"{name}.toml"

    def poke(m):
        inner = m.grid.interior(m.phi)
        inner[1:4, 1:4, 1:4] = 0.3  # austenite cells: relaxes back (they are not plate cells)
        cell = tuple(n // 2 for n in m.grid.shape)
        ids = m.grid.interior(m.ids)
        plate = m.n_grains + 1
        assert (ids == plate).any()
        inner[cell] = max(inner[cell], 0.9) if ids[cell] == plate else inner[cell]

    dense, case = _model(path, False)
    tiled, _ = _model(path, True)
    steps = min(case.run.steps, 60)
    _advance(dense, steps, poke=poke)
    _advance(tiled, steps, poke=poke)
    assert_same_state(dense, tiled)


@pytest.mark.parametrize("name", ["martensite_two_grains", "bainite_two_grains"])
def test_restart_of_a_tiled_run_gives_the_dense_bits(tmp_path, name):
    path = ROOT / "cases" / f"{name}.toml"
    ov = {f"{k}": v for k, v in small_overrides(path).items()}
    steps = ov["run.steps"]
    common = dict(ov, **{"run.output_every": steps // 2, "run.checkpoint_every": steps // 2, "run.previews": "none",
                         "phase_field.tile_cells": 4})
    mesosteel.run(str(path), out=tmp_path / "dense", overrides=dict(common, **{"phase_field.active_tiles": False}),
                  progress=False)
    part = tmp_path / "tiled"
    mesosteel.run(str(path), out=part, overrides=dict(common, **{"run.steps": steps // 2}), progress=False)
    mesosteel.run(restart=part, overrides={"run.steps": steps}, progress=False)
    a = read_frame(sorted((tmp_path / "dense" / "fields").glob("*.h5"))[-1])["fields"]
    b = read_frame(sorted((part / "fields").glob("*.h5"))[-1])["fields"]
    assert set(a) == set(b)
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    for table in ("diagnostics.csv", "plates.csv" if "martensite" in name else "subunits.csv"):
        assert (tmp_path / "dense" / table).read_text() == (part / table).read_text(), table


# --- the bookkeeping ------------------------------------------------------------------


def test_changed_tile_activates_its_neighbourhood():
    T = ActiveTiles((32, 32, 32), 8)
    assert T.nt == (4, 4, 4)
    T.refresh()  # first step: everything
    assert T.tiles.size == 64
    T.refresh()  # nothing changed: nothing to do
    assert T.tiles.size == 0
    T.changed[0, 1, 3] = 1
    got = {tuple(int(v) for v in np.unravel_index(t, T.nt)) for t in T.refresh()}
    want = {(i, j, k) for i in (0, 1) for j in (0, 1, 2) for k in (2, 3)}
    assert got == want


def test_periodic_axes_wrap_the_neighbourhood():
    T = ActiveTiles((32, 16, 16), 8, wrap=(True, False, False))
    T.refresh()
    T.changed[0, 0, 0] = 1
    got = {tuple(int(v) for v in np.unravel_index(t, T.nt)) for t in T.refresh()}
    assert (3, 0, 0) in got and (3, 1, 1) in got and len(got) == 3 * 2 * 2


def test_marks_and_buffer_differences():
    T = ActiveTiles((20, 20, 20), 8)  # 3 tiles per axis, the last one partial
    T.refresh()
    T.mark_box((17, 0, 9), (19, 3, 10))
    assert np.argwhere(T.changed).tolist() == [[2, 0, 1]]
    T.refresh()
    mask = np.zeros((20, 20, 20), dtype=bool)
    mask[5, 19, 0] = True
    T.mark_mask(mask)
    assert np.argwhere(T.changed).tolist() == [[0, 2, 0]]
    T.refresh()
    a = np.zeros((22, 22, 22))
    b = a.copy()
    b[9, 1, 20] = 1.0  # interior cell (8, 0, 19): tile (1, 0, 2)
    b[0, 5, 5] = 1.0   # a ghost: not a tile's business
    T.mark_differences([(a, b)])
    assert np.argwhere(T.changed).tolist() == [[1, 0, 2]]


def test_halo_tiles_follow_the_changed_halo_plane():
    T = ActiveTiles((16, 24, 24), 8)
    T.refresh()
    T.refresh()
    a = np.zeros((18, 26, 26))
    first = T.halo_tiles({"phi": a}, 0)  # no plane seen before: the whole layer
    assert first.size == 9
    assert T.halo_tiles({"phi": a}, 0).size == 0  # unchanged plane: nothing
    a[0, 24, 1] = 0.5  # halo cell next to interior (j, k) = (23, 0): column tile (2, 0)
    got = {tuple(int(v) for v in np.unravel_index(t, T.nt)) for t in T.halo_tiles({"phi": a}, 0)}
    assert got == {(0, 1, 0), (0, 1, 1), (0, 2, 0), (0, 2, 1)}
    a[17, 1, 1] = 0.5  # the other side
    got = {tuple(int(v) for v in np.unravel_index(t, T.nt)) for t in T.halo_tiles({"phi": a}, 1)}
    assert (1, 0, 0) in got and len(got) == 9  # first sight of that plane: the whole layer


def test_split_flags_step_phi_only_next_to_phi_changes_and_growing_tiles():
    """With split flags (bainite) a tile where only carbon changed activates its
    neighbourhood for carbon, but φ is stepped only next to a φ change or a growing tile;
    the carbon potential (pointwise) only on the changed tiles themselves."""
    T = ActiveTiles((32, 32, 32), 8, split=True)
    T.refresh()  # first step: everything, for both fields
    assert T.tiles.size == T.phi_tiles.size == T.changed_tiles.size == 64
    T.growing[...] = 0
    T.refresh()
    assert T.tiles.size == T.phi_tiles.size == T.changed_tiles.size == 0
    T.growing[3, 3, 3] = 1  # a growing sub-unit in the far corner
    T.changed[0, 0, 0] = 1  # carbon moved in the near corner
    T.refresh()
    assert T.changed_tiles.tolist() == [0]
    assert T.tiles.size == 8 and T.phi_tiles.size == 0  # carbon only, far from growth
    T.changed[2, 2, 2] = 1  # carbon moved next to the growing tile
    T.refresh()
    assert T.tiles.size == 27
    got = {tuple(int(v) for v in np.unravel_index(t, T.nt)) for t in T.phi_tiles}
    assert got == {(i, j, k) for i in (2, 3) for j in (2, 3) for k in (2, 3)}
    T.changed_phi[0, 0, 0] = 1  # φ changed: its whole neighbourhood steps φ
    T.refresh()
    assert T.tiles.size == T.phi_tiles.size == 8 and T.changed_tiles.tolist() == [0]
    T.mark_box((30, 30, 30), (31, 31, 31))  # an outside write counts for both fields
    T.refresh()
    assert T.phi_tiles.size == 8 and np.ravel_multi_index((3, 3, 3), T.nt) in T.phi_tiles


def test_bainite_skips_phi_where_only_carbon_moves():
    """On the two-grain case's small variant, extended until the carbon has spread, φ is
    stepped on fewer tiles than carbon, and the result is the dense bits."""
    path = ROOT / "cases" / "bainite_two_grains.toml"
    extra = {"run.steps": 200}
    dense, case = _model(path, False, extra)
    tiled, _ = _model(path, True, extra)
    _advance(dense, 200, chunk=50)
    _advance(tiled, 200, chunk=50)
    assert_same_state(dense, tiled)
    T = tiled.tiles
    assert T.phi_tile_updates < 0.9 * T.tile_updates, (T.phi_tile_updates, T.tile_updates)
    # every tile that holds a cell of a growing sub-unit is flagged growing (the flags may
    # keep a stopped one until φ is stepped there again), and not every tile is
    ids = tiled.grid.interior(tiled.ids)
    cell = (ids > tiled.n_grains) & (tiled.active[ids] == 1)
    s = T.size
    want = cell.reshape(T.nt[0], s, T.nt[1], s, T.nt[2], s).any(axis=(1, 3, 5))
    assert want.any() and not (want & (T.growing == 0)).any()
    assert T.growing.sum() < 0.5 * T.n_tiles, T.growing.sum()


def _plate_rows(model, size):
    """Cells in z-rows of ``size``-aligned tiles that hold one plate id: the rows that
    :func:`mesosteel.pf.plate_cell.plate_row_step` takes."""
    ids = model.grid.interior(model.ids)
    n = 0
    for ka in range(0, ids.shape[2] - size + 1, size):
        row = ids[:, :, ka:ka + size]
        n += int(((row == row[:, :, :1]).all(axis=2) & (row[:, :, 0] > model.n_grains)).sum()) * size
    return n


@pytest.mark.parametrize("stencil", ["isotropic", "central"])
def test_plate_rows_of_16_cells_give_the_dense_bits(stencil):
    """With 16³ tiles a z-row of 16 cells inside one plate runs as one row loop (which LLVM
    vectorises) instead of cell by cell: the same bits as the dense update, for both
    stencils. The single plate's grain is filled with the plate (φ near its interior value,
    as after growth) between two steps, so that a fifth of the cells lie in such rows (the
    z-faces are boundary cells: the rows k = 16..31 of the 34 interior planes)."""
    path = ROOT / "cases" / "martensite_single_plate.toml"
    extra = {"grid.shape": [24, 24, 34], "run.steps": 30, "phase_field.stencil": stencil}

    def fill(m):
        ids, phi = m.grid.interior(m.ids), m.grid.interior(m.phi)
        plate = m.n_grains + 1
        box = np.zeros(ids.shape, bool)
        box[4:20, 4:20, :] = True
        box &= ids == 1
        x = np.linspace(0.0, 6.0, ids.size).reshape(ids.shape)
        ids[box] = plate
        phi[box] = 0.99 + 0.005 * np.sin(7.0 * x[box])

    dense, case = _model(path, False, extra)
    tiled, _ = _model(path, True, {**extra, "phase_field.tile_cells": 16})
    _advance(dense, case.run.steps, chunk=5, poke=fill)
    _advance(tiled, case.run.steps, chunk=5, poke=fill)
    assert_same_state(dense, tiled)
    assert _plate_rows(tiled, 16) >= 16**3, _plate_rows(tiled, 16)
