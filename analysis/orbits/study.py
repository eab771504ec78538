"""Periodic orbits, continued branches, brute-force bifurcation diagrams and basins of the piston model.

The mechanics-free pieces (fixed-period shooting, Floquet multipliers, bifurcation detection)
are :mod:`pistones.nnm.forced` over :mod:`pistones.nnm.continuation`; the map is
:class:`~pistones.analysis.orbits.piston.PistonFlow`. The monodromy is the forward
finite-difference Jacobian of the integrator's one-cycle flow map (both contact models;
docs/orbits.md says why). Everything here is a library function with an optional progress
callback; :mod:`pistones.analysis.cli.orbits` is the command.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from pistones.nnm.continuation import StepControl
from pistones.nnm.forced import (Bifurcation, ForcedBranch, ForcedOrbitProblem, Orbit, continue_orbits,
                                 detect_bifurcations, floquet, join_branches, period_doubling_guess, refine_bifurcation,
                                 solve_orbit)

from pistones.models.params import Params

from pistones.analysis.orbits.piston import PistonFlow

#: forward finite-difference step of the monodromy (scaled units), well above the noise of the
#: numerical map: measured ~2e-9 dry (rtol 1e-11) and ~1e-14 wet on its frozen step sequence
#: (the adaptive wet map's ~1e-6 needed 1e-4; docs/orbits.md)
FD_STEP = {"hertz": 1e-6, "reynolds": 1e-6}
#: corrector tolerance on the last correction (scaled, relative), above that noise: the
#: residual then ends below 1e-8 relative for both contact models
NEWTON_TOLS = {"hertz": 1e-8, "reynolds": 1e-8}
NEWTON_TOL = NEWTON_TOLS["hertz"]
#: the same for the wet map on the wet integrator's own adaptive steps (``PistonFlow(steps="adaptive")``)
FD_STEP_ADAPTIVE_WET, NEWTON_TOL_ADAPTIVE_WET = 1e-4, 1e-6
#: a start counts as "non-swinging" when the settled pendulum swing max|gamma| stays below this (rad)
SWING_THRESHOLD = 0.05
#: the non-swinging state's basin is "small" below this fraction of the starts
SMALL_BASIN = 0.5


def problem_for(flow: PistonFlow, periods: int = 1, fd_step: float | None = None) -> ForcedOrbitProblem:
    """The fixed-period (720 deg x ``periods``) shooting problem of ``flow``."""
    h = FD_STEP[flow.params.contact.model] if fd_step is None else fd_step
    if fd_step is None and flow.wet and flow.steps == "adaptive":
        h = FD_STEP_ADAPTIVE_WET
    return ForcedOrbitProblem(flow, flow.z_scale(), flow.p_scale(), fd_step=h, periods=periods)


def find_orbit(flow: PistonFlow, p: float | None = None, *, settle: int = 20, z_guess=None,
               problem: ForcedOrbitProblem | None = None) -> Orbit:
    """The periodic orbit at parameter ``p`` (default the parameter set's value): ``settle``
    cycles from rest (or ``z_guess``) then Newton on the shooting residual."""
    p = flow.p0 if p is None else float(p)
    z = flow.settled_state(p, settle, z_guess)
    return solve_orbit(problem or problem_for(flow), z, p, tol=_tol(flow))


def _tol(flow: PistonFlow) -> float:
    if flow.wet and flow.steps == "adaptive":
        return NEWTON_TOL_ADAPTIVE_WET
    return NEWTON_TOLS[flow.params.contact.model]


def dominant_names(flow: PistonFlow, orbit_or_vectors) -> list[str]:
    """Name of the largest (scaled) coordinate of each multiplier's eigenvector."""
    vec = orbit_or_vectors.eigenvectors if isinstance(orbit_or_vectors, Orbit) else orbit_or_vectors
    return [flow.state_names[int(i)] for i in np.argmax(np.abs(vec), axis=0)]


@dataclass(frozen=True)
class BranchResult:
    """A continued branch with its amplitudes and bifurcations."""

    branch: ForcedBranch
    amplitude: np.ndarray          # max|gamma| (3-DOF) or max|e_t| (2-DOF) over the orbit's cycle
    impacts: np.ndarray            # contact / asperity onsets per cycle of the orbit
    bifurcations: list[Bifurcation]
    label: str = "period-1"


def amplitude_of(flow: PistonFlow, z0, p) -> tuple[float, float]:
    """(orbit amplitude, impacts per cycle) of the orbit through ``z0``: max|gamma| for the 3-DOF model, max|e_t| else."""
    c = flow.cycle(z0, p)
    return (c["gamma_amplitude"] if flow.nes else c["e_t_amplitude"]), c["impacts"]


def continue_parameter(flow: PistonFlow, orbit: Orbit, p_range: tuple[float, float], *, max_points: int = 50,
                       ds: float = 0.05, ds_max: float = 0.5, periods: int = 1,
                       on_point: Callable[[float, int], None] | None = None, label: str = "period-1",
                       refine: bool = True) -> BranchResult:
    """Pseudo-arclength continuation of ``orbit`` across ``p_range``, both ways from it.

    At most ``max_points`` points, shared between the two directions in proportion to the
    range on either side; each half stops once the parameter leaves the range (or after a
    fold, when it comes back past the start). Each point's monodromy is one finite-difference
    Jacobian (n + 2 cycles); the corrector is the chord method (one cycle per iteration).
    ``refine``: locate each multiplier crossing by Brent's method on ``|mu| - 1``
    (:func:`pistones.nnm.forced.refine_bifurcation`; folds come from the tangent).
    """
    lo, hi = min(p_range), max(p_range)
    prob = problem_for(flow, periods)
    span = (hi - lo) / prob.p_scale
    frac_up = (hi - orbit.parameter) / (hi - lo) if hi > lo else 0.5
    n_up = int(round(max(0.0, min(1.0, frac_up)) * (max_points - 1)))
    halves = {}
    # the frozen wet map's corrector works to 1e-8, two decades below the adaptive map's 1e-6: two
    # more chord iterations count as easy, so the arclength step grows as it did (measured: with
    # target 4, 50 points reached only the first fold of the bench branch; docs/benchmarks.md)
    frozen_wet = flow.wet and flow.steps == "frozen"
    target_iter, max_iter = (6, 10) if frozen_wet else (4, 8)
    for direction, n_pts in ((-1.0, max_points - 1 - n_up), (1.0, n_up)):
        step = StepControl(ds0=min(ds, span / 10), ds_min=1e-7, ds_max=min(ds_max, span / 5), max_relative_step=None,
                           max_steps=max(1, n_pts), tol=_tol(flow), max_iter=max_iter, target_iter=target_iter,
                           min_cos_angle=0.5)
        halves[direction] = continue_orbits(prob, orbit, direction=direction, step=step, p_range=(lo, hi),
                                            on_point=on_point)
    branch = join_branches(halves[-1.0], halves[1.0])
    bifs = [b if not refine else refine_bifurcation(prob, branch, b, tol=_tol(flow))
            for b in detect_bifurcations(branch)]
    amp, imp = [], []
    for z, p in zip(branch.z0, branch.parameter):
        a, i = amplitude_of(flow, z, p)
        amp.append(a)
        imp.append(i)
    return BranchResult(branch, np.array(amp), np.array(imp), bifs, label)


def switch_at_period_doubling(flow: PistonFlow, result: BranchResult, bif: Bifurcation, p_range, *,
                              amplitudes=(0.05, 0.15, 0.3), max_points: int = 30,
                              on_point=None) -> BranchResult | None:
    """Start and continue the period-2 branch born at a period doubling ``bif`` of ``result``.

    The start is the period-1 orbit after the crossing pushed along the eigenvector of the
    multiplier near -1 by each of ``amplitudes`` (scaled) in turn, solved on ``F o F``; the
    first that converges to an orbit distinct from the period-1 one is continued. None if
    none does."""
    prob2 = problem_for(flow, periods=2 * result.branch.periods)
    z1 = result.branch.z0[bif.index] / prob2.z_scale
    for amp in amplitudes:
        z_guess, p = period_doubling_guess(result.branch, bif, amp, prob2)
        orbit2 = solve_orbit(prob2, z_guess, p, tol=_tol(flow))
        if orbit2.converged and np.max(np.abs(orbit2.z0 / prob2.z_scale - z1)) > 1e-4:
            return continue_parameter(flow, orbit2, p_range, max_points=max_points, periods=prob2.periods,
                                      on_point=on_point, label=f"period-{prob2.periods}")
    return None


def brute_force(flow: PistonFlow, values, *, transient: int = 30, samples: int = 10, z0=None,
                coordinate: int | None = None, on_value: Callable[[int], None] | None = None):
    """Poincare samples at the section (crank angle 0 of each cycle) of the last ``samples`` cycles
    after ``transient``, for each parameter value in turn (each run starts from the previous
    one's end: a sweep as an engine would see it, so hysteresis shows; sweep ``values`` both
    ways to see both sides). ``coordinate``: the sampled state (default gamma for the 3-DOF
    model, e_t else). Returns an array (len(values), samples)."""
    k = (2 if flow.nes else 0) if coordinate is None else coordinate
    z = np.zeros(flow.n) if z0 is None else np.asarray(z0, float)
    out = np.empty((len(values), samples))
    for i, p in enumerate(values):
        z = flow.settled_state(float(p), transient, z)
        traj = flow.iterate(z, float(p), samples)
        out[i] = traj[1:, k]
        z = traj[-1]
        if on_value is not None:
            on_value(i)
    return out


@dataclass(frozen=True)
class Basins:
    """Attractors reached from a grid of starts and the fraction of starts reaching each."""

    gamma0: np.ndarray              # (n,) initial swing amplitude (rad), pi/n .. pi
    phase: np.ndarray               # (n,) initial phase of the swing (rad), 0 .. 2 pi (excl.)
    label: np.ndarray               # (n_phase, n_gamma) int, index into attractors
    attractors: list[dict]          # {"name", "amplitude", "period", "fraction"}
    non_swinging_fraction: float

    @property
    def non_swinging_basin_small(self) -> bool:
        """The flag: fewer than :data:`SMALL_BASIN` of the starts settle on the non-swinging state."""
        return small_basin(self.non_swinging_fraction)


def small_basin(non_swinging_fraction: float, threshold: float = SMALL_BASIN) -> bool:
    """Whether a design's non-swinging state has a small basin (fraction of starts below ``threshold``)."""
    return bool(non_swinging_fraction < threshold)


def _classify(flow: PistonFlow, z, p, settle: int) -> tuple[float, int]:
    """Settle ``settle`` cycles, then (swing amplitude, period 1/2/0 = not periodic within 1e-3)."""
    z = flow.settled_state(p, settle, z)
    traj = flow.iterate(z, p, 4)
    sc = flow.z_scale()
    d1 = np.max(np.abs(traj[1] - traj[0]) / sc)
    d2 = np.max(np.abs(traj[2] - traj[0]) / sc)
    period = 1 if d1 < 1e-3 else (2 if d2 < 1e-3 else 0)
    amp = float(np.max(np.abs(traj[:, 2]))) if flow.nes else float(np.max(np.abs(traj[:, 0])))
    amp = max(amp, flow.cycle(traj[-1], p)["gamma_amplitude"]) if flow.nes else amp
    return amp, period


def basins(flow: PistonFlow, n: int, *, p: float | None = None, settle: int = 40,
           on_start: Callable[[int], None] | None = None) -> Basins:
    """Attractors from an ``n x n`` grid of starts: swing amplitudes ``gamma0`` in ``pi/n .. pi``
    (n values) and phases ``phi`` over ``[0, 2 pi)`` (n values): ``gamma(0) = gamma0 cos(phi)``,
    ``gamma'(0) = -gamma0 (omega/2) sin(phi)`` -- a swing at half the crank speed (the pendulum's
    parametric resonance) -- skirt at rest. Each start is a distinct state (a negative
    amplitude would repeat a start half a period on); the fractions weigh the starts
    uniformly in amplitude and phase.

    After ``settle`` cycles each run is classified by its swing max|gamma| (non-swinging
    below :data:`SWING_THRESHOLD`) and its period at the section; runs whose amplitudes
    agree within 10 % (and have the same period) are one attractor.
    """
    if not flow.nes:
        raise ValueError("basins need the 3-DOF model")
    p = flow.p0 if p is None else float(p)
    g0 = np.linspace(math.pi / n, math.pi, n)
    ph = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    w = flow.params.engine.omega / 2.0
    amps = np.empty((n, n))
    pers = np.empty((n, n), int)
    k = 0
    for i, phi in enumerate(ph):
        for j, g in enumerate(g0):
            z = np.zeros(flow.n)
            z[2] = g * math.cos(phi)
            z[5] = -g * w * math.sin(phi)
            amps[i, j], pers[i, j] = _classify(flow, z, p, settle)
            k += 1
            if on_start is not None:
                on_start(k)
    # group: non-swinging first, then swinging attractors by amplitude (10 %) and period
    label = np.full((n, n), -1)
    attractors: list[dict] = []
    order = np.argsort(amps, axis=None)
    for flat in order:
        i, j = np.unravel_index(flat, amps.shape)
        a, per = amps[i, j], pers[i, j]
        swinging = a >= SWING_THRESHOLD
        for idx, att in enumerate(attractors):
            if att["swinging"] == swinging and att["period"] == per and (
                    not swinging or abs(a - att["amplitude"]) <= 0.1 * att["amplitude"]):
                label[i, j] = idx
                att["count"] += 1
                break
        else:
            attractors.append({"swinging": bool(swinging), "amplitude": float(a), "period": int(per), "count": 1})
            label[i, j] = len(attractors) - 1
    total = n * n
    for idx, att in enumerate(attractors):
        att["fraction"] = att["count"] / total
        kind = "swinging" if att["swinging"] else "non-swinging"
        att["name"] = f"{kind}, {att['amplitude']:.3g} rad, " + (f"period {att['period']}" if att["period"]
                                                                    else "not periodic")
    nonsw = sum(a["fraction"] for a in attractors if not a["swinging"])
    return Basins(g0, ph, label, attractors, float(nonsw))


__all__ = ["FD_STEP", "NEWTON_TOL", "SWING_THRESHOLD", "SMALL_BASIN", "problem_for", "find_orbit", "dominant_names",
           "BranchResult", "amplitude_of", "continue_parameter", "switch_at_period_doubling", "brute_force",
           "Basins", "basins", "small_basin", "floquet"]


def design_basins(params: Params, designs, n: int, *, settle: int = 40,
                  on_start: Callable[[int], None] | None = None) -> list[dict]:
    """:func:`basins` of each design ``(epsilon, k_t, c_t)`` of ``params``' model, at its own tolerance.

    For ``pistones select --basins N``: whether a selected optimum's non-swinging state has a
    small basin (:func:`small_basin`). On the dry default the response is chaotic, so the
    attractors are told apart by their swing (non-swinging below :data:`SWING_THRESHOLD`), not
    by a period; the integrator runs at ``solver.rtol`` (a classification needs no smooth map).
    """
    rows = []
    for eps, k_t, c_t in designs:
        p = params.with_values({"nes.mass_ratio": float(eps), "nes.k_t": float(k_t), "nes.c_t": float(c_t)},
                               source="basins")
        flow = PistonFlow(p, nes=True, parameter="nes.c_t", rtol=float(p.solver.rtol))
        b = basins(flow, n, settle=settle, on_start=on_start)
        rows.append({"epsilon": float(eps), "k_t": float(k_t), "c_t": float(c_t), "n_starts": int(b.label.size),
                     "settle_cycles": int(settle), "non_swinging_fraction": float(b.non_swinging_fraction),
                     "non_swinging_basin_small": bool(b.non_swinging_basin_small),
                     "small_basin_threshold": SMALL_BASIN,
                     "attractors": [{"name": a["name"], "amplitude": float(a["amplitude"]),
                                     "fraction": float(a["fraction"])} for a in b.attractors]})
    return rows
