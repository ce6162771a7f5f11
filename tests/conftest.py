"""Shared fixtures: small case dicts for fast runs."""
from __future__ import annotations

import copy

import pytest


SMALL_CH = {
    "model": "cahn_hilliard",
    "name": "small_ch",
    "description": "small spinodal decomposition for tests",
    "run": {"steps": 60, "output_every": 20, "checkpoint_every": 20, "check_every": 10, "seed": 3, "previews": "none"},
    "grid": {"shape": [24, 20], "spacing": 1.0, "boundary": "periodic"},
    "cahn_hilliard": {"mobility": 5.0, "kappa": 2.0, "well": {"height": 5.0, "a": 0.3, "b": 0.7}},
    "initial": {"type": "noise", "value": 0.5, "amplitude": 0.05},
}


@pytest.fixture
def small_ch():
    return copy.deepcopy(SMALL_CH)
