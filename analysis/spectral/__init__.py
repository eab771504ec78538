"""Time-frequency analysis: the complex-Morlet wavelet transform and the energy-wavelet cloud.

:mod:`.wavelet` holds the continuous wavelet transform (PyWavelets) with its frequency axis
and an anti-aliased resampler; :mod:`.cloud` maps the scalogram of the pendulum's relative
angle of a 3-DOF run onto the model's energy, for the frequency-energy plot over the NNM
backbones (docs/model.md s.7, paper Fig. 20); :mod:`.fep` is that frequency-energy study: the
grounded pendulum's NNM backbones per ``k_t`` (computed with :mod:`pistones.nnm`) and the
cloud of one 3-DOF run (:func:`fep_study`). Loaded on first use.
"""
from __future__ import annotations

from pistones.analysis._lazy import lazy_exports

#: public name -> module that defines it (relative to this package)
_LAZY = {
    **dict.fromkeys(["CWTResult", "frequency_grid", "morlet_cwt", "resample_uniform"], ".wavelet"),
    **dict.fromkeys(["EnergyWaveletCloud", "energy_wavelet_cloud", "ENERGY_LABEL"], ".cloud"),
    **dict.fromkeys(["FepResult", "grounded_backbones", "fep_study"], ".fep"),
}

__all__ = [*_LAZY]


__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
