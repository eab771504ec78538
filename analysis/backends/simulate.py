"""One entry point for a simulation on either backend: :func:`simulate`.

Both backends integrate the same model (docs/model.md s.3, s.4) and return the same
:class:`~pistones.analysis.backends.result.SimulationResult`: the compiled direct ODE
(``backend="ode"``, what sweeps use) or the Exudyn multibody model (``backend="exudyn"``,
what users edit; ``model_script`` runs an edited script).
"""
from __future__ import annotations

from typing import Any

from pistones.models.params import Params
from pistones.models.pressure import PressureTable

from pistones.analysis.backends.result import SimulationResult

BACKENDS = ("ode", "exudyn")


def simulate(params: Params, *, backend: str = "ode", nes: bool = False, store: str = "default",
             evaluate: str = "all", pressure: PressureTable | None = None, model_script=None,
             **options: Any) -> SimulationResult:
    """Integrate ``params.run.cycles`` engine cycles at ``params.engine.rpm`` on ``backend``.

    Parameters
    ----------
    params : Params
    backend : {"ode", "exudyn"}, default "ode"
    nes : bool, default False
        3-DOF piston + pendulum NES instead of the 2-DOF piston.
    store : {"default", "all", "last", "none", "warm"}
        Cycles kept in the history (the first and last three by default; ``"warm"``: the evaluated
        cycles and the one before them, so that the liner's modes, integrated from rest at the start
        of each block of kept cycles, are warmed up by the time the first evaluated cycle begins).
    evaluate : {"all", "stats"}
        Cycles whose metrics are computed (every cycle, or the last ``run.stat_cycles``).
    pressure : PressureTable, optional
        A measured trace; default the Wiebe model of ``params``.
    model_script : path, optional
        Exudyn only: an edited model script (``build(mbs, params, table) -> Model``).
    **options
        Exudyn only: ``step`` (deg), ``build_kwargs``, ``python_callbacks``, ``end_deg``
        (see :func:`pistones.analysis.backends.exudyn.run.run_exudyn`).

    Returns
    -------
    SimulationResult

    Raises
    ------
    ValueError
        For an unknown backend, or options the chosen backend does not take.
    """
    from pistones.analysis.guards import check_run_memory

    check_run_memory(params, store, evaluate)          # a history that cannot fit: exit 2 before the run
    if backend == "ode":
        if model_script is not None or options:
            extra = sorted(options) + (["model_script"] if model_script is not None else [])
            raise ValueError(f"the ode backend takes no {', '.join(extra)} (Exudyn options)")
        from pistones.analysis.backends.ode.run import simulate as simulate_ode

        return simulate_ode(params, nes=nes, store=store, evaluate=evaluate, pressure=pressure)
    if backend == "exudyn":
        from pistones.analysis.backends.exudyn.run import run_exudyn

        return run_exudyn(params, nes=nes, model_script=model_script, store=store, evaluate=evaluate,
                          pressure=pressure, **options)
    raise ValueError(f"unknown backend {backend!r} (expected one of {', '.join(BACKENDS)})")
