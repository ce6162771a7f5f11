"""Bad input through the CLI: one line naming the problem and the fix, exit 2, nothing
run or written (case files, overrides, --ranks, --restart)."""
from __future__ import annotations

import math

import pytest
import tomli_w

import mesosteel
from mesosteel import cli


def _one_line(capsys):
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


@pytest.fixture
def case_file(tmp_path, small_ch):
    p = tmp_path / "case.toml"
    p.write_text(tomli_w.dumps(small_ch))
    return p


def test_binary_file_as_case(tmp_path, capsys):
    p = tmp_path / "blob.toml"
    p.write_bytes(bytes(range(256)) * 4)
    assert cli.main(["validate", str(p)]) == 2
    assert "not a text file" in _one_line(capsys)


def test_directory_as_case(tmp_path, capsys):
    assert cli.main(["run", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "is a directory, not a case file" in _one_line(capsys)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("override, key", [
    ("cahn_hilliard.mobility=inf", "cahn_hilliard.mobility"),
    ("grid.spacing=inf", "grid.spacing"),
    ("initial.value=nan", "initial.value"),
    ("cahn_hilliard.kappa=-inf", "cahn_hilliard.kappa"),
])
@pytest.mark.parametrize("command", ["validate", "run"])
def test_non_finite_numbers_are_refused(case_file, tmp_path, capsys, override, key, command):
    extra = ["--out", str(tmp_path / "o"), "--no-progress"] if command == "run" else []
    assert cli.main([command, str(case_file), "--set", override] + extra) == 2
    line = _one_line(capsys)
    assert key in line and "finite" in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("case, override, key", [
    ("sph_bubble_hysing", "fluids.liquid.c0_m_s=inf", "c0_m_s"),
    ("sph_bubble_hysing", "surface_tension.sigma_N_m=inf", "sigma_N_m"),
    ("bainite_two_sheaves", "nucleation.seeds=[{position=[nan,0.3,0.5],variant=1}]", "position"),
])
def test_non_finite_numbers_in_shipped_cases(capsys, case, override, key):
    assert cli.main(["validate", case, "--set", override]) == 2
    line = _one_line(capsys)
    assert key in line and "finite" in line


def test_a_boolean_is_not_a_step_count(case_file, capsys):
    assert cli.main(["validate", str(case_file), "--set", "run.steps=true"]) == 2
    assert "run.steps" in _one_line(capsys)


def test_huge_particle_count_refused_naming_memory(capsys):
    block = '[{fluid="water",lo_m=[0.0,0.0],hi_m=[1.0,1.0],spacing_m=1e-5,density_kg_m3=1000.0}]'
    assert cli.main(["validate", "sph_dam_collapse", "--set", f"block={block}"]) == 2
    line = _one_line(capsys)
    assert "block.spacing_m" in line and "GiB" in line and "memory" in line


@pytest.mark.parametrize("n", ["0", "-1"])
def test_ranks_below_one(case_file, capsys, n):
    assert cli.main(["run", str(case_file), "--ranks", n]) == 2
    assert "--ranks" in _one_line(capsys)


def test_non_distributed_model_refused_before_mpiexec(monkeypatch, tmp_path, capsys):
    def no_launch(args):
        raise AssertionError("mpiexec must not start")

    monkeypatch.setattr(cli, "_launch_ranks", no_launch)
    assert cli.main(["run", "vdw_drop_vacuum", "--ranks", "2", "--out", str(tmp_path / "o")]) == 2
    assert "does not run distributed" in _one_line(capsys)
    assert not (tmp_path / "o").exists()


def test_restart_with_a_case_or_a_shape_change(tmp_path, small_ch, case_file, capsys):
    out = tmp_path / "run"
    mesosteel.run(small_ch, out=out, steps=20, progress=False)
    before = sorted(p.name for p in out.rglob("*"))
    assert cli.main(["run", str(case_file), "--restart", str(out)]) == 2
    assert "not both" in _one_line(capsys)
    assert cli.main(["run", "--restart", str(out), "--set", "grid.shape=[8,8]", "--steps", "40"]) == 2
    assert "grid.shape" in _one_line(capsys)
    assert sorted(p.name for p in out.rglob("*")) == before  # nothing written
    assert cli.main(["run", "--restart", str(out), "--set", "run.output_every=10", "--steps", "40",
                     "--no-progress"]) == 0
