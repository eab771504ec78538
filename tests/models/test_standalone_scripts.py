"""Every shipped model script runs on its own (issue 25): ``python models/piston_nes.py`` solves a
short run with the solver settings in its ``SOLVER`` dict, prints what it did, and takes overrides."""
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("exudyn")

from pistones.analysis.backends.ode.run import simulate
from pistones.models import default_params

MODELS = Path(__file__).resolve().parents[2] / "models"
SCRIPTS = ["piston_2dof.py", "piston_nes.py", "piston_2dof_minimal.py", "piston_nes_minimal.py"]
END_DEG = 30.0


def _run(script, *args):
    return subprocess.run([sys.executable, str(MODELS / script), *args], capture_output=True, text=True, timeout=600)


@pytest.mark.slow
@pytest.mark.parametrize("script", SCRIPTS)
def test_script_runs_on_its_own_and_agrees_with_the_direct_ode(script):
    r = _run(script, "--end-deg", str(END_DEG))
    assert r.returncode == 0, r.stderr
    nes = "nes" in script
    head, result = r.stdout.strip().splitlines()[-2:]
    assert f"{3 if nes else 2}-DOF model" in head and f"0-{END_DEG:g} deg" in head
    assert ("DOPRI5" in head and "rtol 1e-08" in head) if "minimal" in script else ("step_deg 0.01" in head)
    assert result.startswith("solved in") and ("max |gamma|" in result) == nes
    e_t, e_b = (float(v) for v in re.search(r"e_t (-?[\d.]+) um, e_b (-?[\d.]+) um$", result).groups())
    ode = simulate(default_params().with_values({"run.cycles": 1, "run.stat_cycles": 1}), nes=nes, store="all")
    at = ode.history.sel(crank_angle_deg=END_DEG, method="nearest")
    # the printed values carry 0.01 um; GA at 0.01 deg errs well below 0.1 um over 30 deg
    assert abs(e_t - float(at["e_t"]) * 1e6) < 0.1 and abs(e_b - float(at["e_b"]) * 1e6) < 0.1


@pytest.mark.slow
def test_settings_are_overridable_and_bad_input_exits_2():
    r = _run("piston_2dof.py", "--end-deg", "5", "--step-deg", "0.05", "--set", "engine.rpm=4000")
    assert r.returncode == 0, r.stderr
    assert "step_deg 0.05" in r.stdout and "4000 rpm" in r.stdout and "0-5 deg" in r.stdout
    bad = _run("piston_2dof.py", "--set", "piston.nope=1")
    assert bad.returncode == 2 and "piston.nope" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    helptext = " ".join(_run("piston_nes_minimal.py", "--help").stdout.split())
    assert "--view" in helptext and "--rtol" in helptext and "default: 1e-08" in helptext


@pytest.mark.parametrize("view", [[], ["renderer"]])
def test_view_without_a_display_says_so_before_any_work(view):
    """Exudyn's renderer aborts the process (SIGABRT) without a display: the script refuses first."""
    import os

    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = subprocess.run([sys.executable, str(MODELS / "piston_nes.py"), "--end-deg", "5", "--view", *view],
                       capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 1, (r.returncode, r.stderr)
    assert r.stdout == ""                                         # nothing solved, nothing printed
    assert r.stderr.count("\n") == 1 and "--view needs a display" in r.stderr and "xvfb-run" in r.stderr


def test_dynamic_elastic_skirt_runs_on_its_own_and_agrees_with_the_direct_content_ode():
    """``lube.elasticity = "dynamic"`` on a shipped script: the content film has no pre-step (the script used to
    ask every film with a ``fill`` for one: AttributeError) and needs its Newton-Jacobian function on the solver,
    as ``run_exudyn`` installs it. 0-5 deg at 0.05 deg against the direct ODE's content run (scipy BDF, rtol
    1e-9): measured 13.77 / 13.11 um printed, the ODE 13.775 / 13.109 um; the print carries 0.01 um."""
    import math

    from pistones.analysis.backends.ode.content_run import run_content

    dyn = ["--set", "contact.model=reynolds", "--set", "lube.cavitation=mass-conserving", "--set",
           "lube.skirt=elastic", "--set", "lube.elasticity=dynamic"]
    r = _run("piston_2dof.py", "--end-deg", "5", "--step-deg", "0.05", *dyn)
    assert r.returncode == 0, r.stderr
    result = r.stdout.strip().splitlines()[-1]
    assert result.startswith("solved in"), result
    e_t, e_b = (float(v) for v in re.search(r"e_t (-?[\d.]+) um, e_b (-?[\d.]+) um$", result).groups())
    p = default_params().with_values({k: v for k, v in (s.split("=") for s in dyn[1::2])}, source="test")
    o = run_content(p, k=p.lube.skirt_stiffness, deg_end=5.5, rtol=1e-9, atol_content=1e-15, dense=True)
    assert o.success, o.message
    Y = o.at([math.radians(5.0) / p.engine.omega])
    assert abs(Y[0, 0]) > 10e-6                      # the skirt moved
    assert abs(e_t - Y[0, 0] * 1e6) < 0.02 and abs(e_b - Y[1, 0] * 1e6) < 0.02


def test_dynamic_elastic_skirt_with_liner_film_runs_on_its_own():
    """The liner-film supply on a shipped script: the script runs the model's pre-step hooks
    (``Model.pre_step_hooks``), so the liner is exchanged before each step as in ``run_exudyn``. 0-30 deg at
    0.05 deg against the direct ODE's content run (Radau, rtol 1e-9, steps capped at 0.05 deg, the same first-order
    exchange): measured 60.74 / 33.76 um printed; without the exchange Exudyn ends 0.04 / 0.23 um away."""
    import math

    from pistones.analysis.backends.ode.content_run import run_content

    dyn = ["--set", "contact.model=reynolds", "--set", "lube.cavitation=mass-conserving", "--set",
           "lube.skirt=elastic", "--set", "lube.elasticity=dynamic", "--set", "lube.supply=liner-film"]
    r = _run("piston_2dof.py", "--end-deg", "30", "--step-deg", "0.05", *dyn)
    assert r.returncode == 0, r.stderr
    result = r.stdout.strip().splitlines()[-1]
    e_t, e_b = (float(v) for v in re.search(r"e_t (-?[\d.]+) um, e_b (-?[\d.]+) um$", result).groups())
    p = default_params().with_values({k: v for k, v in (s.split("=") for s in dyn[1::2])}, source="test")
    o = run_content(p, k=p.lube.skirt_stiffness, deg_end=30.5, rtol=1e-9, atol_content=1e-15, dense=True,
                    method="Radau", max_step_deg=0.05)
    assert o.success, o.message
    Y = o.at([math.radians(30.0) / p.engine.omega])
    print(f"script {e_t} / {e_b} um, ODE {Y[0, 0] * 1e6:.4f} / {Y[1, 0] * 1e6:.4f} um")
    assert abs(e_t - Y[0, 0] * 1e6) < 0.06 and abs(e_b - Y[1, 0] * 1e6) < 0.06


def test_a_refusal_of_the_models_parts_is_one_line_exit_2():
    """The Exudyn film refuses the quasi-static elastic skirt while the model is built: one line, exit 2."""
    r = _run("piston_2dof.py", "--end-deg", "5", "--set", "contact.model=reynolds", "--set",
             "lube.cavitation=mass-conserving", "--set", "lube.skirt=elastic")
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "lube.elasticity = 'quasi-static'" in r.stderr
    assert r.stdout == ""
