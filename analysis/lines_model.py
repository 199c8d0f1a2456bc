"""The closed-form power spectrum of a lines layer (:mod:`mi_gabor.kinds.lines`).

The layer is ``w (P(g) - E[P])`` with ``g`` a unit-variance field of Gabor noises. Its
autocovariance at lag ``tau`` is Mehler's series ``w^2 sum_n b_n^2 rho(tau)^n``
(:func:`mi_gabor.kinds.lines.profile_covariance`) of the field's correlation ``rho``,
which is the inverse transform of the field's closed-form spectrum
(:class:`.spectral_model.SpectralGrid`, aliases included) on the grid's torus; the terms
beyond the series' order go to lag 0 (white: at the pixel scale ``rho^n`` is a spike
there). Its transform is the spectrum: ``w^2 sum_n b_n^2 S_g^{*n}`` (the ``n``-fold
self-convolutions of the field's spectrum), the machinery
:class:`.spectral_judge.Judge` uses for H's covariance.
"""

from __future__ import annotations

import numpy as np

from mi_gabor.kinds.lines import HermiteSeries, LinesParams, hermite_series, profile_covariance

from .spectral_model import N_PARAMS, SpectralGrid, noise_theta


def field_thetas(params: LinesParams) -> np.ndarray:
    """The field's noises (unit variance in all) as packed spectral parameters,
    shape (K, 6)."""
    return np.array([noise_theta(n) for n in params.unit_noises()]).reshape(-1, N_PARAMS)


def field_correlation(params: LinesParams, grid: SpectralGrid) -> np.ndarray:
    """The field's correlation on the grid's torus, unshifted (lag 0 at ``[0, 0]``,
    where it is 1)."""
    spec = np.fft.ifftshift(grid.spectrum(field_thetas(params))[0])
    cov = np.real(np.fft.ifft2(spec))
    return cov / cov[0, 0]


def lines_spectrum(params: LinesParams, grid: SpectralGrid, lag_window: np.ndarray | None = None,
                   series: HermiteSeries | None = None) -> np.ndarray:
    """Expected periodogram of a lines layer on a grid (shifted, the units of
    :func:`mi_gabor.measure.periodogram`: its mean is the layer's variance).

    Parameters
    ----------
    params : LinesParams
    grid : SpectralGrid
        Unpooled; its ``widening`` widens the field's spectrum (a window's kernel acts on
        the layer's spectrum, not on its field's: pass ``lag_window`` for that too).
    lag_window : ndarray, optional
        The transform of a window's smoothing kernel at every lag (unshifted), applied
        to the layer's autocovariance (:class:`.spectral_judge.Judge`'s Hann window).
    series : HermiteSeries, optional
        The profile's (default: computed).

    Returns
    -------
    ndarray, shape grid.shape
    """
    if series is None:
        series = hermite_series(params.input_range, params.profile)
    rho = field_correlation(params, grid)
    cov = profile_covariance(rho, series)
    cov[0, 0] += series.tail
    if lag_window is not None:
        cov = cov * lag_window
    spec = np.real(np.fft.fft2(cov)) * params.weight**2
    return np.fft.fftshift(np.maximum(spec, 0.0))
