"""Solve and read out a minimal-coordinate Exudyn model (``models/components/minimal.py``).

The model is one ``ObjectGenericODE2`` without constraints, so Exudyn's explicit adaptive
Dormand-Prince solver (``DynamicSolverType.DOPRI5``) accepts it: the step follows
``params.solver.rtol`` / ``atol`` instead of a fixed step chosen from an accuracy study.

Tolerances. Exudyn's time here is the crank angle (rad), its coordinates are metres, so one
absolute tolerance fits displacements and rates (m per crank radian), the direct ODE's
scaling. Exudyn's relative scale is ``rtol * max(q_old, q_new)`` with the *signed* maximum
(CSolverExplicit.cpp), which shrinks the scale of a negative coordinate (and at rtol 1e-8
makes it vanish for a rate of ~1e-4 m/rad); so the backend passes ``relativeTolerance = 0``
and folds ``rtol`` into the absolute tolerance with the radial clearance as displacement
scale: ``atol_exudyn = atol + rtol * c`` (the direct ODE's scale where ``|e| = c``).

Read-out. One node sensor pair (coordinates, rates) records every accepted step (the
sensors are where the data is read: nothing else is stored). Exudyn's steps do not land on
the output grid, so the grid values come from the quintic Hermite interpolant through the
step ends (values, first and second derivatives; the second from the equations of motion,
evaluated in numpy by the model's own :meth:`~MinimalPiston.evaluate`), i.e. 6th-order
local accuracy, above DOPRI5's 5th. Forces, accelerations and the side force on the grid
are evaluated from the interpolated state with the same equations.
"""
from __future__ import annotations

import math
import time

import numpy as np
from scipy.interpolate import BPoly

#: largest step (deg of crank angle), as in the direct ODE: keeps every contact (several
#: deg long) visible to the error control
MAX_STEP_DEG = 0.5
#: first trial step (deg); the controller grows it within a few steps
INITIAL_STEP_DEG = 1e-3


def exudyn_tolerance(params) -> float:
    """Exudyn's absolute tolerance (m, m/rad) for ``params.solver`` (see the module docstring)."""
    return params.solver.atol + params.solver.rtol * params.contact.clearance


def simulation_settings(params, theta_end: float):
    """DOPRI5 settings for a run to crank angle ``theta_end`` (rad)."""
    import exudyn as exu

    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    ti.solverType = exu.DynamicSolverType.DOPRI5
    ti.endTime = float(theta_end)
    ti.numberOfSteps = max(1, int(math.ceil(math.degrees(theta_end) / MAX_STEP_DEG)))   # sets the largest step
    ti.automaticStepSize = True
    ti.relativeTolerance = 0.0
    ti.absoluteTolerance = exudyn_tolerance(params)
    ti.initialStepSize = math.radians(INITIAL_STEP_DEG)
    ti.minimumStepSize = 1e-14
    ti.verboseMode = 0
    # accelerations at step ends come from the equations in numpy (read-out), not from an
    # eighth evaluation per step
    ti.explicit.computeEndOfStepAccelerations = False
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = 0.0             # every accepted step
    ss.show.statistics = False
    ss.show.computationTime = False
    return ss


def add_sensors(mbs, model) -> dict:
    """Node sensors of the minimal model's coordinates and rates (stored internally, read after the solve)."""
    import exudyn as exu
    import exudyn.itemInterface as ii

    ov = exu.OutputVariableType
    return {k: mbs.AddSensor(ii.SensorNode(nodeNumber=model.node, outputVariableType=kind, storeInternal=True,
                                           writeToFile=False))
            for k, kind in (("q", ov.Coordinates), ("v", ov.Coordinates_t))}


def solve(mbs, model, params, theta_end: float):
    """Run DOPRI5 to ``theta_end`` (rad); returns ``(ok, message, solve_s, stats, steps)``.

    ``steps`` = ``(theta, q, q_theta)`` at the accepted step ends (arrays, one row per step).
    """
    import exudyn as exu

    sensors = add_sensors(mbs, model)
    mbs.Assemble()
    ss = simulation_settings(params, theta_end)
    solver = exu.MainSolverExplicit()
    t0 = time.perf_counter()
    try:
        ok = bool(solver.SolveSystem(mbs, ss))
        message = "success" if ok else "Exudyn solver did not finish"
    except Exception as exc:  # Exudyn raises on solver failure
        ok, message = False, f"Exudyn solver failed: {exc}"
    solve_s = time.perf_counter() - t0
    q = mbs.GetSensorStoredData(sensors["q"])
    v = mbs.GetSensorStoredData(sensors["v"])
    m = min(len(q), len(v))
    q, v = q[:m], v[:m]
    # the solver records the initial state and every accepted step; drop repeated times
    keep = np.concatenate([[True], np.diff(q[:, 0]) > 0.0]) if m else np.zeros(0, dtype=bool)
    q, v = q[keep], v[keep]
    it = solver.it
    stats = {"formulation": "minimal", "solver": "DOPRI5", "steps": int(len(q) - 1),
             "rejected_steps": int(it.rejectedAutomaticStepSizeSteps),
             "evaluations": int(7 * (len(q) - 1 + it.rejectedAutomaticStepSizeSteps)),
             "atol_exudyn": exudyn_tolerance(params), "linkage": "reduced"}
    if m and q[-1, 0] < theta_end * (1.0 - 1e-12) and ok:
        ok, message = False, "sensor record incomplete"
    return ok, message, solve_s, stats, (q[:, 0], q[:, 1:], v[:, 1:])


def grid_states(model, steps, theta_grid):
    """Quintic Hermite interpolation of the step-end states onto ``theta_grid`` (rad).

    Returns ``(q, q_theta)``, arrays of shape ``(n_coords, len(theta_grid))``.
    """
    th, q, v = steps
    acc, _ = model.evaluate(th, q.T, v.T)              # d^2q/dtheta^2 at the step ends
    h = np.diff(th)[:, None]
    y0, y1, d0, d1, s0, s1 = q[:-1], q[1:], v[:-1], v[1:], acc.T[:-1], acc.T[1:]
    # Bernstein coefficients of the quintic with these end values and derivatives
    c = np.stack([y0, y0 + h * d0 / 5, y0 + 2 * h * d0 / 5 + h * h * s0 / 20,
                  y1 - 2 * h * d1 / 5 + h * h * s1 / 20, y1 - h * d1 / 5, y1])
    poly = BPoly(c, th)
    return poly(theta_grid).T, poly.derivative()(theta_grid).T


def history_values(model, params, t, q, q_th) -> dict:
    """The backend's output variables on the grid (see ``results.VARIABLE_UNITS``)."""
    from pistones.models.kinematics import slider_crank
    from pistones.models.linkage import side_force
    from pistones.models.skirt import corner_motion

    w = model.time_scale
    theta = w * t
    acc, terms = model.evaluate(theta, q, q_th)
    c = model.constants
    ep, vp, ap = q[0], w * q_th[0], w * w * acc[0]
    beta, vb, ab = q[1] / c.ls, w * q_th[1] / c.ls, w * w * acc[1] / c.ls
    sb, cb = np.sin(beta), np.cos(beta)

    e_t, e_t_dot, e_t_ddot = corner_motion(ep, vp, ap, sb, cb, vb, ab, model.top)
    e_b, e_b_dot, e_b_ddot = corner_motion(ep, vp, ap, sb, cb, vb, ab, model.bottom)
    zero = np.zeros_like(t)
    if c.nes:
        gamma, gd, gdd = q[2] / c.lt, w * q_th[2] / c.lt, w * w * acc[2] / c.lt
    else:
        gamma = gd = gdd = zero
    F_G = terms["F_G"]
    F_side = side_force(F_G, 0.0, c.m + c.m_t, terms["G"], c.m_t, c.lt, np.sin(gamma), np.cos(gamma), gd, gdd,
                        terms["tan_phi"])
    # contact force magnitudes (the terms are signed lateral forces on the piston)
    forces = {f"f_{k}": zero for k in "ABCD"}
    for name, (side, _), f in zip(model.contact_names, c.contacts, terms["f"]):
        if f"f_{name}" in forces:
            forces[f"f_{name}"] = -side * f
    _, x_pin_dot, _, _ = slider_crank(theta, w, c.r, c.l, c.d)
    return {"time": t, "e_t": e_t, "e_b": e_b, "gamma": gamma, "e_t_dot": e_t_dot, "e_b_dot": e_b_dot,
            "gamma_dot": gd, "e_t_ddot": e_t_ddot, "e_b_ddot": e_b_ddot, "gamma_ddot": gdd, **forces,
            "F_G": F_G, "F_side": F_side, "x_pin_dot": x_pin_dot, "pressure": F_G / c.area + c.p_ref}
