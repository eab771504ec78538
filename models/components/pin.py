"""Pin: a point mass ``m_pin`` at the piston's pin (docs/model.md s.3: ``m = m_pis + m_pin``).

It shares the piston's node (an Exudyn mass point may sit on a rigid-body node), so it
adds mass at the pin without adding coordinates or a joint; a point mass has no rotary
inertia, so whether the pin turns in its bore does not matter.
"""
from __future__ import annotations

import exudyn.itemInterface as ii

from pistones.models.components.base import Component, add_gravity


class Pin(Component):
    """Point mass on ``piston.node``.

    Attributes
    ----------
    body : ObjectIndex
    marker : MarkerIndex
        The pin position (same point as ``piston.pin_marker``).
    mass : float
        ``m_pin`` (kg).
    """

    def __init__(self, mbs, piston, params):
        super().__init__()
        self.mass = params.piston.m_pin
        self.body = mbs.AddObject(ii.ObjectMassPoint2D(nodeNumber=piston.node, mass=self.mass))
        add_gravity(mbs, self.body, params.engine.gravity)
        self.marker = piston.pin_marker
