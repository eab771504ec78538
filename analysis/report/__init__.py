"""The reproduction report of ``pistones reproduce``: Markdown and HTML from the stages' outputs.

:mod:`.document` is the document model (:class:`Report`: sections, tables, figures; the
parameter table with units and sources); :mod:`.reproduce` reads each stage's JSON and
figures and writes ``report.md`` and ``report.html`` with pistones' numbers beside the paper's
(docs/model.md s.10, :func:`write_report`). It consumes results, never models. Loaded on first use.
"""
from __future__ import annotations

from pistones.analysis._lazy import lazy_exports

#: public name -> module that defines it (relative to this package)
_LAZY = {
    **dict.fromkeys(["Report", "read_json", "parameter_table", "figures_in"], ".document"),
    **dict.fromkeys(["write_report"], ".reproduce"),
}

__all__ = [*_LAZY]


__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
