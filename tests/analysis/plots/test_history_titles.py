"""Plot titles say how many cycles they show, also for a short run that stored fewer."""
from types import SimpleNamespace

import numpy as np
import xarray as xr

from pistones.analysis.plots.history import _cycles_text, _n_shown


def _res(n_cycles):
    cycle = np.repeat(np.arange(1, n_cycles + 1), 4)
    return SimpleNamespace(history=xr.Dataset({"cycle": ("crank_angle_deg", cycle)},
                                              coords={"crank_angle_deg": np.arange(cycle.size, dtype=float)}))


def test_titles_count_the_cycles_shown():
    assert _n_shown([_res(60), _res(60)], 3) == 3
    assert _n_shown([_res(60), _res(2)], 3) == 2            # a 2-cycle run shows 2, not "last 3"
    assert _cycles_text(1) == "last cycle" and _cycles_text(2) == "last 2 cycles"
