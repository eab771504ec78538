"""Shared machinery of the Exudyn components (issue 3).

Frame: Exudyn's 2-D items live in the x-y plane. We map Exudyn ``X`` to the cylinder axis
``x`` (up) and Exudyn ``Y`` to the lateral ``z`` (towards TS); a rotation about Exudyn's
``Z`` is then positive when a point above the pin moves towards TS, i.e. it *is* the
tilt ``beta`` (and the pendulum angle ``gamma``) of docs/model.md s.1.

Component contract (every class in this package that subclasses :class:`Component`):

1. ``__init__(mbs, ...)`` adds its nodes, objects, markers and loads to the Exudyn
   ``MainSystem`` ``mbs`` at once, from explicit arguments (no globals).
2. It exposes what the next component needs as attributes (markers, coordinate markers,
   node and object indices), documented in its class docstring.
3. Symbolic user functions it creates are appended to ``self.user_functions``; they must
   stay referenced while the system lives, which the :class:`Model` that collects the
   components guarantees.
4. ``mass`` (kg) is the mass the component adds to the pin's axial load path (0 if none):
   the reduced :class:`~pistones.models.components.crank_drive.CrankDrive` needs it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import exudyn as exu
from exudyn.advancedUtilities import CreateSymbolicUserFunction

esym = exu.symbolic


class Component:
    """Base class: see the module docstring for the contract."""

    mass: float = 0.0

    def __init__(self):
        self.user_functions: list = []

    def symbolic(self, mbs, function, name: str, item_type: str):
        """Record ``function`` as an Exudyn symbolic user function (C++) and keep it alive.

        If ``mbs.variables["pistones.python_callbacks"]`` is true, a plain Python callback
        that evaluates the recorded expression is returned instead: Exudyn then calls
        Python at every evaluation (the slow fallback, kept to measure what the symbolic
        functions save).
        """
        uf = CreateSymbolicUserFunction(mbs, function, name, itemTypeName=item_type)
        self.user_functions.append(uf)
        if mbs.variables.get("pistones.python_callbacks", False):
            evaluate = uf.Evaluate

            def callback(*args):
                return evaluate(*args)

            self.user_functions.append(callback)
            return callback
        return uf


def add_gravity(mbs, body, g: float) -> None:
    """Gravity ``g`` (m/s^2) along -x (Exudyn -X) on one body."""
    marker = mbs.AddMarker(exu.itemInterface.MarkerBodyMass(bodyNumber=body))
    mbs.AddLoad(exu.itemInterface.LoadMassProportional(markerNumber=marker, loadVector=[-g, 0.0, 0.0]))


@dataclass
class Model:
    """An assembled piston model, as a model script's ``build`` returns it.

    Attributes
    ----------
    piston : Piston
        Carries the lateral coordinates read out as ``e_t``, ``e_b``.
    contacts : dict
        ``{"A": SkirtContact, "B": ..., "C": ..., "D": ...}``; extra contacts may use other keys.
    gas : GasLoad
    crank : CrankDrive
    pendulums : list of PendulumNES
        Empty for the 2-DOF model; the first one is reported as ``gamma``.
    parts : list of Component
        Everything else (pins, springs), kept so their user functions stay alive.
    film : SkirtFilm or None
        The lubricated skirt (``contact.model = "reynolds"``), which replaces the corner
        contacts (``contacts`` is then empty); the backend reads its film variables out.
    """

    piston: object
    contacts: dict
    gas: object
    crank: object
    pendulums: list = field(default_factory=list)
    parts: list = field(default_factory=list)
    film: object = None

    @property
    def components(self) -> list:
        """Every component of the model: piston, gas load, crank, contacts, pendulums, other parts, film."""
        film = [self.film] if self.film is not None else []
        return [self.piston, self.gas, self.crank, *self.contacts.values(), *self.pendulums, *self.parts, *film]

    def pre_step_hooks(self) -> list:
        """The ``pre_step(mbs, t)`` methods of the components that need one before each solver step: the pivot
        friction's reaction (:class:`~pistones.models.components.torsion_spring.TorsionSpring` with
        ``pivot_mu_r > 0``) and the film's (:class:`~pistones.models.components.skirt_film.SkirtFilm` sets
        ``pre_step`` for the mass-conserving fill and for the content film's liner-film supply)."""
        return [p.pre_step for p in self.components
                if getattr(p, "pivot_mu_r", 0.0) > 0.0 or (p is self.film and hasattr(p, "pre_step"))]

    @property
    def has_pendulum(self) -> bool:
        """Whether the model carries a pendulum NES (its kind: 3-DOF, else 2-DOF)."""
        return bool(self.pendulums)

    @property
    def degrees_of_freedom(self) -> int:
        """Degrees of freedom: the piston's two (lateral pin motion, tilt) plus one per listed pendulum."""
        return 2 + len(self.pendulums)

    def built_parameters(self, mbs) -> dict:
        """The physical values the assembled system really uses, read back from Exudyn's items.

        Piston mass and inertia about the pin, pin mass, each pendulum's mass and length
        (from its centre of mass) with the ``k_t``, ``c_t`` of the torsion coupling attached
        to it, and the contact corners' heights above the pin: a value changed inside an
        edited script shows here. One entry per pendulum: the first is ``nes.*`` (the
        parameter group), the second ``nes2.*``, and so on; a torsion coupling attached to no
        listed pendulum is ``spring1.*``, ``spring2.*``.
        """
        out: dict = {}
        body = mbs.GetObject(self.piston.body)
        out["piston.m_pis"] = float(body["mass"])
        out["piston.i_pis"] = float(body["inertia"])
        tags = {}
        for i, pend in enumerate(self.pendulums):
            b = mbs.GetObject(pend.body)
            tag = "nes" if i == 0 else f"nes{i + 1}"
            tags[int(pend.rotation_marker)] = tag
            out[f"{tag}.m_t"] = float(b["mass"])
            out[f"{tag}.length"] = float(sum(c * c for c in b["centerOfMass"]) ** 0.5)
        loose = 0
        for part in self.parts:
            if hasattr(part, "k_t"):
                markers = [int(m) for m in mbs.GetObject(part.connector)["markerNumbers"]] \
                    if hasattr(part, "connector") else []
                tag = next((tags[m] for m in markers if m in tags), None)
                if tag is None:
                    loose += 1
                    tag = f"spring{loose}"
                out[f"{tag}.k_t"], out[f"{tag}.c_t"] = float(part.k_t), float(part.c_t)
            elif type(part).__name__ == "Pin":
                out["piston.m_pin"] = float(mbs.GetObject(part.body)["mass"])
        for key, contact in self.contacts.items():
            if hasattr(contact, "height"):
                out[f"contact.{key}.height"] = float(contact.height)
        return out

    def unlisted_bodies(self, mbs) -> list:
        """Rigid bodies in ``mbs`` that the model does not list (not the piston, not a pendulum).

        A pendulum built but left out of ``pendulums=[...]`` still moves in the simulation,
        but the read-out ignores it and the run is labelled by what is listed: such a body is
        reported, ``[(object index, name), ...]``.
        """
        known = {int(self.piston.body), *(int(p.body) for p in self.pendulums)}
        out = []
        for i in range(mbs.systemData.NumberOfObjects()):
            obj = mbs.GetObject(i)
            if obj.get("objectType") == "RigidBody2D" and i not in known:
                out.append((i, str(obj.get("name", f"object {i}"))))
        return out

    @property
    def user_functions(self) -> list:
        """The Exudyn user functions of all components (kept referenced while the system lives)."""
        return [uf for c in self.components for uf in c.user_functions]
