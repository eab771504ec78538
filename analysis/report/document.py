"""The reproduction report as a document: sections of blocks, rendered to HTML and to Markdown.

The report consumes files the stages wrote (JSON summaries, tables, figures); it runs no
model. Its content is one tree of blocks (:class:`Section` holding :class:`Markdown`,
:class:`Table`, :class:`Figure`, :class:`Gallery` and folded :class:`Details`), rendered
twice so that ``report.html`` and ``report.md`` always say the same:

- HTML through the jinja2 template ``templates/report.html.j2`` (package data), with every
  Markdown text (paragraphs and the stages' own ``*.md`` tables) turned into HTML by
  markdown-it-py, so tables are real ``<table>`` elements, never Markdown in ``<pre>``;
- Markdown directly (folded details become sub-headings).

Figures on the main page are numbered 1, 2, 3 ... in reading order; folded figures (inside a
:class:`Details`) are supplementary, S1, S2 ... in page order, so the main page's numbers never
jump. The same labels in both formats.
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

from pistones.models.params import Params

TEMPLATES = Path(__file__).parent / "templates"


# --------------------------------------------------------------------------- content

@dataclass
class Cell:
    """A table cell with a CSS class (``good``, ``bad``, ``warn``) for the HTML rendering."""

    value: Any
    cls: str = ""


@dataclass
class Markdown:
    """Markdown text (CommonMark plus tables). ``shift`` demotes its headings by that many levels."""

    text: str
    shift: int = 0


@dataclass
class Table:
    """A table block: column ``header``, ``rows`` of cells, and an optional caption."""

    header: list[str]
    rows: list[list[Any]]
    caption: str = ""


@dataclass
class Figure:
    """A PNG (path relative to the report) and a caption saying what is shown and what to look for."""

    src: str
    caption: str
    number: str = ""         # set by :meth:`Report.number_figures`: "3" on the main page, "S2" folded


@dataclass
class Gallery:
    """Figures side by side (HTML) or one after another (Markdown)."""

    figures: list[Figure]


@dataclass
class Details:
    """Folded content: ``<details>`` in HTML, a sub-heading in Markdown."""

    summary: str
    blocks: list["Block"] = field(default_factory=list)


Block = Union[Markdown, Table, Figure, Gallery, Details]


@dataclass
class Section:
    """One h2 section of the report: its anchor ``id``, ``title`` and content blocks."""

    id: str
    title: str
    blocks: list[Block] = field(default_factory=list)

    def add(self, *blocks: Block) -> "Section":
        """Append blocks (None is skipped); returns the section."""
        self.blocks.extend(b for b in blocks if b is not None)
        return self

    def empty(self) -> bool:
        """Whether no block has content (empty sections are not rendered)."""
        return not any(_has_content(b) for b in self.blocks)


def _has_content(b) -> bool:
    if isinstance(b, Markdown):
        return bool(b.text.strip())
    if isinstance(b, Table):
        return bool(b.rows)
    if isinstance(b, Gallery):
        return bool(b.figures)
    if isinstance(b, Details):
        return any(_has_content(x) for x in b.blocks)
    return True


@dataclass
class Report:
    """A report as a list of blocks, rendered to Markdown (:meth:`markdown`) and HTML (:meth:`html`).

    Attributes
    ----------
    title : str
        The document title (the ``#`` heading and the HTML ``<title>``).
    blocks : list of (kind, content)
        Headings, paragraphs, tables, images and preformatted text, in order; append them with
        :meth:`h`, :meth:`p`, :meth:`table`, :meth:`image`, :meth:`pre`.
    """

    title: str
    intro: str = ""
    sections: list[Section] = field(default_factory=list)

    def section(self, id: str, title: str) -> Section:
        """Start a new section and return it."""
        s = Section(id, title)
        self.sections.append(s)
        return s

    def visible_sections(self) -> list[Section]:
        """The sections with content: a stage that produced nothing gets no heading."""
        return [s for s in self.sections if not s.empty()]

    def figures(self) -> list[Figure]:
        """Every figure of the report in page order (folded ones included)."""
        out = []

        def walk(blocks):
            for b in blocks:
                if isinstance(b, Figure):
                    out.append(b)
                elif isinstance(b, Gallery):
                    out.extend(b.figures)
                elif isinstance(b, Details):
                    walk(b.blocks)
        for s in self.visible_sections():
            walk(s.blocks)
        return out

    def figures_by_fold(self) -> tuple[list[Figure], list[Figure]]:
        """(main-page figures, folded figures), each in page order."""
        main, folded = [], []

        def walk(blocks, inside):
            for b in blocks:
                if isinstance(b, Figure):
                    (folded if inside else main).append(b)
                elif isinstance(b, Gallery):
                    (folded if inside else main).extend(b.figures)
                elif isinstance(b, Details):
                    walk(b.blocks, True)
        for s in self.visible_sections():
            walk(s.blocks, False)
        return main, folded

    def number_figures(self) -> None:
        """Label the figures: 1, 2, ... on the main page in reading order, S1, S2, ... folded (both formats)."""
        main, folded = self.figures_by_fold()
        for i, f in enumerate(main, 1):
            f.number = str(i)
        for i, f in enumerate(folded, 1):
            f.number = f"S{i}"

    # ------------------------------------------------------------------ renderings

    def html(self) -> str:
        """The report as an HTML page (the jinja2 template, Markdown blocks through markdown-it-py)."""
        import jinja2

        self.number_figures()
        env = jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), autoescape=True,
                                 trim_blocks=True, lstrip_blocks=True, undefined=jinja2.StrictUndefined)
        env.filters["md"] = lambda text, shift=0: _markup(render_markdown(text, shift))
        env.filters["cell"] = cell_text
        env.tests["table"] = lambda b: isinstance(b, Table)
        env.tests["figure"] = lambda b: isinstance(b, Figure)
        env.tests["gallery"] = lambda b: isinstance(b, Gallery)
        env.tests["details"] = lambda b: isinstance(b, Details)
        env.tests["markdown"] = lambda b: isinstance(b, Markdown)
        env.tests["cellobj"] = lambda c: isinstance(c, Cell)
        return env.get_template("report.html.j2").render(report=self, sections=self.visible_sections())

    def markdown(self) -> str:
        """The report as Markdown, from the same content as :meth:`html`."""
        self.number_figures()
        out = [f"# {self.title}", ""]
        if self.intro:
            out += [self.intro.strip(), ""]
        secs = self.visible_sections()
        out += ["## Contents", ""] + [f"- [{s.title}](#{s.id})" for s in secs] + [""]
        for s in secs:
            out += [f"<a id=\"{s.id}\"></a>", "", f"## {s.title}", ""]
            out += _md_blocks(s.blocks, level=3)
        return "\n".join(out).rstrip() + "\n"


def _markup(html_text: str):
    from markupsafe import Markup

    return Markup(html_text)


def _md_blocks(blocks, level: int) -> list[str]:
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Markdown):
            out += [shift_markdown_headings(b.text.strip(), b.shift), ""]
        elif isinstance(b, Table):
            if b.caption:
                out += [f"*{b.caption}*", ""]
            out.append("| " + " | ".join(_md_escape(h) for h in b.header) + " |")
            out.append("|" + "---|" * len(b.header))
            out += ["| " + " | ".join(_md_escape(cell_text(c)) for c in r) + " |" for r in b.rows]
            out.append("")
        elif isinstance(b, Figure):
            out += _md_figure(b)
        elif isinstance(b, Gallery):
            for f in b.figures:
                out += _md_figure(f)
        elif isinstance(b, Details):
            if _has_content(b):
                out += ["#" * min(level, 6) + " " + b.summary, ""]
                out += _md_blocks(b.blocks, level + 1)
    return out


def _md_figure(f: Figure) -> list[str]:
    return [f"![Figure {f.number}]({f.src})", "", f"*Figure {f.number}. {f.caption}*", ""]


def _md_escape(s: str) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")


_FENCE = re.compile(r"^(```|~~~)")


def shift_markdown_headings(text: str, shift: int) -> str:
    """Demote the ATX headings of ``text`` by ``shift`` levels (at most to level 6), outside code fences."""
    if shift <= 0:
        return text
    lines, fenced = [], False
    for line in text.splitlines():
        if _FENCE.match(line):
            fenced = not fenced
        m = None if fenced else re.match(r"^(#{1,6})(\s)", line)
        lines.append("#" * min(6, len(m.group(1)) + shift) + line[len(m.group(1)):] if m else line)
    return "\n".join(lines)


def render_markdown(text: str, shift: int = 0) -> str:
    """Markdown (CommonMark + tables) to HTML with markdown-it-py; headings demoted by ``shift``."""
    from markdown_it import MarkdownIt

    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    tokens = md.parse(text)
    for t in tokens:
        if t.type in ("heading_open", "heading_close") and shift:
            t.tag = f"h{min(6, int(t.tag[1]) + shift)}"
    return md.renderer.render(tokens, md.options, {})


def cell_text(c) -> str:
    """A table cell as plain text (floats to 4 significant digits, None and NaN as a dash)."""
    if isinstance(c, Cell):
        c = c.value
    if c is None:
        return "–"
    if isinstance(c, float):
        if not math.isfinite(c):
            return "–"
        if 1e3 <= abs(c) < 1e7:
            return f"{c:.0f}"                   # -12180, not -1.218e+04
        return f"{c:.4g}"
    return str(c)


# --------------------------------------------------------------------------- helpers

def read_json(path: Path) -> dict | None:
    """The parsed JSON document at ``path``, or None if it is missing or unreadable (a stage that did not run)."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


def parameter_table(params: Params) -> list[list[Any]]:
    """Rows ``[key, value, unit, source]`` of every parameter, estimates marked (docs/model.md s.8)."""
    rows = []
    for key, value in params.flat().items():
        info = params.info.get(key)
        rows.append([key, value, info.unit if info else "", (info.source if info else "") +
                     (" (estimate)" if info and info.estimate else "")])
    return rows


def figures_in(directory: Path, root: Path) -> list[str]:
    """PNG figures of a stage, as paths relative to the report (sorted, so the report is stable)."""
    if not directory.is_dir():
        return []
    return [str(p.relative_to(root)) for p in sorted(directory.rglob("*.png"))]
