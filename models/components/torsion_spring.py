"""TorsionSpring: cubic spring plus linear damper between two rotations (docs/model.md s.4).

``T = k_t (gamma - beta)^3 + c_t (gamma' - beta')``: torque ``+T`` on the first rotation
(the piston) and ``-T`` on the second (the pendulum). It is an
``ObjectConnectorCoordinateSpringDamper`` on the two rotation coordinates whose force is
:func:`pistones.models.laws.torsion_torque` (the one copy of the law) recorded
as an Exudyn symbolic user function. The connector measures ``q1 - q0`` and acts against
it, so with markers ``[beta, gamma]`` it applies exactly those signs.
"""
from __future__ import annotations

import exudyn.itemInterface as ii

from pistones.models.components.base import Component
from pistones.models.laws import torsion_torque


class TorsionSpring(Component):
    """Parameters: ``rotation0`` (piston ``beta``), ``rotation1`` (pendulum ``gamma``) coordinate markers,
    ``k_t`` (N m/rad^3), ``c_t`` (N m s/rad).

    Attributes
    ----------
    connector : ObjectIndex
    k_t, c_t : float
        The coupling's cubic stiffness and damping as built.
    """

    def __init__(self, mbs, rotation0, rotation1, k_t: float, c_t: float):
        super().__init__()
        k_t, c_t = float(k_t), float(c_t)
        self.k_t, self.c_t = k_t, c_t

        def torque(mbs, t, itemNumber, displacement, velocity, stiffness, damping, offset):
            return torsion_torque(displacement, velocity, k_t, c_t)

        uf = self.symbolic(mbs, torque, "springForceUserFunction", "ObjectConnectorCoordinateSpringDamper")
        self.connector = mbs.AddObject(ii.ObjectConnectorCoordinateSpringDamper(
            markerNumbers=[rotation0, rotation1], springForceUserFunction=uf))
