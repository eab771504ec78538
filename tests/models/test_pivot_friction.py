"""The absorber pivot's Coulomb friction (issue 22 item 4): energy lost against the friction torque's work,
in the direct ODE and in the Exudyn components; the Exudyn backend against the ODE over the first power stroke.

With the engine stopped, the contact elastic (zeta = 0) and the damper off (c_t = 0), the only
dissipation is the pivot friction. Its work is integrated here independently of the kernel:
the pivot reaction from the recorded accelerations (:func:`pistones.models.hardware.pivot_reaction`),
the torque ``mu r |R| tanh(rate / w)`` written out with numpy, trapezoid in time. The mechanical
energy lost (:func:`pistones.models.energy.model_energy`) must equal it.
"""
import numpy as np
import pytest

from pistones.analysis.backends.ode.run import free_response
from pistones.models import default_params
from pistones.models.energy import model_energy
from pistones.models.equations import I_PIVOT_MU_R, pack_params
from pistones.models.hardware import pivot_reaction
from pistones.models.laws import PIVOT_SLIP_RATE, pivot_friction_torque, pivot_friction_torque_derivatives


def test_law_value_and_derivatives():
    t, dr, dR = pivot_friction_torque_derivatives(0.03, 12.0, 5e-4)
    assert t == pivot_friction_torque(0.03, 12.0, 5e-4) == pytest.approx(5e-4 * 12.0 * np.tanh(0.3), rel=1e-15)
    h = 1e-7
    assert dr == pytest.approx((pivot_friction_torque(0.03 + h, 12.0, 5e-4) - pivot_friction_torque(0.03 - h, 12.0, 5e-4))
                               / (2 * h), rel=1e-7)
    assert dR == pytest.approx(5e-4 * np.tanh(0.3), rel=1e-15)
    assert pivot_friction_torque(50.0, 12.0, 5e-4) == pytest.approx(5e-4 * 12.0, rel=1e-12)   # sliding: mu r |R|


def test_default_has_no_pivot_friction():
    p = default_params()
    assert p.nes.pivot_friction == 0.0 and pack_params(p, True)[I_PIVOT_MU_R] == 0.0


@pytest.mark.parametrize("absorber", ["pendulum", "rotor"])
def test_energy_lost_is_the_friction_work(absorber):
    mu = 0.3
    p = default_params().with_values({"nes.absorber": absorber, "nes.c_t": 0.0, "contact.zeta": 0.0,
                                      "nes.pivot_friction": mu, "nes.pivot_radius": 0.005})
    h = free_response(p, nes=True, y0=[0.0, 0.0, 0.3, 0.0, 0.0, 40.0], t_end=0.03, grid_dt=2e-6,
                      rtol=1e-11, atol=1e-13)
    ke, pe = model_energy(h.e_t.values, h.e_b.values, h.gamma.values, h.e_t_dot.values, h.e_b_dot.values,
                          h.gamma_dot.values, p)
    E = ke + pe
    lam = p.piston.a / p.piston.skirt_length
    ep_dd = (1 - lam) * h.e_t_ddot.values + lam * h.e_b_ddot.values
    arm = 0.0 if absorber == "rotor" else p.nes.length
    rz, rx = pivot_reaction(p.m_t, arm, p.engine.gravity, ep_dd, 0.0, h.gamma.values, h.gamma_dot.values,
                            h.gamma_ddot.values)
    rate = h.gamma_dot.values - (h.e_t_dot.values - h.e_b_dot.values) / p.piston.skirt_length
    power = mu * p.nes.pivot_radius * np.hypot(rz, rx) * np.tanh(rate / PIVOT_SLIP_RATE) * rate
    t = h.time.values
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))])
    lost = E[0] - E
    assert lost[-1] > 1e-3 * E[0]                     # the friction takes a measurable part
    assert abs(lost - work).max() <= 2e-3 * lost[-1]


def test_exudyn_minimal_formulation_refuses_pivot_friction_in_one_line(tmp_path):
    import subprocess
    import sys

    pytest.importorskip("exudyn")
    r = subprocess.run([sys.executable, "-m", "pistones.analysis.cli", "simulate", "--backend", "exudyn", "--nes",
                        "--formulation", "minimal", "--set", "nes.pivot_friction=0.05", "--cycles", "1",
                        "--out", str(tmp_path / "x")], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "nes.pivot_friction" in r.stderr and "minimal" in r.stderr and not (tmp_path / "x").exists()


@pytest.mark.parametrize("absorber", ["pendulum", "rotor"])
def test_exudyn_first_power_stroke_matches_the_ode_with_pivot_friction(absorber):
    """The Exudyn components (TorsionSpring with the pivot friction, its reaction from the converged
    steps) against the direct ODE over the first power stroke, tight setting, mu = 0.1 on the 5 mm pin.

    ``contact.zeta = 0.03`` as the offset comparison (tests/models/test_offset.py). The friction is live:
    the ODE with and without it differs by far more than the tolerance the backends meet.
    """
    pytest.importorskip("exudyn")
    from pistones.analysis.backends.ode.run import simulate
    from pistones.analysis.validation.backends import TRAJECTORY_TOL, compare, tight, trajectory_differences

    p = tight(default_params()).with_values({"nes.pivot_friction": 0.1, "contact.zeta": 0.03,
                                             "nes.absorber": absorber})
    c = compare(p, nes=True, formulation="components")
    assert c.max_abs_diff["e_t"] <= TRAJECTORY_TOL and c.max_abs_diff["e_b"] <= TRAJECTORY_TOL
    assert c.passed
    plain = simulate(p.with_values({"run.cycles": 1, "nes.pivot_friction": 0.0}), nes=True, store="all")
    d = trajectory_differences(c.ode.history, plain.history)
    assert d["e_t"] > 3 * TRAJECTORY_TOL and d["gamma"] > 100 * c.max_abs_diff["gamma"]


def test_exudyn_energy_lost_is_the_friction_work():
    """A pendulum on a fixed pin with the cubic spring (no damper) and pivot friction, in Exudyn with the
    shipped TorsionSpring: the mechanical energy lost equals the friction torque's work, the reaction
    and the torque written out here with numpy from the recorded angle and rate (trapezoid in time)."""
    exu = pytest.importorskip("exudyn")
    import types

    import exudyn.itemInterface as ii

    from pistones.analysis.backends.exudyn.run import pre_step_hooks  # noqa: F401  (the backend's hook)
    from pistones.models.components import TorsionSpring

    m, L, g, k_t, mu_r = 0.046, 0.05, 9.81, 80.0, 0.3 * 0.005
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    ground = mbs.AddObject(ii.ObjectGround())
    pin = mbs.AddMarker(ii.MarkerBodyPosition(bodyNumber=ground, localPosition=[0, 0, 0]))
    beta = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=mbs.AddNode(ii.NodePointGround()), coordinate=0))
    node = mbs.AddNode(ii.NodeRigidBody2D(referenceCoordinates=[0, 0, 0], initialCoordinates=[0, 0, 0.3],
                                          initialVelocities=[0, 0, 40.0]))
    body = mbs.AddObject(ii.ObjectRigidBody2D(nodeNumber=node, mass=m, inertia=m * L * L, centerOfMass=[-L, 0.0]))
    mbs.AddLoad(ii.LoadMassProportional(markerNumber=mbs.AddMarker(ii.MarkerBodyMass(bodyNumber=body)),
                                        loadVector=[-g, 0, 0]))
    mbs.AddObject(ii.ObjectJointRevolute2D(markerNumbers=[pin, mbs.AddMarker(ii.MarkerNodePosition(nodeNumber=node))]))
    rot = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=node, coordinate=2))
    spring = TorsionSpring(mbs, beta, rot, k_t, 0.0, pivot_mu_r=mu_r,
                           absorber=types.SimpleNamespace(body=body, mass=m, length=L), gravity=g)
    sq = mbs.AddSensor(ii.SensorNode(nodeNumber=node, outputVariableType=exu.OutputVariableType.Coordinates,
                                     storeInternal=True))
    sv = mbs.AddSensor(ii.SensorNode(nodeNumber=node, outputVariableType=exu.OutputVariableType.Coordinates_t,
                                     storeInternal=True))
    mbs.SetPreStepUserFunction(lambda mbs_, t: spring.pre_step(mbs_, t) or True)
    mbs.Assemble()
    ss = exu.SimulationSettings()
    h, T = 2e-6, 0.03
    ti = ss.timeIntegration
    ti.numberOfSteps, ti.endTime, ti.adaptiveStep, ti.verboseMode = int(round(T / h)), T, False, 0
    ti.generalizedAlpha.spectralRadius = 1.0
    ti.newton.relativeTolerance, ti.newton.absoluteTolerance = 1e-12, 1e-14
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = h
    exu.SolveDynamic(mbs, ss)
    q, v = mbs.GetSensorStoredData(sq), mbs.GetSensorStoredData(sv)
    t, gm, gd = q[:, 0], q[:, 3], v[:, 3]
    E = 0.5 * m * L * L * gd ** 2 + 0.25 * k_t * gm ** 4 - m * g * L * np.cos(gm)
    gdd = np.gradient(gd, t, edge_order=2)
    ax = L * (np.sin(gm) * gdd + np.cos(gm) * gd ** 2)
    az = -L * np.cos(gm) * gdd + L * np.sin(gm) * gd ** 2
    power = mu_r * m * np.hypot(ax + g, az) * np.tanh(gd / PIVOT_SLIP_RATE) * gd
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))])
    lost = E[0] - E
    assert t.size == 15001 and lost[-1] > 0.1 * E[0]        # the friction takes a large part
    assert abs(lost - work).max() <= 2e-3 * lost[-1]
