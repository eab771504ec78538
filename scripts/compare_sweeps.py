"""Compare two sweeps' results value for value where their grids overlap.

    python scripts/compare_sweeps.py SWEEP_A SWEEP_B [--json FILE]

Each argument is a ``pistones sweep --out DIR`` folder (``sweep.nc``). The script takes the grid
points both sweeps ran (the intersection of their ``epsilon``, ``k_t``, ``c_t`` and ``cycle``
coordinates) and compares every data variable there, with its baseline, bit for bit (two NaNs are
equal; -0.0 and 0.0 are not). This is how the full wet grid run on a Dask cluster is shown to equal
the local run of one of its mass ratios (docs/design_study.md s.2.1): a run's inputs are its design
and the parameter set, so the same design must give the same numbers wherever it ran.

It prints the counts (grid points, variables, values compared, values that differ, the largest
relative difference) and exits 0 if nothing differs, 1 if something does, 2 on bad input (a missing
sweep, no common grid point, or a solver setting or parameter set that differs between the two).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

#: attributes that must agree for the two sweeps' runs to be the same runs
SAME_ATTRS = ("backend", "model_script", "rpm", "cycles", "eval_cycles", "rtol", "atol", "pressure", "params")
DIMS = ("epsilon", "k_t", "c_t", "cycle")


def _open(d: Path):
    import xarray as xr

    f = d / "sweep.nc"
    if not f.is_file():
        raise ValueError(f"{d}: no sweep.nc (not a `pistones sweep --out` folder, or the sweep has not finished)")
    with xr.open_dataset(f, engine="h5netcdf") as ds:
        return ds.load()


def _bits(a: np.ndarray) -> np.ndarray:
    """The values as comparable bit patterns (all NaNs as one pattern), strings as they are."""
    if a.dtype.kind == "f":
        a = np.where(np.isnan(a), np.nan, a).astype(np.float64)
        return a.view(np.int64)
    return a


def compare(a, b) -> dict:
    """Compare two loaded sweep datasets on their common grid; returns the counts and the differing names."""
    bad = [k for k in SAME_ATTRS if str(a.attrs.get(k)) != str(b.attrs.get(k))]
    if bad:
        raise ValueError(f"the sweeps differ in {bad[0]} ({a.attrs.get(bad[0])!r} vs {b.attrs.get(bad[0])!r}): "
                         "they are not the same runs")
    common = {d: np.intersect1d(a[d].values, b[d].values) for d in DIMS if d in a.dims and d in b.dims}
    if any(v.size == 0 for v in common.values()):
        empty = next(d for d, v in common.items() if v.size == 0)
        raise ValueError(f"the sweeps share no {empty} value: nothing to compare")
    sa, sb = a.sel(**common), b.sel(**common)
    names = sorted(set(sa.data_vars) & set(sb.data_vars))
    only = sorted(set(sa.data_vars) ^ set(sb.data_vars))
    n_values, n_diff, worst, differing = 0, 0, 0.0, []
    for k in names:
        x, y = sa[k].transpose(*[d for d in DIMS if d in sa[k].dims]).values, \
            sb[k].transpose(*[d for d in DIMS if d in sb[k].dims]).values
        eq = _bits(x) == _bits(y)
        n_values += eq.size
        if not eq.all():
            n_diff += int((~eq).sum())
            differing.append(k)
            if x.dtype.kind == "f":
                with np.errstate(invalid="ignore", divide="ignore"):
                    r = np.abs(x - y) / np.maximum(np.abs(x), np.abs(y))
                r = r[np.isfinite(r)]
                worst = max(worst, float(r.max()) if r.size else float("inf"))
    base = [k for k in ("baseline_status", "baseline_message") if a.attrs.get(k) != b.attrs.get(k)]
    return {"grid": {d: v.tolist() for d, v in common.items()},
            "grid_points": int(np.prod([common[d].size for d in ("epsilon", "k_t", "c_t") if d in common])),
            "variables": len(names), "variables_in_one_only": only, "values": n_values, "differing_values": n_diff,
            "differing_variables": differing, "max_rel_difference": worst, "baseline_attrs_differing": base,
            "code_versions": [a.attrs.get("code_version"), b.attrs.get("code_version")],
            "identical": n_diff == 0 and not base and not only}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep_a", type=Path)
    ap.add_argument("sweep_b", type=Path)
    ap.add_argument("--json", type=Path, help="also write the counts to this JSON file")
    args = ap.parse_args(argv)
    try:
        r = compare(_open(args.sweep_a), _open(args.sweep_b))
    except ValueError as exc:
        print(f"compare_sweeps: {exc}", file=sys.stderr)
        return 2
    g = r["grid"]
    print(f"common grid: {r['grid_points']} designs (epsilon {g.get('epsilon')}, {len(g.get('k_t', []))} k_t x "
          f"{len(g.get('c_t', []))} c_t), cycles {g.get('cycle')}; code versions {r['code_versions'][0]} / "
          f"{r['code_versions'][1]}")
    print(f"{r['variables']} variables, {r['values']} values compared: {r['differing_values']} differ"
          + (f" (in {', '.join(r['differing_variables'])}; largest relative difference {r['max_rel_difference']:.3g})"
             if r["differing_values"] else "")
          + (f"; only in one sweep: {', '.join(r['variables_in_one_only'])}" if r["variables_in_one_only"] else "")
          + (f"; baseline attributes differ: {', '.join(r['baseline_attrs_differing'])}"
             if r["baseline_attrs_differing"] else ""))
    print("identical" if r["identical"] else "NOT identical")
    if args.json:
        from pistones.analysis.io import write_json

        write_json(args.json, r)
    return 0 if r["identical"] else 1


if __name__ == "__main__":
    sys.exit(main())
