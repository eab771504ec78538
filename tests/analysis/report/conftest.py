"""A small synthetic reproduction folder for the report tests (no model is run)."""
from __future__ import annotations

import json

import numpy as np
import pytest

STAGES = ("histories", "validation", "sweep", "selection", "friction")


def _png(path, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.plot([0, 1], [0, 1])
    ax.set_title(title)
    fig.savefig(path, dpi=50)
    plt.close(fig)


def _imp(mean, lo, hi):
    return {"last": mean, "mean": mean, "ci_low": lo, "ci_high": hi, "significance": int(lo > 0) - int(hi < 0)}


@pytest.fixture
def reproduction(tmp_path, monkeypatch):
    """(out, params, record): two mass ratios, the 12.5 % optimum on the k_t grid edge, 20 % NA."""
    from pistones.analysis.report import reproduce as rr
    from pistones.models.params import load_params

    out = tmp_path / "rep"
    _png(out / "histories" / "eccentricities.png", "e")
    _png(out / "histories" / "spectra.png", "s")
    _png(out / "histories" / "cycle_metrics.png", "c")
    _png(out / "selection" / "figures" / "fig06_severity_eps12.5.png", "f6")
    _png(out / "selection" / "figures" / "fig14_optima.png", "f14")
    _png(out / "friction" / "fig19_power_increase.png", "f19")
    (out / "sweep").mkdir(parents=True)                  # the stage ran but left nothing to show
    (out / "validation").mkdir(parents=True)
    (out / "selection" / "tables.md").write_text(
        "# Table 1\n\n| ε (%) | k_t | c_t |\n|---|---|---|\n| 12.5 | 100 | 0.02 |\n")
    opt = {"na": False, "k_t": 100.0, "c_t": 0.02, "n_candidates": 3,
           "improvements": {"severity": _imp(9.0, 2.0, 16.0), "noi": _imp(5.0, -1.0, 11.0),
                            "et": _imp(-4.0, -7.0, -1.0)}}
    na = {"na": True, "k_t": None, "c_t": None, "n_candidates": 0}
    sel = {"schema": "pistones.selection/1", "eval_cycles": 6, "confidence": 0.95,
           "mass_ratios": [{"epsilon": 12.5, "n_designs": 9, "n_failed": 0, "n_feasible": {"last": 2, "mean": 3},
                            "optimum": opt, "optimum_multicycle": opt, "optimum_changes": False},
                           {"epsilon": 20.0, "n_designs": 9, "n_failed": 0, "n_feasible": {"last": 0, "mean": 0},
                            "optimum": na, "optimum_multicycle": na, "optimum_changes": False}]}
    (out / "selection" / "selection.json").write_text(json.dumps(sel))
    fr = {"rpm": 3000.0, "stat_cycles": 6,
          "baseline": {"label": "2dof", "power_loss_stats": {"mean": 120.0, "std": 3.0}},
          "nes": [], "fig19": [{"mass_ratio": 12.5, "k_t": 100.0, "c_t": 0.02, "source": "selection.json (last)",
                                "increase_pct": 2.0, "increase_pct_low": 0.5, "increase_pct_high": 3.5,
                                "power_loss_stats": {"mean": 122.4, "std": 3.0}}],
          "fig19_paper": [{"mass_ratio": 12.5, "k_t": 80.0, "c_t": 0.02, "source": "paper Table 1",
                           "increase_pct": 3.0, "increase_pct_low": 1.0, "increase_pct_high": 5.0,
                           "power_loss_stats": {"mean": 123.6, "std": 3.0}}]}
    (out / "friction" / "friction.json").write_text(json.dumps(fr))
    # the grid of the (absent) sweep.nc, and no live model checks: the report's own logic only
    monkeypatch.setattr(rr, "grid_values", lambda out: (np.array([20.0, 60.0, 100.0]), np.array([0.01, 0.02, 0.03])))
    monkeypatch.setattr(rr, "_verification", lambda params: [["a check", "1e-9", "≤ 1e-8", rr._verdict_cell("pass")]])
    record = {s: {"status": "ok", "seconds": 1.0, "command": f"pistones {s} --out {out / s}", "message": ""}
              for s in STAGES}
    return out, load_params(), record
