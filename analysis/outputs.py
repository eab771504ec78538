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

Nothing outside the output folder is ever written or deleted (issue 27): before each write
:func:`guard_write` checks that the file's folder, symbolic links resolved, lies inside the
real output folder (a symlinked sub-folder leading elsewhere is refused, exit status 2), and
takes the folder's lock (:func:`pistones.analysis.lock.ensure_held`); a pruned path is
resolved the same way and deleted only if it is a regular file (not a link) inside it.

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
        self.folder = Path(os.path.abspath(folder))       # normalised: "a/../b" is b
        self.command = command
        self.written: set[str] = set()

    def owns(self, path: Path) -> bool:
        try:
            rel = Path(os.path.abspath(path)).relative_to(self.folder)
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


def tracked_folders() -> list[Path]:
    """The output folders of the commands running now (outermost first)."""
    return [t.folder for t in _stack]


def record(path: str | Path) -> None:
    """Note that ``path`` was written (called by :mod:`pistones.analysis.io`)."""
    path = Path(path)
    for t in reversed(_stack):
        if t.owns(path):
            t.written.add(str(Path(os.path.abspath(path)).relative_to(t.folder)))
            return


def _inside(real: str, real_root: str) -> bool:
    return real == real_root or real.startswith(real_root.rstrip(os.sep) + os.sep)


def _contains(folder: Path, path: Path) -> bool:
    try:
        path.relative_to(folder)
    except ValueError:
        return False
    return True


def _outermost(path: Path) -> "_Tracker | None":
    for t in _stack:
        try:
            path.relative_to(t.folder)
        except ValueError:
            continue
        return t
    return None


def guard_write(path: str | Path) -> None:
    """Before writing ``path``: refuse a folder on its way that leads outside the output folder, then lock it.

    ``path`` outside every tracked folder (a library call, no command running) is not
    checked. Otherwise the nearest existing folder on its way, symbolic links resolved,
    must lie inside the real output folder of the running command (the outermost tracked
    one), else :class:`~pistones.analysis.cli.UsageError` (exit status 2) names the link;
    then the command takes that folder's lock if it does not hold it yet.
    """
    path = Path(os.path.abspath(path))
    t = _outermost(path)
    if t is None:
        from pistones.analysis import lock

        # a folder this command locked without tracking it (select's --results, where its
        # hold-out runs go): checked the same way
        held = [Path(os.path.abspath(lk.folder)) for lk in lock._ACTIVE if _contains(Path(os.path.abspath(lk.folder)), path)]
        if held:
            _check_inside(path, held[0])
        return
    _check_inside(path, t.folder)
    from pistones.analysis import lock

    # every tracked folder holding the path: the command's own --out and, when it runs inside
    # another (reproduce's stages), the outer one, so no other process writes into either
    for tr in _stack:
        if tr is t or _contains(tr.folder, path):
            lock.ensure_held(tr.folder, f"pistones {tr.command}")


def _check_inside(path: Path, folder: Path) -> None:
    """UsageError unless the nearest existing folder on ``path``'s way, links resolved, lies inside ``folder``."""
    real_root = os.path.realpath(folder)
    here = path.parent
    while not os.path.lexists(here) and here != folder and here != here.parent:
        here = here.parent
    real = os.path.realpath(here)
    if not _inside(real, real_root):
        from pistones.analysis.errors import UsageError

        link = here
        while link != folder and not link.is_symlink() and link != link.parent:
            link = link.parent
        raise UsageError(f"refusing to write {str(path)!r}: {str(link)!r} leads outside the output folder "
                         f"{str(folder)!r} (to {real!r}); remove the symbolic link or use another --out")


def _prunable(p: Path, real_root: str) -> bool:
    """A stale output that may be deleted: a regular file (not a link) whose real path is inside the output folder."""
    try:
        return (not p.is_symlink() and p.is_file()
                and _inside(os.path.realpath(p), real_root))
    except OSError:
        return False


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
    # the real output folder: the outermost command's (t has left the stack already); a
    # command run inside another (reproduce's stages) whose folder is itself a link leading
    # outside deletes and writes nothing there
    outer = _stack[0].folder if _stack else t.folder
    if not _inside(os.path.realpath(t.folder), os.path.realpath(outer)):
        return
    if ok:
        real_root = os.path.realpath(outer)
        for rel in old:
            if rel not in t.written:
                p = t.folder / rel
                try:
                    # resolved: a symlinked sub-folder (D/figures -> /shared) must not lead the
                    # deletion outside the output folder
                    if _prunable(p, real_root):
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
        _check_inside(manifest_path(t.folder, t.command), outer)
    except Exception:        # a manifest whose folder leads outside is not written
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
    real_root = os.path.realpath(root)
    while d != root and root in d.parents:
        if d.is_symlink() or not _inside(os.path.realpath(d), real_root):
            return
        try:
            os.rmdir(d)
        except OSError:
            return
        d = d.parent
