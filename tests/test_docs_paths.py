"""Every repository path that the docs, the README and the docstrings (package, tests, scripts) name exists.

A path is a token that starts with one of the repository's top-level folders (``models/``,
``analysis/``, ``nnm/``, ``scripts/``, ``tests/``, ``docs/``, ``examples/``), e.g.
``analysis/backends/ode/run.py`` or ``docs/model.md``. A dotted tail after a module path
names an attribute (``models/kinematics.slider_crank``): the module must exist and define it.
Glob patterns (``*``) and placeholders (``{...}``, an upper-case part such as ``DIR``) are skipped.
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TOP = ("analysis", "models", "nnm", "scripts", "tests", "docs", "examples")
PATH = re.compile(r"(?<![\w/.-])((?:%s)/[\w./-]*\w)" % "|".join(TOP))


def _sources() -> list[Path]:
    files = sorted((ROOT / "docs").rglob("*.md")) + [ROOT / "README.md"]
    for top in ("analysis", "models", "nnm", "scripts", "tests"):
        files += sorted((ROOT / top).rglob("*.py"))
    return [f for f in files if f != Path(__file__).resolve()]      # this file names stale paths on purpose


def _defines(module: Path, name: str) -> bool:
    tree = ast.parse(module.read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef)) and node.name == name:
            return True
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == name for t in node.targets):
            return True
        if isinstance(node, ast.Assign):
            for t in node.targets:
                if isinstance(t, ast.Tuple) and any(getattr(e, "id", None) == name for e in t.elts):
                    return True
    return False


def _exists(token: str) -> bool:
    if (ROOT / token).exists():
        return True
    stem, _, attr = token.rpartition(".")
    return bool(stem) and (ROOT / f"{stem}.py").is_file() and _defines(ROOT / f"{stem}.py", attr)


def _lines(f: Path):
    """``(line number, text)`` of a Markdown file, or of the docstrings of a Python file."""
    text = f.read_text(encoding="utf-8")
    if f.suffix != ".py":
        yield from enumerate(text.splitlines(), 1)
        return
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                for k, line in enumerate(body[0].value.value.splitlines()):
                    yield body[0].lineno + k, line


def missing_paths() -> list[str]:
    """``file:line: token`` for every named path that does not exist."""
    bad = []
    for f in _sources():
        for i, line in _lines(f):
            for m in PATH.finditer(line):
                token = m.group(1).rstrip(".")
                if "*" in line[m.start():m.end() + 1] or "{" in token \
                        or any(part.split(".")[0].isupper() for part in token.split("/")):
                    continue                                   # a pattern or a placeholder (DIR, SCRIPT)
                if not _exists(token):
                    bad.append(f"{f.relative_to(ROOT)}:{i}: {token}")
    return bad


def test_every_named_repository_path_exists():
    assert missing_paths() == []


def test_the_check_finds_a_stale_path():
    """The check is not vacuous: a moved module named in a doc is reported, an attribute is resolved."""
    assert _exists("analysis/backends/ode/run.py") and _exists("models/kinematics.slider_crank")
    assert not _exists("analysis/direct_ode.py") and not _exists("models/kinematics.no_such_function")
    assert PATH.findall("see `analysis/direct_ode.py` and docs/model.md.") == ["analysis/direct_ode.py", "docs/model.md"]
