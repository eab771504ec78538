"""The content film's wrapper (models/film/content_skirt.py) off the default geometry: a profile table with
ovality, a hot clearance change and a pin offset, each against the rigid kernel (models/film/skirt.py).

The default-geometry tests are in test_film_content_skirt.py; these cover the wrapper's copies of the
profile-table gap and of the pin offset's moment arms, which the defaults do not reach.
"""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pistones.models import default_params
from pistones.models.film import content_skirt as cs
from pistones.models.film import skirt as sk

BASE = default_params().with_values({"contact.model": "reynolds", "lube.cavitation": "mass-conserving",
                                     "lube.richardson": 0})
LS = BASE.piston.skirt_length
CL = BASE.contact.clearance


def _profile(tmp_path):
    # a table unlike the barrel (steeper at the top, an ovality growing downwards)
    y = np.array([0.0, 0.004, 0.013, LS])
    drop, ov = np.array([25e-6, 6e-6, 0.0, 12e-6]), np.array([0.0, 5e-6, 10e-6, 20e-6])
    f = tmp_path / "ov.csv"
    rows = (f"{float(y[i])!r},{float(drop[i])!r},{float(ov[i])!r}\n" for i in range(4))
    f.write_text("y,drop,ovality\n" + "".join(rows))
    return str(f)


def _variants(tmp_path):
    return {"profile+hot": BASE.with_values({"lube.profile_file": _profile(tmp_path),
                                             "lube.hot_clearance_change": -3e-6}),
            "pin_offset": BASE.with_values({"piston.pin_offset": 1.0e-3}),
            "all": BASE.with_values({"lube.profile_file": _profile(tmp_path), "lube.hot_clearance_change": 4e-6,
                                     "piston.pin_offset": -0.8e-3})}


@pytest.mark.parametrize("name", ["profile+hot", "pin_offset", "all"])
def test_rigid_gap_is_skirt_films_off_the_defaults(tmp_path, name):
    params = _variants(tmp_path)[name]
    P = sk.pack_film_params(params)
    m = int(P[sk.FP_NC]) // 2
    for et, eb in ((0.5 * CL, 0.5 * CL), (1.2 * CL, -0.3 * CL), (-0.7 * CL, 0.9 * CL)):
        rig = sk.skirt_film(params, et, eb, 0.0, 0.0, 3.0, richardson=False)
        assert np.abs(cs.rigid_gaps(P, et, eb) - rig.h[:, :m + 1]).max() <= 1e-18


@pytest.mark.parametrize("name", ["profile+hot", "pin_offset", "all"])
def test_steady_loads_tend_to_the_rigid_kernels_off_the_defaults(tmp_path, name):
    """A frozen sliding state (u = 8 m/s, the skirt tilted): the content marched to steady state at k = 1e14
    and 1e15 against the rigid mass-conserving kernel with its fill marched to steady state. The pin offset
    enters both kernels' moments about the pin only (the friction's arm); the profile and the hot clearance
    every gap. Each channel's gap falls about tenfold per decade (first order in 1/k, as on the defaults:
    test_film_content_skirt.py), and is below 1e-3 at 1e15."""
    params = _variants(tmp_path)[name]
    P = sk.pack_film_params(params)
    et, eb, u = 0.6 * CL, -0.2 * CL, 8.0
    nt, t0 = sk.n_theta(P), sk.theta_offset(P)
    w = sk.film_work(P)
    out = np.zeros(sk.N_OUT)

    def fill_rate(t, th):
        w[t0:t0 + nt] = th
        sk.skirt_film_loads(et, eb, 0.0, 0.0, u, P, w, out)
        return w[t0 + nt:t0 + 2 * nt].copy()
    r = solve_ivp(fill_rate, (0.0, 0.02), np.ones(nt), method="LSODA", rtol=1e-9, atol=1e-12)
    assert r.status == 0
    fill_rate(0.0, r.y[:, -1])
    rigid = dict(zip(sk.OUT_NAMES, out.copy()))
    names = [n for n in ("F_lat", "M_pin", "F_fric", "M_fric", "W_TS", "W_ATS") if abs(rigid[n]) > 0.0]
    assert {"F_lat", "M_pin", "F_fric", "M_fric"} <= set(names)
    errs = []
    for k in (1e14, 1e15):
        wc, o2, ex = cs.content_work(P), np.zeros(sk.N_OUT), np.zeros(3)

        def f(t, c):
            d = np.zeros_like(c)
            cs.content_skirt_loads(et, eb, u, P, 1.0 / k, c, d, wc, o2, ex)
            return d
        r2 = solve_ivp(f, (0.0, 0.05), cs.initial_content(P, 1.0 / k, et, eb), method="BDF", rtol=1e-10,
                       atol=1e-16, jac=lambda t, c: cs.content_block_jacobian(P, 1.0 / k, et, eb, u, c))
        assert r2.status == 0
        assert np.abs(f(0.0, r2.y[:, -1])).max() * 1.6e-4 < 1e-9 * CL      # steady
        errs.append(np.array([abs(o2[sk.OUT_NAMES.index(n)] - rigid[n]) / abs(rigid[n]) for n in names]))
    assert errs[1].max() < 1e-3, dict(zip(names, errs[1]))
    big = errs[0] > 1e-4
    ratio = errs[0][big] / errs[1][big]
    assert big.any() and np.all((ratio > 5.0) & (ratio < 20.0)), dict(zip(np.array(names)[big], ratio))


def test_pin_offset_moves_only_the_friction_moment():
    """At one content state, a pin offset changes M_pin by the friction force times the offset (the
    friction acts at the skirt surface, the pin sits off the axis) and leaves the lateral and friction
    forces alone: the same state on the same gap, an exact relation between two calls."""
    P0, P1 = sk.pack_film_params(BASE), sk.pack_film_params(BASE.with_values({"piston.pin_offset": 1.0e-3}))
    et, eb, u, k = 0.6 * CL, -0.2 * CL, 8.0, 1e12
    c = cs.initial_content(P0, 1.0 / k, et, eb, fill=0.97)
    outs = []
    for P in (P0, P1):
        o, ex = np.zeros(sk.N_OUT), np.zeros(3)
        cs.content_skirt_loads(et, eb, u, P, 1.0 / k, c.copy(), np.zeros_like(c), cs.content_work(P), o, ex)
        outs.append(o)
    a, b = outs
    for n in ("F_lat", "F_fric", "W_TS", "W_ATS"):
        assert b[sk.OUT_NAMES.index(n)] == a[sk.OUT_NAMES.index(n)], n
    dm = b[sk.OUT_M_PIN] - a[sk.OUT_M_PIN]
    assert dm != 0.0
    # the rigid kernel's own change at the same gap and pin offsets: the same relation, checked beside it
    ra = sk.skirt_film_loads(et, eb, 0.0, 0.0, u, P0, sk.film_work(P0), np.zeros(sk.N_OUT))
    rb = sk.skirt_film_loads(et, eb, 0.0, 0.0, u, P1, sk.film_work(P1), np.zeros(sk.N_OUT))
    rel_c = dm / a[sk.OUT_F_FRIC]
    rel_r = (rb[sk.OUT_M_PIN] - ra[sk.OUT_M_PIN]) / ra[sk.OUT_F_FRIC]
    assert rel_c == pytest.approx(rel_r, rel=1e-9)
