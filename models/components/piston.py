"""Piston: a 2-D rigid body whose node sits at the pin (docs/model.md s.1, s.3).

Node coordinates are the pin displacement ``(x_pin - x_pin0, e_p, beta)``; the centre of
gravity sits ``a - b`` above the pin and ``I_pis`` is taken about the pin, as docs/model.md s.3 states
them, so no parallel-axis conversion is needed (Exudyn's ``ObjectRigidBody2D`` accepts an
inertia about its reference point plus a centre-of-mass offset). The exact rigid body has
the inverted-pendulum tilt term ``m_pis (a-b)(g + x'') beta`` of docs/model.md s.3 built in.
"""
from __future__ import annotations

import exudyn as exu
import exudyn.itemInterface as ii

from pistones.models.components.base import Component, add_gravity


class Piston(Component):
    """Piston body (without pin).

    Parameters
    ----------
    mbs : exudyn.MainSystem
    params : Params
        Uses ``piston.*``, ``engine.crank_radius``, ``engine.conrod``, ``engine.gravity``.

    Attributes
    ----------
    node, body : NodeIndex, ObjectIndex
    pin_marker : MarkerIndex
        Position marker at the pin (the node).
    lateral_marker, rotation_marker : MarkerIndex
        Coordinate markers of ``e_p`` and ``beta``.
    a, skirt_length : float
        Pin below the skirt top, skirt length (m): skirt top at local ``+a``, bottom at
        ``a - L_s`` along the body axis.
    mass : float
        ``m_pis`` (kg).
    """

    def __init__(self, mbs, params):
        super().__init__()
        pis, e = params.piston, params.engine
        self.a, self.skirt_length, self.mass = pis.a, pis.skirt_length, pis.m_pis
        self.node = mbs.AddNode(ii.NodeRigidBody2D(referenceCoordinates=[e.crank_radius + e.conrod, 0.0, 0.0]))
        self.body = mbs.AddObject(ii.ObjectRigidBody2D(nodeNumber=self.node, mass=pis.m_pis, inertia=pis.i_pis,
                                                       centerOfMass=[pis.a - pis.b, 0.0]))
        add_gravity(mbs, self.body, e.gravity)
        self.pin_marker = mbs.AddMarker(ii.MarkerNodePosition(nodeNumber=self.node))
        self.axial_marker = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=self.node, coordinate=0))
        self.lateral_marker = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=self.node, coordinate=1))
        self.rotation_marker = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=self.node, coordinate=2))

    def point_marker(self, mbs, height_above_pin: float):
        """Position marker on the body axis ``height_above_pin`` (m) above the pin."""
        return mbs.AddMarker(ii.MarkerBodyPosition(bodyNumber=self.body, localPosition=[height_above_pin, 0.0, 0.0]))

    @property
    def top(self) -> float:
        """Skirt top, height above the pin (m)."""
        return self.a

    @property
    def bottom(self) -> float:
        """Skirt bottom, height above the pin (m, negative)."""
        return self.a - self.skirt_length
