"""pistones.nnm: nonlinear normal modes of conservative systems (docs/model.md s.7).

System description (:mod:`.system`, :mod:`.systems`) -> shooting residual with the monodromy
matrix (:mod:`.shooting`) -> mechanics-free pseudo-arclength continuation
(:mod:`.continuation`) -> :class:`Branch` (:mod:`.branch`); :func:`compute_branch` connects
them. (The energy-wavelet cloud of a 3-DOF response lives in :mod:`pistones.analysis.spectral`.)
"""
from pistones.nnm.backbone import DEFAULT_STEP, compute_branch, floquet_stability
from pistones.nnm.branch import CSV_COLUMNS, Branch, read_branch_csv
from pistones.nnm.continuation import ContinuationResult, StepControl, continue_branch, fold_indices, newton
from pistones.nnm.shooting import ShootingOptions, ShootingProblem, integrate_orbit, linear_start
from pistones.nnm.system import MechanicalSystem
from pistones.nnm.systems import SYSTEMS, make_system

__all__ = [
    "DEFAULT_STEP", "compute_branch", "floquet_stability", "CSV_COLUMNS", "Branch", "read_branch_csv",
    "ContinuationResult", "StepControl",
    "continue_branch", "fold_indices", "newton", "ShootingOptions", "ShootingProblem", "integrate_orbit",
    "linear_start", "MechanicalSystem", "SYSTEMS", "make_system",
]
