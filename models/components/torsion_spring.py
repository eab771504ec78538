"""TorsionSpring: cubic spring plus linear damper between two rotations (docs/model.md s.4), with the
absorber pivot's Coulomb friction when asked.

``T = k_t (gamma - beta)^3 + c_t (gamma' - beta')``: torque ``+T`` on the first rotation
(the piston) and ``-T`` on the second (the pendulum). It is an
``ObjectConnectorCoordinateSpringDamper`` on the two rotation coordinates whose force is
:func:`pistones.models.laws.torsion_torque` (the one copy of the law) recorded
as an Exudyn symbolic user function. The connector measures ``q1 - q0`` and acts against
it, so with markers ``[beta, gamma]`` it applies exactly those signs.

**Pivot friction** (``nes.pivot_friction > 0``, issue 22 item 4): the regularised Coulomb torque
``T_f = mu r |R| tanh((gamma' - beta') / w)`` (:func:`pistones.models.laws.pivot_friction_torque`,
rebound to Exudyn's symbolic ``tanh``) adds to ``T``. The pivot reaction ``R = m_t (a_m - g)``
(:func:`pistones.models.hardware.pivot_reaction`; ``a_m`` the absorber's centre of mass) depends on
the accelerations the torque changes. Reading it inside the Newton iterations of the
generalized-alpha solver gives the iterate's accelerations, not the converged ones (about twice the
physical reaction was seen), so the reaction is taken from the converged steps instead: before each
step (:meth:`pre_step`) ``|R|`` is read from the last two converged states and extrapolated
linearly to the end of the step, a second-order predictor like the solver itself. The symbolic
function reads it as a named ``exudyn.symbolic.Real`` whose value the pre-step sets.
"""
from __future__ import annotations

import itertools
import math

import exudyn as exu
import exudyn.itemInterface as ii

from pistones.models.components.base import Component
from pistones.models.laws import PIVOT_SLIP_RATE, pivot_friction_torque, rebind, torsion_torque

_pivot_sym = rebind(pivot_friction_torque, tanh=exu.symbolic.tanh)
_names = itertools.count()


class TorsionSpring(Component):
    """Parameters: ``rotation0`` (piston ``beta``), ``rotation1`` (pendulum ``gamma``) coordinate markers,
    ``k_t`` (N m/rad^3), ``c_t`` (N m s/rad); with ``pivot_mu_r > 0`` (``nes.pivot_friction *
    nes.pivot_radius``, m) the pivot friction of ``absorber`` (a body with ``body``, ``mass`` and the
    local position ``centre`` of its centre of mass), under gravity ``gravity`` (m/s^2, along -X).

    Attributes
    ----------
    connector : ObjectIndex
    k_t, c_t : float
        The coupling's cubic stiffness and damping as built.
    pivot_mu_r : float
        ``mu r`` of the pivot friction (m), 0 without it.
    """

    def __init__(self, mbs, rotation0, rotation1, k_t: float, c_t: float, *, pivot_mu_r: float = 0.0,
                 absorber=None, gravity: float = 0.0):
        super().__init__()
        k_t, c_t = float(k_t), float(c_t)
        self.k_t, self.c_t = k_t, c_t
        self.pivot_mu_r = mu_r = float(pivot_mu_r)
        if mu_r > 0.0:
            if absorber is None:
                raise ValueError("TorsionSpring: pivot friction needs the absorber body")
            self._absorber, self._g = absorber, float(gravity)
            self._centre = [-getattr(absorber, "length", 0.0), 0.0, 0.0]
            self.reaction = exu.symbolic.Real(f"pistones_pivot_reaction_{next(_names)}", 0.0)
            self._history: list = []           # (t, |R|) of the last two converged states
            reaction = self.reaction

            def torque(mbs, t, itemNumber, displacement, velocity, stiffness, damping, offset):
                return (torsion_torque(displacement, velocity, k_t, c_t)
                        + _pivot_sym(velocity, reaction, mu_r, PIVOT_SLIP_RATE))
        else:
            def torque(mbs, t, itemNumber, displacement, velocity, stiffness, damping, offset):
                return torsion_torque(displacement, velocity, k_t, c_t)

        uf = self.symbolic(mbs, torque, "springForceUserFunction", "ObjectConnectorCoordinateSpringDamper")
        self.connector = mbs.AddObject(ii.ObjectConnectorCoordinateSpringDamper(
            markerNumbers=[rotation0, rotation1], springForceUserFunction=uf))

    def pivot_reaction(self, mbs) -> float:
        """``|R| = m_t |a_m - g|`` (N) from the absorber's acceleration output of the current state.

        This is the solver's *algorithmic* acceleration: at spectral radius 1 it alternates about
        the physical one (0, then 2 x, from a zero start), which is why :meth:`pre_step` does not use it.
        """
        a = mbs.GetObjectOutputBody(self._absorber.body, exu.OutputVariableType.Acceleration,
                                    localPosition=self._centre)
        return self._absorber.mass * math.hypot(a[0] + self._g, a[1])

    def pre_step(self, mbs, t: float) -> None:
        """Set the reaction of the step that starts at ``t``.

        The generalized-alpha update ``v_(n+1) = v_n + h (a_n + a_(n+1)) / 2`` makes the velocity
        difference of two converged steps the physical acceleration at the mid-step to second order,
        ``(v_(n+1) - v_n) / h = x''(t_(n+1/2)) + O(h^2)``, whatever the algorithmic accelerations do.
        From the absorber centre's velocity at the last three step starts, ``|R|`` at the last two
        mid-steps is extrapolated linearly to the end of the step (``t + h``). The first step uses
        no friction, the second the one mid-step value.
        """
        if self.pivot_mu_r <= 0.0:
            return
        v = mbs.GetObjectOutputBody(self._absorber.body, exu.OutputVariableType.Velocity,
                                    localPosition=self._centre)
        h = self._history
        while h and h[-1][0] >= t:         # a step redone (halved after a Newton failure): drop what it replaced
            h.pop()
        h.append((t, float(v[0]), float(v[1])))
        del h[:-3]
        m, g = self._absorber.mass, self._g
        mids = [(0.5 * (t0 + t1), m * math.hypot((x1 - x0) / (t1 - t0) + g, (y1 - y0) / (t1 - t0)))
                for (t0, x0, y0), (t1, x1, y1) in zip(h[:-1], h[1:])]
        if not mids:
            r = 0.0
        elif len(mids) == 1:
            r = mids[0][1]
        else:
            (tm0, r0), (tm1, r1) = mids
            step = h[-1][0] - h[-2][0]
            r = r1 + (r1 - r0) * (t + step - tm1) / (tm1 - tm0)
        self.reaction.SetValue(max(r, 0.0))
