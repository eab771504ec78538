"""CrankDrive: the slider-crank that moves the pin, and the rod's side force (docs/model.md s.2, s.3).

Three linkages (``kind``):

``"reduced"`` (default; docs/model.md s.3 exactly)
    The pin's axial coordinate is prescribed, ``x_pin(theta)`` of the undisplaced slider-crank
    (an ``ObjectConnectorCoordinate`` with symbolic offset), and the rod side force
    ``R_x tan(phi)`` with ``R_x = F_G + M (g + x_pin'')`` is a symbolic load on the pin,
    ``M`` the mass carried by the pin (piston, pin, pendulum bobs). That is the reduced
    model's law; it is not an ideal constraint (an ideal one would tilt the pin's path), so
    it has to be a load. It is folded into the gas load when the gas acts at the pin (one
    load ``[-F_G, tan(phi) (F_G + M (g + x''))]``: the pressure tree is evaluated once per
    residual). It omits from ``R_x`` the pendulum-swing part
    ``m_t L_t (sin(gamma) gamma'' + cos(gamma) gamma'^2)`` (a load cannot see accelerations):
    ~0.1 N over the first power stroke, but tens to hundreds of newtons once a pendulum swings
    (docs/exudyn.md); the minimal-coordinate model (``minimal.py``) includes it.
``"distance"``
    A massless rod as a distance constraint from a crank pin on its prescribed circle to the
    displaced pin: the constraint force is the rod force. Exact linkage geometry (rod angle
    from the displaced pin, axial pin motion coupled to ``e_p``).
``"rigid_rod"``
    Beyond the paper: a rod with mass and inertia between the crank pin (prescribed circle,
    constant speed) and the piston pin, revolute joints at both ends. Mass, inertia about its
    centre of gravity and the CG's distance from the crank pin are ``params.engine.rod_mass``,
    ``rod_inertia``, ``rod_cg`` (a ``rod`` dict overrides them). With a vanishing rod mass it
    is the ``"distance"`` linkage.

Kinematics are :func:`pistones.models.kinematics.slider_crank` itself, rebound to
``exudyn.symbolic`` so that they run in C++.
"""
from __future__ import annotations

import types

import exudyn as exu
import exudyn.itemInterface as ii
import numpy as np

from pistones.models.kinematics import kinematic_offset, slider_crank

from pistones.models.components.base import Component, add_gravity
from pistones.models.laws import rebind
from pistones.models.linkage import side_force

esym = exu.symbolic
_crank_sym = rebind(slider_crank, np=types.SimpleNamespace(sin=esym.sin, cos=esym.cos, sqrt=esym.sqrt))

KINDS = ("reduced", "distance", "rigid_rod")


class CrankDrive(Component):
    """Parameters
    ----------
    mbs, piston, params
    gas : GasLoad
        Its ``force_expression`` enters the reduced side force.
    carried : list of Component
        Bodies whose weight and inertia the pin carries axially (``reduced`` only).
    kind : {"reduced", "distance", "rigid_rod"}
    rod : dict, optional
        ``rigid_rod`` only, overrides of ``params.engine``'s rod: ``mass`` (kg, ``rod_mass``),
        ``inertia`` about its centre of gravity (kg m^2, ``rod_inertia``), ``cg_from_crank``
        (m along the rod, ``rod_cg``).

    Attributes
    ----------
    side_load : LoadIndex or None
        ``reduced``: the load that carries the side force (component ``side_component`` of
        its vector). It is the gas load itself when the gas acts at the pin (one load, so the
        pressure tree is evaluated once per residual), else a load of its own.
    rod_object : ObjectIndex or None
        ``distance``/``rigid_rod``: the constraint/joint at the piston pin (its force is the rod force).
    """

    def __init__(self, mbs, piston, params, gas, carried=(), kind: str = "reduced", rod: dict | None = None):
        super().__init__()
        if kind not in KINDS:
            raise ValueError(f"CrankDrive kind={kind!r}: use one of {KINDS}")
        self.kind = kind
        e = params.engine
        r, l, om, g = e.crank_radius, e.conrod, e.omega, e.gravity
        # kinematic offset (docs/model.md s.2): the crank axis's lateral distance from the pin's line
        d = kinematic_offset(params)
        self.offset = d
        if d != 0.0 and kind != "reduced":
            raise ValueError(f"CrankDrive kind={kind!r} with engine.crank_offset - piston.pin_offset = {d!r}: "
                             "offsets are built for the reduced linkage only")
        self.side_load = None
        self.rod_object = None
        self.params_engine = e
        ground_coord = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=mbs.AddNode(ii.NodePointGround()), coordinate=0))

        def prescribe(marker, f, f_t):
            uf = self.symbolic(mbs, f, "offsetUserFunction", "ObjectConnectorCoordinate")
            uf_t = self.symbolic(mbs, f_t, "offsetUserFunction_t", "ObjectConnectorCoordinate")
            return mbs.AddObject(ii.ObjectConnectorCoordinate(markerNumbers=[ground_coord, marker],
                                                              offsetUserFunction=uf, offsetUserFunction_t=uf_t))

        if kind == "reduced":
            x0 = piston.reference[0]          # x_pin(0): r + l for the centred slider-crank
            carried_mass = float(sum(c.mass for c in carried))

            def axial(mbs, t, itemNumber, lOffset):
                return _crank_sym(om * t, om, r, l, d)[0] - x0

            def axial_t(mbs, t, itemNumber, lOffset):
                return _crank_sym(om * t, om, r, l, d)[1]

            self.axial_constraint = prescribe(piston.axial_marker, axial, axial_t)

            def lateral(t):
                # models/linkage.side_force without the swing term (a load cannot see
                # gamma''), split linearly in F_G as k F_G + c so that the gas load carries it
                # and the pressure tree is evaluated once per residual: k is the law's
                # coefficient of F_G, c its value at F_G = 0
                _, _, xdd, tan_phi = _crank_sym(om * t, om, r, l, d)
                G = g + xdd
                return (side_force(1.0, 0.0, 0.0, G, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, tan_phi),
                        side_force(0.0, 0.0, carried_mass, G, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, tan_phi))

            self.carried_mass = carried_mass
            self._gas = gas
            if gas.marker == piston.pin_marker:
                # one load [-F_G, tan(phi) (F_G + M (g + x''))]: the pressure tree once per residual
                gas.fold_lateral(mbs, lateral)
                self.side_load, self.side_component = gas.load, 1
            else:
                def side(mbs, t, loadVector):
                    k, c = lateral(t)
                    return [0.0, k * gas.force_expression(t) + c, 0.0]

                uf = self.symbolic(mbs, side, "loadVectorUserFunction", "LoadForceVector")
                self.side_load = mbs.AddLoad(ii.LoadForceVector(markerNumber=piston.pin_marker,
                                                                loadVectorUserFunction=uf))
                self.side_component = 1
            return

        # crank pin on its circle: (r cos theta, -r sin theta) so that the rod leans towards
        # TS in the power stroke (tan(phi) > 0 for 0 < theta < 180 deg, docs/model.md s.2)
        crank_mass = params.piston.m_pin      # irrelevant (prescribed motion); sets matrix scaling
        node = mbs.AddNode(ii.NodePoint2D(referenceCoordinates=[r, 0.0], initialVelocities=[0.0, -r * om]))
        mbs.AddObject(ii.ObjectMassPoint2D(nodeNumber=node, mass=crank_mass))
        cx = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=node, coordinate=0))
        cy = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=node, coordinate=1))
        prescribe(cx, lambda mbs, t, itemNumber, lOffset: r * esym.cos(om * t) - r,
                  lambda mbs, t, itemNumber, lOffset: -r * om * esym.sin(om * t))
        prescribe(cy, lambda mbs, t, itemNumber, lOffset: -r * esym.sin(om * t),
                  lambda mbs, t, itemNumber, lOffset: -r * om * esym.cos(om * t))
        crank_pin = mbs.AddMarker(ii.MarkerNodePosition(nodeNumber=node))
        if kind == "distance":
            self.rod_object = mbs.AddObject(ii.ObjectConnectorDistance(markerNumbers=[crank_pin, piston.pin_marker],
                                                                      distance=l))
            return
        rod = {"mass": e.rod_mass, "inertia": e.rod_inertia, "cg_from_crank": e.rod_cg, **(rod or {})}
        if set(rod) != {"mass", "inertia", "cg_from_crank"}:
            raise ValueError(f"CrankDrive rod keys {sorted(rod)}: use 'mass', 'inertia', 'cg_from_crank'")
        self.rod = dict(rod)
        # rod node at its centre of gravity, rod axis from crank pin to piston pin; at theta=0
        # the rod is vertical and turns with angular velocity phi'(0) = r omega / l
        lc = float(rod["cg_from_crank"])
        rnode = mbs.AddNode(ii.NodeRigidBody2D(referenceCoordinates=[r + lc, 0.0, 0.0],
                                               initialVelocities=[0.0, -r * om * (1.0 - lc / l), r * om / l]))
        rbody = mbs.AddObject(ii.ObjectRigidBody2D(nodeNumber=rnode, mass=float(rod["mass"]),
                                                   inertia=float(rod["inertia"])))
        add_gravity(mbs, rbody, g)
        big = mbs.AddMarker(ii.MarkerBodyPosition(bodyNumber=rbody, localPosition=[-lc, 0.0, 0.0]))
        small = mbs.AddMarker(ii.MarkerBodyPosition(bodyNumber=rbody, localPosition=[l - lc, 0.0, 0.0]))
        mbs.AddObject(ii.ObjectJointRevolute2D(markerNumbers=[crank_pin, big]))
        self.rod_object = mbs.AddObject(ii.ObjectJointRevolute2D(markerNumbers=[small, piston.pin_marker]))

    def side_force(self, t):
        """``reduced``: the side force (N) at times ``t`` (s), in numpy (read-out), as applied."""
        e = self.params_engine
        _, _, xdd, tan_phi = slider_crank(e.omega * np.asarray(t), e.omega, e.crank_radius, e.conrod, self.offset)
        # the shared law with the pendulum's swing left out, as the load applies it
        return side_force(self._gas.force_at(t), 0.0, self.carried_mass, e.gravity + xdd, 0.0, 0.0, 0.0, 1.0, 0.0,
                          0.0, tan_phi)
