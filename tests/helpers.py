"""Shared test helpers."""
from __future__ import annotations

from pistones.models import default_params


def conservative_params(**extra):
    """Default set with gravity and every damping off (energy is then conserved)."""
    over = {"engine.gravity": 0.0, "contact.zeta": 0.0, "nes.c_t": 0.0}
    over.update(extra)
    return default_params().with_values(over)


def short_run(cycles=1, **extra):
    """Default parameters with a short run."""
    over = {"run.cycles": cycles, "run.stat_cycles": min(cycles, 10)}
    over.update(extra)
    return default_params().with_values(over)
