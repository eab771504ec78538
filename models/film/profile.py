"""Skirt profile and compliance files of the lubricated skirt (``lube.profile_file``, ``lube.compliance_file``).

**Profile CSV** (docs/lubrication.md s.11). Text, comma-separated, ``#`` starts a comment; a
header line naming the columns, then one row per axial station::

    y,drop[,ovality]
    0.0,30e-6,0
    ...

``y`` (m) the axial position from the skirt top, strictly increasing and covering the
skirt ``0 .. piston.skirt_length``; ``drop`` (m) the radial drop of the surface from its
largest radius at that station (what the barrel formula ``(y - y_c)^2 / (2 R_f)`` gives);
``ovality`` (m, optional, default 0) the further radial drop at the pin axis: at angle
``psi`` from the thrust axis the surface drops by ``ovality sin^2(psi)`` (an ellipse's
first harmonic, ``ovality (1 - cos 2 psi) / 2``). Between stations the film interpolates
linearly.

**Compliance npz.** ``numpy.savez`` with ``C`` (m/Pa), shape ``(N, N)``, ``N =
(n_circ + 1) (n_axial + 1)`` the nodes of one skirt side's film grid (row-major: node
``i * (n_axial + 1) + j``, ``i`` around the side from ``psi_c - arc/2``, ``j`` from the
skirt top), and the integers ``n_circ`` and ``n_axial`` naming that grid, which must be the
parameter set's ``lube.n_circ`` and ``lube.n_axial``: the radial deflection of node ``a``
is ``delta_a = sum_b C[a, b] p_b`` with ``p_b`` the node pressures (the matrix absorbs the
nodes' areas). Both sides use the same matrix (mirror
images). An FE model gives ``C`` by unit pressures on the nodal patches.

The dynamic (content) film of the wet run solves one half of each side (the side's axis a
symmetry line, models/film/content_skirt.py), so it needs ``C`` mirror-symmetric about the
axis (``C[s(a), s(b)] = C[a, b]``, ``s`` the node's mirror image) and folds it onto the half
grid: :func:`compliance_half_grid`.

Both readers raise :class:`~pistones.models.params.ParameterError` with one line naming
the file and what is wrong; they cache by file name, size and modification time.
"""
from __future__ import annotations

import functools
import math
import os

import numpy as np

__all__ = ["read_profile_csv", "read_compliance_npz", "compliance_half_grid", "spread_compliance",
           "PROFILE_COLUMNS"]

PROFILE_COLUMNS = ("y", "drop", "ovality")


def _error(msg):
    from pistones.models.params import ParameterError

    return ParameterError(msg)


def _stat(path):
    try:
        st = os.stat(path)
    except OSError as exc:
        raise _error(f"cannot read {path!r}: {exc.strerror}") from None
    return st.st_size, st.st_mtime_ns


def read_profile_csv(path, skirt_length):
    """The profile table ``(y, drop, ovality)`` (three float arrays, m) of a profile CSV.

    Parameters
    ----------
    path : str
        The CSV file (module docstring).
    skirt_length : float
        ``piston.skirt_length`` (m): the table must cover ``0 .. skirt_length``.
    """
    size, mtime = _stat(path)
    return _read_profile(str(path), float(skirt_length), size, mtime)


@functools.lru_cache(maxsize=16)
def _read_profile(path, skirt_length, size, mtime):
    name = os.path.basename(path)
    try:
        with open(path, encoding="utf-8") as fh:
            lines = fh.read().splitlines()
    except OSError as exc:
        raise _error(f"cannot read profile file {path!r}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise _error(f"profile file {path!r} is not UTF-8 text") from None
    rows = []
    header = None
    for no, raw in enumerate(lines, 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        cells = [c.strip() for c in line.split(",")]
        if header is None:
            header = tuple(c.lower() for c in cells)
            if header not in (PROFILE_COLUMNS[:2], PROFILE_COLUMNS):
                raise _error(f"profile file {name}: line {no}: the header must be 'y,drop' or 'y,drop,ovality', "
                             f"got {line!r}")
            continue
        if len(cells) != len(header):
            raise _error(f"profile file {name}: line {no}: {len(cells)} values, the header names {len(header)}")
        try:
            vals = [float(c) for c in cells]
        except ValueError:
            raise _error(f"profile file {name}: line {no}: not a number in {line!r}") from None
        if not all(math.isfinite(v) for v in vals):
            raise _error(f"profile file {name}: line {no}: values must be finite")
        rows.append(vals + [0.0] * (3 - len(vals)))
    if header is None or len(rows) < 2:
        raise _error(f"profile file {name}: needs a header and at least two rows")
    tab = np.array(rows)
    y = tab[:, 0]
    bad = np.flatnonzero(np.diff(y) <= 0)
    if bad.size:
        k = int(bad[0])
        raise _error(f"profile file {name}: axial positions out of order (y = {y[k]:g} m then {y[k + 1]:g} m); "
                     f"they must increase strictly")
    tol = 1e-9 * skirt_length
    if y[0] > tol or y[-1] < skirt_length - tol:
        raise _error(f"profile file {name}: covers y = {y[0]:g} .. {y[-1]:g} m, must cover the skirt 0 .. "
                     f"{skirt_length:g} m")
    if np.any(np.abs(tab[:, 1:]) > 1e-3):
        raise _error(f"profile file {name}: a drop or ovality beyond 1 mm (values are in m)")
    out = (np.ascontiguousarray(y), np.ascontiguousarray(tab[:, 1]), np.ascontiguousarray(tab[:, 2]))
    for a in out:
        a.setflags(write=False)
    return out


def read_compliance_npz(path, n_circ, n_axial):
    """The compliance matrix ``C`` (m/Pa) of a compliance file, checked against the film grid."""
    size, mtime = _stat(path)
    return _read_compliance(str(path), int(n_circ), int(n_axial), size, mtime)


@functools.lru_cache(maxsize=4)
def _read_compliance(path, n_circ, n_axial, size, mtime):
    name = os.path.basename(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            keys = set(z.files)
            if not {"C", "n_circ", "n_axial"} <= keys:
                raise _error(f"compliance file {name}: needs arrays C, n_circ and n_axial, has {sorted(keys)}")
            c = np.array(z["C"], dtype=float)
            gc, ga = int(z["n_circ"]), int(z["n_axial"])
    except (OSError, ValueError) as exc:
        if isinstance(exc, type(_error(""))):
            raise
        raise _error(f"cannot read compliance file {path!r}: {exc}") from None
    if (gc, ga) != (n_circ, n_axial):
        raise _error(f"compliance file {name}: made for a {gc} x {ga} film grid, the parameter set's is "
                     f"lube.n_circ x lube.n_axial = {n_circ} x {n_axial}")
    n = (n_circ + 1) * (n_axial + 1)
    if c.shape != (n, n):
        raise _error(f"compliance file {name}: C has shape {c.shape}, the {n_circ} x {n_axial} grid needs ({n}, {n})")
    if not np.all(np.isfinite(c)) or np.any(np.diag(c) <= 0):
        raise _error(f"compliance file {name}: C must be finite with a positive diagonal")
    c.setflags(write=False)
    return c


#: how far a compliance matrix may be from mirror-symmetric about the side's axis (relative to its largest entry)
MIRROR_TOL = 1e-6


def compliance_half_grid(C, n_circ, n_axial, name="compliance matrix"):
    """The stiffness ``G = C_h^-1`` (Pa/m) of a whole side's compliance ``C`` folded onto its half grid.

    The half grid is the side's columns ``i = 0 .. m`` (``m = n_circ / 2``, column ``m`` the axis), nodes
    row-major ``i (n_axial + 1) + j`` as the file's. With the pressure mirror-symmetric, a node ``b`` off the
    axis carries its mirror image's pressure too: ``C_h[a, b] = C[a, b] + C[a, s(b)]`` (``C[a, b]`` on the axis),
    so that ``delta_h = C_h p_h`` is the whole side's ``delta = C p``. Raises
    :class:`~pistones.models.params.ParameterError` (one line naming ``name``) when ``C`` is not mirror-symmetric
    to :data:`MIRROR_TOL` of its largest entry or ``C_h`` is singular or has a non-positive inverse diagonal.
    """
    C = np.asarray(C, dtype=float)
    n1, ny1 = n_circ + 1, n_axial + 1
    m = n_circ // 2
    idx = np.arange(n1 * ny1).reshape(n1, ny1)
    mirror = idx[::-1, :].ravel()
    big = float(np.abs(C).max())
    asym = float(np.abs(C - C[np.ix_(mirror, mirror)]).max())
    if not asym <= MIRROR_TOL * big:
        raise _error(f"{name}: not mirror-symmetric about the side's axis (largest difference {asym:.3g} of "
                     f"{big:.3g} m/Pa); the wet run's half grid needs C[s(a), s(b)] = C[a, b]")
    half = idx[:m + 1, :].ravel()
    ch = C[np.ix_(half, half)].copy()
    off = idx[:m, :].ravel()
    ch[:, :off.size] += C[np.ix_(half, mirror[off])]
    cond = np.linalg.cond(ch)
    if not cond < 1e12:
        raise _error(f"{name}: the matrix folded onto the half grid is singular (condition number {cond:.3g})")
    G = np.linalg.inv(ch)
    if not np.all(np.diag(G) > 0.0):
        raise _error(f"{name}: its inverse on the half grid has a non-positive diagonal (not a wall's compliance)")
    return np.ascontiguousarray(G)


def spread_compliance(params, length, share):
    """An illustrative whole-side compliance (m/Pa) on ``lube.n_circ x lube.n_axial``: the Winkler wall with a share
    of its compliance spread over the neighbours (not an FE model; docs/lubrication.md s.11.3.5).

    ``C = (1/k) [(1 - share) I + share N]``, ``k = lube.skirt_stiffness``, ``N`` a Gaussian of the nodes' distance
    on the developed side (``exp(-d^2 / (2 length^2))``) with each row scaled to sum to 1. So a uniform pressure
    deflects the wall by ``p / k`` as the Winkler wall does (``k``'s estimate ``E t / R^2`` is that load's), and a
    load on one node spreads over about ``length`` (a cylindrical shell's bending decay length is
    ``sqrt(R t) / (3 (1 - nu^2))^(1/4)``). ``C`` is mirror-symmetric and positive definite (its eigenvalues lie in
    ``((1 - share)/k, 1/k]``: the row-scaled Gaussian is similar to a positive definite matrix and stochastic).
    """
    if not (length > 0.0 and math.isfinite(length)):
        raise _error(f"spread length = {length!r}: must be finite and > 0 m")
    if not 0.0 <= share < 1.0:
        raise _error(f"spread share = {share!r}: must lie in [0, 1)")
    lube = params.lube
    n1, ny1 = lube.n_circ + 1, lube.n_axial + 1
    dx = 0.5 * params.engine.bore * math.radians(lube.arc_deg) / lube.n_circ
    dy = params.piston.skirt_length / lube.n_axial
    i, j = np.divmod(np.arange(n1 * ny1), ny1)
    d2 = ((i[:, None] - i[None, :]) * dx) ** 2 + ((j[:, None] - j[None, :]) * dy) ** 2
    g = np.exp(-d2 / (2.0 * length * length))
    g /= g.sum(axis=1, keepdims=True)
    return ((1.0 - share) * np.eye(n1 * ny1) + share * g) / lube.skirt_stiffness
