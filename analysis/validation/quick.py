"""Quick live verification checks (seconds) that the reproduction report shows first.

Energy conservation of the free, undamped 2-DOF and 3-DOF models through impacts (the
conservative model's energy, :func:`pistones.models.energy.model_energy`) and the Wiebe
model's pressure peak against docs/model.md s.2. The report formats the rows; the runs are
here, beside the other verification runs (:mod:`.backends`, :mod:`.film`).
"""
from __future__ import annotations

import numpy as np


def quick_checks(params) -> list[list[str]]:
    """Rows ``[check, value, tolerance, verdict]`` (text); a verdict starts with ``pass``, ``FAIL`` or ``differs``."""
    from pistones.analysis.backends.ode.run import free_response
    from pistones.models.energy import model_energy
    from pistones.models.pressure import pressure_table

    rows = []
    p = params.with_values({"engine.gravity": 0.0, "contact.zeta": 0.0, "nes.c_t": 0.0})
    for nes in (False, True):
        ds = free_response(p, nes=nes, y0=[0, 5e-6, 0.3 if nes else 0, 0.08, -0.05, 2.0 if nes else 0],
                           t_end=0.05, grid_dt=2e-6, rtol=1e-12, atol=1e-16)
        ke, pe = model_energy(ds["e_t"].values, ds["e_b"].values, ds["gamma"].values, ds["e_t_dot"].values,
                              ds["e_b_dot"].values, ds["gamma_dot"].values, p, nes=nes, gravity=False)
        e = ke + pe
        drift = float(np.max(np.abs(e - e[0])) / e[0])
        rows.append([f"energy drift, free undamped {'3-DOF' if nes else '2-DOF'} run through impacts, 0.05 s",
                     f"{drift:.1e}", "≤ 1e-8", "pass" if drift <= 1e-8 else "FAIL"])
    pk, ang = pressure_table(params).peak()
    ok = abs(pk / 1e5 - 58.7) < 0.5 and abs(ang - 11) < 1.5
    rows.append(["Wiebe peak pressure (docs/model.md s.2: ~58.7 bar near 11 deg)", f"{pk / 1e5:.2f} bar at {ang:.2f} deg",
                 "±0.5 bar, ±1.5 deg", "pass" if ok else "differs (parameters changed)"])
    return rows
