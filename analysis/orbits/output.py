"""Files of ``pistones orbits``: orbits.nc, orbit.json, bifurcations.csv, basins.json and the figures."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from pistones.analysis.orbits.study import dominant_names

#: bifurcations.csv columns (the first three are the issue's contract)
BIFURCATION_COLUMNS = ("type", "parameter", "multiplier", "modulus", "branch")


def _complex_text(z: complex) -> str:
    z = complex(z)
    return f"{z.real:.8g}" if z.imag == 0 else f"{z.real:.8g}{z.imag:+.8g}j"


def branches_dataset(flow, branches):
    """The continued branches as one xarray Dataset over ``point`` (all branches, a ``branch`` label each)."""
    import xarray as xr

    if not branches:
        return None
    par, z0, mre, mim, dom, stab, amp, imp, lab = [], [], [], [], [], [], [], [], []
    for r in branches:
        b = r.branch
        par.append(b.parameter)
        z0.append(b.z0)
        mre.append(b.multipliers.real)
        mim.append(b.multipliers.imag)
        dom.append(np.array([[flow.state_names[i] for i in row] for row in b.dominant]))
        stab.append(b.stable)
        amp.append(r.amplitude)
        imp.append(r.impacts)
        lab.append(np.full(b.parameter.size, r.label))
    cat = np.concatenate
    mre, mim = cat(mre), cat(mim)
    ds = xr.Dataset(
        {"parameter": ("point", cat(par), {"long_name": flow.parameter}),
         "state": (("point", "coordinate"), cat(z0), {"long_name": "state at crank angle 0 (m, rad, m/s, rad/s)"}),
         "multiplier_real": (("point", "multiplier"), mre),
         "multiplier_imag": (("point", "multiplier"), mim),
         "multiplier_abs": (("point", "multiplier"), np.hypot(mre, mim)),
         "dominant_coordinate": (("point", "multiplier"), cat(dom).astype(str),
                                 {"long_name": "largest scaled coordinate of the multiplier's eigenvector"}),
         "stable": ("point", cat(stab).astype(np.int8), {"long_name": "1: all |mu| < 1"}),
         "amplitude": ("point", cat(amp), {"units": "rad" if flow.nes else "m",
                                           "long_name": "max|gamma| (3-DOF) or max|e_t| (2-DOF) over the orbit"}),
         "impacts": ("point", cat(imp), {"long_name": "contact (dry) / asperity (wet) onsets per cycle"}),
         "branch": ("point", cat(lab).astype(str))},
        coords={"coordinate": ("coordinate", list(flow.state_names)),
                "multiplier": ("multiplier", np.arange(flow.n))})
    ds.attrs.update({"continuation_parameter": flow.parameter, "contact_model": flow.params.contact.model,
                     "model": "3dof-nes" if flow.nes else "2dof", "period_deg": 720.0,
                     "monodromy": "forward finite differences of the compiled integrator's one-cycle flow map"
                                  + (" (wet: on a frozen step sequence)" if flow.wet and flow.steps == "frozen" else ""),
                     "rtol": float(flow.rtol)})
    return ds


def orbit_doc(flow, orbit) -> dict:
    """The start orbit as a JSON document."""
    names = dominant_names(flow, orbit)
    return {"parameter": flow.parameter, "value": orbit.parameter, "model": "3dof-nes" if flow.nes else "2dof",
            "contact_model": flow.params.contact.model, "converged": orbit.converged, "residual": orbit.residual,
            "state": dict(zip(flow.state_names, map(float, orbit.z0))), "stable": orbit.stable,
            "multipliers": [{"real": float(m.real), "imag": float(m.imag), "modulus": float(abs(m)),
                             "dominant_coordinate": n} for m, n in zip(orbit.multipliers, names)]}


def bifurcation_csv(bifs) -> str:
    """bifurcations.csv's text from ``(branch label, Bifurcation)`` pairs (:data:`BIFURCATION_COLUMNS`)."""
    lines = [",".join(BIFURCATION_COLUMNS)]
    for label, b in bifs:
        lines.append(f"{b.type},{b.parameter:.10g},{_complex_text(b.multiplier)},{abs(b.multiplier):.8g},{label}")
    return "\n".join(lines) + "\n"


def basins_doc(b) -> dict:
    """basins.json's document of a :class:`~pistones.analysis.orbits.study.Basins` (with the small-basin flag)."""
    from pistones.analysis.orbits.study import SMALL_BASIN, SWING_THRESHOLD

    return {"n_starts": int(b.label.size), "attractors": b.attractors,
            "non_swinging_fraction": b.non_swinging_fraction,
            "non_swinging_basin_small": b.non_swinging_basin_small,
            "small_basin_threshold": SMALL_BASIN, "swing_threshold_rad": SWING_THRESHOLD,
            "gamma0": b.gamma0.tolist(), "phase": b.phase.tolist(), "label": b.label.tolist()}


#: figure captions of the reproduce report's orbits section, by file stem
REPORT_CAPTIONS = {
    "bifurcation": "Brute-force Poincare samples (gamma at crank angle 0, c_t swept up then down) with the continued "
                   "720-deg orbits (solid stable, dashed unstable) and the detected bifurcations.",
    "response": "Orbit amplitude max|gamma| along the continued branch against c_t.",
    "basins": "Which attractor each start (initial swing amplitude and phase) settles on.",
    "orbit": "One cycle of the design's periodic orbit and its Floquet multipliers on the unit circle.",
}


def report_text(orbits_dir: Path, stability_dir: Path | None = None) -> str:
    """The reproduce report's text for the orbits stage: the orbit, the first instability on the c_t
    branch against the held-piston c_t,crit (from the stability stage, if it ran) and the basins."""
    import csv
    import json

    d = Path(orbits_dir)
    try:
        orbit = json.loads((d / "orbit.json").read_text())
    except (OSError, ValueError):
        return ""
    mu = orbit.get("multipliers") or [{}]
    parts = [f"Periodic orbit on the 720-deg cycle ({orbit.get('model')}, contact {orbit.get('contact_model')}) at "
             f"{orbit.get('parameter')} = {orbit.get('value'):g}: residual {orbit.get('residual', float('nan')):.1e}, "
             f"max|mu| = {mu[0].get('modulus', float('nan')):.3f} ({'stable' if orbit.get('stable') else 'unstable'}; "
             f"dominant {mu[0].get('dominant_coordinate')})."]
    try:
        with open(d / "bifurcations.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError:
        rows = []
    p1 = [r for r in rows if r.get("branch") == "period-1"]
    if p1:
        first = max(p1, key=lambda r: float(r["parameter"])) if orbit.get("parameter") == "nes.c_t" else p1[0]
        text = f"First instability on the continued branch: {first['type'].replace('_', ' ')} at {float(first['parameter']):.5g}"
        crit = None
        try:
            with open(Path(stability_dir) / "critical_damping.csv", newline="") as fh:
                for r in csv.DictReader(fh):
                    if abs(float(r["epsilon"]) - 12.5) < 1e-9 and abs(float(r["rpm"]) - 3000.0) < 1e-6:
                        crit = float(r["c_t_critical"])
        except (OSError, ValueError, KeyError, TypeError):
            crit = None
        if crit is not None and orbit.get("parameter") == "nes.c_t":
            text += (f", against the held-piston c_t,crit = {crit:.5g} (`pistones stability`): the full model's piston is "
                     "not held, so the pendulum is also forced directly and the symmetry-breaking instability "
                     "becomes a fold (docs/orbits.md)")
        parts.append(text + ".")
    elif rows == [] and (d / "bifurcations.csv").exists():
        parts.append("No bifurcation on the continued branch.")
    try:
        b = json.loads((d / "basins.json").read_text())
        parts.append(f"Basins: {len(b['attractors'])} attractors from {b['n_starts']} starts; "
                     f"{100 * b['non_swinging_fraction']:.0f} % reach the non-swinging state"
                     + (" (small basin: flagged)." if b["non_swinging_basin_small"] else "."))
    except (OSError, ValueError, KeyError):
        pass
    return " ".join(parts)


def write_all(out: Path, flow, orbit, branches, bifs, brute, basins, *, command: str, plots: bool = True,
              liouville: dict | None = None) -> list[str]:
    """Write every output into ``out``; returns the file names written. ``liouville``: the wet orbit's
    :func:`~pistones.analysis.orbits.liouville.liouville_check` (orbit.json ``liouville``, orbits.nc attributes)."""
    from pistones.analysis.io import save_figure, write_json, write_netcdf, write_text, json_safe

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    doc = orbit_doc(flow, orbit)
    doc["command"] = command
    if basins is not None:
        doc["non_swinging_basin_small"] = basins.non_swinging_basin_small
    if liouville is not None:
        doc["liouville"] = liouville
    write_json(out / "orbit.json", json_safe(doc))
    written.append("orbit.json")
    ds = branches_dataset(flow, branches)
    if ds is not None:
        if brute is not None:
            ds = ds.assign_coords(brute_parameter=("brute_parameter", brute[0]))
            ds["poincare"] = (("brute_parameter", "sample"), brute[1],
                              {"long_name": f"{'gamma' if flow.nes else 'e_t'} at crank angle 0, last cycles"})
        ds.attrs["command"] = command
        if liouville is not None:
            ds.attrs.update({f"liouville_{k}": float(liouville[k]) for k in
                             ("window_max_difference", "tolerance", "period_trace_integral",
                              "period_log_prod_multipliers")})
            ds.attrs["liouville_holds"] = int(liouville["holds"])
            ds.attrs["liouville_windows"] = len(liouville["windows"])
        write_netcdf(out / "orbits.nc", ds)
        written.append("orbits.nc")
        write_text(out / "bifurcations.csv", bifurcation_csv(bifs))
        written.append("bifurcations.csv")
    if basins is not None:
        write_json(out / "basins.json", json_safe(basins_doc(basins)))
        written.append("basins.json")
    if plots:
        import matplotlib

        matplotlib.use("Agg")
        from pistones.analysis.plots import orbits as plots_mod

        save_figure(out / "orbit.png", plots_mod.orbit_figure(flow, orbit))
        written.append("orbit.png")
        if branches:
            save_figure(out / "bifurcation.png", plots_mod.bifurcation_figure(flow, branches, brute, bifs))
            save_figure(out / "response.png", plots_mod.response_figure(flow, branches))
            written += ["bifurcation.png", "response.png"]
        if basins is not None:
            save_figure(out / "basins.png", plots_mod.basins_figure(basins))
            written.append("basins.png")
    return written
