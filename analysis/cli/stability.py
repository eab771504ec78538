"""``pistones stability``: Floquet multipliers of the linearised pendulum and the critical damping."""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from pistones.analysis.cli.common import add_param_args


def register(sub) -> None:
    """Add the ``stability`` sub-command and its options to ``subparsers`` (sets ``func`` to :func:`run`)."""
    p = sub.add_parser(
        "stability", help="parametric stability of the pendulum NES (Floquet multipliers, critical damping)",
        description="Floquet multipliers over one crank revolution of the linearised pendulum "
                    "m_t L_t^2 gamma'' + c_t gamma' + m_t L_t (g + x_pin'') gamma = 0 (piston held; k_t does not "
                    "enter; docs/stability.md). max|mu| > 1 means a small swing grows: parametrically unstable. "
                    "Writes DIR/stability.csv (epsilon, c_t, rpm, max_multiplier, stable), DIR/critical_damping.csv "
                    "(epsilon, rpm, c_t_critical: the smallest c_t with max|mu| <= 1), DIR/stability.json and "
                    "DIR/stability.png. Ranges START:STOP:STEP are inclusive. With --absorber rotor the "
                    "centroidal rotor I_r gamma'' + c_t gamma' = 0 (constant coefficients): multipliers 1 and "
                    "exp(-c_t T / I_r), never unstable.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_param_args(p, nes=False, run=False)
    from pistones.analysis.cli.common import add_absorber_arg
    add_absorber_arg(p.add_argument_group("absorber"))
    g = p.add_argument_group("grid")
    g.add_argument("--mass-ratios", default="5:20:2.5", metavar="LIST",
                   help="mass ratios epsilon in %% (comma list or START:STOP:STEP)")
    g.add_argument("--ct", dest="ct_range", default="0:0.04:0.005", metavar="START:STOP:STEP",
                   help="c_t range in Nms/rad")
    g.add_argument("--rpm", dest="rpm_list", metavar="LIST",
                   help="engine speeds in rpm (comma list or START:STOP:STEP; default: engine.rpm and 1500:6000:500)")
    o = p.add_argument_group("output")
    o.add_argument("--results", metavar="SWEEPDIR",
                   help="a sweep directory with selection.json ('pistones select'): mark its optima and draw the "
                        "stability boundary on its contour maps (Figs 5-10) into DIR/figures/")
    o.add_argument("--no-plots", action="store_true", help="skip the figures")
    o.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.set_defaults(func=run)


def _command_line(args) -> str:
    """The command that reproduces this run (as given, with defaults spelled out)."""
    import shlex

    parts = ["pistones", "stability", "--mass-ratios", args.mass_ratios, "--ct", args.ct_range]
    if args.rpm_list is not None:
        parts += ["--rpm", args.rpm_list]
    if args.params:
        parts += ["--params", args.params]
    for item in args.set or []:
        parts += ["--set", item]
    if args.results:
        parts += ["--results", args.results]
    parts += ["--out", args.out]
    return " ".join(shlex.quote(str(x)) for x in parts)


def _read_selection(results: str) -> dict:
    from pistones.analysis.errors import UsageError

    path = Path(results) / "selection.json"
    if not path.is_file():
        raise UsageError(f"--results {results!r}: no selection.json there (run 'pistones select --results {results}')")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(doc["mass_ratios"], list):
            raise TypeError("mass_ratios is not a list")
    except (ValueError, KeyError, TypeError) as exc:
        raise UsageError(f"--results {results!r}: unreadable selection.json ({exc})") from None
    return doc


def our_optima(selection: dict, rpm: float) -> list[dict]:
    """The optima of a selection.json as design records (label, epsilon, k_t, c_t, rpm, basis)."""
    rpm = float(selection.get("rpm") or rpm)
    out = []
    for rec in selection["mass_ratios"]:
        for key, basis in (("optimum", "last"), ("optimum_multicycle", "mean")):
            o = rec.get(key) or {}
            if o.get("na", True) or o.get("c_t") is None:
                continue
            out.append({"label": f"ours ({basis})", "basis": basis, "epsilon": float(rec["epsilon"]),
                        "k_t": float(o["k_t"]), "c_t": float(o["c_t"]), "rpm": rpm})
    return out


def run(args) -> int:
    """Run ``pistones stability``: Floquet multipliers of the linearised pendulum over an epsilon x c_t x rpm grid and the critical damping (docs/model.md s.12, docs/stability.md).

    Returns the exit status: 0. Bad input raises ParameterError or UsageError (exit 2).
    """
    from pistones.analysis.errors import UsageError
    from pistones.analysis.io import save_figure, write_json, write_text
    from pistones.analysis.stability.study import (CRITICAL_COLUMNS, STABILITY_COLUMNS, default_rpms,
                                                   stability_study, summary, table_csv)
    from pistones.analysis.study.paper import OPTIMA as PAPER_OPTIMA
    from pistones.analysis.study.grid import parse_list, parse_range

    from pistones.analysis.cli.common import params_from_args

    params = params_from_args(args, statistics=False)
    eps = parse_list(args.mass_ratios, "mass-ratios")
    cts = parse_range(args.ct_range, "ct")
    rpms = parse_list(args.rpm_list, "rpm") if args.rpm_list is not None else default_rpms(params)
    for name, vals, zero_ok in (("mass-ratios", eps, False), ("ct", cts, True), ("rpm", rpms, False)):
        bad = [v for v in vals if not math.isfinite(v) or v < 0 or (v == 0 and not zero_ok)]
        if bad:
            raise UsageError(f"--{name} {bad[0]!r}: must be {'>= 0' if zero_ok else '> 0'}")
    selection = _read_selection(args.results) if args.results else None
    if selection and selection.get("rpm"):
        rpms = tuple(sorted({*rpms, float(selection["rpm"])}))     # the boundary at the sweep's speed

    n_cases = len(eps) * len(cts) * len(rpms)
    study = stability_study(eps, cts, rpms, params, progress=not args.quiet and n_cases > 50)
    rpm0 = float(params.engine.rpm)
    paper = [{"label": "paper Table 1", "epsilon": e, "k_t": k, "c_t": c, "rpm": rpm0} for e, k, c in PAPER_OPTIMA]
    ours = our_optima(selection, rpm0) if selection else []
    doc = summary(study, optima=paper + ours)
    doc["command"] = _command_line(args)
    if args.results:
        doc["results"] = str(Path(args.results).resolve())

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "stability.csv", table_csv(study.stability, STABILITY_COLUMNS))
    write_text(out / "critical_damping.csv", table_csv(study.critical, CRITICAL_COLUMNS))
    write_json(out / "stability.json", doc)
    written = ["stability.csv", "critical_damping.csv", "stability.json"]
    if not args.no_plots:
        import matplotlib

        matplotlib.use("Agg")
        from pistones.analysis.plots.stability import stability_figure

        from pistones.analysis.plots.stability import compact_speeds

        all_rpms = sorted({float(r) for r in study.stability["rpm"]})
        keep = float(selection["rpm"]) if selection and selection.get("rpm") else float(params.engine.rpm)
        # stability.png is read at half width in the report: at most four speeds, larger type;
        # every speed goes to stability_all_speeds.png when there are more
        # the rotor absorber's figure says so (the default title is the pendulum's)
        title = ("Rotor absorber: max|mu| = 1 everywhere\n"
                 r"multipliers 1 and $e^{-c_t T/I_r}$") if params.nes.absorber == "rotor" else None
        save_figure(out / "stability.png", stability_figure(study.stability, study.critical, paper=PAPER_OPTIMA,
                                                            ours=ours, rpms=compact_speeds(all_rpms, keep),
                                                            compact=True, title=title))
        written.append("stability.png")
        if len(all_rpms) > 4:
            save_figure(out / "stability_all_speeds.png", stability_figure(study.stability, study.critical,
                                                                           paper=PAPER_OPTIMA, ours=ours, title=title))
            written.append("stability_all_speeds.png")
        if args.results:
            written += _boundary_figures(args.results, study.critical, out, selection)

    d = doc["design"]
    cd = doc["critical_damping"]
    crit = "not stabilisable up to the scan limit" if d["c_t_critical"] is None else f"c_t,crit = {d['c_t_critical']:.5g}"
    print(f"design {d['epsilon']:g} %, c_t {d['c_t']:g} Nms/rad at {d['rpm']:g} rpm: max|mu| = "
          f"{d['max_multiplier']:.4f} ({'stable' if d['stable'] else 'UNSTABLE'}; {crit})")
    if cd["slope"] is None:
        print(f"critical damping at {cd['rpm']:g} rpm: c_t,crit = 0 at every mass ratio (stable undamped) "
              "or not stabilisable: see critical_damping.csv")
    else:
        print(f"critical damping at {cd['rpm']:g} rpm: c_t,crit = {cd['slope']:.5f} x epsilon (Nms/rad, epsilon in %; "
              f"largest deviation from proportional {cd['max_relative_residual']:.1e})")
    print(f"{doc['n_unstable']} of {doc['n_cases']} grid cases unstable; largest |det M| error "
          f"{doc['checks']['det_error_max']:.1e} (Liouville)")
    for o in doc["optima"]:
        ratio = o["damping_ratio_to_critical"]
        print(f"  {o['label']:<16} {o['epsilon']:>5g} %  k_t {o['k_t']:>5g}  c_t {o['c_t']:<6g} at {o['rpm']:g} rpm: "
              f"max|mu| {o['max_multiplier']:.3f}" + (f", {ratio:.2f} x critical" if ratio is not None else ""))
    print(f"wrote {out}/" + ", ".join(written))
    return 0


def _boundary_figures(results: str, critical, out: Path, selection: dict) -> list[str]:
    """The sweep's contour maps (Figs 5-10) redrawn with the stability boundary at the sweep's speed.

    The selection is redone from DIR/sweep.nc with the settings recorded in selection.json,
    so the maps are the ones ``pistones select`` drew, plus the boundary.
    """
    from pistones.analysis.io import save_figure
    from pistones.analysis.study.selection import study_report
    from pistones.analysis.plots.stability import draw_stability_boundary
    from pistones.analysis.plots.study import CONTOUR_FIGURES, plot_improvement_contours
    from pistones.analysis.study.sweep import load_dataset

    sweep_dir = Path(results)
    if not (sweep_dir / "sweep.nc").is_file() and selection.get("results"):
        sweep_dir = Path(selection["results"]).parent        # select --out elsewhere: its sweep
    if not (sweep_dir / "sweep.nc").is_file():
        print(f"note: no sweep.nc in {results} or beside selection.json's 'results': contour maps skipped")
        return []
    ds = load_dataset(sweep_dir)
    rpm = float(selection.get("rpm") or ds.attrs.get("rpm"))
    report = study_report(ds, threshold=selection.get("threshold", 0.5), confidence=selection.get("confidence", 0.95),
                          eval_cycles=selection.get("eval_cycles"), tie_tol=selection.get("tie_tol", 1e-9))
    eps_have = {float(e) for e in report.improvements["epsilon"].values}
    optima = report.last.by_epsilon()

    def boundary(ax, epsilon):
        draw_stability_boundary(ax, critical, rpm, epsilon=epsilon, c_t_axis="x", color="darkred",
                                label="pendulum unstable at smaller c_t")

    written = []
    for name, crits, eps in CONTOUR_FIGURES:
        if eps not in eps_have:
            continue
        o = optima[eps]
        fig = plot_improvement_contours(report.improvements, eps, crits, basis="last",
                                        optimum=None if o.na else (o.k_t, o.c_t), boundary=boundary)
        save_figure(out / "figures" / f"{name}_stability.png", fig)
        written.append(f"figures/{name}_stability.png")
    return written
