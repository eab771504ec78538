"""Progress bars for long jobs (tqdm on stderr), kept out of the computing code.

Library functions take an optional callback; the commands build it here, so a script calling
the library stays quiet unless it asks for progress.
"""
from __future__ import annotations

import math
from contextlib import contextmanager
from typing import Callable, Iterator


@contextmanager
def energy_progress(e_min: float, e_max: float, desc: str, *, enabled: bool = True) -> Iterator[Callable[[float], None]]:
    """A bar over ``log(E)`` from ``e_min`` to ``e_max`` (J) for a continuation; yields ``on_point(E)``."""
    if not enabled:
        yield lambda e: None
        return
    from tqdm import tqdm

    span = math.log(e_max / e_min)
    bar = tqdm(total=100, desc=desc, unit="%", leave=False, dynamic_ncols=True, disable=None,  # None: off without a terminal
               bar_format="{desc}: {percentage:3.0f}% of log E |{bar}| {elapsed}<{remaining}")
    done = [0]

    def on_point(e: float) -> None:
        pct = int(max(0.0, min(1.0, math.log(max(e, e_min) / e_min) / span)) * 100)
        if pct > done[0]:
            bar.update(pct - done[0])
            done[0] = pct

    try:
        yield on_point
    finally:
        bar.close()
