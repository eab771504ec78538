"""The liner-film supply (lube.supply = "liner-film", models/film/supply.py; issue 21 item 2).

Checks: the liner's exchange with the ends conserves oil exactly and takes up a crossed cell
linearly; a starved leading end takes up exactly the oil the liner brings (the kernel's end
flux against ``U g`` times the side's width); a liner film that is thick enough gives the
flooded mass-conserving run bit for bit; a starved inlet's load follows the starved slider's
closed form; a coupled run closes its whole oil balance (film + liner + side leakage), counted
here from the states and the liner array independently of the run's own bookkeeping.
"""
import math

import numpy as np
import pytest

from pistones.models import default_params
from pistones.models.film import skirt as sk
from pistones.models.film import supply as sp

PM = default_params().with_values({"contact.model": "reynolds", "lube.cavitation": "mass-conserving"})
PL = PM.with_values({"lube.supply": "liner-film"})
C = PM.contact.clearance


def _grid():
    P = sk.pack_film_params(PL)
    return P, int(P[sk.FP_LINER_N]), P[sk.FP_LINER_DX]


def test_liner_grid_covers_the_skirt_travel():
    P, n, dx = _grid()
    lo, hi = sp.pin_travel(PL)
    a, ls = PL.piston.a, PL.piston.skirt_length
    x0 = P[sk.FP_LINER_X0]
    assert x0 < lo + a - ls and x0 + n * dx > hi + a
    assert hi - lo == pytest.approx(PL.engine.stroke, rel=1e-6)
    w = sk.film_work(P)
    o = sp.liner_slot(P)
    # the liner film is the last slot a caller reads; the kernel's scratch tail follows it
    assert np.all(w[o:o + 2 * n] == PL.lube.liner_film) and w.size == o + 2 * n + sk._tail_size(P)


def test_exchange_conserves_oil_exactly():
    P, n, dx = _grid()
    rng = np.random.default_rng(3)
    liner = rng.uniform(0.5e-6, 4e-6, 2 * n)
    width = sp.strip_width(P)
    x = P[sk.FP_LINER_X0] + 0.5 * n * dx
    total_q = 0.0
    deficit = 0.0
    v0 = sp.liner_oil_volume(P, liner)
    for _ in range(400):
        step = rng.uniform(-0.4, 0.4) * dx
        q = rng.uniform(-1.0, 1.0, 4) * 1e-6 * width * abs(step) + rng.uniform(-1, 1, 4) * 1e-14
        deficit += sp.liner_exchange(P, liner, q, x, x + step)
        total_q += q.sum()
        x += step
    v1 = sp.liner_oil_volume(P, liner)
    assert deficit == 0.0
    assert (v1 - v0) == pytest.approx(-total_q, rel=1e-12, abs=1e-12 * v0)
    assert liner.min() > -1e-18


def test_an_end_crossing_cells_takes_them_up_linearly():
    # a starved end takes what it meets, U g dt per width: after crossing 3 cells in 37 steps the
    # crossed liner is empty (a geometric take-up would leave ~e^-1 of every cell) and the cells
    # ahead untouched
    P, n, dx = _grid()
    g0 = 2e-6
    liner = np.full(2 * n, g0)
    width = sp.strip_width(P)
    x = P[sk.FP_LINER_X0] + 10 * dx
    ls = P[sk.FP_LS]
    for _ in range(37):
        step = 3 * dx / 37
        g = sp.ahead_film(P, liner[:n], x, 1)
        q = np.array([g * step * width, 0.0, 0.0, 0.0])
        assert sp.liner_exchange(P, liner, q, x, x + step) == 0.0
        x += step
    assert np.all(np.abs(liner[10:13]) < 1e-12 * g0)
    assert np.all(liner[13:n] == g0) and np.all(liner[:10] == g0)
    assert np.all(liner[n:] == g0)       # ATS and the bottom end untouched


def _call(theta_setter, state):
    P = sk.pack_film_params(PL)
    w = sk.film_work(P)
    t0, nt = sk.theta_offset(P), sk.n_theta(P)
    theta_setter(P, w[t0:t0 + nt], w)
    out = np.zeros(sk.N_OUT)
    sk.skirt_film_loads(*state, P, w, out)
    return P, w, out


def test_starved_leading_end_takes_up_what_the_liner_brings():
    # a centred skirt sliding up (u > 0, the top end leads): the top's inflow is U g times the
    # side's width while 2 g is below the inlet's gap (the Poiseuille part is zero at a starved inlet)
    g = 1.5e-6
    u = 8.0

    def setter(P, theta, w):
        o = sp.liner_slot(P)
        n = int(P[sk.FP_LINER_N])
        w[o:o + 2 * n] = g
        sp.set_edge_fill(P, theta, 0.0, 0.0, P[sk.FP_LINER_X0] + 0.5 * n * P[sk.FP_LINER_DX], w[o:o + 2 * n])

    P, w, out = _call(setter, (0.0, 0.0, 0.0, 0.0, u))
    q = sk.inflow_slot(P)
    ends = w[q + 1:q + 5]
    width = sp.strip_width(P)
    # per side: a half grid's columns (the axis' column half) of width dx, mirrored
    assert ends[0] == pytest.approx(u * g * width, rel=1e-12)
    assert ends[2] == pytest.approx(u * g * width, rel=1e-12)
    assert ends[1] < 0 and ends[3] < 0            # the trailing ends lay oil down


def test_thick_liner_film_gives_the_flooded_run_bit_for_bit():
    from pistones.analysis.backends.ode import integrator as ode
    from pistones.models.pressure import pressure_table
    from pistones.analysis.backends.ode.wet_run import run_wet

    one = {"run.cycles": 1, "run.stat_cycles": 1}
    thick = PL.with_values({**one, "lube.liner_film": 1e-4})     # 2 g far above any gap: every end full
    flood = PM.with_values(one)
    tab = pressure_table(flood)
    s = ode.cycle_schedule(flood, tab, 1)
    end = s.seg_t0[0] + 40.0 / 720.0 * flood.engine.cycle_time
    part = s._replace(seg_t0=s.seg_t0[:1], seg_t1=np.array([end]), seg_off=s.seg_off[:1], seg_cycle=s.seg_cycle[:1],
                      seg_j0=s.seg_j0[:1], seg_j1=s.seg_j0[:1], n_cycles=1)
    no = np.zeros(1, dtype=np.bool_)
    _, _, ya, sa = run_wet(thick, nes=False, schedule=part, eval_mask=no, keep_mask=no, table=tab)
    _, _, yb, sb = run_wet(flood, nes=False, schedule=part, eval_mask=no, keep_mask=no, table=tab)
    assert sa[0] == 0 and sb[0] == 0 and sa[1] == sb[1]
    nb = yb.size
    np.testing.assert_array_equal(ya[:nb], yb)


def test_starved_inlet_load_follows_the_closed_form():
    # the liner film g fills 2 g of the inlet gap (it is carried at the surfaces' mean speed):
    # g = 0.31 h_in and 0.275 h_in are issue 21's theta_in = 0.62 and 0.55 (docs/lubrication.md s.11.2)
    from pistones.analysis.validation.film import STARVED, starved_exact, starved_solve

    P, _, _ = _grid()
    for frac in (0.31, 0.275):
        g = frac * STARVED["h_in"]
        theta_in = min(1.0, 2.0 * g / STARVED["h_in"])
        w_ex, xm_ex = starved_exact(theta_in)
        w, xm = starved_solve(1600, theta_in)
        assert w == pytest.approx(w_ex, rel=6e-3)
        assert abs(xm - xm_ex) < 1e-3 * STARVED["length"]
        # and the flooded slider carries more: starving the inlet reduces the load
        assert w < 0.4 * starved_exact(1.0)[0]


def test_coupled_run_closes_the_whole_oil_balance():
    from pistones.analysis.backends.ode import integrator as ode
    from pistones.analysis.backends.ode import wet
    from pistones.models.pressure import pressure_table
    from pistones.analysis.backends.ode.wet_run import initial_state
    from pistones.models.equations import pack_params

    p = PL.with_values({"run.cycles": 1, "run.stat_cycles": 1, "lube.liner_film": 1e-6})
    tab = pressure_table(p)
    s = ode.cycle_schedule(p, tab, 1)
    end = s.seg_t0[0] + 200.0 / 720.0 * p.engine.cycle_time       # past BDC: both ends lead once
    part = s._replace(seg_t0=s.seg_t0[:1], seg_t1=np.array([end]), seg_off=s.seg_off[:1], seg_cycle=s.seg_cycle[:1],
                      seg_j0=s.seg_j0[:1], seg_j1=s.seg_j0[:1], n_cycles=1)
    FP = sk.pack_film_params(p)
    fwork = sk.film_work(FP)
    args = wet.make_args(pack_params(p, False), tab, FP, fwork)
    y0 = initial_state(FP)
    nt = sk.n_theta(FP)
    n = int(FP[sk.FP_LINER_N])
    o = sp.liner_slot(FP)
    v_film0 = sk.film_oil_volume(FP, 0.0, 0.0, y0[11:11 + nt])
    v_liner0 = sp.liner_oil_volume(FP, fwork[o:o + 2 * n].copy())
    no = np.zeros(1, dtype=np.bool_)
    max_step = wet.MAX_STEP_DEG / 720.0 * p.engine.cycle_time
    opts = ode.Options(p.solver.rtol, ode.atol_vector(p), 1e-3 * max_step, max_step, 10 ** 6, no, no)
    _, _, y, st = wet.integrate_wet(y0, args, part, opts)
    assert st[0] == 0
    v_film1 = sk.film_oil_volume(FP, y[0], y[1], y[11:11 + nt])
    liner = fwork[o:o + 2 * n]
    v_liner1 = sp.liner_oil_volume(FP, liner)
    q_all = y[11 + nt]
    q_ends = y[12 + nt:16 + nt].sum()
    leak = q_all - q_ends                                  # through the circumferential edges (<= 0)
    assert leak <= 0.0
    total0 = v_film0 + v_liner0
    resid = abs((v_film1 + v_liner1) - total0 - leak) / total0
    assert resid < 1e-4, resid
    # the liner changed (oil taken up and laid down) and holds no negative film
    assert not np.allclose(liner, 1e-6) and liner.min() > -1e-15
    # some edge node saw a starved inlet
    assert y[11:11 + nt].min() < 1.0


def test_fill_and_liner_figures_draw_what_they_are_given():
    import matplotlib

    matplotlib.use("Agg")
    from types import SimpleNamespace

    from pistones.analysis.plots.film import plot_fill_maps, plot_liner_film

    P, n, _ = _grid()
    m, ny = 4, 16
    psi = np.stack([np.linspace(-0.6, 0.6, 2 * m + 1), np.linspace(np.pi - 0.6, np.pi + 0.6, 2 * m + 1)])
    fill = np.ones((2, 2 * m + 1, ny + 1))
    fill[0, :, 3:9] = 0.25
    snap = {"psi": psi, "y": np.linspace(0, 0.025, ny + 1), "pressure": np.zeros_like(fill) + 1e5, "fill": fill,
            "h": np.full_like(fill, 1e-5)}
    fig = plot_fill_maps([("a", snap), ("b", snap)])
    assert len(fig.axes) >= 8
    assert "min 0.25" in fig.axes[1].get_title()
    liner = np.vstack([np.full(n, 1e-6), np.full(n, 3e-6)])
    r = SimpleNamespace(film_state={"liner": liner, "liner_x": sp.liner_grid(P)}, label="3-DOF NES", cycles=2, params=PL)
    fig = plot_liner_film([r])
    ys = [ln.get_ydata() for ln in fig.axes[1].get_lines() if len(ln.get_ydata()) == n]
    assert np.allclose(ys[0], 3.0)              # um, the ATS strip


def test_simulate_writes_the_supply_outputs(tmp_path, capsys):
    # one 2-DOF cycle with the liner film: the per-cycle outputs in summary.json (names and units of
    # docs/lubrication.md s.11.2.2) and the two figures
    import json

    from pistones.analysis.cli.main import main

    out = tmp_path / "s"
    rc = main(["simulate", "--backend", "ode", "--cycles", "1", "--set", "contact.model=reynolds", "--set",
               "lube.cavitation=mass-conserving", "--set", "lube.supply=liner-film", "--film-angles", "15,200",
               "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    doc = json.loads((out / "summary.json").read_text())
    m = doc["metrics"]
    for k in ("min_film_thickness", "min_fill_fraction", "asperity_share", "oil_balance_rel_residual",
              "mass_balance_rel_residual", "liner_oil_volume", "liner_film_min", "liner_film_mean", "oil_side_leakage"):
        assert k in m and math.isfinite(m[k]), k
    assert m["mass_balance_rel_residual"] < 1e-4 and 0.0 <= m["asperity_share"] <= 1.0
    assert 0.0 <= m["liner_film_min"] <= m["liner_film_mean"]
    end = doc["film"]["liner_film_end"]
    assert len(end["x"]) == len(end["TS"]) == len(end["ATS"])
    # the liner's oil at the end is what the summary's block lists, strip by strip
    P = sk.pack_film_params(PL)
    v = (sum(end["TS"]) + sum(end["ATS"])) * P[sk.FP_LINER_DX] * sp.strip_width(P)
    assert v == pytest.approx(m["liner_oil_volume"], rel=1e-12)
    for name in ("film_fill.png", "liner_film.png", "film_maps.png"):
        assert (out / name).is_file()
