"""Fixed-period shooting, continuation and bifurcation detection of forced systems (pistones.nnm.forced).

References: the forced Duffing oscillator's first-order harmonic balance and its fold points;
the damped Mathieu equation's transition curves from the project's Floquet-chart integrator
(:func:`pistones.models.floquet._rk4_fundamental`, fixed-step RK4 on the
fundamental matrix, an independent integration); Liouville's formula for the multipliers'
product.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from pistones.nnm.continuation import StepControl
from pistones.nnm.forced import (ForcedOrbitProblem, continue_orbits, detect_bifurcations, join_branches,
                                 period_doubling_guess, refine_bifurcation, relative_residual, solve_orbit)
from pistones.nnm.systems.forced import DampedMathieu, ForcedDuffing

DUFFING = ForcedDuffing(c=0.05, k=1.0, alpha=0.05, force=0.1, rtol=1e-10)


def _duffing_branch():
    prob = ForcedOrbitProblem(DUFFING.flow, [1.0, 1.0], 1.0, flow_jac=DUFFING.flow_jac)
    orbit = solve_orbit(prob, [0.0, 0.0], 0.95)
    step = StepControl(ds0=0.02, ds_max=0.08, max_relative_step=None, max_steps=120, tol=1e-9)
    return prob, orbit, continue_orbits(prob, orbit, direction=1.0, step=step, p_range=(0.95, 1.12), chord=False)


@pytest.fixture(scope="module")
def duffing_branch():
    return _duffing_branch()


def test_duffing_folds_match_harmonic_balance(duffing_branch):
    """The two folds of the hardening response curve (jump up, jump down) at the harmonic-balance
    frequencies, within 0.05 % (first-order HB is exact to O(alpha^2 A^4) here)."""
    _, _, branch = duffing_branch
    folds = sorted(b.parameter for b in detect_bifurcations(branch) if b.type == "fold")
    hb = DUFFING.hb_folds()
    assert len(folds) == 2 and hb.size == 2
    np.testing.assert_allclose(folds, hb, rtol=5e-4)
    # the middle branch between the folds is unstable, the outer ones stable
    assert not branch.stable.all() and branch.stable[0] and branch.stable[-1]


def test_duffing_amplitude_matches_harmonic_balance(duffing_branch):
    """The orbit's fundamental harmonic ``A`` (Fourier over 128 samples) satisfies the first-order
    harmonic balance ``sqrt((k - w^2 + 3/4 alpha A^2)^2 + (c w)^2) A = F`` within 0.5 % of F on
    every part of the curve (lower, middle, upper). HB drops the third harmonic, so its error grows
    with the amplitude (about as A^4): 3.8e-3 at A = 1.7, below 1e-4 at A < 0.7 (measured)."""
    _, _, branch = duffing_branch
    d = DUFFING
    worst_small, worst = 0.0, 0.0
    for z, w in zip(branch.z0, branch.parameter):
        x = d.samples(z, w, 128)
        t = np.linspace(0.0, 2 * np.pi / w, 128, endpoint=False)
        amp = abs(2 * np.mean(x * np.exp(-1j * w * t)))
        g = abs(math.sqrt((d.k - w * w + 0.75 * d.alpha * amp ** 2) ** 2 + (d.c * w) ** 2) * amp - d.force) / d.force
        worst = max(worst, g)
        if amp < 0.7:
            worst_small = max(worst_small, g)
    assert worst < 5e-3
    assert worst_small < 1e-4


def test_residual_and_liouville_on_smooth_orbit(duffing_branch):
    """Orbit residual below 1e-8 relative; det(monodromy) = prod(mu) = exp(-c T) (Liouville) to 1e-8
    with the variational equations and to 1e-5 with finite differences of the flow map."""
    prob, orbit, _ = duffing_branch
    assert orbit.converged and orbit.residual < 1e-8
    period = 2 * math.pi / orbit.parameter
    exact = math.exp(-DUFFING.c * period)
    assert abs(np.prod(orbit.multipliers).real - exact) < 1e-8
    fd = ForcedOrbitProblem(DUFFING.flow, [1.0, 1.0], 1.0, fd_step=1e-6)
    o2 = solve_orbit(fd, orbit.z0, orbit.parameter)
    assert relative_residual(fd, fd.to_scaled(o2.z0, o2.parameter)) < 1e-8
    assert abs(np.prod(o2.multipliers).real - exact) < 1e-5
    np.testing.assert_allclose(np.sort(np.abs(o2.multipliers)), np.sort(np.abs(orbit.multipliers)), atol=1e-5)


def _floquet_chart_boundary(m: DampedMathieu, lo: float, hi: float) -> float:
    """delta where the Floquet chart's max|mu| crosses 1 in [lo, hi] (fixed-step RK4, 2048 steps: error ~1e-11)."""
    from pistones.models.floquet import _rk4_fundamental

    n = 2048
    theta = np.arange(2 * n + 1) * (math.pi / n)

    def excess(delta):
        mon = _rk4_fundamental(m.c, delta + m.eps * np.cos(theta), 1)
        return max(abs(np.linalg.eigvals(mon))) - 1.0

    return brentq(excess, lo, hi, xtol=1e-12)


def test_mathieu_transition_curves_against_floquet_chart():
    """Continuing the trivial orbit of the damped Mathieu equation in delta across the first
    tongue: two period doublings (a multiplier through -1), located (refine_bifurcation) at the
    Floquet chart's transition curves within 1e-7."""
    m = DampedMathieu(c=0.02, eps=0.2, rtol=1e-10)
    prob = ForcedOrbitProblem(m.flow, [1.0, 1.0], 1.0, flow_jac=m.flow_jac)
    orbit = solve_orbit(prob, [0.0, 0.0], 0.08)
    assert orbit.stable
    step = StepControl(ds0=0.02, ds_max=0.02, max_relative_step=None, max_steps=40, tol=1e-10)
    branch = continue_orbits(prob, orbit, direction=1.0, step=step, p_range=(0.08, 0.42), chord=False)
    found = [b for b in detect_bifurcations(branch) if b.type == "period_doubling"]
    pds = sorted(refine_bifurcation(prob, branch, b).parameter for b in found)
    # first-order harmonic balance places the curves near 1/4 -+ sqrt(eps^2 - c^2)/2
    half = 0.5 * math.sqrt(m.eps ** 2 - m.c ** 2)
    ref = [_floquet_chart_boundary(m, 0.25 - half - 0.05, 0.25 - 0.01),
           _floquet_chart_boundary(m, 0.25 + 0.01, 0.25 + half + 0.05)]
    assert len(pds) == 2
    np.testing.assert_allclose(pds, ref, atol=1e-7)
    # Liouville: the product of the multipliers is exp(-2 pi c) all along the branch
    np.testing.assert_allclose(np.prod(branch.multipliers, axis=1).real, math.exp(-2 * math.pi * m.c), atol=1e-8)


def test_join_branches_orders_parameter(duffing_branch):
    """Two half-branches joined: the down half reversed, the shared start once, tangents oriented along up."""
    prob, orbit, up = duffing_branch
    step = StepControl(ds0=0.02, ds_max=0.05, max_relative_step=None, max_steps=3, tol=1e-9)
    down = continue_orbits(prob, orbit, direction=-1.0, step=step, p_range=(0.8, 1.2), chord=False)
    both = join_branches(down, up)
    assert both.parameter.size == down.parameter.size + up.parameter.size - 1
    k = down.parameter.size - 1
    assert both.parameter[k] == orbit.parameter and np.all(np.diff(both.parameter[:k + 2]) > 0)
    assert np.all(both.tangent_p[:k + 2] > 0)


def test_chord_corrector_follows_the_same_curve():
    """The chord corrector (one flow per iteration) lands on the same orbits as full Newton."""
    prob = ForcedOrbitProblem(DUFFING.flow, [1.0, 1.0], 1.0, flow_jac=DUFFING.flow_jac)
    orbit = solve_orbit(prob, [0.0, 0.0], 0.8)
    step = StepControl(ds0=0.02, ds_max=0.02, max_relative_step=None, max_steps=5, tol=1e-11)
    a = continue_orbits(prob, orbit, direction=1.0, step=step, chord=False)
    b = continue_orbits(prob, orbit, direction=1.0, step=step, chord=True)
    for p, z in zip(b.parameter, b.z0):
        ref = solve_orbit(prob, z, p)
        np.testing.assert_allclose(z, ref.z0, atol=1e-9)
    assert a.parameter.size == b.parameter.size


def test_branch_switching_at_period_doubling_finds_the_period_two_orbit():
    """Mathieu-Duffing ``x'' + 0.02 x' + (delta + 0.2 cos t) x + x^3 = 0``: past the first tongue's
    lower transition curve the trivial orbit is unstable and a period-2 (4 pi) orbit is born.
    From the orbit pushed along the -1 eigenvector, Newton on F o F converges to it: nontrivial,
    stable, and ``F(z) = -z`` to 1e-9 (the equation is odd in x, so the two halves mirror)."""
    m = DampedMathieu(c=0.02, eps=0.2, rtol=1e-10, alpha=1.0)
    prob = ForcedOrbitProblem(m.flow, [1.0, 1.0], 1.0, flow_jac=m.flow_jac)
    step = StepControl(ds0=0.02, ds_max=0.02, max_relative_step=None, max_steps=10, tol=1e-10)
    branch = continue_orbits(prob, solve_orbit(prob, [0.0, 0.0], 0.08), direction=1.0, step=step,
                             p_range=(0.08, 0.2), chord=False)
    pd = next(b for b in detect_bifurcations(branch) if b.type == "period_doubling")
    assert not branch.stable[pd.index]
    prob2 = ForcedOrbitProblem(m.flow, [1.0, 1.0], 1.0, flow_jac=m.flow_jac, periods=2)
    z, p = period_doubling_guess(branch, pd, 0.3, prob2)
    orbit2 = solve_orbit(prob2, z, p)
    assert orbit2.converged and orbit2.residual < 1e-10
    assert np.max(np.abs(orbit2.z0)) > 0.1
    np.testing.assert_allclose(m.flow(orbit2.z0, p), -orbit2.z0, atol=1e-9)
    assert orbit2.stable


def _synthetic_branch(mus, tangent_p=None):
    from pistones.nnm.forced import ForcedBranch

    mus = np.array(mus, complex)
    m = mus.shape[0]
    p = np.linspace(0.0, 1.0, m)
    return ForcedBranch(parameter=p, z0=np.zeros((m, mus.shape[1])), multipliers=mus,
                        dominant=np.zeros(mus.shape, int), stable=np.max(np.abs(mus), axis=1) < 1,
                        tangent_p=np.ones(m) if tangent_p is None else np.asarray(tangent_p, float), periods=1,
                        continuation=None)


@pytest.mark.parametrize("mus, kind, where", [
    ([[0.5j, -0.5j], [0.9 * np.exp(1j), 0.9 * np.exp(-1j)], [1.1 * np.exp(1j), 1.1 * np.exp(-1j)]], "neimark_sacker", 0.75),
    ([[-0.8, 0.1], [-0.9, 0.1], [-1.1, 0.1]], "period_doubling", 0.75),
    ([[0.8, 0.1], [0.9, 0.1], [1.1, 0.1]], "branch_point", 0.75),
])
def test_detect_bifurcation_types(mus, kind, where):
    """Each kind of crossing is named and located by linear interpolation of |mu| to 1."""
    bifs = detect_bifurcations(_synthetic_branch(mus))
    assert [b.type for b in bifs] == [kind]
    assert bifs[0].parameter == pytest.approx(where, abs=1e-9) and abs(abs(bifs[0].multiplier) - 1) < 1e-9


def test_fold_is_reported_once_not_as_branch_point():
    """A turn of the parameter with a real multiplier through +1 is one fold, located where the tangent vanishes."""
    bifs = detect_bifurcations(_synthetic_branch([[0.9, 0.1], [1.1, 0.1]], tangent_p=[1.0, -3.0]))
    assert [b.type for b in bifs] == ["fold"]
    assert bifs[0].parameter == pytest.approx(0.25)
