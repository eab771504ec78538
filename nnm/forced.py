"""Periodic orbits of forced (non-autonomous) systems: shooting on a fixed period, Floquet
multipliers, bifurcations along a continued branch (docs/orbits.md).

A system forced with period ``T`` (the engine's 720 deg of crank angle) has the stroboscopic
map, its flow over one period, ``z -> F(z; p)``. A periodic orbit of period ``k T`` through
``z0`` solves::

    H(z0, p) = F^k(z0; p) - z0 = 0                (n equations, n + 1 unknowns with p)
    dH/dz0 = Phi - I,   Phi = dF^k/dz0            (Phi: the monodromy matrix)

The period is fixed by the forcing, so no phase condition is needed and the parameter ``p``
is the one extra unknown: the solutions form curves that :func:`pistones.nnm.continuation.continue_branch`
follows by pseudo-arclength, through folds. The Floquet multipliers are the eigenvalues of
``Phi``. Along the curve, a bifurcation is where one of them leaves the unit circle:

- a real multiplier through +1: a fold (the parameter turns back) or a branch point;
- a real multiplier through -1: a period doubling (a period-2T orbit is born,
  :func:`period_doubling_guess` starts it);
- a complex pair through ``|mu| = 1``: a Neimark-Sacker (torus) bifurcation.

The flow map is any callable ``flow(z0, p) -> z(T)`` in the problem's physical units (the
compiled piston integrator, :mod:`pistones.analysis.orbits.piston`; the reference
oscillators of :mod:`pistones.nnm.systems.forced`). The Jacobian is either supplied with the
flow (``flow_jac(z0, p) -> (z(T), dz/dz0, dz/dp)``, variational equations) or taken by
finite differences of the flow map itself (forward, step ``fd_step`` in scaled units), the
choice for the non-smooth dry contact and the implicit film integrator.

Unknowns are scaled so that each is of order one: ``x = (z0 / z_scale, p / p_scale)``;
the multipliers are invariant under this diagonal scaling. This module is mechanics-free
(it imports numpy only, plus :mod:`.continuation`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from pistones.nnm.continuation import ContinuationResult, StepControl, continue_branch, newton

Flow = Callable[[np.ndarray, float], np.ndarray]
FlowJac = Callable[[np.ndarray, float], tuple[np.ndarray, np.ndarray, np.ndarray]]

#: a multiplier whose imaginary part is below this (relative to its modulus) counts as real
REAL_TOL = 1e-6


@dataclass
class ForcedOrbitProblem:
    """Fixed-period shooting residual ``F^k(z0; p) - z0`` in scaled unknowns (module docstring).

    Parameters
    ----------
    flow : callable ``(z0, p) -> z(T)``
        The map over one forcing period, physical units.
    z_scale : array_like, shape (n,)
        Characteristic size of each state (its unit in the scaled problem), > 0.
    p_scale : float
        Characteristic size of the parameter, > 0.
    flow_jac : callable ``(z0, p) -> (z(T), dz/dz0, dz/dp)``, optional
        Flow with its exact derivatives; default: forward finite differences of ``flow``.
    fd_step : float, default 1e-6
        Finite-difference step in scaled units.
    periods : int, default 1
        ``k``: orbits of ``k`` forcing periods (2 after a period doubling).
    """

    flow: Flow
    z_scale: np.ndarray
    p_scale: float
    flow_jac: FlowJac | None = None
    fd_step: float = 1e-6
    periods: int = 1
    n_flows: int = 0
    _last: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        self.z_scale = np.asarray(self.z_scale, float)
        if self.z_scale.ndim != 1 or np.any(self.z_scale <= 0):
            raise ValueError(f"z_scale must be positive numbers, got {self.z_scale}")
        if not self.p_scale > 0:
            raise ValueError(f"p_scale = {self.p_scale!r}: must be > 0")
        if self.periods < 1:
            raise ValueError(f"periods = {self.periods!r}: must be >= 1")

    @property
    def n(self) -> int:
        """Number of states."""
        return self.z_scale.size

    def to_scaled(self, z0, p) -> np.ndarray:
        """Scaled unknowns ``x`` of a physical state and parameter."""
        return np.append(np.asarray(z0, float) / self.z_scale, float(p) / self.p_scale)

    def to_physical(self, x):
        """``(z0, p)`` in physical units from scaled unknowns ``x``."""
        x = np.asarray(x, float)
        return x[:self.n] * self.z_scale, float(x[self.n]) * self.p_scale

    # -- the map -----------------------------------------------------------------------
    def map_scaled(self, y, p) -> np.ndarray:
        """``F^k`` of a scaled state ``y`` at physical parameter ``p``, scaled."""
        z = np.asarray(y, float) * self.z_scale
        for _ in range(self.periods):
            z = np.asarray(self.flow(z, p), float)
            self.n_flows += 1
        return z / self.z_scale

    def _map_jac(self, y, p):
        """``F^k(y)``, ``dF^k/dy`` and ``dF^k/dp_scaled``, all scaled."""
        n = self.n
        if self.flow_jac is not None:
            z = np.asarray(y, float) * self.z_scale
            phi = np.eye(n)
            dzp = np.zeros(n)
            for _ in range(self.periods):
                z, a, b = self.flow_jac(z, p)
                self.n_flows += 1
                phi = a @ phi
                dzp = a @ dzp + b
            ys = z / self.z_scale
            jz = phi * self.z_scale[None, :] / self.z_scale[:, None]
            jp = dzp * self.p_scale / self.z_scale
            return ys, jz, jp
        base = self.map_scaled(y, p)
        h = self.fd_step
        jz = np.empty((n, n))
        for j in range(n):
            yy = np.array(y, float)
            yy[j] += h
            jz[:, j] = (self.map_scaled(yy, p) - base) / h
        jp = (self.map_scaled(y, p + h * self.p_scale) - base) / h
        return base, jz, jp

    # -- residuals (nnm.continuation's contract) -----------------------------------------
    def value(self, x) -> np.ndarray:
        """Residual ``F^k(y) - y`` only (the chord corrector's evaluation)."""
        x = np.asarray(x, float)
        return self.map_scaled(x[:self.n], x[self.n] * self.p_scale) - x[:self.n]

    def __call__(self, x):
        """Residual and Jacobian, shapes (n,), (n, n + 1); the monodromy is kept for :meth:`monodromy`."""
        x = np.asarray(x, float)
        y, p = x[:self.n], x[self.n] * self.p_scale
        ys, jz, jp = self._map_jac(y, p)
        self._last = {"x": x.copy(), "monodromy": jz}
        r = ys - y
        jac = np.hstack([jz - np.eye(self.n), jp[:, None]])
        return r, jac

    def monodromy(self, x, jac=None) -> np.ndarray:
        """Scaled monodromy ``dF^k/dy`` at ``x`` (from ``jac`` = :meth:`__call__`'s if given)."""
        if jac is not None:
            return np.asarray(jac)[:self.n, :self.n] + np.eye(self.n)
        if self._last and np.array_equal(self._last["x"], np.asarray(x, float)):
            return self._last["monodromy"]
        return self(x)[1][:, :self.n] + np.eye(self.n)

    def at_parameter(self, p: float):
        """The square residual ``y -> (F^k(y) - y, dF^k/dy - I)`` at a fixed parameter (for :func:`newton`)."""
        outer = self

        class _Fixed:
            def value(self, y):
                return outer.map_scaled(y, p) - np.asarray(y, float)

            def __call__(self, y):
                r, jac = outer(np.append(y, p / outer.p_scale))
                return r, jac[:, :outer.n]

        return _Fixed()


@dataclass(frozen=True)
class Orbit:
    """One periodic orbit of a forced system.

    Attributes
    ----------
    z0 : ndarray, shape (n,)
        State at the section (physical units).
    parameter : float
    residual : float
        ``|F^k(z0) - z0| / max(|z0|, 1)`` in scaled units (inf-norm).
    multipliers : ndarray of complex, shape (n,)
        Floquet multipliers, sorted by decreasing modulus.
    eigenvectors : ndarray of complex, shape (n, n)
        Their eigenvectors as columns (scaled units).
    iterations : int
    converged : bool
    """

    z0: np.ndarray
    parameter: float
    residual: float
    multipliers: np.ndarray
    eigenvectors: np.ndarray
    iterations: int
    converged: bool

    @property
    def stable(self) -> bool:
        """All multipliers inside the unit circle."""
        return bool(np.max(np.abs(self.multipliers)) < 1.0)


def floquet(monodromy: np.ndarray):
    """Multipliers (sorted by decreasing modulus) and eigenvectors of a monodromy matrix."""
    mu, vec = np.linalg.eig(np.asarray(monodromy, float))
    order = np.argsort(-np.abs(mu), kind="stable")
    return mu[order], vec[:, order]


def relative_residual(problem: ForcedOrbitProblem, x) -> float:
    """``|F^k(y) - y|_inf / max(|y|_inf, 1)`` in scaled units at ``x``."""
    x = np.asarray(x, float)
    return float(np.max(np.abs(problem.value(x))) / max(np.max(np.abs(x[:problem.n])), 1.0))


def solve_orbit(problem: ForcedOrbitProblem, z_guess, p: float, *, tol: float = 1e-10,
                max_iter: int = 20) -> Orbit:
    """Newton on the fixed-period residual at parameter ``p`` from ``z_guess`` (physical units).

    ``tol`` bounds the last correction (scaled, relative to ``1 + |y|``, :func:`newton`).
    """
    y0 = np.asarray(z_guess, float) / problem.z_scale
    res = newton(problem.at_parameter(p), y0, tol=tol, max_iter=max_iter)
    x = np.append(res.x, p / problem.p_scale)
    r, jac = problem(x)
    mu, vec = floquet(jac[:, :problem.n] + np.eye(problem.n))
    resid = float(np.max(np.abs(r)) / max(np.max(np.abs(res.x)), 1.0))
    return Orbit(res.x * problem.z_scale, float(p), resid, mu, vec, res.iterations, res.success)


@dataclass(frozen=True)
class ForcedBranch:
    """A continued branch of periodic orbits.

    Attributes
    ----------
    parameter : ndarray, shape (m,)
    z0 : ndarray, shape (m, n)
        Section states (physical units).
    multipliers : ndarray of complex, shape (m, n)
        Sorted by decreasing modulus.
    dominant : ndarray of int, shape (m, n)
        Index of each multiplier's eigenvector's largest scaled component.
    stable : ndarray of bool, shape (m,)
    tangent_p : ndarray, shape (m,)
        Parameter component of the unit tangent (its sign change marks a fold).
    periods : int
    continuation : ContinuationResult
    """

    parameter: np.ndarray
    z0: np.ndarray
    multipliers: np.ndarray
    dominant: np.ndarray
    stable: np.ndarray
    tangent_p: np.ndarray
    periods: int
    continuation: ContinuationResult


def continue_orbits(problem: ForcedOrbitProblem, orbit: Orbit, *, direction: float, step: StepControl,
                    p_range: tuple[float, float] | None = None, chord: bool = True,
                    on_point: Callable[[float, int], None] | None = None) -> ForcedBranch:
    """Pseudo-arclength continuation from a converged :class:`Orbit`.

    Parameters
    ----------
    direction : float
        +1 to start towards larger ``p``, -1 towards smaller.
    step : StepControl
        Arclength steps in scaled units.
    p_range : (lo, hi), optional
        Stop once the parameter leaves it (the point outside is kept).
    chord : bool, default True
        Chord corrector (one flow per iteration, one Jacobian per point).
    on_point : callable ``(p, n_points)``, optional
        Called on every accepted point (progress; may raise KeyboardInterrupt).
    """
    x0 = problem.to_scaled(orbit.z0, orbit.parameter)
    d = np.zeros(problem.n + 1)
    d[-1] = np.sign(direction) or 1.0
    count = [1]
    last = [None]

    def stop(x):
        # continue_branch asks again after a rejected step, with the same point: count it once
        p = float(x[-1]) * problem.p_scale
        if last[0] is not x:
            last[0] = x
            count[0] += 1
            if on_point is not None:
                on_point(p, count[0])
        return p_range is not None and not (min(p_range) <= p <= max(p_range))

    jac0 = problem(x0)[1]
    res = continue_branch(problem, x0, direction=d, step=step, stop=stop, jac0=jac0, chord=chord)
    n = problem.n
    mus, doms, zs = [], [], []
    for x, jac in zip(res.x, res.jac):
        mu, vec = floquet(jac[:, :n] + np.eye(n))
        mus.append(mu)
        doms.append(np.argmax(np.abs(vec), axis=0))
        zs.append(x[:n] * problem.z_scale)
    mus = np.array(mus)
    return ForcedBranch(parameter=res.x[:, -1] * problem.p_scale, z0=np.array(zs), multipliers=mus,
                        dominant=np.array(doms), stable=np.max(np.abs(mus), axis=1) < 1.0,
                        tangent_p=res.tangent[:, -1], periods=problem.periods, continuation=res)


def join_branches(down: ForcedBranch, up: ForcedBranch) -> ForcedBranch:
    """One branch from two continuations that start at the same orbit in opposite directions:
    ``down`` reversed (its tangents flipped, so the whole branch is oriented along ``up``), then ``up``
    (the shared start point once)."""
    from dataclasses import replace

    def cat(a, b, flip=False):
        head = a[:0:-1]
        return np.concatenate([-head if flip else head, b])

    c0, c1 = down.continuation, up.continuation
    cont = replace(c1, x=cat(c0.x, c1.x), tangent=cat(c0.tangent, c1.tangent, True), ds=cat(c0.ds, c1.ds),
                   iterations=cat(c0.iterations, c1.iterations), jac=cat(c0.jac, c1.jac),
                   success=c0.success and c1.success, message=f"{c0.message}; {c1.message}",
                   n_rejected=c0.n_rejected + c1.n_rejected)
    return ForcedBranch(parameter=cat(down.parameter, up.parameter), z0=cat(down.z0, up.z0),
                        multipliers=cat(down.multipliers, up.multipliers), dominant=cat(down.dominant, up.dominant),
                        stable=cat(down.stable, up.stable), tangent_p=cat(down.tangent_p, up.tangent_p, True),
                        periods=up.periods, continuation=cont)


@dataclass(frozen=True)
class Bifurcation:
    """A detected bifurcation between two branch points.

    Attributes
    ----------
    type : str
        ``"fold"``, ``"branch_point"`` (real multiplier through +1 without a turn),
        ``"period_doubling"`` (real through -1) or ``"neimark_sacker"`` (complex pair through |mu| = 1).
    parameter : float
        Linearly interpolated where ``|mu| = 1`` (at a fold: where the tangent's parameter component vanishes).
    multiplier : complex
        The crossing multiplier, interpolated to the same place.
    index : int
        The branch point after the crossing.
    """

    type: str
    parameter: float
    multiplier: complex
    index: int


def _kinds(mu: np.ndarray):
    """Counts of multipliers outside the unit circle: real positive, real negative, complex."""
    out = np.abs(mu) > 1.0
    real = np.abs(mu.imag) <= REAL_TOL * np.maximum(np.abs(mu), 1e-300)
    return (int(np.sum(out & real & (mu.real > 0))), int(np.sum(out & real & (mu.real < 0))),
            int(np.sum(out & ~real)))


def detect_bifurcations(branch: ForcedBranch) -> list[Bifurcation]:
    """Folds, real multipliers through +1 / -1 and complex pairs leaving the unit circle along ``branch``.

    Between consecutive points the count of multipliers outside the unit circle of each kind
    (:func:`_kinds`) is compared; a change is one crossing, located by linear interpolation
    of the crossing multiplier's modulus to 1. A sign change of the tangent's parameter
    component is a fold (where a real multiplier passes +1 too); a +1 crossing without one is
    reported as a branch point (a pitchfork or transcritical point of the map).
    """
    out: list[Bifurcation] = []
    p, mu, tp = branch.parameter, branch.multipliers, branch.tangent_p
    for i in range(1, p.size):
        k0, k1 = _kinds(mu[i - 1]), _kinds(mu[i])
        fold = np.sign(tp[i]) != np.sign(tp[i - 1]) and tp[i] != 0 and tp[i - 1] != 0
        if fold:
            s = tp[i - 1] / (tp[i - 1] - tp[i])
            j = int(np.argmin(np.abs(mu[i] - 1.0)))
            out.append(Bifurcation("fold", float(p[i - 1] + s * (p[i] - p[i - 1])), complex(mu[i, j]), i))
        for kind, a, b in (("branch_point", k0[0], k1[0]), ("period_doubling", k0[1], k1[1]),
                           ("neimark_sacker", k0[2], k1[2])):
            if a == b or (kind == "branch_point" and fold):
                continue
            target = {"branch_point": 1.0, "period_doubling": -1.0}.get(kind)
            if target is None:
                cands = np.flatnonzero(np.abs(mu[i].imag) > REAL_TOL * np.abs(mu[i]))
            else:
                cands = np.flatnonzero(np.sign(mu[i].real) == np.sign(target))
            j = int(cands[np.argmin(np.abs(np.abs(mu[i, cands]) - 1.0))]) if cands.size else 0
            j0 = int(np.argmin(np.abs(mu[i - 1] - mu[i, j])))
            m0, m1 = abs(mu[i - 1, j0]), abs(mu[i, j])
            s = 0.5 if m1 == m0 else float(np.clip((1.0 - m0) / (m1 - m0), 0.0, 1.0))
            out.append(Bifurcation(kind, float(p[i - 1] + s * (p[i] - p[i - 1])),
                                   complex(mu[i - 1, j0] + s * (mu[i, j] - mu[i - 1, j0])), i))
    return out


def refine_bifurcation(problem: ForcedOrbitProblem, branch: ForcedBranch, bif: Bifurcation, *,
                       xtol: float | None = None, tol: float = 1e-10) -> Bifurcation:
    """Locate a multiplier crossing (``branch_point``, ``period_doubling``, ``neimark_sacker``)
    between its two branch points: Brent's method on ``|mu(p)| - 1``, each ``mu(p)`` from the
    orbit solved at fixed ``p`` (Newton from the state interpolated between the two points).

    The linear interpolation of :func:`detect_bifurcations` is poor where the crossing
    multiplier was born from a complex pair just before (``|mu|`` then grows like a square
    root). Folds are returned unchanged (the tangent interpolation locates them). ``xtol``:
    absolute tolerance in ``p`` (default 1e-8 of the parameter's scale).
    """
    from scipy.optimize import brentq

    if bif.type == "fold":
        return bif
    i = bif.index
    p0, p1 = float(branch.parameter[i - 1]), float(branch.parameter[i])
    z0, z1 = branch.z0[i - 1], branch.z0[i]
    target = {"branch_point": 1.0, "period_doubling": -1.0}.get(bif.type)
    found = {}

    def crossing_mu(p):
        s = 0.0 if p1 == p0 else (p - p0) / (p1 - p0)
        orb = solve_orbit(problem, z0 + s * (z1 - z0), p, tol=tol)
        mu = orb.multipliers
        if target is None:
            cands = mu[np.abs(mu.imag) > REAL_TOL * np.abs(mu)]
        else:
            cands = mu[(np.abs(mu.imag) <= REAL_TOL * np.abs(mu)) & (np.sign(mu.real) == target)]
        if cands.size == 0:
            cands = mu
        m = cands[np.argmin(np.abs(np.abs(cands) - 1.0))]
        found[p] = m
        return abs(m) - 1.0

    g0, g1 = crossing_mu(p0), crossing_mu(p1)
    if g0 * g1 > 0:
        return bif
    xt = 1e-8 * problem.p_scale if xtol is None else xtol
    p = brentq(crossing_mu, min(p0, p1), max(p0, p1), xtol=xt) if g0 * g1 < 0 else (p0 if g0 == 0 else p1)
    crossing_mu(p)
    return Bifurcation(bif.type, float(p), complex(found[p]), i)


def period_doubling_guess(branch: ForcedBranch, bif: Bifurcation, amplitude: float, problem: ForcedOrbitProblem):
    """Start state of the period-2 branch born at a period doubling: the orbit after the
    crossing pushed along the eigenvector of the multiplier near -1 by ``amplitude`` (scaled units).

    Returns ``(z_guess, p)`` in physical units, for :func:`solve_orbit` on a problem with
    ``periods = 2 * branch.periods``.
    """
    i = bif.index
    n = problem.n
    jac = branch.continuation.jac[i]
    mu, vec = floquet(jac[:, :n] + np.eye(n))
    j = int(np.argmin(np.abs(mu + 1.0)))
    v = np.real(vec[:, j])
    v = v / np.max(np.abs(v))
    y = branch.z0[i] / problem.z_scale + amplitude * v
    return y * problem.z_scale, float(branch.parameter[i])


__all__ = ["ForcedOrbitProblem", "Orbit", "ForcedBranch", "Bifurcation", "floquet", "relative_residual",
           "solve_orbit", "continue_orbits", "join_branches", "refine_bifurcation", "detect_bifurcations", "period_doubling_guess", "REAL_TOL"]
