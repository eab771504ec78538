"""numba's cache folder follows the compiled sources (models/jitcache.py).

numba checks only the stamp of the file that defines a function, so an edit of a file whose
functions a kernel inlines left the old kernel in use; the folder named after a hash of the
sources makes any edit compile afresh.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

from pistones.models import jitcache


def _tree(root: Path) -> Path:
    for rel, text in (("models/a.py", "x = 1\n"), ("models/film/b.py", "y = 2\n"),
                      ("analysis/backends/ode/c.py", "z = 3\n"), ("analysis/cli/d.py", "w = 4\n"),
                      ("nnm/e.py", "v = 5\n")):
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    return root


def test_the_hash_moves_with_every_compiled_source_and_only_those(tmp_path):
    root = _tree(tmp_path)
    h0 = jitcache.source_hash(root)
    assert h0 == jitcache.source_hash(root) and len(h0) == 16
    (root / "analysis/cli/d.py").write_text("w = 40\n")           # not compiled code: same folder
    assert jitcache.source_hash(root) == h0
    for rel in ("models/film/b.py", "analysis/backends/ode/c.py", "nnm/e.py"):
        before = jitcache.source_hash(root)
        (root / rel).write_text((root / rel).read_text() + "# edited\n")
        assert jitcache.source_hash(root) != before, rel
    (root / "models/new.py").write_text("")                        # a new module counts too
    assert jitcache.source_hash(root) != before


_PROBE = """
import json, os, sys
import pistones.models
import numba
from pistones.models import equations
out = {"config": numba.config.CACHE_DIR, "env": os.environ["NUMBA_CACHE_DIR"],
       "kernel": equations.evaluate_film.stats.cache_path}
if len(sys.argv) > 1:       # a child started with this process's environment
    import subprocess
    out["child"] = json.loads(subprocess.run([sys.executable, "-c", sys.argv[1]], capture_output=True, text=True,
                                             check=True).stdout)["config"]
print(json.dumps(out))
"""


def test_processes_and_their_children_use_the_folder_of_this_checkout(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", jitcache.BASE_ENV)}
    env["NUMBA_CACHE_DIR"] = str(tmp_path)                        # the user's own base
    r = subprocess.run([sys.executable, "-c", _PROBE, _PROBE.replace("if len(sys.argv) > 1:", "if False:")],
                       capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    expected = tmp_path / jitcache.source_hash(Path(jitcache.__file__).resolve().parent.parent)
    assert Path(out["config"]) == expected and Path(out["env"]) == expected
    assert Path(out["kernel"]).parent == expected                 # the compiled kernel's index lives there
    assert Path(out["child"]) == expected                         # not nested once more
