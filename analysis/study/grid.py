"""The design grid of a sweep: ranges and lists as the command line gives them, the grid itself.

``START:STOP:STEP`` ranges include their end (:func:`inclusive_range`, :func:`parse_range`),
lists are comma-separated (:func:`parse_list`), and every value is the decimal the user
means (:func:`clean_value`), so that the run hashes are stable. :class:`Grid` is the sorted
design grid over mass ratio, cubic stiffness and damping; :func:`paper_grid` the seed
paper's (docs/model.md s.5).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pistones.models.params import ParameterError, Params


def clean_value(v: float) -> float:
    """Grid values as the decimal the user means (0.1 + 0.2 -> 0.3), so hashes are stable."""
    return float(round(float(v), 10)) + 0.0


def inclusive_range(start: float, stop: float, step: float) -> tuple[float, ...]:
    """``start, start+step, ..., stop`` with ``stop`` included (within 1e-9 of a step)."""
    if not all(math.isfinite(x) for x in (start, stop, step)):
        raise ParameterError(f"range {start}:{stop}:{step}: values must be finite")
    if step <= 0:
        if start == stop:
            return (clean_value(start),)
        raise ParameterError(f"range {start}:{stop}:{step}: STEP must be > 0")
    if stop < start:
        raise ParameterError(f"range {start}:{stop}:{step}: STOP must not be below START")
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    from pistones.analysis.guards import check_axis_count

    check_axis_count(n, f"{start}:{stop}:{step}")     # before generating the values
    return tuple(clean_value(start + i * step) for i in range(n))


def parse_range(text: str, name: str) -> tuple[float, ...]:
    """Parse ``START:STOP:STEP`` (inclusive) or a single value."""
    parts = text.split(":")
    try:
        nums = [float(p) for p in parts]
    except ValueError:
        raise ParameterError(f"--{name} {text!r}: expected START:STOP:STEP numbers") from None
    if len(nums) == 1:
        return (clean_value(nums[0]),)
    if len(nums) != 3:
        raise ParameterError(f"--{name} {text!r}: expected START:STOP:STEP")
    try:
        return inclusive_range(*nums)
    except ParameterError as exc:               # name the option the range came from
        raise ParameterError(f"--{name} {exc}") from None


def parse_list(text: str, name: str) -> tuple[float, ...]:
    """Parse ``5,7.5,10`` (or a range ``START:STOP:STEP``)."""
    if ":" in text:
        return parse_range(text, name)
    try:
        vals = tuple(clean_value(float(p)) for p in text.split(",") if p.strip())
    except ValueError:
        raise ParameterError(f"--{name} {text!r}: expected comma-separated numbers") from None
    if not vals:
        raise ParameterError(f"--{name} {text!r}: no values")
    return vals


@dataclass(frozen=True)
class Grid:
    """The design grid (sorted, duplicates removed).

    Attributes
    ----------
    epsilon : tuple of float
        Mass ratios (%).
    k_t : tuple of float
        Cubic torsion stiffness (Nm/rad^3).
    c_t : tuple of float
        Torsion damping (Nms/rad).
    """

    epsilon: tuple[float, ...]
    k_t: tuple[float, ...]
    c_t: tuple[float, ...]

    def __post_init__(self):
        for name in ("epsilon", "k_t", "c_t"):
            vals = tuple(sorted({clean_value(v) for v in getattr(self, name)}))
            if not vals:
                raise ParameterError(f"grid {name}: no values")
            object.__setattr__(self, name, vals)
        if self.epsilon[0] <= 0:
            raise ParameterError(f"grid epsilon = {self.epsilon[0]!r}: mass ratios must be > 0")
        if self.k_t[0] < 0 or self.c_t[0] < 0:
            raise ParameterError(f"grid k_t = {self.k_t[0]!r}, c_t = {self.c_t[0]!r}: k_t and c_t must be >= 0")

    def check(self, params: Params) -> None:
        """Refuse a grid whose extreme designs ``params`` cannot take (ParameterError), before any run."""
        for e, k, c in ((self.epsilon[0], self.k_t[0], self.c_t[0]), (self.epsilon[-1], self.k_t[-1], self.c_t[-1])):
            params.with_values({"nes.mass_ratio": e, "nes.k_t": k, "nes.c_t": c}, source="grid")

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(n_epsilon, n_k_t, n_c_t)``."""
        return len(self.epsilon), len(self.k_t), len(self.c_t)

    @property
    def size(self) -> int:
        """Number of designs, the product of :attr:`shape`."""
        return int(np.prod(self.shape))

    def designs(self) -> list[tuple[float, float, float]]:
        """Every design ``(epsilon %, k_t Nm/rad^3, c_t Nms/rad)`` in grid order (epsilon slowest, c_t fastest)."""
        return [(e, k, c) for e in self.epsilon for k in self.k_t for c in self.c_t]


def paper_grid() -> Grid:
    """docs/model.md s.5: k_t 10..110 step 5 (21), c_t 0..0.04 step 0.005 (9), epsilon 5..20 step 2.5 (7)."""
    return Grid(inclusive_range(5, 20, 2.5), inclusive_range(10, 110, 5), inclusive_range(0, 0.04, 0.005))
