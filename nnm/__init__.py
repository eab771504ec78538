"""pistones.nnm: nonlinear normal modes of conservative systems (SPEC s.7).

System description (:mod:`.system`, :mod:`.systems`) -> shooting residual with the monodromy
matrix (:mod:`.shooting`) -> mechanics-free pseudo-arclength continuation
(:mod:`.continuation`) -> :class:`Branch` (:mod:`.branch`); :func:`compute_branch` connects
them. :func:`energy_wavelet_cloud` maps a 3-DOF response onto the frequency-energy plane.
"""
from .backbone import DEFAULT_STEP, compute_branch, floquet_stability
from .branch import CSV_COLUMNS, Branch, read_branch_csv
from .cloud import ENERGY_LABEL, EnergyWaveletCloud, energy_wavelet_cloud
from .continuation import ContinuationResult, StepControl, continue_branch, fold_indices, newton
from .shooting import ShootingOptions, ShootingProblem, integrate_orbit, linear_start
from .system import MechanicalSystem
from .systems import SYSTEMS, make_system

__all__ = [
    "DEFAULT_STEP", "compute_branch", "floquet_stability", "CSV_COLUMNS", "Branch", "read_branch_csv",
    "ENERGY_LABEL", "EnergyWaveletCloud", "energy_wavelet_cloud", "ContinuationResult", "StepControl",
    "continue_branch", "fold_indices", "newton", "ShootingOptions", "ShootingProblem", "integrate_orbit",
    "linear_start", "MechanicalSystem", "SYSTEMS", "make_system",
]
