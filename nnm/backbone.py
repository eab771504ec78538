"""Driver: one NNM branch of a system over an energy range (system -> shooting -> continuation).

The branch starts on linear mode ``mode`` at ``energy_min`` (the linear mode shape scaled to
that energy, corrected by Newton with the energy fixed), then pseudo-arclength continuation
follows it in the direction of increasing energy until ``energy_max`` is passed; the last
point is then placed at ``energy_max`` exactly. This mirrors Peeters et al. (2009), Sec. 3.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from pistones.nnm.branch import Branch
from pistones.nnm.continuation import StepControl, continue_branch, newton
from pistones.nnm.shooting import ShootingOptions, ShootingProblem, linear_start
from pistones.nnm.system import MechanicalSystem

#: default continuation settings for NNM branches (scaled unknowns are O(1) at the start)
DEFAULT_STEP = StepControl(ds0=0.05, ds_min=1e-7, ds_max=50.0, max_relative_step=0.3, max_steps=300,
                           tol=1e-11, max_iter=8, target_iter=3)


def floquet_stability(multipliers: np.ndarray, tol: float = 1e-4) -> bool:
    """Stable if every multiplier apart from the trivial pair at +1 lies within ``tol`` of the unit circle.

    A conservative autonomous system always has a double multiplier +1 (time shift and the
    family direction, a Jordan block); numerically it splits by about ``sqrt(error)``, so the
    two multipliers nearest +1 are set aside rather than judged.
    """
    mu = np.asarray(multipliers)
    rest = mu[np.argsort(np.abs(mu - 1.0))][2:]
    return bool(np.all(np.abs(rest) <= 1.0 + tol))


def compute_branch(system: MechanicalSystem, *, mode: int = 1, energy_min: float, energy_max: float,
                   step: StepControl = DEFAULT_STEP, options: ShootingOptions = ShootingOptions(),
                   max_period_factor: float = 40.0, stability_tol: float = 1e-4,
                   on_point: Callable[[float], None] | None = None) -> Branch:
    """Follow the NNM branch of linear mode ``mode`` (1-based) from ``energy_min`` to ``energy_max`` (J).

    Parameters
    ----------
    system : MechanicalSystem
    mode : int
        1 = the lowest linear mode.
    energy_min, energy_max : float
        Energy range (J), ``0 < energy_min < energy_max``; ``energy_min`` should lie in the
        (nearly) linear regime.
    step : StepControl
    options : ShootingOptions
    max_period_factor : float
        Also stop when the period exceeds this multiple of the linear period (a separatrix,
        e.g. the pendulum's at ``E = 2 m g L``, has an infinite period).
    stability_tol : float
        See :func:`floquet_stability`.
    on_point : callable, optional
        Called with the energy (J) of every accepted branch point (progress display).

    Returns
    -------
    Branch
        ``success`` False (with the points found so far) if the start or the continuation failed.
    """
    if not 0 < energy_min < energy_max:
        raise ValueError(f"need 0 < energy_min < energy_max, got {energy_min!r}, {energy_max!r}")
    q0, v0, t0, scale, omega, phase_dof = linear_start(system, mode - 1, energy_min)
    prob = ShootingProblem(system, scale, omega, phase_dof, options)
    start = newton(prob.energy_residual(energy_min), prob.to_scaled(q0, v0, t0), tol=step.tol, max_iter=30)
    if not start.success:
        return _empty(system, mode, omega, f"start point at E = {energy_min:g} J: {start.message}")
    x_start = start.x
    jac_start = prob.residual(x_start)[1]

    def stop(x):
        e = prob.energy(x)
        if on_point is not None:
            on_point(e)
        return e >= energy_max or x[-1] > max_period_factor

    cont = continue_branch(prob.residual, x_start, direction=prob.energy_gradient(x_start), step=step,
                           stop=stop, jac0=jac_start)
    xs, jacs = list(cont.x), list(cont.jac)
    energies = [prob.energy(x) for x in xs]
    message = cont.message
    # the last accepted step usually overshoots energy_max: replace it by the point at energy_max
    if energies[-1] > energy_max and len(xs) >= 2:
        e0, e1 = energies[-2], energies[-1]
        w = (energy_max - e0) / (e1 - e0)
        guess = (1 - w) * xs[-2] + w * xs[-1]
        end = newton(prob.energy_residual(energy_max), guess, tol=step.tol, max_iter=step.max_iter,
                     max_step=float(np.linalg.norm(xs[-1] - xs[-2])))
        if end.success:
            xs[-1], jacs[-1], energies[-1] = end.x, end.jac[:-1], prob.energy(end.x)
        else:
            xs, jacs, energies = xs[:-1], jacs[:-1], energies[:-1]
    elif xs[-1][-1] > max_period_factor:
        message = f"period exceeded {max_period_factor:g} x the linear period (separatrix?)"
    n2 = 2 * system.n_dof
    q, v, periods, mults, stable = [], [], [], [], []
    for x, jac in zip(xs, jacs):
        qi, vi, ti = prob.to_physical(x)
        mu = np.linalg.eigvals(jac[:n2, :n2] + np.eye(n2))
        mu = mu[np.argsort(np.abs(mu))]
        q.append(qi)
        v.append(vi)
        periods.append(ti)
        mults.append(mu)
        stable.append(floquet_stability(mu, stability_tol))
    return Branch(system=system.name, mode=mode, dof_names=tuple(system.dof_names), units=tuple(system.units),
                  energy=np.array(energies), period=np.array(periods), q0=np.array(q), v0=np.array(v),
                  multipliers=np.array(mults), stable=np.array(stable, bool), linear_frequency_rad_s=float(omega),
                  parameters=system.parameters(), success=cont.success, message=message, nfev=prob.nfev,
                  n_rejected=cont.n_rejected)


def _empty(system, mode, omega, message):
    n = system.n_dof
    return Branch(system=system.name, mode=mode, dof_names=tuple(system.dof_names), units=tuple(system.units),
                  energy=np.zeros(0), period=np.zeros(0), q0=np.zeros((0, n)), v0=np.zeros((0, n)),
                  multipliers=np.zeros((0, 2 * n), complex), stable=np.zeros(0, bool),
                  linear_frequency_rad_s=float(omega), parameters=system.parameters(), success=False,
                  message=message)


__all__ = ["DEFAULT_STEP", "compute_branch", "floquet_stability"]
