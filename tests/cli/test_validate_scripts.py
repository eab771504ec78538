"""``pistones validate --model``: the script decides the model, the direct ODE runs with what it built (issue 25)."""
import json

import pytest

pytest.importorskip("exudyn")

from pistones.analysis.backends.exudyn.run import DEFAULT_SCRIPTS, script_model
from pistones.analysis.cli.main import main
from pistones.models import default_params

NES_SCRIPT = DEFAULT_SCRIPTS[True]
PENDULUM_LINE = "params.m_t, params.nes.length, params.engine.gravity)"
SPRING_LINE = ("spring = TorsionSpring(mbs, piston.rotation_marker, pendulum.rotation_marker, params.nes.k_t, params.nes.c_t,\n"
               "                           pivot_mu_r=params.nes.pivot_friction * params.nes.pivot_radius, absorber=pendulum,\n"
               "                           gravity=params.engine.gravity)")
RETURN_LINE = "pendulums=[pendulum], parts=[pin, spring],"


def _script(tmp_path, name, *edits):
    src = NES_SCRIPT.read_text()
    for old, new in edits:
        assert old in src, old
        src = src.replace(old, new)
    path = tmp_path / name
    path.write_text(src)
    return path


def two_pendulums(tmp_path):
    """A second pendulum (same bob) with a spring of twice the stiffness: a 4-DOF model."""
    return _script(tmp_path, "two.py", (SPRING_LINE, SPRING_LINE + "\n"
                   "    second = PendulumNES(mbs, piston.pin_marker, [params.engine.crank_radius + params.engine.conrod, 0.0],\n"
                   "                         params.m_t, params.nes.length, params.engine.gravity)\n"
                   "    spring2 = TorsionSpring(mbs, piston.rotation_marker, second.rotation_marker, 2 * params.nes.k_t,\n"
                   "                            params.nes.c_t)"),
                   ("carried=[piston, pin, pendulum]", "carried=[piston, pin, pendulum, second]"),
                   (RETURN_LINE, "pendulums=[pendulum, second], parts=[pin, spring, spring2],"))


def test_two_pendulums_recorded_one_entry_each(tmp_path):
    info = script_model(default_params(), two_pendulums(tmp_path))
    b = info["built"]
    assert info["dof"] == 4 and info["pendulums"] == 2 and info["kind"] == "4dof-nes"
    assert info["label"] == "4-DOF NES (2 pendulums)"
    assert b["nes.k_t"] == 80.0 and b["nes2.k_t"] == 160.0          # each spring with its own pendulum
    assert b["nes.m_t"] == b["nes2.m_t"] == pytest.approx(default_params().m_t)
    shipped = script_model(default_params(), NES_SCRIPT)
    assert shipped["dof"] == 3 and shipped["label"] == "3-DOF NES" and "nes2.k_t" not in shipped["built"]
    assert script_model(default_params(), DEFAULT_SCRIPTS[False])["label"] == "2-DOF"


def test_validate_refuses_what_the_ode_cannot_represent(tmp_path, capsys):
    out = tmp_path / "v"
    assert main(["validate", "--model", str(two_pendulums(tmp_path)), "--no-plots", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "two.py" in err and "2 pendulums" in err and "direct ODE" in err
    assert not out.exists()


def test_unlisted_pendulum_is_warned_and_refused_by_validate(tmp_path, capsys):
    path = _script(tmp_path, "forgot.py", (RETURN_LINE, "pendulums=[], parts=[pin, spring],"))
    info = script_model(default_params(), path)
    assert info["pendulums"] == 0 and len(info["warnings"]) == 1 and "pendulums=[...]" in info["warnings"][0]
    assert main(["validate", "--model", str(path), "--no-plots", "--out", str(tmp_path / "v")]) == 2
    err = capsys.readouterr().err
    assert "pistones: warning: model script forgot.py" in err and "not listed" in err


def test_build_returning_none_exits_2_naming_the_script(tmp_path, capsys):
    path = _script(tmp_path, "noreturn.py", ("    return Model(", "    Model("))
    out = tmp_path / "s"
    assert main(["simulate", "--model", str(path), "--cycles", "1", "--no-plots", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "noreturn.py" in err and "build() must return a Model" in err and "NoneType" in err
    assert not out.exists()


@pytest.mark.slow
def test_edited_pendulum_passes_with_the_values_the_script_built(tmp_path, capsys):
    """A pendulum of 0.08 m in the script (params.nes.length stays 0.05): the ODE runs it too.

    Without --nes: the script's pendulum makes it the NES model; the component script gets its
    acceptance step by default. Measured: ~0.06 um (it failed with 13.4 um before issue 25).
    """
    path = _script(tmp_path, "long.py", ("params.m_t, params.nes.length,\n", "params.m_t, 0.08,\n"))
    out = tmp_path / "v"
    assert main(["validate", "--model", str(path), "--no-plots", "--out", str(out)]) == 0
    doc = json.loads((out / "validation.json").read_text())
    assert doc["nes"] and doc["model"] == "3-DOF NES" and doc["passed"]
    assert doc["ode_values_from_script"] == {"nes.length": pytest.approx(0.08)}
    assert doc["exudyn_step_deg"] == pytest.approx(0.005)
    assert "nes.length = 0.08" in capsys.readouterr().out
    assert "3-DOF NES" in (out / "validation.md").read_text().splitlines()[0]


def test_help_states_the_real_defaults(capsys):
    with pytest.raises(SystemExit):
        main(["validate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "default: 1, the first power stroke only" in text
    assert "default: 0.005" in text and "run.cycles" not in text


@pytest.mark.slow
@pytest.mark.parametrize("script", ["piston_2dof.py", "piston_nes.py", "piston_2dof_minimal.py", "piston_nes_minimal.py"])
def test_shipped_scripts_pass_at_default_settings(tmp_path, script):
    path = DEFAULT_SCRIPTS[False].parent / script
    out = tmp_path / "v"
    assert main(["validate", "--model", str(path), "--no-plots", "--out", str(out)]) == 0
    doc = json.loads((out / "validation.json").read_text())
    assert doc["passed"] and doc["nes"] == ("nes" in script) and doc["ode_values_from_script"] == {}


def test_legend_names_an_edited_script_and_its_own_design(tmp_path):
    from types import SimpleNamespace

    from pistones.analysis.plots.history import _label

    p = default_params()
    path = _script(tmp_path, "soft.py", (SPRING_LINE, SPRING_LINE.replace("params.nes.k_t,", "40.0,")))
    info = script_model(p, path)
    res = SimpleNamespace(nes=True, params=p, label=info["label"], model_record={"script": str(path), **info})
    text = _label(res)
    assert "soft.py" in text and "k_t 40" in text and "12.5 %" in text
    shipped = SimpleNamespace(nes=True, params=p, label="3-DOF NES",
                              model_record={"script": str(NES_SCRIPT), **script_model(p, NES_SCRIPT)})
    assert _label(shipped) == "3-DOF NES (12.5 %, k_t 80, c_t 0.02)"
