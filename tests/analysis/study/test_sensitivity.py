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
    got = {(v.wet, v.key, round(v.value(p) / p.get(v.key), 6) if v.kind == "factor" else v.amount) for v in VARIATIONS}
    want = {(False, k, f) for k, f in (
        ("contact.e_mod", 0.5), ("contact.e_mod", 2.0), ("contact.radius", 0.5), ("contact.radius", 2.0),
        ("contact.clearance", 0.75), ("contact.clearance", 1.25), ("contact.zeta", 0.3), ("contact.zeta", 3.0),
        ("contact.zeta", 0.03), ("contact.zeta", 0.1), ("contact.zeta", 0.3),
        ("piston.i_pis", 0.7), ("piston.i_pis", 1.3), ("piston.a", 0.8), ("piston.a", 1.2),
        ("piston.b", 0.8), ("piston.b", 1.2), ("engine.rpm", -500.0), ("engine.rpm", 500.0))}
    want |= {(True, k, f) for k, f in (("lube.arc_deg", 1.0), ("lube.arc_deg", 0.7), ("lube.arc_deg", 1.3),
                                       ("friction.sigma", 0.5), ("friction.sigma", 2.0), ("friction.eta0", 0.5),
                                       ("friction.eta0", 2.0))}
    assert got == want
    for v in VARIATIONS:                       # every variation is a valid parameter set
        q = v.apply(p)
        assert q.get(v.key) == pytest.approx(v.value(p))
        assert q.contact.model == ("reynolds" if v.wet else "hertz")
    assert Variation("engine.rpm", "delta", -500.0).apply(p).engine.rpm == 2500.0
    assert [v.label for v in variations_for(["contact.zeta"])] == [
        "contact.zeta x0.3", "contact.zeta x3", "contact.zeta = 0.03", "contact.zeta = 0.1", "contact.zeta = 0.3"]
    assert [v.label for v in variations_for(["contact.model"])][:2] == ["wet: nominal estimates", "wet: lube.arc_deg -30 %"]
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


def test_claims_need_the_minimum_effect_and_count_deterministic_results():
    """An interval above zero is not enough: the mean must reach min_effect (5 % by default); a
    zero-width interval (a periodic response) is deterministic and holds on its mean alone."""
    nominal = _row("nominal", (10, 2, 18), (3, 1, 5), (20, 10, 30), (4, 3, 5))
    assert claims(nominal, [])["severity"]["survives"]
    assert not claims(nominal, [])["noi"]["survives"]                          # +3 % [1, 5]: below 5 %
    assert claims(nominal, [], min_effect=2.0)["noi"]["survives"]
    det = _row("periodic", (7, 7, 7), (0, 0, 0), (4, 4, 4), (1, 1, 1))
    c = claims(det, [])
    assert c["severity"]["survives"] and not c["noi"]["survives"] and not c["et"]["survives"]
