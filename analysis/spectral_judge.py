"""The distances a synthesis will be judged by, predicted from the closed-form spectrum.

The fit (:mod:`.spectral_fit`) minimises the Whittle loss of each decorrelated channel
on its own grid. The texture metrics (:mod:`mi_gabor.measure`) compare something else:
the Welch spectra (Hann-windowed crops of side :func:`mi_gabor.measure.crop_size`) of
the *RGB* channels, in log scale (:func:`~mi_gabor.measure.log_spectrum_distance`) and
as normalised energy (the total-variation distance). This module predicts those two
distances for a set of fitted noises without synthesizing anything: the expected Welch
spectrum of a sum of independent Gabor noises is their closed-form spectrum on the
crop's grid widened by the Hann window's kernel
(:class:`.spectral_model.SpectralGrid` with ``HANN_WIDENING``), an RGB channel's is the
sum of the decorrelated channels' weighted by the squared colour basis, and a cosine
wave's (random phase over the crops) is the window's squared transform at its
frequency. The fit uses it to decide whether a noise beyond the base budget is worth
its cost.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from mi_gabor.descriptor import CosineWave
from mi_gabor.measure import LOG_FLOOR, crop_size, welch_spectrum

from . import reproducible as rp
from .spectral_model import HANN_WIDENING, SpectralGrid


class Judge:
    """Predicted log-spectrum distance and spectrum TV of fitted noises.

    Parameters
    ----------
    channels : ndarray, shape (H, W, n)
        The decorrelated channels of the example (zero mean).
    mixing : ndarray, shape (3, n)
        Colour basis (channels -> RGB); the example's RGB is ``channels @ mixing.T``
        (its mean does not matter to the spectra).
    cosines : sequence of sequence of CosineWave
        Per channel, its cosine waves (kept out of the fit, but in the spectrum).
    gray : bool
        The example is grayscale: judged on one channel (its R = G = B).
    """

    def __init__(self, channels: np.ndarray, mixing: np.ndarray,
                 cosines: Sequence[Sequence[CosineWave]], gray: bool = False):
        values = np.asarray(channels, dtype=float)
        self.mixing = np.asarray(mixing, dtype=float).reshape(3, -1)
        rgb = np.einsum("...k,rk->...r", values, self.mixing)
        if gray:
            rgb = rgb[..., :1]
        self.rgb_channels = rgb.shape[2]
        c = crop_size(rgb, rgb)
        self.crop = c
        self.grid = SpectralGrid((c, c), widening=HANN_WIDENING)
        self.target = welch_spectrum(rgb, c)  # (C, c, c), unshifted
        nz = np.ones((c, c), bool)
        nz[0, 0] = False
        self._nz = nz
        self._floor = LOG_FLOOR * self.target[:, nz].mean(axis=1) + 1e-20
        self._log_target = rp.log10(self.target[:, nz] + self._floor[:, None])
        self._target_norm = self.target[:, nz] / self.target[:, nz].sum(axis=1)[:, None]
        self._weights = (self.mixing**2)[: self.rgb_channels]  # (C, n)
        # A channel with cosine waves is not a Gaussian field (nor is H the Gaussian's
        # map to its values): H counts as linear there.
        self._hermite = [_hermite_coefficients(values[..., k])
                         if not (k < len(cosines) and cosines[k]) else np.zeros(0)
                         for k in range(values.shape[2])]
        # The Hann window's kernel on the crop's grid, (1/6, 2/3, 1/6) per axis, applied
        # to a spectrum made on that grid: a product with its transform at every lag.
        lag = 2.0 / 3.0 + np.cos(2.0 * np.pi * np.arange(c) / c) / 3.0
        self._lag_window = np.outer(lag, lag)
        self._base = np.zeros_like(self.target)
        for k, waves in enumerate(cosines):
            if waves:
                s = sum(_cosine_welch(w, c) for w in waves)
                self._base += self._weights[:, k, None, None] * s[None]

    def loss_h(self, thetas: Sequence[np.ndarray],
               tv_weight: float = 0.0) -> tuple[float, list[np.ndarray]]:
        """The predicted log-spectrum distance (plus ``tv_weight`` times the predicted TV)
        of every channel's packed noises, each through its H
        (:meth:`channel_spectrum_h`), and its gradient with respect to every packed
        parameter (per channel, shape (K, 6))."""
        n_bins = self.crop * self.crop
        fwd, total = [], self._base.copy()
        for k, th in enumerate(thetas):
            if len(th) == 0:
                fwd.append(None)
                continue
            sk, cache = self.grid.spectrum(th)
            lin = np.fft.ifftshift(sk)
            var = lin.mean()
            a = self._hermite[k]
            out = a[0] ** 2 * lin / var if len(a) else lin
            state = None
            if len(a) >= 2 and var > 0:
                rho = np.real(np.fft.ifft2(lin)) / var
                coef = np.cumprod(np.arange(1, len(a) + 1, dtype=float))[1:] * a[1:] ** 2
                x = _power_series(rho, coef, 2)
                spec = np.real(np.fft.fft2(x * self._lag_window))
                out = out + np.maximum(spec, 0.0)
                state = (rho, coef, spec > 0)
            fwd.append((cache, lin, var, a, state))
            total += self._weights[:, k, None, None] * out[None]
        m = total[:, self._nz] + self._floor[:, None]
        diff = rp.log10(m) - self._log_target
        rms = np.sqrt(np.mean(diff**2, axis=1))
        value = float(np.mean(rms))
        dm = np.zeros_like(total)
        dm[:, self._nz] = (diff / (np.maximum(rms, 1e-12)[:, None] * diff.shape[1] * len(rms))
                           / (m * math.log(10.0)))
        if tv_weight > 0:
            # + tv_weight * mean_r TV_r, TV_r = 0.5 sum_f |m_f / S - t_f|, S = sum_f m_f.
            raw = total[:, self._nz]
            sums = np.maximum(raw.sum(axis=1), 1e-300)[:, None]
            sign = np.sign(raw / sums - self._target_norm)
            value += tv_weight * float(np.mean(
                0.5 * np.abs(raw / sums - self._target_norm).sum(axis=1)))
            dtv = 0.5 * (sign - np.sum(sign * raw, axis=1, keepdims=True) / sums) / sums
            dm[:, self._nz] += tv_weight * dtv / len(rms)
        grads = []
        for k, f in enumerate(fwd):
            if f is None:
                grads.append(np.zeros((0, 6)))
                continue
            cache, lin, var, a, state = f
            g = np.einsum("r,rij->ij", self._weights[:, k], dm)
            if not len(a):
                grads.append(self.grid.gradient(cache, np.fft.fftshift(g)))
                continue
            a1 = a[0] ** 2
            glin = a1 / var * g
            gvar = -a1 / var**2 * float(np.sum(g * lin))
            if state is not None:
                rho, coef, pos = state
                gx = np.real(np.fft.fft2(g * pos)) * self._lag_window
                grho = gx * _power_series(rho, coef * np.arange(2, len(coef) + 2), 1)
                glin = glin + np.real(np.fft.ifft2(grho)) / var
                gvar -= float(np.sum(grho * rho)) / var
            glin = glin + gvar / n_bins
            grads.append(self.grid.gradient(cache, np.fft.fftshift(glin)))
        return value, grads

    def judged(self, thetas: Sequence[np.ndarray]) -> tuple[float, float]:
        """:meth:`distances` of every channel's packed noises, each through its H."""
        return self.distances([self.channel_spectrum_h(th, k) if len(th) else None
                               for k, th in enumerate(thetas)])

    def channel_spectrum_h(self, thetas: np.ndarray, k: int) -> np.ndarray:
        """:meth:`channel_spectrum` of channel ``k`` after its histogram map.

        H is taken as the map that sends a Gaussian field onto the example channel's
        values (``F^-1(Phi(x / sigma))``, which H approximates); through it a Gaussian
        field of correlation ``rho`` has the covariance ``sum_n n! a_n^2 rho^n``
        (Hermite coefficients ``a_n`` of the map): the linear term keeps the spectrum's
        shape, the others spread its energy to self-convolutions, which the log
        distance sees where the spectrum is low."""
        lin = self.channel_spectrum(thetas)
        var = lin.mean()
        a = self._hermite[k]
        if var <= 0 or len(a) < 2:
            return lin
        rho = np.real(np.fft.ifft2(lin)) / var  # autocorrelation on the crop's torus
        fact = np.cumprod(np.arange(1, len(a) + 1, dtype=float))
        higher = _power_series(rho, fact[1:] * a[1:] ** 2, 2)
        spec = np.real(np.fft.fft2(higher * self._lag_window))
        return a[0] ** 2 * lin / var + np.maximum(spec, 0.0)

    def channel_spectrum(self, thetas: np.ndarray) -> np.ndarray:
        """Expected Welch spectrum (unshifted, (c, c)) of one channel's packed noises."""
        if len(thetas) == 0:
            return np.zeros((self.crop, self.crop))
        return np.fft.ifftshift(self.grid.spectrum(thetas)[0])

    def distances(self, spectra: Sequence[np.ndarray | None]) -> tuple[float, float]:
        """``(log-spectrum distance, spectrum TV)`` of the RGB spectrum made of the
        channels' expected Welch spectra (:meth:`channel_spectrum`; None: no noise)."""
        total = self._base.copy()
        for k, s in enumerate(spectra):
            if s is not None:
                total += self._weights[:, k, None, None] * s[None]
        m = total[:, self._nz]
        lm = rp.log10(m + self._floor[:, None])
        log_d = float(np.mean(np.sqrt(np.mean((self._log_target - lm) ** 2, axis=1))))
        sums = m.sum(axis=1)
        if np.any(sums <= 0):
            return log_d, 1.0
        tv = float(np.mean(0.5 * np.abs(self._target_norm - m / sums[:, None]).sum(axis=1)))
        return log_d, tv


def _cosine_welch(wave: CosineWave, c: int) -> np.ndarray:
    """Expected Hann-windowed crop periodogram (``welch_spectrum``'s units, unshifted) of
    ``a cos(2 pi f . X + phase)`` at a random crop position: ``a^2 / 4`` times the
    window's squared transform at ``k - f c`` and at ``k + f c``."""
    n = np.arange(c)
    win = 0.5 - 0.5 * np.cos(2.0 * np.pi * n / c)
    k = np.fft.fftfreq(c) * c

    def transform(offset: np.ndarray) -> np.ndarray:
        return np.abs(np.einsum("kn,n->k", np.exp(-2j * np.pi * np.outer(offset, n) / c),
                                win)) ** 2

    fx, fy = wave.frequency
    s = np.zeros((c, c))
    for sign in (1.0, -1.0):
        s += np.outer(transform(k - sign * fy * c), transform(k - sign * fx * c))
    return s * wave.amplitude**2 / 4.0 / (win * win).sum() ** 2


def _power_series(x: np.ndarray, coef: np.ndarray, lowest: int) -> np.ndarray:
    """``sum_n coef[n] x^(n + lowest)`` by Horner's rule: the polish evaluates it on the
    crop's grid at every step, and ``x ** n`` per term cost a third of a cold analysis's
    judged polish."""
    acc = np.full_like(x, coef[-1])
    for c in coef[-2::-1]:
        acc = acc * x + c
    return acc * x**lowest


def _hermite_coefficients(values: np.ndarray, order: int = 8) -> np.ndarray:
    """Hermite coefficients ``a_1 .. a_order`` (probabilists') of ``g(z) = F^-1(Phi(z))``,
    ``F`` the empirical distribution of ``values``: ``g(Z) = sum a_n He_n(Z)``."""
    from scipy.special import ndtr

    v = np.sort(np.asarray(values, dtype=float).ravel())
    if v.size < 2 or v[-1] == v[0]:
        return np.zeros(0)
    z, w = rp.hermegauss(64)
    w = w / w.sum()
    g = np.interp(ndtr(z) * v.size - 0.5, np.arange(v.size), v)
    coef = np.empty(order)
    he_prev, he = np.ones_like(z), z.copy()
    fact = 1.0
    for n in range(1, order + 1):
        fact *= n
        coef[n - 1] = np.sum(w * g * he) / fact
        he_prev, he = he, z * he - n * he_prev
    return coef

