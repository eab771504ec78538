"""``pistones fep``: the paper's Fig. 20, grounded-pendulum backbones over the energy-wavelet cloud.

Backbones: the grounded pendulum (docs/model.md s.7) at ``nes.mass_ratio`` (default 12.5 %) for each
``--backbone-kt`` value (default 0, 20, 40, 60, 80, 100 Nm/rad^3). Cloud: the 3-DOF direct-ODE response
at ``--rpm`` (default 3500) with the ``nes`` group's design (default 12.5 %, k_t 80, c_t 0.02)
over ``--cycles`` cycles (first cycle skipped as transient), complex-Morlet CWT of
``gamma - beta`` (:mod:`pistones.analysis.spectral.wavelet`), cells placed at the exact model energy.

Writes ``DIR/fig20_fep.png``, ``DIR/fep_backbones.png``, ``DIR/backbone_kt<K>.csv`` per
backbone, ``DIR/cloud.nc`` (energy, frequency, amplitude, cone-of-influence mask) and
``DIR/fep.json`` (settings, per-backbone summaries, where the cloud's amplitude peaks).
"""
from __future__ import annotations

import math

#: the grounded pendulum's energy (γ the pendulum angle, g gravity), the backbones' energy axis
GROUNDED_ENERGY = "grounded-pendulum energy m_t g L_t (1 - cos γ) + k_t γ^4/4 + KE"
DEFAULT_KT = "0,20,40,60,80,100"


def register(subparsers) -> None:
    """Add the ``fep`` sub-command and its options to ``subparsers`` (sets ``func`` to :func:`run`)."""
    from pistones.analysis.cli.common import add_param_args

    p = subparsers.add_parser("fep", help="paper Fig. 20: grounded-pendulum FEP and energy-wavelet cloud",
                              description=__doc__.splitlines()[0])
    add_param_args(p, nes=False, run=False)
    p.add_argument("--backbone-kt", default=DEFAULT_KT, metavar="K1,K2,...",
                   help=f"k_t of the backbones, Nm/rad^3 (default {DEFAULT_KT})")
    p.add_argument("--rpm", type=float, default=3500.0, help="engine speed of the cloud run (default 3500)")
    p.add_argument("--cycles", type=int, default=None,
                   help="engine cycles of the cloud run (the first is skipped); default: long enough that the "
                        "wavelet's cone of influence leaves edge-free cells at the lowest backbone frequency")
    p.add_argument("--energy-range", default="1e-7:1", metavar="EMIN:EMAX", help="backbone energy range in J (default 1e-7:1)")
    p.add_argument("--f-max", type=float, default=150.0, help="highest CWT frequency, Hz (default 150)")
    p.add_argument("--f-min", type=float, default=1.0, help="lowest CWT frequency, Hz (default 1)")
    p.add_argument("--n-freq", type=int, default=150, help="CWT frequencies, log-spaced (default 150)")
    p.add_argument("--no-cloud", action="store_true", help="backbones only (no 3-DOF run)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output directory: fig20_fep.png, fep_backbones.png, backbone_kt<K>.csv, cloud.nc, fep.json")
    p.set_defaults(func=run)


def _kt_list(text):
    from pistones.analysis.errors import UsageError

    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise UsageError(f"--backbone-kt {text!r}: expected comma-separated numbers") from None
    if not vals or any(not math.isfinite(v) or v < 0 for v in vals):
        raise UsageError(f"--backbone-kt {text!r}: need finite values >= 0")
    return vals


def run(args) -> int:
    """Run ``pistones fep``: the grounded-pendulum frequency-energy plot with the energy-wavelet cloud (paper Fig. 20).

    Returns the exit status: 0. Bad input raises ParameterError or UsageError (exit 2).
    """
    from pathlib import Path

    from pistones.analysis.errors import UsageError

    from pistones.analysis.cli.common import params_from_args
    from pistones.analysis.cli.nnm import parse_energy_range

    kts = _kt_list(args.backbone_kt)
    e_min, e_max = parse_energy_range(args.energy_range)
    if args.cycles is not None and args.cycles < 2:
        raise UsageError("--cycles must be >= 2 (the first cycle is skipped)")
    if not 0 < args.f_min < args.f_max:
        raise UsageError("need 0 < --f-min < --f-max")
    if not 8 <= args.n_freq <= 4096:
        raise UsageError(f"--n-freq {args.n_freq}: must lie in 8..4096")
    base = params_from_args(args, statistics=False)
    cloud_params = base.with_values({"engine.rpm": args.rpm, "run.cycles": args.cycles or 2}, source="pistones fep")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    from pistones.analysis.io import save_figure, write_json, write_netcdf, write_text
    from pistones.analysis.plots.fep import plot_branches, plot_fep_with_cloud
    from pistones.analysis.spectral.fep import fep_study

    res = fep_study(cloud_params, kts, e_min, e_max, cloud=not args.no_cloud, f_min=args.f_min, f_max=args.f_max,
                    n_freq=args.n_freq, auto_cycles=args.cycles is None, progress=True)
    for b, kt in zip(res.branches, kts):
        write_text(out / f"backbone_kt{kt:g}.csv", b.csv_text())
    title = f"grounded pendulum, epsilon = {base.nes.mass_ratio:g} %, L_t = {base.nes.length:g} m"
    save_figure(out / "fep_backbones.png", plot_branches(res.branches, labels=res.labels, title=title,
                                                         energy_label=GROUNDED_ENERGY))
    if res.cloud is not None:
        fig = plot_fep_with_cloud(res.branches, res.cloud, labels=res.labels, f_max=args.f_max,
                                  title=f"Fig. 20: {title}; cloud at {args.rpm:g} rpm, k_t {base.nes.k_t:g}, "
                                        f"c_t {base.nes.c_t:g}")
        save_figure(out / "fig20_fep.png", fig)
        write_netcdf(out / "cloud.nc", res.cloud_dataset())
    doc = res.summary()
    write_json(out / "fep.json", doc)
    print(f"fep: {len(res.branches)} backbones in {res.timing_s['nnm']:.1f} s"
          + ("" if args.no_cloud else f", cloud peak {doc['cloud']['peak']['frequency_hz']:.3g} Hz at "
             f"{doc['cloud']['peak']['energy_J']:.3g} J") + f" -> {out}")
    return 0
