"""SkirtContact: one-sided Hertz contact of one skirt corner against the liner (docs/model.md s.3).

Penetration ``d = s * z_corner - c`` with ``s = +1`` on TS (corners A, C) and ``-1`` on ATS
(B, D); force magnitude :func:`pistones.models.laws.hertz_force` (the one copy
of the law, rebound to ``exudyn.symbolic`` primitives so it runs in C++), pushing the
corner back towards the bore centre. Implemented as an
``ObjectConnectorCartesianSpringDamper`` from a ground point to the corner point of the
piston with a symbolic ``springForceUserFunction``: the connector hands the user function
the corner's displacement and velocity relative to the ground point and applies minus the
returned vector to the corner, so returning ``[0, s f, 0]`` gives the corner ``-s f``
laterally (and nothing axially: the liner is frictionless, as in the paper).

Why not Exudyn's ``ObjectContactCoordinate``: it switches its active set only at step ends,
which is wrong for the implicit and explicit solvers alike; the spring-damper form evaluates
the non-smooth law at every stage/iteration.
"""
from __future__ import annotations

import exudyn as exu
import exudyn.itemInterface as ii
import numpy as np

from pistones.models.components.base import Component
from pistones.models.laws import hertz_force, rebind

#: corner name -> (side s, which end of the skirt)
CORNERS = {"A": (1.0, "top"), "B": (-1.0, "top"), "C": (1.0, "bottom"), "D": (-1.0, "bottom")}

_hertz_sym = rebind(hertz_force, sqrt=exu.symbolic.sqrt, fmax=exu.symbolic.max)
_hertz_np = rebind(hertz_force, sqrt=np.sqrt, fmax=np.maximum)


class SkirtContact(Component):
    """Parameters
    ----------
    mbs, piston, params
    corner : str
        ``"A".."D"`` (docs/model.md s.3); sets side and height unless given.
    height : float, optional
        Contact point height above the pin (m); default the skirt top or bottom.
    side : float, optional
        ``+1`` TS, ``-1`` ATS.

    Attributes
    ----------
    connector : ObjectIndex
    side, height : float
    clearance, k_h, c_h0 : float
        The law's constants (m, N/m^1.5, N s/m^1.25).
    """

    def __init__(self, mbs, piston, params, corner: str, *, height: float | None = None, side: float | None = None):
        super().__init__()
        if corner in CORNERS:
            s0, end = CORNERS[corner]
            side = s0 if side is None else side
            height = (piston.top if end == "top" else piston.bottom) if height is None else height
        if side is None or height is None:
            raise ValueError(f"contact {corner!r}: give side and height for a corner other than A-D")
        self.side, self.height, self.corner = float(side), float(height), corner
        s, c = self.side, params.contact.clearance
        k_h, c_h0 = params.k_hertz, params.c_hertz0
        self.clearance, self.k_h, self.c_h0 = c, k_h, c_h0

        def force(mbs, t, itemNumber, displacement, velocity, stiffness, damping, offset):
            f = _hertz_sym(s * displacement[1] - c, s * velocity[1], k_h, c_h0)
            return [0.0, s * f, 0.0]

        uf = self.symbolic(mbs, force, "springForceUserFunction", "ObjectConnectorCartesianSpringDamper")
        ground = mbs.AddObject(ii.ObjectGround(referencePosition=[0.0, 0.0, 0.0]))
        m0 = mbs.AddMarker(ii.MarkerBodyPosition(bodyNumber=ground, localPosition=[0.0, 0.0, 0.0]))
        m1 = piston.point_marker(mbs, self.height)
        self.connector = mbs.AddObject(ii.ObjectConnectorCartesianSpringDamper(
            markerNumbers=[m0, m1], springForceUserFunction=uf))

    def force_from_motion(self, z, z_dot):
        """Force magnitude (N) for the contact point's lateral position ``z`` (m) and rate (m/s).

        The same law in numpy (read-out): the backend records only the piston's motion and
        evaluates the contact forces from it instead of a force sensor per connector (a
        sensor re-evaluates the connector's user function at every recorded step).
        """
        s = self.side
        return _hertz_np(s * np.asarray(z) - self.clearance, s * np.asarray(z_dot), self.k_h, self.c_h0)
