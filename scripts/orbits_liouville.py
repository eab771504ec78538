"""Liouville's formula along the lubricated piston's periodic orbit, window by window (docs/orbits.md s.1).

Usage: python scripts/orbits_liouville.py [--design 12.5:80:0.03] [--rpm 3000] [--dof 3]
       [--angles 30,150,270,390,510,630] [--steps 0.02,0.005]

Converges the wet orbit (20 cycles from rest, then Newton on the frozen-step map), prints its
residual, multipliers, the period's trace integral against ``log prod|mu|`` (reported, not
comparable: section 1), then for each window start angle and each window step (in units of
``1/|trace|``) the window's ``log det G - integral of the trace``
(:func:`pistones.analysis.orbits.liouville.window_check`).
"""
from __future__ import annotations

import argparse

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--design", default="12.5:80:0.03")
    ap.add_argument("--rpm", type=float, default=3000.0)
    ap.add_argument("--dof", type=int, choices=(2, 3), default=3)
    ap.add_argument("--angles", default="30,150,270,390,510,630")
    ap.add_argument("--steps", default="0.02,0.005")
    a = ap.parse_args()

    from pistones.models.params import default_params
    from pistones.analysis.backends.ode.wet_run import warm_up
    from pistones.analysis.orbits.liouville import trace_along, window_check
    from pistones.analysis.orbits.piston import PistonFlow
    from pistones.analysis.orbits.study import dominant_names, find_orbit

    eps, kt, ct = (float(x) for x in a.design.split(":"))
    p = default_params().with_values({"contact.model": "reynolds", "nes.mass_ratio": eps, "nes.k_t": kt,
                                      "nes.c_t": ct, "engine.rpm": a.rpm})
    warm_up()
    nes = a.dof == 3
    flow = PistonFlow(p, nes, "nes.c_t" if nes else "engine.rpm")
    orbit = find_orbit(flow)
    print(f"{a.dof}-DOF wet orbit, design {a.design}, {a.rpm:g} rpm: converged {orbit.converged}, "
          f"residual {orbit.residual:.1e}")
    print("multipliers |mu|: " + ", ".join(f"{abs(m):.3e} ({n})" for m, n in
                                          zip(orbit.multipliers, dominant_names(flow, orbit))))
    tr = trace_along(flow, orbit.z0, orbit.parameter)
    print(f"period: integral of trace(df/dz) {tr['trace_integral']:.6g} (trapezoid {tr['trace_integral_trapezoid']:.6g}, "
          f"{tr['steps']} steps, trace {tr['trace_min']:.3g} .. {tr['trace_max']:.3g} 1/s); "
          f"log prod|mu| {float(np.sum(np.log(np.abs(orbit.multipliers)))):.4g} (not comparable)")
    angles = [float(x) for x in a.angles.split(",")]
    for h in (float(x) for x in a.steps.split(",")):
        for w in window_check(flow, orbit.z0, orbit.parameter, angles=angles, h_trace=h):
            print(f"step {h:g}/|trace|: window at {w['crank_deg']:6.1f} deg, {w['duration_s'] * 1e6:.2f} us, "
                  f"{w['steps']} steps: integral of trace {w['trace_integral']:.8f}, log det G {w['log_det']:.8f}, "
                  f"difference {w['difference']:+.2e}", flush=True)


if __name__ == "__main__":
    main()
