"""Rigid connecting rod vs the massless rod (issue 3 item 5): side force and per-cycle metrics.

Runs the Exudyn backend at the default parameters (or ``--set`` overrides) for the 2-DOF
model and the 3-DOF NES model with three linkages of the shipped model scripts:

- ``reduced``: docs/model.md s.3's massless rod (undisplaced-pin geometry), the default;
- ``distance``: a massless rod with exact geometry (a distance constraint to the displaced pin);
- ``rigid_rod``: the rod with ``engine.rod_mass``, ``rod_inertia``, ``rod_cg``.

``distance`` separates the geometry effect from the mass effect. Writes to ``--out``:
``rigid_rod_study.json`` (per-cycle mean and standard deviation over cycles 2..N),
``rigid_rod_study.md`` (the table) and ``rigid_rod_side_force.png`` (side force over one
cycle, every linkage, with the rod-inertia prediction of
:func:`pistones.analysis.validation.backends.rod_inertia_side_force`).

    python scripts/rigid_rod_study.py --cycles 7 --out results/rigid_rod
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

LINKAGES = ("reduced", "distance", "rigid_rod")
SIDE_METRICS = ("F_side_max", "F_side_min", "F_side_rms")


def side_force_metrics(history) -> dict:
    """Per-cycle max, min and rms of the side force (N), ``{name: ndarray over cycles}``."""
    cyc = history["cycle"].values
    f = history["F_side"].values
    ids = np.unique(cyc)
    return {"cycle": ids,
            "F_side_max": np.array([f[cyc == c].max() for c in ids]),
            "F_side_min": np.array([f[cyc == c].min() for c in ids]),
            "F_side_rms": np.array([np.sqrt(np.mean(f[cyc == c] ** 2)) for c in ids])}


def run_case(params, nes: bool, linkage: str, cycles: int) -> dict:
    from pistones.analysis.backends.exudyn import run_exudyn

    t0 = time.perf_counter()
    res = run_exudyn(params, nes=nes, cycles=cycles, store="all", build_kwargs={"linkage": linkage})
    wall = time.perf_counter() - t0
    if not res.success:
        raise RuntimeError(f"{linkage} nes={nes}: {res.message}")
    per_cycle = {k: res.cycle_metrics[k].values for k in res.cycle_metrics.data_vars}
    side = side_force_metrics(res.history)
    per_cycle.update({k: side[k] for k in SIDE_METRICS})
    cycles_ = np.asarray(res.cycle_metrics["cycle"].values)
    stats = {}
    for key, v in per_cycle.items():
        v = np.asarray(v, dtype=float)
        v = v[(cycles_ if len(v) == len(cycles_) else side["cycle"]) >= 2]   # cycle 1 is the start transient
        v = v[np.isfinite(v)]
        if v.size >= 2:
            stats[key] = {"mean": float(v.mean()), "std": float(v.std(ddof=1)), "n": int(v.size)}
    h = res.history
    c2 = h.isel(crank_angle_deg=h["cycle"].values == 2)
    return {"stats": stats, "wall_s": wall, "solve_s": res.solve_s,
            "trace": {"cycle_angle_deg": c2["cycle_angle_deg"].values, "F_side": c2["F_side"].values}}


def table(results: dict, cycles: int) -> str:
    keys = [k for k in results[(False, "reduced")]["stats"]]
    lines = [f"Exudyn backend, default parameters, mean +- std over cycles 2..{cycles}", ""]
    for nes in (False, True):
        head = "| metric | " + " | ".join(LINKAGES) + " | rigid - reduced (in std) |"
        lines += [f"**{'3-DOF NES' if nes else '2-DOF'}**", "", head, "|---" * (len(LINKAGES) + 2) + "|"]
        for key in keys:
            cells = []
            for lk in LINKAGES:
                s = results[(nes, lk)]["stats"].get(key)
                cells.append("-" if s is None else f"{s['mean']:.4g} +- {s['std']:.2g}")
            a, b = results[(nes, "reduced")]["stats"].get(key), results[(nes, "rigid_rod")]["stats"].get(key)
            if a and b:
                pooled = np.sqrt(0.5 * (a["std"] ** 2 + b["std"] ** 2))
                rel = (b["mean"] - a["mean"]) / pooled if pooled > 0 else float("inf")
                cells.append(f"{b['mean'] - a['mean']:+.3g} ({rel:+.1f})")
            else:
                cells.append("-")
            lines.append(f"| {key} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def plot(results: dict, params, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pistones.analysis.validation import rod_inertia_side_force

    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    for col, nes in enumerate((False, True)):
        ax, ax_d = axes[0, col], axes[1, col]
        ref = results[(nes, "reduced")]["trace"]
        for lk in LINKAGES:
            tr = results[(nes, lk)]["trace"]
            ax.plot(tr["cycle_angle_deg"], tr["F_side"], lw=0.8, label=lk)
            if lk != "reduced":
                n = min(len(tr["F_side"]), len(ref["F_side"]))
                ax_d.plot(tr["cycle_angle_deg"][:n], tr["F_side"][:n] - ref["F_side"][:n], lw=0.6, label=f"{lk} - reduced")
        th = np.deg2rad(ref["cycle_angle_deg"])
        ax_d.plot(ref["cycle_angle_deg"], rod_inertia_side_force(th, params), "k--", lw=0.8,
                  label="rod inertia, pin on axis (prediction)")
        ax.set_title(f"{'3-DOF NES' if nes else '2-DOF'}: side force, cycle 2")
        ax.set_ylabel("F_side (N)")
        ax_d.set_ylabel("difference (N)")
        ax_d.set_xlabel("crank angle in cycle (deg)")
        ax.legend(fontsize=8)
        ax_d.legend(fontsize=7)
    fig.tight_layout()
    tmp = path.with_name(path.name + ".tmp.png")
    fig.savefig(tmp, dpi=130)
    plt.close(fig)
    os.replace(tmp, path)


def _write(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def main(argv=None) -> int:
    from pistones.models import load_params

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=7, help="cycles per run (statistics over 2..N)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="parameter override")
    ap.add_argument("--out", type=Path, default=Path("results/rigid_rod"))
    a = ap.parse_args(argv)
    params = load_params(overrides=a.set)
    a.out.mkdir(parents=True, exist_ok=True)
    results = {}
    for nes in (False, True):
        for lk in LINKAGES:
            results[(nes, lk)] = run_case(params, nes, lk, a.cycles)
            print(f"nes={nes} {lk}: {results[(nes, lk)]['wall_s']:.1f} s", flush=True)
    md = table(results, a.cycles)
    print(md)
    doc = {"cycles": a.cycles, "rod": {"mass": params.engine.rod_mass, "inertia": params.engine.rod_inertia,
                                       "cg": params.engine.rod_cg},
           "cases": [{"nes": nes, "linkage": lk, "stats": r["stats"], "wall_s": r["wall_s"], "solve_s": r["solve_s"]}
                     for (nes, lk), r in results.items()]}
    _write(a.out / "rigid_rod_study.json", json.dumps(doc, indent=1))
    _write(a.out / "rigid_rod_study.md", md + "\n")
    plot(results, params, a.out / "rigid_rod_side_force.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
