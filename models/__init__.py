"""pistones.models: parameters, engine excitation, physical laws and the model components."""
from pistones.models.params import (DEFAULT_SET, FIELD_UNITS, GROUPS, ParamInfo, ParameterError, Params,
                     default_params, load_params, parse_overrides)
from pistones.models.pressure import PressureTable, gas_force, read_pressure_csv, wiebe_pressure
from pistones.models.kinematics import slider_crank

__all__ = [
    "DEFAULT_SET", "FIELD_UNITS", "GROUPS", "ParamInfo", "ParameterError", "Params",
    "default_params", "load_params", "parse_overrides",
    "PressureTable", "gas_force", "read_pressure_csv", "slider_crank", "wiebe_pressure",
]
