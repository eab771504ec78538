"""pistones.nnm: nonlinear normal modes of conservative systems (docs/model.md s.7).

System description (:mod:`.system`: :class:`MechanicalSystem`, ``M q'' + f(q) = 0``; the
built-in systems and their name registry in :mod:`.systems`) -> shooting residual on the
period with the monodromy matrix from the variational equations (:mod:`.shooting`) ->
mechanics-free Newton and pseudo-arclength continuation with step control
(:mod:`.continuation`) -> :class:`Branch` with energy, period, frequency and Floquet
stability per point, written and read as CSV (:mod:`.branch`); :func:`compute_branch`
(:mod:`.backbone`) connects them. This package imports :mod:`pistones.models`, never
:mod:`pistones.analysis` (the energy-wavelet cloud of a 3-DOF response lives in
:mod:`pistones.analysis.spectral`, the frequency-energy plots in :mod:`pistones.analysis.plots`).
"""
from pistones.models.jitcache import configure as _configure_jit_cache

_configure_jit_cache()   # numba's cache folder follows the compiled sources (models/jitcache.py)
from pistones.nnm.backbone import DEFAULT_STEP, compute_branch, floquet_stability
from pistones.nnm.branch import CSV_COLUMNS, Branch, read_branch_csv
from pistones.nnm.continuation import (ContinuationResult, NewtonResult, Residual, StepControl, continue_branch,
                                       fold_indices, newton, null_tangent)
from pistones.nnm.shooting import ShootingOptions, ShootingProblem, ShotResult, integrate_orbit, linear_start
from pistones.nnm.system import MechanicalSystem
from pistones.nnm.systems import SYSTEMS, make_system

__all__ = [
    "MechanicalSystem", "SYSTEMS", "make_system",
    "ShootingOptions", "ShootingProblem", "ShotResult", "integrate_orbit", "linear_start",
    "Residual", "StepControl", "NewtonResult", "ContinuationResult", "newton", "null_tangent",
    "continue_branch", "fold_indices",
    "CSV_COLUMNS", "Branch", "read_branch_csv",
    "DEFAULT_STEP", "compute_branch", "floquet_stability",
]
