"""Run ``pistones alternatives`` and write its table and verdicts into docs/alternatives.md (block ``alternatives``).

    python scripts/alternatives_doc.py [--out DIR] [--workers N] [--no-write] [-- extra pistones options]

The runs are cached in ``--out`` (default /tmp/alternatives_doc): a rerun with unchanged code
only rewrites the block. The ranking figure is copied to docs/img/alternatives.png.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="/tmp/alternatives_doc", help="the command's output folder (its run cache)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-write", action="store_true", help="print the block, do not touch docs/")
    ap.add_argument("extra", nargs="*", help="further options of pistones alternatives (after --)")
    a = ap.parse_args(argv)
    from pistones.analysis.cli.main import main as pistones
    from pistones.analysis.study.alternatives import AlternativesResult, alternatives_markdown

    cmd = ["alternatives", *a.extra, "--workers", str(a.workers), "--quiet", "--out", a.out]
    rc = pistones(cmd)
    if rc not in (0, 1):
        return rc
    doc = json.loads((Path(a.out) / "alternatives.json").read_text())
    res = AlternativesResult(rows=doc["rows"], design=doc["design"], settings=doc["settings"],
                             verdicts=doc["verdicts"], n_computed=doc["n_computed"], n_cached=doc["n_cached"])
    lines = alternatives_markdown(res, heading=False).splitlines()
    lines += ["", "![The ranking figure](img/alternatives.png)", ""]
    shown = " ".join(c for c in cmd if c not in ("--quiet",)).replace(a.out, "DIR")
    if a.no_write:
        print("\n".join(lines))
        return 0
    png = Path(a.out) / "alternatives.png"
    if png.exists():
        shutil.copyfile(png, ROOT / "docs" / "img" / "alternatives.png")
    from docblock import write_block

    write_block("docs/alternatives.md", "alternatives", "alternatives_doc.py", f"pistones {shown}", lines)
    print(f"wrote the alternatives block of docs/alternatives.md ({len(res.rows)} rows)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
