"""SkirtFilm: the lubricated skirt (Reynolds film + asperities) on the piston, instead of the four corners.

docs/lubrication.md s.1-s.6 (the film model and the signs) and docs/exudyn.md ("SkirtFilm").
The film loads come from the compiled kernel
:func:`pistones.models.film.skirt.skirt_film_loads` (one call per evaluation gives every
output), applied by a Python ``forceUserFunction`` of an ``ObjectGenericODE2`` on the
piston node, whose coordinates are ``q = (x_pin - x_pin0, e_p, beta)``:

    e_t = e_p + a sin(beta),   e_b = e_p - (L_s - a) sin(beta)         (exact corner positions)
    Q   = [F_fric,  F_lat - F_fric tan(phi),  M_pin cos(beta)]

``F_lat`` (+ toward TS) and ``M_pin`` (lateral and friction moment about the pin) are the
kernel's loads conjugate to ``e_t``, ``e_b`` mapped through that corner kinematics
(``d e_t / d beta = a cos(beta)``), so the film's virtual work is exact for the rigid body.
The friction force ``F_fric`` (along +x) acts on the axial coordinate; with the reduced
linkage that coordinate is prescribed, so its constraint absorbs it, and the rod's side
force ``R_x tan(phi)``, ``R_x = F_G + M (g + x_pin'') - F_fric``, gains ``-F_fric tan(phi)``
(docs/lubrication.md s.4): that term (:func:`friction_side_force`, the shared
:func:`~pistones.models.linkage.side_force`) is added here, to the lateral row, because
:class:`~pistones.models.components.crank_drive.CrankDrive`'s side load is a symbolic
function of time and cannot call the kernel. With a rod linkage (``"distance"``,
``"rigid_rod"``) the axial friction force loads the rod itself and no extra term is added.

Stiffness. The squeeze film damps the lateral motion with ``c = -dF_lat/de'`` of 1e5 to
6e8 N s/m (docs/lubrication.md s.5), so only an implicit solver with a Jacobian that sees
this damping converges at practical steps. ``jacobian="analytic"`` (default) gives Exudyn a
``jacobianUserFunction``: the velocity derivatives are the kernel's exact squeeze-damping
channels, the position derivatives forward differences of the loads in ``e_t``, ``e_b``
(two extra kernel calls per Jacobian update). ``jacobian="numerical"`` leaves it to Exudyn's
numerical differentiation of the item (six extra calls).

Mass-conserving film (``lube.cavitation = "mass-conserving"``) and liner-film supply
(``lube.supply = "liner-film"``): the kernel's fill fractions are the ODE1 coordinates of a
``NodeGenericODE1`` with an ``ObjectGenericODE1`` giving their rates, and the liner's film is
exchanged at each step's start (:class:`FillStates`; docs/exudyn.md, "Mass-conserving film and
liner-film supply"). The liner position of the skirt is the slider-crank's (exact for the
reduced linkage; the rod linkages' axial pin motion differs from it by their rod's stretch
or compliance).

Dynamic elastic skirt (``lube.skirt = "elastic"``, ``lube.elasticity = "dynamic"``): the content
film of :mod:`pistones.models.film.content_skirt` (the deflection a state, docs/lubrication.md
s.11.3.2-11.3.3): the oil contents of both sides' fine half grids are the ODE1 coordinates of a
``NodeGenericODE1`` (where the fill field lives for the mass-conserving film), with one more for
the integrated edge inflow (the oil balance); their rates, and the loads on the piston, are one
:func:`~pistones.models.film.content_skirt.content_skirt_loads` call (:class:`ContentStates`;
docs/exudyn.md, "The dynamic elastic skirt"). The stiff content block of Newton's Jacobian and its
couplings to the piston come from :meth:`ContentStates.newton_jacobian`, which the backend installs
as the solver's Newton-Jacobian function. With the liner-film supply the ends take the liner's film
and the liner is exchanged before each step (:meth:`ContentStates.exchange`, the component's
``pre_step``). The quasi-static elastic skirt is refused.

The kernel's work array (warm-start pressure, fields) lives on the component, and so do
the user functions: both must stay referenced while the system lives (the :class:`Model`
that lists the component guarantees it).
"""
from __future__ import annotations

import functools
import math

import exudyn.itemInterface as ii
import numba
import numpy as np

from pistones.models.components.base import Component
from pistones.models.film.skirt import (DAMPING_CHANNELS, FP_DERIV, FP_HALF_ARC, FP_LINER_FILM, FP_LINER_N, FP_LS,
                                        FP_KMAT, FP_NC, FP_NY,
                                        FP_R, FP_SUPPLY, N_END_FLUX, N_OUT,
                                        OUT_DFFRIC_DEB, OUT_DFFRIC_DET, OUT_DFLAT_DEB, OUT_DFLAT_DET, OUT_DMPIN_DEB,
                                        OUT_DMPIN_DET, OUT_F_FRIC, OUT_F_LAT, OUT_M_PIN, OUT_NAMES, film_work,
                                        inflow_slot, n_theta, pack_film_params, skirt_film_loads, theta_offset)
from pistones.models.film import content_skirt as cs
from pistones.models.film.supply import ends_film, liner_exchange, liner_oil_volume, liner_slot, set_edge_fill
from pistones.models.kinematics import slider_crank
from pistones.models.linkage import side_force

JACOBIANS = ("analytic", "numerical")
#: the columns of :attr:`ContentStates.steps` (liner-film supply): the step's start and end (s), the ends' film it
#: used (m; TS top, TS bottom, ATS top, ATS bottom), and at its start the liner's oil, the deficit so far, the film's
#: oil, the integrated inflow and the end integrals' sum (m^3)
STEP_COLUMNS = ("t_start", "t_end", "g_ts_top", "g_ts_bottom", "g_ats_top", "g_ats_bottom", "liner_oil", "deficit",
                "film_oil", "inflow", "ends")
#: linkages whose axial pin motion is prescribed (the side force then carries -F_fric tan(phi))
PRESCRIBED_LINKAGES = ("reduced",)
#: forward-difference step of the position derivatives (m): ~1e-3 of the film floor, far
#: below any film thickness the dynamics reach, far above round-off of e ~ 1e-5 m
FD_STEP = 1e-10
#: relative step of the content film's difference in the axial speed u (rod linkages)
U_STEP = 1e-7


def friction_side_force(f_fric, tan_phi):
    """The film friction's part ``-F_fric tan(phi)`` (N) of the rod's side force (floats or arrays).

    :func:`~pistones.models.linkage.side_force` with only the axial friction ``f_fric`` (N,
    along +x) loading the rod, ``tan_phi`` the rod angle's tangent.

    The other terms of ``R_x`` (gas force, inertia, swing) are the crank's side load
    (:class:`~pistones.models.components.crank_drive.CrankDrive`); linear in ``f_fric``, so the
    Jacobian's coefficient is ``friction_side_force(1.0, tan_phi) = -tan(phi)``.
    """
    return side_force(0.0, f_fric, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, tan_phi)


class _ODE1States:
    """What :class:`FillStates` and :class:`ContentStates` share: the indices of their ODE1 node's and the
    piston node's coordinates in the system (looked up once, after the system is assembled; ``node`` and
    ``_piston`` set by ``build``) and the piston's state read through them."""

    _i1 = _i2 = None

    def _indices(self, mbs):
        if self._i1 is None:
            self._i1 = mbs.GetNodeODE1Index(self.node)
            self._i2 = mbs.GetNodeODE2Index(self._piston)
        return self._i1, self._i2

    def piston_state(self, mbs):
        """The piston node's coordinates and rates ``(x, e_p, beta)`` of the current configuration."""
        import exudyn as exu

        _, i2 = self._indices(mbs)
        cur = exu.ConfigurationType.Current
        return (mbs.systemData.GetODE2Coordinates(configuration=cur)[i2:i2 + 3],
                mbs.systemData.GetODE2Coordinates_t(configuration=cur)[i2:i2 + 3])


class FillStates(_ODE1States):
    """The mass-conserving film's fill fractions as Exudyn ODE1 coordinates (docs/exudyn.md,
    "Mass-conserving film and liner-film supply").

    A ``NodeGenericODE1`` holds the kernel's ``n`` fill states (:func:`~pistones.models.film.skirt.n_theta`,
    both sides' half grids, fine then coarse; they start full, ``theta = 1``), an
    ``ObjectGenericODE1`` gives their rates ``d theta/dt``, which the same kernel call as the
    film loads returns (the direct ODE's states, docs/lubrication.md s.11.2.1; the physics once,
    in :func:`~pistones.models.film.skirt.skirt_film_loads`).

    Time discretisation: explicit in the fill, implicit in the motion, as the direct ODE's
    Rosenbrock-W stages carry the fill explicitly. The loads jump where a node switches between
    full and partly filled, so an implicit update of the fill has no Newton solution across a
    switch (tried: the first such step fails). Exudyn's implicit solver integrates ODE1
    coordinates by the trapezoidal rule ``theta_{n+1} = theta_n + h (v_n + r_{n+1}) / 2``, ``v_n``
    the rate it returned at the previous step's end (measured: second order on a smooth
    test equation; ``v_0 = 0``). Per step from ``t_n`` (fill ``theta_n``, the kernel's rate
    ``f_n`` at the previous step's end), :meth:`pre_step`:

        theta* = theta_n + (t - t_n) f_n                      (predictor, fixed in the step)
        loads and f* = kernel(motion iterate at t, theta*)
        rate handed to Exudyn r = f* + (f_n - v_n)

    so Exudyn's update is ``theta_{n+1} = theta_n + h (f_n + f*) / 2``, Heun's second-order rule in
    the fill (the correction ``f_n - v_n`` is zero from a start at rest, where every rate is 0).
    Within a step the loads depend smoothly on the motion (the cavitated set of ``theta*`` is
    fixed), and the rate does not depend on the ODE1 coordinates, so Newton's fill rows are
    linear (Exudyn's numerical differentiation of them reuses the one kernel call). The two
    user functions of a residual (the piston's film loads and the fill rates) see the same
    state, so one kernel call serves both: the last call's inputs are kept and reused when they
    match exactly.

    Liner-film supply (``lube.supply = "liner-film"``, docs/lubrication.md s.11.2.2): the liner's
    film lives here (``liner``, the kernel's layout). At each step's start the oil that flowed
    through the ends in the last step (the same trapezoid of the kernel's end fluxes) is
    exchanged with the liner (:func:`~pistones.models.film.supply.liner_exchange`), then the ends'
    fill is set from the new liner (:func:`~pistones.models.film.supply.set_edge_fill`) in the
    ODE1 coordinates and, if that changed them, the rate ``f_n`` re-evaluated there, as the
    direct ODE does after each accepted step (with the ends full, 2 g above every gap, the run
    is the flooded one bit for bit, tested).
    """

    def __init__(self, n: int, n_out: int, P=None, liner=None, x_top=None):
        self.n = n
        self.out = np.zeros(n_out)
        self.rate = np.zeros(n)
        self.ends = np.zeros(N_END_FLUX)
        self.tphi_cb = (0.0, 1.0)
        self.P, self.liner, self._x_top = P, liner, x_top
        self.deficit = 0.0
        #: the oil's bookkeeping (no Exudyn coordinates: the same trapezoids of the kernel's fluxes as the liner's):
        #: the integrated edge inflow and end fluxes (m^3), and the record at the engine cycles' boundaries t = k T
        #: (``cycle_time`` set by SkirtFilm): k -> (e_t, e_b, theta, Q, E, liner oil, liner copy), the fill after the
        #: ends' update there
        self.inflow = self.inflow_start = 0.0
        self.q_int = self.e_int = 0.0
        self.boundaries: dict = {}
        self.cycle_time = None
        self._t_next = 0.0             # pistones runs start at t = 0
        self.t_start = None            # the step's start (None before the first step)
        self.theta_start = self.rate_start = self.ends_start = self.correction = None
        self._pred = (None, None)
        self._last = None              # (t, q, q_t, theta*) of the last step's residuals
        self._key = None
        self._evaluate = None
        self._i1 = self._i2 = None
        self.node = self.object = None
        self.user_functions: list = []
        self.kernel_calls = 0

    def build(self, mbs, piston_node, evaluate):
        """Add the node and object; ``evaluate(t, q, q_t, theta, out) -> (rates, ends, (tan phi, cos beta), inflow)``."""
        n = self.n
        self._piston, self._evaluate = piston_node, evaluate
        self.node = mbs.AddNode(ii.NodeGenericODE1(referenceCoordinates=[0.0] * n, initialCoordinates=[1.0] * n,
                                                   numberOfODE1Coordinates=n))

        def rhs(mbs_, t, itemNumber, theta):
            q, q_t = self.piston_state(mbs_)
            self.evaluate(t, q, q_t, self.theta_at(mbs_, t))
            if self.correction is None:
                return self.rate.copy()
            return self.rate + self.correction

        self.user_functions = [rhs]
        self.object = mbs.AddObject(ii.ObjectGenericODE1(nodeNumbers=[self.node], rhsUserFunction=rhs))

    def current(self, mbs, rates: bool = False) -> np.ndarray:
        """The fill fractions (or Exudyn's rates of them) of the current configuration."""
        import exudyn as exu

        i1, _ = self._indices(mbs)
        get = mbs.systemData.GetODE1Coordinates_t if rates else mbs.systemData.GetODE1Coordinates
        return get(configuration=exu.ConfigurationType.Current)[i1:i1 + self.n]

    def theta_at(self, mbs, t) -> np.ndarray:
        """The fill the loads and rates of a step's residual at ``t`` use: the predictor ``theta*``
        (the current fill before the first step)."""
        if self.rate_start is None:
            return self.current(mbs)
        if self._pred[0] != t:
            self._pred = (t, self.theta_start + (t - self.t_start) * self.rate_start)
        return self._pred[1]

    def evaluate(self, t, q, q_t, theta):
        """The kernel at ``(t, q, q_t, theta)`` into ``out``, ``rate``, ``ends``, ``tphi_cb`` (reused if the
        inputs match)."""
        key = self._key
        if (key is not None and key[0] == t and key[1] == tuple(q) and key[2] == tuple(q_t)
                and np.array_equal(key[3], theta)):
            return
        rates, ends, self.tphi_cb, self.inflow = self._evaluate(t, q, q_t, theta, self.out)
        self.rate = rates.copy()
        self.ends = ends.copy()
        self.kernel_calls += 1
        self._key = (t, tuple(q), tuple(q_t), np.array(theta, copy=True))

    def pre_step(self, mbs, t):
        """Before each step (Exudyn passes the step's end time ``t``): the fill ``theta_n`` and the
        rate ``f_n`` at the step's start, the liner's exchange of the last step (liner-film supply)."""
        import exudyn as exu

        # the step's start: the last call's end; a retried step (Exudyn calls this again, the state reset to the
        # step's start, with an end not beyond the last one) starts where the last did, and adds no oil twice
        t_n = self.t_start if (self.t_start is not None and t <= self._t_next) else self._t_next
        q, q_t = self.piston_state(mbs)
        theta = self._account(mbs, t_n, q, q_t)
        if self.liner is not None:
            et, eb = self._x_top(t_n, q)[1:]
            before = theta.copy()
            set_edge_fill(self.P, theta, et, eb, self._x_top(t_n, None)[0], self.liner)
            if not np.array_equal(theta, before):
                i1, _ = self._indices(mbs)
                full = np.array(mbs.systemData.GetODE1Coordinates(configuration=exu.ConfigurationType.Current))
                full[i1:i1 + self.n] = theta
                mbs.systemData.SetODE1Coordinates(full, configuration=exu.ConfigurationType.Current)
                # the ends' new fill changes the film: the step starts from its re-solved rate
                self.evaluate(t_n, q, q_t, theta)
        self.correction = self.rate - self.current(mbs, rates=True)
        self.t_start, self.theta_start, self.rate_start = t_n, theta, self.rate.copy()
        self.ends_start = self.ends.copy()
        self.inflow_start = self.inflow
        self._pred = (None, None)
        self._t_next = t
        self._boundary(t_n, q, theta)

    def _account(self, mbs, t_n, q, q_t):
        """At the last step's end ``t_n``: the kernel as the step's residuals saw it (a reuse, normally), the step's
        inflow and end oil (trapezoids of the kernel's fluxes) added up and, with the liner, exchanged. Returns the
        fill there."""
        theta = np.array(self.current(mbs), copy=True)
        self.evaluate(t_n, q, q_t, theta if self.rate_start is None else self.theta_at(mbs, t_n))
        if self.rate_start is not None:
            h = t_n - self.t_start
            self.q_int += 0.5 * h * (self.inflow_start + self.inflow)
            if self.liner is not None:
                # the oil through the four ends over the last step (trapezoid of the kernel's end fluxes)
                dq = 0.5 * h * (self.ends_start + self.ends)
                self.e_int += float(np.sum(dq))
                self.deficit += liner_exchange(self.P, self.liner, dq, self._x_top(self.t_start, None)[0],
                                               self._x_top(t_n, None)[0])
        return theta

    def _boundary(self, t_n, q, theta):
        """The oil's record at a cycle boundary (``t_n = k T``)."""
        k = _cycle_boundary(t_n, self.cycle_time)
        if k is None:
            return
        et, eb = self._x_top(t_n, q)[1:]
        liner = self.liner
        self.boundaries[k] = (et, eb, np.array(theta, copy=True), self.q_int, self.e_int,
                              0.0 if liner is None else liner_oil_volume(self.P, liner),
                              None if liner is None else liner.copy())

    def close(self, mbs):
        """After the solve: the last step's inflow and end oil added up (and exchanged with the liner), its end
        recorded if it is a cycle boundary; nothing of Exudyn's state is changed."""
        if self.rate_start is None:
            return
        t_n = self._t_next                  # the last step's end
        q, q_t = self.piston_state(mbs)
        theta = self._account(mbs, t_n, q, q_t)
        self._boundary(t_n, q, theta)


def _quiet(f):
    """``f`` under ``np.errstate(all="ignore")``: a diverging Newton's inf/NaN state must not print numpy's
    RuntimeWarnings (the solver fails and the run is reported failed, in one line)."""
    @functools.wraps(f)
    def quiet(*args, **kwargs):
        with np.errstate(all="ignore"):
            return f(*args, **kwargs)

    return quiet


@numba.njit(cache=True)
def _content_kernel(et, eb, u, P, comp, c, dc, work, out, extra, g_ends, supply):
    """One content-kernel call: flooded edges, or with ``supply`` the liner-film edges from ``g_ends``."""
    if supply:
        cs.content_skirt_loads_supply(et, eb, u, P, comp, c, dc, work, out, extra, g_ends)
    else:
        cs.content_skirt_loads(et, eb, u, P, comp, c, dc, work, out, extra)


@numba.njit(cache=True)
def _load_columns(et, eb, u, P, comp, c, work, dl, g_ends, de, dcols):
    """``dl[:, k]`` = forward differences of ``(F_fric, F_lat, M_pin)`` in content ``k`` (one kernel call each);
    with the liner-film supply (``de`` of :data:`~pistones.models.film.skirt.N_END_FLUX` rows, the ends' film
    ``g_ends``) ``de[:, k]`` those of the four end fluxes (an empty ``de``: flooded edges); ``dcols[:, k]`` (an
    ``(n, n)`` array; an empty one: not wanted) those of the content rates, the content block with a compliance
    matrix (docs/lubrication.md s.11.3.6)."""
    n = c.shape[0]
    supply = de.shape[0] > 0
    rates = dcols.shape[0] > 0
    out = np.zeros(N_OUT)
    dc = np.zeros(n)
    extra = np.zeros(cs.N_EXTRA)
    _content_kernel(et, eb, u, P, comp, c, dc, work, out, extra, g_ends, supply)
    b0, b1, b2 = out[OUT_F_FRIC], out[OUT_F_LAT], out[OUT_M_PIN]
    e0 = extra[cs.CW_END:cs.CW_END + de.shape[0]].copy()
    dc0 = dc.copy()
    step = 1e-14 if 1.0 / comp > 5e12 else 1e-13
    cc = c.copy()
    for k in range(n):
        cc[k] = c[k] + step
        _content_kernel(et, eb, u, P, comp, cc, dc, work, out, extra, g_ends, supply)
        dl[0, k] = (out[OUT_F_FRIC] - b0) / step
        dl[1, k] = (out[OUT_F_LAT] - b1) / step
        dl[2, k] = (out[OUT_M_PIN] - b2) / step
        for r in range(de.shape[0]):
            de[r, k] = (extra[cs.CW_END + r] - e0[r]) / step
        if rates:
            for r in range(n):
                dcols[r, k] = (dc[r] - dc0[r]) / step
        cc[k] = c[k]


class ContentStates(_ODE1States):
    """The dynamic elastic skirt's oil contents as Exudyn ODE1 coordinates (docs/exudyn.md, "The dynamic
    elastic skirt in SkirtFilm").

    A ``NodeGenericODE1`` holds ``n + 1`` coordinates: the contents ``c = theta h_eff`` (m) of both sides'
    fine half grids in :func:`~pistones.models.film.content_skirt.n_content`'s layout (start:
    :func:`~pistones.models.film.content_skirt.initial_content`, a just-full film at zero pressure), then
    the integrated edge inflow of both whole sides (m^3, start 0), so that the oil in the film minus the
    inflow, a linear invariant of the trapezoidal rule, checks the run. An ``ObjectGenericODE1`` returns
    their rates (``dc/dt`` and the inflow ``Q_in``) from the same
    :func:`~pistones.models.film.content_skirt.content_skirt_loads` call whose loads the piston's
    ``ObjectGenericODE2`` applies; the call is cached on ``(t, e_t, e_b, u, c)``, so the two user functions
    of a residual cost one kernel call.

    Implicit in the contents (their modes reach 4e5 1/s at the estimated stiffness and ~5e7 1/s at
    1e13 Pa/m, docs/lubrication.md s.11.3.2): Exudyn integrates ODE1 coordinates by the trapezoidal rule,
    the rates at Newton's iterate. Its own Jacobian of a Python ``rhsUserFunction`` is numerical in the
    object's coordinates only (one call per coordinate) and misses every coupling through
    ``mbs.systemData``. :meth:`newton_jacobian` (the solver's ``SetUserFunctionComputeNewtonJacobian``)
    therefore lets Exudyn compute its Jacobian with the rate function frozen (its numerical content
    block then zero, no kernel calls), and adds the analytic content block
    (:func:`~pistones.models.film.content_skirt.content_block_jacobian`), the rates' derivatives by the
    piston's coordinates (forward differences in ``e_t``, ``e_b``: two kernel calls, shared with the
    piston's ``jacobianUserFunction``; with a rod linkage also in the axial speed ``u = x'``, a third call,
    entering Newton's displacement unknowns as ``d/du`` times ``gamma / (beta h)``) and the loads'
    derivatives by the contents (one kernel call per content, compiled loop).

    Liner-film supply (``liner`` given: both sides' liner film in the kernel's layout, and ``x_top(t)``, the
    skirt top's liner position; docs/exudyn.md, "Liner-film supply on the content film"): four more
    coordinates integrate the net oil through each end of each whole side (m^3; TS top, TS bottom, ATS top,
    ATS bottom), and the kernel is :func:`~pistones.models.film.content_skirt.content_skirt_loads_supply`
    with the liner film just outside the ends, ``g`` (:func:`~pistones.models.film.supply.ends_film`), held
    over a step. At each step's start, :meth:`exchange` exchanges the last step's end oil with the liner
    (:func:`~pistones.models.film.supply.liner_exchange`) and sets ``g`` from the new liner. Like the direct ODE's
    exchange after each accepted step, this is first order in the step (the ends' film is held over it), so the
    two backends are compared at the same step (docs/exudyn.md). Exudyn's trapezoidal update keeps its stored start
    rate, evaluated with the last step's ``g``; re-evaluating it with the new one (the correction
    :class:`FillStates` applies) would not raise the order (the exchange is first order) and would make a thick
    liner film differ from the flooded run by the latter's own first step (Exudyn starts ODE1 rates at zero), so
    it is not applied: with ``2 g`` above every gap the run is the flooded one. ``steps`` records each step (its times, the ``g`` it used, the oil figures at its start) for the
    read-out and the oil balance.
    """

    def __init__(self, P, comp, n_out: int, areas, liner=None, x_top=None, stiffness=None):
        self.P, self.comp = P, comp
        self.n = cs.n_content(P)
        self.areas = areas
        # with a compliance matrix (P[FP_KMAT]) the half grid's stiffness rides in the work arrays
        self.matrix = P[FP_KMAT] > 0.0
        self.work = cs.content_work(P, stiffness)
        self.jwork = cs.content_work(P, stiffness)
        self.out = np.zeros(n_out)
        #: the liner-film supply: the liner (both sides, m), the ends' film g (m) and the end-flux coordinates
        self.supply = liner is not None
        self.ne = N_END_FLUX if self.supply else 0
        self.liner, self._x_top = liner, x_top
        self.g = np.zeros(N_END_FLUX)
        self.g_version = 0
        self.deficit = 0.0
        #: per step (supply), a row of :data:`STEP_COLUMNS`: its start and end time (s), the ends' film g it used (m),
        #: and at its start the liner's oil, the deficit so far, the film's oil V, the integrated inflow Q and the end
        #: integrals' sum E (m^3); 88 bytes a step (38 MB for 60 cycles at 0.1 deg). :attr:`steps` is the filled part
        self._steps = np.empty((1024, len(STEP_COLUMNS)))
        self._n_steps = 0
        #: the oil at the engine cycles' boundaries t = k T (supply; ``cycle_time`` set by SkirtFilm): k -> (V, Q, E,
        #: liner oil, liner copy) after the exchange there, for the cycle's oil balance and liner figures
        self.boundaries: dict = {}
        self.cycle_time = None
        self._t_prev = None             # the last step's end time (s)
        self._start = None              # (end integrals, x_top) at the last step's start
        if self.supply:
            ends_film(P, self.liner, x_top(0.0), self.g)
            self.g0 = self.g.copy()
            self.liner_oil0 = liner_oil_volume(P, self.liner)
        self.rate = np.zeros(self.n + 1 + self.ne)
        self.extra = np.zeros(cs.N_EXTRA)
        self._dc = np.zeros(self.n)
        self._key = None
        self.frozen = False
        self.node = self.object = None
        self.user_functions: list = []
        self.kernel_calls = 0
        self.jacobian_calls = 0
        self._i1 = self._i2 = None
        self.de = None                 # (t, e_t, e_b, u, dloads (3 x 2: F_fric, F_lat, M_pin), drates (n+1 x 2))

    def initial(self, e_t=0.0, e_b=0.0):
        """The node's start: the just-full film's contents at ``(e_t, e_b)`` (m), then a zero inflow integral (and,
        with the supply, zero end integrals)."""
        return np.concatenate([cs.initial_content(self.P, self.comp, e_t, e_b, work=self.work),
                               np.zeros(1 + self.ne)])

    def build(self, mbs, piston_node, state):
        """Add the node and object; ``state(t, q, q_t) -> (e_t, e_b, u, tan phi, cos beta)``."""
        n, nn = self.n, self.n + 1 + self.ne
        self._piston, self._state = piston_node, state
        self.node = mbs.AddNode(ii.NodeGenericODE1(referenceCoordinates=[0.0] * nn,
                                                   initialCoordinates=list(self.initial()),
                                                   numberOfODE1Coordinates=nn))

        def rhs(mbs_, t, itemNumber, y):
            if self.frozen:
                return self.rate.copy()
            q, q_t = self.piston_state(mbs_)
            et, eb, u = state(t, q, q_t)[:3]
            self.evaluate(t, et, eb, u, np.asarray(y)[:n])
            return self.rate.copy()

        self.user_functions = [rhs]
        self.object = mbs.AddObject(ii.ObjectGenericODE1(nodeNumbers=[self.node], rhsUserFunction=rhs))

    def contents(self, mbs) -> np.ndarray:
        """The contents of the current configuration (m)."""
        import exudyn as exu

        i1, _ = self._indices(mbs)
        y = mbs.systemData.GetODE1Coordinates(configuration=exu.ConfigurationType.Current)
        return np.asarray(y)[i1:i1 + self.n]

    def evaluate(self, t, et, eb, u, c):
        """The kernel at ``(e_t, e_b, u, c)`` into ``out``, ``rate`` (reused if the inputs match exactly)."""
        key = self._key
        if key is not None and key[0] == t and key[1] == et and key[2] == eb and key[3] == u \
                and key[5] == self.g_version and np.array_equal(key[4], c):
            return
        _content_kernel(et, eb, u, self.P, self.comp, np.ascontiguousarray(c, dtype=float), self._dc, self.work,
                        self.out, self.extra, self.g, self.supply)
        self.rate[:self.n] = self._dc
        self.rate[self.n] = self.extra[cs.CW_QIN]
        self.rate[self.n + 1:] = self.extra[cs.CW_END:cs.CW_END + self.ne]
        self.kernel_calls += 1
        self._key = (t, et, eb, u, np.array(c, copy=True), self.g_version)

    @_quiet
    def derivatives(self, t, et, eb, u, c):
        """Forward differences of the loads ``(F_fric, F_lat, M_pin)`` and of the rates (with ``Q_in``) in
        ``(e_t, e_b)`` and, with a rod linkage (``u = x'`` a state), in ``u`` at fixed contents (two or three
        kernel calls on a work array of their own; cached). Columns ``(e_t, e_b, u)``; ``u``'s is zero with
        the prescribed slider-crank speed."""
        d = self.de
        if d is not None and d[0] == t and d[1] == et and d[2] == eb and d[3] == u and d[7] == self.g_version \
                and np.array_equal(d[4], c):
            return d[5], d[6]
        self.evaluate(t, et, eb, u, c)
        base_l = np.array([self.out[OUT_F_FRIC], self.out[OUT_F_LAT], self.out[OUT_M_PIN]])
        base_r = self.rate.copy()
        out, dc, extra = np.zeros(N_OUT), np.zeros(self.n), np.zeros(cs.N_EXTRA)
        n, ne = self.n, self.ne
        cc = np.ascontiguousarray(c, dtype=float)
        # the rod linkages: u is the piston's axial speed, a state: its column too
        steps = ((FD_STEP, 0.0, 0.0), (0.0, FD_STEP, 0.0)) + (() if self.prescribed else
                                                              ((0.0, 0.0, U_STEP * max(1.0, abs(u))),))
        dl, dr = np.zeros((3, 3)), np.zeros((n + 1 + ne, 3))
        for k, (a_, b_, u_) in enumerate(steps):
            s_ = u_ if k == 2 else FD_STEP
            _content_kernel(et + a_, eb + b_, u + u_, self.P, self.comp, cc, dc, self.jwork, out, extra, self.g,
                            self.supply)
            dl[:, k] = (np.array([out[OUT_F_FRIC], out[OUT_F_LAT], out[OUT_M_PIN]]) - base_l) / s_
            dr[:n, k] = (dc - base_r[:n]) / s_
            dr[n, k] = (extra[cs.CW_QIN] - base_r[n]) / s_
            dr[n + 1:, k] = (extra[cs.CW_END:cs.CW_END + ne] - base_r[n + 1:]) / s_
        self.kernel_calls += len(steps)
        self.de = (t, et, eb, u, cc.copy(), dl, dr, self.g_version)
        return dl, dr

    @_quiet
    def newton_jacobian(self, solver, mbs, ss):
        """The solver's Newton Jacobian (``SetUserFunctionComputeNewtonJacobian``; docs/exudyn.md).

        Exudyn's own (Arnold-Bruls, displacement unknowns, ODE2 rows scaled by ``beta h^2``; the ODE1 rows
        ``d(rate)/dy - (2/h) I``, the rate function frozen so its content block is zero), plus
        ``d(dc/dt)/dc`` (analytic), ``d(rate)/dq`` (ODE1 rows, piston columns; with a rod linkage its
        ``x`` column through ``u = x'``) and ``-beta h^2 dQ/dc`` (piston rows, content columns).
        """
        self.jacobian_calls += 1
        self.frozen = True
        try:
            solver.SetUserFunctionComputeNewtonJacobian(mbs, None)
            solver.ComputeNewtonJacobian(mbs, ss)
        finally:
            solver.SetUserFunctionComputeNewtonJacobian(mbs, self._hook)
            self.frozen = False
        J = np.array(solver.GetSystemJacobian())
        i1, i2 = self._indices(mbs)
        n2 = mbs.systemData.ODE2Size()
        r0 = n2 + i1
        n = self.n
        t = mbs.systemData.GetTime()
        q, q_t = self.piston_state(mbs)
        c = self.contents(mbs)
        et, eb, u, tphi, cb = self._state(t, q, q_t)
        ne, nn = self.ne, self.n + 1 + self.ne
        dl, de = np.empty((3, n)), np.empty((ne, n))
        dcols = np.empty((n, n)) if self.matrix else np.empty((0, 0))
        _load_columns(et, eb, u, self.P, self.comp, np.ascontiguousarray(c, dtype=float), self.jwork, dl, self.g, de,
                      dcols)
        self.kernel_calls += n
        if self.matrix:
            # a compliance matrix couples every content of a side: the block by the same differences as the loads'
            Jcc = dcols
        else:
            Jcc = cs.content_block_jacobian(self.P, self.comp, et, eb, u, c, self.jwork,
                                            self.g if self.supply else None).toarray()
        J[r0:r0 + n, r0:r0 + n] += Jcc
        # Q_in = sum of whole-side area times dc/dt: its row the areas times the content rows, also with the supply
        # (where the content block holds the edge fill fixed, ~2 % off the inflow's own derivative), so that Newton's
        # updates keep the linear invariant V - Q, which the oil bookkeeping checks
        J[r0 + n, r0:r0 + n] += Jcc.T @ self.areas
        _, dr = self.derivatives(t, et, eb, u, c)
        T = np.array([[1.0, self.a * cb], [1.0, self.bot * cb]])       # d(e_t, e_b)/d(e_p, beta)
        J[r0:r0 + nn, i2 + 1:i2 + 3] += dr[:, :2] @ T
        if not self.prescribed:
            # d(rate)/dx through u = x': dv/dq = gamma / (beta h) for the displacement unknowns
            J[r0:r0 + nn, i2] += dr[:, 2] * (solver.newmarkGamma / (solver.newmarkBeta * solver.it.currentStepSize))
        J[r0 + n + 1:r0 + nn, r0:r0 + n] += de              # the end fluxes' rows (supply): d(end flux)/dc
        R = np.array([[1.0, 0.0, 0.0], [friction_side_force(1.0, tphi) if self.prescribed else 0.0, 1.0, 0.0],
                      [0.0, 0.0, cb]])
        J[i2:i2 + 3, r0:r0 + n] += -(solver.newmarkBeta * solver.it.currentStepSize ** 2) * (R @ dl)
        solver.SetSystemJacobian(J)
        return True

    def exchange(self, mbs, t):
        """Before each step (Exudyn passes the step's end time ``t``; liner-film supply only, the component's
        ``pre_step``): the last step's end oil exchanged with the liner, the ends' film ``g`` from the new liner
        (class docstring)."""
        # the step's start: the last call's end; a retried step (an end not beyond it) starts where the last did.
        # (Exudyn's own time is already the step's end here.)
        k = self._n_steps
        if self._t_prev is None:
            t_n = 0.0                       # pistones runs start at t = 0
        elif t > self._t_prev:
            t_n = self._t_prev
        else:
            t_n = self._steps[k - 1, 0]
        self._t_prev = t
        y, ends = self._settle(mbs, t_n)
        if k and self._steps[k - 1, 0] == t_n:
            k -= 1                           # a retried step: its record is replaced
        if k == self._steps.shape[0]:
            self._steps = np.concatenate([self._steps, np.empty_like(self._steps)])
        # the film's oil of both whole sides, sum A c (the kernel's V; the inflow Q is the same areas times dc/dt)
        self._steps[k] = (t_n, t, *self.g, liner_oil_volume(self.P, self.liner), self.deficit,
                          float(self.areas @ y[:self.n]), y[self.n], float(np.sum(ends)))
        self._n_steps = k + 1

    @property
    def steps(self) -> np.ndarray:
        """The steps' records so far, shape (steps, len(STEP_COLUMNS)) (a view)."""
        return self._steps[:self._n_steps]

    def close(self, mbs):
        """After the solve: the last step's end oil exchanged with the liner (no step follows to do it), so that the
        liner and the last cycle's boundary are the run's end."""
        if self._t_prev is not None:
            self._settle(mbs, self._t_prev)

    def _settle(self, mbs, t_n):
        """The exchange at ``t_n`` (a step's start or the run's end) of the oil through the ends since the last one,
        ``g`` from the new liner, and the cycle boundary's record if ``t_n`` is one. Returns the coordinates and
        the end integrals there."""
        import exudyn as exu

        n = self.n
        i1, _ = self._indices(mbs)
        y = np.array(mbs.systemData.GetODE1Coordinates(configuration=exu.ConfigurationType.Current)
                     [i1:i1 + n + 1 + self.ne])
        x_n = self._x_top(t_n)
        ends = y[n + 1:]
        if self._start is not None and self._start[2] != t_n:
            self.deficit += liner_exchange(self.P, self.liner, ends - self._start[0], self._start[1], x_n)
            ends_film(self.P, self.liner, x_n, self.g)
            self.g_version += 1
        self._start = (ends.copy(), x_n, t_n)
        k = _cycle_boundary(t_n, self.cycle_time)
        if k is not None:
            self.boundaries[k] = (float(self.areas @ y[:n]), float(y[n]), float(np.sum(ends)),
                                  liner_oil_volume(self.P, self.liner), self.liner.copy())
        return y, ends


class SkirtFilm(Component):
    """The oil film of both skirt sides (TS, ATS) acting on the piston.

    Parameters
    ----------
    mbs : exudyn.MainSystem
    piston : Piston
        Its node carries ``(x, e_p, beta)``; ``a`` and ``skirt_length`` place the skirt.
    params : Params
        ``lube.*``, ``friction.*``, ``contact.clearance``, ``contact.e_mod``, ``engine.*``
        (:func:`~pistones.models.film.skirt.pack_film_params`).
    linkage : str, default "reduced"
        The :class:`CrankDrive` kind the model uses: ``"reduced"`` adds ``-F_fric tan(phi)``
        to the lateral row (see module docstring); any other kind leaves it to the rod.
    jacobian : {"analytic", "numerical"}
        Who differentiates the loads for Newton (module docstring).

    Attributes
    ----------
    object : ObjectIndex
        The ``ObjectGenericODE2`` on the piston node.
    P : ndarray
        The kernel's packed parameters.
    calls : list of int
        ``[force evaluations, Jacobian evaluations]`` (counters for the cost per step).
    n_fill : int
        Fill-fraction states of the mass-conserving film (0 for Swift-Stieber).
    fill : FillStates or ContentStates or None
        Their Exudyn node and object, the liner film (liner-film supply), the step's predictor; for the
        dynamic elastic skirt the content node (the read-out records it).
    content : ContentStates or None
        The dynamic elastic skirt (``lube.skirt = "elastic"``, ``lube.elasticity = "dynamic"``): the content
        film's ODE1 coordinates; then ``newton_jacobian`` is the solver's Newton-Jacobian function
        (``SetUserFunctionComputeNewtonJacobian``, installed by ``run_exudyn``), and after the read-out
        ``oil = (V, Q)`` holds the film's oil and the integrated edge inflow (m^3) on the output grid.
    """

    def __init__(self, mbs, piston, params, *, linkage: str = "reduced", jacobian: str = "analytic"):
        super().__init__()
        if jacobian not in JACOBIANS:
            raise ValueError(f"SkirtFilm jacobian={jacobian!r}: use one of {JACOBIANS}")
        e = params.engine
        self.omega, self.crank_radius, self.conrod = e.omega, e.crank_radius, e.conrod
        self.offset = e.crank_offset - params.piston.pin_offset      # docs/model.md s.2
        self.a, self.skirt_length = piston.a, piston.skirt_length
        self.prescribed = linkage in PRESCRIBED_LINKAGES
        self.jacobian = jacobian
        lube = params.lube
        #: the dynamic elastic skirt (the content film, ContentStates) or None
        self.content = None
        if lube.skirt != "rigid":
            from pistones.models.params import ParameterError

            elasticity = getattr(lube, "elasticity", "quasi-static")
            if elasticity != "dynamic":
                raise ParameterError(f"lube.elasticity = {elasticity!r} with lube.skirt = "
                                     f"'elastic': the Exudyn film has the dynamic elastic skirt only (--set "
                                     f"lube.elasticity=dynamic), or run the quasi-static one with --backend ode")
            if jacobian != "analytic":
                raise ParameterError(f"SkirtFilm jacobian={jacobian!r}: the dynamic elastic skirt needs its "
                                     f"analytic Newton Jacobian (docs/exudyn.md)")
            self._init_content(mbs, piston, params, linkage)
            return
        self.P = pack_film_params(params)
        self.work = film_work(self.P)
        self._out = np.zeros(N_OUT)
        self._pert = np.zeros(N_OUT)
        self.calls = [0, 0]
        om, r, l, d = self.omega, self.crank_radius, self.conrod, self.offset
        a, bot = self.a, self.a - self.skirt_length
        P, work, out, pert, calls = self.P, self.work, self._out, self._pert, self.calls
        prescribed = self.prescribed
        P[FP_DERIV] = 0.0               # damping channels only when a Jacobian asks for them
        #: the mass-conserving film's fill fractions (FillStates): Exudyn ODE1
        #: coordinates of a NodeGenericODE1, as many as the kernel's fill states (0: Swift-Stieber)
        self.n_fill = nt = n_theta(P)
        t0 = theta_offset(P)
        q_slot = inflow_slot(P) if nt else 0
        n_ends = N_END_FLUX if P[FP_SUPPLY] > 0.0 else 0
        liner = None
        if nt and P[FP_SUPPLY] > 0.0:
            lo = liner_slot(P)
            liner = self.work[lo:lo + 2 * int(P[FP_LINER_N])].copy()

        def x_top(t, q):
            # the skirt top's liner position (m) at t and, given q, the skirt's e_t, e_b
            x = slider_crank(om * t, om, r, l, d)[0] + a
            if q is None:
                return (x,)
            sb = math.sin(q[2])
            return x, q[1] + a * sb, q[1] + bot * sb

        fill = FillStates(nt, N_OUT, P, liner, x_top) if nt else None
        if fill is not None:
            fill.cycle_time = params.engine.cycle_time
        self.fill = fill

        def state(t, q, q_t):
            sb, cb = math.sin(q[2]), math.cos(q[2])
            if prescribed:
                _, u, _, tphi = slider_crank(om * t, om, r, l, d)
            else:
                u, tphi = q_t[0], 0.0
            return (q[1] + a * sb, q[1] + bot * sb, q_t[1] + a * cb * q_t[2], q_t[1] + bot * cb * q_t[2],
                    u, tphi, cb)

        def force(mbs, t, itemNumber, q, q_t):
            calls[0] += 1
            if fill is not None:
                # the step's predicted fill (one cached kernel call with the fill rates, see FillStates)
                fill.evaluate(t, q, q_t, fill.theta_at(mbs, t))
                res, (tphi, cb) = fill.out, fill.tphi_cb
            else:
                et, eb, vt, vb, u, tphi, cb = state(t, q, q_t)
                skirt_film_loads(et, eb, vt, vb, u, P, work, out)
                res = out
            ff = res[OUT_F_FRIC]
            return [ff, res[OUT_F_LAT] + friction_side_force(ff, tphi), res[OUT_M_PIN] * cb]

        def force_eval(t, q, q_t, theta, dest):
            # one kernel call at (t, q, q_t, theta): the loads into dest, the fill rates, end fluxes, inflow returned
            et, eb, vt, vb, u, tphi, cb = state(t, q, q_t)
            work[t0:t0 + nt] = theta
            skirt_film_loads(et, eb, vt, vb, u, P, work, dest)
            return work[t0 + nt:t0 + 2 * nt], work[q_slot + 1:q_slot + 1 + n_ends], (tphi, cb), work[q_slot]

        def jac(mbs, t, itemNumber, q, q_t, fODE2, fODE2_t):
            # d(LHS)/dq = -dQ/dq (Exudyn's LHS is M q'' - Q): rows (x, e_p, beta), columns the same
            calls[1] += 1
            et, eb, vt, vb, u, tphi, cb = state(t, q, q_t)
            if fill is not None:
                work[t0:t0 + nt] = fill.theta_at(mbs, t)
            P[FP_DERIV] = 1.0
            skirt_film_loads(et, eb, vt, vb, u, P, work, out)
            P[FP_DERIV] = 0.0
            base = (out[OUT_F_FRIC], out[OUT_F_LAT], out[OUT_M_PIN])
            # loads conjugate to (e_t, e_b): rows (F_fric, F_lat, M_pin)
            dv = np.array([[out[OUT_DFFRIC_DET], out[OUT_DFFRIC_DEB]], [out[OUT_DFLAT_DET], out[OUT_DFLAT_DEB]],
                           [out[OUT_DMPIN_DET], out[OUT_DMPIN_DEB]]])
            dp = np.empty((3, 2))
            for k, (dt_, db_) in enumerate(((FD_STEP, 0.0), (0.0, FD_STEP))):
                skirt_film_loads(et + dt_, eb + db_, vt, vb, u, P, work, pert)
                dp[:, k] = ((pert[OUT_F_FRIC] - base[0]) / FD_STEP, (pert[OUT_F_LAT] - base[1]) / FD_STEP,
                            (pert[OUT_M_PIN] - base[2]) / FD_STEP)
            # (e_t, e_b) from (e_p, beta): columns [1, 1] and [a cos b, bot cos b]
            T = np.array([[1.0, a * cb], [1.0, bot * cb]])
            # generalized-force rows: Q_x = F_fric, Q_e = F_lat - tphi F_fric, Q_b = cb M_pin
            R = np.array([[1.0, 0.0, 0.0], [friction_side_force(1.0, tphi), 1.0, 0.0], [0.0, 0.0, cb]])
            J = np.zeros((3, 3))
            J[:, 1:] = -(fODE2 * (R @ dp @ T) + fODE2_t * (R @ dv @ T))
            return J

        self.user_functions += [force, jac]
        kwargs = {"jacobianUserFunction": jac} if jacobian == "analytic" else {}
        self.object = mbs.AddObject(ii.ObjectGenericODE2(nodeNumbers=[piston.node], massMatrix=np.zeros((3, 3)),
                                                         forceUserFunction=force, **kwargs))
        if fill is not None:
            fill.build(mbs, piston.node, force_eval)
            self.user_functions += fill.user_functions
            self.pre_step = fill.pre_step

    def _init_content(self, mbs, piston, params, linkage):
        """The dynamic elastic skirt: :class:`ContentStates` and the piston's film object (module docstring)."""
        from pistones.models.film.content import node_areas

        om, r, l, d = self.omega, self.crank_radius, self.conrod, self.offset
        a, bot = self.a, self.a - self.skirt_length
        prescribed = self.prescribed
        # the content film's fine half grid, no Richardson grid (models/film/content_skirt.py)
        self.P = P = pack_film_params(params, richardson=False)
        self.work = None
        self.n_fill = 0
        self.calls = [0, 0]
        calls = self.calls
        comp = 1.0 / float(params.lube.skirt_stiffness)
        m, ny = int(P[FP_NC]) // 2, int(P[FP_NY])
        dx = P[FP_R] * 2.0 * P[FP_HALF_ARC] / (2 * m)
        half = node_areas((m + 1, ny + 1), dx, P[FP_LS] / ny, True)
        # Q_in and the oil V are both whole sides' (the mirrored half counted): twice the half grid's areas
        areas = 2.0 * np.concatenate([half, half])
        liner = None
        if P[FP_SUPPLY] > 0.0:
            # the liner's film, both sides, at lube.liner_film along the whole travel (models/film/supply.py)
            liner = np.full(2 * int(P[FP_LINER_N]), P[FP_LINER_FILM])

        def x_top(t):
            # the skirt top's liner position (m, up from the crank axis): the slider-crank's
            return slider_crank(om * t, om, r, l, d)[0] + a

        content = ContentStates(P, comp, N_OUT, areas, liner, x_top,
                                stiffness=cs.compliance_stiffness(params) if P[FP_KMAT] > 0.0 else None)
        content.cycle_time = params.engine.cycle_time
        content.a, content.bot, content.prescribed = a, bot, prescribed
        self.content = content
        self.fill = content                 # the read-out records its node (readout.add_sensors)

        def state(t, q, q_t):
            sb, cb = math.sin(q[2]), math.cos(q[2])
            if prescribed:
                _, u, _, tphi = slider_crank(om * t, om, r, l, d)
            else:
                u, tphi = q_t[0], 0.0
            return q[1] + a * sb, q[1] + bot * sb, u, tphi, cb

        def force(mbs, t, itemNumber, q, q_t):
            calls[0] += 1
            et, eb, u, tphi, cb = state(t, q, q_t)
            content.evaluate(t, et, eb, u, content.contents(mbs))
            res = content.out
            ff = res[OUT_F_FRIC]
            return [ff, res[OUT_F_LAT] + friction_side_force(ff, tphi), res[OUT_M_PIN] * cb]

        def jac(mbs, t, itemNumber, q, q_t, fODE2, fODE2_t):
            # d(LHS)/dq = -dQ/dq at fixed contents: the loads depend on (e_t, e_b, c), not on the velocities
            calls[1] += 1
            et, eb, u, tphi, cb = state(t, q, q_t)
            dl, _ = content.derivatives(t, et, eb, u, content.contents(mbs))
            T = np.array([[1.0, a * cb], [1.0, bot * cb]])
            R = np.array([[1.0, 0.0, 0.0], [friction_side_force(1.0, tphi), 1.0, 0.0], [0.0, 0.0, cb]])
            J = np.zeros((3, 3))
            J[:, 1:] = -fODE2 * (R @ dl[:, :2] @ T)
            if not prescribed:
                J[:, 0] = -fODE2_t * (R @ dl[:, 2])       # u = x' (the rod linkages)
            return J

        self.user_functions += [force, jac]
        self.object = mbs.AddObject(ii.ObjectGenericODE2(nodeNumbers=[piston.node], massMatrix=np.zeros((3, 3)),
                                                         forceUserFunction=force, jacobianUserFunction=jac))
        content.build(mbs, piston.node, state)

        def hook(solver, mbs_, ss):
            return content.newton_jacobian(solver, mbs_, ss)

        content._hook = hook
        self.newton_jacobian = hook
        self.user_functions += content.user_functions + [hook]
        if content.supply:
            self.pre_step = content.exchange        # the liner's exchange before each step (run.pre_step_hooks)

    def loads_from_motion(self, t, e_t, e_b, e_t_dot, e_b_dot, u=None, theta=None) -> dict:
        """The kernel's channels (``OUT_NAMES``, units ``OUT_UNITS``) along a recorded motion.

        Parameters
        ----------
        t : ndarray
            Times (s).
        e_t, e_b, e_t_dot, e_b_dot : ndarray
            Skirt top and bottom positions (m) and rates (m/s) at ``t``.
        u : ndarray, optional
            Axial pin speed (m/s); default the slider-crank's ``x_pin'(t)``.
        theta : ndarray, shape (len(t), n_fill), optional
            The mass-conserving film's fill fractions at ``t`` (the fill node's record); needed
            then (a full film is assumed without it).

        Returns
        -------
        dict of ndarray
            Every ``OUT_NAMES`` channel, plus ``side`` = ``-F_fric tan(phi)`` (N), the film's
            part of the rod's side force (zero unless the linkage is prescribed). Evaluated
            with a work array of its own (the system's is left alone).
        """
        t = np.asarray(t, dtype=float)
        _, xd, _, tphi = slider_crank(self.omega * t, self.omega, self.crank_radius, self.conrod, self.offset)
        u = xd if u is None else np.asarray(u, dtype=float)
        if self.content is not None:
            return self._content_loads(t, e_t, e_b, u, theta, tphi)
        P = self.P.copy()
        P[FP_DERIV] = 0.0
        work, out = film_work(P), np.zeros(N_OUT)
        rows = np.empty((t.size, N_OUT))
        t0, nt = theta_offset(P), self.n_fill
        for i in range(t.size):
            if theta is not None and nt:
                work[t0:t0 + nt] = theta[i]
            skirt_film_loads(float(e_t[i]), float(e_b[i]), float(e_t_dot[i]), float(e_b_dot[i]), float(u[i]),
                             P, work, out)
            rows[i] = out
        loads = {name: rows[:, k] for k, name in enumerate(OUT_NAMES) if k not in DAMPING_CHANNELS}
        loads["side"] = friction_side_force(loads["F_fric"], tphi) if self.prescribed else np.zeros(t.size)
        return loads

    def _content_loads(self, t, e_t, e_b, u, y, tphi) -> dict:
        """:meth:`loads_from_motion` of the dynamic elastic skirt: the content kernel along the recorded motion
        and contents (``y``, the content node's record: contents, then the integrated inflow).

        Also sets ``fill_min`` (the smallest fill fraction of any node per sample) and ``oil`` =
        ``(V, Q)`` per sample: the oil in both whole sides' films and the integrated edge inflow (m^3); with the
        liner-film supply ``ends_oil`` (per sample, the oil through each end so far, m^3), the kernel at each
        sample taking the ends' film of the step that ended there (:meth:`_ends_film_at`).
        """
        ct = self.content
        if y is None:
            raise ValueError("the dynamic elastic skirt's loads need the content record (theta=...)")
        y = np.asarray(y, dtype=float)
        n = ct.n
        # the states' work array (with a compliance matrix its stiffness), a copy: the run's own warm start stays
        work, out, dc, extra = ct.work.copy(), np.zeros(N_OUT), np.zeros(n), np.zeros(cs.N_EXTRA)
        rows = np.empty((t.size, N_OUT))
        fill_min, vol = np.empty(t.size), np.empty(t.size)
        G = self._ends_film_at(t)
        for i in range(t.size):
            _content_kernel(float(e_t[i]), float(e_b[i]), float(u[i]), self.P, ct.comp,
                            np.ascontiguousarray(y[i, :n]), dc, work, out, extra, G[i], ct.supply)
            rows[i] = out
            fill_min[i] = cs.side_fields(self.P, work)[2].min()
            vol[i] = extra[cs.CW_V]
        self.fill_min = fill_min
        self.oil = (vol, y[:, n].copy())
        self._record = (y, G)           # for content_record (the film maps of the run's last cycle)
        if ct.supply:
            self.ends_oil = y[:, n + 1:n + 1 + ct.ne].copy()
        loads = {name: rows[:, k] for k, name in enumerate(OUT_NAMES) if k not in DAMPING_CHANNELS}
        loads["side"] = friction_side_force(loads["F_fric"], tphi) if self.prescribed else np.zeros(t.size)
        return loads

    def _ends_film_at(self, t):
        """Per sample time ``t`` the ends' film ``g`` (m, 4) the step ending there used (the start's before the first
        step); zeros with flooded edges (unused)."""
        ct = self.content
        G = np.zeros((t.size, N_END_FLUX))
        if not ct.supply:
            return G
        G[:] = ct.g0
        st = ct.steps
        if st.shape[0]:
            t_end = st[:, STEP_COLUMNS.index("t_end")]
            g = st[:, 2:6]
            tol = 1e-9 * float(t_end[0])              # the sample times are step ends, to rounding
            j = np.clip(np.searchsorted(t_end, t - tol), 0, t_end.size - 1)
            hit = np.abs(t_end[j] - t) <= tol
            G[hit] = g[j[hit]]
            if not np.all(hit | (t <= tol)):
                raise ValueError("the content film's read-out: a sample time is not a step's end")
        return G

    def fill_record(self, history) -> dict:
        """The mass-conserving rigid film's record over the last cycle of ``history`` (the fill node's record
        ``fill_theta`` on the same samples, set by the read-out): per sample ``cycle_angle_deg``, ``e_t``, ``e_b``
        (m), their rates (m/s), ``u`` (the axial pin speed, m/s) and ``theta`` (the fill states), and ``cycle``.
        What :func:`pistones.analysis.backends.film_snapshots.film_snapshots` draws the film maps from."""
        idx, last = _last_cycle_rows(history)
        rows = {k: history[k].values[idx].copy() for k in ("cycle_angle_deg", "e_t", "e_b", "e_t_dot", "e_b_dot")}
        return {"cycle": last, **rows, "u": history["x_pin_dot"].values[idx].copy(),
                "theta": np.array(self.fill_theta[idx])}

    def content_record(self, history) -> dict:
        """The content film's record over the last cycle of ``history`` (the read-out's Dataset, whose samples
        :meth:`loads_from_motion` evaluated): per sample ``cycle_angle_deg``, ``e_t``, ``e_b`` (m), ``u`` (the axial
        pin speed, m/s), ``y`` (the content node's coordinates) and ``g`` (the ends' film, m; zeros when flooded),
        and ``cycle``. What :func:`pistones.analysis.backends.film_snapshots.record_snapshots` draws the film maps
        from (the contents are states the history does not store)."""
        y, G = self._record
        idx, last = _last_cycle_rows(history)
        return {"cycle": last, "cycle_angle_deg": history["cycle_angle_deg"].values[idx].copy(),
                "e_t": history["e_t"].values[idx].copy(), "e_b": history["e_b"].values[idx].copy(),
                "u": history["x_pin_dot"].values[idx].copy(), "y": np.array(y[idx]), "g": np.array(G[idx])}


def _last_cycle_rows(history):
    """The sample indices of the last cycle ``history`` reached (its finite samples) and that cycle's number."""
    cyc = history["cycle"].values
    ok = np.isfinite(history["e_t"].values)
    last = int(cyc[ok].max())
    return np.flatnonzero((cyc == last) & ok), last


def _cycle_boundary(t, cycle_time):
    """``k`` if ``t`` is the engine cycles' boundary ``k T`` (to rounding), else None (also without a cycle time)."""
    if not cycle_time:
        return None
    k = round(t / cycle_time)
    return k if abs(t - k * cycle_time) <= 1e-9 * cycle_time else None
