"""Fidelity metrics beyond the spectral distances: what a viewer sees go wrong.

Each answers one question about a synthesized texture against its example (any sizes):

- :func:`spectrum_tv`: which share of the energy sits at the wrong frequencies (total
  variation distance of the normalised Welch spectra);
- :func:`radial_frequency_ratio`: is it softer or coarser (mean radial frequency,
  synthesized over example; 1 is right, below 1 is blurrier);
- :func:`structure`: is it as elongated, the same way (global structure tensor:
  anisotropy and dominant orientation);
- :func:`verbatim_fraction`: does it copy the example (share of its 8 x 8 patches found
  in the example, toroidally, at any offset, within a mean absolute difference of
  2/255; quilting copies most of its output, a procedural texture nothing);
- :func:`out_of_gamut_fraction`: does it make colours the example does not have (share
  of pixels more than Delta E76 10 from every colour of the example).

Structure is measured on the mean of the sRGB channels (a lightness proxy); spectra per
channel, as in :mod:`mi_gabor.measure`.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.spatial import cKDTree

from mi_gabor.measure import (
    as_channels,
    check_pair,
    crop_size,
    total_variation_distance,
    welch_spectrum,
)

#: Patch side and tolerance of the verbatim-copy test.
PATCH = 8
COPY_TOLERANCE = 2.0 / 255.0
#: A patch whose mean absolute deviation from its mean is at most this many copy
#: tolerances is flat: :func:`verbatim_fraction` does not count it.
FLAT = 2.0
#: A pixel farther than this (Delta E76) from every example colour is out of gamut.
GAMUT_DELTA_E = 10.0

#: Keys of :func:`fidelity_metrics`.
KEYS = (
    "spectrum_tv",
    "radial_frequency_ratio",
    "anisotropy_difference",
    "orientation_difference_deg",
    "verbatim_fraction",
    "out_of_gamut_fraction",
)


def spectrum_tv(a: np.ndarray, b: np.ndarray) -> float:
    """Total variation distance of the normalised Welch spectra, mean over channels.

    Spectra as :func:`mi_gabor.measure.welch_spectrum` with :func:`crop_size` crops,
    the zero frequency left out; in [0, 1].
    """
    A, B = check_pair(a, b)
    c = crop_size(A, B)
    sa, sb = welch_spectrum(A, c), welch_spectrum(B, c)
    return _tv(sa, sb)


def radial_frequency_ratio(a: np.ndarray, b: np.ndarray) -> float:
    """Mean radial frequency of ``b`` over that of ``a``.

    ``r = sum_f |f| S(f) / sum_f S(f)`` (cycles per pixel, zero frequency left out) of
    the Welch spectrum summed over channels. Below 1: ``b`` is softer or coarser.
    """
    A, B = check_pair(a, b)
    c = crop_size(A, B)
    return _mean_radius(welch_spectrum(B, c)) / _mean_radius(welch_spectrum(A, c))


def structure(image: np.ndarray) -> tuple[float, float]:
    """Anisotropy and dominant orientation of the global structure tensor.

    ``J = mean(grad I grad I^T)`` over the image (central differences of the channel
    mean ``I``); anisotropy ``(l1 - l2) / (l1 + l2)`` of its eigenvalues, in [0, 1]
    (0: no preferred direction); orientation of the main gradient direction,
    ``atan2(2 Jxy, Jxx - Jyy) / 2``, in degrees modulo 180 (lines run across it).

    Returns
    -------
    anisotropy : float
    orientation_deg : float
    """
    lum = as_channels(image).mean(axis=2)
    gy, gx = np.gradient(lum)
    jxx, jyy, jxy = (gx * gx).mean(), (gy * gy).mean(), (gx * gy).mean()
    trace = jxx + jyy
    if trace <= 0:
        return 0.0, 0.0
    diff = np.hypot(jxx - jyy, 2 * jxy)
    angle = 0.5 * np.degrees(np.arctan2(2 * jxy, jxx - jyy)) % 180.0
    return float(diff / trace), float(angle)


def orientation_difference(a_deg: float, b_deg: float) -> float:
    """Difference of two orientations modulo 180 degrees, in [0, 90]."""
    d = abs(a_deg - b_deg) % 180.0
    return float(min(d, 180.0 - d))


def verbatim_fraction(
    example: np.ndarray, synthesized: np.ndarray, *, patch: int = PATCH,
    tolerance: float = COPY_TOLERANCE,
) -> float:
    """Share of the synthesized image's patches that the example holds verbatim.

    The synthesized image is cut into non-overlapping ``patch x patch`` patches; each is
    compared with every ``patch x patch`` patch of the example at any offset, the
    example wrapping around its borders, and counts as copied when the mean absolute
    difference over its pixels and channels is at most ``tolerance``. A flat patch (its
    mean absolute deviation from its own mean at most ``FLAT * tolerance``) matches any
    flat part of the example whatever made it, so it proves no copy: flat patches are
    left out of the count (and of the share's denominator; 0 if every patch is flat).
    Measured on brick (256^2, seeds 0-1): random phase with the exact histogram 28-29 %
    copies with flat patches counted, 0.2 % without; the Gaussian oracle 26-27 %, 0;
    quilting (which copies) 97 %, 94 %.

    Most candidates are ruled out by a bound: the mean absolute difference is at least
    the mean over the patch's four quadrants of the absolute difference of their means.
    """
    A, B = check_pair(example, synthesized)
    h, w, c = A.shape
    q = patch // 2
    wrapped = np.pad(A, ((0, patch - 1), (0, patch - 1), (0, 0)), mode="wrap")
    windows = np.lib.stride_tricks.sliding_window_view(wrapped, (patch, patch), axis=(0, 1))
    windows = windows[:h, :w].reshape(h * w, c, patch, patch)
    ex_quads = _quadrant_means(windows, q)  # (N, 4 c)
    rows, cols = B.shape[0] // patch, B.shape[1] // patch
    if rows == 0 or cols == 0:
        return 0.0
    out = B[: rows * patch, : cols * patch].reshape(rows, patch, cols, patch, c)
    out = out.transpose(0, 2, 4, 1, 3).reshape(rows * cols, c, patch, patch)
    flat = np.abs(out - out.mean(axis=(1, 2, 3), keepdims=True)).mean(axis=(1, 2, 3)) \
        <= FLAT * tolerance
    out = out[~flat]
    if len(out) == 0:
        return 0.0
    out_quads = _quadrant_means(out, q)
    copied = 0
    for k in range(len(out)):
        bound = np.abs(ex_quads - out_quads[k]).mean(axis=1)
        cand = np.nonzero(bound <= tolerance)[0]
        if len(cand):
            mad = np.abs(windows[cand] - out[k]).mean(axis=(1, 2, 3))
            copied += bool((mad <= tolerance).any())
    return copied / len(out)


def out_of_gamut_fraction(
    example: np.ndarray, synthesized: np.ndarray, *, delta_e: float = GAMUT_DELTA_E
) -> float:
    """Share of the synthesized pixels more than ``delta_e`` (CIE76) from every example
    colour.

    Colours are sRGB-encoded, clipped to [0, 1] as displayed (gray as R = G = B), and
    compared in CIELAB (D65); the example's colours are its pixels' (8-bit rounded).
    """
    A, B = check_pair(example, synthesized)
    lab_a = _lab(np.unique(np.rint(np.clip(A.reshape(-1, A.shape[2]), 0, 1) * 255), axis=0)
                 / 255.0)
    lab_b = _lab(np.clip(B.reshape(-1, B.shape[2]), 0, 1))
    dist, _ = cKDTree(lab_a).query(lab_b, distance_upper_bound=delta_e)
    return float(np.mean(~(dist <= delta_e)))


def fidelity_metrics(example: np.ndarray, synthesized: np.ndarray) -> dict[str, float]:
    """Every metric of this module, keys :data:`KEYS`.

    ``anisotropy_difference`` is synthesized minus example (negative: rounder);
    ``orientation_difference_deg`` in [0, 90].
    """
    A, B = check_pair(example, synthesized)
    c = crop_size(A, B)
    sa, sb = welch_spectrum(A, c), welch_spectrum(B, c)
    an_a, or_a = structure(A)
    an_b, or_b = structure(B)
    return {
        "spectrum_tv": _tv(sa, sb),
        "radial_frequency_ratio": _mean_radius(sb) / _mean_radius(sa),
        "anisotropy_difference": an_b - an_a,
        "orientation_difference_deg": orientation_difference(or_a, or_b),
        "verbatim_fraction": verbatim_fraction(A, B),
        "out_of_gamut_fraction": out_of_gamut_fraction(A, B),
    }


# ----------------------------------------------------------------------------- helpers


def _tv(sa: np.ndarray, sb: np.ndarray) -> float:
    out = []
    for a, b in zip(sa, sb, strict=True):
        a, b = a.copy(), b.copy()
        a[0, 0] = b[0, 0] = 0.0
        if a.sum() <= 0 or b.sum() <= 0:
            out.append(0.0 if a.sum() == b.sum() else 1.0)
        else:
            out.append(total_variation_distance(a, b))
    return float(np.mean(out))


def _mean_radius(spectrum: np.ndarray) -> float:
    c = spectrum.shape[-1]
    f = np.fft.fftfreq(c)
    radius = np.hypot(f[:, None], f[None, :])
    total = spectrum.sum(axis=0)
    total[0, 0] = 0.0
    s = total.sum()
    return float((radius * total).sum() / s) if s > 0 else 0.0


def _quadrant_means(patches: np.ndarray, q: int) -> np.ndarray:
    """(N, c, p, p) -> (N, 4 c): the means of the four q x q quadrants per channel."""
    n, c = patches.shape[:2]
    quads = [patches[:, :, i:i + q, j:j + q].mean(axis=(2, 3))
             for i in (0, q) for j in (0, q)]
    return np.concatenate(quads, axis=1).reshape(n, 4 * c)


def _lab(rgb: np.ndarray) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # colour-science warns that matplotlib is absent
        import colour
    if rgb.shape[1] == 1:
        rgb = np.repeat(rgb, 3, axis=1)
    return colour.XYZ_to_Lab(colour.sRGB_to_XYZ(rgb))
