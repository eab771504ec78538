"""Skirt friction and power loss, post-processed from the dry dynamics (docs/model.md s.6, paper eqs. 10-20).

Friction does not feed back into the piston dynamics: the contact forces of a run are
turned into a friction force and a power loss afterwards. Each skirt side (TS: corners A
and C, ATS: corners B and D) is treated as one lubricated conjunction of apparent area
``A`` (``friction.area``)::

    W = f_A + f_C  (TS),  W = f_B + f_D  (ATS)           load (N)             eq. 11
    P = W / A,  u = |dx_pin/dt|                           pressure, speed
    h = 1.654 (eta_0 u)^0.7 R_f^0.43 alpha^0.54 L^0.13 / (E_r^0.03 W^0.13),  E_r = pi E
        with h <= 2c, and h = 2c where W = 0             film (m)             eq. 12
    Lambda = h / sigma;  Lambda < 3: mixed, else hydrodynamic                 eq. 13
    eta = eta_0 exp(alpha P),  tau = min(eta u / h, tau_e + gamma_s (W - W_a)/A)
    F_v = tau A                                           viscous (N)          eq. 14, 20
    Lambda < 3:  F_b = tau_e A_a + C_pb W_a               boundary (N)         eq. 15
        A_a = pi^2 (n b s)^2 A F_2(Lambda)                                     eq. 16
        W_a = min(W, (8 sqrt2 / 15) pi (n b s)^2 sqrt(s/b) E A F_5/2(Lambda))  eq. 17
    P_L = (F_v + F_b)_TS u + (F_v + F_b)_ATS u            loss (W)             eq. 10

The shear cap is written as a ``min``: the limiting shear ``tau_e + gamma_s (W - W_a)/A``
is never below ``tau_e`` (``W_a <= W``), so the cap can only act where the Newtonian
shear ``eta u / h`` exceeds the Eyring stress ``tau_e``, which is the docs/model.md condition, and
it never raises the shear (the paper's garbled eq. 20 read literally would make the shear
jump up at ``tau_e``). ``W_a`` and ``A_a`` are those of the mixed regime and are zero in
the hydrodynamic one.

``F_2`` and ``F_5/2`` are the Greenwood-Tripp statistical integrals
``F_n(Lambda) = (2 pi)^-1/2 int_Lambda^inf (s - Lambda)^n exp(-s^2/2) ds``. The default is
the paper's polynomial fits (eqs. 18-19), clipped at zero (they turn negative or wrong
for ``Lambda`` above about 2 and 3.6 respectively) and set to zero for ``Lambda >= 4``;
``asperity="exact"`` uses the closed form through the parabolic cylinder function
``D_{-n-1}`` instead (a sensitivity check, see docs/friction.md).

Power is averaged over the samples given: the caller passes one whole 720 deg cycle
sampled uniformly in crank angle (uniform in time at constant speed), so the plain mean
is the cycle mean of eq. 10 taken over ``4 pi`` (docs/model.md s.9: the paper's ``2 pi`` is a
misprint).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# The Greenwood-Tripp fits live once, in the model package (the Reynolds film uses them too).
from pistones.models.film.asperity import LAMBDA_FIT_MAX, gt_f2, gt_f52, gt_integral

__all__ = [
    "FrictionResult", "HYDRODYNAMIC", "MIXED", "SIDES", "LAMBDA_MIXED", "LAMBDA_FIT_MAX",
    "friction_losses", "friction_from_history", "film_thickness", "gt_f2", "gt_f52",
    "gt_integral", "hertz_area",
]

#: regime codes stored in :attr:`FrictionResult.regime`
HYDRODYNAMIC = 0
MIXED = 1
#: side order of every per-side array (first axis)
SIDES = ("TS", "ATS")
#: Lambda below which asperities carry load (paper, below eq. 13)
LAMBDA_MIXED = 3.0
# Coefficient and exponents of the minimum-film formula (eq. 12 with the docs/model.md W^0.13).
_H_COEF = 1.654
_H_EXP_EU, _H_EXP_R, _H_EXP_ALPHA, _H_EXP_L, _H_EXP_E, _H_EXP_W = 0.7, 0.43, 0.54, 0.13, 0.03, 0.13


# --------------------------------------------------------------------------- pieces

def film_thickness(w, u, friction, e_mod, clearance):
    """Minimum film thickness of one skirt side (eq. 12, docs/model.md s.6).

    Parameters
    ----------
    w : array_like
        Side load W >= 0 (N).
    u : array_like
        Sliding speed |dx_pin/dt| >= 0 (m/s).
    friction : pistones.models.params.Friction
        Uses ``eta0`` (Pa s), ``alpha`` (1/Pa), ``radius`` R_f (m), ``width`` L (m).
    e_mod : float
        Elastic modulus E (Pa); E_r = pi E.
    clearance : float
        Radial clearance c (m); the film never exceeds the gap ``2c``.

    Returns
    -------
    h : ndarray
        Film thickness (m), broadcast shape of ``w`` and ``u``; ``2c`` where ``W = 0``.
    """
    w = np.asarray(w, dtype=float)
    u = np.asarray(u, dtype=float)
    const = (_H_COEF * friction.radius**_H_EXP_R * friction.alpha**_H_EXP_ALPHA
             * friction.width**_H_EXP_L / (math.pi * e_mod) ** _H_EXP_E)
    loaded = w > 0.0
    with np.errstate(divide="ignore"):
        h = const * (friction.eta0 * u) ** _H_EXP_EU / np.where(loaded, w, 1.0) ** _H_EXP_W
    # W = 0: the formula's 1/W^0.13 diverges; the film fills the clearance instead.
    return np.where(loaded, np.minimum(h, 2.0 * clearance), 2.0 * clearance)


def hertz_area(f_top, f_bottom, k_hertz, radius):
    """Hertz contact area of one side's two corners (diagnostic; m^2).

    Sphere-on-flat Hertz contact ``f = k_H d^1.5`` has contact radius ``a = sqrt(R d)``,
    so each loaded corner contributes ``pi R (f/k_H)^(2/3)``.

    Parameters
    ----------
    f_top, f_bottom : array_like
        Compressive force magnitudes (N) at the side's top and bottom corners.
    k_hertz : float
        Hertz stiffness ``k_H`` (N/m^1.5).
    radius : float
        Hertz radius ``R`` (m).
    """
    f_top = np.maximum(np.asarray(f_top, dtype=float), 0.0)
    f_bottom = np.maximum(np.asarray(f_bottom, dtype=float), 0.0)
    return math.pi * radius * ((f_top / k_hertz) ** (2.0 / 3.0) + (f_bottom / k_hertz) ** (2.0 / 3.0))


# --------------------------------------------------------------------------- result

@dataclass(frozen=True, eq=False)
class FrictionResult:
    """Friction and power loss along a time history (docs/model.md s.6).

    Per-side arrays have shape ``(2, n)``: row 0 thrust side (TS, corners A+C), row 1
    anti-thrust side (ATS, corners B+D), see :data:`SIDES`. Arrays are read-only.

    Attributes
    ----------
    load : ndarray, shape (2, n)
        Side load W (N).
    pressure : ndarray, shape (2, n)
        Mean pressure W/A over the apparent area (Pa).
    hertz_area : ndarray, shape (2, n)
        Hertz area of the side's corners (m^2), diagnostic only.
    speed : ndarray, shape (n,)
        Sliding speed u = |dx_pin/dt| (m/s).
    h : ndarray, shape (2, n)
        Minimum film thickness (m), at most 2c.
    lam : ndarray, shape (2, n)
        Film ratio Lambda = h/sigma (-).
    regime : ndarray of int8, shape (2, n)
        :data:`HYDRODYNAMIC` (0, Lambda >= 3) or :data:`MIXED` (1).
    eta : ndarray, shape (2, n)
        Viscosity eta_0 exp(alpha P) (Pa s).
    tau : ndarray, shape (2, n)
        Viscous shear stress after the cap (Pa).
    shear_capped : ndarray of bool, shape (2, n)
        Where the limiting shear replaced eta u/h.
    asperity_area, asperity_load : ndarray, shape (2, n)
        Greenwood-Tripp A_a (m^2) and W_a (N); zero in the hydrodynamic regime.
    f_viscous, f_boundary, f_friction : ndarray, shape (2, n)
        Viscous F_v, boundary F_b and total friction magnitude F_v + F_b (N).
    force_axial : ndarray, shape (n,)
        Total friction force on the piston along +x (N), opposing the sliding.
    power, power_viscous, power_boundary : ndarray, shape (n,)
        Instantaneous loss P_L and its viscous and boundary parts (W), both sides.
    mean_power, mean_power_viscous, mean_power_boundary : float
        Plain means over the samples (W): the cycle mean when one uniformly sampled
        720 deg cycle is passed.
    crank_angle_deg : ndarray, shape (n,), or None
        The samples' crank angle if the caller gave it (deg).
    asperity : str
        ``"paper"`` (fits eqs. 18-19) or ``"exact"`` Greenwood-Tripp integrals.
    """

    load: np.ndarray
    pressure: np.ndarray
    hertz_area: np.ndarray
    speed: np.ndarray
    h: np.ndarray
    lam: np.ndarray
    regime: np.ndarray
    eta: np.ndarray
    tau: np.ndarray
    shear_capped: np.ndarray
    asperity_area: np.ndarray
    asperity_load: np.ndarray
    f_viscous: np.ndarray
    f_boundary: np.ndarray
    f_friction: np.ndarray
    force_axial: np.ndarray
    power: np.ndarray
    power_viscous: np.ndarray
    power_boundary: np.ndarray
    mean_power: float
    mean_power_viscous: float
    mean_power_boundary: float
    crank_angle_deg: np.ndarray | None = None
    asperity: str = "paper"

    @property
    def mixed_fraction(self) -> np.ndarray:
        """Fraction of samples in the mixed regime, per side, shape (2,) (-)."""
        return (self.regime == MIXED).mean(axis=-1)

    @property
    def mixed_fraction_any(self) -> float:
        """Fraction of samples where at least one side is in the mixed regime (-)."""
        return float((self.regime == MIXED).any(axis=0).mean())

    def summary(self) -> dict:
        """Scalar summary (JSON-serialisable): mean powers (W) and mixed-regime fractions."""
        mf = self.mixed_fraction
        return {
            "power_loss_mean": self.mean_power,
            "power_loss_viscous_mean": self.mean_power_viscous,
            "power_loss_boundary_mean": self.mean_power_boundary,
            "power_loss_peak": float(self.power.max()) if self.power.size else 0.0,
            "mixed_fraction_ts": float(mf[0]),
            "mixed_fraction_ats": float(mf[1]),
            "mixed_fraction_any": self.mixed_fraction_any,
            "shear_capped_fraction": float(self.shear_capped.any(axis=0).mean()),
            "asperity": self.asperity,
        }


# --------------------------------------------------------------------------- main entry

def friction_losses(f_A, f_B, f_C, f_D, x_pin_dot, params, *, crank_angle_deg=None,
                    asperity="paper") -> FrictionResult:
    """Friction forces and power loss of the skirt along a time history (docs/model.md s.6).

    Parameters
    ----------
    f_A, f_B, f_C, f_D : array_like, shape (n,)
        Compressive corner contact forces (N, >= 0): A top-TS, B top-ATS, C bottom-TS,
        D bottom-ATS. Small negative values (round-off) are clipped to zero.
    x_pin_dot : array_like, shape (n,)
        Axial piston (pin) velocity (m/s); only its magnitude is the sliding speed.
    params : pistones.models.Params
        Uses ``params.friction``, ``params.contact.e_mod``, ``params.contact.clearance``
        (and, for the diagnostic Hertz area, ``params.k_hertz`` and ``params.contact.radius``).
    crank_angle_deg : array_like, shape (n,), optional
        Stored on the result for plotting; not used in the computation.
    asperity : {"paper", "exact"}
        Greenwood-Tripp functions: the paper's fits (default, docs/model.md) or the exact integrals.

    Returns
    -------
    FrictionResult
        ``mean_power`` is the plain mean of ``power`` over the samples: pass one whole
        720 deg cycle sampled uniformly to get the cycle mean ``P_L,m``.

    Notes
    -----
    Everything is vectorised; one 7200-sample cycle takes about a millisecond.
    """
    if asperity not in ("paper", "exact"):
        raise ValueError(f"asperity must be 'paper' or 'exact', not {asperity!r}")
    fr = params.friction
    e_mod = params.contact.e_mod
    clearance = params.contact.clearance
    forces = [np.maximum(np.asarray(f, dtype=float), 0.0) for f in (f_A, f_B, f_C, f_D)]
    xd = np.asarray(x_pin_dot, dtype=float)
    shapes = {f.shape for f in forces} | {xd.shape}
    if len(shapes) != 1:
        raise ValueError(f"force and velocity arrays must share one shape, got {sorted(shapes)}")
    fa, fb, fc, fd = forces
    u = np.abs(xd)
    area = fr.area

    w = np.stack([fa + fc, fb + fd])                       # eq. 11, (2, n)
    pressure = w / area
    h = film_thickness(w, u, fr, e_mod, clearance)          # (2, n); u broadcasts
    lam = h / fr.sigma
    mixed = lam < LAMBDA_MIXED
    regime = mixed.astype(np.int8)

    # Greenwood-Tripp asperity contact over the apparent area (mixed regime only).
    group2 = fr.roughness_group**2
    a_asp = np.where(mixed, math.pi**2 * group2 * area * gt_f2(lam, asperity), 0.0)
    w_cap = (8.0 * math.sqrt(2.0) / 15.0) * math.pi * group2 * math.sqrt(fr.slope_ratio) * e_mod * area
    w_asp = np.where(mixed, np.minimum(w, w_cap * gt_f52(lam, asperity)), 0.0)
    f_b = fr.tau_e * a_asp + fr.c_pb * w_asp                # eq. 15

    eta = fr.eta0 * np.exp(fr.alpha * pressure)
    # eta u / h -> 0 as u -> 0 (h ~ u^0.7), so a stationary piston shears nothing.
    moving = u > 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        tau_newton = np.where(moving, eta * u / np.where(moving, h, 1.0), 0.0)
    tau_lim = fr.tau_e + fr.gamma_s * (w - w_asp) / area    # >= tau_e since w_asp <= w
    capped = tau_newton > tau_lim
    tau = np.where(capped, tau_lim, tau_newton)
    f_v = tau * area                                        # eq. 14 / 20

    f_f = f_v + f_b
    p_v = (f_v * u).sum(axis=0)
    p_b = (f_b * u).sum(axis=0)
    power = p_v + p_b                                       # eq. 10 integrand
    force_axial = -np.sign(xd) * f_f.sum(axis=0)

    def mean(a):
        return float(a.mean()) if a.size else 0.0

    arrays = dict(load=w, pressure=pressure,
                  hertz_area=np.stack([hertz_area(fa, fc, params.k_hertz, params.contact.radius),
                                       hertz_area(fb, fd, params.k_hertz, params.contact.radius)]),
                  speed=u, h=h, lam=lam, regime=regime, eta=eta, tau=tau, shear_capped=capped,
                  asperity_area=a_asp, asperity_load=w_asp, f_viscous=f_v, f_boundary=f_b,
                  f_friction=f_f, force_axial=force_axial, power=power, power_viscous=p_v,
                  power_boundary=p_b)
    for a in arrays.values():
        a.setflags(write=False)
    theta = None
    if crank_angle_deg is not None:
        theta = np.array(crank_angle_deg, dtype=float)
        theta.setflags(write=False)
    return FrictionResult(**arrays, mean_power=mean(power), mean_power_viscous=mean(p_v),
                          mean_power_boundary=mean(p_b), crank_angle_deg=theta, asperity=asperity)


def friction_from_history(history, params, *, asperity="paper") -> FrictionResult:
    """:func:`friction_losses` on a time-history Dataset (variables ``f_A..f_D``, ``x_pin_dot``).

    Parameters
    ----------
    history : xarray.Dataset
        With coordinate ``crank_angle_deg`` (deg) and the force (N) and velocity (m/s)
        variables of :func:`pistones.analysis.backends.ode.run.simulate`.
    params : pistones.models.Params
    """
    v = {k: np.asarray(history[k].values) for k in ("f_A", "f_B", "f_C", "f_D", "x_pin_dot")}
    return friction_losses(v["f_A"], v["f_B"], v["f_C"], v["f_D"], v["x_pin_dot"], params,
                           crank_angle_deg=np.asarray(history["crank_angle_deg"].values),
                           asperity=asperity)
