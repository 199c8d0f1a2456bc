"""Strongly focused spectral peaks -> cosine waves (section 3, step 6).

A peak whose area is at most about one frequency bin across cannot be told apart from
a pure sinusoid on an example this small, and rendering it as a Gabor noise would need
a kernel wider than the example. Such peaks become :class:`CosineWave` terms.

They are found on the *raw* periodogram, before smoothing (smoothing would spread them
into blobs several bins wide). A line is a bin that is the maximum of its 3 x 3
neighbourhood and stands out of the ring of bins around it (the 7 x 7 square less the
3 x 3 one) in two ways:

- it exceeds ``LINE_RATIO`` (25) times the ring's mean: a bin of a smooth (noise)
  spectrum does so with probability ``exp(-25) ~ 1e-11``;
- it exceeds ``RING_MAX_RATIO`` (4) times the ring's largest bin: a bright bin on a
  thin ridge of the spectrum (streaks in the image) has bright ring neighbours along the
  ridge, a cosine has none.

Its line area is the 3 x 3 block around it (a radius of one bin: an off-grid frequency
spreads over up to 2 x 2 bins), with the ring's mean as the background.

Amplitude, frequency and phase
------------------------------
For ``x = A cos(2 pi f.X + phi)`` sampled at the pixel corners ``X = (col, row)`` of an
``H x W`` example with ``f`` on a bin, numpy's DFT gives ``F[f] = A H W / 2 e^{i phi}``.

- The amplitude comes from the area's energy above the background,
  ``sum(|F|^2 - bg) = (A H W / 2)^2``, which stays right when an off-grid frequency
  leaks into neighbouring bins.
- The frequency is the energy-weighted centroid of the area (sub-bin accurate).
- The phase comes from the peak bin ``b``, corrected for the off-bin offset
  ``d = f - f_b`` (the DFT of ``e^{2 pi i f n}`` over ``n = 0..N-1`` has phase
  ``pi d (N - 1)`` at bin ``b``) and moved from pixel corners to pixel centres: the
  evaluator samples ``X = (col + 0.5, row + 0.5)``, so ``phase = phi - 2 pi f.(0.5, 0.5)``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from mi_gabor.descriptor import CosineWave
from mi_gabor.measure import Periodogram, mirror

from .power_spectrum import local_background

#: A line bin is at least this many times the mean power of the ring around it.
LINE_RATIO = 25.0
#: ... and this many times the ring's brightest bin.
RING_MAX_RATIO = 4.0
#: Smallest cosine kept, as a fraction of the channel's variance (A^2 / 2 / var).
MIN_COSINE_FRACTION = 0.005


def find_cosines(
    spectrum: Periodogram,
    *,
    max_cosines: int = 8,
    ratio: float = LINE_RATIO,
    min_fraction: float = MIN_COSINE_FRACTION,
) -> tuple[list[CosineWave], np.ndarray]:
    """Cosine waves of one channel and the bins they occupy.

    Parameters
    ----------
    spectrum : Periodogram
        Raw periodogram of the channel (:func:`mi_gabor.measure.periodogram`).
    max_cosines : int
        Keep at most this many, the strongest.
    ratio : float
        Line threshold over the ring's mean power (see the module notes).
    min_fraction : float
        Ignore lines holding less than this fraction of the channel's variance.

    Returns
    -------
    cosines : list of CosineWave
        Strongest first; each stands for itself and its mirror at ``-f``.
    line_mask : ndarray of bool, shape (H, W)
        Bins of the kept cosines and of their mirrors (to be replaced by the background
        before smoothing).
    """
    power = spectrum.power
    h, w = power.shape
    cy, cx = h // 2, w // 2
    ring = np.ones((7, 7), bool)
    ring[2:5, 2:5] = False
    ring_mean = ndimage.correlate(power, ring / ring.sum(), mode="wrap")
    ring_max = ndimage.maximum_filter(power, footprint=ring, mode="wrap")
    peaks = (
        (power == ndimage.maximum_filter(power, size=3, mode="wrap"))
        & (power > ratio * ring_mean)
        & (power > RING_MAX_RATIO * ring_max)
    )
    peaks[cy, cx] = False
    variance = power.mean()
    candidates = []
    for r, c in zip(*np.nonzero(peaks)):
        fy, fx = spectrum.fy[r], spectrum.fx[c]
        # One of each mirrored pair (fy > 0, or fy == 0 and fx > 0); bins on an even
        # size's Nyquist row or column are their own mirror, not a cosine of this form.
        if fy < 0 or (fy == 0 and fx <= 0) or (h % 2 == 0 and r == 0) or (
            w % 2 == 0 and c == 0
        ):
            continue
        rows = (r + np.arange(-1, 2)) % h
        cols = (c + np.arange(-1, 2)) % w
        block = power[np.ix_(rows, cols)]
        excess = np.clip(block - ring_mean[r, c], 0.0, None)
        energy = excess.sum() / (h * w)  # this half's share of the variance
        if variance <= 0 or 2.0 * energy < min_fraction * variance:
            continue
        area = np.zeros((h, w), bool)
        area[np.ix_(rows, cols)] = True
        full = np.zeros((h, w))
        full[np.ix_(rows, cols)] = excess
        candidates.append((energy, area, full))
    candidates.sort(key=lambda c: -c[0])
    cosines: list[CosineWave] = []
    line_mask = np.zeros((h, w), bool)
    for energy, area, excess in candidates[:max_cosines]:
        cosines.append(_cosine(spectrum, energy, area, excess))
        line_mask |= area | mirror(area)
    return cosines, line_mask


def _cosine(spectrum: Periodogram, energy: float, area: np.ndarray, excess: np.ndarray):
    h, w = area.shape
    rows, cols = np.nonzero(area)
    weights = excess[rows, cols]
    if weights.sum() <= 0:
        weights = np.ones_like(weights)
    fx = float(np.average(spectrum.fx[cols], weights=weights))
    fy = float(np.average(spectrum.fy[rows], weights=weights))
    # One half holds A^2 / 4 of the variance (the cosine's A^2 / 2 is split over +-f).
    amplitude = 2.0 * math.sqrt(energy)
    peak = np.argmax(weights)
    r, c = rows[peak], cols[peak]
    dx, dy = fx - spectrum.fx[c], fy - spectrum.fy[r]
    z = complex(spectrum.fourier[r, c])
    phi = math.atan2(z.imag, z.real) - math.pi * (dx * (w - 1) + dy * (h - 1))
    phase = phi - math.pi * (fx + fy)  # 2 pi f . (0.5, 0.5): pixel corners -> centres
    phase = (phase + math.pi) % (2.0 * math.pi) - math.pi
    return CosineWave(amplitude=amplitude, frequency=(fx, fy), phase=phase)


def remove_lines(power: np.ndarray, line_mask: np.ndarray) -> np.ndarray:
    """The periodogram with the line bins replaced by the local background.

    Parameters
    ----------
    power : ndarray, shape (H, W)
    line_mask : ndarray of bool, shape (H, W)
    """
    if not line_mask.any():
        return np.asarray(power, dtype=np.float64)
    out = np.array(power, dtype=np.float64)
    out[line_mask] = local_background(power)[line_mask]
    return out
