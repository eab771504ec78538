"""The NES design space of the search (``pistones optimise``, docs/optimise.md s.2).

The design variables (mass ratio ``epsilon`` %, ``k_t`` Nm/rad^3, ``c_t`` Nms/rad and
optionally the pendulum length ``L_t`` m) with their bounds and the resolution proposals are
rounded to (:attr:`Variable.decimals`), and the room the bore leaves a swinging pendulum
(:func:`pendulum_room`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from pistones.models.params import ParameterError, Params


@dataclass(frozen=True)
class Variable:
    """One design variable.

    Attributes
    ----------
    key : str
        Parameter key it sets (``"nes.mass_ratio"``, ``"nes.k_t"``, ``"nes.c_t"``, ``"nes.length"``).
    name : str
        Short name (column of ``pareto.csv``).
    lower, upper : float
        Bounds (the parameter's unit); ``lower == upper`` fixes the variable.
    decimals : int
        Proposals are rounded to this many decimals (the resolution of the search).
    """

    key: str
    name: str
    lower: float
    upper: float
    decimals: int

    def __post_init__(self):
        if not (math.isfinite(self.lower) and math.isfinite(self.upper)):
            raise ParameterError(f"{self.name} range {self.lower}:{self.upper}: values must be finite")
        if self.upper < self.lower:
            raise ParameterError(f"{self.name} range {self.lower}:{self.upper}: upper bound below lower bound")

    @property
    def fixed(self) -> bool:
        """Whether the variable is fixed (``lower == upper``): set on every design, not searched."""
        return self.lower == self.upper


#: default rounding of each variable: 0.001 %, 0.001 Nm/rad^3, 1e-6 Nms/rad, 0.01 mm
DECIMALS = {"nes.mass_ratio": 3, "nes.k_t": 3, "nes.c_t": 6, "nes.length": 5}
NAMES = {"nes.mass_ratio": "epsilon", "nes.k_t": "k_t", "nes.c_t": "c_t", "nes.length": "length"}
UNITS = {"epsilon": "%", "k_t": "Nm/rad^3", "c_t": "Nms/rad", "length": "m"}


def pendulum_room(params: Params, max_swing_deg: float = 90.0) -> float:
    """Longest pendulum that stays inside the bore while swinging up to ``max_swing_deg`` (m).

    The bob swings on a circle of radius ``L_t`` about the pin; its lateral distance from
    the cylinder axis is ``|e_p - L_t sin(gamma)| <= c + L_t sin(gamma_max)``, which must stay
    below the bore radius ``B/2``: ``L_t <= (B/2 - c) / sin(gamma_max)``. For
    ``gamma_max = 90 deg`` (any swing) this is the bore radius less the clearance, 47.98 mm
    with the default set; the paper's 50 mm needs swings below 73.6 deg. The bob is a point
    mass (docs/model.md s.4), so its size is not subtracted.

    Parameters
    ----------
    params : Params
        Uses ``engine.bore`` (m) and ``contact.clearance`` (m).
    max_swing_deg : float
        Largest pendulum angle ``|gamma|`` the design must accommodate (deg, in (0, 90]).
    """
    if not 0.0 < max_swing_deg <= 90.0:
        raise ParameterError(f"max swing {max_swing_deg!r} deg: must lie in (0, 90]")
    return (0.5 * params.engine.bore - params.contact.clearance) / math.sin(math.radians(max_swing_deg))


@dataclass(frozen=True)
class SearchSpace:
    """The design variables; fixed ones (``lower == upper``) are set but not searched."""

    variables: tuple[Variable, ...]

    @property
    def free(self) -> tuple[Variable, ...]:
        """The searched variables (not fixed), in search-vector order."""
        return tuple(v for v in self.variables if not v.fixed)

    @property
    def lower(self) -> np.ndarray:
        """Lower bounds of the free variables, shape (n_free,), in their units (%, Nm/rad^3, Nms/rad, m)."""
        return np.array([v.lower for v in self.free], dtype=float)

    @property
    def upper(self) -> np.ndarray:
        """Upper bounds of the free variables, shape (n_free,), in their units."""
        return np.array([v.upper for v in self.free], dtype=float)

    def round(self, x: np.ndarray) -> np.ndarray:
        """Round search vectors (n, n_free) to each variable's resolution, within the bounds."""
        x = np.array(x, dtype=float, ndmin=2)
        out = np.empty_like(x)
        for j, v in enumerate(self.free):
            out[:, j] = np.clip(np.round(x[:, j], v.decimals), v.lower, v.upper) + 0.0
        return out

    def values(self, x: Sequence[float]) -> dict[str, float]:
        """``{parameter key: value}`` of one search vector (fixed variables included)."""
        it = iter(x)
        return {v.key: float(v.lower) if v.fixed else float(next(it)) for v in self.variables}


def design_space(params: Params, *, mass_ratio=(5.0, 20.0), k_t=(10.0, 110.0), c_t=(0.0, 0.04),
                 length=None, max_swing_deg: float = 90.0) -> SearchSpace:
    """The NES design space of the search (defaults: the paper's grid ranges).

    Parameters
    ----------
    params : Params
        Base set; without ``length`` the pendulum length stays ``nes.length``.
    mass_ratio, k_t, c_t : (float, float)
        Bounds in %, Nm/rad^3, Nms/rad (equal bounds fix the variable).
    length : (float, float), optional
        Bounds of ``L_t`` (m); the upper one must respect :func:`pendulum_room`.
    max_swing_deg : float
        Swing the pendulum must have room for (deg), see :func:`pendulum_room`.
    """
    rng = {"nes.mass_ratio": mass_ratio, "nes.k_t": k_t, "nes.c_t": c_t}
    if mass_ratio[0] <= 0:
        raise ParameterError(f"mass ratio range {mass_ratio[0]}:{mass_ratio[1]}: must be > 0")
    for opt, name, (lo, hi) in (("--kt-range", "k_t", k_t), ("--ct-range", "c_t", c_t)):
        if lo < 0:                                    # the option and the value, not a generic complaint
            raise ParameterError(f"{opt} {lo:g}:{hi:g}: {name} must be >= 0")
    if length is not None:
        room = pendulum_room(params, max_swing_deg)
        if length[0] <= 0:
            raise ParameterError(f"pendulum length range {length[0]}:{length[1]}: must be > 0")
        if length[1] > room + 1e-12:
            raise ParameterError(f"pendulum length {length[1]:g} m does not fit the bore: a pendulum swinging up to "
                                 f"{max_swing_deg:g} deg needs L_t <= (bore/2 - clearance)/sin(swing) = {room:.5f} m")
        rng["nes.length"] = length
    variables = tuple(Variable(k, NAMES[k], float(lo), float(hi), DECIMALS[k]) for k, (lo, hi) in rng.items())
    space = SearchSpace(variables)
    if not space.free:
        raise ParameterError("every design variable is fixed (all ranges are single values): nothing to search")
    return space
