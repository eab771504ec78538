"""The run cache's code version follows the sources found through the import system."""
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import pistones.analysis
import pistones.models
import pistones.nnm
from pistones.analysis.provenance import CODE_MODULES, code_version, module_sources

PROBE = textwrap.dedent("""
    import pistones.models, pistones.analysis.study.sweep as sw
    print(pistones.models.__file__)
    print(sw.code_version("ode"))
    print(sw.code_version("exudyn"))
""")


def _copy_tree(dst: Path) -> Path:
    """A copy of the three packages as an importable ``pistones`` namespace under ``dst``."""
    root = dst / "pistones"
    for pkg in (pistones.models, pistones.analysis, pistones.nnm):
        src = Path(pkg.__file__).parent
        shutil.copytree(src, root / src.name, ignore=shutil.ignore_patterns("__pycache__"))
    return root


def _probe(path: Path) -> list[str]:
    env = dict(os.environ, PYTHONPATH=str(path), NUMBA_CACHE_DIR=str(path / ".numba"))
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True)
    return out.stdout.split()


def test_every_backend_resolves_its_modules():
    for backend, names in CODE_MODULES.items():
        sources = module_sources(names)
        assert len(sources) >= len(names)
        assert all(src for src in sources.values())
        assert len(code_version(backend)) == 16


def test_missing_module_fails_loudly():
    with pytest.raises(RuntimeError, match="pistones.analysis.no_such_module"):
        module_sources(["pistones.analysis.no_such_module"])


def test_edit_to_a_physics_module_invalidates_the_cache(tmp_path):
    root = _copy_tree(tmp_path)
    file0, ode0, exu0 = _probe(tmp_path)
    # the probe really imported the copy, not the installed package
    assert Path(file0).resolve().is_relative_to(root.resolve())
    laws = next(root.glob("models/**/laws.py"))
    original = laws.read_text()
    # a changed constant in a law moves the version of both backends
    assert "0.4 * k_h * d ** 2.5" in original
    laws.write_text(original.replace("0.4 * k_h * d ** 2.5", "0.41 * k_h * d ** 2.5"))
    _, ode1, exu1 = _probe(tmp_path)
    assert ode1 != ode0 and exu1 != exu0
    # reverting the edit restores the version (the hash is of the source, not of file times)
    laws.write_text(original)
    _, ode2, _ = _probe(tmp_path)
    assert ode2 == ode0


def test_docstring_and_comment_edits_keep_the_version(tmp_path):
    """What cannot change a result (docstrings, comments, blank lines) does not move the version."""
    root = _copy_tree(tmp_path)
    _, ode0, exu0 = _probe(tmp_path)
    laws = next(root.glob("models/**/laws.py"))
    original = laws.read_text()
    edited = original.replace('"""Force laws shared by every backend', '"""Force laws (reworded) shared by every backend')
    edited = edited.replace('    """Compressive contact force magnitude (N)', '    """The compressive contact force (N)')
    edited = edited.replace("    dp = fmax(d, 0.0)\n", "    # no pull without contact\n\n    dp = fmax(d, 0.0)\n")
    assert edited.count("reworded") == 1 and "The compressive" in edited and "no pull" in edited
    laws.write_text(edited)
    _, ode1, exu1 = _probe(tmp_path)
    assert (ode1, exu1) == (ode0, exu0)


def test_fingerprint_ignores_docstrings_but_not_code():
    from pistones.analysis.provenance import source_fingerprint

    a = source_fingerprint('"""mod"""\ndef f(x):\n    """doc"""\n    return 2 * x  # c\n')
    b = source_fingerprint('"""other"""\n\n\ndef f(x):\n    """other doc"""\n    return 2 * x\n')
    c = source_fingerprint('"""mod"""\ndef f(x):\n    """doc"""\n    return 3 * x\n')
    d = source_fingerprint('def f(x):\n    return "doc" and 2 * x\n')
    assert a == b and a != c and a != d


def test_every_module_that_computes_a_run_is_hashed():
    """Each backend's own modules are all in its code version (a new module cannot drop out of the hash)."""
    import pkgutil

    import pistones.analysis.backends.exudyn as exu
    import pistones.analysis.backends.ode as ode
    from pistones.analysis.provenance import CODE_MODULES, module_sources

    for backend, pkg in (("exudyn", exu), ("ode", ode)):
        hashed = set(module_sources(CODE_MODULES[backend]))
        for info in pkgutil.iter_modules(pkg.__path__, prefix=pkg.__name__ + "."):
            assert info.name in hashed, f"{info.name} computes {backend} runs but is not in CODE_MODULES"
