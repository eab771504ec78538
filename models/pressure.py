"""Cylinder pressure: the Wiebe first-law model or a measured trace, and the gas force (docs/model.md s.2).

Pressure: a single-zone first-law model with a Wiebe heat release, integrated in crank
angle from IVC = BDC (-180 deg) to EVO = BDC (+180 deg)::

    dp/dtheta = (gamma - 1)/V dQ/dtheta - gamma p/V dV/dtheta
    Q = Q_in (1 - exp(-a_w ((theta - theta_s)/dtheta_b)^m_w)),   theta >= theta_s
    V = V_c + A_p (r + l - x_pin),  V_c = V_d/(CR - 1)

and ``p = p_ivc`` over exhaust and intake. Either that or a measured trace is turned
into a :class:`PressureTable`: pressure and its crank-angle derivative on a uniform grid,
evaluated by cubic Hermite interpolation (C1, so an adaptive integrator sees no kinks
between nodes). The table's domain is ``[theta_b - 720, theta_b]`` deg where ``theta_b`` is
its one discontinuity (EVO at 180 deg for the Wiebe model, 720 deg for a periodic trace):
integrators split each cycle there.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from pistones.models.kinematics import slider_crank
from pistones.models.params import Engine, Gas, ParameterError

#: node spacing of the tabulated pressure (deg); Hermite error ~ h^4 p''''/384 is
#: far below the integrator tolerance at this spacing.
TABLE_STEP_DEG = 0.05


def cylinder_volume(theta, engine: Engine, gas: Gas):
    """Cylinder volume V(theta) (m^3) and dV/dtheta (m^3/rad)."""
    r, l = engine.crank_radius, engine.conrod
    ap = engine.piston_area
    vd = ap * engine.stroke
    vc = vd / (gas.compression_ratio - 1.0)
    x, dx, _, _ = slider_crank(theta, 1.0, r, l)       # with omega = 1, dx is dx/dtheta
    return vc + ap * (r + l - x), -ap * dx


# --------------------------------------------------------------------------- pressure table

@dataclass(frozen=True)
class PressureTable:
    """Cylinder pressure on a uniform crank-angle grid, with its derivative.

    Attributes
    ----------
    theta0_deg : float
        First node (deg); nodes are ``theta0_deg + k * step_deg``, ``k = 0..n-1``, covering
        720 deg. ``theta0_deg + 720`` is the table's single discontinuity ``theta_b``.
    step_deg : float
    p : ndarray, shape (n,)
        Pressure (Pa).
    dp : ndarray, shape (n,)
        dp/dtheta (Pa/deg).
    source : str
        ``"wiebe"`` or the CSV file name.
    """

    theta0_deg: float
    step_deg: float
    p: np.ndarray
    dp: np.ndarray
    source: str

    @property
    def theta_break_deg(self) -> float:
        """Crank angle of the table's one discontinuity (deg), ``theta0_deg + 720``; integrators split each cycle there."""
        return self.theta0_deg + 720.0

    def __call__(self, theta_deg):
        """Pressure (Pa) at crank angles in the table's domain (deg, array or scalar)."""
        return hermite_eval(np.asarray(theta_deg, dtype=float), self.theta0_deg, self.step_deg, self.p, self.dp)

    def at_cycle_angle(self, theta_deg):
        """Pressure (Pa) at any crank angle (deg), wrapped into the cycle (right limit at the discontinuity)."""
        th = np.asarray(theta_deg, dtype=float) % 720.0
        th = np.where(th >= self.theta_break_deg, th - 720.0, th)
        th = np.where(th < self.theta0_deg, th + 720.0, th)
        return self(th)

    def peak(self) -> tuple[float, float]:
        """Peak pressure (Pa) and its crank angle (deg, in the table's domain), refined."""
        k = int(np.argmax(self.p))
        lo = self.theta0_deg + max(k - 1, 0) * self.step_deg
        hi = self.theta0_deg + min(k + 1, len(self.p) - 1) * self.step_deg
        fine = np.linspace(lo, hi, 2001)
        vals = self(fine)
        j = int(np.argmax(vals))
        return float(vals[j]), float(fine[j])


def hermite_scalar(theta_deg, theta0, step, p, dp):
    """Cubic Hermite interpolation of a uniform table at one angle (numba-compilable).

    Outside the table the end intervals are extrapolated (callers stay inside).
    """
    u = (theta_deg - theta0) / step
    n = p.shape[0]
    k = int(math.floor(u))
    k = min(max(k, 0), n - 2)
    s = u - k
    s2 = s * s
    s3 = s2 * s
    return ((2.0 * s3 - 3.0 * s2 + 1.0) * p[k] + (s3 - 2.0 * s2 + s) * step * dp[k]
            + (-2.0 * s3 + 3.0 * s2) * p[k + 1] + (s3 - s2) * step * dp[k + 1])


_hermite_scalar_jit = numba.njit(cache=True)(hermite_scalar)


@numba.njit(cache=True)
def _hermite_many(theta_deg, theta0, step, p, dp):
    out = np.empty(theta_deg.shape[0])
    for i in range(theta_deg.shape[0]):
        out[i] = _hermite_scalar_jit(theta_deg[i], theta0, step, p, dp)
    return out


def hermite_eval(theta_deg, theta0, step, p, dp):
    """:func:`hermite_scalar` over an array of angles (deg); returns the same shape."""
    th = np.asarray(theta_deg, dtype=float)
    return _hermite_many(th.ravel(), float(theta0), float(step), p, dp).reshape(th.shape)


def wiebe_heat_rate(theta_deg, gas: Gas):
    """dQ/dtheta (J/deg) of the Wiebe law."""
    x = (theta_deg - gas.theta_start) / gas.theta_duration
    if x <= 0.0:
        return 0.0
    a, m = gas.wiebe_a, gas.wiebe_m
    return gas.q_in * a * m * x ** (m - 1.0) * math.exp(-a * x**m) / gas.theta_duration


def wiebe_pressure(engine: Engine, gas: Gas, step_deg: float = TABLE_STEP_DEG) -> PressureTable:
    """Tabulate the single-zone Wiebe pressure over one cycle (docs/model.md s.2).

    The closed part (-180..180 deg) is integrated with scipy's DOP853 at rtol 1e-11 and
    read from its dense output; exhaust and intake (180..540 deg) hold ``p_ivc``.
    The table runs from -540 deg (= 180 deg, just after EVO) to 180 deg (EVO).
    """
    deg = math.pi / 180.0

    def rhs(th, y):
        v, dv = cylinder_volume(th * deg, engine, gas)
        dv = dv * deg                                   # per degree
        dq = wiebe_heat_rate(th, gas)
        return [(gas.gamma - 1.0) / v * dq - gas.gamma * y[0] / v * dv]

    sol = solve_ivp(rhs, (-180.0, 180.0), [gas.p_ivc], method="DOP853", rtol=1e-11, atol=1e-6,
                    dense_output=True)
    if not sol.success:  # pragma: no cover - scipy failure is reported, not hidden
        raise RuntimeError(f"gas model integration failed: {sol.message}")
    n = int(round(720.0 / step_deg)) + 1
    theta = -540.0 + step_deg * np.arange(n)
    p = np.full(n, gas.p_ivc)
    dp = np.zeros(n)
    closed = theta >= -180.0
    pc = sol.sol(theta[closed])[0]
    p[closed] = pc
    dp[closed] = [rhs(t, [q])[0] for t, q in zip(theta[closed], pc)]
    return PressureTable(-540.0, step_deg, p, dp, "wiebe")


#: largest plausible cylinder pressure in a trace (Pa): 1000 bar, four times the peak of a
#: heavily loaded production diesel (~250 bar); an input check on files, not a model parameter,
#: so that a corrupt or mis-scaled trace is refused instead of run into NaNs
TRACE_MAX_PA = 1e8


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_pressure_csv(path: str | Path, step_deg: float = TABLE_STEP_DEG) -> PressureTable:
    """A measured trace: CSV rows ``crank angle (deg), pressure (Pa)`` covering 0-720 deg.

    An optional header line is skipped. Angles must increase strictly and the values be
    finite, positive and at most :data:`TRACE_MAX_PA`. The trace is treated as periodic over 720 deg and fitted with a
    cubic spline (periodic where the end values agree, natural otherwise).
    """
    from pistones.models.params import MAX_TRACE_BYTES, read_input_bytes

    path = Path(path)
    # a regular file of at most MAX_TRACE_BYTES: no /dev/urandom, FIFO or 10-million-row trace
    data = read_input_bytes(path, "pressure trace", MAX_TRACE_BYTES)
    try:
        lines = data.decode("utf-8").splitlines()
    except UnicodeDecodeError:
        raise ParameterError(f"pressure trace {str(path)[:200]!r} is not UTF-8 text (a binary file?)") from None
    rows = []
    for i, line in enumerate(lines, 1):
        if not line.strip():
            continue
        cells = [c.strip() for c in line.replace(";", ",").split(",")]
        if len(cells) != 2:
            # exactly two columns: a third one is not silently dropped (which column is the pressure?);
            # the line itself is not quoted (any file's first line would be shown: /etc/passwd)
            raise ParameterError(f"{path.name} line {i}: expected 2 columns 'crank angle deg, pressure Pa', "
                                 f"got {len(cells)}")
        try:
            rows.append((float(cells[0]), float(cells[1])))
        except ValueError:
            if rows or i > 1:
                bad = next(c for c in cells if not _is_float(c))
                raise ParameterError(f"{path.name} line {i}: not a number: {bad[:40]!r}") from None
            continue  # header
    if len(rows) < 4:
        raise ParameterError(f"{path.name}: needs at least 4 rows of 'crank angle deg, pressure Pa'")
    th, pr = np.array(rows).T
    bad = ~np.isfinite(th) | ~np.isfinite(pr)
    if bad.any():
        i = int(np.argmax(bad))
        raise ParameterError(f"{path.name}: non-finite value at angle {float(th[i])!r}, pressure {float(pr[i])!r}")
    if np.any(np.diff(th) <= 0):
        i = int(np.argmax(np.diff(th) <= 0)) + 1
        raise ParameterError(f"{path.name}: crank angles must increase; {float(th[i])!r} follows {float(th[i-1])!r}")
    if th[0] > 1e-9 or th[-1] < 720.0 - 1e-9:
        raise ParameterError(f"{path.name}: trace must cover 0-720 deg (covers {float(th[0])!r}-{float(th[-1])!r})")
    if np.any(pr <= 0):
        i = int(np.argmax(pr <= 0))
        raise ParameterError(f"{path.name}: pressure {float(pr[i])!r} Pa at {float(th[i])!r} deg must be > 0")
    if np.any(pr > TRACE_MAX_PA):
        i = int(np.argmax(pr > TRACE_MAX_PA))
        raise ParameterError(f"{path.name}: pressure {float(pr[i]):.4g} Pa at {float(th[i])!r} deg is implausible, "
                             f"must be <= {TRACE_MAX_PA:g} Pa (1000 bar; a trace in Pa is expected)")
    bc = "periodic" if (th[-1] - th[0] == 720.0 and pr[0] == pr[-1]) else "natural"
    spline = CubicSpline(th, pr, bc_type=bc)
    n = int(round(720.0 / step_deg)) + 1
    nodes = step_deg * np.arange(n)
    return PressureTable(0.0, step_deg, spline(nodes), spline(nodes, 1), path.name)


def gas_force(p, engine: Engine, gas: Gas):
    """F_G = (p - p_ref) pi B^2/4 (N), acting down on the crown."""
    return (p - gas.p_ref) * engine.piston_area


@functools.lru_cache(maxsize=16)
def _wiebe_cached(engine: Engine, gas: Gas) -> PressureTable:
    return wiebe_pressure(engine, gas)


def pressure_table(params, pressure: PressureTable | None = None) -> PressureTable:
    """The run's pressure: a given measured table, else the Wiebe model of ``params`` (cached per engine and gas)."""
    return pressure if pressure is not None else _wiebe_cached(params.engine, params.gas)
