"""RotorAbsorber: a centroidal rotor on the pin, the absorber the reciprocating field cannot drive (docs/model.md s.4).

A 2-D rigid body of mass ``m_t`` whose node is both its pivot and its centre of mass
(``centerOfMass = [0, 0]``), inertia ``I_r = m_t rho^2`` about it (``rho`` =
``nes.rotor_gyration``); a ``RevoluteJoint2D`` ties it to the pin. Its rotation coordinate
is ``gamma``. The pin's acceleration acts at the rotor's centre, so it exerts no torque on
the rotor: only the coupling torque ``-T`` of the
:class:`~pistones.models.components.torsion_spring.TorsionSpring` turns it. Same attributes
as :class:`~pistones.models.components.pendulum_nes.PendulumNES`, so a :class:`Model` lists it
among its ``pendulums`` and the read-out reports ``gamma`` the same way.
"""
from __future__ import annotations

import exudyn.itemInterface as ii

from pistones.models.components.base import Component, add_gravity


class RotorAbsorber(Component):
    """Parameters: ``pin_marker`` (position marker of the pivot), ``pin_reference`` (its
    reference position [x, z], m), ``mass`` m_t (kg), ``gyration`` rho (m): ``I_r = m_t rho^2``,
    ``gravity`` (m/s^2).

    Attributes
    ----------
    node, body, joint : indices
    rotation_marker : MarkerIndex
        Coordinate marker of ``gamma``.
    mass, inertia : float
    """

    def __init__(self, mbs, pin_marker, pin_reference, mass: float, gyration: float, gravity: float):
        super().__init__()
        self.mass = float(mass)
        self.inertia = self.mass * float(gyration) ** 2
        self.node = mbs.AddNode(ii.NodeRigidBody2D(referenceCoordinates=[pin_reference[0], pin_reference[1], 0.0]))
        self.body = mbs.AddObject(ii.ObjectRigidBody2D(nodeNumber=self.node, mass=self.mass, inertia=self.inertia,
                                                       centerOfMass=[0.0, 0.0]))
        add_gravity(mbs, self.body, gravity)
        pivot = mbs.AddMarker(ii.MarkerNodePosition(nodeNumber=self.node))
        self.joint = mbs.AddObject(ii.ObjectJointRevolute2D(markerNumbers=[pin_marker, pivot]))
        self.rotation_marker = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=self.node, coordinate=2))
