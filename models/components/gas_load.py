"""GasLoad: the gas force on the crown, along the cylinder axis through the pin (docs/model.md s.2).

``F_G = (p(theta) - p_ref) pi B^2/4`` downwards, ``theta = omega t``. The pressure comes from
a :class:`~pistones.models.pressure.PressureTable` (Wiebe model or a measured trace): cubic
Hermite pieces on the table's uniform nodes.

How the table gets into C++. An Exudyn symbolic user function cannot index an array with a
symbolic index, and a Python load function costs a Python call per residual evaluation
(measured: several times the cost of the whole C++ residual). So the table is recorded as a
symbolic expression: a balanced binary tree of ``IfThenElse`` comparisons on the crank angle
whose leaves are the Hermite cubics of the table's intervals in Horner form (adjacent
constant intervals, e.g. the exhaust and intake strokes of the Wiebe model, are merged into
one leaf). ``IfThenElse`` evaluates only the taken branch, so one evaluation costs about
``log2(n)`` comparisons plus one cubic (13 levels for the 7200 intervals of the default
table). The leaves use the table's own nodes and slopes, so the expression *is* the table's
interpolant (tests/models/test_components.py checks it to 1e-9 relative).
"""
from __future__ import annotations

import math

import exudyn as exu
import exudyn.itemInterface as ii
import numpy as np

from pistones.models.components.base import Component

esym = exu.symbolic
RAD2DEG = 180.0 / math.pi


def hermite_pieces(table):
    """Interval starts (deg) and Horner coefficients of the table's Hermite cubics.

    Returns
    -------
    starts : ndarray, shape (n,)
        Start angle of each piece (deg); piece ``i`` covers ``[starts[i], starts[i+1])``.
    coef : ndarray, shape (n, 4)
        ``p = c0 + s (c1 + s (c2 + s c3))``, ``s = (theta - start)/step`` (Pa).
    """
    h = table.step_deg
    p0, p1 = table.p[:-1], table.p[1:]
    d0, d1 = h * table.dp[:-1], h * table.dp[1:]
    coef = np.column_stack([p0, d0, 3.0 * (p1 - p0) - 2.0 * d0 - d1, 2.0 * (p0 - p1) + d0 + d1])
    starts = table.theta0_deg + h * np.arange(len(p0))
    # merge runs of identical constant pieces (one leaf for the whole gas-exchange part)
    const = np.all(coef[:, 1:] == 0.0, axis=1)
    keep = np.ones(len(starts), dtype=bool)
    keep[1:] = ~(const[1:] & const[:-1] & (coef[1:, 0] == coef[:-1, 0]))
    return starts[keep], coef[keep]


def pressure_expression(theta_deg, table):
    """Symbolic ``p(theta)`` (Pa) for a symbolic absolute crank angle ``theta_deg`` (deg)."""
    th0 = float(table.theta0_deg)
    th = esym.mod(theta_deg - th0, 720.0) + th0          # into the table's 720-deg domain
    starts, coef = hermite_pieces(table)
    step = float(table.step_deg)

    def leaf(i):
        c0, c1, c2, c3 = (float(v) for v in coef[i])
        if c1 == c2 == c3 == 0.0:
            return esym.Real(c0)
        s = (th - float(starts[i])) / step
        return c0 + s * (c1 + s * (c2 + s * c3))

    def tree(lo, hi):                                      # pieces lo..hi-1
        if hi - lo == 1:
            return leaf(lo)
        mid = (lo + hi) // 2
        return esym.IfThenElse(th < float(starts[mid]), tree(lo, mid), tree(mid, hi))

    return tree(0, len(starts))


class GasLoad(Component):
    """Gas force on the pin marker of the piston.

    Parameters
    ----------
    mbs, marker : MainSystem, position marker (the pin)
    params : Params
        ``engine.omega``, ``engine.piston_area``, ``gas.p_ref``.
    table : PressureTable

    Attributes
    ----------
    load : LoadIndex
        A ``LoadForceVector`` ``[-F_G, 0, 0]`` (a ``SensorLoad`` on it reads ``-F_G``), or
        ``[-F_G, k F_G + c, 0]`` once a lateral load has been folded in (:meth:`fold_lateral`).
    marker : MarkerIndex
    """

    def __init__(self, mbs, marker, params, table):
        super().__init__()
        self.table = table
        self.marker = marker
        self.omega = params.engine.omega
        self.area = params.engine.piston_area
        self.p_ref = params.gas.p_ref
        gas = self

        def load(mbs, t, loadVector):
            return [-gas.force_expression(t), 0.0, 0.0]

        uf = self.symbolic(mbs, load, "loadVectorUserFunction", "LoadForceVector")
        self.load = mbs.AddLoad(ii.LoadForceVector(markerNumber=marker, loadVectorUserFunction=uf))

    def force_expression(self, t):
        """Symbolic ``F_G(t)`` (N, positive downwards) for a symbolic time ``t``."""
        p = pressure_expression(self.omega * RAD2DEG * t, self.table)
        return (p - self.p_ref) * self.area

    def force_at(self, t):
        """``F_G(t)`` (N) on an array of times (s): the same table interpolant, in numpy (read-out)."""
        return (self.table.at_cycle_angle(np.asarray(t) * self.omega * RAD2DEG) - self.p_ref) * self.area

    def fold_lateral(self, mbs, lateral) -> None:
        """Add a lateral force ``k(t) F_G(t) + c(t)`` on the same marker to this load.

        ``lateral(t)`` returns the symbolic ``(k, c)``. Used by the reduced
        :class:`~pistones.models.components.crank_drive.CrankDrive`, whose side force is
        ``tan(phi) (F_G + ...)``: one load whose vector is ``[[-1, 0], [k, c], [0, 0]] [F_G, 1]``
        evaluates the pressure tree once per residual instead of once per load (a symbolic
        expression used twice is evaluated twice; a matrix-vector product evaluates each
        operand once).
        """
        gas = self

        def load(mbs, t, loadVector):
            k, c = lateral(t)
            return esym.Matrix([[-1.0, 0.0], [k, c], [0.0, 0.0]]) * esym.Vector([gas.force_expression(t), 1.0])

        uf = self.symbolic(mbs, load, "loadVectorUserFunction", "LoadForceVector")
        mbs.SetLoadParameter(self.load, "loadVectorUserFunction", uf)
