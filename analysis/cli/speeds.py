"""``pistones speeds``: is the NES robust to engine speed? (beyond the paper)

For each engine speed the 2-DOF baseline and one NES design are simulated; the docs/model.md s.5
improvements ``100 (|V_2dof| - |V_3dof|)/|V_2dof|`` are taken of the **means over the last
``run.stat_cycles`` cycles** of each metric (single cycles scatter by 15-25 %), averaged
into mean severity (four values), mean NoI (two) and mean ET (two) improvement, beside
the % increase of the cycle-mean friction power loss. Writes ``speeds.json`` (one row per
speed plus a verdict), ``speeds.nc`` (the same over dim ``rpm``) and ``speeds.png``.

Uncertainty: each improvement carries the delta-method standard error and 95 % interval
of :func:`pistones.analysis.metrics.improvements.group_improvement` (the design study's estimator:
cycles of a run treated as independent draws, the two runs as independent samples).
"""
from __future__ import annotations

import math
import sys

import numpy as np

from pistones.analysis.cli.friction import Design, load_run_params, prepare_out_dir, write_json

SEVERITY = ("et_acc_max", "et_acc_min", "eb_acc_max", "eb_acc_min")
NOI = ("noi_top", "noi_bottom")
ET = ("et_ts", "et_ats")
GROUPS = {"severity": SEVERITY, "noi": NOI, "et": ET}
MAX_SPEEDS = 200


def parse_rpm(text: str) -> list[float]:
    """``"1500:6000:500"`` (start:stop:step, stop included) or ``"1500,3000,4500"``."""
    from pistones.analysis.cli.main import UsageError

    text = text.strip()
    try:
        parts = [float(x) for x in (text.split(":") if ":" in text else text.split(",")) if x.strip()]
    except ValueError:
        raise UsageError(f"--rpm {text!r}: expected start:stop:step or a comma list of speeds") from None
    if ":" in text:
        if len(parts) != 3:
            raise UsageError(f"--rpm {text!r}: expected start:stop:step")
        a, b, step = parts
        if not (step > 0 and b >= a):
            raise UsageError(f"--rpm {text!r}: need start <= stop and step > 0")
        n = int(math.floor((b - a) / step + 1e-9)) + 1
        if n > MAX_SPEEDS:
            raise UsageError(f"--rpm {text!r}: {n} speeds, at most {MAX_SPEEDS}")
        values = [a + i * step for i in range(n)]
    else:
        values = parts
    if not values:
        raise UsageError(f"--rpm {text!r}: no speeds")
    if len(values) > MAX_SPEEDS:
        raise UsageError(f"--rpm {text!r}: {len(values)} speeds, at most {MAX_SPEEDS}")
    if not all(math.isfinite(v) and v > 0 for v in values):
        raise UsageError(f"--rpm {text!r}: speeds must be finite and > 0")
    return values


def _cycles(res, key) -> np.ndarray:
    return np.asarray(res.cycle_values(key), float) if key in res.cycle_metrics else np.array([])


def compare(base: dict, nes: dict) -> dict:
    """One speed's row from the per-cycle metrics of the two runs.

    ``base`` and ``nes`` map metric name -> values over the evaluated (last) cycles.
    Improvements and their standard errors / 95 % intervals come from
    :func:`pistones.analysis.metrics.improvements.group_improvement` (ratio of cycle means, delta
    method with the members' covariance, Welch degrees of freedom), the same estimator the
    design study uses; ``*_last`` is the last cycle alone (the paper's basis).
    """
    from pistones.analysis.metrics.improvements import group_improvement, improvement

    def stats(keys):
        b = np.stack([base[k] for k in keys], axis=-1)
        n = np.stack([nes[k] for k in keys], axis=-1)
        return group_improvement(b, n)

    row = {}
    for group, keys in GROUPS.items():
        for k in keys:
            s = stats((k,))
            row[f"imp_{k}"], row[f"imp_{k}_std"] = float(s.mean), float(s.se)
            row[f"imp_{k}_last"] = float(improvement(base[k][-1], nes[k][-1]))
        s = stats(keys)
        row[group], row[f"{group}_std"] = float(s.mean), float(s.se)
        row[f"{group}_low"], row[f"{group}_high"] = float(s.low), float(s.high)
        row[f"{group}_last"] = float(np.mean([row[f"imp_{k}_last"] for k in keys]))
    # power: an increase is positive when the NES loses more (the opposite sign of an improvement)
    s = stats(("power_loss_mean",))
    row["power"], row["power_std"] = -float(s.mean), float(s.se)
    row["power_low"], row["power_high"] = -float(s.high), -float(s.low)
    pb, pn = base["power_loss_mean"], nes["power_loss_mean"]
    row["power_last"] = 100.0 * (pn[-1] / pb[-1] - 1.0) if pb[-1] else math.nan
    for name, v in (("power_2dof", pb), ("power_nes", pn)):
        row[name] = float(v.mean())
        row[f"{name}_std"] = float(v.std(ddof=1) / math.sqrt(v.size)) if v.size > 1 else math.nan
    row["feasible"] = bool(all(row[f"imp_{k}"] >= 0 for keys in GROUPS.values() for k in keys))
    return row


KEYS = SEVERITY + NOI + ET + ("power_loss_mean",)


def run_speed(params, design: Design, rpm: float) -> dict:
    """Baseline and NES at one speed: per-cycle metrics of the evaluated (last) cycles."""
    from pistones.analysis.backends.ode.run import simulate

    p = params.with_values({"engine.rpm": rpm}, source="--rpm")
    base = simulate(p, nes=False, store="none", evaluate="stats")
    nes = simulate(design.apply(p), nes=True, store="none", evaluate="stats")
    return {"rpm": rpm, "base": {k: _cycles(base, k) for k in KEYS}, "nes": {k: _cycles(nes, k) for k in KEYS},
            "success": bool(base.success and nes.success),
            "message": "; ".join(m for m, ok in ((f"2-DOF: {base.message}", base.success),
                                                 (f"NES: {nes.message}", nes.success)) if not ok),
            "solve_s": base.solve_s + nes.solve_s}


def verdict(rows: list[dict]) -> dict:
    """Where all three mean improvements stay positive, and how far they move with speed."""
    ok = [r for r in rows if r["success"]]
    good = [r["rpm"] for r in ok if all(r[g] > 0 for g in GROUPS)]
    feas = [r["rpm"] for r in ok if r["feasible"]]
    spread = {g: (min(r[g] for r in ok), max(r[g] for r in ok)) if ok else (math.nan, math.nan) for g in GROUPS}
    spread["power"] = (min(r["power"] for r in ok), max(r["power"] for r in ok)) if ok else (math.nan, math.nan)
    # an interval (95 %) excluding zero: the sign of the change is resolved at that speed
    significant = {g: {"better": [r["rpm"] for r in ok if r[f"{g}_low"] > 0],
                       "worse": [r["rpm"] for r in ok if r[f"{g}_high"] < 0]} for g in GROUPS}
    robust = bool(ok) and len(good) == len(ok)
    text = (f"all three mean improvements positive at {len(good)} of {len(ok)} speeds"
            + (f" ({', '.join(f'{v:g}' for v in good)} rpm)" if good and not robust else "")
            + f"; every improvement non-negative (docs/model.md s.5 feasibility) at {len(feas)} of {len(ok)}; "
            + "; ".join(f"{g} {lo:+.1f}..{hi:+.1f} %" for g, (lo, hi) in spread.items()))
    text += "; 95 % interval above / below zero at " + ", ".join(
        f"{g} {len(v['better'])}/{len(v['worse'])}" for g, v in significant.items()) + f" of {len(ok)} speeds"
    return {"robust": robust, "positive_at_rpm": good, "feasible_at_rpm": feas, "significant": significant,
            "range_pct": {g: list(v) for g, v in spread.items()}, "text": text}


def register(subparsers) -> None:
    """Add the ``speeds`` sub-command and its options to ``subparsers`` (sets ``func`` to :func:`run`)."""
    p = subparsers.add_parser(
        "speeds", help="2-DOF vs NES over engine speed: improvements and power-loss increase",
        description=__doc__.splitlines()[0].replace("``", ""))
    from pistones.analysis.cli.common import add_param_args

    # the NES design is the nes group (--mass-ratio/--kt/--ct; default the paper's 12.5 % optimum);
    # --nes is accepted for symmetry with simulate: both models are always run
    add_param_args(p, run=False)
    p.add_argument("--rpm", metavar="START:STOP:STEP|LIST", default="1500:6000:500",
                   help="engine speeds, stop included (default 1500:6000:500)")
    p.add_argument("--cycles", type=int, metavar="N", help="engine cycles per run (default: run.cycles)")
    p.add_argument("--workers", type=int, default=1, metavar="N",
                   help="parallel processes (one speed each; default 1)")
    p.add_argument("--out", metavar="DIR", required=True, help="output directory")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``pistones speeds``: 2-DOF against NES over engine speed: improvements and power-loss increase.

    Returns the exit status: 0, or 1 if a run failed. Bad input raises ParameterError or UsageError (exit 2).
    """
    import matplotlib

    matplotlib.use("Agg")
    import xarray as xr

    from pistones.analysis.plots import friction as fp
    from pistones.analysis.cli.main import UsageError
    from pistones.analysis.io import save_figure, write_netcdf

    import argparse

    speeds = parse_rpm(args.rpm)
    # --rpm here is a list of speeds, not the shared single-speed override
    params = load_run_params(argparse.Namespace(**{**vars(args), "rpm": None}))
    design = Design(params.nes.mass_ratio, params.nes.k_t, params.nes.c_t, "nes group")
    for rpm in speeds:
        design.apply(params.with_values({"engine.rpm": rpm}))   # refuse bad values up front
    if args.workers < 1:
        raise UsageError(f"--workers {args.workers}: must be >= 1")
    out = prepare_out_dir(args.out)

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    log(f"speeds: {len(speeds)} speeds x 2 runs of {params.run.cycles} cycles, {design.title}")
    if args.workers > 1 and len(speeds) > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=args.workers) as pool:
            raw = list(pool.map(run_speed, [params] * len(speeds), [design] * len(speeds), speeds))
    else:
        raw = []
        for rpm in speeds:
            raw.append(run_speed(params, design, rpm))
    rows = []
    for r in raw:
        row = {"rpm": r["rpm"], "success": r["success"], "message": r["message"], "solve_s": r["solve_s"],
               **compare(r["base"], r["nes"])}
        rows.append(row)
        log(f"  {r['rpm']:6g} rpm: severity {row['severity']:+6.1f} %, NoI {row['noi']:+6.1f} %, "
            f"ET {row['et']:+6.1f} %, power {row['power']:+5.1f} % "
            f"({row['power_2dof']:.1f} -> {row['power_nes']:.1f} W)" + ("" if r["success"] else f"  FAILED {r['message']}"))
    v = verdict(rows)
    log(f"speeds: {v['text']}")

    out.mkdir(parents=True, exist_ok=True)
    cols = [k for k in rows[0] if k not in ("rpm", "message")]
    ds = xr.Dataset({k: ("rpm", np.array([row[k] for row in rows])) for k in cols},
                    coords={"rpm": ("rpm", np.array(speeds), {"units": "rpm"})},
                    attrs={"design": design.title, "stat_cycles": params.run.stat_cycles,
                           "cycles": params.run.cycles, "verdict": v["text"]})
    write_netcdf(out / "speeds.nc", ds)
    table = {k: [row[k] for row in rows] for k in rows[0]}
    fig = fp.plot_speed_sweep(table, title=f"{design.title} vs 2-DOF; means of the last "
                                           f"{params.run.stat_cycles} of {params.run.cycles} cycles, ±1 standard error")
    save_figure(out / "speeds.png", fig)
    write_json(out / "speeds.json", {
        "command": "speeds", "parameter_set": params.name, "design": {"mass_ratio": design.mass_ratio,
                                                                      "k_t": design.k_t, "c_t": design.c_t},
        "cycles": params.run.cycles, "stat_cycles": params.run.stat_cycles,
        "definition": "improvement = 100 (|V_2dof| - |V_3dof|)/|V_2dof| of last-cycles means; groups are means "
                      "of their members; power = % increase of the cycle-mean loss; *_std = standard error, *_low/*_high = 95 % interval; "
                      "*_last = the last cycle alone",
        "verdict": v, "rows": rows, "params": params.to_dict()})
    return 0 if all(r["success"] for r in rows) else 1
