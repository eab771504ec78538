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

from pistones.analysis._lazy import lazy_exports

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


__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
