"""Parameter sets: the shipped set, merging, overrides and every class of bad input."""
from __future__ import annotations

import math

import pytest

from pistones.models import FIELD_UNITS, ParameterError, default_params, load_params


def test_default_set_has_every_key_with_unit_and_source():
    p = default_params()
    assert p.name == "crf450-estimate"
    for key in FIELD_UNITS:
        info = p.info[key]
        assert info.unit == FIELD_UNITS[key]
        assert info.source
    assert p.info["engine.conrod"].estimate and not p.info["contact.zeta"].estimate
    # docs/model.md s.8 values
    assert p.engine.bore == 0.096 and p.piston.i_pis == 1.5e-4 and p.contact.zeta == 0.003
    assert p.nes.mass_ratio == 12.5 and p.run.cycles == 60


def test_derived_quantities():
    p = default_params()
    assert p.m_t == pytest.approx(0.125 * 0.365)
    assert p.k_hertz == pytest.approx(4 / 3 * 70e9 * math.sqrt(0.048))
    # c_H(d) = 2 zeta sqrt(1.5 k_H sqrt(d) m) = c_hertz0 d^0.25
    d = 3e-6
    assert p.c_hertz0 * d**0.25 == pytest.approx(2 * 0.003 * math.sqrt(1.5 * p.k_hertz * math.sqrt(d) * 0.365))


def test_partial_file_merges_and_overrides(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text('name = "mine"\n[engine]\nrpm = 4000\n[nes]\nk_t = { value = 60, unit = "Nm/rad^3", source = "test" }\n')
    p = load_params(f, ["contact.clearance=25e-6"])
    assert p.name == "mine" and p.engine.rpm == 4000 and p.nes.k_t == 60 and p.contact.clearance == 25e-6
    assert p.info["nes.k_t"].source == "test" and p.info["contact.clearance"].source == "--set"
    assert p.engine.bore == 0.096


@pytest.mark.parametrize("text, fragment", [
    ("[engine]\nbore = -0.1\n", "engine.bore = -0.1"),
    ("[piston]\nm_pis = 0\n", "piston.m_pis = 0.0"),
    ("[contact]\nclearance = nan\n", "contact.clearance = nan"),
    ("[contact]\ne_mod = inf\n", "contact.e_mod = inf"),
    ("[piston]\na = 0.03\n", "piston.a = 0.03"),
    ("[piston]\nb = 0.025\n", "piston.b = 0.025"),
    ("[engine]\nbore_size = 1\n", "engine.bore_size"),
    ("[engines]\nbore = 1\n", "engines"),
    ("[engine]\nbore = \"wide\"\n", "engine.bore"),
    ("[engine\nbore = 1\n", "malformed TOML"),
    ("[engine]\nbore = { value = 0.1, unit = \"mm\" }\n", "unit 'mm'"),
    ("[run]\ncycles = 2.5\n", "run.cycles"),
    ("[solver]\nrtol = 2\n", "solver.rtol"),
])
def test_bad_files_are_refused_with_one_line(tmp_path, text, fragment):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ParameterError) as exc:
        load_params(f)
    msg = str(exc.value)
    assert fragment in msg and "\n" not in msg


@pytest.mark.parametrize("item, fragment", [
    ("nes.k_t=-5", "nes.k_t = -5.0"), ("nes.kt=5", "nes.kt"), ("novalue", "--set"),
    ("piston.a=abc", "piston.a = 'abc'"), ("nes.mass_ratio=0", "nes.mass_ratio = 0.0"),
])
def test_bad_overrides(item, fragment):
    with pytest.raises(ParameterError) as exc:
        load_params(None, [item])
    assert fragment in str(exc.value)


def test_params_are_frozen_and_with_values_validates():
    p = default_params()
    with pytest.raises(Exception):
        p.engine.rpm = 1.0
    q = p.with_values({"engine.rpm": 3500})
    assert q.engine.rpm == 3500 and p.engine.rpm == 3000
    with pytest.raises(ParameterError):
        p.with_values({"engine.rpm": -1})
