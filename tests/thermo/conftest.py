"""Fixtures of the thermodynamics tests."""
from __future__ import annotations

import os

import pytest


@pytest.fixture(scope="session")
def thermo_cache(tmp_path_factory):
    """A fresh user cache (``MESOSTEEL_CACHE``) shared by the tests of one pytest run: kernel
    templates are derived from the TDB once, as on a user's first run."""
    old = os.environ.get("MESOSTEEL_CACHE")
    os.environ["MESOSTEEL_CACHE"] = str(tmp_path_factory.mktemp("mesosteel-cache"))
    yield os.environ["MESOSTEEL_CACHE"]
    if old is None:
        os.environ.pop("MESOSTEEL_CACHE")
    else:
        os.environ["MESOSTEEL_CACHE"] = old
