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

Read-out (components): sensors only on the piston node (pin ``e_p``, tilt ``beta`` and their
rates and accelerations) and on the first pendulum (``gamma``); contact, gas and side forces
are evaluated from that motion with the components' own laws in numpy (:func:`_sensors`);
``e_t = e_p + a sin(beta)``, ``e_b = e_p - (L_s - a) sin(beta)`` are the exact skirt-corner
positions of the rigid body (and their time derivatives). Per-cycle metrics use
:mod:`pistones.analysis.metrics.objectives` on the sampled history.
"""
from __future__ import annotations

import importlib.util
import math
import time
from pathlib import Path

import numpy as np
import xarray as xr

from pistones.models.params import ParameterError, Params

from pistones.analysis.backends.result import VARIABLE_UNITS, SimulationResult
from pistones.analysis.provenance import file_sha256, history_attributes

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
    if nes and params.nes.pivot_friction > 0.0:
        raise ParameterError(f"nes.pivot_friction = {params.nes.pivot_friction!r}: the pivot friction is in the direct "
                             "ODE only (--backend ode); the Exudyn backend has none yet")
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


def _sensors(mbs, model):
    """Sensors for the read-out: only what cannot be recomputed from the recorded motion.

    The piston's (and first pendulum's) node coordinates, rates and accelerations; contact,
    gas and side forces are evaluated afterwards from that motion with the components' own
    laws in numpy (``force_from_motion``, ``force_at``, ``side_force``), as Exudyn applied
    them. A force sensor would re-evaluate its item's symbolic function at every recorded
    step (measured: about a quarter of the solve time with one sensor per item). Items
    without a numpy law (a user's own component) keep a force sensor, and so does a rod
    linkage, whose force is a Lagrange multiplier.
    """
    import exudyn as exu
    import exudyn.itemInterface as ii

    ov = exu.OutputVariableType

    def node(n, kind):
        return mbs.AddSensor(ii.SensorNode(nodeNumber=n, outputVariableType=kind, storeInternal=True, writeToFile=False))

    s = {"q": node(model.piston.node, ov.Coordinates), "v": node(model.piston.node, ov.Coordinates_t),
         "a": node(model.piston.node, ov.Coordinates_tt)}
    if model.pendulums:
        n = model.pendulums[0].node
        s.update(gq=node(n, ov.Coordinates), gv=node(n, ov.Coordinates_t), ga=node(n, ov.Coordinates_tt))
    for key, contact in model.contacts.items():
        if not hasattr(contact, "force_from_motion"):
            s[f"f_{key}"] = mbs.AddSensor(ii.SensorObject(objectNumber=contact.connector, outputVariableType=ov.Force,
                                                          storeInternal=True, writeToFile=False))
    if not hasattr(model.gas, "force_at"):
        s["gas"] = mbs.AddSensor(ii.SensorLoad(loadNumber=model.gas.load, storeInternal=True, writeToFile=False))
    if model.crank.side_load is not None:
        if not hasattr(model.crank, "side_force"):
            s["side"] = mbs.AddSensor(ii.SensorLoad(loadNumber=model.crank.side_load, storeInternal=True,
                                                    writeToFile=False))
    elif model.crank.rod_object is not None:
        s["rod"] = mbs.AddSensor(ii.SensorObject(objectNumber=model.crank.rod_object, outputVariableType=ov.Force,
                                                 storeInternal=True, writeToFile=False))
    return s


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
    import exudyn as exu

    from pistones.analysis.backends.ode.run import add_power_loss, cycle_masks
    from pistones.models.pressure import pressure_table
    from pistones.analysis.metrics.objectives import cycle_metrics_from_history, pendulum_metrics_from_history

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
    T = params.engine.cycle_time
    grid_dt = T / gpc

    sc, mbs, model = build_system(params, nes=nes, table=table, model_script=model_script,
                                  python_callbacks=python_callbacks, build_kwargs=build_kwargs,
                                  formulation=formulation)
    if wet and getattr(model, "film", None) is None:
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
            history = _dataset(exudyn_minimal.history_values(model, params, j * grid_dt, q, q_th), params, grid_dt,
                               gpc)
    else:
        sensors = _sensors(mbs, model)
        mbs.Assemble()
        rho = 1.0 if model.crank.side_load is not None else SPECTRAL_RADIUS_ROD
        newton_rtol = newton_tolerance(out_deg / k)
        if model.crank.side_load is None:
            # the rod linkages' side force is a Lagrange multiplier, which converges more
            # slowly than the motion: at 1e-5 it is off by ~3.5 N (tests/analysis/backends/test_exudyn_rod.py)
            newton_rtol = min(newton_rtol, NEWTON_RTOL_ROD)
        ss = simulation_settings(params, n_out * grid_dt, n_out * k, grid_dt, spectral_radius=rho,
                                 newton_rtol=newton_rtol)
        if getattr(model, "film", None) is not None:
            from pistones.analysis.backends.exudyn.film import NEWTON_CONTRACTIVITY

            ss.timeIntegration.newton.modifiedNewtonContractivity = NEWTON_CONTRACTIVITY
        solver = exu.MainSolverImplicitSecondOrder()
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=n, desc="exudyn", unit="cycle", leave=False, dynamic_ncols=True, disable=None)
            cycle_time, shown = T, [0]

            def pre_step(mbs_, t):
                # a Python call per step (~1 us against ~30 us a step): the bar follows the cycles
                c = int(t / cycle_time)
                if c > shown[0]:
                    bar.update(c - shown[0])
                    shown[0] = c
                return True

            mbs.SetPreStepUserFunction(pre_step)
        t0 = time.perf_counter()
        try:
            ok = bool(solver.SolveSystem(mbs, ss))
            message = "success" if ok else "Exudyn solver did not converge"
        except Exception as exc:  # Exudyn raises on Newton failure below the minimum step
            if bar is not None:
                bar.close()
            _raise_if_stopped(exc)
            ok, message = False, f"Exudyn solver failed: {exc}"
        solve_s = time.perf_counter() - t0
        if bar is not None:
            bar.close()
        if not ok:
            _raise_if_stopped(None)
        film = getattr(model, "film", None)
        if film is not None:
            film_stats = {"film_force_calls": int(film.calls[0]), "film_jacobian_calls": int(film.calls[1]),
                          "film_jacobian": film.jacobian}
        else:
            film_stats = {}
        stats = {**film_stats, "formulation": "components", "solver": "generalized-alpha", "steps": int(n_out * k),
                 "step_deg": out_deg / k, "linkage": model.crank.kind, "spectral_radius": rho,
                 "newton_rtol": newton_rtol, "newton_iterations": int(solver.it.newtonStepsCount),
                 "jacobians": int(solver.it.newtonJacobiCount)}
        data = {key: mbs.GetSensorStoredData(s) for key, s in sensors.items()}
        history = _history(data, params, model, gpc, grid_dt, n, steps_per_sample=k)
    complete = history is not None and history.sizes["crank_angle_deg"] >= n_out
    if not complete and ok:
        ok, message = False, "sensor record incomplete"
    keep = np.flatnonzero(eval_mask) + 1
    if history is not None:
        keep = keep[np.isin(keep, np.unique(history["cycle"].values))]
        evaluated = history.isel(crank_angle_deg=np.isin(history["cycle"].values, keep))
        cyc = cycle_metrics_from_history(evaluated, params.contact.clearance)
        if nes and "gamma" in evaluated:
            cyc = cyc.merge(pendulum_metrics_from_history(evaluated, params))
        cyc = cyc.reindex(cycle=keep)
    else:
        cyc = xr.Dataset(coords={"cycle": keep})
    if getattr(model, "film", None) is not None:
        from pistones.analysis.backends.exudyn.film import film_cycle_metrics

        # the coupled film's power loss (not the dry estimate), film minima, asperity-contact onsets
        cyc = film_cycle_metrics(cyc, history, params.friction.sigma)
    else:
        cyc = add_power_loss(cyc, history, eval_mask, params)
    from pistones.analysis.backends.derived import add_derived
    cyc, history, nvh = add_derived(cyc, history, params, nes)      # noise at the liner, hardware cost
    if not ok and history is not None and cyc.sizes.get("cycle", 0):
        # a failed run: a cycle it did not finish reports NaN (its counts would be partial), never a number
        counts = dict(zip(*np.unique(history["cycle"].values, return_counts=True)))
        full = np.array([counts.get(int(c), 0) >= gpc for c in cyc["cycle"].values])
        cyc = cyc.where(xr.DataArray(full, dims="cycle", coords={"cycle": cyc["cycle"].values}))
    if history is not None:
        stored = np.flatnonzero(store_mask) + 1
        history = history.isel(crank_angle_deg=np.isin(history["cycle"].values, stored)) if store_mask.any() else None
    if history is not None:
        history.attrs.update(history_attributes(params, "exudyn", record))
    del model, mbs, sc                                 # symbolic functions die with the system
    return SimulationResult(params=params, nes=nes, backend="exudyn", history=history, cycle_metrics=cyc,
                            success=ok, message=message, solve_s=solve_s, stats=stats,
                            pressure_source=table.source, model_record=record, nvh=nvh)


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


def _on_grid(rows: np.ndarray, grid_dt: float, n_grid: int) -> np.ndarray:
    """Rows of a sensor record that sit on the output grid, one per grid index."""
    j = np.rint(rows[:, 0] / grid_dt).astype(np.int64)
    # Exudyn accumulates t step by step, so its sample times drift by rounding (~1e-12 s
    # after 1e5 steps); any tolerance below half a step identifies the grid point
    on = (np.abs(rows[:, 0] - j * grid_dt) < 1e-3 * grid_dt) & (j < n_grid)
    rows, j = rows[on], j[on]
    _, first = np.unique(j, return_index=True)
    return rows[first]


def _history(data, params, model, gpc, grid_dt, n, steps_per_sample=1):
    n_grid = n * gpc
    q = _on_grid(data["q"], grid_dt, n_grid)
    m = q.shape[0]
    if m == 0:
        return None
    cols = {key: _on_grid(v, grid_dt, n_grid)[:m] for key, v in data.items()}
    m = min(c.shape[0] for c in cols.values())
    cols = {key: v[:m] for key, v in cols.items()}
    t = cols["q"][:, 0]
    ep, beta = cols["q"][:, 2], cols["q"][:, 3]
    vp, vbeta = cols["v"][:, 2], cols["v"][:, 3]
    ap, abeta = cols["a"][:, 2], cols["a"][:, 3]
    top, bottom = model.piston.top, model.piston.bottom
    sb, cb = np.sin(beta), np.cos(beta)
    from pistones.models.skirt import corner_motion

    e_t, e_t_dot, e_t_ddot = corner_motion(ep, vp, ap, sb, cb, vbeta, abeta, top)
    e_b, e_b_dot, e_b_ddot = corner_motion(ep, vp, ap, sb, cb, vbeta, abeta, bottom)
    zero = np.zeros(m)
    if "gq" in cols:
        gamma, gamma_dot, gamma_ddot = cols["gq"][:, 3], cols["gv"][:, 3], cols["ga"][:, 3]
    else:
        gamma = gamma_dot = gamma_ddot = zero
    omega = params.engine.omega
    e = params.engine
    from pistones.models.kinematics import slider_crank

    _, x_pin_dot, _, tan_phi = slider_crank(omega * t, omega, e.crank_radius, e.conrod,
                                            e.crank_offset - params.piston.pin_offset)
    F_G = -cols["gas"][:, 1] if "gas" in cols else model.gas.force_at(t)
    if "side" in cols:
        F_side = cols["side"][:, 1 + getattr(model.crank, "side_component", 1)]
    elif model.crank.side_load is not None:
        F_side = model.crank.side_force(t)
    elif "rod" in cols:
        F_side = _rod_side_force(cols["rod"], ep, omega * t, e)
        if steps_per_sample % 2 == 1 and m >= 3:
            # the rod force is a GA Lagrange multiplier: its parasitic odd-even mode (period
            # two steps, +-20-50 N left after spectral radius 0.98) alternates from sample to
            # sample when a sample is an odd number of steps; the (1/4, 1/2, 1/4) filter
            # removes it exactly and changes a smooth force by O(h^2) (docs/exudyn.md)
            F_side = np.concatenate([F_side[:1], 0.25 * F_side[:-2] + 0.5 * F_side[1:-1] + 0.25 * F_side[2:],
                                     F_side[-1:]])
    else:
        F_side = np.full(m, np.nan)
    if model.crank.kind != "reduced":
        x_pin_dot = cols["v"][:, 1]
    # contact force magnitudes: the connector applies -(returned vector) to the corner,
    # whose lateral part is side * f
    forces = {}
    for key in "ABCD":
        contact = model.contacts.get(key)
        if f"f_{key}" in cols:
            forces[f"f_{key}"] = contact.side * cols[f"f_{key}"][:, 2]
        elif contact is not None:
            h = contact.height
            e_c, e_c_dot, _ = corner_motion(ep, vp, ap, sb, cb, vbeta, abeta, contact.height)
            forces[f"f_{key}"] = contact.force_from_motion(e_c, e_c_dot)
        else:
            forces[f"f_{key}"] = zero
    film_values = {}
    if getattr(model, "film", None) is not None:
        from pistones.analysis.backends.exudyn.film import film_history_values

        film_values, film_side = film_history_values(model.film, t, e_t, e_b, e_t_dot, e_b_dot, x_pin_dot)
        forces.update({k: film_values.pop(k) for k in ("f_A", "f_B", "f_C", "f_D")})   # equivalent corner loads
        if model.crank.side_load is not None:
            F_side = F_side + film_side                 # R_x gains -F_fric (docs/lubrication.md s.4)
    values = {"time": t, "e_t": e_t, "e_b": e_b, "gamma": gamma, "e_t_dot": e_t_dot, "e_b_dot": e_b_dot,
              "gamma_dot": gamma_dot, "e_t_ddot": e_t_ddot, "e_b_ddot": e_b_ddot, "gamma_ddot": gamma_ddot,
              **forces, "F_G": F_G, "F_side": F_side, "x_pin_dot": x_pin_dot,
              "pressure": F_G / e.piston_area + params.gas.p_ref, **film_values}
    return _dataset(values, params, grid_dt, gpc)


def _dataset(values: dict, params, grid_dt: float, gpc: int) -> xr.Dataset:
    """The history Dataset from the output variables on the grid (``values["time"]`` in s)."""
    t = values["time"]
    theta = t * params.engine.omega * 180.0 / math.pi
    cycle = np.rint(t / grid_dt).astype(np.int64) // gpc + 1
    return xr.Dataset({k: ("crank_angle_deg", v, {"units": VARIABLE_UNITS[k]}) for k, v in values.items()},
                      coords={"crank_angle_deg": ("crank_angle_deg", theta, {"units": "deg"}),
                              "cycle": ("crank_angle_deg", cycle),
                              "cycle_angle_deg": ("crank_angle_deg", theta - 720.0 * (cycle - 1), {"units": "deg"})})


def _rod_side_force(rows, ep, theta, engine):
    """Lateral rod force on the pin from a rod constraint's force sensor (N)."""
    if rows.shape[1] >= 4:                  # revolute joint: force vector
        return -rows[:, 2]
    s = rows[:, 1]                          # distance constraint: scalar force along the rod
    dz = ep + engine.crank_radius * np.sin(theta)
    return -s * dz / engine.conrod
