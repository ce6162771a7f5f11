"""Every shipped martensite case loads, and its small variant (the overrides its header
documents) runs a few steps."""
import re
from pathlib import Path

import numpy as np
import pytest

from mesosteel.config import load_case
from mesosteel.registry import get_model_class

CASES = sorted((Path(__file__).resolve().parents[2] / "cases").glob("martensite_*.toml"))


def small_overrides(path):
    text = path.read_text()
    m = re.search(r"Small variant for tests:(.*)", text)
    assert m, f"{path.name}: header lacks 'Small variant for tests: --set ...'"
    return re.findall(r"--set (\S+)", m.group(1))


def test_cases_exist():
    names = {p.stem for p in CASES}
    assert {"martensite_single_plate", "martensite_24_variants", "martensite_boundary_nuclei",
            "martensite_two_grains", "martensite_stress_biaxial", "martensite_24_variants_stress"} <= names


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.stem)
def test_case_small_variant_runs(path):
    case = load_case(path, small_overrides(path))
    model = get_model_class(case.model)(case)
    model.advance(min(case.run.steps, 20))
    model.check()
    assert model.n_plates >= 1
    assert np.isfinite(model.frame().fields["phi"]).all()
    s = model.summary()
    assert s["n_plates"] == model.n_plates


def test_stress_cases_aspect_ratio():
    # App. D Fig. 11 cases 2 and 3: c/a = 0.0576 (printed to 3 digits); case 1: 0.0452
    for name, expect in (("martensite_stress_biaxial", 0.0576), ("martensite_stress_hydrostatic", 0.0576),
                         ("martensite_stress_none", 0.0452)):
        path = [p for p in CASES if p.stem == name][0]
        case = load_case(path, small_overrides(path))
        m = get_model_class("martensite")(case)
        assert round(m.plate_aspect[0], 4) == expect
