"""The rigid connecting rod of ``CrankDrive(kind="rigid_rod")`` (issue 3 item 5).

Checked against an independent implementation of the rod's dynamics,
:func:`pistones.analysis.validation.backends.rod_pin_force`, evaluated on the Exudyn run's own pin
motion: measured agreement 0.03 N over the first 90 deg (side forces ~4 kN) for the
massless, the default (0.3 kg) and a 3x heavier rod, at the default 0.1-deg GA step.
Tolerance 0.5 N: the remaining difference is the GA solution's own accuracy (Newton
tolerance, sampled accelerations), not a modelling difference, which would be ~10-100 N.
"""
import numpy as np
import pytest

pytest.importorskip("exudyn")

from pistones.analysis.backends.exudyn.run import build_system, rod_build_kwargs, run_exudyn
from pistones.models.pressure import pressure_table
from pistones.analysis.validation.backends import rod_inertia_side_force, rod_pin_force
from pistones.models import ParameterError, default_params

END_DEG = 90.0
RIGID = {"linkage": "rigid_rod"}
FORMULA_TOL_N = 0.5
#: vanishing rod: 1e-6 of the default mass and inertia (rod_mass must be positive)
TINY = {"engine.rod_mass": 0.30e-6, "engine.rod_inertia": 4e-10}


def _run(p, kw):
    r = run_exudyn(p, nes=False, cycles=1, end_deg=END_DEG, store="all", build_kwargs=kw)
    assert r.success, r.message
    return r.history


def _smooth(x):
    # the backend's (1/4, 1/2, 1/4) filter of the rod multiplier, applied alike to the formula
    return np.concatenate([x[:1], 0.25 * x[:-2] + 0.5 * x[1:-1] + 0.25 * x[2:], x[-1:]])


def _formula(h, p, mass=None, inertia=None):
    pis = p.piston
    ls, a = pis.skirt_length, pis.a
    # e_t = e_p + a sin(beta), e_b = e_p - (L_s - a) sin(beta): e_p exactly, with its rates
    ep = [((ls - a) * h[f"e_t{s}"].values + a * h[f"e_b{s}"].values) / ls for s in ("", "_dot", "_ddot")]
    th = np.deg2rad(h["crank_angle_deg"].values)
    return _smooth(rod_pin_force(th, *ep, h["F_G"].values, p, pis.m_pis + pis.m_pin, mass=mass, inertia=inertia))


@pytest.fixture(scope="module")
def runs():
    p = default_params()
    heavy = p.with_values({"engine.rod_mass": 3 * p.engine.rod_mass, "engine.rod_inertia": 3 * p.engine.rod_inertia})
    tiny = p.with_values(TINY)
    return {"p": p, "heavy": heavy, "tiny": tiny,
            "distance": _run(p, {"linkage": "distance"}), "rigid": _run(p, RIGID),
            "rigid_heavy": _run(heavy, RIGID), "rigid_tiny": _run(tiny, RIGID)}


def test_rigid_rod_reads_its_parameters():
    p = default_params().with_values({"engine.rod_mass": 0.5, "engine.rod_cg": 0.04})
    sc, mbs, model = build_system(p, nes=True, table=pressure_table(p), build_kwargs=RIGID)
    assert model.crank.kind == "rigid_rod"
    assert model.crank.rod == {"mass": 0.5, "inertia": p.engine.rod_inertia, "cg_from_crank": 0.04}


@pytest.mark.parametrize("case", ["rigid", "rigid_heavy", "rigid_tiny"])
def test_rigid_rod_side_force_matches_independent_rod_dynamics(runs, case):
    p = runs[{"rigid": "p", "rigid_heavy": "heavy", "rigid_tiny": "tiny"}[case]]
    h = runs[case]
    diff = h["F_side"].values - _formula(h, p)
    assert np.max(np.abs(diff[1:-1])) < FORMULA_TOL_N
    assert np.max(np.abs(h["F_side"].values)) > 1000.0      # the check is not vacuous


def test_massless_formula_matches_distance_linkage(runs):
    h = runs["distance"]
    diff = h["F_side"].values - _formula(h, runs["p"], mass=0.0, inertia=0.0)
    assert np.max(np.abs(diff[1:-1])) < FORMULA_TOL_N


def test_vanishing_rod_reproduces_massless_linkage(runs):
    # same linkage geometry, rod mass 1e-6 of the default: the trajectories agree to
    # nanometres and the side force to the multiplier's residual (tolerance 1 N of ~4 kN;
    # the mass itself contributes ~1e-4 N)
    a, b = runs["rigid_tiny"], runs["distance"]
    assert np.max(np.abs(a["e_t"].values - b["e_t"].values)) < 1e-8
    assert np.max(np.abs(a["F_side"].values - b["F_side"].values)[1:]) < 1.0


def test_heavier_rod_changes_the_side_force(runs):
    p = runs["p"]
    d_default = np.abs(runs["rigid"]["F_side"].values - runs["rigid_tiny"]["F_side"].values)
    d_heavy = np.abs(runs["rigid_heavy"]["F_side"].values - runs["rigid_tiny"]["F_side"].values)
    # at least the pin-on-axis rod inertia (~100 N peak at the default rod), far above the
    # 1 N of the vanishing-rod comparison; a 3x heavier rod changes it more
    th = np.deg2rad(runs["rigid"]["crank_angle_deg"].values)
    assert d_default.max() > 0.5 * np.abs(rod_inertia_side_force(th, p)).max() > 20.0
    assert d_heavy.max() > 1.5 * d_default.max()


def test_rod_option_mapping():
    assert rod_build_kwargs(None) == {}
    assert rod_build_kwargs("massless") == {"linkage": "reduced"}
    assert rod_build_kwargs("rigid") == {"linkage": "rigid_rod"}
    with pytest.raises(ParameterError, match="rod"):
        rod_build_kwargs("steel")
