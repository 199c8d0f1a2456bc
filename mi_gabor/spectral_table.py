"""A tabulated spectral distribution: the parameters of a sampled-frequency noise.

After Galerne, Lagae, Lefebvre & Drettakis 2012 ("Gabor noise by example"): one Gabor
noise per channel whose impulses each draw their carrier frequency from a table fitted
to the example's power spectrum, and a uniform random phase. With independent impulses
the noise's power spectrum is the table's distribution convolved with the kernel's own
spectrum, whatever the number of spectral components: the cost of a lookup is that of
one noise.

The table is a probability per bin of the half plane of frequencies ``(kx, ky) / side``
(cycles per pixel), ``ky = 0 .. side/2`` by rows, ``kx = -side/2 .. side/2 - 1`` along a
row: a kernel ``cos(2 pi (F . d + phase))`` puts half its power at ``F`` and half at
``-F``, so the half plane covers the whole spectrum. A drawn carrier is its bin's
centre: the kernel's Gaussian blur, as wide as a bin or wider in what the analysis
writes, already smooths the comb (a uniform jitter inside the bin cost 6 % of a lookup
and did not help: bundled examples' median log-spectrum distance 0.159 with, 0.156 without). Bins
are drawn by the alias method (Walker 1977; Vose 1991): one uniform gives a bin and a
coin, one gather of a 32-bit word (the coin's threshold and the alias).

This module is the table (numpy, part of the descriptor's contract, format version 3);
the per-impulse draws that follow it in Dr.Jit are :mod:`mi_gabor.kinds.sampled`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import MiGaborError

#: Stored probabilities are log-quantized to 8 bits over this many decades below the
#: table's largest (0 stands for an empty bin).
LOG_DECADES = 6.0
LEVELS = 255


def half_plane_shape(side: int) -> tuple[int, int]:
    """``(rows, columns)`` of a table of ``side``: ``(side // 2 + 1, side)``."""
    return side // 2 + 1, side


def half_plane_frequencies(side: int) -> tuple[np.ndarray, np.ndarray]:
    """``(fx, fy)`` of every bin centre, cycles per pixel, shape :func:`half_plane_shape`."""
    rows, cols = half_plane_shape(side)
    fx = (np.arange(cols) - side // 2) / side
    fy = np.arange(rows) / side
    return np.broadcast_to(fx[None, :], (rows, cols)), np.broadcast_to(fy[:, None], (rows, cols))


@dataclass(frozen=True)
class SpectralTable:
    """One channel's sampled-frequency Gabor noise.

    Attributes
    ----------
    side : int
        Even, in [4, 128]: the table's bins are ``1 / side`` cycles per pixel wide.
    weight : float
        Standard deviation of the noise (it has unit variance before it), channel units.
    bandwidth : float
        ``a`` of the kernel ``exp(-pi a^2 |d|^2)``, cycles per pixel; its power spectrum
        blurs the table by a Gaussian of standard deviation ``a / (2 sqrt(pi))``.
    impulses_per_cell : int
        Impulse density ``N / r^D`` as for :class:`~mi_gabor.descriptor.GaborNoise`.
    levels : tuple of int
        ``rows * columns`` (:func:`half_plane_shape`) values in [0, 255], row by row:
        0 is an empty bin, ``q >= 1`` the probability
        ``10^(-LOG_DECADES (255 - q) / 254)`` relative to the largest bin's (then
        normalised to sum 1).
    """

    side: int
    weight: float
    bandwidth: float
    impulses_per_cell: int
    levels: tuple[int, ...]
    exponent: float = 1.0

    def sampling(self) -> tuple[np.ndarray, np.ndarray]:
        """The distribution the impulses draw bins from, and each bin's amplitude.

        Bins are drawn with probability ``q ~ p^exponent`` and an impulse in bin ``b``
        has amplitude ``sqrt(p_b / q_b)``: the expected power per bin is still ``p``
        and ``E[amplitude^2] = 1``, but with ``exponent < 1`` the weak bins get drawn
        (with small amplitudes) instead of being left empty in most windows.

        Returns
        -------
        q, amplitude : ndarray, shape :func:`half_plane_shape`
        """
        p = self.probabilities()
        q = np.where(p > 0, p, 0.0) ** self.exponent
        q = np.where(p > 0, q, 0.0)
        q /= q.sum()
        with np.errstate(divide="ignore", invalid="ignore"):
            amp = np.where(q > 0, np.sqrt(p / q), 0.0)
        return q, amp

    def probabilities(self) -> np.ndarray:
        """The bins' probabilities, shape :func:`half_plane_shape`, sum 1."""
        q = np.asarray(self.levels, dtype=np.float64).reshape(half_plane_shape(self.side))
        p = np.where(q > 0, 10.0 ** (-LOG_DECADES * (LEVELS - q) / (LEVELS - 1)), 0.0)
        total = p.sum()
        if not total > 0:
            raise MiGaborError("a spectral table must have at least one non-empty bin.")
        return p / total

    @classmethod
    def from_probabilities(cls, p: np.ndarray, weight: float, bandwidth: float,
                           impulses_per_cell: int, exponent: float = 1.0) -> SpectralTable:
        """Quantize a non-negative half-plane table (any scale) to :attr:`levels`."""
        p = np.asarray(p, dtype=np.float64)
        side = p.shape[-1] if p.ndim else 0
        if (p.shape != half_plane_shape(side) or side % 2 or not p.size
                or not np.all(np.isfinite(p)) or p.min() < 0):
            raise MiGaborError(f"a spectral table must be finite, non-negative, of shape "
                               f"(side/2 + 1, side) with an even side; got shape {p.shape}.")
        top = p.max()
        if not top > 0:
            raise MiGaborError("a spectral table must have at least one non-empty bin.")
        # math.log10 per bin: numpy's log10 rounds differently with AVX-512 (issue 18).
        ratio = p / top
        rel = np.array([math.log10(v) if v > 0 else -math.inf for v in ratio.ravel()]
                       ).reshape(p.shape) / LOG_DECADES  # 0 at the top, -1 six decades down
        q = np.where(p > 0, np.rint(LEVELS + (LEVELS - 1) * rel), 0)
        q = np.clip(q, 0, LEVELS).astype(int)
        return cls(side, float(weight), float(bandwidth), int(impulses_per_cell),
                   tuple(q.ravel().tolist()), float(exponent))

    def spectrum(self) -> np.ndarray:
        """The noise's expected power spectrum on the table's full grid, before weight.

        Returns
        -------
        ndarray, shape (side, side)
            Unshifted (``np.fft.fftfreq(side)`` order, fy along axis 0), each bin the
            power in it (sums to 1, the unit variance): the table mirrored to the whole
            plane, without the kernel's blur.
        """
        p = self.probabilities()
        s = self.side
        full = np.zeros((s, s))
        rows = np.arange(p.shape[0])
        cols = np.arange(s) - s // 2
        for sign in (1, -1):
            full[np.ix_((sign * rows) % s, (sign * cols) % s)] += 0.5 * p
        return full


def alias_words(p: np.ndarray) -> list[int]:
    """The alias table of probabilities ``p`` (flattened) as 32-bit words.

    Word ``i`` is ``(alias_i << 16) | t_i``: bin ``i`` is kept when a 16-bit coin is
    below ``t_i`` (``t_i = 65536`` is written 65535 with ``alias_i = i``), otherwise
    ``alias_i`` is taken. Vose's construction: exact up to the 16-bit coin.
    """
    p = np.asarray(p, dtype=np.float64).ravel()
    n = p.size
    if n > 1 << 16:
        raise MiGaborError(f"a spectral table has at most 65536 bins, got {n}.")
    scaled = p * (n / p.sum())
    prob = np.ones(n)
    alias = np.arange(n)
    small = [i for i in range(n) if scaled[i] < 1.0]
    large = [i for i in range(n) if scaled[i] >= 1.0]
    while small and large:
        s, g = small.pop(), large.pop()
        prob[s], alias[s] = scaled[s], g
        scaled[g] = scaled[g] + scaled[s] - 1.0
        (small if scaled[g] < 1.0 else large).append(g)
    # Left over (rounding): probability 1, their own alias.
    t = np.clip(np.rint(prob * 65536.0), 0, 65536).astype(np.int64)
    full = t >= 65536
    t = np.where(full, 65535, t)
    alias = np.where(full, np.arange(n), alias)
    return ((alias.astype(np.int64) << 16) | t).tolist()


#: Blocks of the half plane (rows, columns) whose mass-weighted mean carriers stand for
#: the table in the kept-variance estimate of a filtered lookup.
REPRESENTATIVE_BLOCKS = (4, 8)


def representatives(t: SpectralTable) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The table summarised by the mass and mean carrier of each block of
    :data:`REPRESENTATIVE_BLOCKS`: ``(fx, fy, mass)``, cycles per pixel, mass summing
    to 1 (empty blocks have mass 0)."""
    p = t.probabilities()
    fx, fy = half_plane_frequencies(t.side)
    rb, cb = REPRESENTATIVE_BLOCKS
    rows = np.array_split(np.arange(p.shape[0]), rb)
    cols = np.array_split(np.arange(p.shape[1]), cb)
    out = []
    for r in rows:
        for c in cols:
            block = np.ix_(r, c)
            m = p[block].sum()
            if m > 0:
                out.append(((p[block] * fx[block]).sum() / m, (p[block] * fy[block]).sum() / m, m))
            else:
                out.append((0.0, 0.0, 0.0))
    a = np.asarray(out)
    return a[:, 0], a[:, 1], a[:, 2]
