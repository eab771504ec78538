"""Rewrite docs/results.md from a `pistones reproduce --out DIR` run: the study's numbers in one generated file.

    python scripts/write_results.py DIR [--out docs/results.md] [--readme README.md] [--min-effect 5]
                                        [--wet-grid WET_FULL [--wet-grid-commit SHA]]

It also writes the README's findings block (between ``<!-- findings:begin -->`` and
``<!-- findings:end -->``): what the study found and what a designer should do, the same
generated sentence as the report's bottom line (analysis/report/verdicts.py). A quick run
never writes the README (its verdicts are not conclusive).

Every number in docs/results.md comes from the files of DIR (selection tables with the cost and
hold-out columns, friction, engine speeds, validation); the page names the command, the commit
and whether the run was the quick one. Documentation quotes study results from this file only,
so a rerun followed by this script keeps them true.

``--wet-grid WET_FULL`` adds the full wet grid (every mass ratio, run on a Dask cluster,
docs/design_study.md s.2.1) from its sweep folder: the record of scripts/wet_grid_record.py
(``wet_grid.json``) and, if present, ``compare.json`` (``scripts/compare_sweeps.py WET_FULL
DIR/wet_sweep/sweep --json WET_FULL/compare.json``, the common mass ratio against the local run).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None


def _commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "models", "analysis", "nnm"], cwd=ROOT,
                               capture_output=True, text=True).stdout.strip()
        return out.stdout.strip() + (" (with uncommitted changes)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _demote(md: str, by: int = 1) -> str:
    return "\n".join(("#" * by + line) if line.startswith("#") else line for line in md.splitlines())


def _report_section(report: Path, anchor: str) -> str:
    """The body of one section of a reproduce ``report.md`` (between its anchor's heading and the next)."""
    if not report.exists():
        return ""
    lines = report.read_text(encoding="utf-8").splitlines()
    try:
        i = lines.index(f'<a id="{anchor}"></a>')
    except ValueError:
        return ""
    body = []
    for ln in lines[i + 1:]:
        if ln.startswith("<a id="):
            break
        if not ln.startswith("## "):
            body.append(ln)
    return "\n".join(body).strip()


def _code_version(run_dir: Path) -> str:
    try:
        import xarray as xr

        with xr.open_dataset(run_dir / "sweep" / "sweep.nc", engine="h5netcdf") as ds:
            return str(ds.attrs.get("code_version", "unknown"))
    except Exception:
        return "unknown"


README_BEGIN, README_END = "<!-- findings:begin -->", "<!-- findings:end -->"


def findings_text(run_dir: Path, *, quick: bool, min_effect: float = 5.0) -> str:
    """The bottom line of the run (analysis/report/verdicts.py), without the report's quick-mode link."""
    try:
        from pistones.analysis.report.verdicts import bottom_line
    except ImportError:            # the package is not installed: the rest of the page still builds
        return ""
    return bottom_line(run_dir, quick=quick, min_effect=min_effect, results_link=None)


def readme_with_findings(readme: str, text: str, source: str) -> str:
    """``readme`` with its findings block replaced by ``text`` (the markers must both be there)."""
    i, j = readme.find(README_BEGIN), readme.find(README_END)
    if i < 0 or j < i:
        raise ValueError(f"README has no {README_BEGIN} ... {README_END} block")
    block = f"{README_BEGIN}\n{text.strip()} ({source})\n{README_END}"
    return readme[:i] + block + readme[j + len(README_END):]


def _orbits_lines(run_dir: Path) -> list[str]:
    """The orbits stage: the design's periodic orbit, its stability, the continued branch's
    bifurcations and the basins (docs/orbits.md)."""
    orb = _json(run_dir / "orbits" / "orbit.json")
    if not orb:
        return []
    import csv

    mods = [float(m["modulus"]) for m in orb.get("multipliers") or [] if isinstance(m, dict) and "modulus" in m]
    import re

    # the output folder as DIR, also when the run folder was moved or copied since (its recorded path differs)
    cmd = re.sub(r"--out \S*?/?orbits(?=\s|$)", "--out DIR/orbits",
                 str(orb.get("command", "")).replace(str(run_dir), "DIR"))
    out = ["## Periodic orbits of the forced system", "",
           f"`{cmd}` (docs/orbits.md), contact model {orb.get('contact_model')}: the orbit at "
           f"{orb.get('parameter')} = {orb.get('value')} converged {orb.get('converged')} with relative residual "
           f"{orb.get('residual', float('nan')):.1e}; {'stable' if orb.get('stable') else 'unstable'}"
           + (f", largest multiplier modulus {max(mods):.4f}" if mods else "") + ".", ""]
    bas = _json(run_dir / "orbits" / "basins.json")
    if bas:
        out += [f"Basins: {100 * bas.get('non_swinging_fraction', float('nan')):.0f} % of {bas.get('n_starts')} starts "
                f"settle on the non-swinging orbit (swing below {bas.get('swing_threshold_rad')} rad)"
                + ("; flagged as a small basin" if bas.get("non_swinging_basin_small") else "") + ".", ""]
    path = run_dir / "orbits" / "bifurcations.csv"
    if path.exists():
        with path.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
        out += ["| bifurcation | parameter | multiplier | modulus | branch |", "|---|---|---|---|---|"]
        out += [f"| {r.get('type')} | {r.get('parameter')} | {r.get('multiplier')} | {r.get('modulus')} | "
                f"{r.get('branch')} |" for r in rows] or ["| none found on the range | | | | |"]
        out.append("")
    return out


def stage_sources(run_dir: Path, commit: str | None = None) -> dict[str, str]:
    """Per stage, where it ran ("commit C, code version V"), from DIR/reproduce.json's stage records; empty when
    every stage ran at one commit and code version (the page's first lines say which then). A record written
    before stages recorded their commit takes ``commit`` (``--commit``: the commit the run was made at)."""
    rec = (_json(run_dir / "reproduce.json") or {}).get("stages") or {}
    src = {st: (r.get("commit") or commit, r.get("code_version")) for st, r in rec.items() if isinstance(r, dict)}
    if len(set(src.values())) <= 1:
        return {}
    return {st: f"commit {c or 'not recorded'}, code version {v or 'not recorded'}" for st, (c, v) in src.items()}


def ran_at(sources: dict[str, str], *stages: str) -> list[str]:
    """The line a section gets when the stages of the run differ: the commit and code version its stage(s) ran at."""
    have = [f"`{st}` at {sources[st]}" for st in stages if st in sources]
    return [f"(The stages of this run differ in commit or code version, DIR/reproduce.json; this section's: "
            f"{'; '.join(have)}.)", ""] if have else []


def _wet_grid_lines(run_dir: Path, sources: dict[str, str]) -> list[str]:
    """The wet grid at one mass ratio (the ``wet_sweep`` stage, docs/design_study.md "The wet grid")."""
    doc = _json(run_dir / "wet_sweep" / "wet_grid.json")
    if not doc:
        return []
    try:
        from pistones.analysis.study.wet_grid import wet_grid_markdown
    except ImportError:            # the package is not installed: the rest of the page still builds
        return []
    rec = ((_json(run_dir / "reproduce.json") or {}).get("stages") or {}).get("wet_sweep") or {}
    cmd = str(rec.get("command", "")).replace(str(run_dir), "DIR")
    return ["## Wet grid at one mass ratio (lubricated skirt)", "",
            *ran_at(sources, "wet_sweep"),
            (f"`{cmd}` (the `wet_sweep` stage, docs/design_study.md \"The wet grid\"); every run's periodicity is in "
             "DIR/wet_sweep/wet_grid_runs.csv." if cmd else "The `wet_sweep` stage (docs/design_study.md)."), "",
            *wet_grid_markdown(doc), ""]


def full_wet_grid_lines(grid_dir: Path, commit: str | None = None) -> list[str]:
    """The full wet grid (every mass ratio, run on a Dask cluster; docs/design_study.md s.2.1).

    ``grid_dir`` is its ``pistones sweep --out`` folder, with ``wet_grid.json`` from
    scripts/wet_grid_record.py and, if written, ``compare.json`` from ``scripts/compare_sweeps.py
    GRID_DIR LOCAL_SWEEP --json GRID_DIR/compare.json``.
    """
    doc = _json(grid_dir / "wet_grid.json")
    if not doc:
        raise ValueError(f"{grid_dir}: no wet_grid.json (run scripts/wet_grid_record.py {grid_dir} first)")
    from pistones.analysis.study.wet_grid import wet_grid_markdown

    sw = _json(grid_dir / "sweep.json") or {}
    where = (f"on the Dask cluster at `{sw['scheduler']}`" if sw.get("scheduler")
             else f"on {sw.get('workers')} local worker{'' if sw.get('workers') == 1 else 's'}")
    lines = ["## The full wet grid (every mass ratio, lubricated skirt)", "",
             f"`pistones sweep --set contact.model=reynolds --set solver.sweep_rtol={sw.get('rtol', doc['rtol']):g} "
             f"--set solver.sweep_atol={sw.get('atol', doc['atol']):g} --cycles {doc['cycles']} --eval-cycles "
             f"{doc['eval_cycles']} --scheduler tcp://HEAD:8786 --out wet_full`, then `pistones select --results "
             f"wet_full --holdout 6` and `python scripts/wet_grid_record.py wet_full` (docs/design_study.md s.2.1)"
             + (f", at commit {commit}" if commit else "") + f". {sw.get('n_tasks')} runs {where} "
             f"({sw.get('n_computed')} computed in this session, {sw.get('n_cached')} from the run cache of an "
             f"interrupted session, {sw.get('n_failed')} failed); grid {sw.get('grid', doc['grid'])}.", ""]
    cmp_ = _json(grid_dir / "compare.json")
    if cmp_:
        g = cmp_.get("grid") or {}
        lines += [f"Against the local run of the same settings (`scripts/compare_sweeps.py`): on the "
                  f"{cmp_['grid_points']} designs both ran (epsilon {', '.join(f'{e:g}' for e in g.get('epsilon', []))} %), "
                  f"{cmp_['values']} values of {cmp_['variables']} variables compared, {cmp_['differing_values']} differ: "
                  + ("**identical**, bit for bit." if cmp_.get("identical") else
                     f"**not identical** (largest relative difference {cmp_.get('max_rel_difference', 0):.3g})."), ""]
    return lines + wet_grid_markdown(doc) + [""]


def build(run_dir: Path, commit: str | None = None, min_effect: float = 5.0, wet_grid: Path | None = None,
          wet_grid_commit: str | None = None) -> str:
    sweep = _json(run_dir / "sweep" / "sweep.json") or {}
    quick = (sweep.get("n_tasks") or 0) < 1000
    lines = ["# Study results (generated)", "",
             f"Written by `python scripts/write_results.py {run_dir.name}` from the outputs of "
             f"`pistones reproduce {'--quick ' if quick else ''}--out {run_dir.name}` "
             f"(run at commit {commit or _commit()}, code version {_code_version(run_dir)}). "
             "Do not edit by hand: rerun both commands.", ""]
    rec = (_json(run_dir / "reproduce.json") or {}).get("stages") or {}
    sources = stage_sources(run_dir, commit)
    versions = {}
    for stage, r in rec.items():
        versions.setdefault(r.get("code_version") or "?", []).append(stage)
    if len(versions) > 1:
        lines += ["The stages ran at more than one code version (a rerun with `--only`; DIR/reproduce.json): "
                  + "; ".join(f"{v}: {', '.join(st)}" for v, st in versions.items()) + ".", ""]
    if quick:
        lines += ["**This is the quick reproduction** (a coarse grid and fewer cycles): its numbers show what the "
                  "pipeline produces, not the full study's answers. Run `pistones reproduce --out DIR` (the paper's "
                  "1,323 designs) and this script for those.", ""]
    finding = findings_text(run_dir, quick=False, min_effect=min_effect)   # the page says above if quick
    if finding:
        lines += ["## What the study found", "", finding, ""]
    verdicts = _report_section(run_dir / "report.md", "verdicts")
    if verdicts:
        lines += ["## Verdicts (the report's table)", "", verdicts, ""]
    if sweep:
        lines += ["## Sweep", "", *ran_at(sources, "sweep"),
                  f"{sweep.get('n_tasks')} runs ({sweep.get('n_computed')} computed, {sweep.get('n_cached')} cached, "
                  f"{sweep.get('n_failed')} failed); tolerance rtol {sweep.get('rtol')} / "
                  f"atol {sweep.get('atol')} m ({sweep.get('tolerance', '')}).", ""]
    tables = run_dir / "selection" / "tables.md"
    if tables.exists():
        lines += ["## Selection: Tables 1-3 (cost, stability and the hold-out check included)", "",
                  *ran_at(sources, "selection"),
                  _demote(tables.read_text(encoding="utf-8")), ""]
    st = _json(run_dir / "stability" / "stability.json")
    if st:
        cd = st.get("critical_damping") or {}
        lines += ["## Parametric stability of the pendulum", "", *ran_at(sources, "stability")]
        if cd.get("slope") is not None:
            lines += [f"Critical damping at {cd.get('rpm', 0):g} rpm: c_t,crit = {cd['slope']:.5f} x epsilon "
                      f"(Nms/rad, epsilon in %; largest relative residual of the fit {cd.get('max_relative_residual', 0):.2g}); "
                      f"{st.get('n_unstable')} of {st.get('n_cases')} grid cases unstable.", ""]
        lines += ["| design | epsilon (%) | k_t | c_t | rpm | max abs(mu) | c_t / c_t,crit |", "|---|---|---|---|---|---|---|"]
        for o in st.get("optima") or []:
            r = o.get("damping_ratio_to_critical")
            lines.append(f"| {o.get('label')} | {o.get('epsilon'):g} | {o.get('k_t', float('nan')):g} | {o.get('c_t'):g} | "
                         f"{o.get('rpm'):g} | {o.get('max_multiplier', float('nan')):.3f} | "
                         f"{'-' if r is None else f'{r:.2f}'} |")
        lines.append("")
    sens = run_dir / "sensitivity" / "sensitivity.md"
    if sens.exists():
        body = sens.read_text(encoding="utf-8").splitlines()
        title = body[0].lstrip("# ").strip() if body and body[0].startswith("# ") else "Sensitivity to the estimated data"
        lines += [f"## {title}", "", *ran_at(sources, "sensitivity"), _demote("\n".join(body[1:]).strip()), ""]
    lub = run_dir / "lubrication" / "lubrication.md"
    if lub.exists():
        body = lub.read_text(encoding="utf-8").splitlines()
        title = body[0].lstrip("# ").strip() if body and body[0].startswith("# ") else "Lubricated skirt"
        lines += [f"## {title}", "", *ran_at(sources, "lubrication"),
                  "`pistones lubrication` (docs/lubrication.md s.10); the stage's own code "
                  "version is in DIR/reproduce.json.", "", _demote("\n".join(body[1:]).strip()), ""]
    alt = run_dir / "alternatives" / "alternatives.md"
    if alt.exists():
        body = alt.read_text(encoding="utf-8").splitlines()
        title = body[0].lstrip("# ").strip() if body and body[0].startswith("# ") else "The NES against the classic cures"
        lines += [f"## {title}", "", *ran_at(sources, "alternatives"),
                  "`pistones alternatives` (docs/alternatives.md): each cure alone on the "
                  "baseline, on each contact model against that model's own baseline.", "",
                  _demote("\n".join(body[1:]).strip()), ""]
    lines += _wet_grid_lines(run_dir, sources)
    if wet_grid is not None:
        lines += full_wet_grid_lines(wet_grid, wet_grid_commit)
    orb = _orbits_lines(run_dir)
    lines += orb[:2] + ran_at(sources, "orbits") + orb[2:] if orb else []
    fr = _json(run_dir / "friction" / "friction.json")
    if fr:
        base = fr.get("baseline") or {}
        st = base.get("power_loss_stats") or {}
        last = base.get("last_cycle") or {}
        lines += ["## Friction power loss", "", *ran_at(sources, "friction"),
                  f"2-DOF baseline at {fr.get('rpm', 0):g} rpm: {st.get('mean', float('nan')):.1f} ± "
                  f"{st.get('std', float('nan')):.1f} W over the last {fr.get('stat_cycles')} cycles (95 % interval "
                  f"{st.get('ci_low', float('nan')):.1f}–{st.get('ci_high', float('nan')):.1f} W); last cycle "
                  f"{last.get('power_loss_mean', float('nan')):.1f} W (viscous "
                  f"{last.get('power_loss_viscous_mean', float('nan')):.1f} W, boundary "
                  f"{last.get('power_loss_boundary_mean', float('nan')):.1f} W), mixed regime "
                  f"{100 * last.get('mixed_fraction_any', float('nan')):.1f} % of the last cycle "
                  f"(paper: {((fr.get('paper') or {}).get('power_2dof_W'))} W).", "",
                  "| design | source | mean loss (W) | increase (%) | 95 % interval | last-cycle increase (%) |",
                  "|---|---|---|---|---|---|"]
        seen = set()
        for e in (fr.get("nes") or []) + (fr.get("fig19") or []) + (fr.get("fig19_paper") or []):
            key = (e.get("mass_ratio"), e.get("k_t"), e.get("c_t"))
            if key in seen:
                continue
            seen.add(key)
            lo, hi = e.get("increase_pct_low"), e.get("increase_pct_high")
            inc, il = e.get("increase_pct"), e.get("increase_pct_last")
            mean = (e.get("power_loss_stats") or {}).get("mean")
            lines.append(f"| {e.get('mass_ratio'):g} % ({e.get('k_t'):g}, {e.get('c_t'):g}) | {e.get('source', '')} | "
                         f"{'-' if mean is None else f'{mean:.1f}'} | {'-' if inc is None else f'{inc:+.1f}'} | "
                         f"{'-' if lo is None else f'[{lo:+.1f}, {hi:+.1f}]'} | {'-' if il is None else f'{il:+.1f}'} |")
        lines.append("")
    sp = _json(run_dir / "speeds" / "speeds.json")
    if sp and sp.get("verdict"):
        d = sp.get("design") or {}
        lines += ["## Engine speeds", "", *ran_at(sources, "speeds"),
                  f"Design {d.get('mass_ratio', d.get('epsilon', ''))} % / k_t {d.get('k_t', '')} / c_t {d.get('c_t', '')}; "
                  f"improvements (%) as multi-cycle means over the last {sp.get('stat_cycles')} cycles with 95 % "
                  "intervals; power is the friction-power increase.", "",
                  str(sp["verdict"].get("text", "")), "",
                  "| rpm | severity | NoI | ET | P 2-DOF (W) | P NES (W) | power increase | feasible |",
                  "|---|---|---|---|---|---|---|---|"]

        def iv(r, g):
            m, lo, hi = r.get(g), r.get(f"{g}_low"), r.get(f"{g}_high")
            return "-" if m is None else f"{m:+.1f} [{lo:+.1f}, {hi:+.1f}]"
        for r in sp.get("rows") or []:
            if not r.get("success", True):
                lines.append(f"| {r.get('rpm'):g} | failed: {r.get('message', '')} | | | | | | |")
                continue
            lines.append(f"| {r.get('rpm'):g} | {iv(r, 'severity')} | {iv(r, 'noi')} | {iv(r, 'et')} | "
                         f"{r.get('power_2dof', float('nan')):.1f} | {r.get('power_nes', float('nan')):.1f} | "
                         f"{iv(r, 'power')} | {'yes' if r.get('feasible') else 'no'} |")
        lines.append("")
    for name, label in (("validation", "Validation (Exudyn against the direct ODE)"),):
        docs = sorted((run_dir / name).rglob("validation.json")) if (run_dir / name).exists() else []
        if docs:
            lines += [f"## {label}", "", *ran_at(sources, "validation"), "| run | max abs de_t (m) | max abs de_b (m) | passed |", "|---|---|---|---|"]
            for path in docs:
                v = _json(path) or {}
                d = v.get("max_abs_diff") or {}
                lines.append(f"| {path.parent.name} | {d.get('e_t', float('nan')):.2e} | {d.get('e_b', float('nan')):.2e} | "
                             f"{v.get('passed')} |")
            lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path, help="a `pistones reproduce --out DIR` folder")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "results.md")
    ap.add_argument("--commit", help="the commit the reproduce run was made at (default: this checkout's HEAD); "
                                     "stages whose record names their own commit (a later --only rerun) keep it")
    ap.add_argument("--readme", type=Path, default=ROOT / "README.md",
                    help="README whose findings block gets the run's bottom line (full runs only)")
    ap.add_argument("--min-effect", type=float, default=5.0, metavar="PCT",
                    help="smallest mean improvement (%%) the verdicts count (as pistones reproduce --min-effect)")
    ap.add_argument("--wet-grid", type=Path, metavar="DIR",
                    help="also a section on the full wet grid: its `pistones sweep --out` folder, with wet_grid.json "
                         "(scripts/wet_grid_record.py) and optionally compare.json (scripts/compare_sweeps.py --json)")
    ap.add_argument("--wet-grid-commit", help="the commit the full wet grid ran at")
    a = ap.parse_args(argv)
    if not (a.run_dir / "report.html").exists():
        print(f"write_results: {a.run_dir} is not a finished `pistones reproduce` folder (no report.html)", file=sys.stderr)
        return 2
    try:
        text = build(a.run_dir, a.commit, a.min_effect, a.wet_grid, a.wet_grid_commit)
    except ValueError as exc:
        print(f"write_results: {exc}", file=sys.stderr)
        return 2
    a.out.write_text(text, encoding="utf-8")
    print(f"wrote {a.out}")
    sweep = _json(a.run_dir / "sweep" / "sweep.json") or {}
    if (sweep.get("n_tasks") or 0) < 1000:
        print(f"write_results: a quick run; {a.readme.name} keeps its findings (quick verdicts are not conclusive)")
        return 0
    text = findings_text(a.run_dir, quick=False, min_effect=a.min_effect)
    if text and a.readme.exists():
        try:
            new = readme_with_findings(a.readme.read_text(encoding="utf-8"), text,
                                       f"generated by scripts/write_results.py from `pistones reproduce` at "
                                       f"{a.commit or _commit()}; docs/results.md has the numbers")
        except ValueError as exc:
            print(f"write_results: {exc}", file=sys.stderr)
            return 2
        a.readme.write_text(new, encoding="utf-8")
        print(f"wrote the findings block of {a.readme}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
