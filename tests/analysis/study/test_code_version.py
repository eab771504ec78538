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
from pistones.analysis.study.sweep import CODE_MODULES, code_version, module_sources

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
    laws.write_text(laws.read_text() + "\n# an edit to the physics\n")
    _, ode1, exu1 = _probe(tmp_path)
    assert ode1 != ode0 and exu1 != exu0
    # reverting the edit restores the version (the hash is of the source, not of file times)
    laws.write_text(laws.read_text().replace("\n# an edit to the physics\n", ""))
    _, ode2, _ = _probe(tmp_path)
    assert ode2 == ode0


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
