"""``pistones orbits``: the engine-driven piston as a dynamical system (720-deg periodic orbits,
Floquet multipliers, continuation in c_t or rpm, bifurcation diagrams, basins; docs/orbits.md)."""
from __future__ import annotations

import math

from pistones.analysis.cli.common import add_param_args


def register(sub) -> None:
    """Add the ``orbits`` sub-command (sets ``func`` to :func:`run`)."""
    p = sub.add_parser(
        "orbits", help="720-deg periodic orbits, Floquet multipliers, bifurcations in c_t / rpm, basins",
        description="Periodic orbits of the forced 2-DOF / 3-DOF model on the engine cycle (720 deg) by shooting "
                    "with the compiled direct ODE, their Floquet multipliers (finite-difference monodromy of the "
                    "one-cycle flow map), pseudo-arclength continuation in nes.c_t or engine.rpm with fold, "
                    "period-doubling and Neimark-Sacker detection, a brute-force Poincare diagram and the basins of "
                    "the coexisting attractors. Writes DIR/orbits.nc, DIR/orbit.json, DIR/bifurcations.csv "
                    "(type, parameter, multiplier), DIR/basins.json and the figures (docs/orbits.md). On the "
                    "lubricated skirt the one-cycle map replays a frozen step sequence (smooth in the state: residuals "
                    "below 1e-8) and orbit.json adds Liouville's formula checked on short windows of the orbit. The dry "
                    "default contact (contact.zeta = 0.003) is chaotic: use --set contact.model=reynolds or a damped "
                    "contact, e.g. --set contact.zeta=0.1.")
    add_param_args(p, nes=False, run=False)
    p.add_argument("--design", required=True, metavar="EPS:KT:CT",
                   help="NES design: mass ratio (%%), k_t (Nm/rad^3), c_t (Nms/rad)")
    p.add_argument("--dof", type=int, choices=(2, 3), default=3, help="2-DOF piston or 3-DOF piston + pendulum")
    p.add_argument("--rpm", type=float, help="engine speed (default: engine.rpm)")
    p.add_argument("--continue", dest="cont", choices=("ct", "rpm"), help="continue the orbit in nes.c_t or engine.rpm")
    p.add_argument("--range", dest="p_range", metavar="A:B", help="parameter range of the continuation (must "
                   "bracket the design's value)")
    p.add_argument("--points", type=int, default=50, help="most points of the continued branch")
    p.add_argument("--brute", type=int, default=12, metavar="N",
                   help="parameter values of the brute-force Poincare diagram (0: none)")
    p.add_argument("--samples", type=int, default=8, metavar="N", help="Poincare samples (last N cycles) per value")
    p.add_argument("--transient", type=int, default=30, metavar="N", help="cycles before the Poincare samples")
    p.add_argument("--basins", type=int, metavar="N", help="basins from an N x N grid of starts: N swing amplitudes gamma0 "
                   "up to pi and N phases over 2 pi; 3-DOF only")
    p.add_argument("--settle", type=int, default=40, help="cycles each basin start runs before it is classified")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--quiet", action="store_true", help="no progress")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.set_defaults(func=run)


def _parse_design(text: str):
    from pistones.analysis.errors import UsageError

    parts = text.split(":")
    try:
        vals = [float(x) for x in parts]
    except ValueError:
        vals = []
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals) or vals[0] <= 0 or vals[1] < 0 or vals[2] < 0:
        raise UsageError(f"--design {text!r}: expected EPS:KT:CT with EPS > 0, KT >= 0, CT >= 0")
    return vals


def _parse_range(text: str, value: float, name: str):
    from pistones.analysis.errors import UsageError

    try:
        a, b = (float(x) for x in text.split(":"))
    except ValueError:
        raise UsageError(f"--range {text!r}: expected A:B") from None
    lo, hi = min(a, b), max(a, b)
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo < 0 or (name == "rpm" and lo <= 0):
        raise UsageError(f"--range {text!r}: values must be finite and {'> 0' if name == 'rpm' else '>= 0'}")
    if not lo < value < hi:
        raise UsageError(f"--range {text!r} does not bracket the design's {name} = {value:g}")
    return lo, hi


def _command_line(args, sets) -> str:
    """The command that reproduces this run (as given, with the defaults spelled out)."""
    import shlex

    parts = ["pistones", "orbits", "--design", args.design, "--dof", str(args.dof)]
    if args.rpm is not None:
        parts += ["--rpm", repr(args.rpm)]
    if args.params:
        parts += ["--params", args.params]
    for item in sets:
        parts += ["--set", item]
    if args.cont:
        parts += ["--continue", args.cont, "--range", args.p_range, "--points", str(args.points),
                  "--brute", str(args.brute), "--samples", str(args.samples), "--transient", str(args.transient)]
    if args.basins:
        parts += ["--basins", str(args.basins), "--settle", str(args.settle)]
    parts += ["--out", str(args.out)]
    return " ".join(shlex.quote(x) for x in parts)


def _progress(total: int, desc: str, quiet: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, leave=False, dynamic_ncols=True, disable=True if quiet else None)


def run(args) -> int:
    """Run ``pistones orbits`` (see the parser's description). Returns 0; bad input raises UsageError / ParameterError (exit 2)."""
    import numpy as np

    from pistones.analysis.cli.common import params_from_args, prepare_out_dir
    from pistones.analysis.errors import UsageError
    from pistones.analysis.orbits.piston import PistonFlow, parameter_key

    eps, kt, ct = _parse_design(args.design)
    over = {"nes.mass_ratio": eps, "nes.k_t": kt, "nes.c_t": ct}
    if args.rpm is not None:
        over["engine.rpm"] = args.rpm
    args.given_sets = list(args.set or [])
    # every --set checked as the user gave it (one that --design overrides too), then the design
    params = params_from_args(args, statistics=False).with_values(over, source="--design")
    nes = args.dof == 3
    if args.cont is None and args.p_range is not None:
        raise UsageError("--range needs --continue ct|rpm")
    if args.cont is not None and args.p_range is None:
        raise UsageError(f"--continue {args.cont} needs --range A:B")
    if args.cont == "ct" and not nes:
        raise UsageError("--continue ct needs the 3-DOF model (--dof 3)")
    if args.basins is not None and (args.basins < 2 or not nes):
        raise UsageError(f"--basins {args.basins}: needs N >= 2 and the 3-DOF model")
    for name in ("points", "samples", "transient", "settle"):
        if getattr(args, name) < 1:
            raise UsageError(f"--{name} {getattr(args, name)}: must be >= 1")
    if args.brute < 0:
        raise UsageError(f"--brute {args.brute}: must be >= 0")
    key = parameter_key(args.cont or "ct") if (args.cont or nes) else "engine.rpm"
    flow = PistonFlow(params, nes, key)
    p_range = _parse_range(args.p_range, flow.p0, args.cont) if args.cont else None
    out = prepare_out_dir(args.out)

    from pistones.analysis.interrupt import deferred_interrupts

    # the compiled integrator cannot be interrupted inside a cycle: the first Ctrl-C stops at the
    # end of the current engine cycle (a second one at once)
    with deferred_interrupts("stopping after the current engine cycle"):
        return _run(args, flow, p_range, out, key, nes, params)


def _run(args, flow, p_range, out, key, nes, params) -> int:
    import numpy as np

    from pistones.analysis.orbits import output, study

    quiet = args.quiet
    if not quiet:
        print(f"orbit at {key} = {flow.p0:g} ({'3' if nes else '2'}-DOF, contact.model = {params.contact.model})",
              flush=True)
    orbit = study.find_orbit(flow)
    branches, bifs = [], []
    brute = None
    no_orbit = not orbit.converged
    if no_orbit:
        print(f"no periodic orbit found at {key} = {flow.p0:g}: Newton did not converge (residual "
              f"{orbit.residual:.1e}); the response is not periodic -- the dry default contact is chaotic, "
              f"try --set contact.model=reynolds or --set contact.zeta=0.1" +
              ("; continuation skipped" if args.cont else ""), flush=True)
    liouville = None
    if flow.wet and not no_orbit:
        from pistones.analysis.orbits.liouville import liouville_check

        if not quiet:
            print("Liouville's formula along the orbit (trace of df/dz by central differences)", flush=True)
        liouville = liouville_check(flow, orbit)
    if args.cont and not no_orbit:
        bar = _progress(args.points, f"continuation in {key}", quiet)
        try:
            res = study.continue_parameter(flow, orbit, p_range, max_points=args.points,
                                           on_point=lambda p, n: (bar.update(1), bar.set_postfix_str(f"{p:.5g}")))
        finally:
            bar.close()
        branches.append(res)
        for b in res.bifurcations:
            if b.type == "period_doubling":
                r2 = study.switch_at_period_doubling(flow, res, b, p_range, max_points=max(10, args.points // 2))
                if r2 is not None:
                    branches.append(r2)
                break
        for r in branches:
            bifs += [(r.label, b) for b in r.bifurcations]
        if args.brute:
            values = np.linspace(p_range[0], p_range[1], args.brute)
            bar = _progress(2 * args.brute, "brute-force Poincare (up, then down)", quiet)
            try:
                kw = dict(transient=args.transient, samples=args.samples, on_value=lambda i: bar.update(1))
                up = study.brute_force(flow, values, **kw)
                down = study.brute_force(flow, values[::-1], **kw)[::-1]
                brute = (values, np.hstack([up, down]))
            finally:
                bar.close()
    basins = None
    if args.basins:
        bar = _progress(args.basins ** 2, "basins", quiet)
        try:
            basins = study.basins(flow, args.basins, settle=args.settle, on_start=lambda k: bar.update(1))
        finally:
            bar.close()

    written = output.write_all(out, flow, orbit, branches, bifs, brute, basins,
                               command=_command_line(args, args.given_sets),
                               plots=not args.no_plots, liouville=liouville)
    mu = np.abs(orbit.multipliers)
    if no_orbit:
        print(f"wrote {out}/" + ", ".join(written))
        return 1 if args.cont else 0
    print(f"orbit: residual {orbit.residual:.1e}, max|mu| = {mu[0]:.4f} ({'stable' if orbit.stable else 'UNSTABLE'}), "
          f"dominant {study.dominant_names(flow, orbit)[0]}")
    if liouville is not None:
        print(f"Liouville: {len(liouville['windows'])} windows, |log det - integral of trace| <= "
              f"{liouville['window_max_difference']:.1e} (tolerance {liouville['tolerance']:.0e}: "
              f"{'holds' if liouville['holds'] else 'FAILS'}); over the period the trace integrates to "
              f"{liouville['period_trace_integral']:.4g}, not resolvable in the monodromy")
    for label, b in bifs:
        print(f"  {label}: {b.type} at {key} = {b.parameter:.6g} (mu = {b.multiplier:.4g})")
    if basins is not None:
        print(f"basins: {len(basins.attractors)} attractors; non-swinging fraction {basins.non_swinging_fraction:.2f}"
              + (" (SMALL basin: flagged)" if basins.non_swinging_basin_small else ""))
    print(f"wrote {out}/" + ", ".join(written))
    return 0
