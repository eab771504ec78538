"""``pistones friction``: friction power loss with and without the NES (paper Figs 17-19).

Runs the 2-DOF baseline and each NES design at one engine speed, turns the contact forces
into friction and power loss (:mod:`pistones.analysis.friction.model`, docs/model.md s.6) and writes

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

#: the paper's Table 1 optima (mass ratio %, k_t Nm/rad^3, c_t Nms/rad); 15 % has none
PAPER_TABLE1 = "5:20:0.005,7.5:80:0.01,10:105:0.01,12.5:80:0.02,17.5:40:0.025,20:60:0.035"
#: the design of the paper's Fig. 18 (Fig. 17's, 12.5:80:0.02, is the default nes group)
PAPER_FIG18 = "20:60:0.035"


# --------------------------------------------------------------------------- designs

@dataclass(frozen=True)
class Design:
    """One NES design: mass ratio (%), cubic stiffness k_t (Nm/rad^3), damping c_t (Nms/rad)."""

    mass_ratio: float
    k_t: float
    c_t: float
    source: str = "cli"

    @property
    def key(self) -> tuple[float, float, float]:
        return (self.mass_ratio, self.k_t, self.c_t)

    @property
    def label(self) -> str:
        return f"eps{self.mass_ratio:g}_kt{self.k_t:g}_ct{self.c_t:g}"

    @property
    def title(self) -> str:
        return f"NES {self.mass_ratio:g} % (k_t {self.k_t:g}, c_t {self.c_t:g})"

    def apply(self, params):
        """``params`` with this design's ``nes.*`` values (validated)."""
        return params.with_values({"nes.mass_ratio": self.mass_ratio, "nes.k_t": self.k_t,
                                   "nes.c_t": self.c_t}, source=f"design {self.source}")


def parse_designs(text: str, option: str = "--designs", source: str = "cli") -> list[Design]:
    """Parse ``"12.5:80:0.02,20:60:0.035"`` (mass_ratio:k_t:c_t, comma-separated)."""
    from pistones.analysis.cli.main import UsageError

    out = []
    for item in (s.strip() for s in text.split(",")):
        if not item:
            continue
        parts = item.split(":")
        try:
            if len(parts) != 3:
                raise ValueError
            eps, kt, ct = (float(x) for x in parts)
        except ValueError:
            raise UsageError(f"{option} {item!r}: expected mass_ratio:k_t:c_t, e.g. 12.5:80:0.02") from None
        if not all(math.isfinite(v) for v in (eps, kt, ct)):
            raise UsageError(f"{option} {item!r}: values must be finite")
        out.append(Design(eps, kt, ct, source))
    return out


def read_selection(results_dir, basis: str = "last") -> list[Design]:
    """The optimum per mass ratio from a design study's ``selection.json``.

    The design study's schema ``pistones.selection/1`` (docs/design_study.md) lists
    ``mass_ratios``, each with ``epsilon`` and an ``optimum`` (selected on the last-cycle
    improvements, the paper's procedure: ``basis="last"``) and an ``optimum_multicycle``
    (on the multi-cycle means: ``basis="mean"``); NA optima are skipped. Also accepted, for
    hand-written files: a list of entries, or a mapping holding one under ``optima``, ``selection``
    or ``designs``, or a mapping keyed by mass ratio; each entry gives ``mass_ratio``
    (or ``epsilon``), ``k_t`` and ``c_t``. Entries whose ``k_t`` is null (NA: no feasible
    design) are skipped.
    """
    from pistones.analysis.cli.main import UsageError

    path = Path(results_dir) / "selection.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise UsageError(f"--results {str(results_dir)!r}: cannot read selection.json ({exc.strerror})") from None
    except json.JSONDecodeError as exc:
        raise UsageError(f"--results: malformed {path}: {exc}") from None
    if isinstance(doc, dict) and isinstance(doc.get("mass_ratios"), list):
        key = "optimum" if basis == "last" else "optimum_multicycle"
        entries = [dict(rec.get(key) or {}, mass_ratio=rec.get("epsilon"))
                   for rec in doc["mass_ratios"] if isinstance(rec, dict)]
    else:
        entries = doc
    if isinstance(entries, dict):
        for key in ("optima", "selection", "designs"):
            if key in entries:
                entries = entries[key]
                break
    if isinstance(entries, dict):
        entries = [dict(v, mass_ratio=v.get("mass_ratio", k)) if isinstance(v, dict) else None
                   for k, v in entries.items()]
    designs = []
    for e in entries if isinstance(entries, list) else []:
        if not isinstance(e, dict):
            continue
        eps = e.get("mass_ratio", e.get("epsilon"))
        kt, ct = e.get("k_t"), e.get("c_t")
        if eps is None or kt is None or ct is None:
            continue
        try:
            designs.append(Design(float(eps), float(kt), float(ct), f"selection.json ({basis})"))
        except (TypeError, ValueError):
            raise UsageError(f"--results: bad entry in {path}: {e}") from None
    if not designs:
        raise UsageError(f"--results: no optimum (mass_ratio, k_t, c_t) found in {path}")
    return designs


# --------------------------------------------------------------------------- the study

@dataclass(frozen=True)
class RunLoss:
    """Friction outcome of one simulation.

    Attributes
    ----------
    design : Design or None
        None for the 2-DOF baseline.
    cycle_power : ndarray
        Cycle-mean power loss of each evaluated cycle (W), in cycle order.
    last : FrictionResult or None
        Friction over the stored (last three) cycles, for plots.
    last_cycle : FrictionResult or None
        Friction over the last cycle alone (its regime fractions and parts are reported).
    success : bool
    message : str
    """

    design: "Design | None"
    cycle_power: np.ndarray
    last: object
    last_cycle: object
    success: bool
    message: str

    @property
    def label(self) -> str:
        return "2dof" if self.design is None else self.design.label

    def stats(self) -> dict:
        from pistones.analysis.metrics.objectives import cycle_statistics

        return cycle_statistics(self.cycle_power)

    def summary(self) -> dict:
        s = {"label": self.label, "success": self.success, "message": self.message,
             "power_loss_mean": float(self.cycle_power[-1]) if self.cycle_power.size else None,
             "power_loss_last10": json_safe(self.stats())}
        if self.design is not None:
            s.update(mass_ratio=self.design.mass_ratio, k_t=self.design.k_t, c_t=self.design.c_t,
                     source=self.design.source)
        if self.last_cycle is not None:
            s["last_cycle"] = json_safe(self.last_cycle.summary())
        return s


def run_loss(params, design: Design | None, pressure=None) -> RunLoss:
    """Simulate one run (baseline if ``design`` is None) and evaluate its friction.

    ``pressure`` is an optional measured :class:`~pistones.models.pressure.PressureTable`."""
    from pistones.analysis.friction.model import friction_from_history
    from pistones.analysis.backends.ode.run import simulate

    p = params if design is None else design.apply(params)
    res = simulate(p, nes=design is not None, store="last", evaluate="stats", pressure=pressure)
    power = res.cycle_values("power_loss_mean") if "power_loss_mean" in res.cycle_metrics else np.array([])
    last = last_cycle = None
    if res.history is not None:
        last = friction_from_history(res.history, p)
        final = res.history.where(res.history["cycle"] == res.history["cycle"].max(), drop=True)
        last_cycle = friction_from_history(final, p)
    return RunLoss(design, np.asarray(power, float), last, last_cycle, res.success, res.message)


def increase(base: RunLoss, nes: RunLoss) -> dict:
    """% increase of the cycle-mean loss over the baseline.

    ``increase_pct`` compares the means over the evaluated (last) cycles, with the
    delta-method standard error and 95 % interval of
    :func:`pistones.analysis.metrics.improvements.group_improvement` (the design study's estimator,
    sign flipped: positive = more loss with the NES); ``increase_pct_last`` compares the
    last cycles alone (the paper's basis).
    """
    from pistones.analysis.metrics.improvements import group_improvement

    out = {"increase_pct": None, "increase_pct_se": None, "increase_pct_low": None,
           "increase_pct_high": None, "increase_pct_last": None}
    b, n = base.cycle_power, nes.cycle_power
    if b.size and n.size and b.mean() > 0:
        s = group_improvement(b, n)
        out.update(increase_pct=-float(s.mean), increase_pct_se=float(s.se),
                   increase_pct_low=-float(s.high), increase_pct_high=-float(s.low))
        if b[-1] > 0:
            out["increase_pct_last"] = 100.0 * (n[-1] / b[-1] - 1.0)
    return out


# --------------------------------------------------------------------------- output helpers


def prepare_out_dir(out) -> Path:
    """Check (before any work) that ``out`` is or can be a directory."""
    from pistones.analysis.cli.main import UsageError

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {str(out)!r} exists and is not a directory")
    return out


def write_json(path: Path, doc) -> None:
    from pistones.analysis.io import write_json as _write

    _write(path, json_safe(doc))


def history_dataset(runs: list[RunLoss]):
    """Instantaneous friction of the stored cycles, dims (run, side, crank_angle_deg)."""
    import xarray as xr

    from pistones.analysis.friction.model import SIDES

    runs = [r for r in runs if r.last is not None]
    if not runs:
        return None
    theta = runs[0].last.crank_angle_deg
    same = [r for r in runs if r.last.crank_angle_deg.shape == theta.shape]
    stack = lambda name: np.stack([getattr(r.last, name) for r in same])  # noqa: E731
    return xr.Dataset(
        {"power": (("run", "crank_angle_deg"), stack("power"), {"units": "W", "long_name": "instantaneous power loss P_L"}),
         "power_viscous": (("run", "crank_angle_deg"), stack("power_viscous"), {"units": "W"}),
         "power_boundary": (("run", "crank_angle_deg"), stack("power_boundary"), {"units": "W"}),
         "lam": (("run", "side", "crank_angle_deg"), stack("lam"), {"units": "1", "long_name": "film ratio h/sigma"}),
         "h": (("run", "side", "crank_angle_deg"), stack("h"), {"units": "m"}),
         "regime": (("run", "side", "crank_angle_deg"), stack("regime"),
                    {"units": "1", "flag_values": "0 1", "flag_meanings": "hydrodynamic mixed"}),
         "f_friction": (("run", "side", "crank_angle_deg"), stack("f_friction"), {"units": "N"}),
         "load": (("run", "side", "crank_angle_deg"), stack("load"), {"units": "N"})},
        coords={"run": [r.label for r in same], "side": list(SIDES),
                "crank_angle_deg": ("crank_angle_deg", theta, {"units": "deg"})})


# --------------------------------------------------------------------------- CLI

def load_run_params(args):
    """The shared options' parameter set, with ``run.stat_cycles`` capped at ``run.cycles``."""
    from pistones.analysis.cli.main import UsageError

    from pistones.analysis.cli.common import params_from_args

    if getattr(args, "cycles", None) is not None and args.cycles < 1:
        raise UsageError(f"--cycles {args.cycles}: must be >= 1")
    params = params_from_args(args)
    if params.run.stat_cycles > params.run.cycles:
        params = params.with_values({"run.stat_cycles": params.run.cycles}, source="capped at run.cycles")
    return params


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "friction", help="friction power loss with and without the NES (Figs 17-19)",
        description=__doc__.splitlines()[0].replace("``", ""))
    from pistones.analysis.cli.common import add_param_args

    add_param_args(p)
    p.add_argument("--plot-designs", metavar="EPS:KT:CT[,...]|none", default=PAPER_FIG18,
                   help="further NES designs to draw the instantaneous loss for, beside the --mass-ratio/--kt/--ct "
                        f"one (default {PAPER_FIG18}, the paper's Fig. 18)")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--results", metavar="DIR", help="design-study results: take Fig. 19's optima from DIR/selection.json")
    p.add_argument("--basis", choices=["last", "mean"], default="last",
                   help="with --results: the optimum selected on the last cycle (the paper's) or on the "
                        "multi-cycle means")
    src.add_argument("--designs", metavar="EPS:KT:CT[,...]|none", default=PAPER_TABLE1,
                     help="optima for Fig. 19 (default: the paper's Table 1); 'none' skips Fig. 19")
    p.add_argument("--out", metavar="DIR", required=True, help="output directory")
    p.set_defaults(func=run)


def run(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from pistones.analysis.plots import friction as fp
    from pistones.analysis.io import save_figure, write_netcdf

    # Everything that can be refused is checked before the first simulation.
    from pistones.analysis.cli.common import pressure_from_args

    params = load_run_params(args)
    pressure = pressure_from_args(args)
    nes_designs = [Design(params.nes.mass_ratio, params.nes.k_t, params.nes.c_t, "nes group")]
    if args.plot_designs.strip().lower() != "none":
        nes_designs += [d for d in parse_designs(args.plot_designs, "--plot-designs")
                        if d.key != nes_designs[0].key]
    if args.results:
        fig19 = read_selection(args.results, args.basis)
    elif args.designs.strip().lower() == "none":
        fig19 = []
    else:
        fig19 = parse_designs(args.designs, "--designs", source="paper Table 1" if args.designs == PAPER_TABLE1 else "cli")
    # Fig. 19 also draws the paper's own Table 1 designs run in this model, beside our optima
    paper19 = parse_designs(PAPER_TABLE1, source="paper Table 1") if args.results else []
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
        "definition": "power_loss_mean: cycle mean of P_L over the last cycle (W); power_loss_last10: "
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
