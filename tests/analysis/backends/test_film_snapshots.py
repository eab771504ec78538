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
