"""pistones.models: the physics, each piece once (docs/model.md s.1-s.4, s.8).

:mod:`.params` holds the parameter set (frozen, validated dataclasses read from TOML, with
units and sources; the shipped set ``crf450-estimate``), :mod:`.kinematics` the exact
slider-crank, :mod:`.pressure` the cylinder pressure (Wiebe model or measured trace) and the
gas force, :mod:`.laws` the contact and torsion force laws with their derivatives and
energies, :mod:`.skirt` the skirt geometry (pin and tilt, corner penetrations, contact
resultants), :mod:`.equations` the one numba-compiled equations-of-motion kernel that the
direct ODE and the NNM piston system call, and :mod:`.energy` the exact energy of the
engine-stopped model. :mod:`.components` holds the Exudyn building blocks and
``piston_2dof.py`` / ``piston_nes.py`` are the model scripts users copy and edit. The
compiled modules (:mod:`.pressure`, :mod:`.equations`) and the Exudyn components load on
first use, so that reading parameters imports neither numba nor Exudyn.
"""
from __future__ import annotations

import importlib

from pistones.models.jitcache import configure as _configure_jit_cache

_configure_jit_cache()   # numba's cache folder follows the compiled sources (models/jitcache.py)

from pistones.models.energy import lateral_coordinates, model_energy
from pistones.models.kinematics import slider_crank
from pistones.models.laws import (hertz_energy, hertz_force, hertz_force_derivatives, torsion_energy, torsion_torque,
                                  torsion_torque_derivatives)
from pistones.models.params import (DEFAULT_SET, FIELD_UNITS, GROUPS, ParamInfo, ParameterError, Params,
                                    default_param_file, default_params, load_params, parse_overrides)
from pistones.models.skirt import contact_resultants, corner_from_pin, corner_penetrations, pin_and_tilt

#: public names of the compiled modules -> module that defines them (loaded on first use)
_LAZY = {
    **dict.fromkeys([
        "PressureTable", "cylinder_volume", "gas_force", "read_pressure_csv", "wiebe_heat_rate", "wiebe_pressure",
        "TABLE_STEP_DEG",
    ], ".pressure"),
    **dict.fromkeys(["pack_params", "N_PARAM", "N_OUT"], ".equations"),
}

__all__ = [
    "DEFAULT_SET", "FIELD_UNITS", "GROUPS", "ParamInfo", "ParameterError", "Params",
    "default_param_file", "default_params", "load_params", "parse_overrides",
    "slider_crank",
    "hertz_force", "hertz_force_derivatives", "hertz_energy",
    "torsion_torque", "torsion_torque_derivatives", "torsion_energy",
    "pin_and_tilt", "corner_from_pin", "corner_penetrations", "contact_resultants",
    "lateral_coordinates", "model_energy",
    *_LAZY,
]


def __getattr__(name):
    # PEP 562: the compiled modules import numba and scipy; load them when first asked for.
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
