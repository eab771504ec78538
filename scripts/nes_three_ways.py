"""Does the NES reduce slap? One design answered three ways side by side (issue 21 item 8, a first look).

    python scripts/nes_three_ways.py [--design 12.5:80:0.02] [--dry-cycles 60] [--wet-cycles 12] [--fine] [--only LIST]
                                     [--out FILE.json]

Runs the 2-DOF baseline and the 3-DOF NES design on the direct ODE with three contact models:

- ``dry``: the Hertz corners (the default model; chaotic, so many cycles, the last 2/3 evaluated);
- ``flooded``: the rigid Reynolds film, flooded, Swift-Stieber (``contact.model = "reynolds"``);
- ``full``: the slap model of issue 21 as far as it is coupled: mass-conserving cavitation fed by the
  liner film (``lube.cavitation = "mass-conserving"``, ``lube.supply = "liner-film"``), rigid skirt.

and prints the NES's improvements (severity, NoI, ET; % with 95 % intervals, each against the baseline
of its own model) and the friction power. ``--fine`` adds the full model on the 16 x 32 film grid: its
acceleration peaks are not converged on the default grid (docs/lubrication.md s.11.2.1), so a severity
claim of the full model holds only where both grids agree. The wet runs evaluate the last half of their
cycles. The full model's liner loses the oil that leaks out of the arcs and nothing resupplies it, so
its cycles drift slowly; the comparison is like for like (baseline and design run the same cycles).
"""
from __future__ import annotations

import argparse
import json
import sys
import time


def _run(params, nes):
    from pistones.analysis.backends import simulate

    t0 = time.process_time()
    r = simulate(params, backend="ode", nes=nes, store="none")
    return r, time.process_time() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--design", default="12.5:80:0.02", help="EPS:KT:CT (%%, N m/rad^3, N m s/rad)")
    ap.add_argument("--dry-cycles", type=int, default=60)
    ap.add_argument("--wet-cycles", type=int, default=12)
    ap.add_argument("--fine", action="store_true", help="also the full model on the 16 x 32 film grid")
    ap.add_argument("--only", help="comma-separated models to run (dry, flooded, full, 'full 16x32'); default all")
    ap.add_argument("--out", help="write the table as JSON here")
    a = ap.parse_args(argv)
    from pistones.analysis.metrics.improvements import run_improvements
    from pistones.models import default_params

    eps, kt, ct = (float(v) for v in a.design.split(":"))
    base = default_params().with_values({"nes.mass_ratio": eps, "nes.k_t": kt, "nes.c_t": ct})
    wet = {"run.cycles": a.wet_cycles, "run.stat_cycles": a.wet_cycles // 2}
    models = {"dry": {"run.cycles": a.dry_cycles, "run.stat_cycles": 2 * a.dry_cycles // 3},
              "flooded": {**wet, "contact.model": "reynolds"},
              "full": {**wet, "contact.model": "reynolds", "lube.cavitation": "mass-conserving",
                       "lube.supply": "liner-film"}}
    if a.fine:
        models["full 16x32"] = {**models["full"], "lube.n_circ": 16, "lube.n_axial": 32}
    if a.only:
        want = [w.strip() for w in a.only.split(",")]
        unknown = [w for w in want if w not in models]
        if unknown:
            ap.error(f"--only {unknown[0]!r}: not one of {', '.join(models)} (the 16x32 one needs --fine)")
        models = {k: v for k, v in models.items() if k in want}
    rows = {}
    for name, over in models.items():
        p = base.with_values(over)
        b, tb = _run(p, False)
        d, td = _run(p, True)
        imp = run_improvements(b, d)
        row = {"settings": over, "success": bool(b.success and d.success), "cpu_s": tb + td,
               "improvement": {g: {k: imp[g][k] for k in ("mean", "ci_low", "ci_high", "significance")}
                               for g in ("severity", "noi", "et") if g in imp},
               "baseline": {k: b.metrics_stats()[k]["mean"] for k in ("et_acc_max", "eb_acc_max", "noi_top",
                                                                       "noi_bottom", "et_ts", "power_loss_mean")
                            if k in b.metrics_stats()},
               "design": {k: d.metrics_stats()[k]["mean"] for k in ("et_acc_max", "eb_acc_max", "noi_top",
                                                                     "noi_bottom", "et_ts", "power_loss_mean",
                                                                     "min_film_thickness", "min_fill_fraction",
                                                                     "asperity_share", "mass_balance_rel_residual",
                                                                     "liner_film_mean")
                          if k in d.metrics_stats()}}
        rows[name] = row
        imps = ", ".join(f"{g} {v['mean']:+.1f} % [{v['ci_low']:+.1f}, {v['ci_high']:+.1f}]"
                         for g, v in row["improvement"].items())
        print(f"{name:11s} ({over.get('run.cycles')} cycles, last {over.get('run.stat_cycles')}): {imps}; "
              f"baseline et_acc_max {row['baseline'].get('et_acc_max', float('nan')):.4g} m/s^2, friction "
              f"{row['baseline'].get('power_loss_mean', float('nan')):.4g} -> "
              f"{row['design'].get('power_loss_mean', float('nan')):.4g} W; {tb + td:.0f} s CPU", flush=True)
    if a.out:
        with open(a.out, "w") as f:
            json.dump({"design": {"epsilon": eps, "k_t": kt, "c_t": ct}, "rows": rows}, f, indent=1, default=float)
    return 0


if __name__ == "__main__":
    sys.exit(main())
