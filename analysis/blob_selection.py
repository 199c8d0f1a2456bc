"""Which quantized areas become noises, and the blob each one stands for.

Areas are visited from level 1 up. An area gives no noise when it holds under
``MIN_NOISE_ENERGY`` of the channel's energy, when (above level 1) it does not rise
``SIGNIFICANCE`` estimator standard deviations above level 1's typical power, or when
the blobs kept so far predict it as their level set (intersection over union >=
``EXPLAINED``): the nested areas of one Gaussian blob are its level sets, so one blob
gives one noise, not q. A symmetric area covering most of the grid is the broadband
floor and gives one centred blob with the spectrum's second moments. Afterwards, a
lower-level blob whose area the higher levels' blobs explain together (the feet of two
blobs meeting in one odd-shaped area) is dropped, and at most ``max_noises`` blobs,
the most energetic, are kept.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy import ndimage

from .ellipse_fit import Ellipse, EllipseFit, fit_ellipses, rasterize
from .ellipse_to_gabor import SpectralBlob, blob_overlap, level_set_scale, sigma_ellipse
from .power_spectrum import DEFAULT_SMOOTHING, relative_error
from .quantize import Area

#: Two candidate noises whose blobs overlap more than this (Bhattacharyya coefficient)
#: describe the same spectral feature; the one found at the lower level is kept.
DUPLICATE_OVERLAP = 0.85
#: A candidate whose area ellipse overlaps a kept blob's predicted level set this much
#: (intersection over union) is that blob seen at a higher level.
EXPLAINED = 0.5
#: Areas above level 1 must peak this many estimator standard deviations above the
#: median power of level 1.
SIGNIFICANCE = 5.0
#: Candidates holding less than this share of their channel's energy are dropped.
MIN_NOISE_ENERGY = 0.01
#: A symmetric area covering more than this share of the grid is the broadband floor.
BACKGROUND_AREA = 0.5


def select_blobs(
    areas: list[Area],
    smoothed: np.ndarray,
    cleaned: np.ndarray,
    level_image: np.ndarray,
    variance: float,
    *,
    max_ellipses: int,
    min_gain: float,
    max_noises: int,
    progress: Callable[[float], None] | None = None,
    fitter: Callable[..., EllipseFit] = fit_ellipses,
) -> tuple[list[SpectralBlob], list[EllipseFit | None]]:
    """Fit ellipses to the areas that stand for a spectral feature and keep their blobs.

    Parameters
    ----------
    areas : list of Area
        From :func:`mi_gabor.analysis.quantize.find_areas` (by level, then energy).
    smoothed, cleaned : ndarray, shape (H, W)
        The quantized (smoothed) spectrum and the raw one without the cosines' bins.
    level_image : ndarray of int, shape (H, W)
        Quantized spectrum, 0..q.
    variance : float
        The channel's variance (energy), the unit of ``MIN_NOISE_ENERGY``.
    max_ellipses, min_gain : int, float
        Passed to :func:`mi_gabor.analysis.ellipse_fit.fit_ellipses`.
    max_noises : int
        Most blobs kept (the most energetic).
    progress : callable, optional
        ``progress(fraction)`` over the areas.
    fitter : callable
        The area -> ellipses fit, :func:`~mi_gabor.analysis.ellipse_fit.fit_ellipses`
        (the paper's XOR search) or
        :func:`~mi_gabor.analysis.ellipse_fit.moment_ellipse` (its start only).

    Returns
    -------
    blobs : list of SpectralBlob
        Strongest first; may be empty.
    fits : list of EllipseFit or None
        One per area; None where the area was not fitted.
    """
    h, w = smoothed.shape
    origin = (w // 2, h // 2)
    kept: list[SpectralBlob] = []
    owned: list[np.ndarray | None] = []  # the part of its area that each blob stands for
    # An area above level 1 whose peak rises less than SIGNIFICANCE estimator standard
    # deviations above the typical power of level 1 may be estimator noise (a white
    # spectrum has such islands at every level); it is not used.
    typical = float(np.median(smoothed[level_image >= 1]))
    significant = typical * (1.0 + SIGNIFICANCE * relative_error(DEFAULT_SMOOTHING))
    # Areas come level by level, strongest first. A candidate noise is dropped when it
    # is faint, or when kept blobs already explain it: the nested areas of one Gaussian
    # blob are its level sets (see _explained). Both tests are first made on the area
    # itself, so that areas that cannot give a noise are not fitted at all.
    fits: list[EllipseFit | None] = [None] * len(areas)
    for k, area in enumerate(areas):  # find_areas orders them by level, then energy
        if progress is not None:
            progress(k / max(1, len(areas)))
        if area.energy < MIN_NOISE_ENERGY * variance or (
            area.level > 1 and area.peak < significant
        ):
            continue
        if area.symmetric and area.size > BACKGROUND_AREA * area.mask.size:
            fit, blob = _background(area, smoothed, cleaned, origin)
            fits[k] = fit
            kept.append(blob)
            owned.append(None)
            continue
        if _explained(area.mask, area.level, area.threshold, kept, origin):
            continue
        fit = fitter(area.mask, max_ellipses=max_ellipses, min_gain=min_gain,
                           symmetric=area.symmetric, origin=origin)
        fits[k] = fit
        for e in fit.ellipses:
            inside = rasterize(e, (h, w), origin=origin, symmetric=True)
            peak_region = inside & area.mask
            peak = float(smoothed[peak_region].max()) if peak_region.any() else area.peak
            sigma = sigma_ellipse(e, peak, area.threshold, DEFAULT_SMOOTHING)
            if sigma is None:
                continue
            energy = float(cleaned[inside].sum() / cleaned.size)
            cand = SpectralBlob(e, sigma, area.level, level_set_scale(peak, area.threshold),
                                energy, peak, area.threshold)
            if energy < MIN_NOISE_ENERGY * variance:
                continue
            if any(blob_overlap(cand.sigma, b.sigma) > DUPLICATE_OVERLAP for b in kept):
                continue
            own = rasterize(e, (h, w), origin=origin, symmetric=area.symmetric) & area.mask
            if own.any() and _explained(own, area.level, area.threshold, kept, origin):
                continue
            kept.append(cand)
            owned.append(own if own.any() else area.mask)
    # A lower-level area that the higher levels' blobs explain together was a union of
    # their tails (blobs whose feet meet make one area of odd shape, fitted by ellipses
    # that describe none of them): its blobs go.
    keep = [True] * len(kept)
    for i in sorted(range(len(kept)), key=lambda i: kept[i].level):
        higher = [b for j, b in enumerate(kept) if keep[j] and b.level > kept[i].level]
        if owned[i] is not None and higher and _explained(
            owned[i], kept[i].level, kept[i].threshold, higher, origin
        ):
            keep[i] = False
    kept = [b for b, k in zip(kept, keep) if k]
    return sorted(kept, key=lambda b: -b.energy)[:max_noises], fits


def _explained(mask: np.ndarray, level: int, threshold: float, kept, origin) -> bool:
    """Whether the kept blobs of other levels predict ``mask`` as their level set at
    ``threshold``: intersection over union >= EXPLAINED between ``mask`` and the
    predicted areas (with mirrors) that touch it."""
    h, w = mask.shape
    predicted = np.zeros((h, w), bool)
    for b in kept:
        if b.level == level:
            continue
        e = b.level_set(threshold)
        if e is not None:
            predicted |= rasterize(e, (h, w), origin=origin, symmetric=True)
    if not predicted.any():
        return False
    labels, _ = ndimage.label(predicted, structure=np.ones((3, 3), bool))
    touching = np.setdiff1d(np.unique(labels[mask]), [0])
    if not len(touching):
        return False
    local = np.isin(labels, touching)
    return (local & mask).sum() >= EXPLAINED * (local | mask).sum()


def _background(area: Area, smoothed: np.ndarray, cleaned: np.ndarray, origin):
    """Fit and blob of an area that covers most of the grid: the spectrum's broadband
    floor. Its boundary runs along the dips of the spectrum, which no ellipse follows,
    so the blob is the centred Gaussian with the power-weighted second moments of the
    spectrum inside the area, and the area's ellipse the filled one with the area's own
    second moments (where the relaxation measures its energy)."""
    h, w = area.mask.shape
    rows, cols = np.nonzero(area.mask)
    x = cols - origin[0]
    y = rows - origin[1]
    pts = np.stack([x, y]).astype(float)
    second = np.einsum("in,jn->ij", pts, pts) / len(x)  # (no BLAS: it rounds by CPU)
    e = Ellipse.from_covariance((0.0, 0.0), 4.0 * (second + np.eye(2) / 12.0))
    wgt = smoothed[rows, cols]
    sigma = Ellipse.from_covariance((0.0, 0.0),
                                    np.einsum("in,jn->ij", pts * wgt, pts) / wgt.sum())
    xor = int((rasterize(e, (h, w), origin=origin) ^ area.mask).sum())
    inside = rasterize(e, (h, w), origin=origin)
    energy = float(cleaned[inside].sum() / cleaned.size)
    kappa = math.sqrt(sigma.radii[0] * sigma.radii[1] / (e.radii[0] * e.radii[1]))
    peak = float(smoothed[inside].max())
    return EllipseFit((e,), True, xor, xor, area.size), SpectralBlob(
        e, sigma, area.level, kappa, energy, peak, area.threshold
    )


def fallback_blob(smoothed: np.ndarray, cleaned: np.ndarray) -> SpectralBlob:
    """A centred blob with the spectrum's second moments, for a channel where no area
    gave a usable ellipse (e.g. a nearly white spectrum)."""
    h, w = smoothed.shape
    y, x = np.mgrid[0:h, 0:w].astype(float)
    x -= w // 2
    y -= h // 2
    wgt = smoothed / smoothed.sum()
    cov = np.array([[(wgt * x * x).sum(), (wgt * x * y).sum()],
                    [(wgt * x * y).sum(), (wgt * y * y).sum()]])
    e = Ellipse.from_covariance((0.0, 0.0), cov)
    return SpectralBlob(e, e, 1, 1.0, float(cleaned.mean()))
