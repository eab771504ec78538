"""PendulumNES: a point mass ``m_t`` at ``L_t`` below a revolute joint at the pin (docs/model.md s.1, s.4).

Modelled as a 2-D rigid body whose node is the pivot and whose mass sits at local
``(-L_t, 0)``, inertia ``m_t L_t^2`` about the pivot (a point mass): its rotation
coordinate is ``gamma`` itself (``x_m = x_pin - L_t cos gamma``, ``z_m = e_p - L_t sin gamma``).
A ``RevoluteJoint2D`` ties the pivot to the pin; the torsion coupling is a separate
:class:`~pistones.models.components.torsion_spring.TorsionSpring`.
"""
from __future__ import annotations

import exudyn.itemInterface as ii

from pistones.models.components.base import Component, add_gravity


class PendulumNES(Component):
    """Parameters: ``pin_marker`` (position marker of the pivot), ``pin_reference`` (its
    reference position [x, z], m), ``mass`` m_t (kg), ``length`` L_t (m), ``gravity`` (m/s^2),
    ``pin_velocity`` (the pivot's initial velocity [x', z'], m/s; default at rest).

    Attributes
    ----------
    node, body, joint : indices
    rotation_marker : MarkerIndex
        Coordinate marker of ``gamma``.
    mass : float
    """

    def __init__(self, mbs, pin_marker, pin_reference, mass: float, length: float, gravity: float,
                 pin_velocity=(0.0, 0.0)):
        super().__init__()
        self.mass, self.length = float(mass), float(length)
        ref = [pin_reference[0], pin_reference[1], 0.0]
        if tuple(pin_velocity) == (0.0, 0.0):
            node = ii.NodeRigidBody2D(referenceCoordinates=ref)
        else:       # the pivot's initial velocity (an offset slider-crank, docs/model.md s.2)
            node = ii.NodeRigidBody2D(referenceCoordinates=ref, initialVelocities=[*pin_velocity, 0.0])
        self.node = mbs.AddNode(node)
        self.body = mbs.AddObject(ii.ObjectRigidBody2D(nodeNumber=self.node, mass=self.mass,
                                                       inertia=self.mass * self.length**2,
                                                       centerOfMass=[-self.length, 0.0]))
        add_gravity(mbs, self.body, gravity)
        pivot = mbs.AddMarker(ii.MarkerNodePosition(nodeNumber=self.node))
        self.joint = mbs.AddObject(ii.ObjectJointRevolute2D(markerNumbers=[pin_marker, pivot]))
        self.rotation_marker = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=self.node, coordinate=2))
