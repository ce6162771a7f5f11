"""Registry of models: case-file name → implementing class (imported lazily).

A model is a subclass of :class:`mesosteel.model.Model` with a ``Config`` class attribute
(its case-file schema). Add an entry here to make it runnable from case files; the tests
parametrise over this table.
"""
from __future__ import annotations

import importlib

MODELS: dict[str, str] = {
    "allen_cahn": "mesosteel.pf.allen_cahn:AllenCahn",
    "cahn_hilliard": "mesosteel.pf.cahn_hilliard:CahnHilliard",
    "martensite": "mesosteel.pf.martensite:Martensite",
    "sph": "mesosteel.sph.model:SPH",
    "sph_vdw": "mesosteel.sph.vdw:VdwSPH",
    "solidification": "mesosteel.pf.solidification:Solidification",
    "bainite": "mesosteel.pf.bainite:Bainite",
    "solidification_flow": "mesosteel.couple.model:SolidificationFlow",
}


def get_model_class(name: str):
    """Import and return the model class registered under ``name``."""
    module, _, attr = MODELS[name].partition(":")
    return getattr(importlib.import_module(module), attr)
