"""``pistones friction``: friction power loss with and without the NES (paper Figs 17-19).

Runs the 2-DOF baseline and each NES design at one engine speed, turns the contact forces
into friction and power loss (:mod:`pistones.models.friction`, docs/model.md s.6) and writes

- ``friction.json``: cycle-mean power loss of every run (last cycle, and mean / spread /
  95 % interval over the last ``run.stat_cycles`` cycles), its viscous and boundary parts,
  the mixed-regime fraction, and the % increase of each design over the baseline, beside
  the paper's 107 / 113 / 119 W;
- ``friction.nc``: instantaneous loss, film ratio and regime over the last three cycles;
- ``fig17_power_loss_<design>.png``: the instantaneous loss against crank angle for the
  ``nes`` group's design (``--mass-ratio/--kt/--ct``; default the 12.5 % optimum, Fig. 17)
  and each ``--plot-designs`` design (default the 20 % optimum, Fig. 18),
  ``regime.png`` (Lambda and the mixed regime along the cycle) and
  ``fig19_power_increase.png`` (the increase for each mass ratio's optimum).

Fig. 19's designs come from a design study's selection (``--results DIR`` reads
``DIR/selection.json``), or from ``--designs`` (default: the paper's Table 1).
"""
from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pistones.analysis.io import json_safe

from pistones.analysis.cli.common import load_run_params, prepare_out_dir, write_json
from pistones.analysis.friction.study import RunLoss, history_dataset, increase, run_loss  # noqa: F401
from pistones.analysis.study.designs import Design, parse_designs, read_selection  # noqa: F401
from pistones.analysis.study.paper import FIG18_DESIGN, TABLE1_DESIGNS


# --------------------------------------------------------------------------- output helpers


# --------------------------------------------------------------------------- CLI

def register(subparsers) -> None:
    """Add the ``friction`` sub-command and its options to ``subparsers`` (sets ``func`` to :func:`run`)."""
    p = subparsers.add_parser(
        "friction", help="friction power loss with and without the NES (Figs 17-19)",
        description=__doc__.splitlines()[0].replace("``", ""))
    from pistones.analysis.cli.common import add_param_args

    add_param_args(p)
    p.add_argument("--plot-designs", metavar="EPS:KT:CT[,...]|none", default=FIG18_DESIGN,
                   help="further NES designs to draw the instantaneous loss for, beside the --mass-ratio/--kt/--ct "
                        f"one (default {FIG18_DESIGN}, the paper's Fig. 18)")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--results", metavar="DIR", help="design-study results: take Fig. 19's optima from DIR/selection.json")
    # default None, not "last": a --basis given without --results is refused instead of ignored
    p.add_argument("--basis", choices=["last", "mean"], default=None,
                   help="with --results (only): the optimum selected on the last cycle (the paper's) or on the "
                        "multi-cycle means (default: last)")
    src.add_argument("--designs", metavar="EPS:KT:CT[,...]|none", default=TABLE1_DESIGNS,
                     help="optima for Fig. 19 (default: the paper's Table 1); 'none' skips Fig. 19")
    p.add_argument("--out", metavar="DIR", required=True, help="output directory")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``pistones friction``: friction power loss (W) with and without the NES (paper Figs 17-19, docs/model.md s.6).

    Returns the exit status: 0. Bad input raises ParameterError or UsageError (exit 2).
    """
    import matplotlib

    matplotlib.use("Agg")
    from pistones.analysis.plots import friction as fp
    from pistones.analysis.io import save_figure, write_netcdf

    # Everything that can be refused is checked before the first simulation.
    from pistones.analysis.cli.common import pressure_from_args

    from pistones.analysis.errors import UsageError

    if args.basis is not None and not args.results:
        raise UsageError(f"--basis {args.basis} applies to the optima of --results DIR; give --results or drop --basis")
    params = load_run_params(args)
    pressure = pressure_from_args(args)
    nes_designs = [Design(params.nes.mass_ratio, params.nes.k_t, params.nes.c_t, "nes group")]
    if args.plot_designs.strip().lower() != "none":
        nes_designs += [d for d in parse_designs(args.plot_designs, "--plot-designs")
                        if d.key != nes_designs[0].key]
    if args.results:
        fig19 = read_selection(args.results, args.basis or "last")
    elif args.designs.strip().lower() == "none":
        fig19 = []
    else:
        fig19 = parse_designs(args.designs, "--designs", source="paper Table 1" if args.designs == TABLE1_DESIGNS else "cli")
    # Fig. 19 also draws the paper's own Table 1 designs run in this model, beside our optima
    paper19 = parse_designs(TABLE1_DESIGNS, source="paper Table 1") if args.results else []
    for d in nes_designs + fig19 + paper19:
        d.apply(params)                                  # raises ParameterError on bad values
    out = prepare_out_dir(args.out)

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    log(f"friction: {params.engine.rpm:g} rpm, {params.run.cycles} cycles per run, "
        f"{1 + len({d.key for d in nes_designs + fig19 + paper19})} runs")
    base = run_loss(params, None, pressure)
    log(f"  2-DOF: {_fmt(base)}")
    runs: dict[tuple, RunLoss] = {}
    for d in nes_designs + fig19 + paper19:
        if d.key not in runs:
            runs[d.key] = run_loss(params, d, pressure)
            log(f"  {d.title}: {_fmt(runs[d.key])}")

    def entry(d):
        r = runs[d.key]
        return {**r.summary(), **increase(base, r)}

    doc = {
        "command": "friction", "parameter_set": params.name, "rpm": params.engine.rpm,
        "cycles": params.run.cycles, "stat_cycles": params.run.stat_cycles,
        "definition": "power_loss_mean: cycle mean of P_L over the last cycle (W); power_loss_stats: "
                      "mean/std/95 % interval over the last stat_cycles cycles; increase_pct from those means",
        "baseline": base.summary(),
        "nes": [entry(d) for d in nes_designs],
        "fig19": [entry(d) for d in fig19],
        "fig19_paper": [entry(d) for d in paper19],
        "paper": {"power_2dof_W": fp.PAPER_POWER_W["2dof"],
                  "power_nes_W": {"12.5": fp.PAPER_POWER_W[12.5], "20": fp.PAPER_POWER_W[20.0]},
                  "increase_pct": {"12.5": fp.PAPER_INCREASE_PCT[12.5], "20": fp.PAPER_INCREASE_PCT[20.0]}},
        "params": params.to_dict(),
    }
    out.mkdir(parents=True, exist_ok=True)
    ds = history_dataset([base] + [runs[d.key] for d in nes_designs])
    if ds is not None:
        write_netcdf(out / "friction.nc", ds)
    if base.last is not None:
        regimes = {"2-DOF": base.last}
        for d in nes_designs:
            r = runs[d.key]
            if r.last is None:
                continue
            regimes[d.title] = r.last
            means = {"2dof": base.stats()["mean"], "nes": r.stats()["mean"]}
            fig = fp.plot_power_loss(base.last, r.last, nes_label=d.title, means=means)
            fig.axes[0].set_title(f"{params.engine.rpm:g} rpm, last three cycles "
                                  f"(legend: mean of the last {params.run.stat_cycles} cycles)", fontsize="small")
            save_figure(out / f"fig17_power_loss_{d.label}.png", fig)
        save_figure(out / "regime.png", fp.plot_regime(regimes))
    def bars(designs, entries):
        return [dict(mass_ratio=d.mass_ratio, k_t=d.k_t, c_t=d.c_t, increase_pct=e["increase_pct"],
                     increase_pct_std=e["increase_pct_se"], increase_pct_last=e["increase_pct_last"])
                for d, e in zip(designs, entries) if e["increase_pct"] is not None]
    rows = bars(fig19, doc["fig19"])
    if rows:
        paper_only = all(d.source == "paper Table 1" for d in fig19)
        fig = fp.plot_power_increase(rows, paper_rows=bars(paper19, doc["fig19_paper"]),
                                     rows_label="paper Table 1 design" if paper_only else "our optimum")
        fig.axes[0].set_title(f"{params.engine.rpm:g} rpm; 2-DOF baseline {_w(base.stats()['mean'])} "
                              f"(paper {fp.PAPER_POWER_W['2dof']:g} W); bars ±1 standard error", fontsize="small")
        save_figure(out / "fig19_power_increase.png", fig)
    write_json(out / "friction.json", doc)
    failed = [r.label for r in [base, *runs.values()] if not r.success]
    if failed:
        log(f"friction: {len(failed)} run(s) did not complete: {', '.join(failed)}")
        return 1
    return 0


def _w(v) -> str:
    return "n/a" if v is None or not math.isfinite(v) else f"{v:.1f} W"


def _fmt(r: RunLoss) -> str:
    s = r.stats()
    txt = f"mean {_w(s['mean'])} over the last {s['n']} cycles"
    if r.last_cycle is not None:
        txt += f", mixed regime {100 * r.last_cycle.mixed_fraction_any:.1f} % of the last cycle"
    return txt if r.success else f"{txt} (FAILED: {r.message})"
