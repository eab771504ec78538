"""The skirt's oil film at chosen crank angles of a wet run: the full pressure and film fields.

A wet run (``contact.model = "reynolds"``) stores the film's integrated loads per output point
(``h_min_TS``, ``W_TS``, ...), not the fields. :func:`film_snapshots` re-solves the film at
chosen crank angles of the run's last cycle from the stored skirt state (eccentricities, their
rates) and the pin speed of the slider-crank (docs/model.md s.1), with the same kernel the run
used (:func:`pistones.models.film.skirt_film`), so the maps show the state the run was in.
A mass-conserving run (``lube.cavitation = "mass-conserving"``) has the film's fill as a state, and a
dynamic elastic run (``lube.elasticity = "dynamic"``) its content, which the history does not store: their
maps are the film at that state. The direct ODE's come from one more cycle after the run's end
(:func:`fill_snapshots`' extra cycle; :func:`pistones.analysis.backends.ode.content_run.content_snapshots`),
Exudyn's from the fill or content record of the run's last cycle (``film_state["fill_record"]``,
``["content_record"]``). A full-film re-solve at the motion would be another film wherever the run's has
cavitated or starved.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from pistones.models.kinematics import pin_motion

__all__ = ["default_film_angles", "film_snapshots", "fill_snapshots", "maps_from_extra_cycle", "record_snapshots"]


def default_film_angles(history) -> list[float]:
    """Cycle angles (deg) worth a look in the last cycle: the thinnest TS film, the thinnest ATS film, and
    15 deg after firing TDC (the peak gas load)."""
    last = _last_cycle(history)
    ang = last["cycle_angle_deg"].values
    out = [float(ang[int(np.nanargmin(last["h_min_TS"].values))]),
           float(ang[int(np.nanargmin(last["h_min_ATS"].values))]), 15.0]
    return list(dict.fromkeys(round(a, 6) for a in out))


def _stored(history):
    """The history's points that carry a film state: a failed run's history ends in null rows (its
    unfinished cycles)."""
    return history.where(np.isfinite(history["h_min_TS"]) & np.isfinite(history["h_min_ATS"]), drop=True)


def maps_from_extra_cycle(result) -> bool:
    """Whether :func:`film_snapshots` draws ``result``'s maps from one more cycle after its end (the direct ODE's
    mass-conserving and dynamic elastic runs, whose fill or content the history does not store): a failed run
    then has no end state to start it from."""
    fs = result.film_state or {}
    return "content_end" in fs or (result.params.lube.cavitation == "mass-conserving" and "y_end" in fs)


def has_film_state(history) -> bool:
    """Whether a wet run's stored history has a point with a film state to draw (a failed run may have none)."""
    return history is not None and "h_min_TS" in history and _stored(history).sizes.get("crank_angle_deg", 0) > 0


def _last_cycle(history):
    """The stored points of the last cycle the run reached, the points without a film state left out first.

    Raises ValueError if no stored point has one (the run failed before its first output point).
    """
    h = _stored(history)
    if h.sizes.get("crank_angle_deg", 0) == 0:
        raise ValueError("film snapshots: the run stored no film state (it failed before its first output point)")
    return h.where(h["cycle"] == int(h["cycle"].max()), drop=True)


def checked_angles(angles_deg) -> list[float]:
    """Cycle angles as floats; ValueError naming the first outside [0, 720) deg."""
    angles = [float(a) for a in angles_deg]
    bad = [a for a in angles if not 0.0 <= a < 720.0]
    if bad:
        raise ValueError(f"film angle {bad[0]!r} deg: must lie in [0, 720)")
    return angles


def extra_cycle(params):
    """What the extra cycle of the fill snapshots integrates on: the run's parameters for one cycle, their pressure
    table and that cycle's schedule."""
    from pistones.analysis.backends.ode import integrator as ode
    from pistones.models.pressure import pressure_table

    p = params.with_values({"run.cycles": 1, "run.stat_cycles": 1})
    tab = pressure_table(p)
    return p, tab, ode.cycle_schedule(p, tab, 1)


def film_snapshots(result, angles_deg: Sequence[float] | None = None):
    """The film fields at cycle angles of the run's last cycle.

    Parameters
    ----------
    result : SimulationResult
        A wet run with a stored history (``contact.model = "reynolds"``).
    angles_deg : sequence of float, optional
        Cycle angles in [0, 720) deg (default :func:`default_film_angles`); each is taken at
        the nearest stored output point.

    Returns
    -------
    list of (str, SkirtFilmResult)
        A label (cycle and angle) and the film of each angle. For a dynamic elastic run
        (``film_state["content_end"]``, ``lube.elasticity = "dynamic"``) the content film's own pressure,
        deformed gap and loads at each angle of one more cycle from the run's end (the content is a state
        the history does not store; for a run settled into its periodic response that cycle is the last
        one repeated), labelled as the content film's; otherwise the film re-solved at the stored state.

    Raises
    ------
    ValueError
        If the run is dry, has no history, or an angle lies outside [0, 720), or a dynamic run failed
        (no end state to integrate its extra cycle from).
    """
    from pistones.models.film import skirt_film

    params = result.params
    if params.contact.model != "reynolds":
        raise ValueError("film snapshots need a wet run (contact.model = 'reynolds')")
    h = result.history
    if h is None or "h_min_TS" not in h:
        raise ValueError("film snapshots need the run's stored history with the film variables")
    angles = default_film_angles(h) if angles_deg is None else checked_angles(angles_deg)
    if "content_end" in (result.film_state or {}):
        return _content_film_maps(result, angles)
    if "content_record" in (result.film_state or {}):
        return _content_film_maps(result, angles, recorded=True)
    if "fill_record" in (result.film_state or {}):
        return [(lab, res) for lab, res, _ in _fill_record_films(result, angles)]
    if params.lube.cavitation == "mass-conserving" and "y_end" in (result.film_state or {}):
        return [(lab, res) for lab, res, _ in _extra_cycle_films(result, angles)]
    last = _last_cycle(h)
    last_cycle = int(last["cycle"].max())
    out = []
    for a in angles:
        i = int(np.argmin(np.abs(last["cycle_angle_deg"].values - a)))
        pt = last.isel(crank_angle_deg=i)
        theta = np.radians(float(pt["crank_angle_deg"].values))
        xd = pin_motion(params, theta)[1]
        res = skirt_film(params, float(pt["e_t"].values), float(pt["e_b"].values), float(pt["e_t_dot"].values),
                         float(pt["e_b_dot"].values), float(xd))
        out.append((f"cycle {last_cycle}, {float(pt['cycle_angle_deg'].values):.1f} deg", res))
    return out


def _content_film_maps(result, angles, recorded=False):
    """:func:`film_snapshots` of a dynamic run: the content film's fields at ``angles`` as
    :class:`~pistones.models.film.SkirtFilmResult` (asperity pressure from the deformed gap, as the kernel's), from one
    more cycle of the direct ODE's run or, ``recorded``, from an Exudyn run's recorded last cycle
    (:func:`record_snapshots`)."""
    from pistones.models.film.asperity import gt_f52
    from pistones.models.film.skirt import FP_KASP, FP_SIGMA, OUT_NAMES, SkirtFilmResult, pack_film_params

    if recorded:
        snaps = record_snapshots(result, angles)
    else:
        from pistones.analysis.backends.ode.content_run import content_snapshots

        if not result.success:
            raise ValueError("film maps of the content film need a run that finished: the extra cycle would start "
                             "from the state where it stopped")
        snaps = content_snapshots(result, angles, "film snapshots")
    FP = pack_film_params(result.params, richardson=False)
    kasp, sigma = FP[FP_KASP], FP[FP_SIGMA]
    out = []
    for snap in snaps:
        lam = snap["h"] * (1.0 / sigma)                   # the kernel's Lambda = h / sigma
        pa = np.zeros_like(lam) if kasp == 0.0 else np.where(lam >= 4.0, 0.0, kasp * gt_f52(np.minimum(lam, 4.0)))
        for a in (snap["psi"], snap["y"], snap["pressure"], snap["h"], pa):
            a.setflags(write=False)
        res = SkirtFilmResult(psi=snap["psi"], y=snap["y"], pressure=snap["pressure"], asperity_pressure=pa,
                              h=snap["h"], loads={k: float(snap["fout"][i]) for i, k in enumerate(OUT_NAMES)})
        out.append((snap["label"] if recorded else
                    f"content film, cycle {result.params.run.cycles + 1}, {snap['angle']:.1f} deg", res))
    return out


def record_snapshots(result, angles):
    """The content film at cycle angles of an Exudyn dynamic elastic run (``film_state["content_record"]``, the
    contents of its last stored cycle, :meth:`~pistones.models.components.skirt_film.SkirtFilm.content_record`): at
    each angle the nearest recorded output point, the content kernel evaluated there with the step's ends' film (the
    same kernel, :func:`~pistones.models.components.skirt_film._content_kernel`). The dicts of
    :func:`~pistones.analysis.backends.ode.content_run.content_snapshots` (``angle`` the point's), with a ``label``."""
    from pistones.models.components.skirt_film import _content_kernel
    from pistones.models.film import content_skirt as cs
    from pistones.models.film.skirt import N_OUT, pack_film_params

    rec = result.film_state["content_record"]
    p = result.params
    FP = pack_film_params(p, richardson=False)
    comp = 1.0 / p.lube.skirt_stiffness
    supply = p.lube.supply == "liner-film"
    n = cs.n_content(FP)
    work, fout, dc, extra = cs.work_for(p, FP), np.zeros(N_OUT), np.zeros(n), np.zeros(cs.N_EXTRA)
    psi, yy = content_grid(FP)
    ang = rec["cycle_angle_deg"]
    out = []
    for a in checked_angles(angles):
        i = int(np.argmin(np.abs(ang - a)))
        _content_kernel(float(rec["e_t"][i]), float(rec["e_b"][i]), float(rec["u"][i]), FP, comp,
                        np.ascontiguousarray(rec["y"][i, :n]), dc, work, fout, extra,
                        np.ascontiguousarray(rec["g"][i]), supply)
        half = cs.side_fields(FP, work).transpose(1, 0, 2, 3)            # (side, p/h/theta, m + 1, ny + 1)
        fields = np.concatenate([half, half[:, :, -2::-1]], axis=2)
        out.append({"angle": float(ang[i]), "psi": psi.copy(), "y": yy.copy(), "pressure": fields[:, 0].copy(),
                    "h": fields[:, 1].copy(), "theta": fields[:, 2].copy(), "fout": fout.copy(),
                    "label": f"content film (Exudyn record), cycle {rec['cycle']}, {float(ang[i]):.1f} deg"})
    return out


def content_grid(FP):
    """The whole sides' node angles ``psi`` (2, n_circ + 1; TS about 0, ATS about pi, rad) and axial positions ``y``
    (n_axial + 1, m from the skirt top) of the film parameters ``FP``: where a content snapshot's mirrored fields sit."""
    from pistones.models.film.skirt import FP_HALF_ARC, FP_LS, FP_NC, FP_NY

    m, ny, hw = int(FP[FP_NC]) // 2, int(FP[FP_NY]), FP[FP_HALF_ARC]
    psi = np.stack([np.linspace(-hw, hw, 2 * m + 1), np.linspace(np.pi - hw, np.pi + hw, 2 * m + 1)])
    return psi, np.linspace(0.0, FP[FP_LS], ny + 1)


def fill_fields(snap) -> dict:
    """A content-film snapshot's fields for the fill figure: ``psi``, ``y``, ``pressure``, ``h`` and ``fill`` (the fill
    capped at 1, NaN on the circumferential edges, which hold no oil: p = 0 there)."""
    fill = np.minimum(snap["theta"], 1.0)
    fill[:, 0, :] = np.nan
    fill[:, -1, :] = np.nan
    return {"psi": snap["psi"], "y": snap["y"], "pressure": snap["pressure"], "h": snap["h"], "fill": fill}


def fill_snapshots(result, angles_deg: Sequence[float] | None = None):
    """Pressure and fill fraction of both skirt sides at cycle angles of the mass-conserving film.

    The fill fraction is a state of the run (not stored per output point), so this integrates
    **one more cycle** from the run's end state (``result.film_state``: the state vector and, with
    the liner-film supply, the liner film), stopping at each angle in turn, and solves the film
    there with the run's kernel. For a run that has settled into its periodic response that
    cycle is the run's last one repeated.

    Parameters
    ----------
    result : SimulationResult
        A mass-conserving wet run of the direct ODE (``lube.cavitation = "mass-conserving"``).
    angles_deg : sequence of float, optional
        Cycle angles in [0, 720) deg (default: 15, 180, 375, 540: after firing TDC, BDC, after
        the gas-exchange TDC, BDC).

    Returns
    -------
    list of (str, dict)
        A label and per angle ``psi`` (2, n_circ + 1) rad, ``y`` (n_axial + 1) m, ``pressure`` and
        ``fill`` (2, n_circ + 1, n_axial + 1) (Pa, -), ``h`` (m).
    """
    params = result.params
    if "content_end" in result.film_state:
        # the content film (lube.elasticity = "dynamic"): its own state layout and kernel
        from pistones.analysis.backends.ode.content_run import fill_snapshots_dynamic

        return fill_snapshots_dynamic(result, angles_deg)
    if "content_record" in result.film_state:
        # Exudyn's content film: its recorded last cycle (no extra cycle: the record holds the contents)
        angles = [15.0, 180.0, 375.0, 540.0] if angles_deg is None else sorted(float(a) for a in angles_deg)
        return [(s["label"], fill_fields(s)) for s in record_snapshots(result, angles)]
    angles = [15.0, 180.0, 375.0, 540.0] if angles_deg is None else sorted(checked_angles(angles_deg))
    if "fill_record" in result.film_state:
        # Exudyn's mass-conserving film: its recorded last cycle
        return [(lab, _fill_dict(res, th)) for lab, res, th in _fill_record_films(result, angles)]
    if params.lube.cavitation != "mass-conserving" or "y_end" not in result.film_state:
        raise ValueError("fill snapshots need a mass-conserving wet run of the direct ODE")
    return [(lab, _fill_dict(res, th)) for lab, res, th in _extra_cycle_films(result, angles)]


def _fill_dict(res, theta):
    """:func:`fill_snapshots`' fields from a film result and its fine grid's fill ``theta`` (2, m + 1, ny + 1), the
    half grid mirrored (:func:`fill_fields`)."""
    return fill_fields({"psi": res.psi, "y": res.y, "pressure": np.array(res.pressure), "h": np.array(res.h),
                        "theta": np.concatenate([theta, theta[:, -2::-1]], axis=1)})


def _fine_fill(params, theta):
    """The fine half grids' fill (2, m + 1, ny + 1) of the fill states (the kernel's layout: fine, then coarse)."""
    from pistones.models.film import skirt as sk

    FP = sk.pack_film_params(params)
    m, ny = int(FP[sk.FP_NC]) // 2, int(FP[sk.FP_NY])
    nh = (m + 1) * (ny + 1)
    return np.asarray(theta, dtype=float)[:2 * nh].reshape(2, m + 1, ny + 1)


def _extra_cycle_films(result, angles):
    """The direct ODE's rigid mass-conserving run: one more cycle from its end state (``film_state["y_end"]`` and,
    with the liner-film supply, the liner), stopping at each angle in increasing order, and the film there with
    the run's fill (:func:`~pistones.models.film.skirt_film` with ``theta``). ``(label, SkirtFilmResult, fine
    fill)`` per angle, in the order of ``angles``."""
    from pistones.analysis.backends.ode import integrator as ode
    from pistones.analysis.backends.ode import wet
    from pistones.analysis.backends.ode.loop import S_STATUS
    from pistones.analysis.backends.ode.wet_run import _STATUS as STATUS_TEXT
    from pistones.models.equations import pack_params
    from pistones.models.film import skirt as sk
    from pistones.models.film import skirt_film
    from pistones.models.film.supply import liner_slot

    params = result.params
    if not result.success:
        raise ValueError("film maps of the mass-conserving film need a run that finished: the extra cycle would "
                         "start from the state where it stopped")
    p, tab, s = extra_cycle(params)
    FP = sk.pack_film_params(p)
    fwork = sk.film_work(FP)
    if "liner" in result.film_state:
        o = liner_slot(FP)
        fwork[o:o + result.film_state["liner"].size] = result.film_state["liner"].ravel()
    args = wet.make_args(pack_params(p, result.nes), tab, FP, fwork)
    y = np.array(result.film_state["y_end"], dtype=float)
    T = p.engine.cycle_time
    max_step = wet.MAX_STEP_DEG / 720.0 * T
    no = np.zeros(1, dtype=np.bool_)
    opts = ode.Options(p.solver.rtol, ode.atol_vector(p), 1e-3 * max_step, max_step, 10 ** 7, no, no)
    nt = sk.n_theta(FP)
    t_prev = float(s.seg_t0[0])
    out = [None] * len(angles)
    for q in sorted(range(len(angles)), key=lambda q: angles[q]):
        a = float(angles[q])
        t_a = float(s.seg_t0[0]) + a / 720.0 * T
        part = ode.schedule_window(s, t_prev, t_a)
        if part is not None:
            _, _, y, st = wet.integrate_wet(y, args, part, opts)
            if st[S_STATUS] != 0:
                why = STATUS_TEXT.get(int(st[S_STATUS]), f"status {int(st[S_STATUS])}")
                raise RuntimeError(f"fill snapshots: the extra cycle failed before {a:g} deg ({why})")
        t_prev = t_a
        xd = pin_motion(p, p.engine.omega * t_a)[1]
        theta = y[wet.N_STATE:wet.N_STATE + nt]
        res = skirt_film(p, y[0], y[1], y[3], y[4], float(xd), theta=theta)
        out[q] = (f"mass-conserving film, cycle {params.run.cycles + 1}, {a:.1f} deg", res, _fine_fill(p, theta))
    return out


def _fill_record_films(result, angles):
    """Exudyn's rigid mass-conserving run (``film_state["fill_record"]``, the fill node's record of the last cycle,
    :meth:`~pistones.models.components.skirt_film.SkirtFilm.fill_record`): at each angle the nearest recorded output
    point and the film there with its fill. ``(label, SkirtFilmResult, fine fill)`` per angle."""
    from pistones.models.film import skirt_film

    rec = result.film_state["fill_record"]
    p = result.params
    ang = rec["cycle_angle_deg"]
    out = []
    for a in checked_angles(angles):
        i = int(np.argmin(np.abs(ang - a)))
        res = skirt_film(p, rec["e_t"][i], rec["e_b"][i], rec["e_t_dot"][i], rec["e_b_dot"][i], rec["u"][i],
                         theta=rec["theta"][i])
        out.append((f"mass-conserving film (Exudyn record), cycle {rec['cycle']}, {float(ang[i]):.1f} deg", res,
                    _fine_fill(p, rec["theta"][i])))
    return out
