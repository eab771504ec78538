"""Film snapshots of a wet run: the re-solved film matches what the run stored at that instant."""
import numpy as np
import pytest

from pistones.analysis.cli.main import main


@pytest.mark.slow  # one wet cycle (about 15 s on an idle machine)
def test_snapshots_reproduce_the_stored_film_and_the_cli_draws_them(tmp_path):
    from pistones.analysis.backends.film_snapshots import default_film_angles, film_snapshots
    from pistones.analysis.backends.simulate import simulate
    from pistones.models import default_params

    p = default_params().with_values({"contact.model": "reynolds", "run.cycles": 1})
    res = simulate(p, backend="ode", nes=False)
    h = res.history
    angles = default_film_angles(h)
    assert len(angles) == 3 and all(0.0 <= a < 720.0 for a in angles)
    for (label, snap), a in zip(film_snapshots(res, [60.0, 300.0]), (60.0, 300.0)):
        i = int(np.argmin(np.abs(h["cycle_angle_deg"].values - a)))
        # the same kernel on the same stored state: the minimum film and side loads agree with the history
        for key in ("h_min_TS", "h_min_ATS"):
            assert snap.loads[key] == pytest.approx(float(h[key].values[i]), rel=1e-6, abs=1e-12)
        for key in ("W_TS", "W_ATS"):
            assert snap.loads[key] == pytest.approx(float(h[key].values[i]), rel=2e-3, abs=1e-3)
        assert f"{a:.1f} deg" in label
    with pytest.raises(ValueError, match="800"):
        film_snapshots(res, [800.0])
    out = tmp_path / "wet"
    assert main(["simulate", "--backend", "ode", "--set", "contact.model=reynolds", "--cycles", "1",
                 "--film-angles", "60,300", "--out", str(out)]) == 0
    assert (out / "film_maps.png").is_file() and (out / "film_history.png").is_file()


def test_default_angles_skip_the_null_rows_of_a_failed_run():
    """A run that failed in its second cycle stores null rows there: the angles come from the points it
    reached (cycle 1's thinnest films), not an all-NaN slice; a history with no film state is refused."""
    import xarray as xr

    from pistones.analysis.backends.film_snapshots import default_film_angles, has_film_state

    ang = np.arange(0.0, 1440.0, 10.0)
    ts = 5e-6 + 1e-12 * (ang - 280.0) ** 2                   # thinnest at 280 deg
    ats = 5e-6 + 1e-12 * (ang - 430.0) ** 2                  # thinnest at 430 deg
    ts[72:], ats[72:] = np.nan, np.nan                        # cycle 2 never ran
    h = xr.Dataset({"h_min_TS": ("crank_angle_deg", ts), "h_min_ATS": ("crank_angle_deg", ats),
                    "cycle": ("crank_angle_deg", 1 + (ang // 720).astype(int)),
                    "cycle_angle_deg": ("crank_angle_deg", ang % 720.0)}, coords={"crank_angle_deg": ang})
    assert has_film_state(h)
    assert default_film_angles(h) == [280.0, 430.0, 15.0]
    h["h_min_TS"][:] = np.nan
    assert not has_film_state(h)
    with pytest.raises(ValueError, match="stored no film state"):
        default_film_angles(h)


def test_dynamic_runs_maps_are_the_content_films_own_fields():
    """lube.elasticity = "dynamic" (one flooded 2-DOF cycle, film grid 8 x 8, rtol 1e-6; ~5 s once compiled): the
    maps are the content film's, from one more cycle after the run's end, not the film re-solved quasi-statically at
    the stored state. At 0 deg the extra cycle has not moved: the map is the content kernel's own pressure, gap and
    loads at the run's end state (evaluated here with dynamic_rhs and side_fields); at 3 deg at the state this test
    integrates to itself. The quasi-static re-solve at the end state differs by the order of the pressure itself
    (measured: max |dp| 7.8e5 Pa of a 6.7e5 Pa peak, W_TS 863 N against the content film's 298 N)."""
    import dataclasses

    from pistones.analysis.backends.film_snapshots import default_film_angles, film_snapshots
    from pistones.analysis.backends.ode import integrator as ode
    from pistones.analysis.backends.ode.content_run import dynamic_rhs, integrate_dynamic
    from pistones.analysis.backends.simulate import simulate
    from pistones.analysis.plots.film import plot_film_maps
    from pistones.models import default_params
    from pistones.models.equations import N_OUT_FILM, pack_params
    from pistones.models.film import content_skirt as cs
    from pistones.models.film import skirt_film
    from pistones.models.film.skirt import N_OUT, OUT_NAMES, pack_film_params
    from pistones.models.kinematics import slider_crank
    from pistones.models.pressure import pressure_table

    p = default_params().with_values({
        "contact.model": "reynolds", "lube.cavitation": "mass-conserving", "lube.richardson": 0, "lube.skirt": "elastic",
        "lube.elasticity": "dynamic", "run.cycles": 1, "solver.rtol": 1e-6, "lube.n_circ": 8, "lube.n_axial": 8})
    res = simulate(p, backend="ode", nes=False)
    assert res.success, res.message
    snaps = film_snapshots(res, [3.0, 0.0])                 # the order asked, not the integration's
    assert [lab for lab, _ in snaps] == ["content film, cycle 2, 3.0 deg", "content film, cycle 2, 0.0 deg"]

    # the kernel by hand at a state: the whole sides (half grids mirrored about the side's axis) and the loads
    one = p.with_values({"run.cycles": 1, "run.stat_cycles": 1})
    tab = pressure_table(one)
    s = ode.cycle_schedule(one, tab, 1)
    FP = pack_film_params(one, richardson=False)
    P = pack_params(one, False)
    work = cs.content_work(FP)
    fout = np.zeros(N_OUT)

    def kernel(t, y):
        dynamic_rhs(t, y, P, tab.theta0_deg, tab.step_deg, tab.p, tab.dp, float(s.seg_off[0]), FP,
                    1.0 / p.lube.skirt_stiffness, work, fout, np.zeros(N_OUT_FILM), np.zeros(cs.N_EXTRA),
                    np.zeros(4), False, np.zeros(y.size))
        half = cs.side_fields(FP, work)
        return np.concatenate([half, half[:, :, -2::-1]], axis=2)

    y_end = res.film_state["content_end"]
    t3 = 3.0 / 720.0 * p.engine.cycle_time
    r3 = integrate_dynamic(one, nes=False, schedule=ode.schedule_window(s, 0.0, t3), eval_mask=np.zeros(1, bool),
                           keep_mask=np.zeros(1, bool), table=tab, y0=y_end)
    assert r3.status == 0
    for (_, snap), t, y in ((snaps[1], 0.0, y_end), (snaps[0], t3, r3.y_end)):
        f = kernel(t, y)
        assert snap.pressure.shape == snap.h.shape == (2, 9, 9)
        assert np.array_equal(snap.pressure, f[0]) and np.array_equal(snap.h, f[1])
        assert snap.loads == {k: float(fout[i]) for i, k in enumerate(OUT_NAMES)}
        assert snap.pressure.max() > 1e5 and np.all(snap.asperity_pressure >= 0.0)
    # the quasi-static re-solve at the same (end) state, what film_maps.png showed before: a different film
    xd = slider_crank(0.0, p.engine.omega, p.engine.crank_radius, p.engine.conrod,
                      p.engine.crank_offset - p.piston.pin_offset)[1]
    qs = skirt_film(p, y_end[0], y_end[1], y_end[3], y_end[4], xd)
    dyn = snaps[1][1]
    assert np.abs(qs.pressure - dyn.pressure).max() > 0.5 * dyn.pressure.max()
    assert abs(qs.loads["W_TS"] - dyn.loads["W_TS"]) > 0.5 * abs(dyn.loads["W_TS"])
    # the default angles are film_maps' (the last cycle's thinnest films, 15 deg), and the figure draws them
    snaps = film_snapshots(res)
    assert [lab for lab, _ in snaps] == [f"content film, cycle 2, {a:.1f} deg" for a in default_film_angles(res.history)]
    import matplotlib.pyplot as plt

    plt.close(plot_film_maps([r for _, r in snaps], [lab for lab, _ in snaps]))
    with pytest.raises(ValueError, match="800"):
        film_snapshots(res, [800.0])
    with pytest.raises(ValueError, match="finished"):
        film_snapshots(dataclasses.replace(res, success=False), [0.0])


def test_mass_conserving_maps_are_the_runs_film_with_its_fill():
    """lube.cavitation = "mass-conserving" with the liner film (one starved 2-DOF cycle of the direct ODE, film grid
    8 x 8, rtol 1e-6): the maps are the film at the run's fill, from one more cycle after the run's end (the fill is
    a state the history does not store). At 0 deg the extra cycle has not moved: the map is the run's own
    right-hand side's film at its end state (``wet.rhs``, pressure and gap bit for bit). A full film re-solved at
    the same motion, what film_maps.png showed before, is another film."""
    import dataclasses

    from pistones.analysis.backends.film_snapshots import film_snapshots, fill_snapshots, maps_from_extra_cycle
    from pistones.analysis.backends.ode import integrator as ode
    from pistones.analysis.backends.ode import wet
    from pistones.analysis.backends.simulate import simulate
    from pistones.models import default_params
    from pistones.models.equations import pack_params
    from pistones.models.film import skirt as sk
    from pistones.models.film import skirt_film
    from pistones.models.film.supply import liner_slot
    from pistones.models.kinematics import slider_crank
    from pistones.models.pressure import pressure_table

    p = default_params().with_values({
        "contact.model": "reynolds", "lube.cavitation": "mass-conserving", "lube.supply": "liner-film",
        "run.cycles": 1, "solver.rtol": 1e-6, "lube.n_circ": 8, "lube.n_axial": 8})
    res = simulate(p, backend="ode", nes=False)
    assert res.success, res.message
    assert maps_from_extra_cycle(res)
    (lab, snap), = film_snapshots(res, [0.0])
    assert lab == "mass-conserving film, cycle 2, 0.0 deg"
    # the run's right-hand side at its end state
    one = p.with_values({"run.cycles": 1, "run.stat_cycles": 1})
    tab = pressure_table(one)
    s = ode.cycle_schedule(one, tab, 1)
    FP = sk.pack_film_params(one)
    fwork = sk.film_work(FP)
    o = liner_slot(FP)
    fwork[o:o + res.film_state["liner"].size] = res.film_state["liner"].ravel()
    y = np.array(res.film_state["y_end"], dtype=float)
    wet.rhs(float(s.seg_t0[0]), y, wet.make_args(pack_params(one, False), tab, FP, fwork), np.zeros(y.size), False)
    m, ny = int(FP[sk.FP_NC]) // 2, int(FP[sk.FP_NY])
    nh = (m + 1) * (ny + 1)
    half = fwork[:6 * nh].reshape(2, 3, m + 1, ny + 1)
    f = np.concatenate([half, half[:, :, -2::-1]], axis=2)
    assert np.array_equal(snap.pressure, f[:, 0]) and np.array_equal(snap.h, f[:, 1])
    assert snap.pressure.max() > 1e4
    # the full film at the same motion: not the run's film
    xd = slider_crank(0.0, p.engine.omega, p.engine.crank_radius, p.engine.conrod,
                      p.engine.crank_offset - p.piston.pin_offset)[1]
    full = skirt_film(p, y[0], y[1], y[3], y[4], xd)
    dp = np.abs(full.pressure - snap.pressure).max()
    print(f"at 0 deg: max |dp| {dp:.3g} Pa of the run's film's {snap.pressure.max():.3g} Pa; W_ATS the run's "
          f"{snap.loads['W_ATS']:.1f} N, a full film's {full.loads['W_ATS']:.1f} N")
    assert dp > 0.2 * snap.pressure.max()
    # the fill figure's fields are the same film's, its fill the state's (starved: well below 1)
    (flab, fields), = fill_snapshots(res, [0.0])
    assert flab == lab and np.array_equal(fields["pressure"], snap.pressure) and np.nanmin(fields["fill"]) < 0.5
    with pytest.raises(ValueError, match="finished"):
        film_snapshots(dataclasses.replace(res, success=False), [0.0])
    with pytest.raises(ValueError, match="fill states"):
        skirt_film(p, y[0], y[1], theta=np.ones(3))


def test_exudyn_mass_conserving_maps_come_from_the_fill_record():
    """Exudyn's rigid mass-conserving film with the liner film, 0-60 deg at 0.1 deg: the maps are the film at the
    fill node's record of the last cycle (``film_state["fill_record"]``); at the nearest stored point their loads
    and minimum film are the history's (the read-out's kernel call at the same motion and fill, to rounding)."""
    pytest.importorskip("exudyn")
    from pistones.analysis.backends.exudyn.run import run_exudyn
    from pistones.analysis.backends.film_snapshots import fill_snapshots, film_snapshots, maps_from_extra_cycle
    from pistones.models import default_params

    p = default_params().with_values({"contact.model": "reynolds", "lube.cavitation": "mass-conserving",
                                      "lube.supply": "liner-film"}, source="test")
    x = run_exudyn(p, nes=False, cycles=1, store="all", end_deg=60.0, step=0.1)
    assert x.success, x.message
    assert "fill_record" in x.film_state and not maps_from_extra_cycle(x)
    (lab, res), = film_snapshots(x, [34.0])
    assert lab == "mass-conserving film (Exudyn record), cycle 1, 34.0 deg"
    h = x.history.sel(crank_angle_deg=34.0, method="nearest")
    for side in ("TS", "ATS"):
        assert res.loads[f"W_{side}"] == pytest.approx(float(h[f"W_{side}"]), rel=1e-12, abs=1e-9)
        assert res.loads[f"h_min_{side}"] == pytest.approx(float(h[f"h_min_{side}"]), rel=1e-12)
    (flab, fields), = fill_snapshots(x, [34.0])
    assert flab == lab and np.nanmin(fields["fill"]) < 1.0
