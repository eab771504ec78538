"""Parameter sets: frozen, validated dataclasses read from TOML (docs/model.md s.8).

Every physical number the models use lives here, grouped as in the TOML file
(``engine``, ``gas``, ``piston``, ``contact``, ``nes``, ``friction``, ``lube``, ``liner``,
``solver``, ``run``).
Units are SI with angles in degrees; each field's unit is stated once, in
``FIELD_UNITS``, and checked against the unit a TOML entry declares.

The default set ``crf450-estimate`` ships as ``data/crf450-estimate.toml`` inside the
package. A user file is merged over it, so it needs only the values it changes;
``--set group.key=value`` overrides one value after that.

Bad input raises :class:`ParameterError` whose message is one line naming the
offending key and value; the CLI turns it into exit status 2.

Plausibility bounds: besides its sign, every value must lie in a physically sane range
(``lo``/``hi`` of its field, the reason in ``why``; listed in the group docstrings and in the
comments of ``data/crf450-estimate.toml``), and the geometry must close: the pin and the
centre of gravity on the skirt, the rod longer than the crank radius and the pendulum with
room to swing in the bore (:data:`MIN_SWING_DEG`). Most shipped values are estimates
(docs/model.md); the bounds catch typing slips (a clearance in mm typed as m, an rpm in
rad/s) before hours of computing. ``Params(..., bounds=False)`` / ``with_values(...,
bounds=False)`` skips them for deliberate model tricks (an NNM model switching contact off
with a 1 m clearance), never for user input.
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any, Iterable, Mapping

DEFAULT_SET = "crf450-estimate"


class ParameterError(ValueError):
    """A parameter file, key or value that cannot be used (one-line message)."""


def _f(unit: str, check: str = "positive", doc: str = "", lo: float | None = None, hi: float | None = None,
       why: str = ""):
    """A parameter field: unit, sign check, description and plausibility bounds ``lo <= v <= hi``."""
    return field(metadata={"unit": unit, "check": check, "doc": doc, "lo": lo, "hi": hi, "why": why})


#: the pendulum must have room to swing at least this far in the bore: its bob, ``L_t`` from
#: the pin, moves ``L_t sin(gamma)`` sideways from a pin that sits up to ``c`` off the axis,
#: so ``L_t sin(MIN_SWING_DEG) <= bore/2 - clearance``, i.e. ``L_t <= bore - 2 clearance``
#: at 30 deg (the paper's 50 mm in a 96 mm bore has room for 73.6 deg)
MIN_SWING_DEG = 30.0


#: allowed values of the string-valued parameters (check ``"choice"``)
CHOICES: dict[str, tuple[str, ...]] = {"contact.model": ("hertz", "reynolds"),
                                        # the lubricated skirt's models (issue 21, docs/lubrication.md s.11)
                                        "lube.cavitation": ("swift-stieber", "mass-conserving"),
                                        "lube.supply": ("flooded", "liner-film"),
                                        "lube.skirt": ("rigid", "elastic"),
                                        "lube.elasticity": ("quasi-static", "dynamic"),
                                        "nes.absorber": ("pendulum", "rotor")}


@dataclass(frozen=True)
class Engine:
    """Engine geometry and speed, TOML group ``engine`` (docs/model.md s.2, s.8).

    The crank radius is ``r = stroke/2``; the crank axis may sit ``crank_offset`` off the
    bore axis (the offset slider-crank of docs/model.md s.2).

    Plausibility bounds: bore 10 mm .. 0.5 m, stroke 5 mm .. 0.5 m, conrod <= 1.5 m and longer
    than stroke/2, rpm 60 .. 20,000, gravity <= 100 m/s^2, rod mass <= 20 kg, rod inertia
    <= 1 kg m^2, rod_cg on the rod.

    Attributes
    ----------
    bore : float
        Cylinder bore ``B`` (m); the piston area is ``pi B^2/4``.
    stroke : float
        Piston stroke (m); the crank radius is ``r = stroke/2``.
    conrod : float
        Connecting-rod length ``l`` between the pin centres (m); must exceed ``r``.
    rpm : float
        Engine speed (rpm); constant over a run.
    gravity : float
        Gravitational acceleration ``g`` along ``-x``, the cylinder axis pointing up (m/s^2); 0
        switches gravity off.
    rod_mass : float
        Connecting-rod mass (kg); only the Exudyn rigid-rod linkage uses it, the reduced model's
        rod is massless.
    rod_inertia : float
        Connecting-rod moment of inertia about its centre of gravity (kg m^2); rigid-rod option only.
    rod_cg : float
        Distance of the rod's centre of gravity from the crank pin (m), less than ``conrod``;
        rigid-rod option only.
    crank_offset : float
        Lateral offset of the crank axis from the bore axis (m), positive toward the thrust
        side TS; default 0. ``|crank_offset| < r`` and ``r + |crank_offset - pin_offset| < l``
        (docs/model.md s.2).
    """

    bore: float = _f("m", doc="cylinder bore B", lo=0.01, hi=0.5, why="engine bores")
    stroke: float = _f("m", doc="stroke (crank radius r = stroke/2)", lo=0.005, hi=0.5, why="engine strokes")
    conrod: float = _f("m", doc="connecting-rod length l", hi=1.5, why="engine connecting rods")
    rpm: float = _f("rpm", doc="engine speed", lo=60.0, hi=20000.0,
                    why="one revolution per second up to the fastest piston engines")
    gravity: float = _f("m/s^2", "nonneg", doc="gravity along -x", hi=100.0, why="10 g")
    rod_mass: float = _f("kg", doc="connecting-rod mass (rigid-rod Exudyn option only)", hi=20.0,
                         why="single-cylinder rods")
    rod_inertia: float = _f("kg m^2", doc="connecting-rod inertia about its centre of gravity (rigid-rod option)",
                            hi=1.0, why="single-cylinder rods")
    rod_cg: float = _f("m", doc="rod centre of gravity from the crank pin (rigid-rod option)")
    # issue 21 item 5 (a default keeps Engine(...) built without it on the centred crank)
    crank_offset: float = field(default=0.0, metadata={"unit": "m", "check": "finite",
                                                       "doc": "crank axis off the bore axis, + toward TS"})

    @property
    def crank_radius(self) -> float:
        """Crank radius ``r = stroke/2`` (m)."""
        return 0.5 * self.stroke

    @property
    def omega(self) -> float:
        """Crank angular speed (rad/s)."""
        return self.rpm * 2.0 * math.pi / 60.0

    @property
    def piston_area(self) -> float:
        """Piston crown area ``A_p = pi B^2/4`` (m^2)."""
        return math.pi * self.bore**2 / 4.0

    @property
    def cycle_time(self) -> float:
        """Duration of one four-stroke cycle, 720 deg of crank angle (s)."""
        return 4.0 * math.pi / self.omega


@dataclass(frozen=True)
class Gas:
    """Cylinder pressure model, TOML group ``gas`` (docs/model.md s.2).

    A single-zone first-law model with a Wiebe heat release, integrated in crank angle from
    inlet-valve closing (IVC = BDC) to exhaust-valve opening (EVO = BDC); ``p = p_ivc`` over the
    exhaust and intake strokes. A measured trace (``--pressure-trace``) replaces it.

    Plausibility bounds: compression ratio <= 30, gamma <= 5/3 (monatomic gas), q_in <= 100 kJ
    per cycle, theta_start in [-180, 180] deg, burn duration <= 360 deg, wiebe_a <= 50,
    wiebe_m <= 20, p_ivc <= 10 MPa, p_ref <= 10 MPa.

    Attributes
    ----------
    compression_ratio : float
        Geometric compression ratio ``CR = (V_d + V_c)/V_c`` (-), > 1.
    gamma : float
        Ratio of specific heats ``gamma_g`` of the cylinder charge (-), > 1.
    q_in : float
        Heat released per cycle ``Q_in`` (J).
    theta_start : float
        Wiebe start of combustion ``theta_s`` (deg); 0 = firing TDC, negative before it.
    theta_duration : float
        Wiebe burn duration ``dtheta_b`` (deg).
    wiebe_a : float
        Wiebe efficiency factor ``a_w`` in ``Q = Q_in (1 - exp(-a_w x^m_w))`` (-).
    wiebe_m : float
        Wiebe form factor ``m_w`` (-).
    p_ivc : float
        Cylinder pressure at inlet-valve closing, BDC, and over exhaust and intake (Pa).
    p_ref : float
        Pressure under the piston (crankcase), subtracted in the gas force ``F_G`` (Pa).
    """

    compression_ratio: float = _f("-", "gt1", hi=30.0, why="piston engines")
    gamma: float = _f("-", "gt1", doc="ratio of specific heats", hi=5.0 / 3.0, why="a monatomic gas")
    q_in: float = _f("J", "nonneg", doc="heat released per cycle", hi=1e5, why="a cylinder of a few litres")
    theta_start: float = _f("deg", "finite", doc="Wiebe start of combustion (deg, 0 = firing TDC)", lo=-180.0,
                            hi=180.0, why="the closed part of the cycle")
    theta_duration: float = _f("deg", doc="Wiebe burn duration", hi=360.0, why="the closed part of the cycle")
    wiebe_a: float = _f("-", hi=50.0, why="Wiebe efficiency factors (5-7 in use)")
    wiebe_m: float = _f("-", hi=20.0, why="Wiebe form factors (1-4 in use)")
    p_ivc: float = _f("Pa", doc="pressure at inlet-valve closing (BDC)", hi=1e7, why="boosted engines")
    p_ref: float = _f("Pa", "nonneg", doc="pressure under the piston", hi=1e7, why="crankcase pressures")


@dataclass(frozen=True)
class Piston:
    """Piston and pin masses and skirt geometry, TOML group ``piston`` (docs/model.md s.1, s.3).

    Heights are measured down from the skirt top along the cylinder axis; the pin and the
    centre of gravity must lie on the skirt (``0 < a, b < skirt_length``).

    Plausibility bounds: piston mass <= 20 kg, pin mass <= 10 kg, inertia <= 1 kg m^2, skirt
    length <= 0.5 m and no longer than the bore, pin (``a``) and centre of gravity (``b``)
    on the skirt (``< skirt_length``).

    Attributes
    ----------
    m_pis : float
        Piston mass without the pin (kg).
    m_pin : float
        Gudgeon-pin mass (kg); the pin moves laterally with the piston but does not tilt.
    i_pis : float
        Piston moment of inertia about the pin axis (kg m^2).
    skirt_length : float
        Skirt length ``L_s`` between the top and bottom contact corners (m).
    a : float
        Distance of the pin below the skirt top (m).
    b : float
        Distance of the piston's centre of gravity below the skirt top (m).
    pin_offset : float
        Lateral offset of the pin axis from the piston's axis (m), positive toward the thrust
        side TS; default 0. The centre of gravity and the gas force stay on the piston axis,
        so they act about the pin with the arm ``pin_offset``; ``|pin_offset| < bore/2``
        (docs/model.md s.2, s.3).
    """

    m_pis: float = _f("kg", hi=20.0, why="pistons of engines up to a 0.5 m bore")
    m_pin: float = _f("kg", hi=10.0, why="piston pins")
    i_pis: float = _f("kg m^2", doc="piston inertia about the pin", hi=1.0, why="pistons")
    skirt_length: float = _f("m", doc="L_s", hi=0.5, why="piston skirts")
    a: float = _f("m", doc="pin below the skirt top")
    b: float = _f("m", doc="centre of gravity below the skirt top")
    # issue 21 item 5 (a default keeps Piston(...) built without it on the centred pin)
    pin_offset: float = field(default=0.0, metadata={"unit": "m", "check": "finite",
                                                     "doc": "pin axis off the piston axis, + toward TS"})

    @property
    def mass(self) -> float:
        """m = m_pis + m_pin (kg)."""
        return self.m_pis + self.m_pin


@dataclass(frozen=True)
class Contact:
    """Skirt-liner contact, TOML group ``contact`` (docs/model.md s.3, paper eq. 3).

    A corner penetrates when its lateral displacement exceeds the clearance; the force is the
    damped Hertz law ``f = max(0, k_H d^1.5 + c_H(d) dd/dt)`` with ``k_H = 4/3 E sqrt(R)``
    (:attr:`Params.k_hertz`) and ``c_H(d) = 2 zeta sqrt(1.5 k_H sqrt(d) (m_pis + m_pin))``.

    Plausibility bounds: clearance <= 1 mm (piston clearances are 10-100 um) and below a
    tenth of the bore, elastic modulus 1e8 .. 1e12 Pa (polymers to diamond), Hertz radius
    <= 10 m, damping ratio <= 1 (critical).

    Attributes
    ----------
    clearance : float
        Radial skirt-liner clearance ``c`` (m).
    e_mod : float
        Elastic modulus ``E`` of the Hertz law (Pa).
    radius : float
        Hertz contact radius ``R`` (m).
    zeta : float
        Contact damping ratio ``zeta`` (-); 0 makes the contact elastic.
    model : str
        Skirt contact model (-): ``"hertz"`` (the dry corners, default) or ``"reynolds"``
        (the oil film of docs/lubrication.md).
    """

    clearance: float = _f("m", doc="radial clearance c", hi=1e-3, why="piston clearances of 10-100 um")
    e_mod: float = _f("Pa", doc="elastic modulus E", lo=1e8, hi=1e12, why="engineering solids")
    radius: float = _f("m", doc="Hertz radius R", hi=10.0, why="skirt curvatures")
    zeta: float = _f("-", "nonneg", doc="contact damping ratio", hi=1.0, why="critical damping")
    # a default keeps Contact(...) built without it on the dry model
    model: str = field(default="hertz", metadata={"unit": "-", "check": "choice",
                                                  "doc": "skirt contact: 'hertz' (dry, default) or 'reynolds' (oil film)"})


@dataclass(frozen=True)
class NES:
    """Pendulum nonlinear energy sink, TOML group ``nes`` (docs/model.md s.4).

    A point mass ``m_t`` hangs ``length`` below the pin, coupled to the piston by a cubic
    torsion spring and a linear torsion damper acting on the relative angle ``gamma - beta``.

    Attributes
    ----------
    length : float
        Pendulum length ``L_t`` from the pin to the point mass (m).
    mass_ratio : float
        Mass ratio ``epsilon = 100 m_t / (m_pis + m_pin)`` (%); :attr:`Params.m_t` is the mass.
    k_t : float
        Cubic torsion stiffness ``k_t`` of ``k_t (gamma - beta)^3`` (Nm/rad^3).
    c_t : float
        Linear torsion damping ``c_t`` of ``c_t (dot gamma - dot beta)`` (Nms/rad).

    absorber : str
        ``"pendulum"`` (default) or ``"rotor"``: a centroidal rotor of mass ``m_t`` and inertia
        ``I_r = m_t rotor_gyration^2`` turning on the pin (no coupling to the pin's acceleration) (-).
    rotor_gyration : float
        The rotor's radius of gyration ``rho`` about its axis (m).
    pivot_friction : float
        Coulomb friction coefficient ``mu`` of the pivot bearing (-): a torque ``mu r |R|``
        (regularised, :func:`pistones.models.laws.pivot_friction_torque`) against the
        absorber's rotation relative to the piston; 0 (default) is no friction.
    pivot_radius : float
        Radius ``r`` of the pivot pin (m).

    Plausibility bounds: the length leaves room to swing :data:`MIN_SWING_DEG` in the bore
    (``L_t <= (bore/2 - clearance)/sin 30 deg = bore - 2 clearance``), mass ratio <= 100 %
    (a pendulum heavier than the piston), k_t <= 1e6 Nm/rad^3, c_t <= 1000 Nms/rad.
    """

    length: float = _f("m", doc="pendulum length L_t")
    mass_ratio: float = _f("%", doc="epsilon = 100 m_t / (m_pis + m_pin)", hi=100.0,
                           why="a pendulum no heavier than the piston")
    k_t: float = _f("Nm/rad^3", "nonneg", doc="cubic torsion stiffness", hi=1e6, why="torsion springs of this size")
    c_t: float = _f("Nms/rad", "nonneg", doc="linear torsion damping", hi=1e3, why="torsion dampers of this size")
    # the rotor absorber (issue 22 item 3; docs/model.md s.4): defaults keep NES(...) built without them
    absorber: str = field(default="pendulum", metadata={
        "unit": "-", "check": "choice",
        "doc": "'pendulum' (point mass at L_t below the pin, default) or 'rotor' (centroidal rotor on the pin)"})
    rotor_gyration: float = field(default=0.05, metadata={
        "unit": "m", "check": "positive", "lo": None, "hi": 1.0, "why": "rotors that fit in a piston",
        "doc": "rotor's radius of gyration rho about its axis: I_r = m_t rho^2 (rho = L_t: the pendulum's inertia about its pivot)"})
    # the pivot bearing's Coulomb friction (issue 22 item 4): 0 leaves the model as it was
    pivot_friction: float = field(default=0.0, metadata={
        "unit": "-", "check": "nonneg", "lo": None, "hi": 1.0, "why": "dry and lubricated bearing friction coefficients",
        "doc": "Coulomb friction coefficient mu of the absorber's pivot: torque mu r |R| against the relative rotation"})
    pivot_radius: float = field(default=0.005, metadata={
        "unit": "m", "check": "positive", "lo": None, "hi": 0.05, "why": "pivot pins that fit in a piston",
        "doc": "radius r of the absorber's pivot pin (m)"})


@dataclass(frozen=True)
class Friction:
    """Skirt lubrication and friction, TOML group ``friction`` (docs/model.md s.6).

    Used only by the friction post-processing (:mod:`pistones.analysis.friction`): each loaded
    skirt side is one lubricated conjunction; friction does not feed back into the dynamics.

    Plausibility bounds: eta0 <= 10 Pa s, alpha <= 1e-7 1/Pa, roughness sigma <= 0.1 mm,
    tau_e <= 1 GPa, c_pb <= 1, gamma_s <= 1, width <= 0.5 m, area <= 0.25 m^2, radius
    <= 1000 m, roughness group <= 10, slope ratio <= 1.

    Attributes
    ----------
    eta0 : float
        Lubricant dynamic viscosity ``eta_0`` at ambient pressure (Pa s).
    alpha : float
        Barus pressure-viscosity coefficient ``alpha`` in ``eta = eta_0 exp(alpha P)`` (1/Pa).
    sigma : float
        Composite RMS roughness ``sigma`` of skirt and liner; ``Lambda = h/sigma`` (m).
    tau_e : float
        Eyring (limiting) shear stress ``tau_e`` of the lubricant, also the boundary shear
        strength of the asperities (Pa).
    c_pb : float
        Pressure coefficient ``C_pb`` of the boundary shear, ``F_b = tau_e A_a + C_pb W_a`` (-).
    gamma_s : float
        Slope ``gamma_s`` of the limiting shear with pressure,
        ``tau_e + gamma_s (W - W_a)/A`` (-).
    width : float
        Contact length ``L`` of a side in the film-thickness formula (m).
    area : float
        Apparent contact area ``A`` of one skirt side (m^2).
    radius : float
        Axial (barrel) radius of the skirt profile ``R_f`` in the film formula, not the Hertz
        radius (m).
    roughness_group : float
        Greenwood-Williamson roughness group ``n b s`` (asperity density x radius x roughness) (-).
    slope_ratio : float
        Asperity ratio ``s/b`` in the asperity load ``W_a`` (-).
    """

    eta0: float = _f("Pa s", hi=10.0, why="lubricating oils")
    alpha: float = _f("1/Pa", "nonneg", hi=1e-7, why="piezo-viscous coefficients of oils (1-3e-8)")
    sigma: float = _f("m", hi=1e-4, why="machined surfaces")
    tau_e: float = _f("Pa", hi=1e9, why="Eyring stresses of oils")
    c_pb: float = _f("-", "nonneg", hi=1.0, why="boundary friction coefficients")
    gamma_s: float = _f("-", "nonneg", hi=1.0, why="limiting-shear slopes")
    width: float = _f("m", hi=0.5, why="piston skirts")
    area: float = _f("m^2", hi=0.25, why="piston skirts")
    radius: float = _f("m", hi=1e3, why="skirt barrel radii")
    roughness_group: float = _f("-", hi=10.0, why="Greenwood-Williamson roughness groups")
    slope_ratio: float = _f("-", hi=1.0, why="asperity slope ratios")


@dataclass(frozen=True)
class Lube:
    """Lubricated skirt, TOML group ``lube`` (``contact.model = "reynolds"``; docs/lubrication.md, docs/model.md s.13).

    Attributes
    ----------
    arc_deg : float
        Angular span of each skirt side about its thrust axis (deg).
    crown : float
        Barrel crown position ``y_c`` below the skirt top (m).
    poisson : float
        Poisson ratio ``nu`` of skirt and liner (-); ``E' = E/(1 - nu^2)``.
    n_circ : int
        Film grid intervals around one side (-); even.
    n_axial : int
        Film grid intervals along the skirt (-).
    film_floor : float
        Smooth film floor ``h_f`` of the Reynolds solve (m).
    richardson : int
        1: Richardson-extrapolate the loads from the grid and its half; 0: off (-).
    cavitation : str
        Cavitation model (-): ``"swift-stieber"`` (p >= 0, the film refills at once) or ``"mass-conserving"``
        (Elrod-Adams / JFO complementarity, the fill fraction a state).
    supply : str
        Oil supply (-): ``"flooded"`` (every edge full) or ``"liner-film"`` (the leading edge takes up the
        liner's oil film ``liner_film``).
    liner_film : float
        Oil film on the liner ahead of the skirt (m).
    skirt : str
        Skirt model (-): ``"rigid"`` or ``"elastic"`` (Winkler ``skirt_stiffness``, coupled into the wet run of the
        direct ODE; or ``compliance_file`` if given: the dynamic film's wet run on both backends and the
        standalone solver ``models/film/ehl.py``).
    elasticity : str
        How the elastic skirt's film is solved (-): ``"quasi-static"`` (film and deflection solved together at
        every evaluation, the deflection's rate left out of the squeeze term; docs/lubrication.md s.11.3.1) or
        ``"dynamic"`` (the deflection a state: each node's oil content, s.11.3.2; needs
        ``cavitation = "mass-conserving"``).
    skirt_stiffness : float
        Winkler stiffness of the skirt wall, radial pressure per deflection (Pa/m).
    compliance_file : str
        File name (-): ``.npz`` compliance matrix on the film grid ("" = none; docs/lubrication.md s.11).
    profile_file : str
        File name (-): CSV skirt profile (axial position, radial drop[, ovality]) replacing the barrel
        formula ("" = the barrel; docs/lubrication.md s.11).
    hot_clearance_change : float
        Change of the radial clearance from cold to running temperature (m); the film sees
        ``contact.clearance + hot_clearance_change``.
    """

    arc_deg: float = _f("deg", "arc", doc="angular span of each skirt side about its thrust axis")
    crown: float = _f("m", "nonneg", doc="barrel crown position y_c below the skirt top")
    poisson: float = _f("-", "poisson", doc="Poisson ratio nu of skirt and liner (E' = E/(1 - nu^2))")
    n_circ: int = _f("-", "even2", doc="film grid intervals around one side (even: the solver uses the side's symmetry)")
    n_axial: int = _f("-", "int2", doc="film grid intervals along the skirt")
    film_floor: float = _f("m", doc="h_f of the smooth floor h_eff = h_f + (h - h_f + sqrt((h - h_f)^2 + h_f^2))/2 in Reynolds")
    richardson: int = _f("-", "bool01", doc="1: Richardson-extrapolate the loads from the grid and its half (n_circ % 4 == 0, n_axial even); 0: off")
    # issue 21 (docs/lubrication.md s.11): cavitation model, oil supply, elastic skirt, profile, hot clearance
    cavitation: str = _f("-", "choice", doc="swift-stieber (p >= 0) or mass-conserving (Elrod-Adams/JFO complementarity)")
    supply: str = _f("-", "choice", doc="flooded (all edges full) or liner-film (the leading edge takes up lube.liner_film)")
    liner_film: float = _f("m", "positive", hi=1e-3, why="oil films on a liner", doc="oil film left on the liner ahead of the skirt")
    skirt: str = _f("-", "choice", doc="rigid, or elastic: the Winkler wall lube.skirt_stiffness (or lube.compliance_file "
                                       "with lube.elasticity = dynamic, both backends), film and deflection solved "
                                       "together in the wet run")
    elasticity: str = _f("-", "choice", doc="quasi-static (deflection solved at every evaluation, its rate not in the "
                                            "squeeze term) or dynamic (the deflection a state: the oil content film)")
    skirt_stiffness: float = _f("Pa/m", "positive", lo=1e8, hi=1e16, why="skirt wall stiffnesses",
                                doc="Winkler stiffness of the skirt wall (radial pressure per deflection)")
    compliance_file: str = _f("-", "path", doc=".npz compliance matrix on the film grid ('' = none)")
    profile_file: str = _f("-", "path", doc="CSV skirt profile: axial position, radial drop[, ovality] ('' = barrel formula)")
    hot_clearance_change: float = _f("m", "finite", lo=-1e-3, hi=1e-3, why="thermal clearance changes",
                                     doc="clearance change cold -> hot; the film sees contact.clearance + this")


@dataclass(frozen=True)
class Liner:
    """The liner/block's modes, TOML group ``liner`` (noise at the liner; docs/nvh.md, models/liner.py).

    One entry per mode in each array; all six have the same length. ``modes_file = "FILE.csv"``
    in the TOML group (or ``--set liner.modes_file=FILE.csv``) reads the six arrays from a CSV
    file of FE or measured modes instead (:func:`pistones.models.liner.read_liner_modes`).

    Attributes
    ----------
    freq_hz : tuple of float
        Natural frequency of each mode (Hz), > 0.
    damping : tuple of float
        Modal damping ratio (-), >= 0.
    modal_mass : tuple of float
        Modal mass (kg), > 0.
    shape_top : tuple of float
        Mode shape at the skirt-top contact height (-).
    shape_bottom : tuple of float
        Mode shape at the skirt-bottom contact height (-).
    shape_response : tuple of float
        Mode shape at the response point where ``a_liner`` is taken (-).
    """

    freq_hz: tuple = _f("Hz", "posarray", doc="natural frequency of each liner mode")
    damping: tuple = _f("-", "nonnegarray", doc="modal damping ratio of each liner mode")
    modal_mass: tuple = _f("kg", "posarray", doc="modal mass of each liner mode")
    shape_top: tuple = _f("-", "finitearray", doc="mode shape at the skirt-top contact height")
    shape_bottom: tuple = _f("-", "finitearray", doc="mode shape at the skirt-bottom contact height")
    shape_response: tuple = _f("-", "finitearray", doc="mode shape at the response point of a_liner")


@dataclass(frozen=True)
class Solver:
    """Integration tolerances, TOML group ``solver``; every backend honours them (docs/convergence.md).

    Plausibility bounds: rtol >= 1e-13, near float64 round-off; atol <= 1e-6 m, far below any clearance.

    Attributes
    ----------
    rtol : float
        Relative tolerance of the adaptive integrators (-), in (0, 1).
    atol : float
        Absolute tolerance of the skirt displacements (m); the other states' tolerances are
        scaled from it.
    sweep_rtol : float
        Relative tolerance of the design sweep's runs (-): they are read only through
        multi-cycle statistics, which the convergence study shows unchanged (docs/convergence.md).
    sweep_atol : float
        Absolute tolerance of the design sweep's runs (m).
    content_atol : float
        Absolute tolerance of the dynamic elastic skirt's oil contents (m) (oil volume per film area;
        ``lube.elasticity = "dynamic"``, docs/lubrication.md s.11.3.4); the integrated inflow's is it
        times the film's area. The convergence study (docs/convergence.md, ``convergence_content_atol``)
        measures what it costs and moves.
    """

    rtol: float = _f("-", "tol", lo=1e-13, why="float64 round-off")
    atol: float = _f("m", hi=1e-6, why="micrometre clearances")
    sweep_rtol: float = _f("-", "tol", lo=1e-13, why="float64 round-off",
                           doc="relative tolerance of the design sweep's runs")
    sweep_atol: float = _f("m", hi=1e-6, why="micrometre clearances", doc="absolute tolerance of the design sweep's runs")
    content_atol: float = _f("m", hi=1e-6, why="micrometre films",
                             doc="absolute tolerance of the dynamic elastic skirt's oil contents")


@dataclass(frozen=True)
class Run:
    """Length of a run and its output, TOML group ``run`` (docs/model.md s.5, s.11).

    Plausibility bounds: at most 100,000 cycles; output step >= 0.01 deg, 72,000 samples per cycle.

    Attributes
    ----------
    cycles : int
        Number of 720-deg engine cycles simulated from rest (-).
    stat_cycles : int
        Number of last cycles the multi-cycle statistics cover (-).
    output_step_deg : float
        Crank-angle step of the stored history (deg); at most 1 deg and a divisor of 720 deg.
    """

    cycles: int = _f("-", "int1", hi=100_000, why="days of computing per run")
    stat_cycles: int = _f("-", "int1")
    output_step_deg: float = _f("deg", "divides720", lo=0.01, why="memory: 72,000 samples per cycle")


GROUPS: dict[str, type] = {
    "engine": Engine,
    "gas": Gas,
    "piston": Piston,
    "contact": Contact,
    "nes": NES,
    "friction": Friction,
    "lube": Lube,
    "liner": Liner,
    "solver": Solver,
    "run": Run,
}

FIELD_UNITS: dict[str, str] = {
    f"{g}.{fl.name}": fl.metadata["unit"] for g, cls in GROUPS.items() for fl in fields(cls)
}


@dataclass(frozen=True)
class ParamInfo:
    """Where a value came from: its unit, source text and whether it is an estimate."""

    unit: str
    source: str
    estimate: bool = False


@dataclass(frozen=True)
class Params:
    """A complete, validated parameter set (docs/model.md s.8).

    Derive variants with :meth:`with_values` (never mutate). Units are SI with angles in
    degrees, ``-`` marks a dimensionless value; each group's docstring gives the unit and
    meaning of its fields.

    Attributes
    ----------
    engine, gas, piston, contact, nes, friction, solver, run
        The TOML groups: :class:`Engine`, :class:`Gas`, :class:`Piston`, :class:`Contact`,
        :class:`NES`, :class:`Friction`, :class:`Solver`, :class:`Run`.
    name : str
        Name of the set (the file's ``name`` entry, else its stem; ``crf450-estimate`` by default).
    info : mapping of str to ParamInfo
        ``"group.key"`` -> unit, source and estimate flag of each value (not compared).
    """

    engine: Engine
    gas: Gas
    piston: Piston
    contact: Contact
    nes: NES
    friction: Friction
    lube: Lube
    liner: Liner
    solver: Solver
    run: Run
    name: str = DEFAULT_SET
    info: Mapping[str, ParamInfo] = field(default_factory=dict, compare=False, repr=False)
    #: check the plausibility bounds (module docstring); False only for internal model tricks
    bounds: bool = field(default=True, compare=False, repr=False)

    def __post_init__(self):
        _validate(self)
        if self.bounds:
            _check_bounds(self)

    # -- derived quantities used by every model (kept here so both backends agree) --
    @property
    def m_t(self) -> float:
        """Pendulum mass m_t = epsilon/100 (m_pis + m_pin) (kg)."""
        return self.nes.mass_ratio / 100.0 * self.piston.mass

    @property
    def k_hertz(self) -> float:
        """k_H = 4/3 E sqrt(R) (N/m^1.5)."""
        return 4.0 / 3.0 * self.contact.e_mod * math.sqrt(self.contact.radius)

    @property
    def c_hertz0(self) -> float:
        """c_H(d) = c_hertz0 * d**0.25 with c_hertz0 = 2 zeta sqrt(1.5 k_H (m_pis+m_pin)) (N s/m^1.25)."""
        return 2.0 * self.contact.zeta * math.sqrt(1.5 * self.k_hertz * self.piston.mass)

    def get(self, key: str) -> Any:
        """The value of one parameter by its ``"group.key"`` name.

        Raises
        ------
        ParameterError
            For an unknown group or key.
        """
        group, name = _split_key(key)
        return getattr(getattr(self, group), name)

    def with_values(self, values: Mapping[str, Any] | None = None, source: str = "override",
                    bounds: bool | None = None, **kw) -> "Params":
        """A copy with ``{"group.key": value}`` replaced (validated).

        Parameters
        ----------
        values : mapping of str to number or str, optional
            New values by ``"group.key"``, in the units of :data:`FIELD_UNITS`.
        source : str, default "override"
            Recorded as each new value's :attr:`ParamInfo.source`.
        bounds : bool, optional
            ``False`` skips the plausibility bounds (default: as this set).
        **kw
            More values as ``group__key=value``.

        Raises
        ------
        ParameterError
            For an unknown key or an invalid value (one line naming it).
        """
        values = dict(values or {})
        values.update({k.replace("__", "."): v for k, v in kw.items()})
        groups = {g: getattr(self, g) for g in GROUPS}
        info = dict(self.info)
        for key, value in values.items():
            group, name = _split_key(key)
            groups[group] = replace(groups[group], **{name: _coerce(key, value)})
            info[key] = ParamInfo(FIELD_UNITS[key], source)
        return Params(**groups, name=self.name, info=info, bounds=self.bounds if bounds is None else bounds)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Nested plain dict ``{group: {key: value}}`` (JSON-serialisable)."""
        return {g: dataclasses.asdict(getattr(self, g)) for g in GROUPS}

    def flat(self) -> dict[str, Any]:
        """Flat plain dict ``{"group.key": value}`` in group and field order."""
        return {f"{g}.{k}": v for g, d in self.to_dict().items() for k, v in d.items()}


def _did_you_mean(key: str) -> str:
    """`` (did you mean 'group.key'?)`` for the closest known key, or ``""``."""
    import difflib

    known = [f"{g}.{f.name}" for g, cls in GROUPS.items() for f in fields(cls)]
    close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _split_key(key: str) -> tuple[str, str]:
    parts = key.split(".")
    if len(parts) != 2 or parts[0] not in GROUPS:
        hint = _did_you_mean(key) or f" (groups: {', '.join(GROUPS)})"
        raise ParameterError(f"unknown parameter {key!r}{hint}")
    group, name = parts
    if name not in {f.name for f in fields(GROUPS[group])}:
        raise ParameterError(f"unknown parameter {key!r}{_did_you_mean(key)}")
    return group, name


def _coerce(key: str, value: Any) -> Any:
    """Turn a TOML or command-line value into the field's type."""
    group, name = _split_key(key)
    check = next(f for f in fields(GROUPS[group]) if f.name == name).metadata["check"]
    if check == "path":
        if not isinstance(value, str):
            raise ParameterError(f"{key} = {value!r}: expected a file name (a string; \"\" for none)")
        return value.strip()
    if check == "choice":
        text = value.strip() if isinstance(value, str) else value
        if text not in CHOICES[key]:
            raise ParameterError(f"{key} = {value!r}: must be one of {', '.join(map(repr, CHOICES[key]))}")
        return text
    if check.endswith("array"):
        return _coerce_array(key, value)
    if isinstance(value, bool):
        raise ParameterError(f"{key} = {value!r}: expected a number")
    if isinstance(value, str):
        try:
            value = float(value.strip())
        except ValueError:
            raise ParameterError(f"{key} = {value!r}: not a number") from None
    if not isinstance(value, (int, float)):
        raise ParameterError(f"{key} = {value!r}: expected a number")
    if check in ("int1", "int2", "even2", "bool01"):
        if not math.isfinite(value) or value != int(value):
            raise ParameterError(f"{key} = {value!r}: expected a whole number")
        return int(value)
    return float(value)


def _coerce_array(key: str, value: Any) -> tuple:
    """An array parameter (the ``liner`` group): a TOML array, a sequence or ``"1,2,3"`` from ``--set``."""
    if isinstance(value, str):
        value = [t for t in value.replace(";", ",").split(",") if t.strip()]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, (list, tuple)) or not value:
        raise ParameterError(f"{key} = {value!r}: expected a non-empty array of numbers")
    out = []
    for v in value:
        if isinstance(v, bool):
            raise ParameterError(f"{key} = {value!r}: {v!r} is not a number")
        try:
            out.append(float(v.strip() if isinstance(v, str) else v))
        except (TypeError, ValueError):
            raise ParameterError(f"{key} = {value!r}: {v!r} is not a number") from None
    return tuple(out)


def _check_value(key: str, check: str, v: Any) -> None:
    if check.endswith("array"):
        need = {"posarray": (lambda x: x <= 0, "must be > 0"), "nonnegarray": (lambda x: x < 0, "must be >= 0"),
                "finitearray": (lambda x: False, "")}[check]
        for i, x in enumerate(v):
            if not math.isfinite(x):
                raise ParameterError(f"{key} = {list(v)!r}: entry {i + 1} is {x!r}, must be finite")
            if need[0](x):
                raise ParameterError(f"{key} = {list(v)!r}: entry {i + 1} is {x!r}, {need[1]}")
        return
    if check == "choice":
        if v not in CHOICES[key]:
            raise ParameterError(f"{key} = {v!r}: must be one of {', '.join(map(repr, CHOICES[key]))}")
        return
    if check == "path":
        if not isinstance(v, str):
            raise ParameterError(f"{key} = {v!r}: expected a file name (a string; \"\" for none)")
        return
    if isinstance(v, float) and not math.isfinite(v):
        raise ParameterError(f"{key} = {v!r}: must be finite")
    bad = {
        "positive": lambda: v <= 0,
        "nonneg": lambda: v < 0,
        "finite": lambda: False,
        "gt1": lambda: v <= 1,
        "tol": lambda: not (0 < v < 1),
        "int1": lambda: v < 1,
        "int2": lambda: v < 2,
        "even2": lambda: v < 2 or v % 2 != 0,
        "bool01": lambda: v not in (0, 1),
        "arc": lambda: not (0 < v < 180),
        "poisson": lambda: not (0 <= v < 0.5),
        "divides720": lambda: v <= 0 or v > 1.0 or abs(720.0 / v - round(720.0 / v)) > 1e-9,
    }[check]()
    if bad:
        need = {
            "positive": "must be > 0",
            "nonneg": "must be >= 0",
            "gt1": "must be > 1",
            "tol": "must lie in (0, 1)",
            "int1": "must be a whole number >= 1",
            "int2": "must be a whole number >= 2",
            "even2": "must be an even whole number >= 2",
            "bool01": "must be 0 or 1",
            "arc": "must lie in (0, 180) deg",
            "poisson": "must lie in [0, 0.5)",
            "divides720": "must be <= 1 deg and divide 720 deg",
        }[check]
        raise ParameterError(f"{key} = {v!r}: {need}")


def _check_bounds(p: Params) -> None:
    """Plausibility bounds of the fields (``lo``/``hi``) and of the geometry (module docstring)."""
    for g, cls in GROUPS.items():
        obj = getattr(p, g)
        for fl in fields(cls):
            md, v = fl.metadata, getattr(obj, fl.name)
            lo, hi, unit = md.get("lo"), md.get("hi"), md["unit"]
            why = f" ({md['why']})" if md.get("why") else ""
            u = "" if unit == "-" else f" {unit}"
            if lo is not None and v < lo:
                raise ParameterError(f"{g}.{fl.name} = {v!r}: implausible, must be >= {lo:g}{u}{why}")
            if hi is not None and v > hi:
                raise ParameterError(f"{g}.{fl.name} = {v!r}: implausible, must be <= {hi:g}{u}{why}")
    e, c = p.engine, p.contact
    if c.clearance > 0.1 * e.bore:
        raise ParameterError(f"contact.clearance = {c.clearance!r}: implausible, must be <= bore/10 = {0.1 * e.bore:g} m")
    if p.piston.skirt_length > e.bore:
        raise ParameterError(f"piston.skirt_length = {p.piston.skirt_length!r}: implausible, must be <= bore = "
                             f"{e.bore:g} m")
    room = (0.5 * e.bore - c.clearance) / math.sin(math.radians(MIN_SWING_DEG))
    if p.nes.length > room:
        raise ParameterError(f"nes.length = {p.nes.length!r}: the pendulum has no room to swing {MIN_SWING_DEG:g} deg "
                             f"in the bore, must be <= (bore/2 - clearance)/sin({MIN_SWING_DEG:g} deg) = {room:.5g} m")


def _validate(p: Params) -> None:
    for g, cls in GROUPS.items():
        obj = getattr(p, g)
        if not isinstance(obj, cls):
            raise ParameterError(f"group {g!r} has the wrong type")
        for fl in fields(cls):
            _check_value(f"{g}.{fl.name}", fl.metadata["check"], getattr(obj, fl.name))
    lengths = {fl.name: len(getattr(p.liner, fl.name)) for fl in fields(Liner)}
    if len(set(lengths.values())) > 1:
        n = lengths["freq_hz"]
        odd = next(k for k, v in lengths.items() if v != n)
        raise ParameterError(f"liner.{odd} has {lengths[odd]} entries, liner.freq_hz has {n}: one entry per mode in each array")
    pis = p.piston
    if not pis.a < pis.skirt_length:
        raise ParameterError(f"piston.a = {pis.a!r}: the pin must lie on the skirt (0 < a < skirt_length = {pis.skirt_length!r})")
    if not pis.b < pis.skirt_length:
        raise ParameterError(f"piston.b = {pis.b!r}: the centre of gravity must lie on the skirt (0 < b < skirt_length = {pis.skirt_length!r})")
    # the rod itself first: a too-short conrod is named, not the rod_cg that no longer fits on it
    if not p.engine.conrod > p.engine.crank_radius:
        raise ParameterError(f"engine.conrod = {p.engine.conrod!r}: must exceed the crank radius stroke/2 = {p.engine.crank_radius!r}")
    if not p.engine.rod_cg < p.engine.conrod:
        raise ParameterError(f"engine.rod_cg = {p.engine.rod_cg!r}: must lie on the rod (< conrod = {p.engine.conrod!r})")
    if not p.lube.crown <= pis.skirt_length:
        raise ParameterError(f"lube.crown = {p.lube.crown!r}: the crown must lie on the skirt (0 <= crown <= skirt_length = {pis.skirt_length!r})")
    if p.lube.richardson and (p.lube.n_circ % 4 or p.lube.n_axial % 2 or p.lube.n_axial < 4):
        raise ParameterError(f"lube.richardson = 1 needs lube.n_circ divisible by 4 and an even lube.n_axial >= 4 (got {p.lube.n_circ} x {p.lube.n_axial})")
    _validate_lube21(p)
    _check_offsets(p)


def _check_offsets(p: Params) -> None:
    """Pin and crank offset (issue 21 item 5): each smaller than its radius, and a rod that reaches."""
    e, pin = p.engine, p.piston.pin_offset
    r, d_c = e.crank_radius, e.crank_offset
    if not abs(pin) < 0.5 * e.bore:
        raise ParameterError(f"piston.pin_offset = {pin!r}: |pin_offset| must be smaller than the bore radius {0.5 * e.bore!r} m")
    if not abs(d_c) < r:
        raise ParameterError(f"engine.crank_offset = {d_c!r}: |crank_offset| must be smaller than the crank radius stroke/2 = {r!r} m")
    if pin != 0.0 and (p.nes.absorber == "rotor" or p.nes.pivot_friction > 0.0):
        what = "nes.absorber = 'rotor'" if p.nes.absorber == "rotor" else f"nes.pivot_friction = {p.nes.pivot_friction!r}"
        raise ParameterError(f"piston.pin_offset = {pin!r} with {what}: the offset pin's equations carry the pendulum "
                             f"without pivot friction only; use piston.pin_offset = 0 (engine.crank_offset works)")
    if not r + abs(d_c - pin) < e.conrod:
        raise ParameterError(f"engine.crank_offset - piston.pin_offset = {d_c - pin!r}: the rod cannot reach, "
                             f"need stroke/2 + |crank_offset - pin_offset| < conrod = {e.conrod!r} m")


def _validate_lube21(p: "Params") -> None:
    """Issue 21's lube keys: the hot film must stay open, the files must read (docs/lubrication.md s.11)."""
    lube = p.lube
    hot = p.contact.clearance + lube.hot_clearance_change
    if hot <= 0.0:
        raise ParameterError(f"lube.hot_clearance_change = {lube.hot_clearance_change!r}: the hot clearance "
                             f"contact.clearance + lube.hot_clearance_change = {hot:g} m must be > 0")
    if lube.profile_file:
        from pistones.models.film.profile import read_profile_csv

        read_profile_csv(lube.profile_file, p.piston.skirt_length)
    if lube.compliance_file:
        from pistones.models.film.profile import read_compliance_npz

        read_compliance_npz(lube.compliance_file, p.lube.n_circ, p.lube.n_axial)
    if lube.supply == "liner-film" and lube.cavitation != "mass-conserving":
        raise ParameterError(f"lube.supply = 'liner-film' with lube.cavitation = {lube.cavitation!r}: the liner "
                             f"film needs the fill fraction, set lube.cavitation = 'mass-conserving' "
                             f"(docs/lubrication.md s.11.2.2)")
    if p.contact.model == "reynolds" and lube.elasticity == "dynamic":
        # the content film (models/film/content.py) conserves oil by construction: it is a mass-conserving film
        if lube.skirt != "elastic":
            raise ParameterError(f"lube.elasticity = 'dynamic' with lube.skirt = {lube.skirt!r}: the dynamic "
                                 f"deflection needs the elastic skirt, set lube.skirt = 'elastic' "
                                 f"(docs/lubrication.md s.11.3.2)")
        if lube.cavitation != "mass-conserving":
            raise ParameterError(f"lube.elasticity = 'dynamic' with lube.cavitation = {lube.cavitation!r}: the "
                                 f"content film is mass-conserving, set lube.cavitation = 'mass-conserving' "
                                 f"(docs/lubrication.md s.11.3.2)")
    if p.contact.model == "reynolds" and lube.skirt == "elastic" and lube.compliance_file:
        if lube.elasticity != "dynamic":
            # the quasi-static kernel (models/film/skirt.py) couples the Winkler wall node by node
            raise ParameterError(f"lube.compliance_file = {lube.compliance_file!r} with lube.elasticity = "
                                 f"{lube.elasticity!r}: the quasi-static wet film couples the Winkler skirt only "
                                 f"(lube.skirt_stiffness); the compliance matrix needs lube.elasticity = 'dynamic' "
                                 f"(docs/lubrication.md s.11.3.5)")
        # the content film folds the matrix onto its half grid (mirror-symmetric, invertible there)
        from pistones.models.film.content_skirt import compliance_stiffness

        compliance_stiffness(p)


# --------------------------------------------------------------------------- loading

#: size caps of the input files (docs/robustness.md): far above any real file, far below
#: what would exhaust memory (``--params /dev/zero`` grew to 3.4 GB before, issue 27)
MAX_PARAMS_BYTES = 1 << 20              # a parameter TOML: 1 MiB (the shipped set is ~20 KiB)
MAX_TRACE_BYTES = 16 << 20              # a pressure trace CSV: 16 MiB (a 0.001-deg trace is ~15 MiB)
MAX_SCRIPT_BYTES = 1 << 20              # a model script: 1 MiB
MAX_JSON_BYTES = 64 << 20               # a selection.json / optimiser file: 64 MiB
MAX_SWEEP_NC_BYTES = 8 << 30            # a sweep.nc: 8 GiB (the 100,000-design cap with 40 cycles is ~1.3 GiB)


def _short_path(path) -> str:
    text = str(path)
    return text if len(text) <= 200 else text[:150] + "..." + text[-47:]


def _fmt_size(n: int) -> str:
    for unit, size in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n} B"


def check_input_file(path: str | Path, label: str, max_bytes: int) -> Path:
    """Refuse (ParameterError, exit 2) an input that is missing, not a regular file, or above ``max_bytes``.

    Only regular files are read: a device (``/dev/zero``, ``/dev/urandom``) would be read
    without end and a FIFO would block for ever. The size is checked before reading.
    ``label`` names the input in the message (``parameter file``, ``pressure trace``, ...).
    """
    import os
    import stat as _stat

    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise ParameterError(f"{label} {_short_path(path)!r}: no such file") from None
    except OSError as exc:
        raise ParameterError(f"cannot read {label} {_short_path(path)!r}: {exc.strerror or exc}") from None
    if _stat.S_ISDIR(st.st_mode):
        raise ParameterError(f"{label} {_short_path(path)!r} is a folder, not a file")
    if not _stat.S_ISREG(st.st_mode):
        raise ParameterError(f"{label} {_short_path(path)!r} is not a regular file (a device, FIFO or socket); "
                             f"give a file")
    if st.st_size > max_bytes:
        raise ParameterError(f"{label} {_short_path(path)!r} is {_fmt_size(st.st_size)}, above the cap of "
                             f"{_fmt_size(max_bytes)} (docs/robustness.md)")
    return path


def read_input_bytes(path: str | Path, label: str, max_bytes: int) -> bytes:
    """The bytes of a checked input file (:func:`check_input_file`), never more than ``max_bytes``."""
    path = check_input_file(path, label, max_bytes)
    try:
        with open(path, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise ParameterError(f"cannot read {label} {_short_path(path)!r}: {exc.strerror or exc}") from None
    if len(data) > max_bytes:                        # grew since the check
        raise ParameterError(f"{label} {_short_path(path)!r} is above the cap of {_fmt_size(max_bytes)}")
    return data


def _read_toml(path: Path) -> dict:
    data = read_input_bytes(path, "parameter file", MAX_PARAMS_BYTES)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise ParameterError(f"parameter file {_short_path(path)!r} is not UTF-8 text (a binary file?)") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"malformed TOML in {_short_path(path)!r}: {str(exc)[:200]}") from None
    except RecursionError:
        raise ParameterError(f"malformed TOML in {_short_path(path)!r}: nested too deeply") from None


def _entries(doc: dict, origin: str) -> Iterable[tuple[str, Any, ParamInfo | None]]:
    """Yield ``(key, value, info)`` for every entry of a parsed parameter document."""
    for group, body in doc.items():
        if group == "name":
            continue
        if group not in GROUPS:
            raise ParameterError(f"unknown parameter group {group!r} in {origin}")
        if not isinstance(body, dict):
            raise ParameterError(f"{group} in {origin} must be a table")
        for name, entry in body.items():
            key = f"{group}.{name}"
            _split_key(key)
            info = None
            if isinstance(entry, dict):
                extra = set(entry) - {"value", "unit", "source", "estimate"}
                if extra or "value" not in entry:
                    raise ParameterError(f"{key} in {origin}: an entry table needs 'value' and may have only unit, source, estimate (got {sorted(entry)})")
                unit = entry.get("unit", FIELD_UNITS[key])
                if unit != FIELD_UNITS[key]:
                    raise ParameterError(f"{key} in {origin}: unit {unit!r} given, expected {FIELD_UNITS[key]!r}")
                info = ParamInfo(FIELD_UNITS[key], str(entry.get("source", origin)), bool(entry.get("estimate", False)))
                entry = entry["value"]
            yield key, entry, info


#: the ``liner`` group's loader directive: read the modes from a CSV file (models/liner.py)
LINER_MODES_FILE = "liner.modes_file"


def _liner_file_entries(path: str | Path, base: Path | None, origin: str) -> dict[str, tuple[Any, ParamInfo]]:
    """The six ``liner`` arrays read from a modes file (relative paths from ``base``), with their source."""
    import hashlib

    from pistones.models.liner import read_liner_modes

    path = Path(path)
    if base is not None and not path.is_absolute():
        path = base / path
    try:
        modes = read_liner_modes(path)
    except ValueError as exc:
        raise ParameterError(f"{LINER_MODES_FILE} in {origin}: {exc}") from None
    sha = hashlib.sha256(path.read_bytes()).hexdigest()[:12]
    return {f"liner.{k}": (v, ParamInfo(FIELD_UNITS[f"liner.{k}"], f"modes file {path.name} (sha256 {sha})"))
            for k, v in modes.items()}


def _pop_liner_file(doc: dict, base: Path | None, origin: str) -> dict[str, tuple[Any, ParamInfo]]:
    body = doc.get("liner")
    if isinstance(body, dict) and "modes_file" in body:
        entry = body.pop("modes_file")
        entry = entry.get("value") if isinstance(entry, dict) else entry
        if not isinstance(entry, str):
            raise ParameterError(f"{LINER_MODES_FILE} = {entry!r} in {origin}: expected a file name")
        return _liner_file_entries(entry, base, origin)
    return {}


def default_param_file() -> Path:
    """Path of the shipped ``crf450-estimate.toml`` inside the installed package."""
    return Path(str(resources.files("pistones.models").joinpath(f"data/{DEFAULT_SET}.toml")))


def parse_overrides(items: Iterable[str]) -> dict[str, str]:
    """Parse ``["group.key=value", ...]`` from ``--set`` options."""
    out = {}
    for item in items:
        if "=" not in item:
            raise ParameterError(f"--set {item!r}: expected group.key=value")
        key, value = item.split("=", 1)
        key = key.strip()
        if key != LINER_MODES_FILE:
            _split_key(key)
        out[key] = value
    return out


def load_params(path: str | Path | None = None, overrides: Mapping[str, Any] | Iterable[str] = ()) -> Params:
    """Read the default set, merge ``path`` over it, then apply ``overrides``.

    Parameters
    ----------
    path : str or Path, optional
        A TOML parameter file (full or partial). Default: only the shipped set.
    overrides : mapping ``{"group.key": value}`` or iterable of ``"group.key=value"``
    """
    base_doc = _read_toml(default_param_file())
    values: dict[str, Any] = {}
    info: dict[str, ParamInfo] = {}
    for key, value, inf in _entries(base_doc, DEFAULT_SET):
        values[key] = value
        info[key] = inf or ParamInfo(FIELD_UNITS[key], DEFAULT_SET)
    from_file: dict[str, tuple[Any, ParamInfo]] = {}
    name = base_doc.get("name", DEFAULT_SET)
    if path is not None:
        path = Path(path)
        doc = _read_toml(path)
        from_file = _pop_liner_file(doc, path.parent, path.name)
        for key, value, inf in _entries(doc, path.name):
            values[key] = value
            info[key] = inf or ParamInfo(FIELD_UNITS[key], f"file {path.name}")
        name = str(doc.get("name", path.stem))
    if not isinstance(overrides, Mapping):
        overrides = parse_overrides(overrides)
    for key, (value, inf) in from_file.items():
        values[key], info[key] = value, inf
    for key, value in overrides.items():
        if key == LINER_MODES_FILE:
            for k, (v, inf) in _liner_file_entries(value, None, "--set").items():
                values[k], info[k] = v, inf
            continue
        _split_key(key)
        values[key] = value
        info[key] = ParamInfo(FIELD_UNITS[key], "--set")
    missing = [k for k in FIELD_UNITS if k not in values]
    if missing:
        raise ParameterError(f"parameter set lacks {missing[0]!r}")
    groups = {}
    for g, cls in GROUPS.items():
        kwargs = {fl.name: _coerce(f"{g}.{fl.name}", values[f"{g}.{fl.name}"]) for fl in fields(cls)}
        groups[g] = cls(**kwargs)
    return Params(**groups, name=name, info=info)


def default_params() -> Params:
    """The shipped ``crf450-estimate`` set."""
    return load_params()
