"""Output manifests: a reused ``--out`` keeps no stale files of an earlier run of the same command.

Each command that writes into ``DIR`` records the files it wrote in
``DIR/.pistones-outputs-<command>.json``. When the command returns, the files listed
by its *previous* manifest that this run did not write again are deleted, and the new
list is stored. So a ``simulate --compare`` followed by a plain ``simulate`` into the same
folder drops ``summary_2dof.json``, a ``select --no-plots`` drops the old figures, and so on.

Only files pistones itself recorded are ever deleted (never a user's file), and never
the run cache (``runs/``, ``histories/``), which is kept on purpose so that later sweeps
and searches reuse it. A command that ends with an exception deletes nothing; its
manifest is the union of the old one and what it wrote, so the next successful run
still cleans up.

Manifests nest: ``pistones reproduce`` runs other commands into sub-folders, each with its
own manifest; a written file belongs to the innermost tracked folder holding it.
"""
from __future__ import annotations

import json
import os
from contextlib import contextmanager
from pathlib import Path

#: sub-folders holding the run cache: never pruned
CACHE_DIRS = ("runs", "histories")

_stack: list["_Tracker"] = []


def manifest_path(folder: Path, command: str) -> Path:
    """The file listing what ``command`` wrote into ``folder`` (``.pistones-outputs-<command>.json``)."""
    return Path(folder) / f".pistones-outputs-{command}.json"


class _Tracker:
    def __init__(self, folder: Path, command: str):
        self.folder = Path(folder).absolute()
        self.command = command
        self.written: set[str] = set()

    def owns(self, path: Path) -> bool:
        try:
            rel = path.absolute().relative_to(self.folder)
        except ValueError:
            return False
        return bool(rel.parts) and rel.parts[0] not in CACHE_DIRS

    def old(self) -> list[str]:
        try:
            doc = json.loads(manifest_path(self.folder, self.command).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return []
        files = doc.get("files") if isinstance(doc, dict) else None
        return [f for f in files if isinstance(f, str)] if isinstance(files, list) else []


def record(path: str | Path) -> None:
    """Note that ``path`` was written (called by :mod:`pistones.analysis.io`)."""
    path = Path(path)
    for t in reversed(_stack):
        if t.owns(path):
            t.written.add(str(path.absolute().relative_to(t.folder)))
            return


def _safe_rel(rel: str) -> bool:
    p = Path(rel)
    return not p.is_absolute() and ".." not in p.parts and bool(p.parts) and p.parts[0] not in CACHE_DIRS


@contextmanager
def tracking(folder: str | Path | None, command: str):
    """Track what ``command`` writes under ``folder``; prune its stale outputs on success."""
    if folder is None:
        yield
        return
    t = _Tracker(Path(folder), command)
    _stack.append(t)
    ok = False
    try:
        yield t
        ok = True
    finally:
        _stack.remove(t)
        _finish(t, ok)


def _finish(t: _Tracker, ok: bool) -> None:
    from pistones.analysis.io import write_json

    old = [f for f in t.old() if _safe_rel(f)]
    if not t.written and not old:
        return                                   # nothing written: leave the folder untouched
    if ok:
        for rel in old:
            if rel not in t.written:
                p = t.folder / rel
                try:
                    if p.is_file() and not p.is_symlink():
                        p.unlink()
                        _remove_empty_parents(p.parent, t.folder)
                except OSError:
                    pass
        files = sorted(t.written)
    else:
        files = sorted(set(old) | t.written)
    if not t.folder.is_dir():
        return
    try:
        # the manifest is not an output: keep it out of any tracker
        saved = list(_stack)
        _stack.clear()
        try:
            write_json(manifest_path(t.folder, t.command), {"command": t.command, "files": files})
        finally:
            _stack.extend(saved)
    except Exception:  # a manifest that cannot be written must not turn a result into a failure
        pass


def _remove_empty_parents(d: Path, root: Path) -> None:
    while d != root and root in d.parents:
        try:
            os.rmdir(d)
        except OSError:
            return
        d = d.parent
