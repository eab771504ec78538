"""Model components: the shared force laws and (issue 3) the Exudyn building blocks.

The Exudyn components import exudyn; they load lazily so that the direct ODE and the CLI
do not pay for it.
"""
from .laws import hertz_force, rebind, torsion_torque

_EXUDYN = {
    "Component": "base", "Model": "base", "Piston": "piston", "Pin": "pin", "CrankDrive": "crank_drive",
    "GasLoad": "gas_load", "SkirtContact": "skirt_contact", "PendulumNES": "pendulum_nes",
    "TorsionSpring": "torsion_spring", "MinimalPiston": "minimal",
}

__all__ = ["hertz_force", "rebind", "torsion_torque", *_EXUDYN]


def __getattr__(name):
    if name in _EXUDYN:
        import importlib

        return getattr(importlib.import_module(f".{_EXUDYN[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
