"""Fitted area ellipses -> Gabor noise parameters (section 3, step 5).

The parameter map itself is :meth:`GaborNoise.from_spectral_ellipse` (the paper's
``alpha = -E_alpha``, scales from the radii ratio, carrier from the centre), whose ellipse
is the *one-sigma* contour of the noise's Gaussian spectral blob ``P0 exp(-d^2 / 2)``.
What this module decides is which one-sigma ellipse an area's ellipse stands for.

Area ellipse -> one-sigma ellipse
---------------------------------
An area is the set where the smoothed spectrum exceeds the level's threshold ``t``, so
its boundary is a level set of the blob: ``P0 exp(-d^2 / 2) = t`` at
``d^2 = 2 ln(P0 / t)``. The one-sigma ellipse is therefore the area ellipse scaled by
``kappa = 1 / sqrt(2 ln(P0 / t))``, with ``P0`` the peak power inside the area. This is
exact for a Gaussian blob at any level, so the q nested areas of one blob all give
the same noise: :meth:`SpectralBlob.level_set` predicts a blob's area at any other
level, which is how the pipeline recognises one blob seen at several levels, and
:func:`blob_overlap` catches near-identical blobs.

``kappa`` is limited to ``[KAPPA_MIN, KAPPA_MAX]``. When the peak barely exceeds the
threshold the area is a plateau (or the tip of a peak) and the level-set relation would
give an arbitrarily wide blob; ``KAPPA_MAX = 1`` keeps the one-sigma contour inside the
area it was fitted to. ``KAPPA_MIN`` stops a single bright bin (a peak far above its
threshold) from shrinking the blob to nothing.

Smoothing
---------
The spectrum was smoothed by a Gaussian of ``s`` bins (:mod:`mi_gabor.analysis.power_spectrum`),
which adds ``s^2 I`` to every blob's covariance (in bin units). It is subtracted here;
eigenvalues are kept at least ``(MIN_RADIUS_BINS)^2``. An area whose blob would be
narrower than half the smoothing kernel cannot be a blob of the smoothed spectrum at all
(it is estimator noise or the tip of a wider peak) and gives no noise.

Units: ellipses here are in frequency bins (``x`` along fx, ``y`` along fy, origin at the
zero frequency) until :func:`to_frequency` maps them to cycles per pixel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mi_gabor.descriptor import GaborNoise, rotation_matrix

from . import reproducible as rp
from .ellipse_fit import Ellipse

KAPPA_MIN = 0.3
KAPPA_MAX = 1.0
#: Smallest one-sigma radius of a noise, in bins of the example's grid.
MIN_RADIUS_BINS = 0.5


@dataclass(frozen=True)
class SpectralBlob:
    """One noise of a channel as the analysis found it (ellipses in bins).

    Attributes
    ----------
    area_ellipse : Ellipse
        Fitted to the area (and standing for its mirror too).
    sigma : Ellipse
        One-sigma ellipse of the noise's blob, smoothing removed.
    level : int
        Quantization level of the area, 1..q.
    kappa : float
        ``sigma`` radii over the area ellipse's radii, before the smoothing correction.
    energy : float
        Example energy under the area ellipse and its mirror (channel variance units).
    peak, threshold : float
        Largest smoothed power inside the area ellipse, and the level's threshold.
    """

    area_ellipse: Ellipse
    sigma: Ellipse
    level: int
    kappa: float
    energy: float
    peak: float = 0.0
    threshold: float = 0.0

    def level_set(self, threshold: float) -> Ellipse | None:
        """The ellipse where this blob (as seen in the smoothed spectrum) falls to
        ``threshold``: its area at another level, if it were the only blob there.
        None if its peak does not reach ``threshold``."""
        if not (self.peak > threshold > 0 and self.peak > self.threshold > 0):
            return None
        factor = math.sqrt(math.log(self.peak / threshold) / math.log(self.peak / self.threshold))
        return self.area_ellipse.scaled(factor)


def level_set_scale(peak: float, threshold: float) -> float:
    """``kappa = 1 / sqrt(2 ln(peak / threshold))``, limited to ``[KAPPA_MIN, KAPPA_MAX]``."""
    ratio = peak / threshold if threshold > 0 else math.inf
    if ratio <= math.exp(0.5 / KAPPA_MAX**2):
        return KAPPA_MAX
    return float(np.clip(1.0 / math.sqrt(2.0 * math.log(ratio)), KAPPA_MIN, KAPPA_MAX))


def sigma_ellipse(
    area_ellipse: Ellipse, peak: float, threshold: float, smoothing: float
) -> Ellipse | None:
    """The one-sigma ellipse (bins) of the blob whose level set the area ellipse is.

    Parameters
    ----------
    area_ellipse : Ellipse
        Fitted to the area, bins.
    peak, threshold : float
        Largest power in the area and the level's threshold.
    smoothing : float
        Standard deviation of the spectrum's smoothing kernel, bins.

    Returns
    -------
    Ellipse or None
        None when the area is narrower than the smoothing itself (see the module notes).
    """
    kappa = level_set_scale(peak, threshold)
    observed = kappa**2 * area_ellipse.covariance()
    if rp.eigh(observed)[0][0] < 0.25 * smoothing**2:
        return None
    vals, vecs = rp.eigh(observed - smoothing**2 * np.eye(2))
    vals = np.maximum(vals, MIN_RADIUS_BINS**2)
    centre = np.asarray(area_ellipse.centre, dtype=float)
    if np.hypot(*centre) < MIN_RADIUS_BINS:
        centre = np.zeros(2)  # a blob on the zero frequency: f = 0, a low-pass noise
    return Ellipse.from_covariance(centre, rp.matmul(vecs * vals, vecs.T))


def to_frequency(ellipse: Ellipse, shape: tuple[int, int]) -> Ellipse:
    """Bins of an ``(H, W)`` grid -> cycles per pixel (``fx = x / W``, ``fy = y / H``)."""
    h, w = shape
    return ellipse.transformed(np.diag([1.0 / w, 1.0 / h]))


def noise_ellipse(noise: GaborNoise) -> Ellipse:
    """:meth:`GaborNoise.spectral_ellipse` as an :class:`Ellipse` (cycles per pixel)."""
    centre, radii, angle = noise.spectral_ellipse()
    rot = rotation_matrix(angle)
    return Ellipse.from_covariance(centre, rp.matmul(rot * np.square(radii), rot.T))


def to_noise(ellipse: Ellipse, weight: float, impulses_per_cell: int = 8) -> GaborNoise:
    """The Gabor noise whose spectral blob has the one-sigma ellipse ``ellipse``
    (:meth:`GaborNoise.from_spectral_ellipse`).

    Parameters
    ----------
    ellipse : Ellipse
        One-sigma ellipse in cycles per pixel (either of the mirrored pair).
    weight : float
        Standard deviation of the noise's contribution, channel units.
    impulses_per_cell : int
    """
    return GaborNoise.from_spectral_ellipse(
        ellipse.centre, ellipse.radii, ellipse.angle, weight, impulses_per_cell
    )


def blob_overlap(a: Ellipse, b: Ellipse) -> float:
    """Bhattacharyya coefficient (0..1) of the Gaussian blobs of two one-sigma ellipses.

    Noises have blobs at ``+-centre``, so ``b``'s mirror is tried as well. 1 means the
    same blob; two noises above ~0.9 describe the same spectral feature.
    """
    best = 0.0
    ca, cb = a.covariance(), b.covariance()
    cov = 0.5 * (ca + cb)
    inv = rp.inv(cov)
    logdet = 0.5 * (math.log(rp.det(cov)) - 0.5 * math.log(rp.det(ca) * rp.det(cb)))
    for other in (b, b.mirrored()):
        d = np.asarray(a.centre, dtype=float) - np.asarray(other.centre, dtype=float)
        best = max(best, math.exp(-float(rp.matmul(d, rp.matmul(inv, d))) / 8.0 - logdet))
    return best


def gaussian_fraction(kappa: float) -> float:
    """Share of a Gaussian blob's energy inside its level-set ellipse at ``d = 1/kappa``."""
    return 1.0 - math.exp(-0.5 / kappa**2)
