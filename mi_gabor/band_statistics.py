"""Band statistics that a Gaussian field cannot match, and the structure distance they give.

A stationary Gaussian field through a pointwise histogram map (the model family of
:mod:`mi_gabor.texture`) is fixed by its spectrum; the lines, fibres, spots and cracks of
a photograph are not. They show in the joint statistics of oriented band-pass responses
(Portilla & Simoncelli, IJCV 2000). This module measures four groups of them on the
luminance of an image, from a bank of one-sided log-Gabor filters whose responses ``z``
are complex (analytic: ``Re z`` is the even band-pass response, ``|z|`` the local
energy):

- per band, the kurtosis of ``Re z`` (3 for a Gaussian field; lines, spots and edges
  raise it);
- per band, the coefficient of variation ``std |z| / mean |z|`` of the magnitude (for a
  Gaussian field ``|z|`` is Rayleigh: ``sqrt(4 / pi - 1) = 0.523``; sparse features
  raise it);
- between bands, the correlation of ``|z|`` across adjacent scales at the same
  orientation (an edge or a line lights every scale at once) and across the orientations
  of one scale (a spot lights every orientation at once).

:func:`structure_distance` compares two images by these groups: per group, the mean
absolute difference of the statistics, weighted by the reference's band energies (the
kurtosis on a natural-log scale, so that it moves about as much as the magnitude CV does
for the same sparsity), then the mean of the four groups. 0 for identical statistics; the
distance a Gaussian oracle of the example measures is what
:func:`mi_gabor.comparisons.gaussian_oracle.oracle_structure` estimates, to read it
against.

The bank: ``len(SCALES)`` octave-spaced scales x ``ORIENTATIONS`` orientations. Each
filter is ``G(f) = exp(-ln(|f| / f0)^2 / (2 ln(RADIAL_SIGMA)^2)) exp(-dtheta^2 / (2
ANGULAR_SIGMA^2))`` with ``dtheta`` the angle between ``f`` and the filter's orientation,
modulo 2 pi (one half-plane only: the response is analytic). The image is extended by
mirroring into a ``2H x 2W`` image that is periodic without a seam, so the FFT's
circular convolution measures no border jump; statistics are taken over the original
``H x W`` pixels. Cost: one forward FFT and one inverse FFT per band on the ``2H x 2W``
grid (13 FFTs of 512^2 for a 256^2 image, about 0.15 CPU-s).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .errors import MiGaborError

#: Centre frequencies of the bank's scales, cycles per pixel (one octave apart).
SCALES = (0.25, 0.125, 0.0625)
#: Orientations of the bank, equally spaced over [0, pi) (of the frequency vector).
ORIENTATIONS = 4
#: Radial width of each filter: ``sigma / f0`` on a log axis (1.5 octaves at half height).
RADIAL_SIGMA = 0.65
#: Angular standard deviation of each filter, radians (the orientation spacing / 1.3).
ANGULAR_SIGMA = np.pi / ORIENTATIONS / 1.3
#: Kurtosis of a Gaussian variable, and the CV of a Rayleigh one (a Gaussian field's).
GAUSSIAN_KURTOSIS = 3.0
RAYLEIGH_CV = float(np.sqrt(4.0 / np.pi - 1.0))
#: The groups of :func:`structure_distance`, in its order.
GROUPS = ("kurtosis", "magnitude_cv", "scale_correlation", "orientation_correlation")


@dataclass(frozen=True)
class BandStatistics:
    """The band statistics of one image (``S = len(SCALES)``, ``O = ORIENTATIONS``).

    Attributes
    ----------
    kurtosis : ndarray, shape (S, O)
        ``E[(x - m)^4] / E[(x - m)^2]^2`` of ``x = Re z`` per band.
    magnitude_cv : ndarray, shape (S, O)
        ``std |z| / mean |z|`` per band.
    scale_correlation : ndarray, shape (S - 1, O)
        Pearson correlation of ``|z|`` of scale ``s`` and ``s + 1``, same orientation.
    orientation_correlation : ndarray, shape (S, O (O - 1) / 2)
        Pearson correlation of ``|z|`` of every pair of orientations ``i < j`` of a scale
        (pairs in ``itertools.combinations`` order).
    energy : ndarray, shape (S, O)
        ``mean |z|^2`` per band, in (luminance units)^2: the weights of the distance.
    skewness : ndarray, shape (S, O)
        ``E[(x - m)^3] / E[(x - m)^2]^1.5`` of ``x = Re z`` per band (not in the
        distance: the sign of thin features, bright lines positive, dark ones negative).
    """

    kurtosis: np.ndarray
    magnitude_cv: np.ndarray
    scale_correlation: np.ndarray
    orientation_correlation: np.ndarray
    energy: np.ndarray
    skewness: np.ndarray | None = None


def luminance(image: np.ndarray) -> np.ndarray:
    """The mean of the channels (a lightness proxy on sRGB values), float64 ``(H, W)``.

    Raises
    ------
    MiGaborError
        Not ``(H, W)`` or ``(H, W, C)``, a side below 2, or non-finite values.
    """
    img = np.asarray(image, dtype=np.float64)
    if img.ndim == 3:
        img = img.mean(axis=2)
    if img.ndim != 2 or min(img.shape) < 2:
        raise MiGaborError(f"band statistics need an image of shape (H, W) or (H, W, C) with "
                           f"H, W >= 2, got {np.shape(image)}.")
    if not np.all(np.isfinite(img)):
        raise MiGaborError("band statistics: the image has non-finite pixel values.")
    return img


def band_responses(image: np.ndarray) -> np.ndarray:
    """The complex responses of the bank on the image's luminance.

    Parameters
    ----------
    image : ndarray, shape (H, W) or (H, W, C)

    Returns
    -------
    z : ndarray, shape (S, O, H, W), complex128
        Band ``(s, o)``: centre frequency ``SCALES[s]``, orientation ``o pi / O`` of the
        frequency vector ``(fx, fy)`` (fx along columns, fy along rows).
    """
    return np.stack([np.stack(list(bands)) for bands in _responses(image)])


def band_statistics(image: np.ndarray, fast: bool = False) -> BandStatistics:
    """The four groups of statistics of :class:`BandStatistics` of one image.

    A band without energy (a constant image, or nothing at its frequencies) gets the
    Gaussian field's values: kurtosis 3, CV 0.523, correlations 0. Memory: the
    ``2H x 2W`` spectrum and one band's response at a time, and the magnitudes of all
    bands (``S O H W`` float64).

    ``fast``: for comparing many images with one another (the analysis's lines fit;
    the metrics do not use it): float32, and scale ``s`` measured on the image
    halved ``s`` times (2 x 2 means; its filter is then at 1/4 cycle per pixel, a band
    the halving barely touches), the correlation across scales on the finer magnitude
    halved once more: statistics of nearly the same expectation from fewer pixels,
    about 3x faster (a 128^2 image: 20 -> 7 ms).
    """
    if fast:
        return _fast_statistics(image)
    kurt = np.full((len(SCALES), ORIENTATIONS), GAUSSIAN_KURTOSIS)
    skew = np.zeros(kurt.shape)
    cv = np.full(kurt.shape, RAYLEIGH_CV)
    energy = np.zeros(kurt.shape)
    units = []  # per scale, (O, H W): |z| centred and scaled to unit norm
    for s, bands in enumerate(_responses(image)):
        unit = []
        for o, z in enumerate(bands):
            x = z.real.ravel()
            x = x - x.mean()
            mag = np.abs(z).ravel()
            m2 = float(np.mean(x * x))
            energy[s, o] = float(np.mean(mag * mag))
            centred = mag - mag.mean()
            norm = float(np.sqrt(np.sum(centred * centred)))
            if m2 > 0 and norm > 0:
                # products, not x**4: numpy's power with an integer exponent calls
                # pow() per element (25 of a 128^2 image's 46 ms)
                x2 = x * x
                kurt[s, o] = float(np.mean(x2 * x2)) / (m2 * m2)
                skew[s, o] = float(np.mean(x2 * x)) / m2**1.5
                cv[s, o] = float(mag.std() / mag.mean())
                unit.append(centred / norm)
            else:
                unit.append(np.zeros_like(mag))
        units.append(np.stack(unit))
    scale_corr = np.array([np.einsum("op,op->o", units[s], units[s + 1])
                           for s in range(len(SCALES) - 1)])
    # einsum, not ``@``: a BLAS dot product is slow under load (threads) and its rounding
    # depends on the CPU's kernels.
    orient_corr = np.array([[np.einsum("p,p->", units[s][i], units[s][j]) for i, j in _pairs()]
                            for s in range(len(SCALES))])
    return BandStatistics(kurt, cv, scale_corr, orient_corr, energy, skew)


def structure_distances(reference: np.ndarray | BandStatistics,
                        image: np.ndarray | BandStatistics) -> dict[str, float]:
    """The structure distance of ``image`` against ``reference`` and its four groups.

    Per group, ``sum_b w_b |t_b(reference) - t_b(image)| / sum_b w_b`` over the group's
    bands or band pairs ``b``, with ``t`` the statistic (``ln`` of the kurtosis) and
    ``w`` the reference's band energy (for a pair, the geometric mean of its two bands').

    Parameters
    ----------
    reference, image : ndarray, shape (H, W) or (H, W, C), or BandStatistics
        Any sizes (the statistics are per-pixel means). ``reference`` is the example.

    Returns
    -------
    dict
        ``structure`` (the mean of the groups) and one entry per name of :data:`GROUPS`.

    Raises
    ------
    MiGaborError
        The reference has no energy in any band.
    """
    a = reference if isinstance(reference, BandStatistics) else band_statistics(reference)
    b = image if isinstance(image, BandStatistics) else band_statistics(image)
    e = a.energy
    if not e.sum() > 0:
        raise MiGaborError("structure distance: the reference image has no energy in the "
                           "band-pass bank (a constant image?).")
    weights = {
        "kurtosis": e,
        "magnitude_cv": e,
        "scale_correlation": np.sqrt(e[:-1] * e[1:]),
        "orientation_correlation": np.stack([np.sqrt(e[:, i] * e[:, j]) for i, j in _pairs()], 1),
    }
    diffs = {
        "kurtosis": np.abs(np.log(a.kurtosis) - np.log(b.kurtosis)),
        "magnitude_cv": np.abs(a.magnitude_cv - b.magnitude_cv),
        "scale_correlation": np.abs(a.scale_correlation - b.scale_correlation),
        "orientation_correlation": np.abs(a.orientation_correlation
                                          - b.orientation_correlation),
    }
    out = {g: float(np.sum(weights[g] * diffs[g]) / np.sum(weights[g])) for g in GROUPS}
    return {"structure": float(np.mean([out[g] for g in GROUPS])), **out}


def structure_distance(reference: np.ndarray | BandStatistics,
                       image: np.ndarray | BandStatistics) -> float:
    """The mean over :data:`GROUPS` of :func:`structure_distances`; 0 for identical band
    statistics (identical images, or one image and an affine change of its values)."""
    return structure_distances(reference, image)["structure"]


def _pairs() -> list[tuple[int, int]]:
    """The orientation pairs ``i < j`` of :attr:`BandStatistics.orientation_correlation`."""
    return [(i, j) for i in range(ORIENTATIONS) for j in range(i + 1, ORIENTATIONS)]


def _responses(image: np.ndarray):
    """Per scale, a generator of the scale's ``O`` complex responses, ``(H, W)`` each (one
    inverse FFT per band, on the mirrored ``2H x 2W`` extension, cropped back)."""
    lum = luminance(image)
    h, w = lum.shape
    lum = lum - lum.mean()
    ext = np.block([[lum, lum[:, ::-1]], [lum[::-1], lum[::-1, ::-1]]])
    spectrum = np.fft.fft2(ext)
    bank = _bank(2 * h, 2 * w)
    for s in range(len(SCALES)):
        yield (np.fft.ifft2(spectrum * bank[s, o])[:h, :w] for o in range(ORIENTATIONS))


def _halve(img: np.ndarray) -> np.ndarray:
    """2 x 2 means (an odd last row or column dropped)."""
    h, w = img.shape[0] // 2 * 2, img.shape[1] // 2 * 2
    return img[:h, :w].reshape(h // 2, 2, w // 2, 2).mean(axis=(1, 3))


def _fast_statistics(image: np.ndarray) -> BandStatistics:
    """:func:`band_statistics` with ``fast`` (see there)."""
    lum = luminance(image).astype(np.float32)
    kurt = np.full((len(SCALES), ORIENTATIONS), GAUSSIAN_KURTOSIS)
    skew = np.zeros(kurt.shape)
    cv = np.full(kurt.shape, RAYLEIGH_CV)
    energy = np.zeros(kurt.shape)
    mags = []  # per scale, (O, h_s, w_s)
    for s in range(len(SCALES)):
        if s:
            lum = _halve(lum)
        h, w = lum.shape
        centred_lum = lum - lum.mean()
        ext = np.block([[centred_lum, centred_lum[:, ::-1]],
                        [centred_lum[::-1], centred_lum[::-1, ::-1]]])
        spectrum = np.fft.fft2(ext)
        bank = _bank(2 * h, 2 * w, True)
        ms = []
        for o in range(ORIENTATIONS):
            z = np.fft.ifft2(spectrum * bank[o])[:h, :w]
            x = z.real.ravel()
            x = x - x.mean()
            mag = np.abs(z)
            m = mag.ravel()
            m2 = float(np.mean(x * x))
            energy[s, o] = float(np.mean(m * m))
            if m2 > 0 and m.mean() > 0:
                x2 = x * x
                kurt[s, o] = float(np.mean(x2 * x2)) / (m2 * m2)
                skew[s, o] = float(np.mean(x2 * x)) / m2**1.5
                cv[s, o] = float(m.std() / m.mean())
            ms.append(mag)
        mags.append(np.stack(ms))

    def unit(a: np.ndarray) -> np.ndarray:
        a = a.reshape(a.shape[0], -1).astype(np.float64)
        a = a - a.mean(axis=1, keepdims=True)
        norm = np.sqrt(np.einsum("op,op->o", a, a))
        return a / np.where(norm > 0, norm, 1.0)[:, None]

    scale_corr = []
    for s in range(len(SCALES) - 1):
        coarse = mags[s + 1]
        fine = np.stack([_halve(m) for m in mags[s]])[:, :coarse.shape[1], :coarse.shape[2]]
        scale_corr.append(np.einsum("op,op->o", unit(fine), unit(coarse[:, :fine.shape[1],
                                                                          :fine.shape[2]])))
    units = [unit(m) for m in mags]
    orient_corr = np.array([[np.einsum("p,p->", units[s][i], units[s][j]) for i, j in _pairs()]
                            for s in range(len(SCALES))])
    return BandStatistics(kurt, cv, np.array(scale_corr), orient_corr, energy, skew)


@lru_cache(maxsize=16)
def _bank(h: int, w: int, fast: bool = False) -> np.ndarray:
    """The filters on an ``h x w`` unshifted FFT grid, shape (S, O, h, w), read-only;
    with ``fast`` only the first scale's, float32, shape (O, h, w)
    (:func:`_fast_statistics`)."""
    if fast:
        bank = _filters(h, w, SCALES[:1])[0].astype(np.float32)
    else:
        bank = _filters(h, w, SCALES)
    bank.setflags(write=False)
    return bank


def _filters(h: int, w: int, scales: tuple[float, ...]) -> np.ndarray:
    fy = np.fft.fftfreq(h)[:, None]
    fx = np.fft.fftfreq(w)[None, :]
    radius = np.hypot(fx, fy)
    radius[0, 0] = 1.0  # log(0) avoided; the zero frequency is set to 0 below
    angle = np.arctan2(fy, fx)
    radial = np.exp(-np.log(radius[None] / np.array(scales)[:, None, None]) ** 2
                    / (2.0 * np.log(RADIAL_SIGMA) ** 2))
    radial[:, 0, 0] = 0.0
    theta = np.arange(ORIENTATIONS) * np.pi / ORIENTATIONS
    dtheta = np.angle(np.exp(1j * (angle[None] - theta[:, None, None])))
    angular = np.exp(-dtheta**2 / (2.0 * ANGULAR_SIGMA**2))
    return radial[:, None] * angular[None]
