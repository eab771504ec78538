"""``pistones speeds``: is the NES robust to engine speed? (beyond the paper)

Runs :func:`pistones.analysis.study.speeds.run_speed` at each ``--rpm`` (the library module says
how the improvements and their intervals are taken) and writes ``speeds.json`` (one row per
speed plus a verdict), ``speeds.nc`` (the same over dim ``rpm``) and ``speeds.png``.
"""
from __future__ import annotations

import math
import sys

import numpy as np

from pistones.analysis.cli.common import load_run_params, prepare_out_dir, write_json
from pistones.analysis.study.designs import Design  # noqa: F401
from pistones.analysis.study.speeds import GROUPS, KEYS, compare, run_speed, verdict  # noqa: F401

MAX_SPEEDS = 200


def parse_rpm(text: str) -> list[float]:
    """``"1500:6000:500"`` (start:stop:step, stop included) or ``"1500,3000,4500"``."""
    from pistones.analysis.errors import UsageError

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
    from pistones.analysis.errors import UsageError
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
