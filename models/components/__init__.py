"""Exudyn building blocks of the piston models, one part per module (docs/model.md s.3, s.4).

:mod:`.base` defines the :class:`Component` contract and the :class:`Model` a model script's
``build`` returns; the parts are :mod:`.piston` (the piston body with its skirt coordinates),
:mod:`.pin`, :mod:`.crank_drive` (the slider-crank motion of the pin and the rod side force),
:mod:`.gas_load` (the gas force from a pressure table), :mod:`.skirt_contact` (the four Hertz
corners), :mod:`.skirt_film` (the lubricated skirt instead of the corners, ``contact.model = "reynolds"``), :mod:`.pendulum_nes` and :mod:`.torsion_spring` (the NES), :mod:`.rotor_absorber` (the centroidal rotor instead of the pendulum). The force laws are the
shared ones of :mod:`pistones.models.laws`, rebound to Exudyn's symbolic primitives
(:func:`rebind`), so each law exists once. The components import exudyn; they load lazily so
that the direct ODE and the CLI do not pay for it.
"""
from pistones.models.laws import hertz_force, rebind, torsion_torque

_EXUDYN = {
    "Component": "base", "Model": "base", "Piston": "piston", "Pin": "pin", "CrankDrive": "crank_drive",
    "GasLoad": "gas_load", "SkirtContact": "skirt_contact", "PendulumNES": "pendulum_nes",
    "TorsionSpring": "torsion_spring", "MinimalPiston": "minimal", "SkirtFilm": "skirt_film",
    "RotorAbsorber": "rotor_absorber",
}

__all__ = ["hertz_force", "rebind", "torsion_torque", *_EXUDYN]


def __getattr__(name):
    if name in _EXUDYN:
        import importlib

        return getattr(importlib.import_module(f".{_EXUDYN[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
