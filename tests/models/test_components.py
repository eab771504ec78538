"""Exudyn components: the symbolic (C++) versions of the laws equal the float versions.

Each check evaluates the recorded Exudyn symbolic user function through its ``Evaluate``
and compares it with the one Python copy of the law (models/laws.py,
models/kinematics.py). Tolerances: 1e-12 relative for the closed-form laws (only rounding
differs), 1e-9 relative for the pressure tree (Horner vs. Hermite-basis form of the same
cubic, cancellation near the 58-bar peak).
"""
import math

import numpy as np
import pytest

exu = pytest.importorskip("exudyn")

from pistones.models import default_params, slider_crank, wiebe_pressure
from pistones.models.components import (CrankDrive, GasLoad, PendulumNES, Pin, Piston, SkirtContact,
                                        TorsionSpring, hertz_force, torsion_torque)
from pistones.models.components.gas_load import hermite_pieces


@pytest.fixture(scope="module")
def params():
    return default_params()


@pytest.fixture(scope="module")
def table(params):
    return wiebe_pressure(params.engine, params.gas)


def _mbs():
    sc = exu.SystemContainer()
    return sc, sc.AddSystem()


@pytest.mark.parametrize("corner,side", [("A", 1.0), ("B", -1.0), ("C", 1.0), ("D", -1.0)])
def test_skirt_contact_symbolic_equals_float_law(params, corner, side):
    sc, mbs = _mbs()
    piston = Piston(mbs, params)
    contact = SkirtContact(mbs, piston, params, corner)
    uf = contact.user_functions[0]
    c = params.contact.clearance
    rng = np.random.default_rng(1)
    for z, v in zip(rng.uniform(-2 * c, 2 * c, 200), rng.uniform(-0.5, 0.5, 200)):
        got = uf.Evaluate(mbs, 0.0, 0, [0.1, z, 0.0], [0.0, v, 0.0], [0.0] * 3, [0.0] * 3, [0.0] * 3)
        f = hertz_force(side * z - c, side * v, params.k_hertz, params.c_hertz0)
        assert got[0] == 0.0 and got[2] == 0.0
        assert got[1] == pytest.approx(side * f, rel=1e-12, abs=1e-12)
    assert contact.side == side


def test_torsion_spring_symbolic_equals_float_law(params):
    sc, mbs = _mbs()
    piston = Piston(mbs, params)
    pend = PendulumNES(mbs, piston.pin_marker, [0.1, 0.0], params.m_t, params.nes.length, 9.81)
    spring = TorsionSpring(mbs, piston.rotation_marker, pend.rotation_marker, params.nes.k_t, params.nes.c_t)
    uf = spring.user_functions[0]
    for phi, rate in [(0.0, 0.0), (0.1, -3.0), (-0.37, 12.0), (1e-3, 1e-2)]:
        got = uf.Evaluate(mbs, 0.0, 0, phi, rate, 0.0, 0.0, 0.0)
        assert got == pytest.approx(torsion_torque(phi, rate, params.nes.k_t, params.nes.c_t), rel=1e-12, abs=1e-15)


def test_gas_load_expression_is_the_table_interpolant(params, table):
    sc, mbs = _mbs()
    piston = Piston(mbs, params)
    gas = GasLoad(mbs, piston.pin_marker, params, table)
    uf = gas.user_functions[0]
    rng = np.random.default_rng(2)
    theta = np.concatenate([rng.uniform(0.0, 1440.0, 300), [0.0, 11.0, 179.99, 180.01, 540.0, 719.99]])
    for th in theta:
        t = th / (params.engine.omega * 180.0 / math.pi)
        got = -uf.Evaluate(mbs, t, [0.0, 0.0, 0.0])[0]
        want = (float(table.at_cycle_angle(th)) - params.gas.p_ref) * params.engine.piston_area
        assert got == pytest.approx(want, rel=1e-9, abs=1e-6), th
    # the gas-exchange strokes collapse into one constant piece
    starts, coef = hermite_pieces(table)
    assert len(starts) < len(table.p) - 1


def test_crank_drive_side_force_is_reduced_law(params, table):
    """Reduced linkage: F_side = tan(phi) (F_G + M (g + x'')) with M the carried mass.

    The side force is folded into the gas load (one load ``[-F_G, F_side, 0]``, so the
    pressure tree is evaluated once per residual); the numpy read-out ``side_force`` is the
    same law.
    """
    sc, mbs = _mbs()
    piston = Piston(mbs, params)
    pin = Pin(mbs, piston, params)
    gas = GasLoad(mbs, piston.pin_marker, params, table)
    crank = CrankDrive(mbs, piston, params, gas, carried=[piston, pin])
    assert crank.side_load == gas.load
    folded = gas.user_functions[-1]
    axial = crank.user_functions[0]
    e = params.engine
    om = e.omega
    for th_deg in (0.0, 12.0, 90.0, 200.0, 600.0):
        t = math.radians(th_deg) / om
        x, xd, xdd, tphi = slider_crank(om * t, om, e.crank_radius, e.conrod)
        fg = (float(table.at_cycle_angle(th_deg)) - params.gas.p_ref) * e.piston_area
        want = tphi * (fg + params.piston.mass * (e.gravity + xdd))
        got = folded.Evaluate(mbs, t, [0.0] * 3)
        assert got[0] == pytest.approx(-fg, rel=1e-9, abs=1e-6)
        assert got[1] == pytest.approx(want, rel=1e-9, abs=1e-6)
        assert got[2] == 0.0
        assert float(crank.side_force(t)) == pytest.approx(want, rel=1e-9, abs=1e-6)
        assert float(gas.force_at(t)) == pytest.approx(fg, rel=1e-12, abs=1e-9)
        assert axial.Evaluate(mbs, t, 0, 0.0) == pytest.approx(x - e.crank_radius - e.conrod, rel=1e-12, abs=1e-15)


def test_skirt_contact_numpy_force_is_the_law(params):
    sc, mbs = _mbs()
    piston = Piston(mbs, params)
    c = params.contact.clearance
    z = np.linspace(-2 * c, 2 * c, 41)
    v = np.linspace(-0.5, 0.5, 41)
    for corner in "AB":
        contact = SkirtContact(mbs, piston, params, corner)
        want = [hertz_force(contact.side * zi - c, contact.side * vi, params.k_hertz, params.c_hertz0) for zi, vi in zip(z, v)]
        np.testing.assert_allclose(contact.force_from_motion(z, v), want, rtol=1e-12, atol=1e-12)


def test_crank_drive_rejects_unknown_kind(params, table):
    sc, mbs = _mbs()
    piston = Piston(mbs, params)
    gas = GasLoad(mbs, piston.pin_marker, params, table)
    with pytest.raises(ValueError, match="kind"):
        CrankDrive(mbs, piston, params, gas, kind="chain")
    with pytest.raises(ValueError, match="rod keys"):      # rigid_rod reads params; overrides must be known keys
        CrankDrive(mbs, piston, params, gas, kind="rigid_rod", rod={"length": 0.1})


def test_film_friction_side_force_is_the_shared_side_force():
    """SkirtFilm's ``-F_fric tan(phi)`` is models/linkage.side_force's friction part (the rod's axial load).

    Bit-for-bit the old ``-F_fric tan(phi)``, and the difference of the full side force with
    and without the friction, to round-off.
    """
    from pistones.models.components.skirt_film import friction_side_force
    from pistones.models.linkage import side_force

    rng = np.random.default_rng(3)
    ff, tphi = rng.normal(0.0, 200.0, 50), rng.normal(0.0, 0.3, 50)
    np.testing.assert_array_equal(friction_side_force(ff, tphi), -ff * tphi)
    assert friction_side_force(1.0, 0.25) == -0.25                   # the Jacobian's coefficient
    fg, mass, G, mt, lt = 8e3, 0.6, 1.2e3, 0.05, 0.03
    sg, cg, vg, ag = math.sin(0.3), math.cos(0.3), 40.0, 2e3
    whole = side_force(fg, ff, mass, G, mt, lt, sg, cg, vg, ag, tphi)
    dry = side_force(fg, 0.0, mass, G, mt, lt, sg, cg, vg, ag, tphi)
    np.testing.assert_allclose(whole - dry, friction_side_force(ff, tphi), rtol=1e-9, atol=1e-9)
