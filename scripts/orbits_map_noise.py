"""The noise floor of the wet one-cycle map against the integrator tolerance (docs/orbits.md s.1).

Usage: python scripts/orbits_map_noise.py [--design 12.5:80:0.03] [--rpm 3000] [--rtol 1e-8,1e-9,1e-10] [--settle 15]

From a settled state ``z`` of the lubricated 3-DOF model, pushes ``z`` by ``h = 1e-9`` (scaled)
along e_t, e_t' and gamma in turn and prints ``max |F(z + h e_k) - F(z)|`` (scaled): a smooth
map moves by about ``h |Phi| < 1e-9`` (the multipliers are below 1), a noisy one by its noise.
For each tolerance: the wet integrator's own adaptive map (``PistonFlow(steps="adaptive")``)
and the frozen-step map (``steps="frozen"``, :mod:`pistones.analysis.orbits.wetmap`), with the
CPU time of one cycle.
"""
from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--design", default="12.5:80:0.03")
    ap.add_argument("--rpm", type=float, default=3000.0)
    ap.add_argument("--rtol", default="1e-8,1e-9,1e-10")
    ap.add_argument("--settle", type=int, default=15)
    a = ap.parse_args()

    from pistones.models.params import default_params
    from pistones.analysis.backends.ode.wet_run import warm_up
    from pistones.analysis.orbits.piston import PistonFlow

    eps, kt, ct = (float(x) for x in a.design.split(":"))
    p = default_params().with_values({"contact.model": "reynolds", "nes.mass_ratio": eps, "nes.k_t": kt,
                                      "nes.c_t": ct, "engine.rpm": a.rpm})
    warm_up()
    z = PistonFlow(p, True, "nes.c_t", steps="adaptive").settled_state(ct, a.settle)
    h = 1e-9
    print(f"design {a.design} at {a.rpm:g} rpm, {a.settle} cycles from rest; push h = {h:g} (scaled) "
          "along e_t, e_t_dot, gamma")
    for rtol in (float(r) for r in a.rtol.split(",")):
        for steps in ("adaptive", "frozen"):
            flow = PistonFlow(p, True, "nes.c_t", rtol=rtol, steps=steps)
            sc = flow.z_scale()
            flow(z, ct)                      # the frozen map records its steps here
            c0 = time.process_time()
            base = flow(z, ct)
            cpu = time.process_time() - c0
            moves = [np.max(np.abs(flow(z + h * sc * np.eye(6)[k], ct) - base) / sc) for k in (0, 3, 2)]
            print(f"rtol {rtol:g} {steps:8s}: max|F(z + h e_k) - F(z)| = "
                  + ", ".join(f"{m:.1e}" for m in moves) + f"   (one cycle {cpu:.2f} s CPU)", flush=True)


if __name__ == "__main__":
    main()
