"""Skirt friction and power loss, post-processed from the dry dynamics (docs/model.md s.6).

:mod:`.model` treats each loaded skirt side as one lubricated conjunction: film thickness
(paper eq. 12), viscous shear with an Eyring-type limit, Greenwood-Tripp boundary friction in
the mixed regime, and the instantaneous and cycle-mean power loss (W) along a time history
(:func:`friction_losses`, :func:`friction_from_history`); :mod:`.study` simulates whole runs,
the 2-DOF baseline against NES designs, and evaluates their loss and its increase (paper
Figs 17-19: :func:`run_loss`, :func:`increase`). Friction does not feed back into the
dynamics. Loaded on first use.
"""
from __future__ import annotations

import importlib

#: public name -> module that defines it (relative to this package)
_LAZY = {
    **dict.fromkeys([
        "friction_losses", "friction_from_history", "FrictionResult", "film_thickness", "hertz_area",
        "gt_integral", "gt_f2", "gt_f52", "HYDRODYNAMIC", "MIXED", "SIDES", "LAMBDA_MIXED",
        "LAMBDA_FIT_MAX"
    ], ".model"),
    **dict.fromkeys(["RunLoss", "run_loss", "increase", "history_dataset"], ".study"),
}

__all__ = [*_LAZY]


def __getattr__(name):
    # Loaded on first use, so that importing the package stays cheap (PEP 562).
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
