"""The sensitivity study's variations and claims logic (issue 11, item 5), on constructed rows."""
from __future__ import annotations

import pytest

from pistones.models import ParameterError, default_params
from pistones.analysis.study.sensitivity import VARIATIONS, Variation, claims, variations_for


def _row(label, sev, noi, et, pl, status="ok"):
    def st(m, lo, hi):
        return {"mean": m, "ci_low": lo, "ci_high": hi, "significance": 1 if lo > 0 else (-1 if hi < 0 else 0)}
    return {"label": label, "status": status, "severity": st(*sev), "noi": st(*noi), "et": st(*et),
            "power_loss_change": st(*pl)}


def test_default_variations_cover_the_issue_list():
    p = default_params()
    got = {(v.key, round(v.value(p) / p.get(v.key), 6) if v.kind == "factor" else v.amount) for v in VARIATIONS}
    want = {("contact.e_mod", 0.5), ("contact.e_mod", 2.0), ("contact.radius", 0.5), ("contact.radius", 2.0),
            ("contact.clearance", 0.75), ("contact.clearance", 1.25), ("contact.zeta", 0.3), ("contact.zeta", 3.0),
            ("piston.i_pis", 0.7), ("piston.i_pis", 1.3), ("piston.a", 0.8), ("piston.a", 1.2),
            ("piston.b", 0.8), ("piston.b", 1.2), ("engine.rpm", -500.0), ("engine.rpm", 500.0)}
    assert got == want
    for v in VARIATIONS:                       # every variation is a valid parameter set
        assert v.apply(p).get(v.key) == pytest.approx(v.value(p))
    assert Variation("engine.rpm", "delta", -500.0).apply(p).engine.rpm == 2500.0
    assert [v.label for v in variations_for(["contact.zeta"])] == ["contact.zeta x0.3", "contact.zeta x3"]
    with pytest.raises(ParameterError, match="--vary"):
        variations_for(["contact.nope"])


def test_claims_survive_only_when_every_interval_agrees():
    nominal = _row("nominal", (10, 2, 18), (8, 3, 13), (20, 10, 30), (4, 3, 5))
    rows = [_row("a", (5, 1, 9), (6, -1, 13), (25, 15, 35), (5, 4, 6)),
            _row("b", (12, 4, 20), (9, 2, 16), (18, 8, 28), (-1, -3, 1))]
    c = claims(nominal, rows)
    assert c["severity"]["survives"] and c["et"]["survives"]
    assert not c["noi"]["survives"] and c["noi"]["fails_under"] == ["a"]
    # friction power rises nominally; "b" cannot tell it from zero
    assert c["power_loss_change"]["claim"].startswith("friction power rises")
    assert not c["power_loss_change"]["survives"] and c["power_loss_change"]["fails_under"] == ["b"]
    assert c["severity"]["range"] == [5, 12]
    # a failed variation breaks every claim
    c2 = claims(nominal, rows[:1] + [_row("c", (10, 2, 18), (8, 3, 13), (20, 10, 30), (4, 3, 5), status="failed")])
    assert not any(c2[k]["survives"] for k in c2)
