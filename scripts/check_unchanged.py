"""Behaviour-unchanged check for refactorings: run a fixed set of commands and compare outputs.

    python scripts/check_unchanged.py run DIR          # run the command set into DIR
    python scripts/check_unchanged.py compare OLD NEW  # identical apart from code version and timings
    python scripts/check_unchanged.py compare OLD NEW --same-root SRC_A --same-root SRC_B

``--same-root`` names directories whose paths count as equal in the outputs (two source trees
that each ran one side, e.g. a copy of the old commit on PYTHONPATH: the model script's path
is recorded).

Every JSON, CSV, text and NetCDF output must be identical, except the code-version hash
(which changes whenever a source moves) and wall-clock timings. Figures are not compared.
Exit status 0 when identical, 1 otherwise (the differences are listed).
"""
from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

COMMANDS = {
    "sim_ode": ["simulate", "--backend", "ode", "--nes", "--cycles", "3", "--no-plots"],
    "sim_ode_2dof": ["simulate", "--backend", "ode", "--cycles", "3", "--no-plots", "--format", "csv"],
    "sim_exudyn": ["simulate", "--backend", "exudyn", "--nes", "--cycles", "3", "--no-plots"],
    "sweep": ["sweep", "--mass-ratios", "10,20", "--kt", "40:80:40", "--ct", "0.01:0.02:0.01",
              "--cycles", "4", "--eval-cycles", "2", "--workers", "1", "--quiet"],
    "select": ["select", "--results", "{out}/sweep", "--no-plots", "--holdout", "0"],
    "friction": ["friction", "--cycles", "3", "--designs", "12.5:80:0.02"],
    "nnm": ["nnm", "--system", "duffing", "--max-steps", "10"],
    "nnm_piston": ["nnm", "--system", "piston", "--max-steps", "6"],
    "sim_wet": ["simulate", "--backend", "ode", "--nes", "--cycles", "2", "--no-plots",
                "--set", "contact.model=reynolds"],
    "sim_exudyn_2dof": ["simulate", "--backend", "exudyn", "--cycles", "2", "--no-plots"],
    "sim_exudyn_minimal": ["simulate", "--backend", "exudyn", "--formulation", "minimal", "--nes",
                           "--cycles", "2", "--no-plots"],
    "sim_exudyn_rigid": ["simulate", "--backend", "exudyn", "--rod", "rigid", "--cycles", "2",
                         "--no-plots"],
    "optimise": ["optimise", "--budget", "8", "--pop-size", "4", "--cycles", "3", "--eval-cycles", "2",
                 "--workers", "1", "--no-plots", "--no-paper", "--quiet"],
}
#: keys whose values are allowed to differ (timings, the code-version hash, paths of the run)
VOLATILE = re.compile(r"(code_version|timing|solve_s|wall|elapsed|seconds|_s$|time_s|duration|_key$|^key$)")
#: hashes of inputs or code (16 to 64 hex digits)
HEX16 = re.compile(r"\b[0-9a-f]{16,64}\b")
#: the two output roots being compared, replaced by one placeholder
ROOTS: list[str] = []


def run(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for name, args in COMMANDS.items():
        args = [a.format(out=out) for a in args]
        cmd = ["pistones", *args, "--out", str(out / name)]
        print("$", " ".join(cmd), flush=True)
        r = subprocess.run(cmd, capture_output=True, text=True)
        (out / f"{name}.stdout").write_text(HEX16.sub("<hash>", r.stdout))
        if r.returncode != 0:
            sys.exit(f"{name} failed ({r.returncode}): {r.stderr.strip().splitlines()[-1:]}")


def _text(t: str) -> str:
    for root in ROOTS:
        t = t.replace(root, "<out>")
    return HEX16.sub("<hash>", t)


def _scrub(obj):
    if isinstance(obj, dict):
        return {k: ("<volatile>" if VOLATILE.search(k) else _scrub(v)) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_scrub(v) for v in obj]
    if isinstance(obj, str):
        return _text(obj)
    return obj


def _same(a: Path, b: Path) -> str | None:
    suffix = a.suffix
    if suffix == ".png":
        return None
    if suffix == ".json":
        ja, jb = _scrub(json.loads(a.read_text())), _scrub(json.loads(b.read_text()))
        return None if ja == jb else "JSON differs"
    if suffix == ".nc":
        import xarray as xr

        with xr.open_dataset(a, engine="h5netcdf") as da, xr.open_dataset(b, engine="h5netcdf") as db:
            da, db = da.load(), db.load()
            for d in (da, db):
                d.attrs = _scrub(dict(d.attrs))
            if not da.identical(db):
                return "NetCDF differs"
        return None
    ta = _text(a.read_text(errors="replace"))
    tb = _text(b.read_text(errors="replace"))
    # wall times printed by the commands
    ta, tb = (re.sub(r"\d+(\.\d+)? ?s\b", "<t>", t) for t in (ta, tb))
    return None if ta == tb else "text differs"


def compare(old: Path, new: Path, same_roots=()) -> int:
    roots = {str(old.resolve()), str(new.resolve()), str(old), str(new), *map(str, same_roots)}
    ROOTS[:] = sorted(roots, key=len, reverse=True)    # a root that prefixes another is replaced last
    # run files are named by their input hash, which includes the code version: compare them
    # by content through sweep.nc / selection outputs instead
    skip = re.compile(r"(/runs/|/histories/|/evaluations/|\.lock$|\.log$)")
    files_a = {p.relative_to(old) for p in old.rglob("*") if p.is_file() and not skip.search(str(p))}
    files_b = {p.relative_to(new) for p in new.rglob("*") if p.is_file() and not skip.search(str(p))}
    bad = [f"only in {old}: {f}" for f in sorted(files_a - files_b)]
    bad += [f"only in {new}: {f}" for f in sorted(files_b - files_a)]
    for f in sorted(files_a & files_b):
        why = _same(old / f, new / f)
        if why:
            bad.append(f"{f}: {why}")
    n = len(files_a & files_b)
    for line in bad:
        print(line)
    print(f"{n} files compared, {len(bad)} differences")
    return 1 if bad else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    r = sub.add_parser("run")
    r.add_argument("out", type=Path)
    c = sub.add_parser("compare")
    c.add_argument("old", type=Path)
    c.add_argument("new", type=Path)
    c.add_argument("--same-root", type=Path, action="append", default=[],
                   help="a directory whose paths count as equal on both sides (repeatable)")
    a = ap.parse_args()
    if a.what == "run":
        run(a.out)
        return 0
    return compare(a.old, a.new, a.same_root)


if __name__ == "__main__":
    sys.exit(main())
