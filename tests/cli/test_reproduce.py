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


def test_wet_sweep_stage_is_the_lubricated_grid_at_one_mass_ratio(tmp_path):
    """Issue 26 item 6: 189 designs + the baseline on contact.model=reynolds, at the default tolerance."""
    from pistones.analysis.cli.main import build_parser
    from pistones.analysis.cli.reproduce import STAGES, stage_commands
    from pistones.analysis.study.grid import Grid, parse_list, parse_range
    from pistones.models import default_params

    assert STAGES.index("wet_sweep") == STAGES.index("lubrication") + 1

    def cmds(*extra):
        args = build_parser().parse_args(["reproduce", *extra, "--out", str(tmp_path)])
        sweep, select = stage_commands(args, tmp_path)["wet_sweep"]
        opt = dict(zip(sweep[1::2], sweep[2::2]))
        sets = [sweep[i + 1] for i, a in enumerate(sweep) if a == "--set"]
        grid = Grid(parse_list(opt["--mass-ratios"], "m"), parse_range(opt["--kt"], "kt"), parse_range(opt["--ct"], "ct"))
        return sweep, select, opt, sets, grid

    sweep, select, opt, sets, grid = cmds()
    s = default_params().solver
    assert sweep[0] == "sweep" and "contact.model=reynolds" in sets
    assert f"solver.sweep_rtol={s.rtol!r}" in sets and f"solver.sweep_atol={s.atol!r}" in sets     # not the dry 1e-7
    assert grid.shape == (1, 21, 9) and list(grid.epsilon) == [12.5]
    assert (opt["--cycles"], opt["--eval-cycles"]) == ("12", "6")
    assert select[:5] == ["select", "--results", opt["--out"], "--out", str(tmp_path / "wet_sweep" / "selection")]
    assert select[select.index("--holdout") + 1] == "6"
    assert cmds("--quick")[4].shape == (1, 2, 2)
    sweep, select, opt, _, _ = cmds("--cycles", "5")           # reproduce's --cycles shortens the record
    assert (opt["--cycles"], opt["--eval-cycles"], select[select.index("--holdout") + 1]) == ("5", "3", "3")


def test_wet_sweep_stage_runs_records_periodicity_and_writes_its_sections(tmp_path, monkeypatch):
    """The stage in a tiny form (1 design + baseline, 4 cycles, coarse film grid): sweep, select, the periodicity
    record, the report's section and write_results' section, which names the stage's commit when the stages differ."""
    import importlib.util
    import json

    out = tmp_path / "rep"
    rc = main(["reproduce", "--quick", "--only", "wet_sweep", "--cycles", "4", "--kt", "80:80:40", "--ct", "0.02:0.02:0.01",
               "--set", "lube.n_circ=4", "--set", "lube.n_axial=8", "--workers", "1", "--quiet", "--out", str(out)])
    rec = json.loads((out / "reproduce.json").read_text())["stages"]
    assert rc == 0 and rec["wet_sweep"]["status"] == "ok", rec
    assert rec["wet_sweep"]["code_version"] and "commit" in rec["wet_sweep"]
    doc = json.loads((out / "wet_sweep" / "wet_grid.json").read_text())
    per = doc["periodicity"]
    assert per["n_runs"] == 2 and per["n_ok"] == 2 and per["cycles"] == [3, 4]
    assert all(isinstance(r["periodic"], bool) for r in [per["baseline"], *per["designs"]])
    assert len((out / "wet_sweep" / "wet_grid_runs.csv").read_text().splitlines()) == 3
    assert doc["rtol"] == 1e-8 and "contact.model = reynolds" in doc["text"]
    md = (out / "report.md").read_text()
    assert "The wet grid at one mass ratio" in md and doc["text"][:60] in md

    path = Path(__file__).resolve().parents[2] / "scripts" / "write_results.py"
    spec = importlib.util.spec_from_file_location("write_results", path)
    wr = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(wr)
    page = wr.build(out, "abc1234")
    assert "## Wet grid at one mass ratio (lubricated skirt)" in page and doc["text"] in page
    assert "differ in commit or code version" not in page              # one stage, one version
    # a later --only rerun of another stage at another commit: each section names its own
    full = json.loads((out / "reproduce.json").read_text())
    full["stages"]["sweep"] = {"status": "ok", "seconds": 1.0, "command": "pistones sweep", "message": "",
                               "code_version": "0000000000000000", "commit": "fedcba9"}
    (out / "reproduce.json").write_text(json.dumps(full))
    page = wr.build(out, "abc1234")
    want = (f"this section's: `wet_sweep` at commit {rec['wet_sweep']['commit'] or 'not recorded'}, code version "
            f"{rec['wet_sweep']['code_version']}.")
    assert want in page.split("## Wet grid at one mass ratio")[1]
    # the full wet grid's section (--wet-grid): its record, its run counts and its comparison with the local run
    grid = out / "wet_sweep" / "sweep"
    (grid / "wet_grid.json").write_text((out / "wet_sweep" / "wet_grid.json").read_text())
    cpath = Path(__file__).resolve().parents[2] / "scripts" / "compare_sweeps.py"
    cspec = importlib.util.spec_from_file_location("compare_sweeps", cpath)
    cs = importlib.util.module_from_spec(cspec)
    cspec.loader.exec_module(cs)
    assert cs.main([str(grid), str(grid), "--json", str(grid / "compare.json")]) == 0
    page = wr.build(out, "abc1234", wet_grid=grid, wet_grid_commit="365c0b7")
    sec = page.split("## The full wet grid (every mass ratio, lubricated skirt)")[1]
    assert "at commit 365c0b7. 2 runs on 1 local worker (2 computed" in sec and "0 differ: **identical**" in sec
    assert doc["text"] in sec
    with pytest.raises(ValueError, match="no wet_grid.json"):
        wr.build(out, "abc1234", wet_grid=tmp_path)
