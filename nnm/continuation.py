"""Pseudo-arclength continuation of a solution curve ``r(x) = 0`` (mechanics-free).

``residual(x) -> (r, dr_dx)`` with ``x`` of size N and ``r`` of size m >= N-1 whose Jacobian
has rank N-1 on the curve (m = N-1 is the textbook case; the shooting residual has one
redundant row, m = N, and is handled the same way). Each step (Seydel 2010, Sec. 4.5;
Allgower & Georg 1990, Ch. 2):

    predictor:  x_p = x_k + ds t_k,            t_k the unit null vector of dr/dx(x_k)
    corrector:  r(x) = 0,  t_k . (x - x_p) = 0  (Gauss-Newton: least squares on the stacked system)

The tangent is the right singular vector of the smallest singular value (it spans the null
space when the rank is N-1) with its sign chosen so that ``t_{k+1} . t_k > 0``: the curve is
then followed through folds (turning points in any component), where natural-parameter
continuation fails. The step ``ds`` grows after easy corrections and shrinks after hard or
failed ones.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

Residual = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class StepControl:
    """Step-size control and corrector settings (arclength in the units of ``x``).

    Attributes
    ----------
    ds0, ds_min, ds_max : float
        Initial, smallest and largest arclength step.
    max_relative_step : float or None
        Also cap ``ds`` at this fraction of ``|x|``, so that a branch spanning decades of
        amplitude is sampled roughly uniformly on a log scale. None: no cap.
    max_steps : int
        Accepted steps before stopping.
    tol : float
        Corrector convergence: ``|dx|_inf <= tol (1 + |x|_inf)`` and ``|r|_inf <= tol (1 + |x|_inf)``.
    max_iter : int
        Corrector iterations per attempt.
    target_iter : int
        Corrector iterations considered easy: fewer grow the step by ``grow``; more than
        ``target_iter + 2`` shrink it by ``shrink``.
    grow, shrink : float
        Step factors (> 1 and in (0, 1)); a failed corrector also multiplies ``ds`` by ``shrink``.
    min_cos_angle : float
        Reject a step whose new tangent turns more than ``acos(min_cos_angle)`` from the old
        one (guards against jumping to another branch).
    """

    ds0: float = 0.05
    ds_min: float = 1e-8
    ds_max: float = 1.0
    max_relative_step: float | None = 0.25
    max_steps: int = 200
    tol: float = 1e-10
    max_iter: int = 10
    target_iter: int = 3
    grow: float = 1.5
    shrink: float = 0.5
    min_cos_angle: float = 0.8

    def __post_init__(self):
        for name in ("ds0", "ds_min", "ds_max", "tol"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} = {getattr(self, name)!r}: must be > 0")
        if not self.ds_min <= self.ds0 <= self.ds_max:
            raise ValueError(f"need ds_min <= ds0 <= ds_max, got {self.ds_min}, {self.ds0}, {self.ds_max}")
        if self.max_relative_step is not None and not self.max_relative_step > 0:
            raise ValueError(f"max_relative_step = {self.max_relative_step!r}: must be > 0 or None")
        if self.max_steps < 1 or self.max_iter < 1 or self.target_iter < 1:
            raise ValueError("max_steps, max_iter and target_iter must be >= 1")
        if not self.grow > 1 or not 0 < self.shrink < 1:
            raise ValueError(f"need grow > 1 and 0 < shrink < 1, got {self.grow}, {self.shrink}")
        if not -1 <= self.min_cos_angle < 1:
            raise ValueError(f"min_cos_angle = {self.min_cos_angle!r}: must lie in [-1, 1)")


@dataclass(frozen=True)
class NewtonResult:
    """Outcome of :func:`newton`.

    Attributes
    ----------
    x : ndarray, shape (N,)
        The last iterate (the solution if ``success``).
    jac : ndarray, shape (m, N)
        Jacobian of the residual (with the ``extra`` equations) at the last evaluation.
    iterations : int
        Newton iterations taken.
    success : bool
        Whether the residual norm met the tolerance.
    message : str
        Why the iteration stopped.
    """

    x: np.ndarray
    jac: np.ndarray
    iterations: int
    success: bool
    message: str


@dataclass(frozen=True)
class ContinuationResult:
    """A followed curve.

    Attributes
    ----------
    x : ndarray, shape (n_points, N)
        Converged points, the start point first.
    tangent : ndarray, shape (n_points, N)
        Unit tangents, oriented along the direction of travel.
    ds : ndarray, shape (n_points,)
        Arclength step that led to each point (0 for the start).
    iterations : ndarray of int, shape (n_points,)
        Corrector iterations of each point.
    success : bool
        True if the run ended by ``stop`` or ``max_steps``; False if the step fell below ``ds_min``.
    message : str
    n_rejected : int
        Corrector attempts that failed (or turned too sharply) and were retried with a smaller step.
    jac : ndarray, shape (n_points, m, N)
        ``dr/dx`` at each point (from the corrector's last iteration, within ``tol`` of it).
    """

    x: np.ndarray
    tangent: np.ndarray
    ds: np.ndarray
    iterations: np.ndarray
    success: bool
    message: str
    n_rejected: int
    jac: np.ndarray


def newton(residual: Residual, x0, *, tol: float = 1e-10, max_iter: int = 20,
           extra: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None,
           max_step: float | None = None, chord_jac: np.ndarray | None = None) -> NewtonResult:
    """Gauss-Newton on ``r(x) = 0`` (plus optional ``extra`` equations), least-squares steps.

    For an underdetermined or rank-deficient system the step is the minimum-norm one, so the
    iteration converges to a nearby solution (a Moore-Penrose corrector). ``max_step``: give
    up as soon as one correction is longer than this (2-norm), a sign of divergence that
    would otherwise cost many expensive residual evaluations far from the curve.

    ``chord_jac``: a fixed ``dr/dx`` (without the ``extra`` rows) for every iteration (the
    chord method: linear instead of quadratic convergence, but each iteration needs only
    ``residual.value(x) -> r``, which ``residual`` must then offer). For residuals whose
    Jacobian costs many residuals (finite differences of a flow map). The result's ``jac``
    is then the chord Jacobian, not the one at the solution.
    """
    x = np.array(x0, float)
    jac = None
    for it in range(1, max_iter + 1):
        if chord_jac is None:
            r, jac = residual(x)
        else:
            r, jac = residual.value(x), chord_jac
        if extra is not None:
            re, je = extra(x)
            r, jac = np.concatenate([r, np.atleast_1d(re)]), np.vstack([jac, np.atleast_2d(je)])
        if not np.all(np.isfinite(r)):
            return NewtonResult(x, jac, it, False, "residual not finite")
        dx = -np.linalg.lstsq(jac, r, rcond=None)[0]
        if max_step is not None and np.linalg.norm(dx) > max_step:
            return NewtonResult(x, jac, it, False, f"correction {np.linalg.norm(dx):.3g} longer than max_step")
        x = x + dx
        scale = 1.0 + np.max(np.abs(x))
        # quadratic convergence: once the step is below tol the residual is far below it
        if np.max(np.abs(dx)) <= tol * scale:
            return NewtonResult(x, jac, it, True, "converged")
    return NewtonResult(x, jac, max_iter, False, f"no convergence in {max_iter} iterations")


def null_tangent(jac: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
    """Unit vector spanning the (numerical) null space of ``jac``, oriented along ``previous``."""
    _, _, vt = np.linalg.svd(np.atleast_2d(jac))
    t = vt[-1]
    if previous is not None and t @ previous < 0:
        t = -t
    return t / np.linalg.norm(t)


def continue_branch(residual: Residual, x0, *, direction, step: StepControl = StepControl(),
                    stop: Callable[[np.ndarray], bool] | None = None,
                    jac0: np.ndarray | None = None, chord: bool = False) -> ContinuationResult:
    """Follow the curve ``r(x) = 0`` from the solution ``x0``.

    Parameters
    ----------
    residual : callable ``x -> (r, dr_dx)``
    x0 : array_like, shape (N,)
        A point on the curve (converged, e.g. by :func:`newton`).
    direction : array_like, shape (N,)
        Rough direction of travel; the first tangent is oriented along it.
    step : StepControl
    stop : callable ``x -> bool``, optional
        Called on every accepted point; True ends the run (the point is kept).
    jac0 : ndarray, optional
        ``dr/dx`` at ``x0`` if already known (saves one residual evaluation).
    chord : bool, default False
        Correct with the last accepted point's Jacobian (:func:`newton`'s ``chord_jac``;
        ``residual`` must offer ``value(x) -> r``) and evaluate the full ``(r, dr/dx)``
        once, at each converged point, for its tangent and the stored ``jac``. For
        residuals whose Jacobian is expensive (finite-difference monodromies).

    Returns
    -------
    ContinuationResult
    """
    x = np.array(x0, float)
    jac = residual(x)[1] if jac0 is None else jac0
    t = null_tangent(jac, np.asarray(direction, float))
    xs, ts, dss, its, jacs = [x], [t], [0.0], [0], [jac]
    ds = step.ds0
    rejected = 0
    success, message = True, f"stopped after max_steps = {step.max_steps}"
    while len(xs) <= step.max_steps:
        if stop is not None and len(xs) > 1 and stop(xs[-1]):
            message = "stop condition met"
            break
        if step.max_relative_step is not None:
            ds = min(ds, step.max_relative_step * max(np.linalg.norm(x), 1e-300))
        ds = min(ds, step.ds_max)
        if ds < step.ds_min:
            success, message = False, f"step fell below ds_min = {step.ds_min:g} at point {len(xs) - 1}"
            break
        x_pred = x + ds * t

        def arclength(xx, t=t, x_pred=x_pred):
            return np.array([t @ (xx - x_pred)]), t[None, :]

        # a corrector that moves farther than the step itself is diverging (or jumping branches)
        res = newton(residual, x_pred, tol=step.tol, max_iter=step.max_iter, extra=arclength, max_step=ds,
                     chord_jac=jacs[-1] if chord else None)
        if res.success and chord:
            # the Jacobian at the converged point itself: its tangent, and what is stored
            res = NewtonResult(res.x, np.vstack([residual(res.x)[1], t[None, :]]), res.iterations, True, res.message)
        if res.success:
            t_new = null_tangent(res.jac[:-1], t)
            if t_new @ t < step.min_cos_angle:
                res = NewtonResult(res.x, res.jac, res.iterations, False, "tangent turned too far")
        if not res.success:
            rejected += 1
            ds *= step.shrink
            continue
        x, t = res.x, t_new
        xs.append(x)
        ts.append(t)
        dss.append(ds)
        its.append(res.iterations)
        jacs.append(res.jac[:-1])
        if res.iterations <= step.target_iter:
            ds *= step.grow
        elif res.iterations > step.target_iter + 2:
            ds *= step.shrink
    return ContinuationResult(np.array(xs), np.array(ts), np.array(dss), np.array(its, int), success,
                              message, rejected, np.array(jacs))


def fold_indices(values: np.ndarray) -> np.ndarray:
    """Indices where a sampled quantity along a branch changes direction (turning points)."""
    d = np.diff(np.asarray(values, float))
    return np.nonzero(np.sign(d[1:]) * np.sign(d[:-1]) < 0)[0] + 1


__all__ = ["StepControl", "NewtonResult", "ContinuationResult", "newton", "null_tangent",
           "continue_branch", "fold_indices"]

