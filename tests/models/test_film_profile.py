"""Skirt profile table and hot clearance in the film kernel (issue 21 item 4)."""
import math

import numpy as np
import pytest

from pistones.models import default_params
from pistones.models.film import skirt_film
from pistones.models.film.geometry import min_film_thickness
from pistones.models.film.profile import read_compliance_npz, read_profile_csv
from pistones.models.params import ParameterError

P0 = default_params().with_values({"contact.model": "reynolds"})
LS = P0.piston.skirt_length
RF, YC = P0.friction.radius, P0.lube.crown
C = P0.contact.clearance
STATES = [(0.0, 0.0, 0.0, 0.0, 8.0), (0.6 * C, -0.3 * C, 0.01, -0.005, 6.0), (-0.9 * C, 0.95 * C, -0.02, 0.01, -9.0)]


def write_profile(path, y, drop, ov=None):
    with open(path, "w") as fh:
        fh.write("# a test profile\n" + ("y,drop\n" if ov is None else "y,drop,ovality\n"))
        for k in range(len(y)):
            fh.write(f"{float(y[k])!r},{float(drop[k])!r}" + ("" if ov is None else f",{float(ov[k])!r}") + "\n")
    return str(path)


def test_defaults_leave_the_barrel_and_the_cold_clearance():
    assert P0.lube.profile_file == "" and P0.lube.hot_clearance_change == 0.0


def test_profile_table_of_the_barrel_matches_the_barrel(tmp_path):
    # the barrel tabulated at 801 stations: linear interpolation is off by dy^2/(8 R_f) = 1.2e-11 m
    y = np.linspace(0.0, LS, 801)
    f = write_profile(tmp_path / "barrel.csv", y, (y - YC) ** 2 / (2 * RF))
    pp = P0.with_values({"lube.profile_file": f})
    for st in STATES:
        a, b = skirt_film(P0, *st), skirt_film(pp, *st)
        np.testing.assert_allclose(b.h, a.h, rtol=0, atol=2e-11)
        scale = abs(a.loads["W_TS"]) + abs(a.loads["W_ATS"]) + 1.0
        for k in ("F_lat", "W_TS", "W_ATS"):
            assert abs(b.loads[k] - a.loads[k]) < 1e-4 * scale, k
        # the friction's pressure part uses the table's slope, a secant (first order in the
        # station spacing: 1.3e-4 relative here)
        assert b.loads["F_fric"] == pytest.approx(a.loads["F_fric"], rel=5e-4)
        for side, psi in ((0, 0.0), (1, math.pi)):
            exact = min_film_thickness(psi, 0.5 * math.radians(P0.lube.arc_deg), st[0], st[1], C, LS, RF, YC)
            assert b.loads[("h_min_TS", "h_min_ATS")[side]] == pytest.approx(exact, abs=2e-11)


def test_profile_with_ovality_gives_the_stated_film(tmp_path):
    y = np.array([0.0, 0.004, 0.013, 0.025])
    drop = np.array([25e-6, 6e-6, 0.0, 12e-6])
    ov = np.array([0.0, 5e-6, 10e-6, 20e-6])
    f = write_profile(tmp_path / "ov.csv", y, drop, ov)
    pp = P0.with_values({"lube.profile_file": f})
    e_t, e_b = 0.4 * C, -0.2 * C
    r = skirt_film(pp, e_t, e_b, 0.0, 0.0, 5.0)
    for s in range(2):
        psi = r.psi[s][:, None]
        yy = r.y[None, :]
        expect = (C - (e_t + (e_b - e_t) * yy / LS) * np.cos(psi) + np.interp(yy, y, drop)
                  + np.interp(yy, y, ov) * np.sin(psi) ** 2)
        np.testing.assert_allclose(r.h[s], expect, rtol=0, atol=1e-15)
        # the reported minimum is the exact one (dense sampling never goes below it)
        ps = np.linspace(psi.min(), psi.max(), 401)[:, None]
        ys = np.linspace(0, LS, 4001)[None, :]
        dense = (C - (e_t + (e_b - e_t) * ys / LS) * np.cos(ps) + np.interp(ys, y, drop)
                 + np.interp(ys, y, ov) * np.sin(ps) ** 2)
        assert r.loads[("h_min_TS", "h_min_ATS")[s]] == pytest.approx(dense.min(), abs=1e-12)


def test_hot_clearance_change_is_the_film_clearance():
    d = -4e-6
    hot = P0.with_values({"lube.hot_clearance_change": d})
    same = P0.with_values({"contact.clearance": C + d})
    assert hot.contact.clearance == C
    for st in STATES:
        a, b = skirt_film(hot, *st), skirt_film(same, *st)
        assert a.loads == b.loads
        np.testing.assert_array_equal(a.h, b.h)


def test_profile_reader_refuses_bad_files(tmp_path):
    ok = write_profile(tmp_path / "ok.csv", [0.0, LS], [0.0, 0.0])
    assert read_profile_csv(ok, LS)[0].tolist() == [0.0, LS]
    with pytest.raises(ParameterError, match="out of order"):
        read_profile_csv(write_profile(tmp_path / "o.csv", [0.0, 0.02, 0.01, LS], [0, 0, 0, 0]), LS)
    with pytest.raises(ParameterError, match="must cover the skirt"):
        read_profile_csv(write_profile(tmp_path / "s.csv", [0.001, LS], [0, 0]), LS)
    with pytest.raises(ParameterError, match="beyond 1 mm"):
        read_profile_csv(write_profile(tmp_path / "m.csv", [0.0, LS], [0, 2.0]), LS)
    (tmp_path / "w.csv").write_text("y,drop\n0,0\n0.01,x\n0.025,0\n")
    with pytest.raises(ParameterError, match="line 3: not a number"):
        read_profile_csv(str(tmp_path / "w.csv"), LS)


def test_compliance_reader_checks_its_grid(tmp_path):
    n = (P0.lube.n_circ + 1) * (P0.lube.n_axial + 1)
    good = tmp_path / "c.npz"
    np.savez(good, C=np.eye(n) * 1e-11, n_circ=P0.lube.n_circ, n_axial=P0.lube.n_axial)
    assert read_compliance_npz(str(good), P0.lube.n_circ, P0.lube.n_axial).shape == (n, n)
    assert P0.with_values({"lube.compliance_file": str(good)}).lube.compliance_file == str(good)
    bad = tmp_path / "b.npz"
    np.savez(bad, C=np.eye(n - 1), n_circ=P0.lube.n_circ, n_axial=P0.lube.n_axial)
    with pytest.raises(ParameterError, match=r"b.npz: C has shape"):
        read_compliance_npz(str(bad), P0.lube.n_circ, P0.lube.n_axial)
    miss = tmp_path / "m.npz"
    np.savez(miss, K=np.eye(3))
    with pytest.raises(ParameterError, match="needs arrays C, n_circ and n_axial"):
        read_compliance_npz(str(miss), 8, 16)
