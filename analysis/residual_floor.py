"""The residual floor: one noise for the energy outside every area ellipse.

The levels start at the power above which 95 % of the energy lies
(:mod:`mi_gabor.analysis.quantize`), and the relaxation matches the energy inside the area
ellipses only. What lies outside every ellipse (typically 4-8 % of a channel's energy,
spread over most of the grid, i.e. the high frequencies that make the fine detail) is
then left to the Gaussian tails of the blobs, which fall off far faster than the
spectrum of a real texture: the synthesis came out blurred, with its power spectrum
decades below the example's away from the ellipses. So the remainder gets a noise of its
own, the *residual floor*: a centred blob whose power-weighted second moments over the
bins outside the ellipses are the example spectrum's there, whose starting variance is
that energy less the tails that the blobs are predicted to put there (each blob's
starting variance times the share of its Gaussian that lies outside the ellipses). It is
kept only when this estimate is at least ``MIN_NOISE_ENERGY`` of the channel's energy (a
channel of Gaussian blobs, e.g. a synthesized ground truth, gets none, or one that the
relaxation leaves with under 1 % of the variance) and when at least ``FLOOR_MIN_SHARE``
of its blob lies outside the ellipses (when they leave only the grid's corners, a
centred blob would put nearly all its energy on the blobs' bins and the relaxation would
trade their shape for it: granite), and then counts in ``max_noises`` (the weakest blob
makes room). It takes part in the relaxation like any noise, its mask being every bin
outside the ellipses (so the relaxation now matches the whole spectrum, not only the
ellipses' share), and H is built after it.
"""

from __future__ import annotations

import numpy as np

from . import reproducible as rp
from .blob_selection import MIN_NOISE_ENERGY
from .ellipse_fit import Ellipse
from .ellipse_to_gabor import MIN_RADIUS_BINS, SpectralBlob
from .energy_weights import blob_variances

#: The residual floor is kept only if at least this share of its blob lies outside the
#: ellipses, where it is needed (see the module notes).
FLOOR_MIN_SHARE = 0.05
#: Fixed-point steps fitting the residual floor's covariance (see _residual_floor).
FLOOR_FIT_STEPS = 8
def residual_floor(
    blobs: list[SpectralBlob], masks: list[np.ndarray], cleaned: np.ndarray, variance: float
) -> tuple[SpectralBlob | None, np.ndarray | None]:
    """The residual floor's blob and mask (see the module notes), or ``(None, None)``
    when the blobs' tails are predicted to hold the energy outside their ellipses."""
    h, w = cleaned.shape
    outside = ~np.logical_or.reduce(masks)
    outside[h // 2, w // 2] = False
    if not outside.any():
        return None, None
    out_energy = float(cleaned[outside].sum() / cleaned.size)
    var = blob_variances(blobs, cleaned)
    tails = float(sum(v * blob_share(b.sigma, outside) for v, b in zip(var, blobs)))
    energy = out_energy - tails
    if energy < MIN_NOISE_ENERGY * variance:
        return None, None
    rows, cols = np.nonzero(outside)
    pts = np.stack([cols - w // 2, rows - h // 2]).astype(float)

    def moments(wgt):
        return np.einsum("in,jn->ij", pts * wgt, pts) / wgt.sum()

    target = moments(cleaned[rows, cols])
    # The Gaussian's own moments over the same bins exceed its covariance (its centre
    # is cut out): the covariance is corrected until those moments are the example's.
    cov = target.copy()
    vals, vecs = rp.eigh(target)
    if vals.min() < MIN_RADIUS_BINS**2:  # energy on a line (stripes, a ramp): widen it
        cov = rp.matmul(vecs * np.clip(vals, MIN_RADIUS_BINS**2, None), vecs.T)
    for _ in range(FLOOR_FIT_STEPS):
        inv = rp.inv(cov)
        g = rp.exp_neg(-0.5 * np.einsum("ik,ij,jk->k", pts, inv, pts))
        if not g.sum() > 0:
            break
        vals, vecs = rp.eigh(cov + target - moments(g))
        cov = rp.matmul(vecs * np.clip(vals, MIN_RADIUS_BINS**2, None), vecs.T)
    sigma = Ellipse.from_covariance((0.0, 0.0), cov)
    if blob_share(sigma, outside) < FLOOR_MIN_SHARE:
        return None, None  # it would mostly repaint the blobs' own bins
    peak = float(cleaned[outside].max())
    return SpectralBlob(sigma, sigma, 0, 1.0, energy, peak, 0.0), outside


def blob_share(sigma: Ellipse, region: np.ndarray) -> float:
    """Share of a blob's energy (the Gaussian of one-sigma ellipse ``sigma`` at the
    centre and its mirror, bins) that falls on ``region`` of the shifted grid."""
    h, w = region.shape
    y, x = np.mgrid[0:h, 0:w].astype(float)
    inv = rp.inv(sigma.covariance())
    density = np.zeros((h, w))
    for sign in (1.0, -1.0):
        dx = x - w // 2 - sign * sigma.centre[0]
        dy = y - h // 2 - sign * sigma.centre[1]
        density += rp.exp_neg(-0.5 * (inv[0, 0] * dx * dx + 2 * inv[0, 1] * dx * dy
                                      + inv[1, 1] * dy * dy))
    total = density.sum()
    return float(density[region].sum() / total) if total > 0 else 0.0
