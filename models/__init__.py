"""pistones.models: parameters, engine excitation, physical laws and the model components."""
from .params import (DEFAULT_SET, FIELD_UNITS, GROUPS, ParamInfo, ParameterError, Params,
                     default_params, load_params, parse_overrides)
from .engine import PressureTable, gas_force, read_pressure_csv, slider_crank, wiebe_pressure

__all__ = [
    "DEFAULT_SET", "FIELD_UNITS", "GROUPS", "ParamInfo", "ParameterError", "Params",
    "default_params", "load_params", "parse_overrides",
    "PressureTable", "gas_force", "read_pressure_csv", "slider_crank", "wiebe_pressure",
]
