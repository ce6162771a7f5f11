"""Every shipped bainite case loads, and its small variant (the overrides its header
documents) runs a few steps conserving carbon."""
import re
from pathlib import Path

import numpy as np
import pytest

from mesosteel.config import load_case
from mesosteel.registry import get_model_class

CASES = sorted((Path(__file__).resolve().parents[2] / "cases").glob("bainite_*.toml"))


def small_overrides(path):
    text = path.read_text()
    m = re.search(r"Small variant for tests:(.*)", text)
    assert m, f"{path.name}: header lacks 'Small variant for tests: --set ...'"
    return re.findall(r"--set (\S+)", m.group(1))


def test_cases_exist():
    names = {p.stem for p in CASES}
    assert {"bainite_single_subunit", "bainite_appendix_e", "bainite_two_grains", "bainite_two_sheaves",
            "bainite_incomplete_reaction"} <= names


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.stem)
def test_case_small_variant_runs_and_conserves_carbon(path):
    case = load_case(path, small_overrides(path))
    model = get_model_class(case.model)(case)
    c0 = model.total_carbon()
    model.advance(min(case.run.steps, 25))
    model.check()
    assert model.n_plates >= 1
    # flux form: the sum of c changes by round-off only (25 steps x <= 36^3 terms)
    assert abs(model.total_carbon() / c0 - 1.0) < 1e-10
    fr = model.frame()
    assert {"phi", "c", "grain_id", "driving_force"} <= set(fr.fields)
    s = model.summary()
    assert s["x_mean"] == pytest.approx(float(np.mean(fr.fields["c"])), rel=1e-10)
