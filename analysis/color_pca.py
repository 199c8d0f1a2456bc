"""Colour decorrelation by principal component analysis (section 3, first step).

The paper synthesises each colour channel independently, which is only sound if the
channels are uncorrelated. The eigenvectors of the example's 3x3 colour covariance give
such channels (to second order): ``c = basis.T @ (rgb - mean)`` and back
``rgb = mean + basis @ c``, which is exactly what the evaluator computes from
:class:`mi_gabor.descriptor.ColorTransform`.

A grayscale example keeps its single channel ``c = gray - mean`` and the basis
``((1,), (1,), (1,))``, so the evaluator writes R = G = B.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mi_gabor.descriptor import ColorTransform
from mi_gabor.errors import MiGaborError

from . import reproducible as rp


@dataclass(frozen=True)
class ColorPCA:
    """The example split into decorrelated channels.

    Attributes
    ----------
    transform : ColorTransform
        ``mean`` (3,) and ``basis`` (3, n) with orthonormal columns sorted by decreasing
        variance.
    channels : ndarray, shape (H, W, n)
        Channel values, zero mean, in the units of the example (sRGB-encoded [0, 1] scale).
    variances : ndarray, shape (n,)
        Variance of each channel (the covariance eigenvalues), decreasing.
    """

    transform: ColorTransform
    channels: np.ndarray
    variances: np.ndarray


def decorrelate(image: np.ndarray) -> ColorPCA:
    """PCA of the example's colours.

    Parameters
    ----------
    image : ndarray, shape (H, W) or (H, W, 3)
        sRGB-encoded values in [0, 1]. A 2-D array is a grayscale example.

    Returns
    -------
    ColorPCA
        One channel for a grayscale example, three for a colour one (a channel of zero
        variance is kept so that :func:`recombine` is an exact inverse).
    """
    img = np.asarray(image, dtype=np.float64)
    if img.ndim == 2:
        mean = float(img.mean())
        transform = ColorTransform((mean, mean, mean), ((1.0,), (1.0,), (1.0,)))
        return ColorPCA(transform, (img - mean)[..., None], np.array([img.var()]))
    if img.ndim != 3 or img.shape[2] != 3:
        raise MiGaborError(f"image array has shape {img.shape}, expected (H, W) or (H, W, 3).")
    pixels = img.reshape(-1, 3)
    mean = pixels.mean(axis=0)
    centred = pixels - mean
    cov = np.einsum("pi,pj->ij", centred, centred) / len(centred)
    variances, vectors = rp.eigh(cov)
    order = np.argsort(variances)[::-1]
    variances = np.clip(variances[order], 0.0, None)
    vectors = vectors[:, order]
    # An eigenvector's sign is arbitrary; fixing it (largest component positive) makes the
    # descriptor of an image reproducible and the first channel read as "lightness".
    signs = np.sign(vectors[np.argmax(np.abs(vectors), axis=0), np.arange(3)])
    vectors = vectors * np.where(signs == 0, 1.0, signs)
    channels = np.einsum("pi,ij->pj", centred, vectors).reshape(img.shape[0], img.shape[1], 3)
    transform = ColorTransform(
        tuple(float(m) for m in mean), tuple(tuple(float(v) for v in row) for row in vectors)
    )
    return ColorPCA(transform, channels, variances)


def recombine(channels: np.ndarray, transform: ColorTransform) -> np.ndarray:
    """``rgb = mean + basis @ c`` per pixel, the evaluator's last step.

    Parameters
    ----------
    channels : ndarray, shape (H, W, n)
    transform : ColorTransform
        With ``n`` basis columns.

    Returns
    -------
    rgb : ndarray, shape (H, W, 3)
        Not clipped.
    """
    c = np.asarray(channels, dtype=np.float64)
    basis = transform.matrix()
    if c.ndim != 3 or c.shape[2] != basis.shape[1]:
        raise MiGaborError(
            f"channels have shape {c.shape}, expected (H, W, {basis.shape[1]}) for this basis."
        )
    return np.asarray(transform.mean) + np.einsum("...k,rk->...r", c, basis)
