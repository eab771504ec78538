"""A tiny end-to-end reproduction: every artefact exists, the report references it, the HTML parses."""
from __future__ import annotations

import pytest

from html.parser import HTMLParser
from pathlib import Path

from pistones.analysis.cli.main import COMMANDS, main


class _Collect(HTMLParser):
    def __init__(self):
        super().__init__()
        self.imgs, self.tables, self.stack = [], 0, []

    def handle_starttag(self, tag, attrs):
        if tag not in ("img", "meta", "br"):
            self.stack.append(tag)
        if tag == "img":
            self.imgs.append(dict(attrs)["src"])
        if tag == "table":
            self.tables += 1

    def handle_endtag(self, tag):
        assert self.stack and self.stack[-1] == tag, f"unbalanced </{tag}>"
        self.stack.pop()


@pytest.mark.slow  # the whole pipeline end to end (about a minute on an idle machine)
def test_tiny_reproduction(tmp_path):
    out = tmp_path / "rep"
    rc = main(["reproduce", "--quick", "--mass-ratios", "12.5", "--kt", "40:80:40", "--ct", "0.01:0.02:0.01",
               "--cycles", "3", "--workers", "1", "--out", str(out)])
    md = (out / "report.md").read_text()
    html = (out / "report.html").read_text()
    parser = _Collect()
    parser.feed(html)
    parser.close()
    assert parser.stack == ["html"] or parser.stack == []
    pngs = sorted(str(p.relative_to(out)) for p in out.rglob("*.png"))
    assert pngs, "no figures were made"
    for png in pngs:                     # every figure is in both reports
        assert png in parser.imgs and f"]({png})" in md
    for src in parser.imgs:
        assert (out / src).exists()
    assert parser.tables >= 4            # stages, verdicts, verification, parameters at least
    for stage in ("histories", "sweep", "selection", "stability", "friction", "sensitivity", "speeds"):
        assert stage in md
    assert (out / "histories" / "summary.json").exists()
    assert (out / "sweep" / "sweep.nc").exists()
    assert (out / "selection" / "selection.json").exists()
    assert (out / "stability" / "stability.json").exists() and (out / "sensitivity" / "sensitivity.json").exists()
    assert "Verdicts on the paper's claims" in md and "Parameter set" in md
    assert rc == 0, md[:3000]


def test_only_rerun_keeps_the_other_stages_record(tmp_path, monkeypatch):
    """DIR/reproduce.json persists the stage record; --only reruns one stage and the report still lists all."""
    import importlib
    import json

    cli_main = importlib.import_module("pistones.analysis.cli.main")
    rr = importlib.import_module("pistones.analysis.report.reproduce")
    from pistones.analysis.cli.reproduce import STAGES

    ran, reported = [], []
    monkeypatch.setattr(cli_main, "main", lambda argv: ran.append(argv[0]) or 0)
    monkeypatch.setattr(rr, "write_report", lambda out, params, record, **kw: reported.append(dict(record)))
    out = tmp_path / "rep"
    assert cli_main.COMMANDS and main(["reproduce", "--quick", "--out", str(out)]) == 0
    first = json.loads((out / "reproduce.json").read_text())["stages"]
    assert set(first) == set(STAGES) and all(r["status"] == "ok" and r["code_version"] for r in first.values())
    ran.clear()
    assert main(["reproduce", "--quick", "--only", "stability", "--out", str(out)]) == 0
    assert ran == ["stability"]
    second = json.loads((out / "reproduce.json").read_text())["stages"]
    assert set(second) == set(STAGES) and list(reported[-1]) == STAGES      # the report keeps the stage order
    assert all(second[s] == first[s] for s in STAGES if s != "stability")
    # without --only, a run starts a fresh record
    assert main(["reproduce", "--quick", "--out", str(out)]) == 0 and len(ran) > 1


def test_stages_show_progress_unless_reproduce_is_quiet(tmp_path):
    """Issue 25: the stages ran --quiet, so the lubrication stage was silent for minutes."""
    from pistones.analysis.cli.main import build_parser
    from pistones.analysis.cli.reproduce import stage_commands

    def argvs(*extra):
        args = build_parser().parse_args(["reproduce", "--quick", *extra, "--out", str(tmp_path)])
        cmds = stage_commands(args, tmp_path)
        return [a for c in cmds.values() for a in (c if isinstance(c[0], list) else [c])]

    assert not any("--quiet" in a for a in argvs())
    quiet = [a[0] for a in argvs("--quiet") if "--quiet" in a]
    assert {"sweep", "select", "stability", "sensitivity", "optimise", "lubrication", "orbits", "alternatives"} == set(quiet)
