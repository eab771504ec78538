"""MinimalPiston: the reduced piston model in minimal coordinates, one Exudyn ``ObjectGenericODE2``.

The component-based scripts (``piston_2dof.py``, ``piston_nes.py``) assemble bodies, a
joint, a prescribed axial motion and connectors; Exudyn's explicit adaptive solvers refuse
the joint and the prescribed motion, so those scripts need implicit generalized-alpha at a
fixed step. This component writes the same model without constraints: generalized
coordinates (scaled to metres so that one absolute tolerance fits all of them)::

    q = (e_p, L_s beta, L_t gamma)         (2-DOF: the first two)

and Exudyn's *time* is the crank angle ``theta`` in rad (``theta = omega t``), so that the
coordinates' rates are in m per crank radian, the scale the direct ODE's error control uses
for rates. The equations are those of the exact rigid bodies with the reduced linkage
(docs/model.md; ``G = g + x_pin''``, ``d = a - b``, ``T`` the torsion torque,
``f_i`` the signed lateral contact force at height ``h_i`` above the pin)::

    [m + m_t        m_pis d cos(beta)   -m_t L_t (cos(gamma) + tan(phi) sin(gamma))] [e_p'' ]
    [m_pis d cos(b) I_pis               0                                           ] [beta''] = b
    [-m_t L_t cos(g) 0                  m_t L_t^2                                   ] [gamma'']

    b1 = sum f_i + tan(phi) (F_G + (m + m_t) G + m_t L_t cos(gamma) gamma'^2)
         + m_pis d sin(beta) beta'^2 - m_t L_t sin(gamma) gamma'^2
    b2 = cos(beta) sum h_i f_i + m_pis d G sin(beta) + T
    b3 = -m_t L_t G sin(gamma) - T

i.e. the rod side force ``R_x tan(phi)`` with the full ``R_x = F_G + m (g + x_pin'') +
m_t (g + x_m'')``, the pendulum-swing part ``m_t L_t (sin(gamma) gamma'' + cos(gamma)
gamma'^2)`` included (its ``gamma''`` part is the ``tan(phi) sin(gamma)`` entry of the
mass matrix). With ``sin(beta) = beta``, ``cos(beta) = 1`` these are the direct ODE's
equations (docs/derivation.md); the contact points move by ``h sin(beta)``, as on the
component-based rigid body.

With a pin offset ``d_p`` the centre of gravity and the gas force sit ``-d_p`` across from
the pin (docs/model.md s.3): ``m_pis d cos(beta)`` becomes ``m_pis (d cos(beta) + d_p sin(beta))``,
``b1`` gains ``-m_pis d_p cos(beta) beta'^2`` and ``b2`` gains ``-d_p cos(beta) (F_G + m_pis G)``
(:func:`_offset_rows`); ``phi`` and ``x_pin`` are the offset slider-crank's.

Physics lives once: the contact law, the torsion law, the slider-crank kinematics and the
pressure table are the shared functions (``laws.hertz_force``, ``laws.torsion_torque``,
``engine.slider_crank``, ``gas_load.pressure_expression``), rebound to ``exudyn.symbolic``
primitives for the solver and to numpy for the read-out (:meth:`MinimalPiston.evaluate`), and
the one function :func:`reduced_equations` states the equations for both.

How the function is recorded. Exudyn's symbolic expressions have no shared temporaries: an
expression used twice is evaluated twice. So the right-hand side is a product of small
matrices with a vector of the distinct terms, ``q'' = X2 (X1 (B u))`` with
``u = (f_1, ..., f_n, F_G, T, 1)``: a matrix-vector product evaluates each operand once, so
the pressure tree, every contact law and the torsion law are evaluated once per call. The
mass matrix is the identity (the function returns accelerations), so Exudyn factorises it
once; a symbolic mass-matrix function does not exist in Exudyn.
"""
from __future__ import annotations

import types

import exudyn as exu
import exudyn.itemInterface as ii
import numpy as np

from pistones.models.kinematics import kinematic_offset, slider_crank

from .base import Component
from .gas_load import RAD2DEG, pressure_expression
from pistones.models.laws import hertz_force, rebind, torsion_torque
from pistones.models.linkage import pin_offset_moment
from pistones.models.skirt import corner_motion
from .skirt_contact import CORNERS

esym = exu.symbolic


def _esym_namespace(table):
    def matvec(rows, vec):
        v = vec if isinstance(vec, esym.Vector) else esym.Vector(list(vec))
        return esym.Matrix([list(r) for r in rows]) * v

    return types.SimpleNamespace(
        sin=esym.sin, cos=esym.cos,
        crank=rebind(slider_crank, np=types.SimpleNamespace(sin=esym.sin, cos=esym.cos, sqrt=esym.sqrt)),
        hertz=rebind(hertz_force, sqrt=esym.sqrt, fmax=esym.max),
        # the law is zero without penetration; skipping it there saves its square roots
        in_contact=lambda d, f: esym.IfThenElse(d > 0.0, f, esym.Real(0.0)),
        pressure=lambda theta_deg: pressure_expression(theta_deg, table),
        matvec=matvec)


def _numpy_namespace(table):
    def matvec(rows, vec):
        return [sum(a * b for a, b in zip(r, vec)) for r in rows]

    return types.SimpleNamespace(
        sin=np.sin, cos=np.cos, crank=slider_crank,
        hertz=rebind(hertz_force, sqrt=np.sqrt, fmax=np.maximum),
        in_contact=lambda d, f: f,
        pressure=lambda theta_deg: table.at_cycle_angle(theta_deg),
        matvec=matvec)


def reduced_equations(theta, q, q_th, c, ns, *, forces: bool = False):
    """The reduced model's accelerations ``d^2 q / d theta^2`` in minimal coordinates.

    Parameters
    ----------
    theta : float, ndarray or symbolic
        Crank angle (rad).
    q, q_th : sequence
        ``(e_p, L_s beta[, L_t gamma])`` (m) and their rates per crank radian (m/rad).
    c : SimpleNamespace
        Constants (see :meth:`MinimalPiston.constants`).
    ns : SimpleNamespace
        Primitives: ``sin``, ``cos``, ``crank`` (slider crank), ``hertz``, ``in_contact``,
        ``pressure`` (deg -> Pa), ``matvec`` (see the module docstring).
    forces : bool
        Also return the terms the read-out needs.

    Returns
    -------
    acc : vector (``ns.matvec``'s type)
        ``d^2 q / d theta^2`` (m/rad^2).
    terms : dict, only if ``forces``
        ``f`` (signed lateral contact forces, N, in ``c.contacts`` order), ``F_G``,
        ``tan_phi``, ``G`` (m/s^2), ``x_pin_dot`` (m/s).
    """
    w = c.omega
    _, x_th, x_thth, tphi = ns.crank(theta, 1.0, c.r, c.l, c.d)
    G = c.g + w * w * x_thth
    F_G = (ns.pressure(theta * RAD2DEG) - c.p_ref) * c.area
    ep, ep_t = q[0], w * q_th[0]                          # m, m/s
    beta, beta_t = q[1] / c.ls, w * q_th[1] / c.ls        # rad, rad/s
    sb, cb = ns.sin(beta), ns.cos(beta)
    f = []
    for side, h in c.contacts:
        e, e_rate, _ = corner_motion(ep, ep_t, 0.0, sb, cb, beta_t, 0.0, h)
        d = side * e - c.clearance
        rate = side * e_rate
        f.append(-side * ns.in_contact(d, ns.hertz(d, rate, c.k_h, c.c_h0)))
    mab = c.m_pis * (c.a - c.b)
    one = 1.0
    if c.nes:
        gamma, gamma_t = q[2] / c.lt, w * q_th[2] / c.lt
        sg, cg = ns.sin(gamma), ns.cos(gamma)
        T = torsion_torque(gamma - beta, gamma_t - beta_t, c.k_t, c.c_t)
        mtl = c.m_t * c.lt
        # b = B u, u = (f_1..f_n, F_G, T, 1)
        u = [*f, F_G, T, one]
        B = [[*([one] * len(f)), tphi, 0.0,
              tphi * ((c.m + c.m_t) * G + mtl * cg * gamma_t * gamma_t) + mab * sb * beta_t * beta_t
              - mtl * sg * gamma_t * gamma_t],
             [*(cb * h for _, h in c.contacts), 0.0, one, mab * G * sb],
             [*([0.0] * len(f)), 0.0, -one, -mtl * G * sg]]
        a12 = mab * cb
        if c.pin_offset != 0.0:
            a12 = _offset_rows(B, len(f), c, G, sb, cb, beta_t)
        a13 = -mtl * (cg + tphi * sg)
        a31 = -mtl * cg
        a33 = mtl * c.lt
        # eliminate beta'' and gamma'' into the first row (the two structural zeros)
        X1 = [[one, -a12 / c.i_pis, -a13 / a33], [0.0, one, 0.0], [0.0, 0.0, one]]
        den = c.m + c.m_t - a12 * a12 / c.i_pis - a13 * a31 / a33
        s = 1.0 / (w * w)                                 # real time -> crank angle
        X2 = [[s / den, 0.0, 0.0],
              [-s * c.ls * a12 / (c.i_pis * den), s * c.ls / c.i_pis, 0.0],
              [-s * c.lt * a31 / (a33 * den), 0.0, s * c.lt / a33]]
    else:
        u = [*f, F_G, one]
        B = [[*([one] * len(f)), tphi, tphi * c.m * G + mab * sb * beta_t * beta_t],
             [*(cb * h for _, h in c.contacts), 0.0, mab * G * sb]]
        a12 = mab * cb
        if c.pin_offset != 0.0:
            a12 = _offset_rows(B, len(f), c, G, sb, cb, beta_t)
        X1 = [[one, -a12 / c.i_pis], [0.0, one]]
        den = c.m - a12 * a12 / c.i_pis
        s = 1.0 / (w * w)
        X2 = [[s / den, 0.0], [-s * c.ls * a12 / (c.i_pis * den), s * c.ls / c.i_pis]]
    acc = ns.matvec(X2, ns.matvec(X1, ns.matvec(B, u)))
    if not forces:
        return acc
    return acc, {"f": f, "F_G": F_G, "tan_phi": tphi, "G": G, "x_pin_dot": w * x_th}


def _offset_rows(B, n_f, c, G, sb, cb, beta_t):
    """Add a pin offset's terms to the rows ``B`` in place; return the coupling ``a12``.

    The centre of gravity and the gas force sit ``s = -pin_offset`` across from the pin
    (docs/model.md s.3): the coupling becomes ``m_pis (d cos(beta) - s sin(beta))``, the lateral
    row gains ``m_pis s cos(beta) beta'^2`` and the moment row
    ``s cos(beta) (F_G + m_pis G)`` (:func:`pistones.models.linkage.pin_offset_moment`).
    Not called for a centred pin, so its expressions are unchanged.
    """
    dp = c.pin_offset
    B[0][-1] = B[0][-1] - c.m_pis * dp * cb * beta_t * beta_t
    B[1][n_f] = -dp * cb                                            # F_G's coefficient
    B[1][-1] = B[1][-1] + pin_offset_moment(dp, 0.0, c.m_pis, G, cb)
    return c.m_pis * (c.a - c.b) * cb + c.m_pis * dp * sb


class MinimalPiston(Component):
    """The reduced 2-DOF (``nes=False``) or 3-DOF model as one ``ObjectGenericODE2``.

    Parameters
    ----------
    mbs : exudyn.MainSystem
    params : Params
    table : PressureTable
    nes : bool
        Add the pendulum (``params.nes``, ``params.m_t``).
    contacts : dict, optional
        ``{name: (side, height)}``: side ``+1`` TS / ``-1`` ATS, contact height above the pin
        (m). Default the four skirt corners A-D (docs/model.md s.3).

    Attributes
    ----------
    node, object : NodeIndex, ObjectIndex
        The ``NodeGenericODE2`` holding ``q`` and the object.
    constants : SimpleNamespace
        Everything :func:`reduced_equations` reads.
    contact_names : list of str
    time_scale : float
        ``omega`` (rad/s): Exudyn time is ``omega t``.
    formulation : str
        ``"minimal"`` (the backend solves it with DOPRI5, :mod:`pistones.analysis.exudyn_minimal`).
    """

    formulation = "minimal"

    def __init__(self, mbs, params, table, *, nes: bool, contacts: dict | None = None):
        super().__init__()
        pis, e, nesp = params.piston, params.engine, params.nes
        if contacts is None:
            contacts = {k: (s, pis.a if end == "top" else pis.a - pis.skirt_length) for k, (s, end) in CORNERS.items()}
        self.contact_names = list(contacts)
        self.table = table
        self.nes = bool(nes)
        self.mass = pis.mass + (params.m_t if nes else 0.0)
        self.top, self.bottom = pis.a, pis.a - pis.skirt_length
        self.constants = types.SimpleNamespace(
            omega=e.omega, r=e.crank_radius, l=e.conrod, d=kinematic_offset(params),
            pin_offset=pis.pin_offset, g=e.gravity, area=e.piston_area, p_ref=params.gas.p_ref,
            m_pis=pis.m_pis, m=pis.mass, i_pis=pis.i_pis, a=pis.a, b=pis.b, ls=pis.skirt_length,
            clearance=params.contact.clearance, k_h=params.k_hertz, c_h0=params.c_hertz0,
            contacts=[(float(s), float(h)) for s, h in contacts.values()],
            nes=self.nes, m_t=params.m_t if nes else 0.0, lt=nesp.length, k_t=nesp.k_t, c_t=nesp.c_t)
        self.time_scale = e.omega
        n = 3 if nes else 2
        self.n = n
        sym_ns = _esym_namespace(table)
        const = self.constants

        def force(mbs, t, itemNumber, q, q_t):
            return reduced_equations(t, [q[i] for i in range(n)], [q_t[i] for i in range(n)], const, sym_ns)

        uf, keep = _record_generic_ode2_force(mbs, force, n)
        self.user_functions += [uf, keep]
        self.node = mbs.AddNode(ii.NodeGenericODE2(referenceCoordinates=[0.0] * n, initialCoordinates=[0.0] * n,
                                                   initialCoordinates_t=[0.0] * n, numberOfODE2Coordinates=n))
        self.object = mbs.AddObject(ii.ObjectGenericODE2(nodeNumbers=[self.node], massMatrix=np.eye(n),
                                                         forceUserFunction=uf))
        self._numpy = _numpy_namespace(table)

    def evaluate(self, theta, q, q_th):
        """Numpy read-out: ``(acc, terms)`` of :func:`reduced_equations` on arrays (see there)."""
        acc, terms = reduced_equations(theta, list(q), list(q_th), self.constants, self._numpy, forces=True)
        return np.array([np.broadcast_to(a, np.shape(theta)) for a in acc]), terms


def _record_generic_ode2_force(mbs, function, n: int):
    """Record ``function(mbs, t, itemNumber, q, q_t)`` as a symbolic ``forceUserFunction``.

    ``exudyn.advancedUtilities.CreateSymbolicUserFunction`` records vector arguments with
    length 0, so a function that indexes ``q`` cannot be recorded with it; this builds the
    same dictionary with ``q``, ``q_t`` of length ``n`` and hands it to
    ``exudyn.symbolic.UserFunction`` the same way. Returns the function and the recorded
    expressions, which must stay referenced as long as the function.
    """
    recording = esym.GetRecording()
    esym.SetRecording(True)
    try:
        args = [mbs, esym.Real("t", 0.0), esym.Real("itemNumber", 0), esym.Vector("q", [0.0] * n),
                esym.Vector("q_t", [0.0] * n)]
        value = function(*args)
    finally:
        esym.SetRecording(recording)
    if isinstance(value, list):
        value = esym.Vector(value)
    spec = {"functionName": function.__name__, "argList": args,
            "argTypeList": ["MainSystem", "Real", "Index", "StdVector", "StdVector"],
            "returnValue": value, "returnType": "StdVector"}
    uf = esym.UserFunction()
    uf.SetUserFunctionFromDict(mbs, spec, "forceUserFunction", None, "ObjectGenericODE2")
    # the argument and return expressions must live as long as the function
    return uf, (args, value)
