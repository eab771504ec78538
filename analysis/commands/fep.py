"""``pistones fep``: the paper's Fig. 20, grounded-pendulum backbones over the energy-wavelet cloud.

Backbones: the grounded pendulum (SPEC s.7) at ``nes.mass_ratio`` (default 12.5 %) for each
``--backbone-kt`` value (default 0, 20, 40, 60, 80, 100 Nm/rad^3). Cloud: the 3-DOF direct-ODE response
at ``--rpm`` (default 3500) with the ``nes`` group's design (default 12.5 %, k_t 80, c_t 0.02)
over ``--cycles`` cycles (first cycle skipped as transient), complex-Morlet CWT of
``gamma - beta`` (:mod:`pistones.analysis.wavelet`), cells placed at the exact model energy.

Writes ``DIR/fig20_fep.png``, ``DIR/fep_backbones.png``, ``DIR/backbone_kt<K>.csv`` per
backbone, ``DIR/cloud.nc`` (energy, frequency, amplitude, cone-of-influence mask) and
``DIR/fep.json`` (settings, per-backbone summaries, where the cloud's amplitude peaks).
"""
from __future__ import annotations

import math

DEFAULT_KT = "0,20,40,60,80,100"


def register(subparsers) -> None:
    from ._common import add_param_args

    p = subparsers.add_parser("fep", help="paper Fig. 20: grounded-pendulum FEP and energy-wavelet cloud",
                              description=__doc__.splitlines()[0])
    add_param_args(p, nes=False, run=False)
    p.add_argument("--backbone-kt", default=DEFAULT_KT, metavar="K1,K2,...",
                   help=f"k_t of the backbones, Nm/rad^3 (default {DEFAULT_KT})")
    p.add_argument("--rpm", type=float, default=3500.0, help="engine speed of the cloud run (default 3500)")
    p.add_argument("--cycles", type=int, default=4, help="engine cycles of the cloud run (default 4; the first is skipped)")
    p.add_argument("--energy-range", default="1e-7:1", metavar="EMIN:EMAX", help="backbone energy range in J (default 1e-7:1)")
    p.add_argument("--f-max", type=float, default=150.0, help="highest CWT frequency, Hz (default 150)")
    p.add_argument("--f-min", type=float, default=1.0, help="lowest CWT frequency, Hz (default 1)")
    p.add_argument("--n-freq", type=int, default=150, help="CWT frequencies, log-spaced (default 150)")
    p.add_argument("--no-cloud", action="store_true", help="backbones only (no 3-DOF run)")
    p.add_argument("--out", required=True, metavar="DIR")
    p.set_defaults(func=run)


def _kt_list(text):
    from pistones.analysis.cli import UsageError

    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise UsageError(f"--backbone-kt {text!r}: expected comma-separated numbers") from None
    if not vals or any(not math.isfinite(v) or v < 0 for v in vals):
        raise UsageError(f"--backbone-kt {text!r}: need finite values >= 0")
    return vals


def run(args) -> int:
    import time
    from dataclasses import replace
    from pathlib import Path

    import numpy as np

    from pistones.analysis.cli import UsageError

    from ._common import params_from_args
    from .nnm import parse_energy_range

    kts = _kt_list(args.backbone_kt)
    e_min, e_max = parse_energy_range(args.energy_range)
    if args.cycles < 2:
        raise UsageError("--cycles must be >= 2 (the first cycle is skipped)")
    if not 0 < args.f_min < args.f_max:
        raise UsageError("need 0 < --f-min < --f-max")
    if not 8 <= args.n_freq <= 4096:
        raise UsageError(f"--n-freq {args.n_freq}: must lie in 8..4096")
    base = params_from_args(args)
    cloud_params = base.with_values({"engine.rpm": args.rpm, "run.cycles": args.cycles}, source="pistones fep")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    from pistones.analysis.fep_plots import plot_branches, plot_fep_with_cloud
    from pistones.analysis.io import save_figure, write_json, write_netcdf
    from pistones.nnm.backbone import DEFAULT_STEP, compute_branch
    from pistones.nnm.shooting import ShootingOptions
    from pistones.nnm.systems import GroundedPendulum

    t0 = time.perf_counter()
    branches, labels = [], []
    for kt in kts:
        system = GroundedPendulum(base.with_values({"nes.k_t": kt}, source="pistones fep --backbone-kt"))
        # the k_t = 0 pendulum cannot hold more than 2 m g L: its branch ends at the separatrix,
        # where the period grows without bound; stop at 99 % of it
        b = compute_branch(system, energy_min=e_min, energy_max=min(e_max, 0.99 * system.separatrix_energy), options=ShootingOptions(rtol=1e-9),
                           step=replace(DEFAULT_STEP, max_relative_step=0.5, tol=1e-9))
        b.to_csv(out / f"backbone_kt{kt:g}.csv")
        branches.append(b)
        labels.append(f"k_t = {kt:g} Nm/rad^3")
    t_nnm = time.perf_counter() - t0
    title = f"grounded pendulum, epsilon = {base.nes.mass_ratio:g} %, L_t = {base.nes.length:g} m"
    save_figure(out / "fep_backbones.png", plot_branches(branches, labels=labels, title=title,
                                                         energy_label="grounded-pendulum energy m_t g L_t (1 - cos g) + k_t g^4/4 + KE"))
    doc = {"backbones": [dict(b.summary(), k_t=kt) for b, kt in zip(branches, kts)], "timing_s": {"nnm": t_nnm}}
    if not args.no_cloud:
        from pistones.analysis.simulate import simulate
        from pistones.nnm.cloud import ENERGY_LABEL, energy_wavelet_cloud

        t1 = time.perf_counter()
        res = simulate(cloud_params, nes=True, store="all")
        if not res.success:
            raise RuntimeError(f"3-DOF run failed: {res.message}")
        t_sim = time.perf_counter() - t1
        cloud = energy_wavelet_cloud(res.history, cloud_params, f_min=args.f_min, f_max=args.f_max, n_freq=args.n_freq)
        fig = plot_fep_with_cloud(branches, cloud, labels=labels, f_max=args.f_max,
                                  title=f"Fig. 20: {title}; cloud at {args.rpm:g} rpm, k_t {base.nes.k_t:g}, "
                                        f"c_t {base.nes.c_t:g}")
        save_figure(out / "fig20_fep.png", fig)
        import xarray as xr

        ds = xr.Dataset(
            {"energy": ("time", cloud.energy, {"units": "J", "long_name": ENERGY_LABEL}),
             "amplitude": (("frequency", "time"), cloud.amplitude, {"units": "rad", "long_name": f"CWT amplitude of {cloud.signal}"}),
             "inside_coi": (("frequency", "time"), cloud.inside_coi.astype(np.int8))},
            coords={"time": ("time", cloud.time, {"units": "s"}), "frequency": ("frequency", cloud.frequency_hz, {"units": "Hz"})},
            attrs={"wavelet": cloud.cwt.wavelet, "rpm": args.rpm, "cycles": args.cycles})
        write_netcdf(out / "cloud.nc", ds)
        amp = np.where(cloud.inside_coi, cloud.amplitude, -np.inf)
        i, j = np.unravel_index(np.argmax(amp), amp.shape)
        doc["cloud"] = {"energy_label": ENERGY_LABEL, "rpm": args.rpm, "cycles": args.cycles,
                        "nes": {"mass_ratio": base.nes.mass_ratio, "k_t": base.nes.k_t, "c_t": base.nes.c_t},
                        "energy_range_J": [float(cloud.energy.min()), float(cloud.energy.max())],
                        "peak": {"frequency_hz": float(cloud.frequency_hz[i]), "energy_J": float(cloud.energy[j]),
                                 "amplitude_rad": float(cloud.amplitude[i, j])},
                        "wavelet": cloud.cwt.wavelet}
        doc["timing_s"].update(simulate=t_sim)
    write_json(out / "fep.json", doc)
    print(f"fep: {len(branches)} backbones in {t_nnm:.1f} s"
          + ("" if args.no_cloud else f", cloud peak {doc['cloud']['peak']['frequency_hz']:.3g} Hz at "
             f"{doc['cloud']['peak']['energy_J']:.3g} J") + f" -> {out}")
    return 0
