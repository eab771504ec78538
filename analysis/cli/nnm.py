"""``pistones nnm``: one NNM branch of a built-in conservative system, with its FEP.

Writes ``DIR/branch.csv`` (columns ``energy`` (J), ``period`` (s), ``frequency_rad_s``,
``frequency_hz``, ``stable`` (1/0, Floquet), ``max_multiplier_modulus``, then the initial
state ``q0_<dof>``, ``v0_<dof>``), ``DIR/branch.json`` (system, parameters, linear
frequency, success and message) and ``DIR/fep.png``.

``--set key=value``: a parameter of the built-in system (``k3=0.5`` for duffing and
kerschen2dof, ``k=1`` for duffing, ``omega0_sq=1`` for pendulum, ``liner_stiffness=1e8`` N/m
for piston) or, for grounded-pendulum and piston, ``group.key=value`` of the parameter set.
"""
from __future__ import annotations

import math

SYSTEM_NAMES = ("duffing", "pendulum", "kerschen2dof", "grounded-pendulum", "piston")
#: wall time of one continuation step of the piston system (s): 10 min 41 s for the default
#: 300 steps on the 2-core reference machine (issue 25), an upper bound (the branch may end sooner)
PISTON_S_PER_STEP = 641.0 / 300


def register(subparsers) -> None:
    """Add the ``nnm`` sub-command and its options to ``subparsers`` (sets ``func`` to :func:`run`)."""
    p = subparsers.add_parser("nnm", help="NNM branch (backbone) by shooting + pseudo-arclength continuation",
                              description=__doc__.splitlines()[0])
    p.add_argument("--system", required=True, choices=SYSTEM_NAMES,
                   help="the built-in conservative system: the unit benchmarks duffing, pendulum and kerschen2dof, "
                        "the NES pendulum on a fixed piston (grounded-pendulum) or the piston + pendulum with a "
                        "linearised liner (piston)")
    p.add_argument("--mode", type=int, default=1, metavar="K", help="linear mode to start from (1 = lowest; default 1)")
    p.add_argument("--energy-range", default=None, metavar="EMIN:EMAX",
                   help="energy range in J (default: 1e-4:10 for the unit benchmarks, 1e-7:1 for grounded-pendulum and "
                        "piston, and never past 95 %% of a pendulum's separatrix energy, where its period grows without bound)")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                   help="system parameter (k3=0.5) or parameter-set value (nes.k_t=80); repeatable")
    p.add_argument("--params", metavar="FILE", help="TOML parameter file (grounded-pendulum, piston)")
    p.add_argument("--rtol", type=float, default=1e-11, help="integration tolerance of the shooting (default 1e-11)")
    p.add_argument("--max-steps", type=int, default=300, help="continuation steps (default 300)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output directory: branch.csv, branch.json and fep.png")
    p.set_defaults(func=run)


def nnm_title(name: str, mode: int, system) -> str:
    """Figure title: the system, the mode and the parameters the branch depends on (``system.parameters()``)."""
    pars = system.parameters() if hasattr(system, "parameters") else {}
    text = ", ".join(f"{k} = {v:.4g}" for k, v in pars.items() if isinstance(v, (int, float)))
    title = f"{name}: NNM branch of mode {mode}"
    if not text:
        return title
    import textwrap

    return title + "\n" + textwrap.fill(text, 110)


def parse_energy_range(text: str):
    """Parse ``--energy-range EMIN:EMAX`` (J) into ``(e_min, e_max)``; UsageError unless ``0 < EMIN < EMAX``."""
    from pistones.analysis.errors import UsageError

    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise UsageError(f"--energy-range {text!r}: expected EMIN:EMAX in J, e.g. 1e-4:10") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise UsageError(f"--energy-range {text!r}: need 0 < EMIN < EMAX")
    return lo, hi


def parse_sets(items):
    """Parse ``--set key=value`` items into ``{key: value}`` (strings; the system checks the keys)."""
    from pistones.models.params import ParameterError

    out = {}
    for item in items:
        if "=" not in item:
            raise ParameterError(f"--set {item!r}: expected key=value")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def run(args) -> int:
    """Run ``pistones nnm``: one NNM branch (backbone) by shooting and pseudo-arclength continuation (docs/model.md s.7).

    Returns the exit status: 0 if the branch has points, else 1. Bad input raises ParameterError or UsageError (exit 2).
    """
    from dataclasses import replace
    from pathlib import Path

    from pistones.analysis.errors import UsageError
    from pistones.nnm.systems import SYSTEMS, make_system

    default_range = "1e-7:1" if SYSTEMS[args.system][1] else "1e-4:10"
    e_min, e_max = parse_energy_range(args.energy_range or default_range)
    system = make_system(args.system, parse_sets(args.set), args.params)
    sep = float(getattr(system, "separatrix_energy", math.inf))
    if e_max >= sep:
        if args.energy_range is not None:
            raise UsageError(f"--energy-range {args.energy_range!r}: reaches the separatrix energy {sep:.4g} J of "
                             f"{args.system!r}, where the oscillation becomes a rotation; keep EMAX below it")
        e_max = 0.95 * sep             # the default range stops short of the separatrix
        if not e_min < e_max:
            raise UsageError(f"{args.system!r}: separatrix energy {sep:.4g} J is below the range's start {e_min:g} J")
    if not 1 <= args.mode <= system.n_dof:
        raise UsageError(f"--mode {args.mode}: system {args.system!r} has modes 1..{system.n_dof}")
    if not 0 < args.rtol < 1e-3:
        raise UsageError(f"--rtol {args.rtol!r}: must lie in (0, 1e-3)")
    if args.max_steps < 1:
        raise UsageError("--max-steps must be >= 1")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    from pistones.analysis.plots.fep import plot_branches
    from pistones.analysis.io import save_figure, write_json, write_text
    from pistones.nnm.backbone import DEFAULT_STEP, compute_branch
    from pistones.nnm.shooting import ShootingOptions

    from pistones.analysis.progress import energy_progress

    from pistones.analysis.interrupt import interrupted

    if args.system == "piston":
        import sys

        # each shot integrates ~1900 periods of the kHz liner modes (docs/nnm.md, "Limitations")
        print(f"pistones: note: nnm --system piston takes minutes: ~3 s a shot, a few shots a continuation step; "
              f"--max-steps {args.max_steps} may take up to ~{PISTON_S_PER_STEP * args.max_steps / 60:.0f} min on one "
              f"core (the 300-step default took 10 min 41 s on the 2-core reference machine). A shorter run: "
              f"--max-steps N or --energy-range. Ctrl-C stops it at once.", file=sys.stderr)

    from pistones.analysis.interrupt import deferred_interrupts, raise_if_interrupted

    # Ctrl-C inside the Fortran integrator's Python callback would be held back until the shot
    # ends (and each later callback fails at once, growing memory): the first Ctrl-C only sets
    # the flag, which the integrator polls after every step (ShootingOptions.stop)
    with energy_progress(e_min, e_max, f"nnm {args.system} mode {args.mode}") as on_point, \
            deferred_interrupts("stopping the continuation"):
        def point(e):
            on_point(e)
            raise_if_interrupted()

        branch = compute_branch(system, mode=args.mode, energy_min=e_min, energy_max=e_max,
                                step=replace(DEFAULT_STEP, max_steps=args.max_steps),
                                options=ShootingOptions(rtol=args.rtol, stop=interrupted), on_point=point)
    raise_if_interrupted()
    write_text(out / "branch.csv", branch.csv_text())
    write_json(out / "branch.json", branch.summary())
    if branch.n_points:
        fig = plot_branches([branch], title=nnm_title(args.system, args.mode, system))
        save_figure(out / "fep.png", fig)
    print(f"{args.system} mode {args.mode}: {branch.n_points} points, E {e_min:g}..{e_max:g} J, "
          f"f {branch.frequency_hz.min() if branch.n_points else float('nan'):.6g}.."
          f"{branch.frequency_hz.max() if branch.n_points else float('nan'):.6g} Hz, "
          f"{int((~branch.stable).sum())} unstable; {branch.message} -> {out}")
    return 0 if branch.success and branch.n_points else 1
