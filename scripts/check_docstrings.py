"""List the public definitions of the library that have no docstring; exit 1 if there are any.

A definition is public when neither its name nor the name of anything that contains it
starts with ``_``: modules (a package's docstring is its ``__init__.py``'s), classes,
functions, and the methods and properties of public classes (property setters and deleters
share the getter's docstring and are skipped). Functions nested in functions are not public.

Usage::

    python scripts/check_docstrings.py            # the packages models/, analysis/, nnm/
    python scripts/check_docstrings.py --count    # also print how many definitions were checked
    python scripts/check_docstrings.py PATH ...   # other files or folders

The check reads the sources with :mod:`ast`; it imports nothing.
"""
from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("models", "analysis", "nnm")


def _is_public_module(path: Path, root: Path) -> bool:
    parts = path.relative_to(root).with_suffix("").parts
    return not any(p.startswith("_") and p != "__init__" for p in parts)


def _is_accessor(node: ast.AST) -> bool:
    """``@name.setter`` / ``@name.deleter``: documented by the property's getter."""
    return any(isinstance(d, ast.Attribute) and d.attr in ("setter", "deleter")
               for d in getattr(node, "decorator_list", ()))


def _body_definitions(body, prefix: str, in_class: bool):
    """Yield ``(qualified_name, node)`` for the public classes and functions in ``body``."""
    for node in body:
        if isinstance(node, (ast.If, ast.Try)):  # definitions under a guard are still module-level
            blocks = [node.body, node.orelse] + ([h.body for h in node.handlers] + [node.finalbody]
                                                 if isinstance(node, ast.Try) else [])
            for block in blocks:
                yield from _body_definitions(block, prefix, in_class)
            continue
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            continue
        if node.name.startswith("_") or _is_accessor(node):
            continue
        name = f"{prefix}{node.name}"
        yield name, node
        if isinstance(node, ast.ClassDef):
            yield from _body_definitions(node.body, f"{name}.", in_class=True)


def missing_docstrings(path: Path, root: Path) -> tuple[list[str], int]:
    """The public definitions of one source file without a docstring, and how many it has.

    Parameters
    ----------
    path : Path
        A Python source file.
    root : Path
        The folder the reported module names are relative to.

    Returns
    -------
    missing : list of str
        ``"file:line name"`` for each public definition without a docstring.
    checked : int
        The number of public definitions in the file (the module itself included).
    """
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    rel = path.relative_to(root).as_posix()
    missing, checked = [], 0
    if _is_public_module(path, root):
        checked += 1
        if not ast.get_docstring(tree):
            missing.append(f"{rel}:1 (module)")
        for name, node in _body_definitions(tree.body, "", in_class=False):
            checked += 1
            if not ast.get_docstring(node):
                missing.append(f"{rel}:{node.lineno} {name}")
    return missing, checked


def source_files(targets) -> list[Path]:
    """The ``.py`` files under the given files or folders, sorted."""
    files = []
    for target in targets:
        target = Path(target)
        files.extend(sorted(target.rglob("*.py")) if target.is_dir() else [target])
    return files


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="*", help=f"files or folders (default: {', '.join(PACKAGES)})")
    parser.add_argument("--count", action="store_true", help="print the number of definitions checked")
    args = parser.parse_args(argv)
    targets = [Path(p).resolve() for p in args.paths] or [ROOT / p for p in PACKAGES]
    missing, checked = [], 0
    for path in source_files(targets):
        if not path.is_file():
            print(f"check_docstrings: error: no such file {str(path)!r}", file=sys.stderr)
            return 2
        root = ROOT if path.is_relative_to(ROOT) else path.parent
        m, n = missing_docstrings(path, root)
        missing += m
        checked += n
    for line in missing:
        print(line)
    if args.count or missing:
        print(f"{len(missing)} of {checked} public definitions have no docstring", file=sys.stderr)
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
