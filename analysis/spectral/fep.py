"""Frequency-energy plot of the grounded pendulum with the 3-DOF run's energy-wavelet cloud (paper Fig. 20).

Backbones: NNM continuation (:mod:`pistones.nnm`) of the grounded pendulum (docs/model.md
s.7), one per ``k_t``; the ``k_t = 0`` branch stops at 99 % of the separatrix energy
``2 m_t g L_t``, where its period grows without bound. Cloud: the continuous wavelet
transform of the pendulum's relative angle in a 3-DOF run, each cell placed at the run's
model energy (:mod:`.cloud`).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from pistones.models.params import Params


@dataclass
class FepResult:
    """Backbones and (optionally) the cloud of one frequency-energy study.

    Attributes
    ----------
    branches : list of Branch
        One backbone per ``k_t``, in the order asked.
    k_t : list of float
        Cubic stiffness of each backbone (Nm/rad^3).
    cloud : EnergyWaveletCloud or None
    params : Params
        The parameter set of the cloud run (``engine.rpm``, ``run.cycles`` as used).
    timing_s : dict
        Wall time of the continuation (``nnm``) and the simulation (``simulate``), s.
    """

    branches: list
    k_t: list
    cloud: Any
    params: Params
    timing_s: dict = field(default_factory=dict)

    @property
    def labels(self) -> list[str]:
        """Legend labels of the backbones."""
        return [f"k_t = {kt:g} Nm/rad^3" for kt in self.k_t]

    def cloud_dataset(self):
        """The cloud as an xarray Dataset (energy over time, CWT amplitude over frequency x time)."""
        import xarray as xr

        from pistones.analysis.spectral.cloud import ENERGY_LABEL

        c = self.cloud
        return xr.Dataset(
            {"energy": ("time", c.energy, {"units": "J", "long_name": ENERGY_LABEL}),
             "amplitude": (("frequency", "time"), c.amplitude, {"units": "rad", "long_name": f"CWT amplitude of {c.signal}"}),
             "inside_coi": (("frequency", "time"), c.inside_coi.astype(np.int8))},
            coords={"time": ("time", c.time, {"units": "s"}), "frequency": ("frequency", c.frequency_hz, {"units": "Hz"})},
            attrs={"wavelet": c.cwt.wavelet, "rpm": self.params.engine.rpm, "cycles": self.params.run.cycles})

    def summary(self) -> dict:
        """JSON-ready summary: each backbone's, and the cloud's energy range and strongest cell."""
        doc: dict[str, Any] = {"backbones": [dict(b.summary(), k_t=kt) for b, kt in zip(self.branches, self.k_t)],
                               "timing_s": dict(self.timing_s)}
        if self.cloud is not None:
            from pistones.analysis.spectral.cloud import ENERGY_LABEL

            c, p = self.cloud, self.params
            amp = np.where(c.inside_coi, c.amplitude, -np.inf)
            i, j = np.unravel_index(np.argmax(amp), amp.shape)
            doc["cloud"] = {"energy_label": ENERGY_LABEL, "rpm": p.engine.rpm, "cycles": p.run.cycles,
                            "nes": {"mass_ratio": p.nes.mass_ratio, "k_t": p.nes.k_t, "c_t": p.nes.c_t},
                            "energy_range_J": [float(c.energy.min()), float(c.energy.max())],
                            "peak": {"frequency_hz": float(c.frequency_hz[i]), "energy_J": float(c.energy[j]),
                                     "amplitude_rad": float(c.amplitude[i, j])},
                            "wavelet": c.cwt.wavelet,
                            "lowest_backbone_hz": lowest_backbone_hz(self.branches),
                            "edge_free_min_hz": float(c.frequency_hz[c.inside_coi.any(axis=1)].min())
                            if c.inside_coi.any() else None}
        return doc


def grounded_backbones(params: Params, k_t: list[float], energy_min: float, energy_max: float, *,
                       progress: bool = False) -> list:
    """NNM backbones of the grounded pendulum, one per ``k_t`` (Nm/rad^3), energies in J (``progress``: a bar each)."""
    from pistones.analysis.progress import energy_progress

    from pistones.nnm.backbone import DEFAULT_STEP, compute_branch
    from pistones.nnm.shooting import ShootingOptions
    from pistones.nnm.systems import GroundedPendulum

    out = []
    for kt in k_t:
        system = GroundedPendulum(params.with_values({"nes.k_t": kt}, source="pistones fep --backbone-kt"))
        e_top = min(energy_max, 0.99 * system.separatrix_energy)
        with energy_progress(energy_min, e_top, f"fep backbone k_t = {kt:g}", enabled=progress) as on_point:
            out.append(compute_branch(system, energy_min=energy_min, energy_max=e_top, options=ShootingOptions(rtol=1e-9),
                                      step=replace(DEFAULT_STEP, max_relative_step=0.5, tol=1e-9), on_point=on_point))
    return out


#: Morlet bandwidth and centre of the cloud's CWT (PyWavelets ``cmorB-C``)
BANDWIDTH, CENTER = 1.5, 1.0
#: the record spans this many cone-of-influence half-widths at the lowest backbone frequency,
#: so cells there are edge-free over the middle third of the record
COI_SPANS = 3.0
#: at most this many cycles for the automatic record
MAX_AUTO_CYCLES = 400


def lowest_backbone_hz(branches) -> float:
    """The lowest frequency (Hz) any backbone reaches."""
    return float(min(np.nanmin(b.frequency_hz) for b in branches if b.n_points))


def record_cycles(params: Params, f_low_hz: float, *, skip_cycles: int = 1) -> int:
    """Cycles of the cloud run so the CWT has edge-free cells down to ``f_low_hz``.

    The complex Morlet's cone of influence at frequency ``f`` is ``sqrt(B) C / f`` seconds
    from either end of the record; the record (after the ``skip_cycles`` transient) is made
    ``COI_SPANS`` of those long at ``f_low_hz``.
    """
    coi = math.sqrt(BANDWIDTH) * CENTER / f_low_hz
    t_cycle = 4.0 * math.pi / params.engine.omega
    return min(MAX_AUTO_CYCLES, skip_cycles + max(1, math.ceil(COI_SPANS * coi / t_cycle)))


def fep_study(params: Params, k_t: list[float], energy_min: float, energy_max: float, *, cloud: bool = True,
              f_min: float = 1.0, f_max: float = 60.0, n_freq: int = 96, auto_cycles: bool = False,
              progress: bool = False) -> FepResult:
    """Backbones for each ``k_t`` and, with ``cloud``, the 3-DOF run's energy-wavelet cloud.

    The cloud run uses ``params`` as given (``engine.rpm``, ``run.cycles``, the ``nes`` design);
    with ``auto_cycles`` its length comes from :func:`record_cycles` at the lowest backbone
    frequency instead (so the cloud covers the backbones' band). Frequencies ``f_min..f_max``
    (Hz) on ``n_freq`` scales.
    """
    t0 = time.perf_counter()
    branches = grounded_backbones(params, k_t, energy_min, energy_max, progress=progress)
    timing = {"nnm": time.perf_counter() - t0}
    wcloud = None
    if cloud and auto_cycles:
        n = record_cycles(params, lowest_backbone_hz(branches))
        params = params.with_values({"run.cycles": n}, source="fep: record from the lowest backbone frequency")
    if cloud:
        from pistones.analysis.backends.simulate import simulate
        from pistones.analysis.spectral.cloud import energy_wavelet_cloud

        t1 = time.perf_counter()
        res = simulate(params, nes=True, store="all")
        if not res.success:
            raise RuntimeError(f"3-DOF run failed: {res.message}")
        timing["simulate"] = time.perf_counter() - t1
        wcloud = energy_wavelet_cloud(res.history, params, f_min=f_min, f_max=f_max, n_freq=n_freq,
                                      bandwidth=BANDWIDTH, center=CENTER)
    return FepResult(branches, list(k_t), wcloud, params, timing)
