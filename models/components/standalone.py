"""A model script run on its own, as Exudyn users run scripts: ``python models/piston_nes.py [--view]``.

Every shipped script ends with::

    SOLVER = {...}                      # the solver settings of a standalone run, visible here
    if __name__ == "__main__":
        from pistones.models.components.standalone import main
        raise SystemExit(main(build, SOLVER, __doc__))

:func:`main` builds the script's model from the default parameter set (``--params FILE``,
``--set group.key=value`` as in ``pistones``), solves a short run with Exudyn's own solver
(``mbs.SolveDynamic``) and the settings of ``SOLVER`` (each overridable: ``--end-deg``,
``--step-deg``, ``--rtol``, ...), prints what it did and the skirt's motion, and with
``--view`` opens Exudyn's ``SolutionViewer`` on the solution (``--view renderer``: the live
renderer during the solve). The pistones backends do not run this: they import ``build``
only (``pistones simulate --model``), with their own solver settings (docs/exudyn.md).
This module knows nothing of the analysis package.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

#: help of each solver setting a script's ``SOLVER`` may hold
SETTING_HELP = {
    "end_deg": "crank angle to run to (deg, from firing TDC)",
    "step_deg": "fixed generalized-alpha step (deg of crank angle)",
    "spectral_radius": "generalized-alpha spectral radius at infinity (1: no numerical damping)",
    "newton_rtol": "relative tolerance of the Newton iterations",
    "rtol": "DOPRI5 relative tolerance (the minimal model: Exudyn's absolute tolerance atol + rtol * clearance)",
    "atol": "DOPRI5 absolute tolerance (m)",
}


def parser(settings: dict, description: str | None) -> argparse.ArgumentParser:
    """The command line of a standalone script: its ``SOLVER`` settings as options, ``--set``, ``--view``."""
    p = argparse.ArgumentParser(description=(description or "").strip().splitlines()[0] if description else None,
                                epilog="The pistones backends import build() only and use their own settings "
                                       "(pistones simulate --model SCRIPT); docs/exudyn.md.")
    for key, value in settings.items():
        p.add_argument("--" + key.replace("_", "-"), type=float, default=value, dest=key,
                       help=f"{SETTING_HELP.get(key, key)} (default: {value:g}, SOLVER[{key!r}] in the script)")
    p.add_argument("--params", metavar="FILE", help="TOML parameter file merged over the default set")
    p.add_argument("--set", metavar="GROUP.KEY=VALUE", action="append", default=[],
                   help="override one parameter (repeatable), e.g. --set nes.k_t=60")
    p.add_argument("--view", nargs="?", const="viewer", choices=("viewer", "renderer"),
                   help="show the run in Exudyn: the SolutionViewer after the solve (default), or the live renderer")
    return p


def _params(args):
    from pistones.models.params import ParameterError, load_params

    over = {}
    for item in args.set:
        if "=" not in item:
            raise ParameterError(f"--set {item!r}: expected group.key=value")
        k, v = item.split("=", 1)
        over[k.strip()] = v.strip()
    return load_params(args.params, overrides=over)


def simulation_settings(model, params, s: dict, solution_file: str | None):
    """Exudyn ``SimulationSettings`` and solver type from a script's settings ``s`` (see :data:`SETTING_HELP`)."""
    import exudyn as exu

    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    theta_end = math.radians(s["end_deg"])
    minimal = getattr(model, "formulation", None) == "minimal"
    if minimal:
        # the minimal model's time is the crank angle (rad): Exudyn time = omega t
        ti.endTime = theta_end
        ti.numberOfSteps = max(1, int(math.ceil(s["end_deg"] / 0.1)))     # the largest step: 0.1 deg
        ti.automaticStepSize = True
        ti.relativeTolerance = 0.0
        ti.absoluteTolerance = s.get("atol", 1e-12) + s.get("rtol", 1e-8) * params.contact.clearance
        ti.initialStepSize = math.radians(1e-4)
        ti.minimumStepSize = 1e-14
        solver = exu.DynamicSolverType.DOPRI5
    else:
        ti.endTime = theta_end / params.engine.omega
        ti.numberOfSteps = max(1, int(round(s["end_deg"] / s["step_deg"])))
        ti.generalizedAlpha.spectralRadius = float(s.get("spectral_radius", 1.0))
        ti.generalizedAlpha.computeInitialAccelerations = True
        ti.newton.relativeTolerance = float(s.get("newton_rtol", 1e-8))
        ti.newton.absoluteTolerance = 1e-2 * float(s.get("newton_rtol", 1e-8))
        ti.newton.useModifiedNewton = True
        ti.adaptiveStep = True
        ss.linearSolver.solverType = exu.LinearSolverType.EXUdense
        solver = exu.DynamicSolverType.GeneralizedAlpha
    ti.verboseMode = 0
    ss.solution.file.write = solution_file is not None
    if solution_file is not None:
        ss.solution.file.name = solution_file
        ss.solution.file.writePeriod = ti.endTime / 360.0
    ss.solution.sensors.writePeriod = ti.endTime / 1800.0
    ss.show.statistics = False
    ss.show.computationTime = False
    return ss, solver


def main(build, settings: dict, description: str | None = None, argv=None) -> int:
    """Build, solve and report one short run of a model script; exit status 0, 2 on bad input, 1 on failure."""
    import exudyn as exu
    import exudyn.itemInterface as ii
    import numpy as np

    from pistones.models.params import ParameterError
    from pistones.models.pressure import wiebe_pressure

    args = parser(settings, description).parse_args(argv)
    s = {k: getattr(args, k) for k in settings}
    try:
        params = _params(args)
        if not 0 < s["end_deg"] <= 7200 or ("step_deg" in s and not 0 < s["step_deg"] <= 1.0):
            raise ParameterError(f"--end-deg {s['end_deg']!r} / --step-deg {s.get('step_deg')!r}: need 0 < end <= 7200 "
                                 f"and 0 < step <= 1 deg")
    except (ParameterError, OSError) as exc:
        print(f"{Path(sys.argv[0]).name}: {exc}", file=sys.stderr)
        return 2
    if args.view and sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                               or os.environ.get("WAYLAND_DISPLAY")):
        # Exudyn's renderer aborts the process without a display: say so before any work
        print(f"{Path(sys.argv[0]).name}: --view needs a display (DISPLAY is not set): run without --view, "
              f"or under a virtual one (xvfb-run python {Path(sys.argv[0]).name} --view)", file=sys.stderr)
        return 1
    table = wiebe_pressure(params.engine, params.gas)
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    try:
        model = build(mbs, params, table)
    except ParameterError as exc:      # a refusal of the model's parts (e.g. SkirtFilm's elastic skirts)
        print(f"{Path(sys.argv[0]).name}: {exc}", file=sys.stderr)
        return 2
    minimal = getattr(model, "formulation", None) == "minimal"
    node = model.node if minimal else model.piston.node
    sensor = mbs.AddSensor(ii.SensorNode(nodeNumber=node, outputVariableType=exu.OutputVariableType.Coordinates,
                                         storeInternal=True, writeToFile=False))
    pend = None if minimal else (model.pendulums[0].node if model.pendulums else None)
    if pend is not None:
        gsensor = mbs.AddSensor(ii.SensorNode(nodeNumber=pend, outputVariableType=exu.OutputVariableType.Coordinates,
                                              storeInternal=True, writeToFile=False))
    # as run_exudyn's: the pivot friction's reaction, the film's fill and liner exchange
    hooks = [] if minimal else model.pre_step_hooks()
    if hooks:              # the pivot friction's reaction from the converged steps (torsion_spring.py)
        def pre_step(mbs_, t):
            for hook in hooks:
                hook(mbs_, t)
            return True

        mbs.SetPreStepUserFunction(pre_step)
    mbs.Assemble()
    tmp = tempfile.TemporaryDirectory(prefix="pistones-view-") if args.view == "viewer" else None
    ss, solver = simulation_settings(model, params, s, str(Path(tmp.name) / "solution.txt") if tmp else None)
    dof = model.n if minimal else 2 + len(model.pendulums)
    kind = "minimal coordinates, DOPRI5" if minimal else "components, generalized-alpha"
    shown = ", ".join(f"{k} {v:g}" for k, v in s.items())
    print(f"{Path(sys.argv[0]).name}: {dof}-DOF model ({kind}), {params.engine.rpm:g} rpm, 0-{s['end_deg']:g} deg; "
          f"solver: {shown}")
    if args.view == "renderer":
        if not sc.renderer.Start():
            print(f"{Path(sys.argv[0]).name}: --view renderer: Exudyn's renderer could not start (no display or "
                  f"OpenGL); running without it", file=sys.stderr)
            args.view = None
    t0 = time.perf_counter()
    try:
        newton_jacobian = None if minimal else getattr(getattr(model, "film", None), "newton_jacobian", None)
        if newton_jacobian is None:
            ok = bool(mbs.SolveDynamic(ss, solverType=solver))
        else:
            # the dynamic elastic skirt: its Newton-Jacobian function on the solver, as run_exudyn installs it
            dyn = exu.MainSolverImplicitSecondOrder()
            dyn.SetUserFunctionComputeNewtonJacobian(mbs, newton_jacobian)
            ok = bool(dyn.SolveSystem(mbs, ss))
    except Exception as exc:  # Exudyn raises when Newton or the step control fails
        ok = False
        print(f"{Path(sys.argv[0]).name}: solver failed: {exc}", file=sys.stderr)
    wall = time.perf_counter() - t0
    if args.view == "renderer":
        print(f"{Path(sys.argv[0]).name}: the renderer shows the final state: close its window (or press Q) to finish")
        sc.renderer.DoIdleTasks(waitSeconds=-1)     # until the user closes the window
        sc.renderer.Stop()
    data = mbs.GetSensorStoredData(sensor)
    if minimal:
        # the minimal coordinates are (e_p, L_s beta, L_t gamma), m
        ep, beta = data[:, 1], data[:, 2] / params.piston.skirt_length
        gamma = data[:, 3] / params.nes.length if dof > 2 else None
    else:
        ep, beta = data[:, 2], data[:, 3]
        gamma = mbs.GetSensorStoredData(gsensor)[:, 3] if pend is not None else None
    a, ls, c = params.piston.a, params.piston.skirt_length, params.contact.clearance
    e_t, e_b = ep + a * beta, ep - (ls - a) * beta
    print(f"{'solved' if ok else 'FAILED'} in {wall:.2f} s: max |e_t| {np.abs(e_t).max() * 1e6:.2f} um, "
          f"max |e_b| {np.abs(e_b).max() * 1e6:.2f} um (clearance {c * 1e6:g} um)"
          + (f", max |gamma| {np.abs(gamma).max():.3g} rad" if gamma is not None else "")
          + f"; at {s['end_deg']:g} deg: e_t {e_t[-1] * 1e6:.2f} um, e_b {e_b[-1] * 1e6:.2f} um")
    if args.view == "viewer" and ok:
        try:
            mbs.SolutionViewer()
        except Exception as exc:  # no display, no OpenGL
            print(f"{Path(sys.argv[0]).name}: --view: the SolutionViewer could not open: {exc}", file=sys.stderr)
            return 1
    if tmp is not None:
        tmp.cleanup()
    return 0 if ok else 1
