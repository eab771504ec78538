"""The Exudyn multibody backend: build a model script's system, solve, package a result.

>>> from pistones.models import default_params
>>> res = run_exudyn(default_params(), nes=True, cycles=3)
>>> res.backend, res.metrics["noi_top"]

The model comes from a *model script* (``models/piston_2dof.py``, ``models/piston_nes.py``,
or a user's edited copy): a Python file defining ``build(mbs, params, table) -> Model``
(docs/exudyn.md, "Script protocol"). Force laws and kinematics run as Exudyn symbolic user
functions (C++); ``python_callbacks=True`` wraps each of them in a Python callback instead
(slower; kept for comparison and as the fallback for laws that cannot be recorded).

Two formulations (``formulation``; docs/exudyn.md). ``"components"``: Exudyn's implicit
generalized-alpha with fixed steps, spectral radius 1 (no numerical damping: the contact
damping ratio is only 0.003), modified Newton with a tolerance tied to the step
(:func:`newton_tolerance`). The step follows from ``params.solver.rtol`` by :func:`step_deg`
(the accuracy study in docs/exudyn.md): an integer number of steps per output sample, so the
sensors record exactly on the output grid. ``"minimal"``: the constraint-free
minimal-coordinate model, integrated by Exudyn's adaptive DOPRI5 at ``solver.rtol``/``atol``
(:mod:`pistones.analysis.backends.exudyn.minimal`).

With ``contact.model = "reynolds"`` the shipped component scripts build the oil film
(:class:`~pistones.models.components.skirt_film.SkirtFilm`) instead of the four corners; the
minimal formulation has no film and refuses it, and so does a script that builds none. The
film run's read-out and metrics: :mod:`pistones.analysis.backends.exudyn.film`.

Read-out (components): :mod:`.readout`. Every runner packages its result through
:func:`pistones.analysis.backends.result.package_result`; the per-cycle metrics come from the
sampled history (:func:`~pistones.analysis.backends.result.history_cycle_metrics`).
"""
from __future__ import annotations

import importlib.util
import math
import time
from pathlib import Path

import numpy as np

from pistones.models.params import ParameterError, Params

from pistones.analysis.backends.exudyn.readout import add_sensors, grid_dataset, sensor_history
from pistones.analysis.backends.result import SimulationResult, cycle_masks, history_cycle_metrics, package_result
from pistones.analysis.provenance import file_sha256

import pistones.models as _models_pkg

#: where the shipped model scripts live (found through the import system, not by relative path)
MODELS_DIR = Path(_models_pkg.__file__).resolve().parent
DEFAULT_SCRIPTS = {False: MODELS_DIR / "piston_2dof.py", True: MODELS_DIR / "piston_nes.py"}
#: the constraint-free minimal-coordinate scripts (adaptive DOPRI5; docs/exudyn.md)
MINIMAL_SCRIPTS = {False: MODELS_DIR / "piston_2dof_minimal.py", True: MODELS_DIR / "piston_nes_minimal.py"}
#: ``formulation`` choices of :func:`run_exudyn` -> shipped scripts
FORMULATIONS = {"components": DEFAULT_SCRIPTS, "minimal": MINIMAL_SCRIPTS}

#: the rotor absorber's shipped script (``nes.absorber = "rotor"``; components formulation only)
ROTOR_SCRIPT = MODELS_DIR / "piston_rotor.py"


def shipped_script(params: Params, nes: bool, formulation: str = "components") -> Path:
    """The shipped model script for the model kind: 2-DOF, pendulum NES or rotor absorber (``nes.absorber``)."""
    if nes and params.nes.absorber == "rotor":
        if formulation != "components":
            raise ParameterError(f"nes.absorber = 'rotor': the {formulation} formulation has no rotor absorber; "
                                 "use the components formulation (models/piston_rotor.py)")
        return ROTOR_SCRIPT
    return FORMULATIONS[formulation][bool(nes)]


#: step (deg of crank angle) at the reference tolerance rtol = 1e-8; GA is 2nd order, so the
#: step scales with sqrt(rtol) (docs/exudyn.md, accuracy study)
STEP_DEG_AT_1E8 = 0.1
STEP_DEG_MAX = 0.1
#: GA spectral radius when the side force is read from a rod constraint's Lagrange multiplier
#: (``distance``/``rigid_rod`` linkages). At 1 the multiplier carries an undamped odd-even
#: oscillation (+-1000 N at the 0.1-deg step, its mean the physical force); 0.98 damps it
#: within ~10 deg while its numerical damping at the contact frequencies stays far below the
#: step error (docs/exudyn.md, "Rigid connecting rod")
SPECTRAL_RADIUS_ROD = 0.98

#: ``--rod`` choices of ``pistones simulate`` -> ``linkage`` of the shipped model scripts
ROD_LINKAGES = {"massless": "reduced", "rigid": "rigid_rod"}


#: GA Newton relative tolerance at the 0.1-deg step. Measured (3-DOF, first power stroke,
#: docs/exudyn.md): against Newton 1e-10 the trajectory moves by 0.16 nm at 1e-8, 3.3 nm at
#: 1e-6, 19 nm at 1e-5, 560 nm at 1e-4, while the step itself errs by ~10 um; 1e-5 keeps the
#: Newton error ~500x below the step's and needs 1.9 instead of 3.3 iterations per step
NEWTON_RTOL_AT_STEP_MAX = 1e-5


#: Newton relative tolerance of the rod linkages (their side force is a Lagrange multiplier)
NEWTON_RTOL_ROD = 1e-8


def newton_tolerance(step: float) -> float:
    """GA Newton relative tolerance for a step of ``step`` deg.

    The GA error over a stroke falls as step^2 while the Newton errors of its 1/step steps
    add up, so the tolerance falls as step^3 to keep their ratio: ``1e-5 (step/0.1 deg)^3``,
    within [1e-10, 1e-5].
    """
    return min(NEWTON_RTOL_AT_STEP_MAX, max(1e-10, NEWTON_RTOL_AT_STEP_MAX * (step / STEP_DEG_MAX) ** 3))


def step_deg(params: Params) -> float:
    """Fixed GA step (deg) from ``solver.rtol``: ``0.1 deg * sqrt(rtol/1e-8)``, at most 0.1 deg."""
    return min(STEP_DEG_MAX, STEP_DEG_AT_1E8 * math.sqrt(params.solver.rtol / 1e-8))


def rod_build_kwargs(rod: str | None) -> dict:
    """``build_kwargs`` for a ``--rod`` choice (``None`` -> the script's default linkage).

    ``"massless"``: the reduced model's massless rod (docs/model.md s.3); ``"rigid"``: the rigid rod
    with ``engine.rod_mass``, ``rod_inertia``, ``rod_cg`` (Exudyn only).
    """
    if rod is None:
        return {}
    if rod not in ROD_LINKAGES:
        raise ParameterError(f"rod {rod!r}: use one of {', '.join(ROD_LINKAGES)}")
    return {"linkage": ROD_LINKAGES[rod]}


def load_script(path: str | Path):
    """Import a model script and return its ``build`` function (ParameterError if unusable)."""
    from pistones.models.params import MAX_SCRIPT_BYTES, check_input_file

    path = Path(path)
    if not path.exists():
        raise ParameterError(f"model script {str(path)[:200]!r} not found")
    check_input_file(path, "model script", MAX_SCRIPT_BYTES)     # a regular file of at most 1 MiB
    spec = importlib.util.spec_from_file_location(f"pistones_model_{path.stem}", path)
    if spec is None or spec.loader is None:
        raise ParameterError(f"model script {str(path)!r}: not a Python file (.py)")
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except (Exception, SystemExit) as exc:  # the user's script: report, do not crash with a traceback
        raise ParameterError(f"model script {path.name}: {type(exc).__name__}: {exc}") from None
    build = getattr(module, "build", None)
    if not callable(build):
        raise ParameterError(f"model script {path.name} defines no build(mbs, params, table) function")
    return build


def build_system(params: Params, *, nes: bool, table, model_script=None, python_callbacks: bool = False,
                 build_kwargs: dict | None = None, formulation: str = "components"):
    """A fresh ``SystemContainer``, its ``mbs`` and the assembled :class:`Model` (not yet solved)."""
    import exudyn as exu

    if formulation not in FORMULATIONS:
        raise ParameterError(f"formulation {formulation!r}: use one of {', '.join(FORMULATIONS)}")
    if nes and params.nes.pivot_friction > 0.0 and formulation != "components" and model_script is None:
        raise ParameterError(f"nes.pivot_friction = {params.nes.pivot_friction!r}: the pivot friction is in the direct "
                             f"ODE and the Exudyn components formulation, not in --formulation {formulation}")
    build = load_script(model_script or shipped_script(params, nes, formulation))
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    mbs.variables["pistones.python_callbacks"] = bool(python_callbacks)
    name = Path(model_script or FORMULATIONS[formulation][bool(nes)]).name
    try:
        model = build(mbs, params, table, **(build_kwargs or {}))
    except SystemExit as exc:  # a script must not end pistones (it would exit silently)
        raise ParameterError(f"model script {name}: build() called SystemExit({exc.code!r})") from None
    from pistones.models.components import Model
    from pistones.models.components.minimal import MinimalPiston

    if not isinstance(model, (Model, MinimalPiston)):
        raise ParameterError(f"model script {name}: build() must return a Model "
                             f"(pistones.models.components.Model), not {type(model).__name__}")
    if nes and params.nes.pivot_friction > 0.0 and (not isinstance(model, Model) or not pre_step_hooks(model)):
        raise ParameterError(f"nes.pivot_friction = {params.nes.pivot_friction!r}: model script {name} builds no "
                             "pivot friction (pass pivot_mu_r and absorber to its TorsionSpring, as "
                             "models/piston_nes.py does)")
    return sc, mbs, model


def model_label(dof: int, pendulums: int) -> str:
    """``"2-DOF"``, ``"3-DOF NES"``, ``"4-DOF NES (2 pendulums)"``: a model named by what it has."""
    if not pendulums:
        return f"{dof}-DOF"
    return f"{dof}-DOF NES" + (f" ({pendulums} pendulums)" if pendulums > 1 else "")


def describe_model(model, mbs) -> dict:
    """What an assembled model is, for the run's provenance (``model_script`` in summary.json).

    ``kind`` (``"2dof"``, ``"3dof-nes"``, ``"4dof-nes"`` ...), ``dof``, ``pendulums`` (how many
    are listed), ``label``, ``formulation``, ``linkage``, ``contacts`` (their keys), ``built``
    (the values the system really uses, :meth:`Model.built_parameters`; one entry per
    pendulum) and ``warnings`` (e.g. a rigid body built but not listed as a pendulum).
    """
    if getattr(model, "formulation", None) == "minimal":
        c = model.constants
        pend = 1 if c.nes else 0
        built = {"piston.m_pis": float(c.m_pis), "piston.i_pis": float(c.i_pis), "piston.m_pin": float(c.m - c.m_pis)}
        if pend:
            built.update({"nes.m_t": float(c.m_t), "nes.length": float(c.lt), "nes.k_t": float(c.k_t),
                          "nes.c_t": float(c.c_t)})
        built.update({f"contact.{k}.height": float(h) for k, (_, h) in zip(model.contact_names, c.contacts)})
        dof, contacts, linkage, unlisted = int(model.n), list(model.contact_names), "reduced", []
    else:
        pend = len(model.pendulums)
        built = model.built_parameters(mbs) if hasattr(model, "built_parameters") else {}
        dof = int(getattr(model, "degrees_of_freedom", 2 + pend))
        contacts, linkage = list(model.contacts), getattr(model.crank, "kind", "reduced")
        unlisted = model.unlisted_bodies(mbs) if hasattr(model, "unlisted_bodies") else []
    warnings = [f"the script builds a rigid body ({name}) that is not the piston nor listed in pendulums=[...]: "
                f"it moves in the simulation, but the run is reported as {model_label(dof, pend)} and ignores it"
                for _, name in unlisted]
    return {"kind": f"{dof}dof-nes" if pend else "2dof", "dof": dof, "pendulums": pend, "label": model_label(dof, pend),
            "formulation": getattr(model, "formulation", "components"), "linkage": linkage, "contacts": contacts,
            "built": built, "warnings": warnings}


def script_model(params: Params, model_script, *, nes: bool = True, table=None, formulation: str = "components") -> dict:
    """:func:`describe_model` of a script's model, found by building it without solving."""
    if table is None:
        from pistones.models.pressure import pressure_table

        table = pressure_table(params)
    sc, mbs, model = build_system(params, nes=nes, table=table, model_script=model_script, formulation=formulation)
    info = describe_model(model, mbs)
    del model, mbs, sc
    return info


def model_has_pendulum(params: Params, model_script, table=None) -> bool:
    """Whether ``model_script`` builds a pendulum (its kind), found by building it without solving."""
    if table is None:
        from pistones.models.pressure import pressure_table

        table = pressure_table(params)
    sc, mbs, model = build_system(params, nes=True, table=table, model_script=model_script)
    kind = model.has_pendulum
    del model, mbs, sc
    return kind


def simulation_settings(params: Params, t_end: float, n_steps: int, write_dt: float, spectral_radius: float = 1.0,
                        newton_rtol: float = 1e-8):
    """Exudyn simulation settings of a run.

    Parameters
    ----------
    params : Params
        The parameter set (not read at present; kept so that settings may depend on it).
    t_end : float
        End time (s).
    n_steps : int
        Number of generalized-alpha steps; the step is ``t_end / n_steps`` (s).
    write_dt : float
        Sensor write period (s), the output grid step.
    spectral_radius : float, default 1.0
        Generalized-alpha spectral radius at infinity; 1 adds no numerical damping.
    newton_rtol : float, default 1e-8
        Relative tolerance of the Newton iterations (matched to the step's error by
        :func:`newton_tolerance`).

    Returns
    -------
    exudyn.SimulationSettings
        Quiet, no solution file, adaptive step only to halve a step whose Newton fails.
    """
    import exudyn as exu

    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    ti.numberOfSteps = int(n_steps)
    ti.endTime = float(t_end)
    ti.verboseMode = 0
    ti.generalizedAlpha.spectralRadius = float(spectral_radius)   # 1: no numerical damping
    ti.generalizedAlpha.computeInitialAccelerations = True
    ti.newton.relativeTolerance = float(newton_rtol)
    ti.newton.absoluteTolerance = 1e-2 * float(newton_rtol)
    ti.newton.useModifiedNewton = True
    ss.linearSolver.solverType = exu.LinearSolverType.EXUdense    # dense LU: the system has ~12 unknowns
    ti.adaptiveStep = True                            # only halves a step whose Newton fails
    ss.solution.file.write = False                    # never litter the cwd
    ss.solution.sensors.writePeriod = float(write_dt) * (1.0 - 1e-9)
    ss.show.statistics = False
    ss.show.computationTime = False
    return ss


def run_exudyn(params: Params, *, nes: bool = False, cycles: int | None = None, model_script=None,
               store: str = "default", evaluate: str = "all", pressure=None, python_callbacks: bool = False,
               step: float | None = None, build_kwargs: dict | None = None,
               end_deg: float | None = None, formulation: str = "components",
               progress: bool = False) -> SimulationResult:
    """Simulate with the Exudyn model; same result type and outputs as the direct ODE.

    Parameters
    ----------
    params : Params
    nes : bool
        Default script: ``piston_nes.py`` if True, else ``piston_2dof.py``.
    cycles : int, optional
        Overrides ``params.run.cycles``.
    model_script : path, optional
        A model script (``build(mbs, params, table) -> Model``).
    store, evaluate : str
        As in :func:`pistones.analysis.backends.ode.run.simulate`.
    pressure : PressureTable, optional
        A measured trace; default the Wiebe model of ``params``.
    python_callbacks : bool
        Python user functions instead of symbolic ones (slower).
    step : float, optional
        GA step in deg of crank angle; default :func:`step_deg`. Must divide
        ``run.output_step_deg``.
    build_kwargs : dict, optional
        Passed to ``build``; the shipped scripts take ``linkage`` = ``"reduced"`` (default),
        ``"distance"`` or ``"rigid_rod"`` (see :func:`rod_build_kwargs`).
    end_deg : float, optional
        Stop after this crank angle (deg) instead of ``cycles`` full cycles (short
        validation windows; the metrics of a cut cycle cover only the part simulated).
    progress : bool
        Show a progress bar over the engine cycles (component formulation; tqdm on stderr).
    formulation : {"components", "minimal"}
        Which shipped script runs when ``model_script`` is not given: the component
        assembly (generalized-alpha, fixed step) or the minimal-coordinate model (DOPRI5,
        adaptive; ``step`` does not apply). A script's model decides for itself.

    Returns
    -------
    SimulationResult
        ``backend="exudyn"``.
    """
    from pistones.models.pressure import pressure_table

    wet = params.contact.model == "reynolds"
    if wet and model_script is None and formulation == "minimal":
        # its explicit DOPRI5 cannot integrate the stiff squeeze film (docs/exudyn.md, "SkirtFilm")
        raise ParameterError("contact.model = 'reynolds': the minimal-coordinate Exudyn model has no oil film; "
                             "use formulation 'components'")
    if cycles is not None:
        params = params.with_values({"run.cycles": cycles}, source="run_exudyn")
    n = params.run.cycles
    table = pressure_table(params, pressure)
    store_mask, eval_mask = cycle_masks(n, store, evaluate, params.run.stat_cycles)
    out_deg = params.run.output_step_deg
    h_deg = step_deg(params) if step is None else float(step)
    k = max(1, int(round(out_deg / h_deg)))
    if abs(out_deg / k - h_deg) > 1e-9 * out_deg and step is not None:
        raise ParameterError(f"step {step!r} deg must divide run.output_step_deg = {out_deg!r} deg")
    gpc = int(round(720.0 / out_deg))
    grid_dt = params.engine.cycle_time / gpc

    sc, mbs, model = build_system(params, nes=nes, table=table, model_script=model_script,
                                  python_callbacks=python_callbacks, build_kwargs=build_kwargs,
                                  formulation=formulation)
    film = getattr(model, "film", None) is not None
    if wet and not film:
        # a script that builds no film would run the dry corners: refuse, never run dry
        raise ParameterError(f"contact.model = 'reynolds': model script "
                             f"{Path(model_script or shipped_script(params, nes, formulation)).name} builds no SkirtFilm")
    # the model's kind is what the script builds, not what the caller asked for
    nes = bool(getattr(model, "has_pendulum", getattr(model, "nes", nes)))
    script = Path(model_script or shipped_script(params, nes, formulation)).resolve()
    record = {"script": str(script), "sha256": file_sha256(script), **describe_model(model, mbs)}
    n_out = n * gpc
    if end_deg is not None:
        n_out = min(n_out, int(math.floor(end_deg / out_deg + 1e-9)) + 1)
    if getattr(model, "formulation", None) == "minimal":
        ok, message, solve_s, stats, history = _solve_minimal(mbs, model, params, n_out, grid_dt, gpc)
    else:
        ok, message, solve_s, stats, history = _solve_components(mbs, model, params, n_out=n_out, k=k,
                                                                 grid_dt=grid_dt, gpc=gpc, progress=progress)
    complete = history is not None and history.sizes["crank_angle_deg"] >= n_out
    if not complete and ok:
        ok, message = False, "sensor record incomplete"
    cyc = history_cycle_metrics(history, eval_mask, params, nes)
    if film:
        from pistones.analysis.backends.exudyn.film import film_cycle_metrics

        # the coupled film's power loss (not the dry estimate), film minima, asperity-contact onsets
        mc = params.lube.cavitation == "mass-conserving"
        cyc = film_cycle_metrics(cyc, history, params.friction.sigma, getattr(model.film, "fill_min", None),
                                 getattr(model.film, "side_loads", None) if mc else None, gpc)
        for k in ("min_fill_fraction", "asperity_share") if mc else ():
            if k not in cyc:                           # no read-out (no history): the columns, as on the ODE, NaN
                cyc = cyc.assign({k: ("cycle", np.full(cyc.sizes["cycle"], np.nan))})
    film_state = {}
    if film and history is not None and np.isfinite(history["e_t"].values).any():
        # the film's state over the last cycle, for its maps (film_snapshots): the dynamic elastic skirt's contents,
        # the mass-conserving film's fill
        from pistones.analysis.backends.exudyn.film import content_supply_metrics, fill_supply_metrics

        ct = getattr(model.film, "content", None)
        oil = None                                     # the states that hold the liner (liner-film supply)
        if ct is not None:
            if getattr(model.film, "_record", None) is not None:
                film_state["content_record"] = model.film.content_record(history)
            if ct.supply:
                # the oil balances from the boundaries' record
                cyc, oil = content_supply_metrics(cyc, ct), ct
        elif getattr(model.film, "fill_theta", None) is not None:
            film_state["fill_record"] = model.film.fill_record(history)
            # the film's oil balance (and, with the liner, the whole one) from the boundaries' record
            cyc = fill_supply_metrics(cyc, model.film.fill)
            oil = model.film.fill if model.film.fill.liner is not None else None
        if oil is not None:
            # the liner at the run's end (liner_film.png, summary)
            from pistones.models.film.supply import liner_grid

            film_state["liner"] = oil.liner.reshape(2, -1).copy()
            film_state["liner_x"] = liner_grid(oil.P)
    del model, mbs, sc                                 # symbolic functions die with the system
    result = package_result(params, nes=nes, backend="exudyn", history=history, cycle_metrics=cyc,
                            store_mask=store_mask, eval_mask=eval_mask, grid_per_cycle=gpc, success=ok,
                            message=message, solve_s=solve_s, stats=stats, pressure_source=table.source,
                            record=record, model_record=record, power_loss=not film)
    result.film_state.update(film_state)
    return result


def _solve_minimal(mbs, model, params: Params, n_out: int, grid_dt: float, gpc: int):
    """Solve the minimal-coordinate model (adaptive DOPRI5) and read its history on the grid.

    Returns ``(ok, message, solve_s, stats, history)``; ``history`` holds the samples up to
    where the solver got (None with fewer than two steps).
    """
    from pistones.analysis.backends.exudyn import minimal as exudyn_minimal

    ok, message, solve_s, stats, steps = exudyn_minimal.solve(mbs, model, params,
                                                               model.time_scale * (n_out - 1) * grid_dt)
    if not ok:
        _raise_if_stopped(None)
    history = None
    if len(steps[0]) >= 2:
        j = np.arange(n_out)
        j = j[j * grid_dt * model.time_scale <= steps[0][-1] * (1.0 + 1e-12)]
        q, q_th = exudyn_minimal.grid_states(model, steps, model.time_scale * grid_dt * j)
        history = grid_dataset(exudyn_minimal.history_values(model, params, j * grid_dt, q, q_th), params, grid_dt, gpc)
    return ok, message, solve_s, stats, history


def _solve_components(mbs, model, params: Params, *, n_out: int, k: int, grid_dt: float, gpc: int,
                      progress: bool):
    """Solve a component model by generalized-alpha, ``k`` fixed steps per output sample, and
    read its history from the sensors (:func:`.readout.sensor_history`).

    Returns ``(ok, message, solve_s, stats, history)``.
    """
    import exudyn as exu

    n = params.run.cycles
    sensors = add_sensors(mbs, model)
    mbs.Assemble()
    rho = 1.0 if model.crank.side_load is not None else SPECTRAL_RADIUS_ROD
    newton_rtol = newton_tolerance(params.run.output_step_deg / k)
    if model.crank.side_load is None:
        # the rod linkages' side force is a Lagrange multiplier, which converges more
        # slowly than the motion: at 1e-5 it is off by ~3.5 N (tests/analysis/backends/test_exudyn_rod.py)
        newton_rtol = min(newton_rtol, NEWTON_RTOL_ROD)
    ss = simulation_settings(params, n_out * grid_dt, n_out * k, grid_dt, spectral_radius=rho,
                             newton_rtol=newton_rtol)
    film = getattr(model, "film", None)
    if film is not None:
        from pistones.analysis.backends.exudyn.film import NEWTON_CONTRACTIVITY

        ss.timeIntegration.newton.modifiedNewtonContractivity = NEWTON_CONTRACTIVITY
    solver = exu.MainSolverImplicitSecondOrder()
    newton_jacobian = getattr(film, "newton_jacobian", None)
    if newton_jacobian is not None:
        # the dynamic elastic skirt: Exudyn's Jacobian plus the content block and its couplings (SkirtFilm)
        solver.SetUserFunctionComputeNewtonJacobian(mbs, newton_jacobian)
    hooks = pre_step_hooks(model)
    bar = _cycle_bar(mbs, n, params.engine.cycle_time, hooks) if progress else None
    if bar is None and hooks:
        def pre_step(mbs_, t):
            for hook in hooks:
                hook(mbs_, t)
            return True

        mbs.SetPreStepUserFunction(pre_step)
    t0 = time.perf_counter()
    try:
        ok = bool(solver.SolveSystem(mbs, ss))
        message = "success" if ok else f"Exudyn solver did not converge {_reached(solver, params)}"
    except Exception as exc:  # Exudyn raises on Newton failure below the minimum step
        if bar is not None:
            bar.close()
        _raise_if_stopped(exc)
        ok, message = False, f"Exudyn solver failed {_reached(solver, params)}: {exc}"
    solve_s = time.perf_counter() - t0
    if bar is not None:
        bar.close()
    if not ok:
        _raise_if_stopped(None)
    content = getattr(film, "content", None)
    if ok:
        # the last step's oil (no pre-step follows it); after a failed solve Exudyn's state is the failed step's
        # start, so nothing is closed and the unfinished cycle's balances stay NaN
        if content is not None and content.supply:
            content.close(mbs)        # the last step's end oil to the liner
        elif getattr(film, "fill", None) is not None and content is None:
            film.fill.close(mbs)      # the mass-conserving film's last step: its oil's bookkeeping
    if film is not None:
        film_stats = {"film_force_calls": int(film.calls[0]), "film_jacobian_calls": int(film.calls[1]),
                      "film_jacobian": film.jacobian}
        if content is not None:
            # the content film runs the fine half grids whatever lube.richardson says (recorded as the user set it)
            film_stats["film_richardson"] = False
            if content.supply:
                film_stats["liner_deficit"] = float(content.deficit)
    else:
        film_stats = {}
    out_deg = params.run.output_step_deg
    stats = {**film_stats, "formulation": "components", "solver": "generalized-alpha", "steps": int(n_out * k),
             "step_deg": out_deg / k, "linkage": model.crank.kind, "spectral_radius": rho,
             "newton_rtol": newton_rtol, "newton_iterations": int(solver.it.newtonStepsCount),
             "jacobians": int(solver.it.newtonJacobiCount)}
    data = {key: mbs.GetSensorStoredData(s) for key, s in sensors.items()}
    history = sensor_history(data, params, model, gpc, grid_dt, n, steps_per_sample=k)
    return ok, message, solve_s, stats, history


def _reached(solver, params: Params) -> str:
    """Where a failed solve stopped: ``"at 2.50 deg crank angle (t = 1.389e-04 s)"`` (the solver's current time)."""
    try:
        t = float(solver.it.currentTime)
    except (AttributeError, TypeError, ValueError):
        return "(time reached unknown)"
    return f"at {math.degrees(params.engine.omega * t):.2f} deg crank angle (t = {t:.4g} s)"


def pre_step_hooks(model) -> list:
    """The ``pre_step(mbs, t)`` methods of the model's parts that need one (:meth:`Model.pre_step_hooks
    <pistones.models.components.base.Model.pre_step_hooks>`)."""
    return model.pre_step_hooks()


def _cycle_bar(mbs, n: int, cycle_time: float, hooks=()):
    """A progress bar over the ``n`` engine cycles, advanced by a pre-step user function (tqdm on stderr)
    that also calls ``hooks`` (``hook(mbs, t)``) before each step."""
    from tqdm import tqdm

    bar = tqdm(total=n, desc="exudyn", unit="cycle", leave=False, dynamic_ncols=True, disable=None)
    shown = [0]

    def pre_step(mbs_, t):
        for hook in hooks:
            hook(mbs_, t)
        # a Python call per step (~1 us against ~30 us a step): the bar follows the cycles
        c = int(t / cycle_time)
        if c > shown[0]:
            bar.update(c - shown[0])
            shown[0] = c
        return True

    mbs.SetPreStepUserFunction(pre_step)
    return bar


def _raise_if_stopped(exc: BaseException | None) -> None:
    """A solve that failed because of Ctrl-C is an interrupt, not a failed simulation (issue 27 item 5).

    Ctrl-C raises KeyboardInterrupt inside a Python user function; Exudyn catches it and
    reports a failed step ("Error in Python USER FUNCTION ... SystemError", with its stack)
    or raises. The command line's handler remembers the interrupt
    (:func:`pistones.analysis.interrupt.interrupted`), and a KeyboardInterrupt along the
    exception's chain shows it too: either way the run is abandoned with KeyboardInterrupt,
    so ``simulate`` writes nothing (exit 130) and a sweep stores no failed run.
    """
    from pistones.analysis.interrupt import interrupted

    seen = set()
    chained = False
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        chained = chained or isinstance(exc, KeyboardInterrupt)
        exc = exc.__cause__ or exc.__context__
    if interrupted() or chained:
        raise KeyboardInterrupt
