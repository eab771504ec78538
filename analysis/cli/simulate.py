"""``pistones simulate``: one run (or a 2-DOF / 3-DOF comparison) with its outputs and plots."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pistones.analysis.cli.common import add_param_args, nes_asked, params_from_args, pressure_from_args


def register(sub) -> None:
    """Add the ``simulate`` sub-command and its options to ``subparsers`` (sets ``func`` to :func:`run`)."""
    p = sub.add_parser(
        "simulate", help="simulate the piston (2-DOF) or piston + NES (3-DOF) and write summary, history, plots",
        description="Simulate the piston secondary motion. Writes DIR/summary.json, DIR/timeseries.nc "
                    "(first and last three cycles) and plots (docs/model.md s.11).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_param_args(p, implies_nes=True)
    p.add_argument("--compare", action="store_true",
                   help="run the 2-DOF baseline and the 3-DOF NES model and overlay them (Figs 15-16); "
                        "summary.json is the NES run's, summary_2dof.json the baseline's")
    p.add_argument("--backend", choices=["ode", "exudyn"], default="exudyn",
                   help="the Exudyn multibody model (what users edit; a fraction of a second to a few seconds "
                        "per cycle, depending on the model and the machine's load) or the direct compiled ODE "
                        "(~20x faster; what sweeps use)")
    p.add_argument("--model", metavar="SCRIPT",
                   help="an edited Exudyn model script (implies --backend exudyn). The script decides the model: "
                        "one that builds a pendulum runs the NES without --nes, and --nes (or --mass-ratio/--kt/--ct) "
                        "with a 2-DOF script is refused")
    p.add_argument("--baseline-model", metavar="SCRIPT",
                   help="with --compare: the 2-DOF model script of the baseline (default: the shipped piston_2dof.py)")
    p.add_argument("--rod", choices=["massless", "rigid"], default=None,
                   help="Exudyn connecting rod: the reduced model's massless rod (default) or a rigid rod with "
                        "engine.rod_mass, rod_inertia, rod_cg driven by the crank at constant speed")
    p.add_argument("--formulation", choices=["components", "minimal"], default="components",
                   help="Exudyn model: the component scripts (generalized-alpha, fixed step) or the "
                        "minimal-coordinate model (adaptive DOPRI5 at solver.rtol/atol; docs/exudyn.md)")
    p.add_argument("--format", choices=["nc", "csv"], default="nc", help="time-history file format")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--film-angles", metavar="LIST",
                   help="wet runs (contact.model=reynolds): cycle angles in deg of the last cycle for the film "
                        "thickness and pressure maps (film_maps.png; default: the thinnest TS film, the thinnest "
                        "ATS film and 15 deg after firing TDC; the film re-solved at the stored state, or with "
                        "lube.elasticity=dynamic the content film's own fields from one more cycle after the "
                        "run's end); with lube.cavitation=mass-conserving also the "
                        "pressure and fill fraction maps (film_fill.png, from one more cycle after the run's end; "
                        "default 15, 180, 375, 540 deg) and, with lube.supply=liner-film, the liner film along the "
                        "stroke (liner_film.png; docs/lubrication.md s.11.2.2)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.set_defaults(func=run)


def run_backend(params, *, nes: bool, backend: str, model=None, pressure=None, store="default", rod=None,
                formulation: str = "components"):
    """One run on the chosen backend (an edited ``model`` script implies Exudyn)."""
    from pistones.analysis.backends.simulate import simulate

    if model is not None or backend == "exudyn":
        from pistones.analysis.backends.exudyn.run import rod_build_kwargs

        return simulate(params, backend="exudyn", nes=nes, model_script=model, store=store, pressure=pressure,
                        build_kwargs=rod_build_kwargs(rod), formulation=formulation,
                        progress=formulation == "components")
    return simulate(params, nes=nes, store=store, pressure=pressure)


def _write_history(res, out: Path, stem: str, fmt: str) -> None:
    """The time history as NetCDF or CSV, with a NaN marker in each gap between stored cycles."""
    from pistones.analysis.backends.result import with_gap_markers
    from pistones.analysis.io import atomic_write, write_netcdf

    history = with_gap_markers(res.history)
    if fmt == "nc":
        write_netcdf(out / f"{stem}.nc", history)
    else:
        df = history.reset_coords().to_dataframe()
        atomic_write(out / f"{stem}.csv", lambda p: df.to_csv(p))


def _film_angles(text: str, params) -> list[float]:
    """``--film-angles A,B,...`` -> cycle angles in deg; UsageError (exit 2) on anything else."""
    import math

    from pistones.analysis.errors import UsageError

    if params.contact.model != "reynolds":
        raise UsageError("--film-angles needs the wet skirt (--set contact.model=reynolds)")
    try:
        vals = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise UsageError(f"--film-angles {text!r}: expected comma-separated angles in deg") from None
    bad = [v for v in vals if not (math.isfinite(v) and 0.0 <= v < 720.0)]
    if not vals or bad:
        raise UsageError(f"--film-angles {text!r}: angles must lie in [0, 720) deg")
    return vals


def run(args) -> int:
    """Run ``pistones simulate``: one run (2-DOF or 3-DOF NES) on either backend, writing summary, history and plots (docs/model.md s.11).

    Returns the exit status: 0, or 1 if a run failed. Bad input raises ParameterError or UsageError (exit 2).
    """
    from pistones.analysis.errors import UsageError

    params = params_from_args(args)
    pressure = pressure_from_args(args)
    if args.model is not None:
        from pistones.analysis.cli.common import check_script_arg

        check_script_arg(args.model, "--model")        # missing, not a regular file, above 1 MiB: exit 2
    # contradictions are refused, not resolved silently (the same wording as pistones sweep)
    if args.backend == "ode":
        if args.model is not None:
            raise UsageError("--model runs on the exudyn backend; drop --backend ode")
        if args.baseline_model is not None:
            raise UsageError("--baseline-model runs on the exudyn backend; drop --backend ode")
        if getattr(args, "formulation", "components") == "minimal":
            raise UsageError("--formulation minimal is an option of the exudyn backend; drop --backend ode")
    backend = "exudyn" if args.model else args.backend
    if args.rod is not None and backend == "ode":
        raise UsageError("--rod needs the Exudyn backend (the direct ODE has the massless rod of docs/model.md s.3)")
    formulation = getattr(args, "formulation", "components")
    if args.rod is not None and formulation == "minimal":
        raise UsageError("--rod needs --formulation components (the minimal model has the reduced massless rod)")
    want_nes = bool(args.compare or nes_asked(args))
    film_angles = _film_angles(args.film_angles, params) if args.film_angles is not None else None
    out = Path(args.out)
    if args.model is not None:
        from pistones.analysis.backends.exudyn.scripts import check_model_script

        check_model_script(args.model, params, pressure, nes_models=(want_nes,))
        asked = [o.split(" ", 1)[0] if not o.startswith("--set") else o for o in nes_asked(args)]
        if asked and not args.compare:
            # the script decides the model: an NES asked of a 2-DOF script would silently run without one
            from pistones.analysis.backends.exudyn.run import model_has_pendulum

            if not model_has_pendulum(params, args.model):
                raise UsageError(f"{asked[0]} --model {args.model!r}: the script builds no pendulum (a 2-DOF model), "
                                 f"so {asked[0]} has no effect; drop it or give a script with the NES")
    if args.baseline_model is not None:
        if not args.compare:
            raise UsageError("--baseline-model goes with --compare")
        from pistones.analysis.cli.common import check_script_arg

        check_script_arg(args.baseline_model, "--baseline-model")
        backend = "exudyn"
    if args.compare and backend == "exudyn":
        # a script's kind is what it builds: the baseline must be 2-DOF, the compared model must have a pendulum
        from pistones.analysis.backends.exudyn.run import model_has_pendulum

        if args.model is not None and not model_has_pendulum(params, args.model):
            raise UsageError(f"--compare --model {args.model!r}: the script builds no pendulum, so there is no "
                             "NES to compare with the 2-DOF baseline")
        if args.baseline_model is not None and model_has_pendulum(params, args.baseline_model):
            raise UsageError(f"--baseline-model {args.baseline_model!r}: the script builds a pendulum; the baseline "
                             "must be a 2-DOF model")

    runs = []
    if args.compare:
        # the baseline never runs the user's NES script: the shipped 2-DOF model or --baseline-model
        runs.append(("_2dof", run_backend(params, nes=False, backend=backend, model=args.baseline_model,
                                          pressure=pressure, rod=args.rod, formulation=formulation)))
    main = run_backend(params, nes=want_nes, backend=backend, model=args.model, pressure=pressure, rod=args.rod,
                       formulation=formulation)
    runs.append(("", main))

    from pistones.analysis.io import save_figure, write_json

    out.mkdir(parents=True, exist_ok=True)
    for suffix, res in runs:
        doc = res.summary()
        if args.compare and suffix == "":
            from pistones.analysis.metrics.objectives import improvement

            base = runs[0][1]
            doc["improvement_vs_2dof"] = {k: _num(improvement(base.metrics[k], res.metrics[k]))
                                          for k in res.metrics if k in base.metrics}
            from pistones.analysis.metrics.improvements import run_improvements

            doc["improvement_vs_2dof_stats"] = run_improvements(base, res)
        _write_history(res, out, f"timeseries{suffix}", args.format)
        write_json(out / f"summary{suffix}.json", doc)
    if not args.no_plots:
        from pistones.analysis.plots import history as plots

        results = [r for _, r in runs]
        save_figure(out / "eccentricities.png", plots.plot_eccentricities(results))
        save_figure(out / "accelerations.png", plots.plot_accelerations(results))
        save_figure(out / "spectra.png", plots.plot_spectra(results))
        save_figure(out / "excitation.png", plots.plot_excitation(main))
        save_figure(out / "cycle_metrics.png", plots.plot_cycle_metrics(results))
        if any(r.nvh for r in results):
            from pistones.analysis.plots.nvh import plot_nvh

            save_figure(out / "nvh.png", plot_nvh(results))      # the noise at the liner (docs/nvh.md)
        if params.contact.model == "reynolds" and main.history is not None and "h_min_TS" in main.history:
            from pistones.analysis.backends.film_snapshots import film_snapshots, has_film_state, maps_from_extra_cycle
            from pistones.analysis.plots.film import plot_film_history, plot_film_maps

            save_figure(out / "film_history.png", plot_film_history(results))
            if maps_from_extra_cycle(main) and not main.success:
                # the fill or content is a state: the direct ODE's maps come from one more cycle from the run's end
                print("pistones: note: film_maps.png not drawn: the run failed, so there is no end state to "
                      "integrate the film's extra cycle from", file=sys.stderr)
            elif has_film_state(main.history):
                snaps = film_snapshots(main, film_angles)
                save_figure(out / "film_maps.png", plot_film_maps([s for _, s in snaps], [lab for lab, _ in snaps]))
            else:
                print("pistones: note: film_maps.png not drawn: the run failed before its first stored film "
                      "state", file=sys.stderr)
            if main.film_state:
                # the mass-conserving film: pressure and fill at the angles (one more cycle from the run's end, or
                # Exudyn's recorded contents), and the liner film along the stroke (liner-film supply)
                from pistones.analysis.backends.film_snapshots import fill_snapshots
                from pistones.analysis.plots.film import plot_fill_maps, plot_liner_film

                if main.success or "content_record" in main.film_state or "fill_record" in main.film_state:
                    save_figure(out / "film_fill.png", plot_fill_maps(fill_snapshots(main, film_angles)))
                else:               # the extra cycle would start from the state where the run stopped
                    print("pistones: note: film_fill.png not drawn: the run failed, so there is no end state to "
                          "integrate its extra cycle from", file=sys.stderr)
                if "liner" in main.film_state:
                    save_figure(out / "liner_film.png", plot_liner_film(results))
    m = main.metrics
    print(f"{main.label} [{main.backend}] {main.rpm:g} rpm, {main.cycles} {'cycle' if main.cycles == 1 else 'cycles'}: "
          f"{main.message}, solve {main.solve_s:.3f} s")
    pk = _peak(main)
    if pk:
        print(f"gas model: peak pressure {pk[0] / 1e5:.2f} bar at {pk[1]:.2f} deg ATDC ({main.pressure_source})")
    print("last cycle: " + ", ".join(f"{k} {v:.4g}" for k, v in m.items()))
    if args.compare:
        from pistones.analysis.metrics.improvements import format_improvements, run_improvements

        print(f"improvement of the {main.label} over the 2-DOF baseline: "
              + format_improvements(run_improvements(runs[0][1], main)))
    for _, res in runs:
        check = res.penetration_check()
        if check.get("warning"):
            print(f"pistones: warning: {res.label} run: {check['warning']}", file=sys.stderr)
    print(f"wrote {out}/summary.json, timeseries.{args.format}" + ("" if args.no_plots else " and plots"))
    failed = [(suffix, r) for suffix, r in runs if not r.success]
    for suffix, r in failed:        # a failed run says so on stderr too (exit 1), not only on stdout
        msg = " ".join(str(r.message).split())
        print(f"pistones: simulate: the {r.label} run failed: "
              f"{msg[:200]}{'...' if len(msg) > 200 else ''}; the cycles it completed are in summary{suffix}.json",
              file=sys.stderr)
    return 1 if failed else 0


def _peak(res):
    from pistones.models.pressure import pressure_table

    if res.pressure_source != "wiebe":
        return None
    return pressure_table(res.params).peak()


def _num(v):
    import math

    return None if not math.isfinite(v) else float(v)
