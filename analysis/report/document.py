"""The reproduction report: Markdown and HTML from the stages' outputs (issue 7).

The report consumes files the stages wrote (JSON summaries, tables, figures); it runs no
model. Content is a list of blocks rendered twice, so the two formats always agree.
"""
from __future__ import annotations

import html
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pistones.models.params import Params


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
    blocks: list[tuple[str, Any]] = field(default_factory=list)

    def h(self, text: str, level: int = 2):
        """Append a heading of ``level`` (2 = section)."""
        self.blocks.append(("h", (level, text)))

    def p(self, text: str):
        """Append a paragraph of plain text (escaped in HTML)."""
        self.blocks.append(("p", text))

    def table(self, header: list[str], rows: list[list[Any]]):
        """Append a table; floats are shown to 4 significant digits, None and NaN as a dash."""
        self.blocks.append(("table", (header, rows)))

    def image(self, path: str, caption: str):
        """Append a figure: ``path`` relative to the report, with a caption."""
        self.blocks.append(("img", (path, caption)))

    def pre(self, text: str):
        """Append preformatted text (a code block)."""
        self.blocks.append(("pre", text))

    def markdown(self) -> str:
        """The report as Markdown text."""
        out = [f"# {self.title}", ""]
        for kind, v in self.blocks:
            if kind == "h":
                out += ["#" * v[0] + " " + v[1], ""]
            elif kind == "p":
                out += [v, ""]
            elif kind == "table":
                header, rows = v
                out.append("| " + " | ".join(header) + " |")
                out.append("|" + "---|" * len(header))
                out += ["| " + " | ".join(_cell(c) for c in r) + " |" for r in rows]
                out.append("")
            elif kind == "img":
                out += [f"![{v[1]}]({v[0]})", f"*{v[1]}*", ""]
            elif kind == "pre":
                out += ["```", v.rstrip(), "```", ""]
        return "\n".join(out) + "\n"

    def html(self) -> str:
        """The report as a self-contained HTML page (inline style, figures linked by relative path)."""
        e = html.escape
        out = ["<!DOCTYPE html>", "<html lang=\"en\"><head><meta charset=\"utf-8\">", f"<title>{e(self.title)}</title>",
               "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.4}"
               "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;"
               "font-size:90%}th{background:#eee}img{max-width:100%}figure{margin:1em 0}"
               "pre{background:#f6f6f6;padding:8px;overflow-x:auto}.bad{color:#a00}.good{color:#070}</style>",
               "</head><body>", f"<h1>{e(self.title)}</h1>"]
        for kind, v in self.blocks:
            if kind == "h":
                out.append(f"<h{v[0]}>{e(v[1])}</h{v[0]}>")
            elif kind == "p":
                out.append(f"<p>{e(v)}</p>")
            elif kind == "table":
                header, rows = v
                out.append("<table><thead><tr>" + "".join(f"<th>{e(str(h))}</th>" for h in header) + "</tr></thead><tbody>")
                out += ["<tr>" + "".join(f"<td>{e(_cell(c))}</td>" for c in r) + "</tr>" for r in rows]
                out.append("</tbody></table>")
            elif kind == "img":
                out.append(f"<figure><img src=\"{e(v[0])}\" alt=\"{e(v[1])}\"><figcaption>{e(v[1])}</figcaption></figure>")
            elif kind == "pre":
                out.append(f"<pre>{e(v)}</pre>")
        out.append("</body></html>")
        return "\n".join(out) + "\n"


def _cell(c) -> str:
    if c is None:
        return "–"
    if isinstance(c, float):
        if not math.isfinite(c):
            return "–"
        return f"{c:.4g}"
    return str(c)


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
