"""Helpers shared by the bainite tests (a unique module name, unlike conftest)."""
from mesosteel.config import load_case
from mesosteel.registry import get_model_class


def make_model(data: dict, overrides=None):
    base = {"model": "bainite", "name": "test"}
    base.update(data)
    return get_model_class("bainite")(load_case(base, overrides))


def single_subunit(n=32, boundary="noflux", **extra):
    """One sub-unit at the centre of an n^3 crystal, 400 °C, x = 0.0111 (thesis §3.4)."""
    data = {
        "grid": {"shape": [n, n, n]},
        "material": {"temperature_K": 673.15, "carbon_mole_fraction": 0.0111, "shear_modulus_Pa": 67e9,
                     "molar_volume_m3": 1.0e-6},
        "carbon": {"diffusivity_ferrite_m2_s": 2e-6, "diffusivity_austenite_m2_s": 2e-7, "boundary": boundary},
        "phase_field": {"gradient_bound": 0.1},          # as cases/bainite_single_subunit.toml
        "microstructure": {"orientations": [[0.0, 0.0, 0.0]]},
        "nucleation": {"seeds": [{"position": [(n - 1) / 2] * 3, "variant": 1}]},
    }
    for k, v in extra.items():
        data.setdefault(k, {}).update(v)
    return make_model(data)


