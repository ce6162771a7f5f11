"""Bad input gets one clear line naming the key, the value and the fix; exit code 2."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from mesosteel.config import apply_overrides, load_case, parse_value
from mesosteel.errors import CaseError


def _err(data, overrides=None) -> str:
    with pytest.raises(CaseError) as info:
        load_case(data, overrides)
    msg = str(info.value)
    assert "\n" not in msg
    return msg


def test_valid_case_has_defaults(small_ch):
    cfg = load_case(small_ch)
    assert cfg.run.steps == 60 and cfg.run.dt_safety == 0.9 and cfg.grid.shape == [24, 20]


def test_unknown_key_names_key_and_allowed(small_ch):
    small_ch["grid"]["shap"] = [3, 3]
    msg = _err(small_ch)
    assert "unknown key 'grid.shap'" in msg and "shape" in msg


def test_wrong_type_names_key_value_and_unit(small_ch):
    small_ch["run"]["dt"] = "1 ms"
    msg = _err(small_ch)
    assert "run.dt = '1 ms'" in msg and "valid number" in msg


def test_out_of_range(small_ch):
    small_ch["cahn_hilliard"]["mobility"] = -1.0
    msg = _err(small_ch)
    assert "cahn_hilliard.mobility = -1.0" in msg and "greater than 0" in msg


def test_missing_section(small_ch):
    del small_ch["grid"]
    assert "missing key 'grid'" in _err(small_ch)


def test_missing_and_unknown_model(small_ch):
    del small_ch["model"]
    assert "missing key 'model'" in _err(small_ch)
    small_ch["model"] = "lattice_boltzmann"
    assert "unknown model" in _err(small_ch)


def test_bad_grid_shape(small_ch):
    small_ch["grid"]["shape"] = [0, 4]
    assert "grid.shape" in _err(small_ch)


def test_fixed_boundary_needs_values(small_ch):
    small_ch["model"] = "allen_cahn"
    del small_ch["cahn_hilliard"]
    small_ch["grid"]["boundary"] = {"x": "fixed"}
    assert "fixed_values.x" in _err(small_ch)


def test_overrides_parse_toml_values(small_ch):
    assert parse_value("3") == 3 and parse_value("[1, 2]") == [1, 2] and parse_value("abc") == "abc"
    d = apply_overrides(small_ch, ["run.steps=7", "grid.spacing=0.5"])
    assert d["run"]["steps"] == 7 and d["grid"]["spacing"] == 0.5 and small_ch["run"]["steps"] == 60
    assert "unknown key 'run.stepz'" in _err(small_ch, ["run.stepz=3"])


def test_unstable_dt_is_an_error_naming_the_limit(small_ch):
    from mesosteel.pf.cahn_hilliard import CahnHilliard

    small_ch["run"]["dt"] = 1.0
    with pytest.raises(CaseError, match=r"run.dt = 1 exceeds the explicit stability limit"):
        CahnHilliard(load_case(small_ch))


def test_grid_too_large_for_memory(small_ch):
    from mesosteel.pf.cahn_hilliard import CahnHilliard

    small_ch["grid"]["shape"] = [20000, 20000, 20000]
    with pytest.raises(CaseError, match=r"grid.shape: the state needs .* GiB"):
        CahnHilliard(load_case(small_ch))


def test_cli_bad_case_one_line_exit_2(tmp_path):
    case = tmp_path / "bad.toml"
    case.write_text(textwrap.dedent("""
        model = "cahn_hilliard"
        [grid]
        shape = [8, 8]
        spacing = "two"
    """))
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "mesosteel.cli", "run", str(case), "--out", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "grid.spacing = 'two'" in lines[0] and "Traceback" not in p.stderr
    assert not out.exists()  # nothing written for bad input


def test_cli_invalid_toml(tmp_path):
    case = tmp_path / "bad.toml"
    case.write_text("model = \n")
    p = subprocess.run([sys.executable, "-m", "mesosteel.cli", "validate", str(case)], capture_output=True, text=True)
    assert p.returncode == 2 and "not valid TOML" in p.stderr
