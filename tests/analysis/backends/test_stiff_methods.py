"""The tabled linearly implicit pairs of :mod:`pistones.analysis.backends.ode.stiff` (issue 26 item 4):
order conditions, observed orders on stiff problems with known solutions, and the order RODASP
loses without the exact Jacobian and ``df/dt`` (it is not a W-method)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pistones.analysis.backends.ode import stiff


def _conditions(m, w):
    """Hairer & Wanner's Rosenbrock order conditions up to order 4 (exact Jacobian, B-series trees) for
    weights ``w``: a tree whose root has one child takes ``B = a + g + gamma I`` (f' and J), more
    children the product of ``a``-sums. Returns {tree: residual}."""
    a = m.a
    B = m.a + m.g + m.gamma * np.eye(m.n_stages)
    one = np.ones(m.n_stages)
    al = a @ one
    return {"t": w @ one - 1.0,
            "[t]": w @ B @ one - 1 / 2,
            "[t,t]": w @ al ** 2 - 1 / 3, "[[t]]": w @ B @ B @ one - 1 / 6,
            "[t,t,t]": w @ al ** 3 - 1 / 4, "[t,[t]]": w @ (al * (a @ B @ one)) - 1 / 8,
            "[[t,t]]": w @ B @ al ** 2 - 1 / 12, "[[[t]]]": w @ B @ B @ B @ one - 1 / 24}


ORDER_OF = {"t": 1, "[t]": 2, "[t,t]": 3, "[[t]]": 3, "[t,t,t]": 4, "[t,[t]]": 4, "[[t,t]]": 4, "[[[t]]]": 4}


@pytest.mark.parametrize("name", list(stiff.METHODS))
def test_order_conditions_of_the_solution_and_the_embedded_pair(name):
    m = stiff.METHODS[name]
    for w, p in ((m.b, m.order), (m.bhat, m.est_order)):
        res = _conditions(m, w)
        held = [k for k, r in res.items() if ORDER_OF[k] <= p]
        assert all(abs(res[k]) < 1e-12 for k in held), (name, p, res)
        # and not one order more: the stated order is the order (the estimate measures the next term)
        assert p == 4 or max(abs(r) for k, r in res.items() if ORDER_OF[k] == p + 1) > 1e-6, (name, p, res)


def test_rodasp_is_stiffly_accurate_and_l_stable():
    m = stiff.RODASP
    # stiffly accurate: the solution is the last stage's argument plus its increment (b = last row of beta)
    beta = m.a + m.g
    assert np.allclose(m.b[:-1], beta[-1, :-1], atol=1e-15) and m.b[-1] == m.gamma
    assert np.allclose(m.bhat[:-2], m.a[-1, :-2], atol=1e-15) and m.bhat[-2] == m.a[-1, -2]
    assert np.allclose(m.alpha[-2:], 1.0, atol=1e-14)
    # stability function R(z) = 1 + z b^T (I - z B)^-1 1 vanishes at infinity
    B = m.a + m.g + m.gamma * np.eye(6)
    for z in (-1e8, -1e12, 1e10j):
        r = 1 + z * m.b @ np.linalg.solve(np.eye(6) - z * B, np.ones(6))
        assert abs(r) < 1e-6, (z, r)
    for z in (-0.5, -10.0, 5j, -1 + 20j):
        assert abs(1 + z * m.b @ np.linalg.solve(np.eye(6) - z * B, np.ones(6))) <= 1.0


def _prothero_robinson(lam):
    # y' = lam (y - sin t) + cos t, y(0) = 0: exact y = sin t (non-autonomous: tests df/dt)
    def fun(t, y):
        return np.array([lam * (y[0] - math.sin(t)) + math.cos(t)])

    def jac(t, y):
        return np.array([[lam]]), np.array([-lam * math.cos(t) - math.sin(t)])

    return fun, jac


def _kaps(eps):
    # Kaps' problem: y1' = -(1/eps + 2) y1 + y2^2 / eps, y2' = y1 - y2 - y2^2, y(0) = (1, 1):
    # exact y = (e^-2t, e^-t) for any eps (nonlinear, stiff for small eps)
    def fun(t, y):
        return np.array([-(1 / eps + 2) * y[0] + y[1] ** 2 / eps, y[0] - y[1] - y[1] ** 2])

    def jac(t, y):
        return np.array([[-(1 / eps + 2), 2 * y[1] / eps], [1.0, -1.0 - 2 * y[1]]]), np.zeros(2)

    return fun, jac


def _orders(method, fun, jac, y0, exact, steps=(10, 20, 40, 80), **kw):
    err = np.array([np.abs(stiff.solve_fixed(fun, jac, 0.0, y0, 1.0, n, method=method, **kw)[0] - exact).max()
                    for n in steps])
    return err, np.log2(err[:-1] / err[1:])


KAPS_EXACT = np.array([math.exp(-2.0), math.exp(-1.0)])


def test_rodasp_order_four_on_a_linear_nonautonomous_and_a_nonlinear_stiff_problem():
    err, order = _orders("RODASP", *_prothero_robinson(-1.0), [0.0], math.sin(1.0))
    assert np.all(np.abs(order - 4.0) < 0.1), order
    for eps in (1.0, 1e-8):
        err, order = _orders("RODASP", *_kaps(eps), [1.0, 1.0], KAPS_EXACT)
        assert np.all(np.abs(order - 4.0) < 0.15) and err[-1] < 1e-9, (eps, err, order)


def test_tabled_ros34pw2_is_the_module_method():
    # the table holds the globals the compiled wet path steps with (factor_w, stage_state, stage_solve,
    # finish), and one step of those equals one step of the tabled solve_fixed bit for bit
    m = stiff.ROS34PW2
    assert m.gamma == stiff.GAMMA and m.n_stages == stiff.N_STAGES
    for tab, glob in ((m.a, stiff.A), (m.g, stiff.G), (m.b, stiff.B), (m.bhat, stiff.BHAT), (m.alpha, stiff.ALPHA),
                      (m.gamma_i, stiff.GAMMA_I)):
        assert np.array_equal(tab, glob)
    fun, jac = _kaps(1e-3)
    y, h = np.array([1.0, 1.0]), 0.05
    J, T = (np.ascontiguousarray(a, dtype=float) for a in jac(0.0, y))
    K, ytmp, tmp, y_new, err = np.zeros((4, 2)), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2)
    W, piv = np.zeros((2, 2)), np.zeros(2, dtype=np.int64)
    assert stiff.factor_w(J, h, 2, W, piv)
    for i in range(4):
        ti = stiff.stage_state(i, 0.0, y, h, K, ytmp)
        stiff.stage_solve(i, np.asarray(fun(ti, ytmp.copy()), dtype=float), h, J, T, 2, W, piv, K, tmp)
    stiff.finish(y, K, y_new, err)
    assert np.array_equal(y_new, stiff.solve_fixed(fun, jac, 0.0, y, h, 1)[0])
    err, order = _orders("ROS34PW2", *_kaps(1e-8), [1.0, 1.0], KAPS_EXACT)
    assert np.all(np.abs(order - 3.0) < 0.15), order


def test_rodasp_falls_to_order_one_without_the_exact_jacobian_or_the_time_derivative():
    # why the wet run gives RODASP the full Jacobian every step and df/dt (ROS34PW2 keeps 3: test_wet_ode)
    fun, _ = _kaps(1.0)

    def rough(t, y):
        return np.array([[-3.0, 2.0], [1.0, -3.0]]), np.zeros(2)

    _, order = _orders("RODASP", fun, rough, [1.0, 1.0], KAPS_EXACT)
    assert np.all(np.abs(order - 1.0) < 0.1), order
    _, order = _orders("RODASP", *_prothero_robinson(-1.0), [0.0], math.sin(1.0), with_t=False)
    assert np.all(np.abs(order - 1.0) < 0.1), order


# --------------------------------------------------------------------------- RODASP in the wet run

def test_wet_rodasp_run_is_closer_to_a_tight_reference_in_fewer_steps():
    """``method=1`` of the wet integrator (issue 26 item 4), first 3-DOF cycle from rest at the
    default tolerance: fewer than half ROS34PW2's steps, and its metrics against ROS34PW2 at rtol
    1e-10 within 3e-4 (measured 9.0e-5; ROS34PW2 at rtol 1e-8 errs by 7.5e-4). Without the cubic
    grid loads and the order-4 quadratures (``grid_loads=1, quad_order=1``) the same steps err
    by more than 3e-3 (measured 1.2e-2); with a lagging Jacobian (displacement columns every
    12th step) RODASP loses its order and needs more than twice the steps."""
    from pistones.analysis.backends.ode import integrator as ode
    from pistones.analysis.backends.ode import wet
    from pistones.analysis.backends.ode.loop import S_ACCEPTED, S_STATUS
    from pistones.analysis.backends.ode.wet_run import run_wet
    from pistones.models import default_params
    from pistones.models.pressure import pressure_table

    p = default_params().with_values({"contact.model": "reynolds", "run.cycles": 1, "run.stat_cycles": 1})
    tab = pressure_table(p)
    sched = ode.cycle_schedule(p, tab, 1)
    one, none = np.ones(1, np.bool_), np.zeros(1, np.bool_)
    kw = dict(nes=True, schedule=sched, eval_mask=one, keep_mask=none, table=tab)
    rp = dict(method=wet.WET_METHODS["RODASP"], jac_disp_every=1)
    ref = run_wet(p, **kw, rtol=1e-10, atol=1e-14)
    a = run_wet(p, **kw)
    b = run_wet(p, **kw, **rp)
    lin = run_wet(p, **kw, **rp, grid_loads=1, quad_order=1)
    lag = run_wet(p, **kw, method=wet.WET_METHODS["RODASP"], jac_disp_every=12)
    assert all(r[3][S_STATUS] == 0 for r in (ref, a, b, lin, lag))
    assert b[3][S_ACCEPTED] < 0.5 * a[3][S_ACCEPTED]
    assert lin[3][S_ACCEPTED] == b[3][S_ACCEPTED]            # the same steps: only the grid and quadratures differ
    assert lag[3][S_ACCEPTED] > 2.0 * b[3][S_ACCEPTED]
    r = ref[1][0]
    keep = np.isfinite(r) & (r != 0.0)

    def worst(run):
        return np.max(np.abs(run[1][0][keep] - r[keep]) / np.abs(r[keep]))

    assert worst(b) < 3e-4, worst(b)
    assert worst(b) < worst(a)
    assert worst(lin) > 3e-3, worst(lin)
    assert np.abs(b[2][:2] - ref[2][:2]).max() < 1e-10              # end state within 0.1 nm


def test_wet_rodasp_refuses_the_mass_conserving_film():
    from pistones.analysis.backends.ode import integrator as ode
    from pistones.analysis.backends.ode.wet_run import run_wet
    from pistones.models import default_params
    from pistones.models.pressure import pressure_table

    p = default_params().with_values({"contact.model": "reynolds", "lube.cavitation": "mass-conserving",
                                      "run.cycles": 1, "run.stat_cycles": 1})
    tab = pressure_table(p)
    one = np.ones(1, np.bool_)
    with pytest.raises(ValueError, match="RODASP"):
        run_wet(p, nes=True, schedule=ode.cycle_schedule(p, tab, 1), eval_mask=one, keep_mask=one, table=tab,
                method=1)
