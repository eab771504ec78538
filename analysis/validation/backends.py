"""Exudyn backend vs the direct ODE on identical inputs (issue 3, docs/model.md s.11).

The model is a lightly damped impact oscillator: two correct integrations agree closely
only over the first power stroke and drift apart after it. So the comparison has two parts:

- trajectories over the first power stroke, 0-180 deg of cycle 1: ``max |de_t|``,
  ``max |de_b|`` (and gamma, contact forces) on the common output grid;
- per-cycle statistics over the later cycles: for each metric, the mean and spread over
  cycles of each backend, their difference, whether the difference lies within the
  cycle-to-cycle scatter (|mean difference| <= the larger of the two standard deviations),
  and Welch's test of equal means; :func:`statistics_agree` applies it to all metrics at
  once with the Holm rule (family error ``alpha``), so that eight metrics compared together
  do not fail by chance eight times as often as one.

:func:`rod_inertia_side_force` is the independent check of the rigid-rod linkage: the
side-force change that a rod's mass and inertia cause, from the slider-crank kinematics alone.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from pistones.models.params import ParameterError, Params

#: acceptance of issue 3: max |de_t|, |de_b| over 0-180 deg of the first cycle (m)
TRAJECTORY_TOL = 0.1e-6
#: the component model's GA step (deg) that meets TRAJECTORY_TOL (docs/exudyn.md: error ~ step^2)
ACCEPT_STEP_DEG = 0.005

#: a design whose pendulum swings (issue 13): the pendulum-swing part of the rod load
#: ``m_t L_t (sin(gamma) gamma'' + cos(gamma) gamma'^2)`` reaches tens of newtons here
SWINGING_DESIGN = {"nes.mass_ratio": 20.0, "nes.k_t": 10.0, "nes.c_t": 0.005}
#: the Exudyn formulation the validation runs by default: the minimal-coordinate model with
#: DOPRI5 at ``solver.rtol``/``atol`` (docs/exudyn.md); "components" runs the component scripts
DEFAULT_FORMULATION = "minimal"

TRAJECTORY_VARIABLES = ("e_t", "e_b", "gamma", "f_A", "f_B", "f_C", "f_D", "F_side")
STAT_METRICS = ("et_acc_max", "et_acc_min", "eb_acc_max", "eb_acc_min", "noi_top", "noi_bottom", "et_ts", "et_ats")


@dataclass(frozen=True)
class Comparison:
    """Result of :func:`compare`.

    Attributes
    ----------
    nes : bool
    window_deg : tuple
        Crank-angle window of the trajectory comparison (deg of cycle 1).
    max_abs_diff : dict
        ``{variable: max |exudyn - ode|}`` over the window (SI units).
    stats : dict
        ``{metric: {"ode_mean", "ode_std", "exudyn_mean", "exudyn_std", "diff", "within_scatter"}}``
        over the cycles compared (empty for a one-cycle run).
    wall_s : dict
        ``{"ode": s, "exudyn": s}``: solve times of each backend.
    ode, exudyn : SimulationResult
    """

    nes: bool
    window_deg: tuple
    max_abs_diff: dict
    stats: dict
    wall_s: dict
    ode: object = field(repr=False)
    exudyn: object = field(repr=False)

    @property
    def passed(self) -> bool:
        """Acceptance: ``max |de_t|, |de_b| <= 0.1 um`` over the window."""
        return max(self.max_abs_diff["e_t"], self.max_abs_diff["e_b"]) <= TRAJECTORY_TOL

    def table(self) -> dict:
        """JSON-ready summary."""
        return {"nes": self.nes, "window_deg": list(self.window_deg),
                "max_abs_diff": self.max_abs_diff, "tolerance_m": TRAJECTORY_TOL, "passed": self.passed,
                "cycle_statistics": self.stats, "wall_s": self.wall_s}


def trajectory_differences(ode_hist, exu_hist, window_deg=(0.0, 180.0), variables=TRAJECTORY_VARIABLES) -> dict:
    """``max |exudyn - ode|`` of each variable over a window of absolute crank angle (deg).

    Both histories must share the output grid (same ``run.output_step_deg``); samples are
    matched by crank angle.
    """
    lo, hi = window_deg
    a = ode_hist.sel(crank_angle_deg=slice(lo - 1e-9, hi + 1e-9))
    b = exu_hist.sel(crank_angle_deg=slice(lo - 1e-9, hi + 1e-9))
    ia = np.rint(a["crank_angle_deg"].values * 1e6).astype(np.int64)
    ib = np.rint(b["crank_angle_deg"].values * 1e6).astype(np.int64)
    common, ja, jb = np.intersect1d(ia, ib, return_indices=True)
    if common.size == 0:
        raise ValueError("the two histories share no output samples in the window")
    return {v: float(np.max(np.abs(b[v].values[jb] - a[v].values[ja]))) for v in variables
            if v in a and v in b}


#: family error rate of :func:`statistics_agree`: the chance that two samples of one
#: stationary process fail the eight-metric comparison together (Holm rule)
FAMILY_ALPHA = 1e-3


def welch_p_value(va: np.ndarray, vb: np.ndarray) -> float:
    """Two-sided p-value of Welch's t-test of equal means (1 or 0 when both samples are constant)."""
    from scipy import stats

    if va.std() == 0 and vb.std() == 0:
        return 1.0 if va.mean() == vb.mean() else 0.0
    return float(stats.ttest_ind(va, vb, equal_var=False).pvalue)


def holm_rejections(p_values: dict, alpha: float = FAMILY_ALPHA) -> set:
    """Keys whose hypothesis of equal means the Holm step-down rule rejects at family error ``alpha``.

    Sorted p-values ``p_(1) <= ... <= p_(m)``; ``p_(i)`` is rejected while
    ``p_(j) <= alpha / (m - j + 1)`` for every ``j <= i`` (Holm 1979). It controls the chance
    of any false rejection among the ``m`` metrics at ``alpha``; "no rejection" is the same
    decision as Bonferroni's ``min p > alpha / m``.
    """
    order = sorted(p_values, key=p_values.get)
    out = set()
    for j, key in enumerate(order):
        if p_values[key] > alpha / (len(order) - j):
            break
        out.add(key)
    return out


def statistics_agree(stats: dict, alpha: float = FAMILY_ALPHA) -> tuple[bool, set]:
    """Whether the per-cycle statistics of :func:`cycle_statistics_comparison` agree, all metrics at once.

    Returns ``(agree, rejected)``: Welch's test per metric, Holm's rule over the metrics at
    family error ``alpha``. Meaningful for stationary samples of enough cycles (tens): the
    default evaluation window of ``run.stat_cycles = 40`` after a transient of 20 cycles.
    """
    rejected = holm_rejections({k: s["p_value"] for k, s in stats.items()}, alpha)
    return not rejected, rejected


def cycle_statistics_comparison(ode_res, exu_res, first_cycle: int = 2, metrics=STAT_METRICS) -> dict:
    """Mean and spread of per-cycle metrics of both backends over cycles ``>= first_cycle``.

    Besides the means and sample standard deviations: ``std_error`` of the mean difference,
    ``sqrt(s_ode^2/n_ode + s_exu^2/n_exu)``, ``z = diff / std_error`` and Welch's two-sided
    ``p_value`` of equal means (one metric; for all of them at once use
    :func:`statistics_agree`).
    """
    out = {}
    for key in metrics:
        va = ode_res.cycle_metrics[key].sel(cycle=slice(first_cycle, None)).values
        vb = exu_res.cycle_metrics[key].sel(cycle=slice(first_cycle, None)).values
        va, vb = va[np.isfinite(va)], vb[np.isfinite(vb)]
        if va.size < 2 or vb.size < 2:
            continue
        sa, sb = float(va.std(ddof=1)), float(vb.std(ddof=1))
        diff = float(vb.mean() - va.mean())
        se = math.sqrt(sa**2 / va.size + sb**2 / vb.size)
        out[key] = {"ode_mean": float(va.mean()), "ode_std": sa, "exudyn_mean": float(vb.mean()),
                    "exudyn_std": sb, "diff": diff, "within_scatter": bool(abs(diff) <= max(sa, sb)),
                    "n": [int(va.size), int(vb.size)], "std_error": se,
                    "z": float(diff / se) if se > 0 else (0.0 if diff == 0 else math.inf),
                    "p_value": welch_p_value(va, vb)}
    return out


def tight(params: Params) -> Params:
    """The tight tolerances of the acceptance test: rtol 1e-10, atol 1e-14 m.

    The direct ODE and the minimal-coordinate Exudyn model (DOPRI5) both integrate to them;
    the component model's fixed GA step comes from ``exudyn_step`` instead.
    """
    return params.with_values({"solver.rtol": 1e-10, "solver.atol": 1e-14}, source="validation (tight)")


#: values of ``Model.built_parameters`` the direct ODE takes over from an edited script
SCRIPT_VALUES = ("piston.m_pis", "piston.i_pis", "piston.m_pin", "nes.length", "nes.k_t", "nes.c_t")


def ode_params_for_script(params: Params, info: dict, name: str) -> tuple[Params, dict]:
    """The parameter set with the values an edited script built, for the direct ODE.

    ``info`` is the script's ``describe_model`` record. The piston's and pin's masses, the
    piston's inertia, the pendulum's mass (as ``nes.mass_ratio``), length and torsion
    coupling, and the corner heights (as ``piston.a`` and ``piston.skirt_length``) are taken
    from what the script built. Returns ``(params, changed)``, ``changed`` the
    ``{key: value}`` that differ from ``params``. What the direct ODE cannot represent is
    refused with a ParameterError (exit status 2) naming the script: more than one
    pendulum, a rigid body not listed as a pendulum, a torsion coupling attached to no
    pendulum, a rod linkage other than the reduced massless rod, contacts other than the
    corners A-D, or corners of one end at different heights.
    """
    built = info.get("built", {})
    problems = []
    if info.get("pendulums", 0) > 1:
        problems.append(f"{info['pendulums']} pendulums ({info['label']}); the direct ODE has at most one")
    if info.get("warnings"):
        problems.append("a rigid body not listed in pendulums=[...]")
    if any(k.startswith("spring") for k in built):
        problems.append("a torsion coupling attached to no listed pendulum")
    if info.get("linkage", "reduced") != "reduced":
        problems.append(f"the {info['linkage']!r} rod linkage; the direct ODE has the reduced massless rod")
    extra = sorted(set(info.get("contacts", [])) - set("ABCD"))
    if extra:
        problems.append(f"contacts {', '.join(extra)} besides the corners A-D")
    h = {k: built.get(f"contact.{k}.height") for k in "ABCD"}
    over = {k: built[k] for k in SCRIPT_VALUES if k in built}
    if None not in h.values():
        if not (math.isclose(h["A"], h["B"], rel_tol=1e-12, abs_tol=1e-15)
                and math.isclose(h["C"], h["D"], rel_tol=1e-12, abs_tol=1e-15)):
            problems.append(f"skirt corners at different heights (A {h['A']:g}, B {h['B']:g}, C {h['C']:g}, "
                            f"D {h['D']:g} m); the direct ODE has one top and one bottom edge")
        over["piston.a"], over["piston.skirt_length"] = h["A"], h["A"] - h["C"]
    if problems:
        raise ParameterError(f"model script {name} builds {problems[0]}: validate compares it with the direct "
                             f"ODE, which cannot represent that")
    if "nes.m_t" in built:
        m_pis = over.get("piston.m_pis", params.piston.m_pis)
        m_pin = over.get("piston.m_pin", params.piston.m_pin)
        over["nes.mass_ratio"] = 100.0 * built["nes.m_t"] / (m_pis + m_pin)
    current = params.to_dict()
    changed = {}
    for key, v in over.items():
        group, k = key.split(".")
        old = current[group][k]
        old = old["value"] if isinstance(old, dict) else old
        if not math.isclose(float(v), float(old), rel_tol=1e-9, abs_tol=0.0):
            changed[key] = float(v)
    return (params.with_values(changed, source=f"model script {name}") if changed else params), changed


def compare(params: Params, *, nes: bool, cycles: int = 1, window_deg=(0.0, 180.0), exudyn_step: float | None = None,
            model_script=None, pressure=None, build_kwargs=None, formulation: str = DEFAULT_FORMULATION,
            first_cycle: int = 2, ode_params: Params | None = None) -> Comparison:
    """Run both backends on identical inputs and compare them.

    Parameters
    ----------
    params : Params
        Used as given (wrap in :func:`tight` for the acceptance test).
    nes : bool
    cycles : int
        Cycles to run (per-cycle statistics use cycles ``first_cycle``..N).
    window_deg : (float, float)
        Trajectory window (deg of absolute crank angle).
    exudyn_step : float, optional
        GA step (deg) of the component model; default from ``params.solver.rtol``.
    formulation : {"minimal", "components"}
        The shipped Exudyn script to run when ``model_script`` is not given
        (``exudyn_backend.run_exudyn``'s ``formulation``).
    first_cycle : int
        First cycle of the per-cycle statistics (default 2: all but the first). A stationary
        comparison of the dry model leaves out its transient (e.g. ``cycles - 39`` for the
        default 40 evaluated cycles).
    ode_params : Params, optional
        The direct ODE's parameter set when it differs from the Exudyn model's (an edited
        script's built values, :func:`ode_params_for_script`); default ``params``.
    """
    from pistones.analysis.backends.exudyn.run import run_exudyn
    from pistones.analysis.backends.ode.run import simulate

    p = params.with_values({"run.cycles": cycles}, source="validation")
    p_ode = p if ode_params is None else ode_params.with_values({"run.cycles": cycles}, source="validation")
    ode_res = simulate(p_ode, nes=nes, store="all", pressure=pressure)
    # a one-cycle comparison only needs the window
    end = window_deg[1] + 1.0 if cycles == 1 else None
    exu_res = run_exudyn(p, nes=nes, store="all", step=exudyn_step, model_script=model_script, pressure=pressure,
                         build_kwargs=build_kwargs, end_deg=end, formulation=formulation)
    for r in (ode_res, exu_res):
        if not r.success:
            raise RuntimeError(f"{r.backend} backend failed: {r.message}")
    diffs = trajectory_differences(ode_res.history, exu_res.history, window_deg)
    stats = cycle_statistics_comparison(ode_res, exu_res, first_cycle) if cycles >= first_cycle + 1 else {}
    return Comparison(nes=nes, window_deg=tuple(window_deg), max_abs_diff=diffs, stats=stats,
                      wall_s={"ode": ode_res.solve_s, "exudyn": exu_res.solve_s}, ode=ode_res, exudyn=exu_res)



def rod_pin_force(theta, e_p, e_p_dot, e_p_ddot, F_G, params: Params, carried_mass: float, mass: float | None = None,
                  inertia: float | None = None, cg: float | None = None):
    """Lateral force (N, on the piston pin, + towards TS) of a rigid rod, from the pin's motion.

    An implementation of the rod's dynamics independent of Exudyn (the check of
    ``CrankDrive(kind="rigid_rod")``). Crank pin ``C = (r cos theta, -r sin theta)`` at
    constant speed, piston pin ``P = (x_P, e_p)`` with ``x_P = C_x + dx``, ``d = P - C =
    (dx, dy) = l (cos psi, sin psi)``. The piston's axial balance gives the axial pin force
    ``R_x = F_G + M (g + x_P'')``; the rod's moment balance about ``C``, with its CG ``lc``
    from ``C``, gives the lateral one::

        dx F_Py - dy R_x = lc u x m (g_vec - a_G) - I psi''     (2-D cross product)

    With ``mass = inertia = 0`` this is the exact massless linkage, ``R_x dy / dx``.

    Parameters
    ----------
    theta : ndarray
        Crank angle (rad).
    e_p, e_p_dot, e_p_ddot : ndarray or float
        Lateral pin displacement (m) and its rates.
    F_G : ndarray or float
        Gas force (N, + pushing the piston down).
    params : Params
    carried_mass : float
        Mass whose axial inertia the pin carries (kg; piston + pin for the 2-DOF model).
    mass, inertia, cg : float, optional
        Rod mass (kg), inertia about its CG (kg m^2), CG from the crank pin (m); default
        ``engine.rod_mass``, ``rod_inertia``, ``rod_cg``.
    """
    e = params.engine
    m = e.rod_mass if mass is None else mass
    i_g = e.rod_inertia if inertia is None else inertia
    lc = e.rod_cg if cg is None else cg
    r, l, om, g = e.crank_radius, e.conrod, e.omega, e.gravity
    theta = np.asarray(theta, dtype=float)
    s, c = np.sin(theta), np.cos(theta)
    cx_dd, cy, cy_d, cy_dd = -r * om**2 * c, -r * s, -r * om * c, r * om**2 * s
    dy, dy_d, dy_dd = e_p - cy, e_p_dot - cy_d, e_p_ddot - cy_dd
    dx = np.sqrt(l**2 - dy**2)
    dx_dd = -(dy_d**2 + dy * dy_dd) / dx - dy**2 * dy_d**2 / dx**3
    psi_dd = (dx * dy_dd - dy * dx_dd) / l**2
    xp_dd = cx_dd + dx_dd
    f = lc / l
    a_gx = cx_dd + f * (xp_dd - cx_dd)
    a_gy = cy_dd + f * (e_p_ddot - cy_dd)
    load_x, load_y = m * (-g - a_gx), -m * a_gy                      # m (g_vec - a_G)
    m_in = lc * (dx * load_y - dy * load_x) / l - i_g * psi_dd
    r_x = F_G + carried_mass * (g + xp_dd)
    return (m_in + dy * r_x) / dx


def rod_inertia_side_force(theta, params: Params, mass: float | None = None, inertia: float | None = None,
                           cg: float | None = None):
    """Side-force change (N) due to the rod's mass and inertia with the pin on the cylinder axis.

    :func:`rod_pin_force` with ``e_p = 0`` and no axial load: the part of the rigid rod's
    effect that follows from the slider-crank kinematics alone (the rest is the rod's
    effective lateral mass at the pin, ``~ m lc^2/l^2 + I/l^2``, times ``e_p''``).

    Parameters
    ----------
    theta : array_like
        Crank angle (rad, 0 = firing TDC).
    params : Params
        Engine geometry and speed; the rod defaults to ``engine.rod_mass``, ``rod_inertia``, ``rod_cg``.
    mass, inertia, cg : float, optional
        Overrides of the rod's mass (kg), inertia about its centre of gravity (kg m^2) and
        centre-of-gravity distance from the crank pin (m).
    """
    return rod_pin_force(theta, 0.0, 0.0, 0.0, 0.0, params, 0.0, mass, inertia, cg) - \
        rod_pin_force(theta, 0.0, 0.0, 0.0, 0.0, params, 0.0, 0.0, 0.0, cg)
