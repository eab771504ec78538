"""Measured numbers in docs/ come from scripts: each generated block names a script that writes it.

A block is ``<!-- NAME:begin (written by scripts/SCRIPT; ...) -->`` ... ``<!-- NAME:end -->``
(scripts/docblock.py). Checked: every block is closed once, its script exists and writes a
block of that name (the name as a string in the script, passed to ``write_block``,
``write_section`` or ``print_and_write``, which calls ``write_block``), and :func:`write_block` replaces a block in place.
"""
from __future__ import annotations

import importlib.util
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BEGIN = re.compile(r"<!-- (\w+):begin \(written by scripts/([\w.]+);")


def _blocks():
    for doc in sorted((ROOT / "docs").glob("*.md")):
        text = doc.read_text(encoding="utf-8")
        for m in BEGIN.finditer(text):
            yield doc, text, m.group(1), m.group(2)


def test_every_block_is_written_by_its_script():
    seen = []
    for doc, text, name, script in _blocks():
        seen.append(name)
        assert text.count(f"<!-- {name}:end -->") == 1, f"{doc.name}: block {name} not closed once"
        src = (ROOT / "scripts" / script)
        assert src.is_file(), f"{doc.name}: block {name} names missing scripts/{script}"
        code = src.read_text(encoding="utf-8")
        assert f'"{name}"' in code and any(w in code for w in ("write_block(", "write_section(", "print_and_write(")), \
            f"scripts/{script} does not write block {name}"
    # the pages issue 24 item 8 names carry their blocks
    assert {"convergence_study", "convergence_long", "optimise_vs_grid", "bench_simulate", "bench_sweep",
            "bench_exudyn", "bench_speed", "bench_film"} <= set(seen)


def test_write_block_replaces_in_place(tmp_path):
    spec = importlib.util.spec_from_file_location("docblock", ROOT / "scripts" / "docblock.py")
    docblock = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(docblock)
    doc = tmp_path / "page.md"
    doc.write_text("# Page\n\nbefore\n")
    docblock.write_block(doc, "probe", "probe.py", "python scripts/probe.py", ["| a |", "|---|", "| 1 |"])
    docblock.write_block(doc, "probe", "probe.py", "python scripts/probe.py --x", ["| a |", "|---|", "| 2 |"])
    text = doc.read_text()
    assert text.startswith("# Page\n\nbefore\n") and text.count("probe:begin") == 1
    assert "| 2 |" in text and "| 1 |" not in text and "`python scripts/probe.py --x` at commit" in text
