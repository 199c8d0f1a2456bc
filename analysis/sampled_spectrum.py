"""The ``"sampled"`` method: one noise per channel whose impulses draw their frequency
from a table fitted to the example's spectrum (Galerne, Lagae, Lefebvre & Drettakis 2012).

Per decorrelated channel, the target is the Welch spectrum of the example
(:func:`mi_gabor.measure.welch_spectrum`, crops of side ``side``): an average over
overlapping Hann-windowed crops, so the window's kernel is in it. The noise's expected
Welch spectrum is the table (a carrier at each bin's centre), blurred by the
kernel's Gaussian power spectrum and by the same window; that blur is separable and
periodic, so the table is found by Richardson-Lucy deconvolution (non-negative, and it
keeps the total) of the target by it. The table then goes to the half plane
(:mod:`mi_gabor.spectral_table`), H is fitted on a synthesis as for the other methods.

The paper's cosine waves (one-bin lines, :mod:`.cosine_waves`) are kept as they are and
taken out of the channel before its table is fitted: a table bin blurred by the kernel
cannot be as sharp as a line.
"""

from __future__ import annotations

import math

import numpy as np

from mi_gabor.descriptor import Channel, HistogramMap
from mi_gabor.measure import periodogram, welch_spectrum
from mi_gabor.spectral_table import SpectralTable, half_plane_shape

from . import reproducible as rp
from .channel_analysis import MIN_CHANNEL_STD, ChannelAnalysis
from .cosine_waves import find_cosines
from .options import AnalysisOptions
from .stages import StageClock

#: Largest table side (bins of 1 / 64 cycles per pixel), the metric's largest crop too.
#: Smaller tables lose what the crop resolves (bundled examples, 8 impulses: median
#: log-spectrum distance / TV 0.169 / 0.145 at 64, 0.179 / 0.155 at 32, 0.190 / 0.178 at
#: 24; fur 0.26 / 0.26 at 64, 0.40 / 0.37 at 32) for 3.4x fewer bytes at most.
MAX_SIDE = 64
#: Kernel blur, as the standard deviation of its power spectrum in table bins. A narrower
#: kernel is wider in space: fewer impulses per pixel at the same cost, whose few
#: carriers leave most bins empty in a window (median log-spectrum distance on the
#: bundled examples, 30 iterations, exponent 1: 0.3 bins 0.456, 0.5 0.309, 1.0 0.175,
#: 1.5 0.177, 2.0 0.192; exponent 0.5: 0.75 0.166, 1.0 0.168, 1.25 0.171).
BLUR_BINS = 1.0
#: Impulses per cell of side r (the evaluator uses sub-cells of side r / 2): 25 N / 4
#: impulse-point pairs per lookup and channel. Measured on the bundled examples at 256^2
#: (median log-spectrum distance / TV, CPU time per lookup over the bundled spectral
#: descriptors' in the same process): N = 4 0.199 / 0.154 x0.74, 8 0.169 / 0.145 x1.04,
#: 16 0.158 / 0.133 x1.76, 32 0.151 / 0.124 x3.53. 8: the cost of today's descriptors.
IMPULSES = 8
#: Richardson-Lucy iterations (30 -> 100: median log-spectrum distance 0.168 -> 0.160 on
#: the bundled examples; each costs two FFTs of the table).
ITERATIONS = 100
#: Bins are drawn with probability ~ p^EXPONENT, amplitudes sqrt(p / q) (see
#: :meth:`mi_gabor.spectral_table.SpectralTable.sampling`): with 1, the weak bins of a
#: spectrum of five decades stay empty in most windows, and the log spectrum shows it.
EXPONENT = 0.5
_OVERSAMPLE = 16


def table_side(shape: tuple[int, int], max_side: int = MAX_SIDE) -> int:
    """Side of the table for an example of ``shape``: half the smaller side (so that the
    Welch estimate averages several crops), at most ``max_side``, even, at least 4."""
    return max(4, min(max_side, min(shape[:2]) // 2) // 2 * 2)


def bandwidth_for(side: int, blur_bins: float = BLUR_BINS) -> float:
    """Kernel ``a`` whose power spectrum has a standard deviation of ``blur_bins`` bins
    of ``1 / side`` cycles per pixel: ``a / (2 sqrt(pi)) = blur_bins / side``."""
    return 2.0 * math.sqrt(math.pi) * blur_bins / side


def blur_kernel(side: int, blur_bins: float) -> np.ndarray:
    """1D factor of the blur that takes a table to the noise's expected Welch spectrum.

    Returns
    -------
    ndarray, shape (side,)
        Weights at integer bin offsets in ``np.fft.fftfreq`` order (periodic), sum 1:
        the kernel's Gaussian (std ``blur_bins``) and the squared magnitude of the
        periodic Hann window's transform, circularly convolved.
    """
    n = side * _OVERSAMPLE
    nu = np.fft.fftfreq(n, 1.0 / side)  # bins, periodic over side
    # |DTFT of the periodic Hann window|^2 at nu bins (summed over its side samples)
    k = np.arange(side)
    hann = 0.5 - 0.5 * np.cos(2 * np.pi * k / side)
    dtft = np.einsum("jk,k->j", np.exp(-2j * np.pi * np.outer(nu / side, k)), hann)
    window = np.abs(dtft) ** 2
    gauss = np.zeros(n)
    for wrap in range(-2, 3):  # periodic Gaussian
        gauss += rp.exp_neg(-0.5 * ((nu + wrap * side) / max(blur_bins, 1e-6)) ** 2)
    total = np.real(np.fft.ifft(np.fft.fft(gauss) * np.fft.fft(window)))
    out = np.maximum(total[::_OVERSAMPLE], 0.0)
    return out / out.sum()


def fit_table(channel: np.ndarray, side: int, *, blur_bins: float = BLUR_BINS,
              impulses_per_cell: int = IMPULSES, iterations: int = ITERATIONS,
              weight: float | None = None, exponent: float = 1.0) -> SpectralTable | None:
    """The spectral table of one channel.

    Parameters
    ----------
    channel : ndarray, shape (H, W)
        Zero-mean channel values, ``H, W >= side``.
    side : int
        Table side (:func:`table_side`).
    blur_bins, impulses_per_cell, iterations
        Kernel blur in bins, impulse density, Richardson-Lucy iterations (0: the Welch
        spectrum itself, no deconvolution).
    weight : float, optional
        The noise's standard deviation (default: the channel's).
    exponent : float
        Bins are drawn with probability ``~ p^exponent``, in (0, 1]
        (:meth:`mi_gabor.spectral_table.SpectralTable.sampling`).

    Returns
    -------
    SpectralTable or None
        None for a channel without variance.
    """
    target = welch_spectrum(channel, side)[0]
    target[0, 0] = 0.0
    if not target.sum() > 0:
        return None
    k1 = blur_kernel(side, blur_bins)
    kf = np.fft.fft(k1)
    kernel_f = np.outer(kf, kf)  # separable, symmetric: correlation = convolution

    def blur(p: np.ndarray) -> np.ndarray:
        return np.maximum(np.real(np.fft.ifft2(np.fft.fft2(p) * kernel_f)), 0.0)

    p = target.copy()
    floor = 1e-12 * target.max()
    for _ in range(iterations):
        p = p * blur(target / np.maximum(blur(p), floor))
    p = 0.5 * (p + np.roll(p[::-1, ::-1], 1, axis=(0, 1)))  # exactly even
    rows, cols = half_plane_shape(side)
    half = p[np.ix_(np.arange(rows) % side, (np.arange(cols) - side // 2) % side)].copy()
    half[1:-1] *= 2.0  # interior rows stand for their mirror images too
    std = float(np.std(channel)) if weight is None else float(weight)
    return SpectralTable.from_probabilities(half, std, bandwidth_for(side, blur_bins),
                                            impulses_per_cell, exponent)


def sampled_channels(
    channels: np.ndarray, options: AnalysisOptions, clock: StageClock,
) -> tuple[list[ChannelAnalysis], list[Channel]]:
    """Per decorrelated channel: its cosine waves (the one-bin lines, as the paper finds
    them) and a spectral table fitted to the rest; H is left to the caller.

    Parameters
    ----------
    channels : ndarray, shape (H, W, n)
        The decorrelated channels (zero mean).
    options : AnalysisOptions
        Not used yet: the table's parameters are this module's constants (measured).
    clock : StageClock

    Returns
    -------
    analyses : list of ChannelAnalysis
        The spectra and cosines (no areas, ellipses or blobs: this method has none).
    parts : list of Channel
        Cosines and table (None for a channel too faint to analyse), identity H.
    """
    h, w, n = channels.shape
    side = table_side((h, w))
    analyses, parts = [], []
    for c in range(n):
        values = channels[..., c]
        clock.begin("power spectrum")
        spec = periodogram(values)
        clock.end(1.0 / n)
        zeros = np.zeros((h, w))
        clock.begin("cosine waves")
        faint = math.sqrt(max(float(spec.power.mean()), 0.0)) < MIN_CHANNEL_STD
        cosines, line_mask = ([], zeros.astype(bool)) if faint else find_cosines(spec)
        clock.end(1.0 / n)
        clock.begin("spectral fit")  # the stage of the fitted spectrum
        table = None
        if not faint:
            # The lines are exact waves at bin frequencies: take them out of the values,
            # so that the table holds the rest only.
            yy, xx = np.mgrid[0:h, 0:w]
            rest = values.copy()
            for cw in cosines:
                rest -= cw.amplitude * np.cos(2 * np.pi * (cw.frequency[0] * xx
                                                           + cw.frequency[1] * yy) + cw.phase)
            table = fit_table(rest, side, blur_bins=BLUR_BINS, impulses_per_cell=IMPULSES,
                              iterations=ITERATIONS, exponent=EXPONENT)
        clock.end(1.0 / n)
        analyses.append(ChannelAnalysis(spec, spec.power, zeros, np.zeros(0),
                                        zeros.astype(int), [], [], [], list(cosines),
                                        line_mask, skipped=table is None))
        parts.append(Channel((), tuple(cosines), HistogramMap.identity(), table))
    return analyses, parts
