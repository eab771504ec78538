"""Piston: a 2-D rigid body whose node sits at the pin (docs/model.md s.1, s.3).

Node coordinates are the pin displacement ``(x_pin - x_pin0, e_p, beta)``; the centre of
gravity sits ``a - b`` above the pin and ``I_pis`` is taken about the pin, as docs/model.md s.3 states
them, so no parallel-axis conversion is needed (Exudyn's ``ObjectRigidBody2D`` accepts an
inertia about its reference point plus a centre-of-mass offset). The exact rigid body has
the inverted-pendulum tilt term ``m_pis (a-b)(g + x'') beta`` of docs/model.md s.3 built in.

A pin offset (``piston.pin_offset`` = ``d_p``, + toward TS; docs/model.md s.2, s.3) puts the
centre of gravity and the piston axis ``-d_p`` across from the pin: the body's centre of mass
is at local ``[a - b, -d_p]`` and the gas acts at :attr:`gas_marker` on the axis, so the rigid
body carries the moments ``-d_p cos(beta) (F_G + m_pis (g + x''))`` exactly. The node's
reference is the pin's height at ``theta = 0`` and its initial axial velocity the offset
slider-crank's (both the centred values at ``d = 0``).
"""
from __future__ import annotations

import exudyn as exu
import exudyn.itemInterface as ii

from pistones.models.components.base import Component, add_gravity
from pistones.models.kinematics import slider_crank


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
    gas_marker : MarkerIndex
        Where the gas force acts: the pin marker for a centred pin, else a body point on the
        piston axis at the pin's height (local ``[0, -pin_offset]``).
    reference : list of float
        The pin's reference position ``[x_pin(0), 0]`` (m, the node's).
    initial_velocity : list of float
        The pin's initial velocity ``[x_pin'(0), 0]`` (m/s); zero for ``d = 0``.
    """

    def __init__(self, mbs, params):
        super().__init__()
        pis, e = params.piston, params.engine
        self.a, self.skirt_length, self.mass = pis.a, pis.skirt_length, pis.m_pis
        d = e.crank_offset - pis.pin_offset
        self.pin_offset = pis.pin_offset
        if d == 0.0:
            x0, v0 = e.crank_radius + e.conrod, 0.0
            node = ii.NodeRigidBody2D(referenceCoordinates=[x0, 0.0, 0.0])
        else:
            x0, v0, _, _ = slider_crank(0.0, e.omega, e.crank_radius, e.conrod, d)
            x0, v0 = float(x0), float(v0)
            node = ii.NodeRigidBody2D(referenceCoordinates=[x0, 0.0, 0.0], initialVelocities=[v0, 0.0, 0.0])
        self.reference, self.initial_velocity = [x0, 0.0], [v0, 0.0]
        self.node = mbs.AddNode(node)
        com_lateral = 0.0 if pis.pin_offset == 0.0 else -pis.pin_offset
        self.body = mbs.AddObject(ii.ObjectRigidBody2D(nodeNumber=self.node, mass=pis.m_pis, inertia=pis.i_pis,
                                                       centerOfMass=[pis.a - pis.b, com_lateral]))
        add_gravity(mbs, self.body, e.gravity)
        self.pin_marker = mbs.AddMarker(ii.MarkerNodePosition(nodeNumber=self.node))
        self.axial_marker = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=self.node, coordinate=0))
        self.lateral_marker = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=self.node, coordinate=1))
        self.rotation_marker = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=self.node, coordinate=2))
        if pis.pin_offset == 0.0:
            self.gas_marker = self.pin_marker
        else:
            self.gas_marker = mbs.AddMarker(ii.MarkerBodyPosition(bodyNumber=self.body,
                                                                  localPosition=[0.0, -pis.pin_offset, 0.0]))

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
