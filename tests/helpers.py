"""Shared test helpers."""
from __future__ import annotations

from pistones.analysis.study.cache import METRICS, Task
from pistones.models import default_params


def conservative_params(**extra):
    """Default set with gravity and every damping off (energy is then conserved)."""
    over = {"engine.gravity": 0.0, "contact.zeta": 0.0, "nes.c_t": 0.0}
    over.update(extra)
    return default_params().with_values(over)


def short_run(cycles=1, **extra):
    """Default parameters with a short run."""
    over = {"run.cycles": cycles, "run.stat_cycles": min(cycles, 10)}
    over.update(extra)
    return default_params().with_values(over)


# --------------------------------------------------------------------------- stand-in runners
# Module-level here (not in a test module) so that spawned dask workers can import them by
# name: pytest imports test modules by path, which worker processes cannot repeat.

def _cycles(task):
    n, cyc = task.params.run.stat_cycles, task.params.run.cycles
    return list(range(cyc - n + 1, cyc + 1)), n


def analytic_runner(task: Task) -> dict:
    """Stand-in simulation with a known front.

    u = (eps - 5)/15, v = (k_t - 10)/100, w = c_t/0.04. Baseline: every metric 1 (power
    loss 100 W). Design: the four severities 1 - 0.5 u + v^2 (severity improvement
    100 (0.5 u - v^2) %), NoI and ET as the baseline (0 %), power loss 100 (1 + 0.5 u^2 + w)
    (increase 50 u^2 + 100 w %). Front: v = w = 0, increase = severity^2 / 50, severity 0..50.
    """
    cycles, n = _cycles(task)
    vals = {m: 1.0 for m in METRICS}
    vals["power_loss_mean"] = 100.0
    if task.nes:
        p = task.params.nes
        u, v, w = (p.mass_ratio - 5.0) / 15.0, (p.k_t - 10.0) / 100.0, p.c_t / 0.04
        for m in ("et_acc_max", "et_acc_min", "eb_acc_max", "eb_acc_min"):
            vals[m] = 1.0 - 0.5 * u + v * v
        vals["power_loss_mean"] = 100.0 * (1.0 + 0.5 * u * u + w)
    return {"status": "ok", "message": "success", "cycles": cycles,
            "metrics": {m: [x] * n for m, x in vals.items()}, "solve_s": 0.0, "stats": {}}


def asperity_share_pair(params, label: str):
    """One cycle of ``params`` on Exudyn (default step) and on the direct ODE: their first cycle's ``asperity_share``
    (Exudyn's, the ODE's), printed under ``label``; both runs must succeed."""
    from pistones.analysis.backends.exudyn.run import run_exudyn
    from pistones.analysis.backends.simulate import simulate

    x = run_exudyn(params, nes=False, cycles=1, store="all")
    o = simulate(params, backend="ode", nes=False)
    assert x.success and o.success, (x.message, o.message)
    a, b = float(x.cycle_metrics["asperity_share"][0]), float(o.cycle_metrics["asperity_share"][0])
    print(f"asperity share, {label}: Exudyn {a:.6g}, ODE {b:.6g}")
    return a, b


def backward_euler_patch_load(films, period, nsteps, dx, dy, eta, u, **wall):
    """An independent march of a patch's film load (docs/lubrication.md s.11.3.2, s.11.3.6): ``nsteps`` backward-Euler
    steps of :func:`pistones.models.film.ehl.solve_elastic` over ``[0, period]`` (mass-conserving, the deformed
    ``theta h`` in its time term, its dense Newton from the last step's fields), ``films(t) -> (hn, hx, hy)`` the
    rigid gaps, ``wall`` its ``stiffness=`` or ``compliance=``. Returns the times and the load (trapezoid, N)."""
    import numpy as np

    from pistones.models.film.ehl import solve_elastic

    hn0 = films(0.0)[0]
    wx = np.ones(hn0.shape[0])
    wx[0] = wx[-1] = 0.5
    wy = np.ones(hn0.shape[1])
    wy[0] = wy[-1] = 0.5
    dt = period / nsteps
    tho = hn0.copy()
    p = th = None
    tm, wm = [0.0], [0.0]
    for s in range(1, nsteps + 1):
        hn, hx, hy = films(s * dt)
        p, th, h, it = solve_elastic(hn, hx, hy, dx, dy, eta, u, cavitation="mass-conserving", dt=dt, theta_h_old=tho,
                                     p0=p, theta0=th, **wall)
        assert it > 0
        tho = th * h
        tm.append(s * dt)
        wm.append(float((wx[:, None] * wy[None, :] * p).sum() * dx * dy))
    return np.array(tm), np.array(wm)


def content_jacobian_at(FP, t, y, args):
    """The direct ODE's content-run rates and Jacobian (:func:`~pistones.analysis.backends.ode.content_run._jac_analytic`)
    at ``(t, y)``, ``args`` those of ``dynamic_rhs`` after ``(t, y)``; the difference steps as the run's."""
    import numpy as np

    from pistones.models.film import content_skirt as cs
    from pistones.models.film.skirt import FP_NC, FP_NY
    from pistones.analysis.backends.ode.content_run import _jac_analytic, dynamic_rhs, layout

    n = y.size
    nc = cs.n_content(FP)
    m_, ny = int(FP[FP_NC]) // 2, int(FP[FP_NY])
    f0 = np.zeros(n)
    dynamic_rhs(t, y, *args, f0)
    scale = np.ones(n)
    scale[:3], scale[3:6] = 1e-11, 1e-8
    scale[layout(FP, True)["content"]] = 1e-13
    J = np.zeros((n, n))
    _jac_analytic(t, y, f0, *args, scale, J, np.zeros((5, m_ + 1, ny + 1)), np.zeros((6, m_ + 1, ny + 1)),
                  np.zeros((3, nc)))
    return f0, J


def random_content_case(rng, nx, ny, sym, k, kasp, sigma, hf):
    """A random patch for the content film's node tests (tests/models/test_film_content.py, test_film_compliance.py):
    a bowl-shaped rigid gap with a wavy tilt on ``(nx + 1) x (ny + 1)`` nodes (some of it in asperity range), the
    contents 0.6-1.6 times each node's just-full content on a Winkler wall of stiffness ``k``, random edge fills.
    Returns ``c, hrn, hrx, hry, theta_bc, dx, dy``."""
    import numpy as np

    from pistones.models.film import content as C

    dx, dy = 1.1e-3, 0.6e-3
    xs, ys = np.arange(nx + 1) * dx, np.arange(ny + 1) * dy
    a, b, s = rng.uniform(0.2, 0.8), rng.uniform(0.2, 0.8), rng.uniform(-2e-6, 3e-6)

    def gap(x, y):
        return 1.2e-6 + s * np.sin(4.0 * x / xs[-1]) + 9e-6 * ((x / xs[-1] - a) ** 2 + (y / ys[-1] - b) ** 2)
    hrn = gap(xs[:, None], ys[None, :])
    hrx = gap(0.5 * (xs[1:] + xs[:-1])[:, None], ys[None, :])
    hry = gap(xs[:, None], 0.5 * (ys[1:] + ys[:-1])[None, :])
    c0 = np.vectorize(lambda h: C.dry_gap(h, 1.0 / k, kasp, 1.0 / sigma, hf)[1])(hrn)
    c = c0 * rng.uniform(0.6, 1.6, hrn.shape)
    tbc = rng.uniform(0.3, 1.0, hrn.shape)
    return c, hrn, hrx, hry, tbc, dx, dy
