"""The stationary Gaussian oracle: the fidelity ceiling of any procedural spectral model.

Random-phase noise (:mod:`.random_phase`) copies the example's periodogram bin for bin,
including its estimation noise, which the texture metrics' Welch estimate of the example
shares: no stationary procedural model can do that. The analysis's model (a sum of Gabor
noises per decorrelated colour channel, through H) is a stationary Gaussian field with a
smooth expected spectrum. This oracle is the best member of that family: per colour
channel of the example's PCA (:func:`mi_gabor.analysis.color_pca.decorrelate`, as the
analysis), white Gaussian noise filtered by the square root of the example's smoothed
periodogram (the periodic component's, smoothed as the analysis smooths it,
:func:`mi_gabor.analysis.power_spectrum.smooth`), back to RGB with the PCA matrix and,
optionally, each channel's values mapped onto the example channel's histogram (what H
does). Scored with the same metrics, its figures say what "within x % of random phase"
can mean for a model that has the example's expected spectrum exactly.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mi_gabor.errors import MiGaborError
from mi_gabor.measure import periodic_component

from ._validate import check_size

#: Smoothing of the example's periodogram, bins (the analysis's default).
SMOOTHING = 1.5


def oracle_spectrum(channel: np.ndarray, smoothing: float = SMOOTHING) -> np.ndarray:
    """The oracle's expected spectrum of one channel: the periodogram of its periodic
    component, smoothed.

    Parameters
    ----------
    channel : ndarray, shape (H, W)
    smoothing : float
        Gaussian kernel standard deviation in bins, ``>= 0`` (0: the raw periodogram,
        the Gaussian twin of random-phase noise).

    Returns
    -------
    ndarray, shape (H, W)
        Shifted, ``|F|^2 / (H W)`` units (its mean is the channel's variance), zero at
        the zero frequency.
    """
    from mi_gabor.analysis.power_spectrum import smooth

    p = periodic_component(np.asarray(channel, dtype=np.float64))
    h, w = p.shape
    power = np.abs(np.fft.fftshift(np.fft.fft2(p - p.mean()))) ** 2 / (h * w)
    s = smooth(power, smoothing)
    # The mean is not texture: DC stays empty, the smoothing's energy is given back.
    total = power.sum()
    s[h // 2, w // 2] = 0.0
    return s * (total / s.sum()) if s.sum() > 0 else s


def gaussian_field(spectrum: np.ndarray, size: tuple[int, int],
                   rng: np.random.Generator) -> np.ndarray:
    """A stationary Gaussian field whose expected spectrum is ``spectrum``.

    White noise (unit variance) on the ``height x width`` torus convolved with the
    kernel ``k = IDFT(sqrt(spectrum))`` (centred, zero-padded when the canvas is larger
    than the spectrum's grid): ``E|DFT(z)|^2 / n = |DFT(k)|^2``, the spectrum itself on
    its own grid, its band-limited interpolation on a larger one; the variance is
    ``sum k^2 = mean(spectrum)`` on any canvas.

    Parameters
    ----------
    spectrum : ndarray, shape (H, W)
        Shifted, non-negative, point-symmetric.
    size : tuple of int
        ``(width, height)``.
    rng : numpy Generator

    Returns
    -------
    ndarray, shape (height, width)
    """
    s = np.asarray(spectrum, dtype=np.float64)
    H, W = s.shape
    width, height = size
    ch, cw = max(height, H), max(width, W)
    kernel = np.real(np.fft.fftshift(np.fft.ifft2(np.fft.ifftshift(np.sqrt(s)))))
    spot = np.zeros((ch, cw))
    spot[(ch - H) // 2:(ch - H) // 2 + H, (cw - W) // 2:(cw - W) // 2 + W] = kernel
    # The kernel's centre (H // 2, W // 2 of the shifted array) goes to the origin.
    spot = np.roll(spot, (-((ch - H) // 2 + H // 2), -((cw - W) // 2 + W // 2)), axis=(0, 1))
    white = rng.standard_normal((ch, cw))
    z = np.real(np.fft.ifft2(np.fft.fft2(spot) * np.fft.fft2(white)))
    return z[:height, :width]


def gaussian_oracle(example: np.ndarray, size: tuple[int, int], seed: int = 0, *,
                    smoothing: float = SMOOTHING, histogram: bool = False) -> np.ndarray:
    """A realisation of the example's stationary Gaussian oracle.

    Parameters
    ----------
    example : ndarray, shape (H, W) or (H, W, 3)
        Example image, floats in [0, 1].
    size : tuple of int
        ``(width, height)`` of the output, pixels.
    seed : int
        Seed of the white noises (one independent noise per PCA channel).
    smoothing : float
        Of the periodogram, bins (:func:`oracle_spectrum`).
    histogram : bool
        Map every PCA channel's values onto the example channel's (rank matching, the
        exact histogram that H approximates); this changes the spectrum a little, as H
        does.

    Returns
    -------
    ndarray, shape (height, width) or (height, width, 3), float64
        Not clipped (as random-phase noise).

    Raises
    ------
    MiGaborError
        Bad example, size or smoothing.
    """
    from mi_gabor.analysis.color_pca import decorrelate, recombine

    u = np.asarray(example, dtype=np.float64)
    if u.ndim not in (2, 3) or (u.ndim == 3 and u.shape[2] != 3) or min(u.shape[:2]) < 2:
        raise MiGaborError(f"example must have shape (H, W) or (H, W, 3) with H, W >= 2, "
                           f"got {np.shape(example)}.")
    if not np.all(np.isfinite(u)):
        raise MiGaborError("example has non-finite pixel values.")
    if not (np.isfinite(smoothing) and smoothing >= 0):
        raise MiGaborError(f"smoothing must be a finite number >= 0 bins, got {smoothing}.")
    width, height = check_size(size)
    pca = decorrelate(u)
    rng = np.random.default_rng(seed)
    out = np.empty((height, width, pca.channels.shape[2]))
    for c in range(pca.channels.shape[2]):
        values = pca.channels[..., c]
        z = gaussian_field(oracle_spectrum(values, smoothing), (width, height), rng)
        out[..., c] = _rank_map(z, values) if histogram else z
    rgb = recombine(out, pca.transform)
    return rgb[..., 0] if u.ndim == 2 else rgb


def exact_histogram(image: np.ndarray, example: np.ndarray) -> np.ndarray:
    """The image with each of the example's PCA channels given the example's histogram.

    The image's colours are projected onto the example's decorrelated channels
    (:func:`mi_gabor.analysis.color_pca.decorrelate`), each channel's values are replaced
    rank for rank by the example channel's (what :func:`gaussian_oracle` does with
    ``histogram=True``, and what the histogram map H approximates), and the channels go
    back to RGB.

    Parameters
    ----------
    image : ndarray, shape (h, w) or (h, w, 3)
    example : ndarray, shape (H, W) or (H, W, 3)
        The same number of channels.

    Returns
    -------
    ndarray, the shape of ``image``, float64, not clipped
    """
    from mi_gabor.analysis.color_pca import decorrelate, recombine

    u = np.asarray(example, dtype=np.float64)
    z = np.asarray(image, dtype=np.float64)
    if z.ndim != u.ndim or (z.ndim == 3 and z.shape[2] != u.shape[2]):
        raise MiGaborError(f"image of shape {np.shape(image)} and example of shape "
                           f"{np.shape(example)}: compare like with like.")
    pca = decorrelate(u)
    basis = pca.transform.matrix()
    rgb = z[..., None] if z.ndim == 2 else z
    channels = (rgb - np.asarray(pca.transform.mean)[:rgb.shape[2]]) @ basis[:rgb.shape[2]]
    mapped = np.stack([_rank_map(channels[..., c], pca.channels[..., c])
                       for c in range(channels.shape[2])], axis=-1)
    out = recombine(mapped, pca.transform)
    return out[..., 0] if z.ndim == 2 else out


def _rank_map(z: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``z`` with its values replaced, rank for rank, by the quantiles of ``values``."""
    target = np.sort(np.ravel(values))
    ranks = np.argsort(np.argsort(z.ravel(), kind="stable"), kind="stable")
    return np.interp((ranks + 0.5) / ranks.size * target.size - 0.5,
                     np.arange(target.size), target).reshape(z.shape)


def oracle_scores(example: np.ndarray, size: tuple[int, int], seeds: tuple[int, ...] = (0, 1, 2, 3),
                  **options: Any) -> dict[str, object]:
    """The oracle's spectral distances to its example, over several realisations.

    Parameters
    ----------
    example : ndarray, shape (H, W) or (H, W, 3)
    size : tuple of int
        ``(width, height)`` of each realisation.
    seeds : tuple of int
        One realisation per seed.
    **options
        ``smoothing`` and ``histogram`` of :func:`gaussian_oracle`.

    Returns
    -------
    dict
        ``log_spectrum`` and ``spectrum_tv`` (means over the seeds, the metrics of
        :func:`mi_gabor.comparisons.metrics.compare`), and their per-seed lists
        ``log_spectrum_seeds``, ``spectrum_tv_seeds``.
    """
    from mi_gabor.measure import spectral_distances

    from .fidelity import spectrum_tv

    logs, tvs = [], []
    for seed in seeds:
        z = gaussian_oracle(example, size, seed, **options)
        logs.append(spectral_distances(example, z)["log_spectrum"])
        tvs.append(spectrum_tv(example, z))
    return {"log_spectrum": float(np.mean(logs)), "spectrum_tv": float(np.mean(tvs)),
            "log_spectrum_seeds": logs, "spectrum_tv_seeds": tvs}


#: Seeds and settings of the oracle that :func:`oracle_structure` measures: the model's
#: family, H included (the periodogram smoothed as the analysis smooths it, the example's
#: histogram per PCA channel).
STRUCTURE_SEEDS = (0, 1, 2, 3)
STRUCTURE_ORACLE = {"smoothing": SMOOTHING, "histogram": True}


def oracle_structure(example: np.ndarray, size: tuple[int, int],
                     seeds: tuple[int, ...] = STRUCTURE_SEEDS) -> dict[str, Any]:
    """The Gaussian oracle's structure distance to its example: what ``structure_ratio``
    divides by.

    One realisation of :func:`gaussian_oracle` (``STRUCTURE_ORACLE``: smoothing 1.5
    bins, the example's histogram) per seed, each scored by
    :func:`mi_gabor.measure.structure_distance` against the example.

    Parameters
    ----------
    example : ndarray, shape (H, W) or (H, W, 3)
    size : tuple of int
        ``(width, height)`` of each realisation: that of the images whose ratio is read
        against it (the distance's estimation noise depends on the size).
    seeds : tuple of int

    Returns
    -------
    dict
        ``structure`` (mean over the seeds), ``structure_std`` (their standard
        deviation, ``ddof = 1``; 0 for one seed: the noise of one realisation) and
        ``structure_seeds`` (the list).
    """
    from mi_gabor.measure import band_statistics, structure_distance

    ref = band_statistics(example)
    d = [structure_distance(ref, gaussian_oracle(example, size, s, **STRUCTURE_ORACLE))
         for s in seeds]
    return {"structure": float(np.mean(d)),
            "structure_std": float(np.std(d, ddof=1)) if len(d) > 1 else 0.0,
            "structure_seeds": d}
