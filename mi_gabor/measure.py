"""Measurement: the one home of the spectrum estimators and of the distances between textures.

The analysis (its spectra and its report), the comparisons (metrics, figures) and the tests
all measure through this module. Each estimator answers its own question; the names say
which:

- :func:`periodogram`: the full-resolution spectrum of one small example channel on its
  own grid, without the border cross (through :func:`periodic_component`, Moisan 2011);
- :func:`tile_periodogram`: the mean periodogram of the tiles of a larger image on the
  grid of one tile, to measure a synthesis on exactly an example's frequency bins;
- :func:`welch_spectrum`: Hann-windowed, half-overlapping crops, to compare two images of
  any sizes on one common grid (what the texture metrics use);
- :func:`hann_periodogram`: one Hann-windowed periodogram of a whole image, for spectral
  moments without border leakage;
- :func:`log_spectrum_image`: a log spectrum scaled to [0, 1], for display.

Distances: :func:`total_variation_distance` of normalised spectra on one grid;
:func:`log_spectrum_distance`, :func:`radial_profile_distance` and
:func:`angular_profile_distance` of Welch spectra; :func:`wasserstein1` of value
distributions; :func:`structure_distance` (and :func:`structure_distances`, by group) of
the band statistics that a Gaussian field cannot match (:func:`band_statistics`, kurtosis
and magnitude spread of oriented band-pass responses and their correlations across scales
and orientations; defined in :mod:`mi_gabor.band_statistics`, re-exported here).

Grid and units
--------------
Shifted spectra (``periodogram``, ``tile_periodogram``, ``hann_periodogram``) are
``fftshift``-ed arrays of shape ``(H, W)``: row ``i`` holds ``fy[i]`` and column ``j``
holds ``fx[j]`` in cycles per pixel, the zero frequency at ``(H // 2, W // 2)``. Their
values are ``|F|^2 / (H W)``, an energy density: the mean over the grid is the variance.
Welch spectra are unshifted (DC at ``[0, 0]``, ``np.fft.fftfreq`` order). Orientations
are ``atan2(fy, fx)`` modulo pi.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Re-exported: this module is where the project's distances are found.
from .band_statistics import BandStatistics as BandStatistics
from .band_statistics import band_statistics as band_statistics
from .band_statistics import structure_distance as structure_distance
from .band_statistics import structure_distances as structure_distances
from .errors import MiGaborError

#: Largest Welch crop side, in pixels: enough frequency resolution for the examples'
#: features, and many crops to average over.
MAX_CROP = 64
#: Smallest image side for which a spectrum is estimated at all (crops of 8 pixels).
MIN_SIDE = 16
#: Empty-bin floor of the log spectrum, relative to the example's mean power.
LOG_FLOOR = 1e-3
#: Orientation bins over [0, pi) of the angular profile (7.5 degrees each).
N_ANGLES = 24
#: Rings (in units of 1/crop) below this carry too few frequencies to have an angle.
MIN_ANGULAR_RING = 2


# ----------------------------------------------------------------------------- estimators


@dataclass(frozen=True)
class Periodogram:
    """The unsmoothed spectrum of one channel and its Fourier coefficients.

    Attributes
    ----------
    power : ndarray, shape (H, W)
        ``|F|^2 / (H W)``, fftshift-ed, exactly point-symmetric about the zero frequency.
    fourier : ndarray, shape (H, W), complex
        ``F = fft2(periodic component of the channel)``, fftshift-ed (numpy convention:
        sample ``(row, col)`` sits at texture point ``X = (col, row)``).
    fx, fy : ndarray, shapes (W,) and (H,)
        Frequencies of the columns and rows, cycles per pixel.
    """

    power: np.ndarray
    fourier: np.ndarray
    fx: np.ndarray
    fy: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.power.shape


def frequency_grid(shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Shifted frequencies ``(fx, fy)`` of an ``(H, W)`` grid, cycles per pixel.

    Returns
    -------
    fx : ndarray, shape (W,)
    fy : ndarray, shape (H,)
        Both increasing, with 0 at index ``W // 2`` and ``H // 2``.
    """
    h, w = shape
    return np.fft.fftshift(np.fft.fftfreq(w)), np.fft.fftshift(np.fft.fftfreq(h))


def mirror(spectrum: np.ndarray) -> np.ndarray:
    """Point reflection ``f -> -f`` of a shifted spectrum (the Nyquist row/column of an even
    size maps to itself, as it does in the DFT).

    Parameters
    ----------
    spectrum : ndarray, shape (H, W, ...)
    """
    h, w = spectrum.shape[:2]
    rows = (2 * (h // 2) - np.arange(h)) % h
    cols = (2 * (w // 2) - np.arange(w)) % w
    return spectrum[rows][:, cols]


def symmetrize(spectrum: np.ndarray) -> np.ndarray:
    """``(S + mirror(S)) / 2``: exactly point-symmetric, so that areas come in exact
    mirrored pairs (the FFT's rounding alone breaks the symmetry in the last bit)."""
    return 0.5 * (spectrum + mirror(spectrum))


def periodogram(channel: np.ndarray) -> Periodogram:
    """Periodogram of the periodic component of one channel.

    Parameters
    ----------
    channel : ndarray, shape (H, W)
        Channel values; the mean is removed, so the zero-frequency bin is 0.

    Returns
    -------
    Periodogram
    """
    u = np.asarray(channel, dtype=np.float64)
    p = periodic_component(u - u.mean())
    p -= p.mean()
    h, w = u.shape
    fourier = np.fft.fftshift(np.fft.fft2(p))
    power = symmetrize(np.abs(fourier) ** 2 / (h * w))
    fx, fy = frequency_grid(u.shape)
    return Periodogram(power, fourier, fx, fy)


def tile_periodogram(image: np.ndarray, tile: tuple[int, int]) -> np.ndarray:
    """Mean periodogram of the tiles of a larger image, on the grid of one tile.

    Used to measure a synthesized texture on exactly the example's frequency grid (same
    bins, same resolution), so that energies under the same masks compare directly.

    Parameters
    ----------
    image : ndarray, shape (kH, kW) or (kH, kW, C)
    tile : (H, W)

    Returns
    -------
    ndarray, shape (H, W) or (H, W, C)
        Shifted mean of ``|F|^2 / (H W)`` over the ``k x k`` tiles (periodic component of
        each tile, mean removed per tile).
    """
    img = np.asarray(image, dtype=np.float64)
    if img.ndim == 3:
        return np.stack([tile_periodogram(img[..., c], tile) for c in range(img.shape[2])], -1)
    th, tw = tile
    ky, kx = img.shape[0] // th, img.shape[1] // tw
    total = np.zeros((th, tw))
    for a in range(ky):
        for b in range(kx):
            total += periodogram(img[a * th : (a + 1) * th, b * tw : (b + 1) * tw]).power
    return total / (ky * kx)


def periodic_component(image: np.ndarray) -> np.ndarray:
    """Periodic component of an image, per channel.

    Parameters
    ----------
    image : ndarray, shape (H, W) or (H, W, C)

    Returns
    -------
    periodic : ndarray, same shape, float64
        ``image - smooth``; same mean as ``image``.
    """
    u = np.asarray(image, dtype=np.float64)
    if u.ndim == 3:
        return np.stack([periodic_component(u[..., c]) for c in range(u.shape[2])], axis=-1)
    h, w = u.shape
    # Boundary image v: the jumps across opposite borders (Moisan's eq. 6).
    v = np.zeros_like(u)
    dy = u[-1, :] - u[0, :]
    dx = u[:, -1] - u[:, 0]
    v[0, :] += dy
    v[-1, :] -= dy
    v[:, 0] += dx
    v[:, -1] -= dx
    # s = v / (2 cos(2 pi k/W) + 2 cos(2 pi l/H) - 4) in Fourier space, zero mean.
    cy = np.cos(2.0 * np.pi * np.fft.fftfreq(h))[:, None]
    cx = np.cos(2.0 * np.pi * np.fft.fftfreq(w))[None, :]
    denom = 2.0 * cx + 2.0 * cy - 4.0
    denom[0, 0] = 1.0
    s_hat = np.fft.fft2(v) / denom
    s_hat[0, 0] = 0.0
    return u - np.real(np.fft.ifft2(s_hat))


def crop_size(a: np.ndarray, b: np.ndarray) -> int:
    """Side of the Welch crops for comparing ``a`` and ``b``.

    ``c = min(64, s // 2)`` rounded down to even, ``s`` the smallest side of the two
    images. Half the side, not the whole: a 64 x 64 example then gives 9 overlapping
    crops instead of a single periodogram, whose log has a standard deviation of
    about 0.56 decades and would swamp the distance between methods.

    Raises
    ------
    MiGaborError
        An image side below 16 pixels.
    """
    side = min(np.shape(a)[:2] + np.shape(b)[:2])
    if side < MIN_SIDE:
        raise MiGaborError(
            f"images must be at least {MIN_SIDE}x{MIN_SIDE} pixels for spectral metrics, "
            f"got a side of {side}."
        )
    return min(MAX_CROP, side // 2) // 2 * 2


def welch_spectrum(image: np.ndarray, crop: int) -> np.ndarray:
    """Power spectrum per channel by Welch's method.

    ``S_c(f) = mean_k |DFT(w * (x_kc - m_kc))(f)|^2 / sum(w^2)`` over the crops ``x_k``
    of side ``crop`` taken with stride ``crop / 2`` inside the image (the last one
    flush with the far edge), with ``w`` the 2D periodic Hann window and ``m_kc`` the
    crop's window-weighted mean, so that DC is 0 and a constant leaks nothing. The
    normalisation makes a white noise of variance s^2 measure s^2 at every frequency.

    Parameters
    ----------
    image : ndarray, shape (H, W) or (H, W, C)
    crop : int
        Crop side, at most ``min(H, W)``.

    Returns
    -------
    spectrum : ndarray, shape (C, crop, crop)
        Unshifted (DC at [0, 0], ``np.fft.fftfreq`` order: fy along axis 1, fx along 2).
    """
    img = as_channels(image)
    H, W, _ = img.shape
    ys, xs = _starts(H, crop), _starts(W, crop)
    # The periodic Hann window (scipy's hann(crop, sym=False)), written out: importing
    # scipy.signal costs half a second, which the analysis (it calls this) cannot spare.
    hann = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(crop) / crop)
    win = np.outer(hann, hann)
    views = np.lib.stride_tricks.sliding_window_view(img, (crop, crop), axis=(0, 1))
    crops = views[ys][:, xs].reshape(-1, img.shape[2], crop, crop)  # (K, C, c, c)
    mean = np.einsum("kcij,ij->kc", crops, win) / win.sum()
    windowed = (crops - mean[..., None, None]) * win
    power = np.abs(np.fft.fft2(windowed)) ** 2 / np.sum(win * win)
    return power.mean(axis=0)


def hann_periodogram(img: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hann-windowed periodogram of a whole 2D image, with its frequency grids.

    The window keeps the leakage of the image's borders out of spectral moments.

    Parameters
    ----------
    img : ndarray, shape (H, W)

    Returns
    -------
    power : ndarray, shape (H, W)
        Shifted ``|DFT(w (x - mean x))|^2 / sum(w^2)``.
    fx, fy : ndarray, shape (H, W)
        Frequency of every bin, cycles per pixel.
    """
    img = np.asarray(img, dtype=np.float64)
    window = np.outer(np.hanning(img.shape[0]), np.hanning(img.shape[1]))
    windowed = (img - img.mean()) * window
    power = np.abs(np.fft.fftshift(np.fft.fft2(windowed))) ** 2 / (window**2).sum()
    gx, gy = frequency_grid(img.shape)
    fx = np.broadcast_to(gx[None, :], img.shape).copy()
    fy = np.broadcast_to(gy[:, None], img.shape).copy()
    return power, fx, fy


def log_spectrum_image(img: np.ndarray) -> np.ndarray:
    """Centred log power spectrum of an image, scaled to [0, 1] for display.

    Parameters
    ----------
    img : ndarray, shape (H, W) or (H, W, C)
        A colour image is averaged over its channels first.

    Returns
    -------
    ndarray, shape (H, W)
        ``log10(P + 1e-4 max P)`` of the periodic component (no border cross), min-max
        scaled.
    """
    img = np.asarray(img, dtype=np.float64)
    if img.ndim == 3:
        img = img.mean(axis=2)
    img = periodic_component(img)
    P = np.abs(np.fft.fftshift(np.fft.fft2(img - img.mean()))) ** 2
    L = np.log10(P + P.max() * 1e-4)
    return (L - L.min()) / max(L.max() - L.min(), 1e-12)


# ----------------------------------------------------------------------------- distances


def total_variation_distance(power_a: np.ndarray, power_b: np.ndarray) -> float:
    """Total variation distance between two power spectra normalised to unit sum.

    ``D = 0.5 sum_f |S_a(f) / sum S_a - S_b(f) / sum S_b|``.

    Parameters
    ----------
    power_a, power_b : ndarray, same shape
        Non-negative spectra on the same grid (any layout).

    Returns
    -------
    float
        In [0, 1]: the share of the energy that sits at the wrong frequencies.
    """
    a = np.asarray(power_a, dtype=np.float64)
    b = np.asarray(power_b, dtype=np.float64)
    if a.shape != b.shape or a.sum() <= 0 or b.sum() <= 0:
        raise MiGaborError("spectral distance: spectra must have the same shape and energy.")
    return 0.5 * float(np.abs(a / a.sum() - b / b.sum()).sum())


def log_spectrum_distance(a: np.ndarray, b: np.ndarray) -> float:
    """RMS difference of log10 Welch power spectra, averaged over channels.

    ``D = mean_c sqrt( mean_{f != 0} (log10(S_a,c(f) + e_c) - log10(S_b,c(f) + e_c))^2 )``
    with ``e_c = 1e-3 * mean_{f != 0} S_a,c(f)`` (``a`` is the reference), crops of side
    :func:`crop_size` for both. In decades: 0.3 is a factor 2 on average.
    """
    a, b = check_pair(a, b)
    c = crop_size(a, b)
    return _log_spectrum(welch_spectrum(a, c), welch_spectrum(b, c))


def radial_profile_distance(a: np.ndarray, b: np.ndarray) -> float:
    """L1 distance of the normalised radial energy profiles, averaged over channels.

    ``R_c(k) = sum_{round(|f| c) = k} S_c(f)`` for rings ``k = 1 .. c/2`` (|f| <= 1/2),
    normalised to sum 1; ``D = mean_c sum_k |R_a,c(k) - R_b,c(k)|``, in [0, 2].
    """
    a, b = check_pair(a, b)
    c = crop_size(a, b)
    return _profile_l1(welch_spectrum(a, c), welch_spectrum(b, c), _radial_bins(c))


def angular_profile_distance(a: np.ndarray, b: np.ndarray) -> float:
    """L1 distance of the normalised orientation energy profiles, averaged over channels.

    ``A_c(j) = sum S_c(f)`` over frequencies with ``2 <= |f| c <= c/2`` and
    ``atan2(fy, fx) mod pi`` in bin j of 24 (centred on 0, 7.5 degrees wide), normalised
    to sum 1; ``D = mean_c sum_j |A_a,c(j) - A_b,c(j)|``, in [0, 2].
    """
    a, b = check_pair(a, b)
    c = crop_size(a, b)
    return _profile_l1(welch_spectrum(a, c), welch_spectrum(b, c), _angular_bins(c))


def spectral_distances(a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    """The three Welch-spectrum distances of ``b`` against the reference ``a``, from one
    estimation of each spectrum.

    Returns
    -------
    dict
        ``log_spectrum`` (:func:`log_spectrum_distance`), ``radial_profile``
        (:func:`radial_profile_distance`) and ``angular_profile``
        (:func:`angular_profile_distance`).
    """
    a, b = check_pair(a, b)
    c = crop_size(a, b)
    sa, sb = welch_spectrum(a, c), welch_spectrum(b, c)
    return {
        "log_spectrum": _log_spectrum(sa, sb),
        "radial_profile": _profile_l1(sa, sb, _radial_bins(c)),
        "angular_profile": _profile_l1(sa, sb, _angular_bins(c)),
    }


def wasserstein1(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Wasserstein-1 distance between the value distributions of each channel.

    ``W1_c = integral |F_a,c(v) - F_b,c(v)| dv`` with ``F`` the empirical CDFs of the
    pixel values (on their 0-1 scale); a shift of all values by ``s`` gives ``|s|``.

    Parameters
    ----------
    a, b : ndarray, shape (H, W) or (H, W, C)
        Any sizes, the same number of channels.

    Returns
    -------
    w1 : ndarray, shape (C,)
    """
    from scipy.stats import wasserstein_distance  # here: scipy.stats costs ~0.5 s to import

    A, B = check_pair(a, b)
    return np.array(
        [wasserstein_distance(A[..., c].ravel(), B[..., c].ravel()) for c in range(A.shape[2])]
    )


# ----------------------------------------------------------------------------- helpers


def _log_spectrum(sa: np.ndarray, sb: np.ndarray) -> float:
    """:func:`log_spectrum_distance` from two spectra of shape (C, c, c)."""
    nz = np.ones(sa.shape[1:], dtype=bool)
    nz[0, 0] = False
    # An absolute epsilon too, so that a constant example does not give log(0).
    floor = LOG_FLOOR * sa[:, nz].mean(axis=1) + 1e-20
    la = np.log10(sa[:, nz] + floor[:, None])
    lb = np.log10(sb[:, nz] + floor[:, None])
    return float(np.mean(np.sqrt(np.mean((la - lb) ** 2, axis=1))))


def _profile_l1(sa: np.ndarray, sb: np.ndarray, bins: tuple[np.ndarray, int]) -> float:
    """Mean over channels of the L1 distance of binned, normalised spectra."""
    index, n = bins
    keep = index >= 0
    dists = []
    for a, b in zip(sa, sb, strict=True):
        pa = _normalise(np.bincount(index[keep], a[keep], minlength=n))
        pb = _normalise(np.bincount(index[keep], b[keep], minlength=n))
        dists.append(np.abs(pa - pb).sum())
    return float(np.mean(dists))


def _normalise(p: np.ndarray) -> np.ndarray:
    """``p / sum(p)``; uniform when the sum is 0 (a constant channel has no shape)."""
    total = p.sum()
    return p / total if total > 0 else np.full(p.shape, 1.0 / p.size)


def _frequencies(c: int) -> tuple[np.ndarray, np.ndarray]:
    """(fy, fx) grids, cycles per pixel, in the layout of :func:`welch_spectrum`."""
    f = np.fft.fftfreq(c)
    return f[:, None] * np.ones((1, c)), np.ones((c, 1)) * f[None, :]


def _radial_bins(c: int) -> tuple[np.ndarray, int]:
    """Ring index ``round(|f| c) - 1`` per frequency (-1 for DC and |f| > 1/2)."""
    fy, fx = _frequencies(c)
    ring = np.rint(np.hypot(fy, fx) * c).astype(np.int64)
    index = np.where((ring >= 1) & (ring <= c // 2), ring - 1, -1)
    return index, c // 2


def _angular_bins(c: int) -> tuple[np.ndarray, int]:
    """Orientation bin per frequency (-1 outside the annulus ``2 <= |f| c <= c/2``)."""
    fy, fx = _frequencies(c)
    radius = np.hypot(fy, fx) * c
    theta = np.mod(np.arctan2(fy, fx), np.pi)
    # Bins centred on multiples of pi / N so that the axes fall mid-bin.
    index = np.floor(theta / (np.pi / N_ANGLES) + 0.5).astype(np.int64) % N_ANGLES
    index = np.where((radius >= MIN_ANGULAR_RING) & (radius <= c / 2), index, -1)
    return index, N_ANGLES


def _starts(n: int, crop: int) -> np.ndarray:
    """Crop starts with stride crop/2 in [0, n - crop], the last flush with the end."""
    starts = list(range(0, n - crop + 1, max(1, crop // 2)))
    if starts[-1] != n - crop:
        starts.append(n - crop)
    return np.array(starts)


def as_channels(image: np.ndarray) -> np.ndarray:
    """The image as float64 ``(H, W, C)`` (a gray image gets ``C = 1``).

    Raises
    ------
    MiGaborError
        Any other number of axes, or an empty image.
    """
    img = np.asarray(image, dtype=np.float64)
    if img.ndim == 2:
        img = img[..., None]
    if img.ndim != 3 or min(img.shape) < 1:
        raise MiGaborError(f"image must have shape (H, W) or (H, W, C), got {np.shape(image)}.")
    return img


def check_pair(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both images as float64 ``(H, W, C)``, checked to have the same ``C`` and finite
    values (the first is called the example, the second the synthesized image)."""
    A, B = as_channels(a), as_channels(b)
    if A.shape[2] != B.shape[2]:
        raise MiGaborError(
            f"the images have {A.shape[2]} and {B.shape[2]} channels; compare like with like."
        )
    for name, x in (("example", A), ("synthesized", B)):
        if not np.all(np.isfinite(x)):
            raise MiGaborError(f"the {name} image has non-finite pixel values.")
    return A, B
