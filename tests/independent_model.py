"""An independent implementation of docs/model.md s.2-s.4, written from the spec alone.

It shares no code with the package's models (its own kinematics, Wiebe integration,
Hertz law and a general ``numpy.linalg.solve`` of the 3x3 mass matrix) and integrates with
scipy's DOP853, restarted at every contact switch. Slow (Python right-hand side): for
short windows only. Written by an independent reviewer of the direct ODE.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp


def build(p, nes=True):
    e, gs, pi_, c = p.engine, p.gas, p.piston, p.contact
    r, l, w = e.stroke / 2, e.conrod, e.rpm * 2 * math.pi / 60
    ap = math.pi * e.bore**2 / 4
    vc = ap * e.stroke / (gs.compression_ratio - 1)

    def xpin(th):
        s = math.sin(th)
        return r * math.cos(th) + math.sqrt(l * l - r * r * s * s)

    def vol(thd):
        return vc + ap * (r + l - xpin(math.radians(thd)))

    def dvol(thd):
        th = math.radians(thd)
        s, cc = math.sin(th), math.cos(th)
        return -ap * (-r * s - r * r * s * cc / math.sqrt(l * l - r * r * s * s)) * math.pi / 180

    def dq(thd):
        xx = (thd - gs.theta_start) / gs.theta_duration
        if xx <= 0:
            return 0.0
        return (gs.q_in * gs.wiebe_a * gs.wiebe_m * xx ** (gs.wiebe_m - 1) * math.exp(-gs.wiebe_a * xx**gs.wiebe_m)
                / gs.theta_duration)

    def prhs(thd, y):
        v = vol(thd)
        return [(gs.gamma - 1) / v * dq(thd) - gs.gamma * y[0] / v * dvol(thd)]

    ps = solve_ivp(prhs, (-180, 180), [gs.p_ivc], method="DOP853", rtol=1e-12, atol=1e-6, dense_output=True,
                   max_step=0.5)

    def pressure(thd):
        thd = thd % 720
        if thd <= 180:
            return float(ps.sol(thd)[0])
        if thd >= 540:
            return float(ps.sol(thd - 720)[0])
        return gs.p_ivc

    m = pi_.m_pis + pi_.m_pin
    mt = (pi_.mass * p.nes.mass_ratio / 100) if nes else 0.0
    lt = p.nes.length
    kt, ct = (p.nes.k_t, p.nes.c_t) if nes else (0.0, 0.0)
    kh = 4 / 3 * c.e_mod * math.sqrt(c.radius)
    cl, a, b, ls, inertia = c.clearance, pi_.a, pi_.b, pi_.skirt_length, pi_.i_pis
    mab, g = pi_.m_pis * (a - b), e.gravity

    def hertz(d, dd):
        if d <= 0:
            return 0.0
        ch = 2 * c.zeta * math.sqrt(1.5 * kh * math.sqrt(d) * m)
        return max(0.0, kh * d**1.5 + ch * dd)

    def rhs(t, y):
        et, eb, gm, vt, vb, vg = y[:6]
        th = w * t
        s, cc = math.sin(th), math.cos(th)
        ww = math.sqrt(l * l - r * r * s * s)
        d2x = -r * cc - r * r * (cc * cc - s * s) / ww - (r * r * s * cc) ** 2 / ww**3
        xdd = w * w * d2x
        sphi = r / l * s
        tphi = sphi / math.sqrt(1 - sphi * sphi)
        fg = (pressure(math.degrees(th)) - gs.p_ref) * ap
        fa, fb, fc, fd = hertz(et - cl, vt), hertz(-et - cl, -vt), hertz(eb - cl, vb), hertz(-eb - cl, -vb)
        beta, bd = (et - eb) / ls, (vt - vb) / ls
        gg = g + xdd
        torque = kt * (gm - beta) ** 3 + ct * (vg - bd)
        sg, cg = math.sin(gm), math.cos(gm)
        mm = np.array([[m + mt, mab, -mt * lt * cg - mt * lt * sg * tphi],
                       [mab, inertia, 0.0],
                       [-mt * lt * cg, 0.0, mt * lt * lt if nes else 1.0]])
        r1 = (-fa + fb - fc + fd) + (fg + m * gg + mt * gg + mt * lt * cg * vg * vg) * tphi - mt * lt * sg * vg * vg
        r2 = (-fa + fb) * a - (-fc + fd) * (ls - a) + mab * gg * beta + torque
        r3 = (-torque - mt * lt * gg * sg) if nes else 0.0
        epdd, bdd, gdd = np.linalg.solve(mm, [r1, r2, r3])
        return [vt, vb, vg, epdd + a * bdd, epdd - (ls - a) * bdd, gdd,
                fa * vt + fc * vb, -fb * vt - fd * vb, fa * max(vt, 0) + fc * max(vb, 0), fb * max(-vt, 0) + fd * max(-vb, 0)]

    def side_force(t, y):
        """The rod's lateral force on the pin (N) and its pendulum-swing part, from the axial balance.

        The massless rod's axial force balances the gas force and the axial inertia and weight
        of piston + pin at the pin's height and of the bob, whose axial position is the pin's
        plus ``L_t cos(gamma)`` (hanging toward the crank), so its acceleration is
        ``x_pin'' - L_t (sin(gamma) gamma'' + cos(gamma) gamma'^2)``: ``R_x = F_G + m (g + x'')
        + m_t (g + x'' + L_t (...))`` with the sign of the bob's inertia toward the crown.
        """
        gm, vg = y[2], y[5]
        gdd = rhs(t, y)[5]
        th = w * t
        s, cc = math.sin(th), math.cos(th)
        ww = math.sqrt(l * l - r * r * s * s)
        xdd = w * w * (-r * cc - r * r * (cc * cc - s * s) / ww - (r * r * s * cc) ** 2 / ww**3)
        tphi = r * s / ww
        fg = (pressure(math.degrees(th)) - gs.p_ref) * ap
        bob = mt * (g + xdd + lt * (math.sin(gm) * gdd + math.cos(gm) * vg * vg))
        swing = mt * lt * (math.sin(gm) * gdd + math.cos(gm) * vg * vg) * tphi
        return (fg + m * (g + xdd) + bob) * tphi, swing

    rhs.side_force = side_force

    def event(i):
        def ev(t, y):
            return [y[0] - cl, -y[0] - cl, y[1] - cl, -y[1] - cl][i]
        ev.terminal = True
        return ev

    events = [event(i) for i in range(4)]

    def run(t_end, rtol=1e-11, atol=1e-16):
        """Integrate to ``t_end``; returns ``at(t) -> state (10, n)``, onset counts per corner and the
        right-hand side ``rhs(t, y)`` (its entries 3-5 are the accelerations)."""
        ms = 0.25 / 720 * 4 * math.pi / w
        t, y, sols, onsets = 0.0, np.zeros(10), [], [0, 0, 0, 0]
        while t < t_end:
            sol = solve_ivp(rhs, (t, t_end), y, method="DOP853", rtol=rtol, atol=atol, events=events,
                            dense_output=True, max_step=ms)
            sols.append(sol)
            if sol.status != 1:
                break
            tev = min(te[0] for te in sol.t_events if len(te))
            for i, te in enumerate(sol.t_events):
                if len(te) and te[0] == tev:
                    ye = sol.y_events[i][0]
                    if [ye[3], -ye[3], ye[4], -ye[4]][i] > 0:
                        onsets[i] += 1
            y, t = sol.y[:, -1].copy(), sol.t[-1]
            t_n = t + 1e-12 * ms                     # step past the event
            y = y + np.array(rhs(t, y)) * (t_n - t)
            t = t_n

        def at(tt):
            tt = np.atleast_1d(tt)
            out = np.full((10, len(tt)), np.nan)
            for k, x in enumerate(tt):
                for s in sols:
                    if s.t[0] <= x <= s.t[-1]:
                        out[:, k] = s.sol(x)
                        break
            return out

        return at, onsets, rhs

    return run
