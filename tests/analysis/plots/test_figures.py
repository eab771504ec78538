"""Figures: the windowed spectrum's amplitude scale, non-overlapping Pareto labels, labelled metric axes."""
from __future__ import annotations

from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import xarray as xr  # noqa: E402


def _fake_result(signal_t, signal_b, rpm=3000.0, n_cycles=3, per_cycle=720):
    """A stand-in for SimulationResult: the history variables plots.history.spectra reads."""
    n = n_cycles * per_cycle
    theta = np.arange(n) * (720.0 / per_cycle)
    t = theta / (6.0 * rpm)                                  # deg -> s at rpm
    h = xr.Dataset({"e_t": ("crank_angle_deg", signal_t(t)), "e_b": ("crank_angle_deg", signal_b(t)),
                    "time": ("crank_angle_deg", t), "cycle": ("crank_angle_deg", theta // 720)},
                   coords={"crank_angle_deg": theta})
    piston = SimpleNamespace(a=0.01, skirt_length=0.03)
    return SimpleNamespace(history=h, params=SimpleNamespace(piston=piston), rpm=rpm, nes=False)


@pytest.mark.parametrize("f0, amp", [(200.0, 3e-6), (475.0, 1e-5)])
def test_welch_spectrum_recovers_a_sinusoid(f0, amp):
    """A sinusoid on a bin frequency (a multiple of the cycle frequency rpm/120) has amplitude
    sqrt(2 P) = A exactly with a Hann window and 'spectrum' scaling; e_t = e_b gives no tilt."""
    from pistones.analysis.plots.history import spectra

    res = _fake_result(lambda t: amp * np.sin(2 * np.pi * f0 * t), lambda t: amp * np.sin(2 * np.pi * f0 * t))
    f, a_ep, a_beta = spectra(res)
    assert f[1] - f[0] == pytest.approx(3000.0 / 120.0)      # one-cycle segments: 25 Hz resolution
    k = int(np.argmax(a_ep))
    assert f[k] == pytest.approx(f0)
    assert a_ep[k] == pytest.approx(amp, rel=1e-9)
    assert np.max(a_beta) < 1e-12 * amp / 0.03
    # the Hann window confines the line: two bins away it is down by more than 1e-6
    assert a_ep[k + 3] < 1e-6 * amp


def test_pareto_labels_do_not_overlap():
    import matplotlib.pyplot as plt

    from pistones.analysis.plots.optimise import _place_labels

    fig, ax = plt.subplots(figsize=(6, 4))
    # a tight cluster near the left edge, as in Fig 23
    pts = [(0.1 + 0.05 * i, 2.0 + 0.04 * (i % 3)) for i in range(7)]
    ax.scatter(*zip(*pts))
    ax.set_xlim(0, 10)
    ax.set_ylim(0, 10)
    _place_labels(ax, pts, [f"{e:g} %" for e in (5, 7.5, 10, 12.5, 15, 17.5, 20)], ["r"] * 7)
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    from matplotlib.text import Text

    boxes = [Text.get_window_extent(t, r) for t in ax.texts]      # the text itself, not its leader line
    assert len(boxes) == 7
    frame = ax.get_window_extent(r)
    assert all(frame.x0 <= b.x0 and b.x1 <= frame.x1 for b in boxes)        # none runs over the axis
    for i in range(len(boxes)):
        for j in range(i):
            assert not boxes[i].overlaps(boxes[j]), (ax.texts[i].get_text(), ax.texts[j].get_text())
    plt.close(fig)


def test_metric_labels_have_units():
    from pistones.analysis.plots.labels import METRIC_LABELS, METRIC_UNITS, metric_label

    for key in ("et_acc_max", "noi_top", "et_ts", "power_loss_mean"):
        assert METRIC_UNITS[key] in METRIC_LABELS[key] and METRIC_LABELS[key] != key
    assert metric_label("et_acc_max", short=True) == "et_acc_max (m/s²)"


def test_dry_wet_figure_uses_symlog_only_for_a_wide_panel():
    """Friction rises of hundreds of percent get symmetric-log axes; the other panels stay linear,
    and every plotted mean lies inside its panel's limits."""
    from pistones.analysis.plots.lubrication import dry_wet_figure

    def st(m):
        return {"mean": m, "ci_low": m - 1.0, "ci_high": m + 1.0, "significance": 1}

    rows = [{"epsilon": e, "k_t": 40.0, "c_t": 0.01, "max_multiplier": mu,
             "dry": {"status": "ok", "severity": st(s), "noi": st(5.0), "et": st(3.0), "power_loss_change": st(f / 10)},
             "wet": {"status": "ok", "severity": st(s + 2), "noi": st(0.0), "et": st(1.0), "power_loss_change": st(f)}}
            for e, mu, s, f in [(5.0, 0.5, 1.0, 0.2), (20.0, 3.0, 40.0, 780.0)]]
    fig = dry_wet_figure(SimpleNamespace(rows=rows, settings={"rpm": 3000.0, "eval_cycles": 40}))
    sev, noi, et, fric = fig.axes[:4]
    assert [ax.get_xscale() for ax in (sev, noi, et)] == ["linear"] * 3
    assert fric.get_xscale() == fric.get_yscale() == "symlog"
    assert fric.get_ylim()[0] < 0.2 and fric.get_ylim()[1] > 781.0
    assert "(symlog)" in fric.get_xlabel()
