"""The absorber pivot's Coulomb friction (issue 22 item 4): energy lost against the friction torque's work.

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


def test_exudyn_refuses_pivot_friction_in_one_line(tmp_path):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "pistones.analysis.cli", "simulate", "--backend", "exudyn", "--nes",
                        "--set", "nes.pivot_friction=0.05", "--cycles", "1", "--out", str(tmp_path / "x")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "nes.pivot_friction" in r.stderr and not (tmp_path / "x").exists()
