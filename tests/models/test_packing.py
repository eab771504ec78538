"""Each compiled kernel's parameter vector is packed in one place (issue 24 item 1, docs/architecture.md).

The kernels read flat float arrays through named indices: ``I_*`` of the equations of motion
(:func:`pistones.models.equations.pack_params`) and ``FP_*`` of the film
(:func:`pistones.models.film.skirt.pack_film_params`); the NNM piston system appends its liner
stiffness at ``I_KL`` to the first (``PistonNES.constants``). Checked statically on the sources:
the one packer writes every index of its vector, and no other function of the packages or the
scripts writes a packed index or allocates a vector of the packed size (a second packer). The
film's ``FP_DERIV`` is a per-call switch (damping channels on or off), not a parameter: the
functions that flip it around a kernel call are named here.
"""
from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from pistones.models import default_params
from pistones.models import equations as eq
from pistones.models.film import skirt

ROOT = Path(__file__).resolve().parents[2]
#: the packages and the scripts (tests may perturb a packed vector on purpose)
SCANNED = ("models", "analysis", "nnm", "scripts")
#: prefix -> (module that defines the indices, the packer, the vector's size constant)
KERNELS = {"I_": (eq, "models/equations.py", "pack_params", "N_PARAM"),
           "FP_": (skirt, "models/film/skirt.py", "pack_film_params", "N_FP")}
#: functions allowed to write FP_DERIV (switch the damping channels around one kernel call)
DERIV_SWITCHES = {("models/components/skirt_film.py", "__init__"), ("models/components/skirt_film.py", "jac"),
                  ("models/components/skirt_film.py", "loads_from_motion"),
                  ("analysis/backends/ode/wet.py", "*")}


def _indices(module, prefix, size_name):
    size = getattr(module, size_name)
    return {n for n in vars(module) if n.startswith(prefix) and isinstance(getattr(module, n), int)
            and not n.startswith(prefix + "NAMES") and 0 <= getattr(module, n) < size}


def _stores(tree):
    """``(function name, index name, node)`` of every ``x[NAME] = ...`` (tuple targets and augmented ones too)."""
    out = []

    def visit(node, func):
        for child in ast.iter_child_nodes(node):
            name = child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else func
            if isinstance(child, (ast.Assign, ast.AugAssign)):
                targets = child.targets if isinstance(child, ast.Assign) else [child.target]
                for t in targets:
                    for s in (t.elts if isinstance(t, ast.Tuple) else [t]):
                        if isinstance(s, ast.Subscript) and isinstance(s.slice, ast.Name):
                            out.append((name, s.slice.id, s))
            visit(child, name)

    visit(tree, "<module>")
    return out


def _sources():
    for top in SCANNED:
        for path in sorted((ROOT / top).rglob("*.py")):
            yield path.relative_to(ROOT).as_posix(), ast.parse(path.read_text(encoding="utf-8"))


@pytest.mark.parametrize("prefix", sorted(KERNELS))
def test_the_packer_writes_every_index(prefix):
    module, rel, packer, size_name = KERNELS[prefix]
    tree = ast.parse((ROOT / rel).read_text(encoding="utf-8"))
    fn = next(n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name == packer)
    written = {idx for _, idx, _ in _stores(fn)}
    missing = _indices(module, prefix, size_name) - written
    assert not missing, f"{rel}::{packer} leaves {sorted(missing)} unset"


def _violations(sources):
    bad = []
    for rel, tree in sources:
        for func, idx, node in _stores(tree):
            for prefix, (module, home, packer, size) in KERNELS.items():
                if not idx.startswith(prefix) or idx not in _indices(module, prefix, size):
                    continue
                if (rel, func) == (home, packer):
                    continue
                if idx == "FP_DERIV" and ((rel, func) in DERIV_SWITCHES or (rel, "*") in DERIV_SWITCHES):
                    continue
                bad.append(f"{rel}:{node.lineno} {func} writes [{idx}]")
        for node in ast.walk(tree):
            # np.zeros(N_PARAM) / np.empty(N_FP + ...) outside the packers: a vector packed by hand
            if isinstance(node, ast.Call) and getattr(node.func, "attr", None) in ("zeros", "empty", "ones", "full"):
                names = {n.id for a in node.args[:1] for n in ast.walk(a) if isinstance(n, ast.Name)}
                for prefix, (module, home, packer, size) in KERNELS.items():
                    if size in names and rel != home:
                        bad.append(f"{rel}:{node.lineno} allocates a vector of {size}")
    return bad


def test_no_second_packer():
    bad = _violations(_sources())
    assert not bad, "parameters packed outside their one packer:\n" + "\n".join(bad)


def test_the_scan_sees_a_second_packer():
    """Not vacuous: a hand-packed vector in another function is found, and so is a flipped FP_DERIV elsewhere."""
    tree = ast.parse("def f(params):\n    P = np.zeros(N_PARAM)\n    P[I_KT], P[I_CT] = 1.0, 2.0\n"
                     "    P[I_MT] += 1.0\n    F = np.empty(N_FP + 3)\n    F[FP_DERIV] = 0.0\n")
    assert {(f, i) for f, i, _ in _stores(tree)} == {("f", "I_KT"), ("f", "I_CT"), ("f", "I_MT"), ("f", "FP_DERIV")}
    bad = _violations([("analysis/probe.py", tree)])
    assert len(bad) == 6 and sum("allocates" in b for b in bad) == 2
    assert not _violations([("models/equations.py", ast.parse("def pack_params(p):\n    P[I_KT] = 1.0\n"))])


def test_every_packed_entry_is_a_finite_number():
    """With every feature on (NES, rotor, pivot friction, offsets), the vector is finite and its flags set."""
    p = default_params().with_values({"nes.absorber": "rotor", "nes.pivot_friction": 0.1,
                                      "engine.crank_offset": 0.001}, source="test")
    P = eq.pack_params(p, True)
    assert P.shape == (eq.N_PARAM,) and np.isfinite(P).all()
    assert P[eq.I_NES] == 1.0 and P[eq.I_ROTOR] == 1.0 and P[eq.I_PIVOT_MU_R] > 0.0 and P[eq.I_D] == 0.001
    FP = skirt.pack_film_params(p)
    assert FP.shape[0] >= skirt.N_FP and np.isfinite(FP).all()
