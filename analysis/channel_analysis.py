"""One decorrelated channel from its values to its blobs: section 3, steps 2 to 5."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from mi_gabor.descriptor import CosineWave
from mi_gabor.measure import Periodogram, periodogram

from .blob_selection import fallback_blob, select_blobs
from .cosine_waves import find_cosines, remove_lines
from .ellipse_fit import EllipseFit, fit_ellipses, rasterize
from .ellipse_to_gabor import SpectralBlob
from .power_spectrum import DEFAULT_SMOOTHING, smooth
from .quantize import Area, find_areas, quantize, thresholds
from .residual_floor import residual_floor
from .stages import StageClock

#: Channels with a smaller standard deviation than half an 8-bit step carry no texture
#: that the eye (or the file) can see; they get no noises and a constant H.
MIN_CHANNEL_STD = 0.5 / 255.0


@dataclass
class ChannelAnalysis:
    """Everything the analysis computed for one channel (shifted grids of shape (H, W)).

    Attributes
    ----------
    periodogram : Periodogram
        Raw spectrum and Fourier coefficients.
    cleaned : ndarray
        Raw power with the cosines' bins replaced by the local background.
    smoothed : ndarray
        ``cleaned`` smoothed, the spectrum that is quantized.
    thresholds : ndarray, shape (q,)
    levels : ndarray of int
        Quantized spectrum, 0..q.
    areas : list of Area
    fits : list of EllipseFit or None
        One per area; None where the area was not fitted (too faint, or already
        explained by a lower level's noise).
    blobs : list of SpectralBlob
        The noises kept, in the order of the descriptor's channel.
    cosines : list of CosineWave
    line_mask : ndarray of bool
        Bins of the cosines.
    skipped : bool
        The channel was too faint to analyse.
    masks : list of ndarray of bool
        One per blob: where the relaxation measures its energy (its area ellipse and
        mirror; for the residual floor, every bin outside the other masks).
    floor : SpectralBlob or None
        The residual floor (see the module notes), also the last of ``blobs``; level 0,
        ``energy`` its starting variance.
    """

    periodogram: Periodogram
    cleaned: np.ndarray
    smoothed: np.ndarray
    thresholds: np.ndarray
    levels: np.ndarray
    areas: list[Area]
    fits: list[EllipseFit | None]
    blobs: list[SpectralBlob]
    cosines: list[CosineWave]
    line_mask: np.ndarray
    skipped: bool = False
    masks: list[np.ndarray] = field(default_factory=list)
    floor: SpectralBlob | None = None


def analyze_channel(
    values: np.ndarray,
    *,
    levels: int,
    max_ellipses: int,
    min_gain: float,
    max_noises: int,
    clock: StageClock,
    which: tuple[int, int],
    fitter: Callable[..., EllipseFit] = fit_ellipses,
) -> ChannelAnalysis:
    """Spectrum, cosines, quantization, ellipses and blobs of one decorrelated channel.

    Parameters
    ----------
    values : ndarray, shape (H, W)
        The channel (PCA coordinates).
    levels, max_ellipses, min_gain, max_noises
        See :class:`mi_gabor.analysis.options.AnalysisOptions`.
    clock : StageClock
        Receives the stages' timings and progress.
    which : (int, int)
        This channel's index and the channel count (for the progress shares).
    fitter : callable
        Area -> ellipses (:func:`~mi_gabor.analysis.ellipse_fit.fit_ellipses`, the
        paper's search, or :func:`~mi_gabor.analysis.ellipse_fit.moment_ellipse`).
    """
    _, n_ch = which
    share = 1.0 / n_ch
    h, w = values.shape
    clock.begin("power spectrum")
    spec = periodogram(values)
    clock.end(share)
    variance = float(spec.power.mean())
    if math.sqrt(max(variance, 0.0)) < MIN_CHANNEL_STD:
        for stage in ("cosine waves", "quantize", "ellipse fit"):
            clock.begin(stage)
            clock.end(share)
        zeros = np.zeros((h, w))
        return ChannelAnalysis(spec, spec.power, zeros, np.zeros(0), zeros.astype(int), [], [],
                               [], [], zeros.astype(bool), skipped=True)

    clock.begin("cosine waves")
    cosines, line_mask = find_cosines(spec)
    cleaned = remove_lines(spec.power, line_mask)
    clock.end(share)

    clock.begin("quantize")
    smoothed = smooth(cleaned, DEFAULT_SMOOTHING)
    levels_t = thresholds(smoothed, levels)
    level_image = quantize(smoothed, levels_t)
    areas = find_areas(smoothed, levels_t)
    clock.end(share)

    clock.begin("ellipse fit")
    blobs, fits = select_blobs(
        areas, smoothed, cleaned, level_image, variance, max_ellipses=max_ellipses,
        min_gain=min_gain, max_noises=max_noises,
        progress=lambda f: clock.sub("ellipse fit", share * f), fitter=fitter,
    )
    if not blobs:
        blobs = [fallback_blob(smoothed, cleaned)]
    masks = [_energy_mask(b, (h, w)) for b in blobs]
    floor, floor_mask = residual_floor(blobs, masks, cleaned, variance)
    if floor is not None:
        if len(blobs) >= max_noises:
            if max_noises < 2:
                floor = None
            else:
                blobs, masks = blobs[:max_noises - 1], masks[:max_noises - 1]
                floor, floor_mask = residual_floor(blobs, masks, cleaned, variance)
        if floor is not None:
            blobs = [*blobs, floor]
            masks = [*masks, floor_mask]
    clock.end(share)
    return ChannelAnalysis(spec, cleaned, smoothed, levels_t, level_image, areas, fits, blobs,
                           cosines, line_mask, masks=masks, floor=floor)


def _energy_mask(blob: SpectralBlob, shape: tuple[int, int]) -> np.ndarray:
    h, w = shape
    mask = rasterize(blob.area_ellipse, shape, origin=(w // 2, h // 2), symmetric=True)
    if not mask.any():
        # A sub-bin ellipse: measure at the nearest bin (and its mirror).
        cx = round(blob.area_ellipse.centre[0]) + w // 2
        cy = round(blob.area_ellipse.centre[1]) + h // 2
        mask[cy % h, cx % w] = True
        mask[(2 * (h // 2) - cy) % h, (2 * (w // 2) - cx) % w] = True
    return mask
