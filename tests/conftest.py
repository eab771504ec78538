import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))


def _perturb_default_params(eps: float) -> None:
    """``PISTONES_TEST_PERTURB=EPS``: every parameter set a test loads runs at an engine speed
    ``(1 + EPS)`` times the nominal one. With EPS ~ 1e-12 the dry model's chaotic trajectories
    part after the first power stroke, as on another CPU or compiler, while every physical
    statement stays true: a test that depends on a chaotic trajectory's later cycles fails
    under it (issue 25; docs/convergence.md)."""
    import pistones.models as models
    import pistones.models.params as params

    nominal = params.load_params

    def load_params(path=None, overrides=()):
        p = nominal(path, overrides)
        return p.with_values({"engine.rpm": p.engine.rpm * (1.0 + eps)}, source="PISTONES_TEST_PERTURB")

    load_params.__doc__ = nominal.__doc__
    params.load_params = models.load_params = load_params     # default_params() calls it too

if os.environ.get("PISTONES_TEST_PERTURB"):
    _perturb_default_params(float(os.environ["PISTONES_TEST_PERTURB"]))
