import tomllib
from pathlib import Path

import pytest

from mesosteel.config import load_case
from mesosteel.registry import get_model_class

CASES = Path(__file__).resolve().parents[2] / "cases"


def case_dict(name: str) -> dict:
    with open(CASES / f"{name}.toml", "rb") as fh:
        return tomllib.load(fh)


def build(data: dict, overrides=None):
    """SPH model from a case dict (through the registry, as the driver does)."""
    case = load_case(data, overrides=overrides)
    return get_model_class(case.model)(case)


@pytest.fixture
def make_model():
    return build
