"""Helpers shared by the martensite tests (a module with a unique name, not a conftest)."""
from mesosteel.config import load_case
from mesosteel.registry import get_model_class

#: Euler angles (rad) of the first austenite grain of App. D Fig. 6
THESIS_EULER_1 = [0.298854, 0.811461, 0.646287]
THESIS_EULER_2 = [0.292141, 0.408522, 0.477327]


def make_model(data: dict, overrides=None):
    base = {"model": "martensite", "name": "test"}
    base.update(data)
    case = load_case(base, overrides)
    return get_model_class("martensite")(case)


def single_plate(n=40, variant=1, euler=(0.0, 0.0, 0.0), **pf):
    """One plate from the App. D seed at the centre of an n^3 single crystal."""
    return make_model({
        "grid": {"shape": [n, n, n]},
        "material": {"shear_modulus_Pa": 72e9},
        "phase_field": pf,
        "microstructure": {"orientations": [list(euler)]},
        "nucleation": {"seeds": [{"position": [(n - 1) / 2] * 3, "variant": variant}]},
    })
