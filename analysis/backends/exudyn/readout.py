"""The component formulation's read-out: sensors on the motion, the history rebuilt from them.

Sensors only on the piston node (pin ``e_p``, tilt ``beta`` and their rates and
accelerations) and on the first pendulum (``gamma``) (:func:`add_sensors`); contact, gas and
side forces are evaluated from that motion with the components' own laws in numpy
(:func:`sensor_history`); ``e_t``, ``e_b`` are the exact skirt-corner positions of the rigid body
(:func:`pistones.models.skirt.corner_motion`) and their time derivatives. :func:`grid_dataset`
makes the history Dataset of either formulation from the variables on the output grid.
"""
from __future__ import annotations

import math

import numpy as np
import xarray as xr

from pistones.analysis.backends.result import history_dataset


def add_sensors(mbs, model):
    """Sensors for the read-out: only what cannot be recomputed from the recorded motion.

    The piston's (and first pendulum's) node coordinates, rates and accelerations; contact,
    gas and side forces are evaluated afterwards from that motion with the components' own
    laws in numpy (``force_from_motion``, ``force_at``, ``side_force``), as Exudyn applied
    them. A force sensor would re-evaluate its item's symbolic function at every recorded
    step (measured: about a quarter of the solve time with one sensor per item). Items
    without a numpy law (a user's own component) keep a force sensor, and so does a rod
    linkage, whose force is a Lagrange multiplier.
    """
    import exudyn as exu
    import exudyn.itemInterface as ii

    ov = exu.OutputVariableType

    def node(n, kind):
        return mbs.AddSensor(ii.SensorNode(nodeNumber=n, outputVariableType=kind, storeInternal=True, writeToFile=False))

    s = {"q": node(model.piston.node, ov.Coordinates), "v": node(model.piston.node, ov.Coordinates_t),
         "a": node(model.piston.node, ov.Coordinates_tt)}
    if model.pendulums:
        n = model.pendulums[0].node
        s.update(gq=node(n, ov.Coordinates), gv=node(n, ov.Coordinates_t), ga=node(n, ov.Coordinates_tt))
    fill = getattr(getattr(model, "film", None), "fill", None)
    if fill is not None:
        # the mass-conserving film's fill fractions (its loads depend on them, not only on the motion)
        s["fill"] = node(fill.node, ov.Coordinates)
    for key, contact in model.contacts.items():
        if not hasattr(contact, "force_from_motion"):
            s[f"f_{key}"] = mbs.AddSensor(ii.SensorObject(objectNumber=contact.connector, outputVariableType=ov.Force,
                                                          storeInternal=True, writeToFile=False))
    if not hasattr(model.gas, "force_at"):
        s["gas"] = mbs.AddSensor(ii.SensorLoad(loadNumber=model.gas.load, storeInternal=True, writeToFile=False))
    if model.crank.side_load is not None:
        if not hasattr(model.crank, "side_force"):
            s["side"] = mbs.AddSensor(ii.SensorLoad(loadNumber=model.crank.side_load, storeInternal=True,
                                                    writeToFile=False))
    elif model.crank.rod_object is not None:
        s["rod"] = mbs.AddSensor(ii.SensorObject(objectNumber=model.crank.rod_object, outputVariableType=ov.Force,
                                                 storeInternal=True, writeToFile=False))
    return s


def _on_grid(rows: np.ndarray, grid_dt: float, n_grid: int) -> np.ndarray:
    """Rows of a sensor record that sit on the output grid, one per grid index."""
    j = np.rint(rows[:, 0] / grid_dt).astype(np.int64)
    # Exudyn accumulates t step by step, so its sample times drift by rounding (~1e-12 s
    # after 1e5 steps); any tolerance below half a step identifies the grid point
    on = (np.abs(rows[:, 0] - j * grid_dt) < 1e-3 * grid_dt) & (j < n_grid)
    rows, j = rows[on], j[on]
    _, first = np.unique(j, return_index=True)
    return rows[first]


def sensor_history(data, params, model, gpc, grid_dt, n, steps_per_sample=1):
    """The history of a solved component model from its sensor records (``data``: key -> rows).

    Only the rows on the output grid of the ``n`` cycles (``gpc`` samples each, ``grid_dt``
    apart) are kept; ``steps_per_sample`` GA steps make one sample (an odd number needs the
    rod force's odd-even filter). None when no sample was recorded.
    """
    n_grid = n * gpc
    q = _on_grid(data["q"], grid_dt, n_grid)
    m = q.shape[0]
    if m == 0:
        return None
    cols = {key: _on_grid(v, grid_dt, n_grid)[:m] for key, v in data.items()}
    m = min(c.shape[0] for c in cols.values())
    cols = {key: v[:m] for key, v in cols.items()}
    t = cols["q"][:, 0]
    ep, beta = cols["q"][:, 2], cols["q"][:, 3]
    vp, vbeta = cols["v"][:, 2], cols["v"][:, 3]
    ap, abeta = cols["a"][:, 2], cols["a"][:, 3]
    top, bottom = model.piston.top, model.piston.bottom
    sb, cb = np.sin(beta), np.cos(beta)
    from pistones.models.skirt import corner_motion

    e_t, e_t_dot, e_t_ddot = corner_motion(ep, vp, ap, sb, cb, vbeta, abeta, top)
    e_b, e_b_dot, e_b_ddot = corner_motion(ep, vp, ap, sb, cb, vbeta, abeta, bottom)
    zero = np.zeros(m)
    if "gq" in cols:
        gamma, gamma_dot, gamma_ddot = cols["gq"][:, 3], cols["gv"][:, 3], cols["ga"][:, 3]
    else:
        gamma = gamma_dot = gamma_ddot = zero
    omega = params.engine.omega
    e = params.engine
    from pistones.models.kinematics import pin_motion

    _, x_pin_dot, _, tan_phi = pin_motion(params, omega * t)
    F_G = -cols["gas"][:, 1] if "gas" in cols else model.gas.force_at(t)
    if "side" in cols:
        F_side = cols["side"][:, 1 + getattr(model.crank, "side_component", 1)]
    elif model.crank.side_load is not None:
        F_side = model.crank.side_force(t)
    elif "rod" in cols:
        F_side = _rod_side_force(cols["rod"], ep, omega * t, e)
        if steps_per_sample % 2 == 1 and m >= 3:
            # the rod force is a GA Lagrange multiplier: its parasitic odd-even mode (period
            # two steps, +-20-50 N left after spectral radius 0.98) alternates from sample to
            # sample when a sample is an odd number of steps; the (1/4, 1/2, 1/4) filter
            # removes it exactly and changes a smooth force by O(h^2) (docs/exudyn.md)
            F_side = np.concatenate([F_side[:1], 0.25 * F_side[:-2] + 0.5 * F_side[1:-1] + 0.25 * F_side[2:],
                                     F_side[-1:]])
    else:
        F_side = np.full(m, np.nan)
    if model.crank.kind != "reduced":
        x_pin_dot = cols["v"][:, 1]
    # contact force magnitudes: the connector applies -(returned vector) to the corner,
    # whose lateral part is side * f
    forces = {}
    for key in "ABCD":
        contact = model.contacts.get(key)
        if f"f_{key}" in cols:
            forces[f"f_{key}"] = contact.side * cols[f"f_{key}"][:, 2]
        elif contact is not None:
            e_c, e_c_dot, _ = corner_motion(ep, vp, ap, sb, cb, vbeta, abeta, contact.height)
            forces[f"f_{key}"] = contact.force_from_motion(e_c, e_c_dot)
        else:
            forces[f"f_{key}"] = zero
    film_values = {}
    if getattr(model, "film", None) is not None:
        from pistones.analysis.backends.exudyn.film import film_history_values

        theta = cols["fill"][:, 1:] if "fill" in cols else None
        if theta is not None:
            # the smallest fill fraction of any node per sample, for the cycle metrics (not a history channel)
            model.film.fill_min = theta.min(axis=1)
            model.film.fill_theta = theta           # the record of the fill (SkirtFilm.fill_record)
        film_values, film_side = film_history_values(model.film, t, e_t, e_b, e_t_dot, e_b_dot, x_pin_dot, theta)
        forces.update({k: film_values.pop(k) for k in ("f_A", "f_B", "f_C", "f_D")})   # equivalent corner loads
        if model.crank.side_load is not None:
            F_side = F_side + film_side                 # R_x gains -F_fric (docs/lubrication.md s.4)
    values = {"time": t, "e_t": e_t, "e_b": e_b, "gamma": gamma, "e_t_dot": e_t_dot, "e_b_dot": e_b_dot,
              "gamma_dot": gamma_dot, "e_t_ddot": e_t_ddot, "e_b_ddot": e_b_ddot, "gamma_ddot": gamma_ddot,
              **forces, "F_G": F_G, "F_side": F_side, "x_pin_dot": x_pin_dot,
              "pressure": F_G / e.piston_area + params.gas.p_ref, **film_values}
    return grid_dataset(values, params, grid_dt, gpc)


def grid_dataset(values: dict, params, grid_dt: float, gpc: int) -> xr.Dataset:
    """The history Dataset from the output variables on the grid (``values["time"]`` in s)."""
    t = values["time"]
    theta = t * params.engine.omega * 180.0 / math.pi
    cycle = np.rint(t / grid_dt).astype(np.int64) // gpc + 1
    return history_dataset(values, theta, cycle)


def _rod_side_force(rows, ep, theta, engine):
    """Lateral rod force on the pin from a rod constraint's force sensor (N)."""
    if rows.shape[1] >= 4:                  # revolute joint: force vector
        return -rows[:, 2]
    s = rows[:, 1]                          # distance constraint: scalar force along the rod
    dz = ep + engine.crank_radius * np.sin(theta)
    return -s * dz / engine.conrod
