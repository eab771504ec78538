"""The pivot Coulomb friction's effect on the NES design (issue 22 item 4; docs/model.md s.4).

    python scripts/pivot_friction_effect.py [--cycles 20] [--eval 10] [--mu 0,0.05,0.1] [--absorber pendulum]

Runs the direct ODE (dry skirt, default design epsilon 12.5 %, k_t 80, c_t 0.02, 3000 rpm) with
``nes.pivot_friction`` = each mu on the default 5 mm pin and prints, over the last ``--eval``
cycles: the slap metrics' means, the swing amplitude, the damper's and the friction's largest
torques, and the mean power each dissipates (the friction's from the history: the pivot
reaction of :func:`pistones.models.hardware.pivot_reaction` and the law of
:func:`pistones.models.laws.pivot_friction_torque`). Numbers in docs/model.md s.4 come from it.
"""
from __future__ import annotations

import argparse

import numpy as np

from pistones.analysis.backends.ode.run import simulate
from pistones.models import default_params
from pistones.models.hardware import pivot_reaction
from pistones.models.kinematics import slider_crank
from pistones.models.laws import PIVOT_SLIP_RATE

METRICS = ("et_ts", "et_ats", "noi_top", "noi_bottom", "gamma_amplitude", "pivot_force_peak")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=20)
    ap.add_argument("--eval", type=int, default=10)
    ap.add_argument("--mu", default="0,0.05,0.1")
    ap.add_argument("--absorber", default="pendulum", choices=("pendulum", "rotor"))
    a = ap.parse_args()
    print(f"# {a.absorber}, cycles {a.cycles} (last {a.eval}), pin radius 5 mm, slip rate {PIVOT_SLIP_RATE} rad/s")
    print("mu     " + " ".join(f"{m:>16}" for m in METRICS) + "  T_damp_max T_fric_max  P_damp_W  P_fric_W")
    for mu in (float(v) for v in a.mu.split(",")):
        p = default_params().with_values({"nes.absorber": a.absorber, "nes.pivot_friction": mu, "run.cycles": a.cycles,
                                          "run.stat_cycles": a.eval, "nes.pivot_radius": 0.005})
        r = simulate(p, nes=True, store="all")
        h = r.history
        keep = h.cycle.values > a.cycles - a.eval
        t = h.time.values[keep]
        g = {k: h[k].values[keep] for k in ("e_t", "e_b", "e_t_dot", "e_b_dot", "e_t_ddot", "e_b_ddot", "gamma",
                                             "gamma_dot", "gamma_ddot")}
        lam = p.piston.a / p.piston.skirt_length
        _, _, xdd, _ = slider_crank(p.engine.omega * t, p.engine.omega, p.engine.crank_radius, p.engine.conrod)
        arm = 0.0 if a.absorber == "rotor" else p.nes.length
        rz, rx = pivot_reaction(p.m_t, arm, p.engine.gravity, (1 - lam) * g["e_t_ddot"] + lam * g["e_b_ddot"], xdd,
                                g["gamma"], g["gamma_dot"], g["gamma_ddot"])
        rate = g["gamma_dot"] - (g["e_t_dot"] - g["e_b_dot"]) / p.piston.skirt_length
        t_fric = mu * p.nes.pivot_radius * np.hypot(rz, rx) * np.tanh(rate / PIVOT_SLIP_RATE)
        t_damp = p.nes.c_t * rate
        span = t[-1] - t[0]
        p_fric = np.trapezoid(t_fric * rate, t) / span
        p_damp = np.trapezoid(t_damp * rate, t) / span
        cm = r.cycle_metrics
        ev = cm.sel(cycle=cm.cycle.values[cm.cycle.values > a.cycles - a.eval])
        vals = [float(ev[m].mean()) for m in METRICS]
        print(f"{mu:<6g} " + " ".join(f"{v:>16.5g}" for v in vals)
              + f"  {np.abs(t_damp).max():10.4g} {np.abs(t_fric).max():10.4g} {p_damp:9.4g} {p_fric:9.4g}")


if __name__ == "__main__":
    main()
