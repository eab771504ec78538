"""Built-in NNM systems and the name -> system registry used by ``pistones nnm``.

``make_system(name, overrides, params_path)``: ``overrides`` maps keys to values; a key with a
dot (``nes.k_t``) is a parameter-set key (only for the systems built from the parameter set),
a key without one (``k3``) is a parameter of the built-in system. Unknown keys raise
:class:`pistones.models.ParameterError`.
"""
from __future__ import annotations

import dataclasses
import math

from pistones.models.params import ParameterError, load_params

from pistones.nnm.systems.benchmarks import Duffing, Kerschen2DOF, Pendulum
from pistones.nnm.systems.piston import GroundedPendulum, PistonNES, hertz_linear_stiffness

#: CLI name -> (class, built from the parameter set?)
SYSTEMS = {
    "duffing": (Duffing, False),
    "pendulum": (Pendulum, False),
    "kerschen2dof": (Kerschen2DOF, False),
    "grounded-pendulum": (GroundedPendulum, True),
    "piston": (PistonNES, True),
}


def make_system(name: str, overrides=None, params_path=None):
    """Build a system by its CLI name with ``{key: value}`` overrides (strings or numbers)."""
    if name not in SYSTEMS:
        raise ParameterError(f"unknown system {name!r} (choose from {', '.join(SYSTEMS)})")
    cls, uses_params = SYSTEMS[name]
    overrides = dict(overrides or {})
    own_fields = {f.name for f in dataclasses.fields(cls)} - {"params"}
    own, grouped = {}, {}
    for key, value in overrides.items():
        if "." in key:
            if not uses_params:
                raise ParameterError(f"{key!r}: system {name!r} is not built from the parameter set "
                                     f"(its parameters: {', '.join(sorted(own_fields)) or 'none'})")
            grouped[key] = value
        elif key in own_fields:
            try:
                own[key] = float(value)
            except ValueError:
                raise ParameterError(f"{key} = {value!r}: not a number") from None
            if not math.isfinite(own[key]):
                raise ParameterError(f"{key} = {value!r}: must be finite")
        else:
            raise ParameterError(f"unknown parameter {key!r} for system {name!r} "
                                 f"(its own parameters: {', '.join(sorted(own_fields)) or 'none'}"
                                 f"{'; or group.key of the parameter set' if uses_params else ''})")
    if params_path is not None and not uses_params:
        raise ParameterError(f"system {name!r} does not use a parameter file")
    try:
        if uses_params:
            return cls(params=load_params(params_path, overrides=grouped), **own)
        return cls(**own)
    except ValueError as exc:
        if isinstance(exc, ParameterError):
            raise
        raise ParameterError(str(exc)) from None


__all__ = ["SYSTEMS", "make_system", "Duffing", "Pendulum", "Kerschen2DOF", "GroundedPendulum", "PistonNES",
           "hertz_linear_stiffness"]
