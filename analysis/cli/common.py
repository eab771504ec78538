"""Options every command shares: the parameter set, overrides, the NES design, run length."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pistones.models.params import Params, load_params


def add_param_args(p: argparse.ArgumentParser, *, nes: bool = True, run: bool = True, implies_nes: bool = False) -> None:
    """Add the shared parameter options to ``p``: ``--params``, ``--set`` and, as asked, the run and NES options.

    Parameters
    ----------
    p : argparse.ArgumentParser
    nes : bool, default True
        Add ``--nes``, ``--mass-ratio`` (%), ``--kt`` (Nm/rad^3) and ``--ct`` (Nms/rad).
    run : bool, default True
        Add ``--rpm``, ``--cycles`` and ``--pressure-trace``.
    implies_nes : bool, default False
        The command runs the 3-DOF model when any of ``--mass-ratio/--kt/--ct`` or a ``--set
        nes.*`` is given, even without ``--nes``; their help says so (:func:`nes_asked`).
    """
    g = p.add_argument_group("parameters")
    g.add_argument("--params", metavar="FILE", help="TOML parameter file merged over the default set crf450-estimate")
    g.add_argument("--set", metavar="GROUP.KEY=VALUE", action="append", default=[],
                   help="override one parameter (repeatable), e.g. --set contact.clearance=25e-6")
    if run:
        g.add_argument("--rpm", type=float, help="engine speed (default: engine.rpm)")
        g.add_argument("--cycles", type=int, help="engine cycles to simulate (default: run.cycles)")
        g.add_argument("--pressure-trace", metavar="CSV",
                       help="measured cylinder pressure (crank angle deg, pressure Pa, 0-720 deg) instead of the Wiebe model")
    if nes:
        implied = " (implied by --mass-ratio/--kt/--ct/--absorber or any --set nes.KEY=VALUE)" if implies_nes else ""
        g.add_argument("--nes", action="store_true", help=f"the 3-DOF piston + pendulum NES model{implied}")
        also = "; giving it runs the 3-DOF NES model, as --nes does" if implies_nes else ""
        g.add_argument("--mass-ratio", type=float, metavar="E",
                       help=f"NES mass ratio epsilon in %% (default: nes.mass_ratio){also}")
        g.add_argument("--kt", type=float, metavar="K", help=f"NES cubic stiffness k_t in Nm/rad^3 (default: nes.k_t){also}")
        g.add_argument("--ct", type=float, metavar="C", help=f"NES damping c_t in Nms/rad (default: nes.c_t){also}")
        add_absorber_arg(g, also)


def add_absorber_arg(g, also: str = "") -> None:
    """``--absorber {pendulum,rotor}``: sets ``nes.absorber`` (docs/model.md s.4)."""
    g.add_argument("--absorber", choices=("pendulum", "rotor"),
                   help="the absorber: 'pendulum' (the paper's NES) or 'rotor' (a centroidal rotor on the pin with "
                        f"the same spring and damper; inertia m_t nes.rotor_gyration^2) (default: nes.absorber){also}")


#: options that set a parameter: (argparse attribute, parameter key, option); ``--eval-cycles``
#: is ``run.stat_cycles`` in every command that has it
OPTION_KEYS = (("rpm", "engine.rpm", "--rpm"), ("cycles", "run.cycles", "--cycles"),
               ("mass_ratio", "nes.mass_ratio", "--mass-ratio"), ("kt", "nes.k_t", "--kt"), ("ct", "nes.c_t", "--ct"),
               ("eval_cycles", "run.stat_cycles", "--eval-cycles"), ("absorber", "nes.absorber", "--absorber"))


def given_values(args) -> tuple[dict, dict, dict]:
    """What the user gave: ``(sets, over, named)``.

    ``sets`` holds the ``--set`` items ``{key: text}`` (ParameterError on one without ``=``),
    ``over`` the overrides to apply (an option wins over a ``--set`` of the same key) and
    ``named`` how each key of ``over`` was given (``"--cycles 2"``, ``"--set run.cycles=2"``),
    for messages that name what the user typed.
    """
    sets, named = {}, {}
    for item in getattr(args, "set", []) or []:
        if "=" not in item:
            from pistones.models.params import ParameterError
            raise ParameterError(f"--set {item!r}: expected group.key=value")
        k, v = item.split("=", 1)
        sets[k.strip()] = v
        named[k.strip()] = f"--set {k.strip()}={v}"
    over = dict(sets)
    for attr, key, opt in OPTION_KEYS:
        v = getattr(args, attr, None)
        if v is not None:
            over[key] = v
            named[key] = f"{opt} {v}"
    return sets, over, named


def nes_asked(args) -> list[str]:
    """The options that ask for the 3-DOF NES model, as typed: ``--nes``, ``--mass-ratio``,
    ``--kt``, ``--ct`` and any ``--set nes.KEY=VALUE`` (an NES parameter implies the NES,
    as ``--kt`` does). Empty: the 2-DOF model."""
    asked = ["--nes"] if getattr(args, "nes", False) else []
    asked += [f"{opt} {getattr(args, attr)}" for attr, opt in (("mass_ratio", "--mass-ratio"), ("kt", "--kt"),
                                                                ("ct", "--ct"), ("absorber", "--absorber"))
               if getattr(args, attr, None) is not None]
    asked += [f"--set {item.strip()}" for item in getattr(args, "set", []) or []
              if item.strip().startswith("nes.")]
    return asked


def params_from_args(args, *, statistics: bool = True) -> Params:
    """Build the validated parameter set from the shared options (ParameterError on bad input).

    Every ``--set`` value is checked, also one that an option overrides (``--set
    run.cycles=abc --cycles 2`` is refused). ``statistics``: the command evaluates
    multi-cycle statistics, so a short run gets :func:`short_run_rule`, and an explicit
    evaluation count (``--eval-cycles`` or ``--set run.stat_cycles``) above the cycles run
    is refused (UsageError), as docs/model.md s.5 says.
    """
    sets, over, named = given_values(args)
    shadowed = {key: sets[key] for attr, key, _ in OPTION_KEYS if key in sets and getattr(args, attr, None) is not None}
    if shadowed:
        # the overridden --set values on the final set: a typo there is refused, not dropped
        load_params(getattr(args, "params", None), {**over, **shadowed})
    params = load_params(getattr(args, "params", None), over)
    if not statistics:
        return params
    explicit = "run.stat_cycles" in over
    if explicit and params.run.stat_cycles > params.run.cycles:
        from pistones.analysis.errors import UsageError

        raise UsageError(f"{named['run.stat_cycles']} exceeds {_cycles_named(params, named)}: the statistics "
                         "cannot cover more cycles than are run")
    return short_run_rule(params, explicit=explicit)


def _cycles_named(params: Params, named: dict) -> str:
    return named.get("run.cycles", f"run.cycles = {params.run.cycles}")


def require_eval_cycles(args, params: Params, what: str, n: int = 2) -> None:
    """Refuse fewer than ``n`` evaluated cycles (UsageError, exit 2), naming what the user gave.

    ``what`` says who needs them ("the objectives", "the intervals"). The message names the
    option behind ``run.stat_cycles``: ``--eval-cycles 1``, ``--set run.stat_cycles=1``, or the
    run length whose last half the short-run rule evaluates (``--cycles 2 leaves 1 evaluated
    cycle``).
    """
    from pistones.analysis.errors import UsageError

    k = params.run.stat_cycles
    if k >= n:
        return
    _, _, named = given_values(args)
    if "run.stat_cycles" in named:
        raise UsageError(f"{named['run.stat_cycles']}: {what} need at least {n} evaluated cycles")
    raise UsageError(f"{_cycles_named(params, named)} leaves {k} evaluated cycle{'s' if k != 1 else ''}; {what} need "
                     f"at least {n} (--eval-cycles / run.stat_cycles)")


#: notes for the user, printed once the command has run (so bad input still gives one line)
NOTES: list[str] = []


def note(text: str) -> None:
    """Queue a one-line note (``pistones: note: ...`` on stderr after the command; once each)."""
    if text not in NOTES:
        NOTES.append(text)


def short_run_rule(params: Params, *, explicit: bool = False) -> Params:
    """The one rule for runs shorter than ``run.stat_cycles``: evaluate the last half of them.

    With ``run.cycles = N`` below ``run.stat_cycles`` (and no evaluation count asked for
    explicitly), the last ``ceil(N/2)`` cycles are evaluated -- the first half is taken as the
    start-up transient -- and a one-line note says so. Every command applies it.
    """
    n, k = params.run.cycles, params.run.stat_cycles
    if explicit or k <= n:
        return params
    k_new = max(1, -(-n // 2))
    note(f"{n} {'cycle is' if n == 1 else 'cycles are'} fewer than run.stat_cycles = {k}: the statistics cover the last {k_new} "
         f"(the first half of the run is taken as the transient)")
    return params.with_values({"run.stat_cycles": k_new}, source="short run: the last half of the cycles")


def check_script_arg(path, option: str = "--model") -> None:
    """A model script option: an existing regular file of at most 1 MiB (UsageError/ParameterError, exit 2).

    A script is Python code run with the user's own permissions (docs/robustness.md): only
    run scripts you would run yourself.
    """
    import os

    from pistones.models.params import MAX_SCRIPT_BYTES, check_input_file

    if not os.path.exists(path):
        from pistones.analysis.errors import UsageError

        raise UsageError(f"{option} {str(path)[:200]!r}: no such file")
    check_input_file(path, f"{option} model script", MAX_SCRIPT_BYTES)


def pressure_from_args(args):
    """The measured pressure table of ``--pressure-trace``, or None for the Wiebe model.

    :func:`~pistones.models.pressure.read_pressure_csv` checks the format and bounds every
    pressure by :data:`~pistones.models.pressure.TRACE_MAX_PA` (ParameterError naming the
    file, angle and value).
    """
    path = getattr(args, "pressure_trace", None)
    if not path:
        return None
    from pistones.models.pressure import read_pressure_csv

    return read_pressure_csv(Path(path))


def params_with_eval_cycles(args) -> Params:
    """:func:`params_from_args` of a command with ``--eval-cycles N`` (``run.stat_cycles``).

    More evaluation cycles than simulated cycles, asked for with ``--eval-cycles`` or
    ``--set run.stat_cycles``, are refused (UsageError, exit 2); without either, a run
    shorter than ``run.stat_cycles`` evaluates its last half (:func:`short_run_rule`).
    """
    return params_from_args(args)


def add_scale_out_args(group, what: str = "the tasks") -> None:
    """``--workers N`` or ``--scheduler tcp://HOST:PORT`` (mutually exclusive)."""
    ex = group.add_mutually_exclusive_group()
    ex.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: CPU count)")
    ex.add_argument("--scheduler", metavar="tcp://HOST:PORT", help=f"run {what} on this dask.distributed scheduler")


def check_scheduler_reachable(address: str | None) -> None:
    """Refuse a ``--scheduler`` that is malformed, that nothing answers on, or that is not a Dask scheduler.

    The study code connects only after it has made the output folder's lock, ``runs/`` and
    ``histories/``; a TCP connection opened and closed here first turns a dead address into
    exit 2 with nothing written (docs/robustness.md), and the Dask handshake made here with a
    bound (:func:`~pistones.analysis.study.executor.probe_scheduler`) refuses a port where
    something else listens (an HTTP server, a silent socket) within
    ``HANDSHAKE_TIMEOUT_S`` seconds; a worker whose pistones code differs from this process's
    is refused too (:func:`~pistones.analysis.study.executor.check_cluster_code`). Non-TCP transports (``ucx``, ``inproc``) are left to the
    dask client.
    """
    import re
    import socket

    from pistones.analysis.errors import UsageError
    from pistones.analysis.guards import check_scheduler

    check_scheduler(address)                      # the syntax: tcp://HOST:PORT
    if address is None:
        return
    m = re.fullmatch(r"(tcp|tls|ws|wss)://\[?([^\]\s/]+?)\]?:(\d+)/?", address.strip())
    if not m:
        return
    try:
        # the dask client's own connect timeout (analysis/study/executor.py)
        socket.create_connection((m.group(2), int(m.group(3))), timeout=10).close()
    except OSError as exc:
        raise UsageError(f"--scheduler {address!r}: cannot connect ({exc.strerror or exc})") from None
    from pistones.analysis.study.executor import check_cluster_code, probe_scheduler

    probe_scheduler(address.strip())
    check_cluster_code(address.strip())           # every worker runs this process's pistones code


def prepare_out_dir(out, option: str = "--out") -> Path:
    """Check (before any work) that ``out`` is a directory or can be made one; UsageError (exit 2) if not.

    Nothing is created: the nearest existing ancestor must be a folder this process can
    write into, which a throw-away sub-folder made and removed at once proves (a permission
    check alone does not: root passes it on ``/proc``, where ``mkdir`` still fails).

    Parameters
    ----------
    out : str or Path
        The output folder.
    option : str, default "--out"
        The option that named it, for the message (``select`` writes into ``--results``).
    """
    import os
    import tempfile

    from pistones.analysis.errors import UsageError

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{option} {str(out)!r} exists and is not a directory")
    here = Path(os.path.abspath(out))
    while not here.exists():
        if here.is_symlink():
            raise UsageError(f"{option} {str(out)!r}: {str(here)!r} is a broken symbolic link")
        here = here.parent
    if not here.is_dir():
        raise UsageError(f"{option} {str(out)!r}: {str(here)!r} is a file, not a folder")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".pistones-probe-", dir=here))
    except OSError as exc:
        where = "cannot write into it" if here == Path(os.path.abspath(out)) else f"cannot be created in {str(here)!r}"
        raise UsageError(f"{option} {str(out)!r}: {where} ({exc.strerror or exc})") from None
    return out


def write_json(path: Path, doc) -> None:
    """Write ``doc`` as JSON with missing values (NaN) as null, atomically."""
    from pistones.analysis.io import write_json as _write

    from pistones.analysis.io import json_safe

    _write(path, json_safe(doc))


def load_run_params(args):
    """The shared options' parameter set (a run shorter than ``run.stat_cycles`` evaluates its last half)."""
    from pistones.analysis.errors import UsageError

    if getattr(args, "cycles", None) is not None and args.cycles < 1:
        raise UsageError(f"--cycles {args.cycles}: must be >= 1")
    return params_from_args(args)          # short runs: the common rule (cli.common.short_run_rule)
