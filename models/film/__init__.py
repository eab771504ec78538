"""The lubricated skirt: film geometry, Reynolds solver, Greenwood-Tripp asperities, skirt loads.

See docs/lubrication.md. The integrators call :func:`skirt_film_loads` (compiled) with the
vector of :func:`pack_film_params` and the work array of :func:`film_work`;
:func:`skirt_film` is the Python entry that keeps the pressure and film fields.
"""
from .asperity import (LAMBDA_FIT_MAX, asperity_pressure_coefficient, gt_f2, gt_f2_scalar, gt_f52,
                       gt_f52_scalar, gt_integral, reduced_modulus)
from .geometry import film_slope, film_squeeze_rate, film_thickness, min_film_thickness
from .reynolds import lcp_residual, reynolds_coefficients, solve_reynolds
from .skirt import (N_FP, N_OUT, OUT_NAMES, OUT_UNITS, SIDES, SkirtFilmResult, film_work,
                    pack_film_params, skirt_film, skirt_film_loads)

__all__ = [
    "LAMBDA_FIT_MAX", "asperity_pressure_coefficient", "gt_f2", "gt_f2_scalar", "gt_f52",
    "gt_f52_scalar", "gt_integral", "reduced_modulus",
    "film_slope", "film_squeeze_rate", "film_thickness", "min_film_thickness",
    "lcp_residual", "reynolds_coefficients", "solve_reynolds",
    "N_FP", "N_OUT", "OUT_NAMES", "OUT_UNITS", "SIDES", "SkirtFilmResult", "film_work",
    "pack_film_params", "skirt_film", "skirt_film_loads",
]
