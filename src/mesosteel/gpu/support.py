"""What the CUDA backend implements, checked against a case before anything is built.

A case whose physics the CUDA path does not implement is refused with one line naming
the key (a :class:`~mesosteel.errors.CaseError`, exit 2) before step 1 and before any
device work: a GPU run is the CPU physics or a refusal, never other physics. The table
in ``docs/gpu.md`` lists the same rules. No CUDA import here: the check runs on machines
without a GPU or numba-cuda.
"""
from __future__ import annotations

from ..errors import CaseError


def _sph_unsupported(case) -> list[tuple[str, str]]:
    """(key, what is missing) for every SPH feature of ``case`` the device path lacks."""
    s = case.sph
    out = []
    if s.density == "number_density":
        out.append(("sph.density = \"number_density\"", "the multiphase number-density form (Eqs 4.41-4.46)"))
    for name, f in case.fluids.items():
        if f.viscosity_Pa_s > 0 or f.bulk_viscosity_Pa_s > 0:
            key = "viscosity_Pa_s" if f.viscosity_Pa_s > 0 else "bulk_viscosity_Pa_s"
            out.append((f"fluids.{name}.{key}", "the viscous stress of Eq. 4.15"))
        if f.conductivity_W_mK > 0:
            out.append((f"fluids.{name}.conductivity_W_mK",
                        "the entropy balance of heat conduction (Eq. 4.75; the device conducts heat but does not "
                        "track the entropy)"))
    if case.surface_tension is not None:
        out.append(("surface_tension", "surface tension (Hu & Adams 2006)"))
    for i, b in enumerate(case.block):
        if b.kind == "rigid":
            out.append((f"block[{i}].kind = \"rigid\"", "rigid bodies"))
            break
    if case.contact is not None:
        out.append(("contact", "rigid-body contact"))
    if case.stirring is not None:
        out.append(("stirring", "the stirring body force"))
    if s.max_speed_m_s is not None:
        out.append(("sph.max_speed_m_s", "the speed cap (§4.3 step 7)"))
    return out


#: model name -> function listing the (key, missing feature) pairs of a case
_CHECKS = {"sph": _sph_unsupported}


def unsupported(case) -> list[tuple[str, str]]:
    """The features of a validated ``case`` that its CUDA model does not implement."""
    check = _CHECKS.get(case.model)
    return check(case) if check else []


def require_supported(case) -> None:
    """Raise :class:`CaseError` naming the first key of ``case`` the CUDA path lacks."""
    missing = unsupported(case)
    if missing:
        key, what = missing[0]
        more = f" (also: {', '.join(k for k, _ in missing[1:])})" if len(missing) > 1 else ""
        raise CaseError(f"run.backend = 'cuda': {key} needs {what}, which the CUDA backend does not implement"
                        f"{more}; use run.backend = 'cpu'")
