"""The reproduction report as HTML (parsed) and Markdown: structure, captions, edges, the verdicts' basis."""
from __future__ import annotations

from html.parser import HTMLParser

import numpy as np
import pytest

from pistones.analysis.report.document import Details, Markdown, Report, Table, render_markdown
from pistones.analysis.report.reproduce import grid_edge, write_report


class Outline(HTMLParser):
    """Sections, their headings and content, the TOC links, figures and <pre> blocks of a page."""

    def __init__(self):
        super().__init__()
        self.stack: list[str] = []
        self.toc: list[str] = []
        self.h2: list[tuple[str | None, str]] = []        # (id of the enclosing section, text)
        self.sections: dict[str, dict] = {}
        self.figures: list[dict] = []
        self.imgs: list[str] = []
        self.pres: list[str] = []
        self._section = None
        self._in = {"h2": False, "pre": False, "figcaption": False}
        self._text = ""

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag in ("img", "meta", "br", "hr", "link"):
            if tag == "img":
                self.imgs.append(a["src"])
                if self.figures and "figure" in self.stack:
                    self.figures[-1]["img"] = a["src"]
                if self._section:
                    self.sections[self._section]["content"] += 1
            return
        self.stack.append(tag)
        if tag == "a" and "nav" in self.stack and a.get("href", "").startswith("#"):
            self.toc.append(a["href"][1:])
        if tag == "section":
            self._section = a.get("id")
            self.sections[self._section] = {"content": 0}
        elif self._section and tag in ("p", "table", "figure", "details", "ul", "ol"):
            self.sections[self._section]["content"] += 1
        if tag == "figure":
            self.figures.append({"img": None, "caption": ""})
        if tag in self._in:
            self._in[tag] = True
            self._text = ""

    def handle_endtag(self, tag):
        assert self.stack and self.stack[-1] == tag, f"unbalanced </{tag}> (open: {self.stack[-3:]})"
        self.stack.pop()
        if tag == "h2":
            self.h2.append((self._section, self._text.strip()))
        elif tag == "pre":
            self.pres.append(self._text)
        elif tag == "figcaption":
            self.figures[-1]["caption"] = self._text.strip()
        elif tag == "section":
            self._section = None
        if tag in self._in:
            self._in[tag] = False

    def handle_data(self, data):
        if any(self._in.values()):
            self._text += data


def parse(html: str) -> Outline:
    p = Outline()
    p.feed(html)
    p.close()
    assert p.stack == [], f"unclosed tags {p.stack}"
    return p


def test_page_structure(reproduction):
    out, params, record = reproduction
    write_report(out, params, record, quick=True, claims=[("severity", "severity claim"), ("power", "power claim")])
    page = parse((out / "report.html").read_text())
    # a TOC entry for every h2, each h2 in its own section, and nothing else in the TOC
    assert page.h2 and all(sid is not None for sid, _ in page.h2)
    assert page.toc == [sid for sid, _ in page.h2]
    # no empty section: the sweep stage ran but left nothing, so it has no section at all
    assert all(s["content"] > 0 for s in page.sections.values()), page.sections
    assert "sweep" not in page.sections and "selection" in page.sections
    # every figure is an <img> with a caption that says more than the file name
    assert page.figures and len(page.figures) == len(page.imgs)
    for f in page.figures:
        assert f["img"] and len(f["caption"]) > 40, f
    pngs = sorted(str(p.relative_to(out)) for p in out.rglob("*.png"))
    assert sorted(page.imgs) == pngs
    # Markdown never pasted into <pre>: the stage's tables.md became a real table
    assert not any("|---" in t or t.lstrip().startswith("|") for t in page.pres)
    html = (out / "report.html").read_text()
    assert "<td>100</td>" in html and "|---|" not in html


def test_optima_on_the_verdicts_basis_and_edges(reproduction):
    out, params, record = reproduction

    def stable(sel):
        for r in sel["mass_ratios"]:
            for f in ("optimum", "optimum_multicycle"):
                if not r[f].get("na"):
                    r[f]["cost"] = {"stable": True, "max_multiplier": 0.8}
    _edit_selection(out, stable)
    write_report(out, params, record, quick=True, claims=[("severity", "severity claim"), ("et", "et claim")])
    html = (out / "report.html").read_text()
    md = (out / "report.md").read_text()
    # the summary shows the multi-cycle means with their intervals, coloured by significance
    assert '<td class="good">+9.0 [+2.0, +16.0]</td>' in html
    assert '<td class="bad">-4.0 [-7.0, -1.0]</td>' in html
    assert "+5.0 [-1.0, +11.0]" in md                      # not significant: no colour, still shown
    # the 12.5 % optimum sits on k_t = 100, the top of the grid; it is flagged
    assert "k_t at grid max 100" in html and "Grid edge" in md
    # the verdict uses the same numbers on its basis, the stable optimum: severity holds at 1 of 1, ET at 0 of 1
    assert "| severity claim | reproduced | holds (mean ≥ 5 % and 95 % interval above zero) at 1 of 1" in md
    assert "| et claim | not reproduced | holds (mean ≥ 5 % and 95 % interval above zero) at 0 of 1" in md
    # the first screen: a bottom line, with the quick run's caveat
    assert md.index("## Bottom line") < md.index("## Verdicts") and "not conclusive" in md


def test_markdown_and_html_carry_the_same_figures(reproduction):
    out, params, record = reproduction
    write_report(out, params, record, quick=False, claims=[])
    md = (out / "report.md").read_text()
    page = parse((out / "report.html").read_text())
    import re

    labels = re.findall(r"!\[Figure (S?\d+)\]\(([^)]+)\)", md)
    assert [src for _, src in labels] == list(page.imgs)          # the same figures in the same order
    main = [int(n) for n, _ in labels if not n.startswith("S")]
    folded = [int(n[1:]) for n, _ in labels if n.startswith("S")]
    assert main == list(range(1, len(main) + 1))                  # reading order on the main page, no jumps
    assert sorted(folded) == list(range(1, len(folded) + 1))
    for sid, title in page.h2:
        assert f"## {title}" in md and f'<a id="{sid}"></a>' in md


def test_fig19_compares_the_papers_designs(reproduction):
    out, params, record = reproduction
    write_report(out, params, record, quick=True, claims=[("power", "power claim")])
    html = (out / "report.html").read_text()
    assert "our designs: 12.5 % (100, 0.02): +2.0 %" in html
    assert "the paper&#39;s Table 1 designs run in our model: 12.5 % (80, 0.02): +3.0 %" in html
    assert "paper Table 1 design" in html                  # and in the folded power-loss table
    assert "our optima and the paper&#39;s own Table 1 designs" in html


def test_fig19_caption_without_optima(reproduction):
    """A grid with no optimum (a quick run): Fig 19 holds the paper's designs only and says so."""
    import json

    out, params, record = reproduction
    fr = json.loads((out / "friction" / "friction.json").read_text())
    fr["fig19"], fr["fig19_paper"] = fr["fig19_paper"], []
    fr["fig19"][0]["source"] = "nes group"                 # the first request of the design names it
    (out / "friction" / "friction.json").write_text(json.dumps(fr))
    write_report(out, params, record, quick=True, claims=[("power", "power claim")])
    html = (out / "report.html").read_text()
    assert "this grid has no optimum of its own" in html and "our designs" not in html


@pytest.mark.parametrize("kt, ct, expected", [
    (60.0, 0.02, ""), (100.0, 0.02, "k_t at grid max 100"), (20.0, 0.01, "k_t at grid min 20; c_t at grid min 0.01"),
    (60.0, 0.03, "c_t at grid max 0.03"), (None, None, "")])
def test_grid_edge(kt, ct, expected):
    grid = (np.array([20.0, 60.0, 100.0]), np.array([0.01, 0.02, 0.03]))
    assert grid_edge(kt, ct, grid) == expected


def test_grid_edge_single_value():
    assert grid_edge(60.0, 0.02, (np.array([60.0]), np.array([0.01, 0.02]))) == "k_t: single grid value; c_t at grid max 0.02"


def test_markdown_renderer_makes_tables_and_demotes_headings():
    html = render_markdown("# Title\n\n| a | b |\n|---|---|\n| 1 | 2 |\n", shift=2)
    assert "<h3>Title</h3>" in html and "<table>" in html and "<td>1</td>" in html and "<pre>" not in html


def test_empty_sections_are_dropped():
    rep = Report("t")
    rep.section("a", "A").add(Markdown("text"))
    rep.section("b", "B").add(Table(["x"], []), Details("more", [Markdown("  ")]))
    assert [s.id for s in rep.visible_sections()] == ["a"]
    assert "## B" not in rep.markdown() and ">B</h2>" not in rep.html()


def _edit_selection(out, edit):
    import json

    path = out / "selection" / "selection.json"
    sel = json.loads(path.read_text())
    edit(sel)
    path.write_text(json.dumps(sel))


def test_verdicts_use_the_holdout_check(reproduction):
    """A significant improvement the fresh cycles do not confirm is not 'reproduced' (winner's curse)."""
    out, params, record = reproduction

    def holdout(confirmed):
        def edit(sel):
            sel["holdout"] = {"n": 6, "cycles": [13, 14, 15, 16, 17, 18]}
            for r in sel["mass_ratios"]:
                for f in ("optimum", "optimum_multicycle"):
                    if not r[f].get("na"):
                        r[f]["cost"] = {"stable": True, "max_multiplier": 0.8}
                        r[f]["holdout"] = {"status": "ok", "confirmed": {"severity": confirmed, "noi": False,
                                                                         "et": False}}
        return edit

    _edit_selection(out, holdout(False))
    write_report(out, params, record, quick=True, claims=[("severity", "severity claim")])
    md = (out / "report.md").read_text()
    assert "not confirmed on the hold-out cycles" in md and "| not reproduced |" in md
    _edit_selection(out, holdout(True))
    write_report(out, params, record, quick=True, claims=[("severity", "severity claim")])
    md = (out / "report.md").read_text()
    assert ", confirmed on the hold-out cycles" in md and "| reproduced |" in md


def test_stability_and_sensitivity_verdicts(reproduction):
    import json

    out, params, record = reproduction

    def cost(sel):
        for r in sel["mass_ratios"]:
            for f in ("optimum", "optimum_multicycle"):
                if not r[f].get("na"):
                    r[f]["cost"] = {"stable": False, "max_multiplier": 1.84,
                                    "gamma_amplitude": {"max_deg": 48.0},
                                    "power_loss_change": {"mean": 41.5}}
    _edit_selection(out, cost)
    (out / "sensitivity").mkdir()
    (out / "sensitivity" / "sensitivity.json").write_text(json.dumps({
        "design": {"epsilon": 12.5, "k_t": 80.0, "c_t": 0.02}, "variations": [{}] * 17, "surviving": ["noi"],
        "settings": {"cycles": 60, "eval_cycles": 40},
        "claims": {"noi": {"survives": True, "fails_under": []},
                   "severity": {"survives": False, "fails_under": ["contact.e_mod x0.5"]}}}))
    record = dict(record, sensitivity={"status": "ok", "seconds": 1.0, "command": "pistones sensitivity",
                                       "message": ""})
    write_report(out, params, record, quick=True, claims=[("stable", "stable claim"),
                                                          ("sensitivity", "sens claim")])
    md = (out / "report.md").read_text()
    assert "| stable claim | no | 1 of 1 optima sit where the linearised pendulum is parametrically unstable" in md
    assert "12.5 % (multi-cycle: 100, 0.02) 1.84" in md and "swing up to 48.0 deg" in md
    assert "friction power +41.5 to +41.5 %" in md
    assert "| sens claim | partly |" in md and "severity fails under contact.e_mod x0.5" in md
    assert "Sensitivity to the estimated data" in md and "Claims that survive every variation: noi" in md


def test_optima_table_shows_what_each_optimum_costs(reproduction):
    out, params, record = reproduction

    def cost(sel):
        for r in sel["mass_ratios"]:
            for f in ("optimum", "optimum_multicycle"):
                if not r[f].get("na"):
                    r[f]["cost"] = {"stable": False, "max_multiplier": 1.61, "gamma_amplitude": {"max_deg": 32.9},
                                    "power_loss_change": {"mean": 20.8, "ci_low": 18.3, "ci_high": 23.3}}
    _edit_selection(out, cost)
    write_report(out, params, record, quick=True, claims=[])
    html = (out / "report.html").read_text()
    assert '<td class="bad">1.61 unstable</td>' in html and "<td>32.9</td>" in html
    assert "+20.8 [+18.3, +23.3]" in html
