"""The nonlinear confirmation of the Floquet analysis: parametrically unstable designs swing in the full model.

A design whose linearised pendulum has max |multiplier| > 1.1 over one revolution swings more than
0.2 rad by cycle 40 in the full 3-DOF model; one below 0.8 stays below 0.02 rad (docs/stability.md).
"""
import pytest

from pistones.analysis.backends.simulate import simulate
from pistones.models.floquet import max_multiplier
from pistones.models import default_params


@pytest.mark.parametrize("design, unstable", [((10.0, 25.0, 0.005), True), ((12.5, 80.0, 0.02), False)])
def test_swing_follows_the_floquet_multiplier(design, unstable):
    eps, kt, ct = design
    p = default_params().with_values({"nes.mass_ratio": eps, "nes.k_t": kt, "nes.c_t": ct,
                                      "run.cycles": 40, "run.stat_cycles": 5})
    mu = max_multiplier(eps, ct, p.engine.rpm, p)
    res = simulate(p, nes=True, store="none", evaluate="stats")
    assert res.success
    swing = res.cycle_values("gamma_amplitude")
    spring, damper = res.cycle_values("spring_torque_max"), res.cycle_values("damper_torque_max")
    assert len(swing) == 5 and (spring >= 0).all() and (damper >= 0).all()
    if unstable:
        assert mu > 1.1 and swing.max() > 0.2
    else:
        assert mu < 0.8 and swing.max() < 0.02
        # the torque budget: at this damping the cubic spring barely acts (docs/stability.md)
        assert spring.max() < 1e-3 * damper.max()
