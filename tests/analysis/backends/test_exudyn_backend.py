"""Exudyn backend against the direct ODE (issue 3 acceptance) and the model-script protocol.

Acceptance of the component model: with tight tolerances (ODE rtol 1e-10, atol 1e-14 m; Exudyn GA step 0.005 deg)
max |de_t|, |de_b| <= 0.1 um over 0-180 deg of the first cycle, for the 2-DOF model and the
3-DOF model at epsilon 12.5 %, k_t 80, c_t 0.02 (the default NES design). Measured when
written: 2-DOF ~0.07 um, 3-DOF ~0.04 um (GA error ~ step^2; docs/exudyn.md).
"""
import pytest

pytest.importorskip("exudyn")

from pistones.analysis.backends.exudyn.run import DEFAULT_SCRIPTS, run_exudyn
from pistones.analysis.validation.backends import TRAJECTORY_TOL, compare, tight
from pistones.models import ParameterError, default_params

ACCEPT_STEP_DEG = 0.005


@pytest.mark.parametrize("nes", [False, True], ids=["2dof", "3dof"])
def test_first_power_stroke_matches_direct_ode(nes):
    p = tight(default_params()).with_values({"nes.mass_ratio": 12.5, "nes.k_t": 80.0, "nes.c_t": 0.02})
    c = compare(p, nes=nes, exudyn_step=ACCEPT_STEP_DEG, formulation="components")
    assert c.max_abs_diff["e_t"] <= TRAJECTORY_TOL
    assert c.max_abs_diff["e_b"] <= TRAJECTORY_TOL
    assert c.passed
    if nes:
        assert c.max_abs_diff["gamma"] < 1e-6          # rad; gamma itself reaches ~1e-3 here
    # the reduced side force is the ODE's law; the only omitted part (pendulum swing
    # in R_x) stays below 0.1 N in the first stroke
    assert c.max_abs_diff["F_side"] < 0.1


def test_result_has_the_ode_outputs():
    p = default_params()
    r = run_exudyn(p, nes=True, cycles=1, end_deg=30.0, store="all")
    assert r.success and r.backend == "exudyn"
    for v in ("crank_angle_deg", "e_t", "e_b", "gamma", "e_t_dot", "e_b_ddot", "f_A", "f_D", "F_G", "F_side"):
        assert v in r.history.variables
    s = r.summary()
    assert s["backend"] == "exudyn" and "solve_s" in s["timing"]


def _edited_script(tmp_path, text_from, text_to):
    src = DEFAULT_SCRIPTS[False].read_text()
    assert text_from in src
    path = tmp_path / "edited.py"
    path.write_text(src.replace(text_from, text_to))
    return path


def test_edited_model_script_runs_and_changes_the_answer(tmp_path):
    # move the top contact points 3 mm down the skirt (the docs' edited example)
    path = _edited_script(tmp_path, 'contacts = {corner: SkirtContact(mbs, piston, params, corner) for corner in "ABCD"}',
                          'contacts = {corner: SkirtContact(mbs, piston, params, corner) for corner in "ABCD"}\n'
                          '        for corner in "AB":\n'
                          '            contacts[corner] = SkirtContact(mbs, piston, params, corner, height=piston.top - 0.003)\n'
                          '        contacts = {k: contacts[k] for k in "ABCD"}')
    p = default_params()
    base = run_exudyn(p, cycles=1, end_deg=40.0, store="all")
    edited = run_exudyn(p, cycles=1, end_deg=40.0, store="all", model_script=path)
    assert edited.success
    assert abs(edited.history["e_t"] - base.history["e_t"]).max() > 1e-7


def test_bad_model_scripts_are_refused(tmp_path):
    with pytest.raises(ParameterError, match="not found"):
        run_exudyn(default_params(), cycles=1, model_script=tmp_path / "missing.py")
    bad = tmp_path / "nobuild.py"
    bad.write_text("x = 1\n")
    with pytest.raises(ParameterError, match="build"):
        run_exudyn(default_params(), cycles=1, model_script=bad)
