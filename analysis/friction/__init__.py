"""The friction study: power loss of whole runs, post-processed from the dry dynamics (docs/model.md s.6).

The friction law is physics and lives in :mod:`pistones.models.friction`: each loaded skirt
side as one lubricated conjunction, film thickness (paper eq. 12), viscous shear with an
Eyring-type limit, Greenwood-Tripp boundary friction in the mixed regime, and the
instantaneous and cycle-mean power loss (W) along a time history. :mod:`.study` simulates whole runs,
the 2-DOF baseline against NES designs, and evaluates their loss and its increase (paper
Figs 17-19: :func:`run_loss`, :func:`increase`). Friction does not feed back into the
dynamics. Loaded on first use.
"""
from __future__ import annotations

from pistones.analysis._lazy import lazy_exports

#: public name -> module that defines it (relative to this package)
_LAZY = {
    **dict.fromkeys(["RunLoss", "run_loss", "increase", "history_dataset"], ".study"),
}

__all__ = [*_LAZY]


__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
