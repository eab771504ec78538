"""The content film of the Winkler skirt (models/film/content.py): its cost per call and its stiffness.

Usage: python scripts/content_film_stiffness.py [--calls 20000]

Prints (docs/lubrication.md s.11.3.2):

- cost: one call of :func:`~pistones.models.film.content.content_rates` on both skirt sides' half grids
  of the default film grid (``lube.n_circ`` x ``lube.n_axial``; the rigid gap of each side computed in
  the same compiled call), with and without the Richardson half grid, and its Jacobian, against one
  mass-conserving :func:`~pistones.models.film.skirt.skirt_film_loads` call in the same process, rigid
  and quasi-static elastic (``lube.skirt = "elastic"``, warm-started at the same state);
- stiffness: the spectral radius of ``d(dc/dt)/dc`` at the estimated ``lube.skirt_stiffness`` on the
  skirt's fine and Richardson half grids for uniform full films of 1 to 60 um (``U`` = 10 m/s), its
  Gershgorin bound, the scaling ``k h^3 / (12 eta) (4/dx^2 + 4/dy^2)``, and what it means for the wet
  run's explicit Heun step of the fill states: the largest step at which Heun's amplification
  ``max |1 + z + z^2/2|`` stays <= 1 over the spectrum, and that amplification at dt = 1e-5 s (minus 1);
- the same at a loaded skirt state (the rigid barrel gap at ``e_t = e_b = 0.5 c``, the content of
  the quasi-static elastic solution's gap, both sides);
- Heun itself on the content states of both sides at frozen skirt states ``e_t = e_b`` = 0.5 .. 2
  clearances, dt = 1e-5 s, 300 steps: how much a 1e-12 m perturbation grows (below 1: stable).

A measurement, not a test: timings vary with the machine's load (the best of several passes).
"""
from __future__ import annotations

import argparse
import math
import sys
import time

import numba
import numpy as np

from pistones.models import default_params
from pistones.models.film import content as C
from pistones.models.film import skirt as sk


@numba.njit(cache=False)
def _side_gap(P, m, ny, psi_c, e_t, e_b, hrn, hrx, hry):
    # the rigid barrel gap of one side's half grid (psi from the side's edge to its axis), raw, as skirt._side
    R = P[sk.FP_R]
    ls = P[sk.FP_LS]
    c = P[sk.FP_C]
    rf = P[sk.FP_RF]
    yc = P[sk.FP_YC]
    half = P[sk.FP_HALF_ARC]
    dpsi = 2.0 * half / (2 * m)
    dy = ls / ny
    k = (e_b - e_t) / ls
    psi0 = psi_c - half
    for i in range(m + 1):
        cn = math.cos(psi0 + i * dpsi)
        for j in range(ny + 1):
            y = j * dy
            hrn[i, j] = c - (e_t + k * y) * cn + (y - yc) * (y - yc) * 0.5 / rf
        for j in range(ny):
            y = (j + 0.5) * dy
            hry[i, j] = c - (e_t + k * y) * cn + (y - yc) * (y - yc) * 0.5 / rf
    for i in range(m):
        cn = math.cos(psi0 + (i + 0.5) * dpsi)
        for j in range(ny + 1):
            y = j * dy
            hrx[i, j] = c - (e_t + k * y) * cn + (y - yc) * (y - yc) * 0.5 / rf


@numba.njit(cache=False)
def _both_sides(P, grids, cs, e_t, e_b, u, comp, n_calls):
    """``n_calls`` times: both sides' rigid gaps and content rates on each grid in ``grids``."""
    kasp = P[sk.FP_KASP]
    sig = 1.0 / P[sk.FP_SIGMA]
    hf = P[sk.FP_HF]
    eta = P[sk.FP_ETA]
    acc = 0.0
    for _ in range(n_calls):
        for g in range(len(grids)):
            m, ny, dx, dy, hrn, hrx, hry, tbc, colw, arm, p, h, th, dc, out = grids[g]
            for s in range(2):
                _side_gap(P, m, ny, 0.0 if s == 0 else math.pi, e_t, e_b, hrn, hrx, hry)
                C.content_rates(cs[g][s], hrn, hrx, hry, tbc, dx, dy, eta, u, comp, kasp, sig, hf, True, 1.0,
                                colw, arm, p, h, th, dc, out)
                acc += out[0]
    return acc


def _grid(P, m, ny):
    R, ls, half = P[sk.FP_R], P[sk.FP_LS], P[sk.FP_HALF_ARC]
    dx = R * 2.0 * half / (2 * m)
    dy = ls / ny
    shape = (m + 1, ny + 1)
    z = lambda *s: np.zeros(s)
    return (m, ny, dx, dy, z(*shape), z(m, ny + 1), z(m + 1, ny), np.ones(shape), np.ones(m + 1), np.zeros(ny + 1),
            z(*shape), z(*shape), z(*shape), z(*shape), np.zeros(C.N_CONTENT_OUT))


def _best(fn, passes=5):
    best = math.inf
    for _ in range(passes):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _heun_amp(ev, dt):
    z = ev * dt
    return float(np.max(np.abs(1.0 + z + 0.5 * z * z)))


def _heun_dt_max(ev):
    """The largest step (s) up to which Heun's amplification ``|1 + z + z^2/2|`` stays <= 1 at every eigenvalue
    (bisection on a grid of steps from 1e-9 s; nearly imaginary eigenvalues make the bound tiny)."""
    dts = np.geomspace(1e-9, 1e-2, 1401)
    ok = [_heun_amp(ev, d) <= 1.0 + 1e-12 for d in dts]
    if not ok[0]:
        return 0.0
    return float(dts[np.argmin(ok)] if not all(ok) else dts[-1])


def _spectrum(P, m, ny, hrn, c, u, k, hrx=None, hry=None):
    R, ls, half = P[sk.FP_R], P[sk.FP_LS], P[sk.FP_HALF_ARC]
    dx = R * 2.0 * half / (2 * m)
    dy = ls / ny
    shape = hrn.shape
    if hrx is None:
        hrx = np.full((m, ny + 1), hrn[0, 0])
        hry = np.full((m + 1, ny), hrn[0, 0])
    jac = np.zeros((5,) + shape)
    C.content_jacobian(c, hrn, hrx, hry, np.ones(shape), dx, dy, P[sk.FP_ETA], u, 1.0 / k, P[sk.FP_KASP],
                       1.0 / P[sk.FP_SIGMA], P[sk.FP_HF], True, 1.0, jac, np.zeros((6,) + shape))
    ev = np.linalg.eigvals(C.jacobian_matrix(jac, True).toarray())
    g, lam = C.stiffness_bound(jac, True)
    return ev, g, lam, dx, dy


def main(argv=None):
    """Print the cost and stiffness measurements (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=20000, help="kernel calls per timing pass (default 20000)")
    a = ap.parse_args(argv)
    if a.calls < 1:
        print(f"error: --calls must be >= 1, got {a.calls}", file=sys.stderr)
        return 2
    base = default_params().with_values({"contact.model": "reynolds", "lube.cavitation": "mass-conserving"})
    k = base.lube.skirt_stiffness
    P = sk.pack_film_params(base)
    Pe = sk.pack_film_params(base.with_values({"lube.skirt": "elastic"}))
    m, ny = int(P[sk.FP_NC]) // 2, int(P[sk.FP_NY])
    cl = P[sk.FP_C]
    e_t = e_b = 0.5 * cl
    u = 10.0
    print(f"grid {2 * m} x {ny} per side (half grid {m + 1} x {ny + 1} nodes), Richardson half grid "
          f"{m // 2 + 1} x {ny // 2 + 1}; k = {k:.3g} Pa/m, eta = {P[sk.FP_ETA]:g} Pa s, state e_t = e_b = "
          f"{e_t * 1e6:.1f} um, u = {u} m/s")

    # the script's rigid gap against the kernel's own (skirt_film's raw film on the rigid skirt's nodes)
    rig = sk.skirt_film(base, e_t, e_b, 0.0, 0.0, u, richardson=False)
    g = _grid(P, m, ny)
    dev = 0.0
    for s in range(2):
        _side_gap(P, m, ny, 0.0 if s == 0 else math.pi, e_t, e_b, g[4], g[5], g[6])
        dev = max(dev, float(np.max(np.abs(g[4] - rig.h[s, :m + 1]))))
    print(f"rigid gap of this script against skirt_film's: largest difference {dev:.2e} m")

    # ---- cost ------------------------------------------------------------------------------
    grids = numba.typed.List()
    cs = numba.typed.List()
    for mm, nn in ((m, ny), (m // 2, ny // 2)):
        g = _grid(P, mm, nn)
        grids.append(g)
        side_c = numba.typed.List()
        for s in range(2):
            _side_gap(P, mm, nn, 0.0 if s == 0 else math.pi, e_t, e_b, g[4], g[5], g[6])
            c0 = np.vectorize(lambda x: C.dry_gap(x, 1.0 / k, P[sk.FP_KASP], 1.0 / P[sk.FP_SIGMA], P[sk.FP_HF])[1])(g[4])
            side_c.append(c0 * 1.1)
        cs.append(side_c)
    fine = numba.typed.List([grids[0]])
    fine_c = numba.typed.List([cs[0]])
    n = a.calls
    _both_sides(P, fine, fine_c, e_t, e_b, u, 1.0 / k, 1)
    _both_sides(P, grids, cs, e_t, e_b, u, 1.0 / k, 1)
    t_fine = _best(lambda: _both_sides(P, fine, fine_c, e_t, e_b, u, 1.0 / k, n)) / n
    t_both = _best(lambda: _both_sides(P, grids, cs, e_t, e_b, u, 1.0 / k, n)) / n
    g0 = grids[0]
    jac = np.zeros((5, m + 1, ny + 1))
    work = np.zeros((6, m + 1, ny + 1))
    args = (g0[4], g0[5], g0[6], g0[7], g0[2], g0[3], P[sk.FP_ETA], u, 1.0 / k, P[sk.FP_KASP], 1.0 / P[sk.FP_SIGMA],
            P[sk.FP_HF], True, 1.0)
    C.content_jacobian(cs[0][0], *args, jac, work)
    nj = max(n // 10, 1)

    def jac_loop():
        for _ in range(nj):
            C.content_jacobian(cs[0][0], *args, jac, work)
    t_jac = _best(jac_loop) / nj * 2.0

    def skirt_cost(Pv, calls):
        w = sk.film_work(Pv)
        out = np.zeros(sk.N_OUT)
        sk.skirt_film_loads(e_t, e_b, 0.0, 0.0, u, Pv, w, out)

        def loop():
            for _ in range(calls):
                sk.skirt_film_loads(e_t, e_b, 0.0, 0.0, u, Pv, w, out)
        return _best(loop) / calls
    t_mc = skirt_cost(P, max(n // 10, 1))
    t_el = skirt_cost(Pe, max(n // 20, 1))
    P0 = P.copy()
    P0[sk.FP_DERIV] = 0.0
    t_mc0 = skirt_cost(P0, max(n // 10, 1))
    print("cost per call (both sides; best of 5 passes):")
    print(f"  content_rates, fine half grids:           {t_fine * 1e6:8.2f} us")
    print(f"  content_rates, fine + Richardson grids:   {t_both * 1e6:8.2f} us")
    print(f"  content_jacobian, fine half grids:        {t_jac * 1e6:8.2f} us (Python-called, 2 sides)")
    print(f"  skirt_film_loads, mass-conserving rigid:  {t_mc * 1e6:8.2f} us  (content fine+coarse / this = "
          f"{t_both / t_mc:.3f})")
    print(f"  skirt_film_loads, mass-conserving rigid, no damping derivatives: {t_mc0 * 1e6:8.2f} us  (ratio "
          f"{t_both / t_mc0:.3f})")
    print(f"  skirt_film_loads, mass-conserving elastic (quasi-static, warm): {t_el * 1e6:8.2f} us  (ratio "
          f"{t_both / t_el:.3f})")

    # ---- stiffness ---------------------------------------------------------------------------
    print(f"stiffness of d(dc/dt)/dc at k = {k:.3g} Pa/m, uniform full film (p = 0.05 k h), u = {u} m/s:")
    print("   h (um) | grid      | max|eig| (1/s) | Gershgorin | k h^3/(12 eta)(4/dx^2+4/dy^2) | Heun dt_max (s) "
          "| Heun |R| - 1 at 1e-5 s | max |Im|")
    for h in (1e-6, 2e-6, 5e-6, 10e-6, 20e-6, 30e-6, 40e-6, 60e-6):
        for mm, nn in ((m, ny), (m // 2, ny // 2)):
            hr = h * 0.95
            hrn = np.full((mm + 1, nn + 1), hr)
            c = np.full(hrn.shape, sk._floored(h, P[sk.FP_HF]))
            ev, g, lam, dx, dy = _spectrum(P, mm, nn, hrn, c, u, k)
            est = k * h**3 / (12.0 * P[sk.FP_ETA]) * (4.0 / dx**2 + 4.0 / dy**2)
            im = float(np.max(np.abs(ev.imag)))
            print(f"  {h * 1e6:7.1f} | {2 * mm:2d} x {nn:2d}   | {lam:14.4g} | {g:10.4g} | {est:29.4g} | "
                  f"{_heun_dt_max(ev):15.3g} | {_heun_amp(ev, 1e-5) - 1.0:22.3g} | {im:.3g}")
    # a loaded skirt: the quasi-static elastic solution's gap as the content (full where it carries pressure)
    res = sk.skirt_film(base.with_values({"lube.skirt": "elastic"}), e_t, e_b, 0.0, 0.0, u, richardson=False)
    print(f"loaded state (quasi-static elastic solution at e_t = e_b = {e_t * 1e6:.1f} um, u = {u} m/s): "
          f"F_lat = {res.loads['F_lat']:.1f} N, film {res.h.min() * 1e6:.2f} .. {res.h.max() * 1e6:.2f} um")
    for s in range(2):
        g = _grid(P, m, ny)
        _side_gap(P, m, ny, 0.0 if s == 0 else math.pi, e_t, e_b, g[4], g[5], g[6])
        hq = res.h[s, :m + 1]
        pq = res.pressure[s, :m + 1]
        # the content of that solution: full (h_eff of the deformed gap) where p > 0, else the dry gap's
        c = np.array([[sk._floored(hq[i, j], P[sk.FP_HF]) if pq[i, j] > 0.0 else
                       C.dry_gap(g[4][i, j], 1.0 / k, P[sk.FP_KASP], 1.0 / P[sk.FP_SIGMA], P[sk.FP_HF])[1]
                       for j in range(ny + 1)] for i in range(m + 1)])
        ev, gb, lam, dx, dy = _spectrum(P, m, ny, g[4], c, u, k, g[5], g[6])
        print(f"  side {sk.SIDES[s]:3s}: max|eig| {lam:.4g} 1/s (Gershgorin {gb:.4g}), Heun dt_max {_heun_dt_max(ev):.3g} s, "
              f"|R| - 1 at 1e-5 s {_heun_amp(ev, 1e-5) - 1.0:.3g}; h {hq.min() * 1e6:.2f} .. {hq.max() * 1e6:.2f} um, "
              f"{int((pq[1:, 1:-1] > 0).sum())} of {m * (ny - 1)} unknown nodes full")
    heun_demo(P, k, u)
    return 0


def heun_demo(P, k, u, dt=1e-5, nsteps=300, seed=1):
    """Heun (the wet stepper's explicit rule for the fill states) on the content states of both sides'
    fine half grids at frozen skirt states: the growth of a 1e-12 m perturbation over ``nsteps`` steps."""
    m, ny = int(P[sk.FP_NC]) // 2, int(P[sk.FP_NY])
    cl = P[sk.FP_C]
    rng = np.random.default_rng(seed)
    print(f"Heun at dt = {dt:g} s, {nsteps} steps, frozen skirt (e_t = e_b), u = {u} m/s, film just full (c = 1.02 c_0):")
    for e in (0.5 * cl, 1.0 * cl, 1.5 * cl, 2.0 * cl):
        grids = numba.typed.List([_grid(P, m, ny)])
        g = grids[0]
        hs = []
        for s in range(2):
            _side_gap(P, m, ny, 0.0 if s == 0 else math.pi, e, e, g[4], g[5], g[6])
            hs.append(g[4].copy())
        growth = []
        for s in range(2):
            hrn = hs[s]
            _side_gap(P, m, ny, 0.0 if s == 0 else math.pi, e, e, g[4], g[5], g[6])
            c0 = np.vectorize(lambda x: C.dry_gap(x, 1.0 / k, P[sk.FP_KASP], 1.0 / P[sk.FP_SIGMA], P[sk.FP_HF])[1])(hrn)
            args = (g[4], g[5], g[6], g[7], g[2], g[3], P[sk.FP_ETA], u, 1.0 / k, P[sk.FP_KASP],
                    1.0 / P[sk.FP_SIGMA], P[sk.FP_HF], True, 1.0, g[8], g[9], g[10], g[11], g[12])
            out = np.zeros(C.N_CONTENT_OUT)

            def rate(c):
                dc = np.zeros_like(c)
                C.content_rates(c, *args, dc, out)
                return dc
            unk = C.unknown_index(hrn.shape, True) >= 0
            ca = 1.02 * c0
            cb = ca + np.where(unk, 1e-12 * rng.standard_normal(ca.shape), 0.0)
            d0 = np.max(np.abs(cb - ca)[unk])
            with np.errstate(all="ignore"):
                for _ in range(nsteps):
                    for c in (ca, cb):
                        k1 = rate(c)
                        k2 = rate(c + dt * k1)
                        c += 0.5 * dt * (k1 + k2)
                d1 = np.max(np.abs(cb - ca)[unk])
            growth.append(d1 / d0 if np.isfinite(d1) else math.inf)
        print(f"  e = {e * 1e6:5.1f} um: TS film {hs[0].min() * 1e6:.1f} .. {hs[0].max() * 1e6:.1f} um, growth {growth[0]:.4g}; "
              f"ATS film {hs[1].min() * 1e6:.1f} .. {hs[1].max() * 1e6:.1f} um, growth {growth[1]:.4g}")


if __name__ == "__main__":
    sys.exit(main())
