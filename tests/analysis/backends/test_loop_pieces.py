"""The compiled step-loop pieces shared by the dry and the wet integrator, and the wet ones.

Each piece is checked against a plain-Python statement of what it must do (the loop's
former inline form where there was one), on exact values: these pieces do bookkeeping,
no arithmetic that could round differently.
"""
from __future__ import annotations

import numpy as np
import pytest

from pistones.models import equations as eq

from pistones.analysis.backends.ode import integrator as ode
from pistones.analysis.backends.ode import loop
from pistones.analysis.backends.ode import wet


def _grid_stop_reference(jg, j_end, t_new, last, grid_dt):
    # the grid loop as it stood inline in both integrators before the split
    while jg < j_end:
        if jg * grid_dt > t_new and not last:
            break
        jg += 1
    return jg


def test_grid_stop_takes_the_points_the_inline_loop_took():
    rng = np.random.default_rng(7)
    grid_dt = 1.0 / 1440.0
    for _ in range(2000):
        jg = int(rng.integers(0, 50))
        j_end = jg + int(rng.integers(0, 20))
        # step ends on, just off and between grid points
        t_new = (jg + rng.choice([rng.integers(-2, 25), rng.uniform(-2, 25)])) * grid_dt
        last = bool(rng.integers(0, 2))
        assert loop.grid_stop(jg, j_end, t_new, last, grid_dt) == _grid_stop_reference(jg, j_end, t_new, last,
                                                                                        grid_dt)
    # a step ending exactly on a grid point takes it; the segment's last step takes all that are left
    assert loop.grid_stop(2, 10, 5.0, False, 1.0) == 6
    assert loop.grid_stop(2, 10, 4.999, False, 1.0) == 5
    assert loop.grid_stop(2, 10, 4.999, True, 1.0) == 10


def test_history_rows_start_as_nan_with_each_stored_cycles_first_row():
    """The history array a run writes into: one block of grid points per stored cycle, every value NaN until written
    (so a stopped run's unwritten rows read as missing, not as whatever the memory held)."""
    mask = np.array([False, True, False, True, True])
    hist, first = loop.history_rows(5, 7, mask, 4)
    assert hist.shape == (3 * 7, 4) and np.isnan(hist).all()
    assert list(first) == [-1, 0, -1, 7, 14]


def test_grid_fraction_is_clipped_to_the_step():
    assert loop.grid_fraction(1.5, 1.0, 2.0) == 0.25
    assert loop.grid_fraction(0.5, 1.0, 2.0) == 0.0
    assert loop.grid_fraction(3.5, 1.0, 2.0) == 1.0
    assert loop.grid_fraction(1.0, 1.0, 0.0) == 0.0


def test_next_step_caps_lands_on_the_segment_end_and_stops():
    stats = np.zeros(len(loop.STATS), np.int64)
    # capped at max_step, far from the end
    assert loop.next_step(0.0, 1.0, 0.5, 0.1, 10, stats) == (0.1, False, 0)
    # reaching past the end: exactly the rest
    assert loop.next_step(0.25, 1.0, 2.0, 5.0, 10, stats) == (0.75, True, 0)
    # a sliver (< 1e-8 h) left before the end is folded into the step
    h, last, status = loop.next_step(0.0, 1.0, 1.0 - 1e-9, 5.0, 10, stats)
    assert (h, last, status) == (1.0, True, 0)
    h, last, status = loop.next_step(0.0, 1.0, 1.0 - 1e-6, 5.0, 10, stats)
    assert (h, last, status) == (1.0 - 1e-6, False, 0)
    # the step budget counts accepted and rejected attempts
    stats[loop.S_ACCEPTED], stats[loop.S_REJECTED] = 6, 4
    assert loop.next_step(0.0, 1.0, 0.5, 0.1, 10, stats)[2] == -1
    assert loop.next_step(0.0, 1.0, 0.5, 0.1, 11, stats)[2] == 0
    # underflow: the rest of the segment below 1e-15 of the time
    assert loop.next_step(1.0, 1.0 + 1e-16, 0.5, 0.1, 11, stats)[2] == -2


def test_reject_nonfinite_shrinks_then_stops():
    stats = np.zeros(len(loop.STATS), np.int64)
    assert loop.reject_nonfinite(1e-6, stats) == (pytest.approx(2e-7, rel=1e-15), False)
    assert stats[loop.S_REJECTED] == 1 and stats[loop.S_STATUS] == 0
    assert loop.reject_nonfinite(1e-15, stats)[1]
    assert stats[loop.S_STATUS] == -3 and stats[loop.S_REJECTED] == 1


def test_cycle_bookkeeping_pieces():
    y = np.arange(11.0)
    w = np.zeros(5)
    loop.open_cycle(w, y)
    assert np.array_equal(w, y[6:11])
    seg_cycle = np.array([0, 0, 1, 1, 2], np.int64)
    assert [bool(loop.ends_cycle(seg_cycle, i)) for i in range(5)] == [False, True, False, True, True]


def test_wet_cycle_metrics_start_as_the_dry_ones_plus_the_film_minima():
    mask = np.array([True, False, True])
    dry = loop.new_cycle_metrics(3, mask)
    cyc = wet._new_cycle_metrics_wet(3, mask)
    assert cyc.shape == (3, len(wet.CYCLE_FIELDS_WET))
    assert np.array_equal(cyc[:, :loop.N_CYC], dry, equal_nan=True)
    film = [wet.CYCLE_FIELDS_WET.index(k) for k in ("min_film_thickness", "min_film_ts", "min_film_ats")]
    assert np.all(cyc[[0, 2]][:, film] == np.inf) and np.isnan(cyc[1, film]).all()
    assert np.isnan(cyc[:, wet.CYCLE_FIELDS_WET.index("power_loss_mean")]).all()


@pytest.mark.parametrize("e_t, e_b, corner_ts, corner_ats", [(1e-6, -1e-6, "A", "D"), (-1e-6, 1e-6, "C", "B"),
                                                              (0.0, 0.0, "A", "B")])
def test_asperity_onsets_book_the_nearer_corner(e_t, e_b, corner_ts, corner_ats):
    h_asp = 2e-6
    cyc = wet._new_cycle_metrics_wet(1, np.ones(1, np.bool_))
    # both sides fall below the asperity height; then a step that stays below counts nothing
    y1 = np.array([e_t, e_b])
    wet._count_asperity_onsets(3e-6, 3e-6, 1e-6, 1e-6, y1, h_asp, cyc, 0)
    wet._count_asperity_onsets(1e-6, 1e-6, 0.5e-6, 0.5e-6, y1, h_asp, cyc, 0)
    counts = {k: cyc[0, wet.CYCLE_FIELDS_WET.index(f"onsets_{k}")] for k in "ABCD"}
    expect = {k: float(k in (corner_ts, corner_ats)) for k in "ABCD"}
    assert counts == expect


def test_film_grid_point_metrics_and_history_row():
    P = eq.pack_params(wet_params(), True)
    cyc = wet._new_cycle_metrics_wet(1, np.ones(1, np.bool_))
    yg = np.array([1e-6, -2e-6, 0.01, 0.1, -0.2, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    og = np.arange(eq.N_OUT_FILM, dtype=float) + 100.0
    og[eq.O_H_MIN_TS], og[eq.O_H_MIN_ATS] = 4e-6, -1e-6          # ATS overlaps the liner by 1 um
    wet._accumulate_film_point(cyc, 0, yg, og, P)
    f = wet.CYCLE_FIELDS_WET.index
    assert cyc[0, f("max_penetration")] == 1e-6
    assert cyc[0, f("min_film_ts")] == 4e-6 and cyc[0, f("min_film_ats")] == -1e-6
    assert cyc[0, f("et_acc_max")] == cyc[0, f("et_acc_min")] == og[0]
    assert cyc[0, f("gamma_amplitude")] == 0.01
    hist = np.full((1, wet.N_CH), np.nan)
    wet._store_film_point(hist, 0, 0.5, yg, og)
    row = dict(zip(wet.CHANNELS_WET, hist[0]))
    assert row["time"] == 0.5 and row["e_b"] == yg[1] and row["gamma_dot"] == yg[5]
    assert row["e_t_ddot"] == og[0] and row["f_A"] == og[3] and row["f_D"] == og[6] and row["pressure"] == og[10]
    for name, slot in (("h_min_TS", eq.O_H_MIN_TS), ("h_min_ATS", eq.O_H_MIN_ATS), ("W_TS", eq.O_W_TS),
                       ("W_ATS", eq.O_W_ATS), ("F_fric", eq.O_F_FRIC)):
        assert row[name] == og[slot], name


def wet_params():
    from pistones.models import default_params

    return default_params().with_values({"contact.model": "reynolds"})


def test_integrate_wet_reads_the_dry_records():
    # one short segment on the dry records; evaluated, not stored: metrics closed, no history rows
    from pistones.models.pressure import pressure_table
    from pistones.models.film.skirt import film_work, pack_film_params

    p = wet_params().with_values({"run.cycles": 1, "run.stat_cycles": 1})
    tab = pressure_table(p)
    s = ode.cycle_schedule(p, tab, 1)
    short = s._replace(seg_t0=s.seg_t0[:1], seg_t1=s.seg_t0[:1] + 20 * s.grid_dt, seg_off=s.seg_off[:1],
                       seg_cycle=s.seg_cycle[:1], seg_j0=s.seg_j0[:1], seg_j1=s.seg_j0[:1] + 21)
    FP = pack_film_params(p)
    args = wet.make_args(eq.pack_params(p, False), tab, FP, film_work(FP))
    max_step = wet.MAX_STEP_DEG / 720.0 * p.engine.cycle_time
    opts = ode.Options(p.solver.rtol, ode.atol_vector(p), 1e-3 * max_step, max_step, 100_000,
                       np.ones(1, np.bool_), np.zeros(1, np.bool_))
    hist, cyc, y, stats = wet.integrate_wet(np.zeros(wet.N_STATE), args, short, opts)
    assert stats[loop.S_STATUS] == 0 and hist.shape == (0, wet.N_CH)
    assert len(stats) == len(wet.STATS_WET) and stats[wet.S_FILM] > stats[loop.S_ACCEPTED] > 0
    f = wet.CYCLE_FIELDS_WET.index
    assert np.isfinite(cyc[0]).all()
    # the cycle's work integrals are the quadratures' growth; its minimum film the smaller side's
    assert np.array_equal(cyc[0, f("et_ts"):f("et_ts") + 4], y[6:10])
    assert cyc[0, f("min_film_thickness")] == min(cyc[0, f("min_film_ts")], cyc[0, f("min_film_ats")])
    assert cyc[0, f("power_loss_mean")] == y[10] / (20 * s.grid_dt)
    # the grid run with and without storage gives the same metrics, and the stored rows the grid's times
    store = opts._replace(store_mask=np.ones(1, np.bool_))
    hist2, cyc2, y2, _ = wet.integrate_wet(np.zeros(wet.N_STATE), args, short, store)
    assert np.array_equal(cyc2, cyc) and np.array_equal(y2, y)
    assert hist2.shape == (s.grid_per_cycle, wet.N_CH)
    assert np.array_equal(hist2[:21, 0], np.arange(21) * s.grid_dt)
