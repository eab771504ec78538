"""An NES run's cached record carries the pendulum's swing and torque budget from either backend.

The selection's ``--max-swing``, the optimiser's swing constraint, the hold-out and the
sensitivity study read ``gamma_amplitude`` from the plain run record of
:func:`pistones.analysis.study.executor.run_task`; no fallback recomputes it.
"""
import math

import pytest

from pistones.analysis.study.cache import Task
from pistones.analysis.study.executor import run_task
from pistones.models import default_params


@pytest.mark.parametrize("backend", ["ode", pytest.param("exudyn", marks=pytest.mark.slow)])
def test_nes_run_record_has_the_swing(backend):
    p = default_params().with_values({"run.cycles": 2, "run.stat_cycles": 1})
    rec = run_task(Task(key="t", params=p, nes=True, design=(p.nes.mass_ratio, p.nes.k_t, p.nes.c_t), backend=backend))
    assert rec["status"] == "ok", rec["message"]
    assert rec["cycles"] == [2]
    for name in ("gamma_amplitude", "spring_torque_max", "damper_torque_max"):
        (value,) = rec["metrics"][name]
        assert value is not None and math.isfinite(value) and value >= 0.0, (name, value)
    # the pendulum is driven by the skirt's accelerations: it moves, and less than the 30 deg room in the bore
    assert 0.0 < rec["metrics"]["gamma_amplitude"][0] < math.radians(30.0)
