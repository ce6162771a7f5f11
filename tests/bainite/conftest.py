import pytest

from bainite_helpers import single_subunit


@pytest.fixture(scope="module")
def grown_subunit():
    """The small single-sub-unit case after 300 steps (shared by several tests)."""
    m = single_subunit(32)
    m.advance(300)
    return m
