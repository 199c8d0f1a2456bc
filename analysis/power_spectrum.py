"""Robust power spectrum of a small example channel (section 3, second step).

Grid and units
--------------
All spectra here are ``fftshift``-ed arrays of the example's shape ``(H, W)``: row ``i``
holds ``fy[i]`` and column ``j`` holds ``fx[j]`` in cycles per pixel (``fx`` along image
columns, ``fy`` along rows), and the zero frequency sits at ``(H // 2, W // 2)``. Values
are the periodogram ``|F|^2 / (H W)``, an energy density: the mean of the array over the
grid is the channel's variance, and the energy in a set of bins is their sum divided by
``H W``.

Estimator
---------
The examples are 50-128 px, so the raw periodogram has too few samples to average into
Welch segments without losing most of the frequency resolution (a 50 px example would
keep 25 px segments, i.e. 0.04 cycles/pixel bins). Instead:

1. the border cross is removed by taking the periodic component (Moisan 2011) rather
   than a window, which keeps the full resolution and the example's energy;
2. the estimator noise (each bin is an exponential variable: 100 % relative error) is
   reduced by smoothing the periodogram with a small Gaussian (Daniell-type smoothing,
   ``sigma`` bins, periodic boundary): ``4 pi sigma^2`` bins are averaged, i.e. 0.19
   relative error at ``sigma = 1.5``, at the cost of widening every spectral blob by
   ``sigma`` in quadrature (a known widening, which :mod:`mi_gabor.analysis.ellipse_to_gabor`
   removes again).

A known cost of the periodic component: the smooth part it removes is driven by the
border jumps, and for a rough texture those are as large as any neighbour difference,
so the lowest few bins gain energy (white noise: about 3.5x the true level at the
first bin, 2x at the second, measured over 200 64 x 64 images). Rough textures thus
show a small bump at the zero frequency, which the analysis fits like any other.

Peaks one bin wide (cosine waves) must be taken out before smoothing, or the smoothing
turns them into wide bright blobs that would be fitted as noises; see
:mod:`mi_gabor.analysis.cosine_waves`.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from mi_gabor.measure import symmetrize

from . import reproducible as rp

#: Default smoothing of the periodogram, in frequency bins (see the module notes).
DEFAULT_SMOOTHING = 1.5


def smooth(power: np.ndarray, sigma: float = DEFAULT_SMOOTHING) -> np.ndarray:
    """Gaussian smoothing of a shifted periodogram (periodic boundary, as the DFT grid is).

    The zero-frequency bin, empty once the mean is removed, is first filled with the
    mean of its four neighbours, or the smoothing would dig a hole in the low-frequency
    peak that most textures have.

    Parameters
    ----------
    power : ndarray, shape (H, W)
    sigma : float
        Kernel standard deviation in bins, ``>= 0`` (0: no smoothing).

    Returns
    -------
    ndarray, shape (H, W)
        Point-symmetric, same total energy.
    """
    s = np.array(power, dtype=np.float64)
    h, w = s.shape
    cy, cx = h // 2, w // 2
    s[cy, cx] = 0.25 * (
        s[(cy - 1) % h, cx] + s[(cy + 1) % h, cx] + s[cy, (cx - 1) % w] + s[cy, (cx + 1) % w]
    )
    if sigma > 0:
        s = rp.gaussian_filter(s, sigma, mode="wrap")
    return symmetrize(s)


def relative_error(sigma: float = DEFAULT_SMOOTHING) -> float:
    """Relative standard deviation of a smoothed periodogram bin: ``1 / (2 sqrt(pi) sigma)``.

    Each raw bin is exponential (standard deviation = mean); a Gaussian kernel of
    ``sigma`` bins has ``sum k^2 = 1 / (4 pi sigma^2)``. 0.19 at ``sigma = 1.5``.
    """
    return 1.0 / (2.0 * np.sqrt(np.pi) * max(sigma, 0.5 / np.sqrt(np.pi)))


def local_background(power: np.ndarray, size: int = 7) -> np.ndarray:
    """Robust local mean of a raw periodogram: the running median over ``size x size``
    bins divided by ``ln 2`` (each bin of a periodogram is exponentially distributed
    about the local mean, and the median of an exponential is ``ln 2`` times its mean).

    A peak a few bins wide does not move the median, which is what makes this the
    reference for finding such peaks.
    """
    med = ndimage.median_filter(np.asarray(power, dtype=np.float64), size=size, mode="wrap")
    return symmetrize(med / math.log(2.0))


