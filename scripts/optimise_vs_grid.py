"""Does the search pay? NSGA-II against the paper's grid at an equal number of simulations.

For each mass ratio given, in one output directory (one run cache, one code version):

1. the paper's k_t x c_t grid (21 x 9 = 189 designs) with ``pistones sweep``'s runner, and
   the selection procedure on it (grid optimum on the last cycle and on the multi-cycle mean);
2. ``pistones optimise``'s NSGA-II with the mass ratio fixed and a budget of as many
   simulations as the grid has designs;
3. the comparison: does a searched design dominate (all four objectives: mean severity,
   NoI and ET improvement over the last cycles, power-loss increase) each grid optimum and
   the paper's design; the coverage of the two fronts (share of one front's designs that a
   design of the other dominates) and their hypervolumes (common reference point).

Usage::

    python scripts/optimise_vs_grid.py --out DIR [--mass-ratios 12.5,7.5] [--cycles 60] [--seed 1]
                                       [--pop-size 21] [--workers 2]

Writes per mass ratio ``DIR/eps<E>/`` (sweep.nc, selection.json, pareto.csv, report.md,
figures/) and ``DIR/comparison.json`` / ``comparison.md`` (also printed), and the tables into
the ``optimise_vs_grid`` block of docs/optimise.md (scripts/docblock.py) unless ``--no-write``.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from pistones.analysis import save_figure, write_json, write_text
from pistones.analysis.study import (OBJECTIVES, DesignEvaluator, Grid, SweepSpec, design_space, dominates,
                                     evaluations_csv, paper_grid, pareto_csv, pareto_mask, reference_designs,
                                     report_markdown, run_optimise, run_sweep, study_report)
from pistones.models import default_params


def _hv(F: np.ndarray, ref: np.ndarray) -> float:
    from pymoo.indicators.hv import HV

    F = F[(F < ref).all(axis=1)]
    return float(HV(ref_point=ref)(F)) if len(F) else 0.0


def compare(eps: float, out: Path, params, *, seed: int, pop_size: int, workers: int) -> dict:
    g = paper_grid()
    grid = Grid((eps,), g.k_t, g.c_t)
    sw = run_sweep(SweepSpec(params, grid, keep_history=()), out, workers=workers, progress=False)
    rep = study_report(sw.dataset)
    write_json(out / "selection.json", rep.details)
    refs = [r for r in reference_designs(params, rep.details, bases=("last", "mean"))
            if r[2]["nes.mass_ratio"] == eps]
    space = design_space(params, mass_ratio=(eps, eps))
    budget = grid.size

    def progress(gen):
        print(f"  eps {eps:g}: generation {gen.index}, {gen.evaluations}/{budget} evaluations "
              f"({gen.computed} computed), front {gen.front_size}", file=sys.stderr, flush=True)

    res = run_optimise(params, space, out, budget=budget, pop_size=pop_size, seed=seed, workers=workers,
                       references=refs, on_generation=progress)
    # the grid's designs through the same objective function (cache hits of the sweep)
    ev = DesignEvaluator(params, out, workers=workers)
    grid_evals, info = ev.evaluate([{"nes.mass_ratio": eps, "nes.k_t": k, "nes.c_t": c} for _, k, c in grid.designs()])
    Fg = np.array([e.vector for e in grid_evals])
    Fs = np.array([e.vector for e in res.evaluations])
    # one row per distinct design (the search may propose a design twice)
    fg = np.unique(Fg[pareto_mask(Fg)], axis=0)
    fs = np.unique(Fs[pareto_mask(Fs)], axis=0)
    cov_s_over_g = float(np.mean([any(dominates(a, b) for a in fs) for b in fg]))
    cov_g_over_s = float(np.mean([any(dominates(a, b) for a in fg) for b in fs]))
    both = np.vstack([fg, fs])
    ref_pt = both.max(axis=0) + 1e-6 * np.maximum(1.0, np.abs(both.max(axis=0)))
    write_text(out / "pareto.csv", pareto_csv(res))
    write_text(out / "evaluations.csv", evaluations_csv(res))
    write_text(out / "report.md", report_markdown(res))
    import matplotlib

    matplotlib.use("Agg")
    from pistones.analysis.plots import optimise_figures

    for name, fig in optimise_figures(res).items():
        save_figure(out / "figures" / f"{name}.png", fig)
    rows = []
    for r in res.references:
        e = r.evaluation
        best = None
        if r.dominated_by:
            # the dominating design with the largest summed margin over the reference
            margins = [float(np.sum(e.vector - res.evaluations[i].vector)) for i in r.dominated_by]
            best = res.evaluations[r.dominated_by[int(np.argmax(margins))]]
        rows.append({"label": r.label, "design": e.values, "objectives": {o: e.objectives[o][0] for o in OBJECTIVES},
                     "n_dominating": len(r.dominated_by),
                     "best_dominating": None if best is None else
                     {"design": best.values, "objectives": {o: best.objectives[o][0] for o in OBJECTIVES}}})
    region = {}
    for name, F in (("grid", Fg), ("search", Fs)):
        # a designer's region: every impact objective improved (F = minus the improvement)
        ok = np.isfinite(F).all(axis=1) & (F[:, :3] <= 0).all(axis=1)
        region[name] = {"n_all_improved": int(ok.sum()),
                        "min_power_loss_increase": float(F[ok, 3].min()) if ok.any() else None,
                        "best_severity_within": {str(c): (float(-F[ok & (F[:, 3] <= c), 0].min())
                                                          if (ok & (F[:, 3] <= c)).any() else None)
                                                 for c in (10, 20, 30)}}
    return {"epsilon": eps, "all_impact_improved": region, "simulations": {"grid": grid.size, "search": res.n_simulations,
                                            "search_evaluations": len(res.evaluations)},
            "code_version": res.settings["code_version"], "grid_rerun_computed": info["computed"],
            "front_size": {"grid": int(len(fg)), "search": int(len(fs))},
            "coverage": {"search_dominates_grid_front": cov_s_over_g, "grid_dominates_search_front": cov_g_over_s},
            "hypervolume": {"grid": _hv(fg, ref_pt), "search": _hv(fs, ref_pt), "reference_point": ref_pt.tolist()},
            "references": rows}


def _markdown(results: list[dict], cycles: int, stat: int, seed: int) -> str:
    lines = ["# NSGA-II against the grid at an equal number of simulations", "",
             f"{cycles} cycles per run, objectives over the last {stat} cycles; seed {seed}.", "",
             "| eps (%) | sims grid / search | front size grid / search | search front dominates grid front | "
             "grid front dominates search front | hypervolume grid / search |", "|---|---|---|---|---|---|"]
    for r in results:
        s, f, c, h = r["simulations"], r["front_size"], r["coverage"], r["hypervolume"]
        lines.append(f"| {r['epsilon']:g} | {s['grid']} / {s['search']} | {f['grid']} / {f['search']} | "
                     f"{100 * c['search_dominates_grid_front']:.0f} % | {100 * c['grid_dominates_search_front']:.0f} % | "
                     f"{h['grid']:.4g} / {h['search']:.4g} |")
    lines += ["", "Designs improving all three impact objectives (severity, NoI, ET >= 0):", "",
              "| eps (%) | set | designs | least power-loss increase (%) | best severity with increase <= 10 / 20 / 30 % |",
              "|---|---|---|---|---|"]
    for r in results:
        for name in ("grid", "search"):
            g = r["all_impact_improved"][name]
            best = " / ".join("-" if v is None else f"{v:.1f}" for v in g["best_severity_within"].values())
            mp = "-" if g["min_power_loss_increase"] is None else f"{g['min_power_loss_increase']:.1f}"
            lines.append(f"| {r['epsilon']:g} | {name} | {g['n_all_improved']} | {mp} | {best} |")
    lines += ["", "| reference | k_t / c_t | severity / NoI / ET / power-loss increase (%) | search designs dominating it "
              "| e.g. (k_t / c_t: severity / NoI / ET / power loss) |", "|---|---|---|---|---|"]
    for r in results:
        for ref in r["references"]:
            o = ref["objectives"]
            b = ref["best_dominating"]
            ex = "-" if b is None else (f"{b['design']['k_t']:g} / {b['design']['c_t']:g}: " +
                                        " / ".join(f"{b['objectives'][k]:.1f}" for k in OBJECTIVES))
            lines.append(f"| {ref['label']} | {ref['design']['k_t']:g} / {ref['design']['c_t']:g} | " +
                         " / ".join(f"{o[k]:.1f}" for k in OBJECTIVES) + f" | {ref['n_dominating']} | {ex} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--mass-ratios", default="12.5")
    ap.add_argument("--cycles", type=int, default=None)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--pop-size", type=int, default=21)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-write", action="store_true", help="do not update docs/optimise.md")
    args = ap.parse_args(argv)
    params = default_params()
    if args.cycles:
        params = params.with_values({"run.cycles": args.cycles})
    results = []
    for eps in (float(x) for x in args.mass_ratios.split(",")):
        results.append(compare(eps, args.out / f"eps{eps:g}", params, seed=args.seed, pop_size=args.pop_size,
                               workers=args.workers))
        write_json(args.out / "comparison.json", results)
        text = _markdown(results, params.run.cycles, params.run.stat_cycles, args.seed)
        write_text(args.out / "comparison.md", text)
    print(text, end="")
    if not args.no_write:
        from docblock import write_block

        command = " ".join(["python scripts/optimise_vs_grid.py", *(argv if argv is not None else sys.argv[1:])])
        write_block("docs/optimise.md", "optimise_vs_grid", "optimise_vs_grid.py", command, text.splitlines()[2:])
    return 0


if __name__ == "__main__":
    sys.exit(main())
