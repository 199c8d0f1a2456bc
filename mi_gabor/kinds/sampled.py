"""Sampled-frequency noise (Galerne et al. 2012, "Gabor noise by example"): one noise
per channel whose impulses draw their carriers from a table fitted to the spectrum.

The table is :class:`~mi_gabor.spectral_table.SpectralTable` (descriptor format 3). With
independent impulses and uniform random phases, the noise's power spectrum is the
table's distribution (mirrored) convolved with the kernel's own Gaussian spectrum,
whatever the number of bins, at the cost per lookup of one Gabor noise. Filtered, every
impulse's kernel is convolved with the footprint with its own carrier
(:class:`FilteredSampler`, on the same impulses), and the variance kept is the table's
mean of the per-carrier fraction over its
:func:`~mi_gabor.spectral_table.representatives`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import drjit as dr
import numpy as np

from .. import filtering as _filtering
from .. import noise as _noise
from ..spectral_table import SpectralTable, alias_words, half_plane_shape, representatives
from .base import EvalOptions, Layer


class SampledLayer(Layer):
    """A channel's sampled-frequency noise, packed for one Dr.Jit backend.

    Parameters
    ----------
    table : SpectralTable
    seed : int
        The noise's 32-bit seed.
    m : module
        The Dr.Jit array module.
    options : EvalOptions
    """

    kind = "sampled"

    def __init__(self, table: SpectralTable, seed: int, m: Any, options: EvalOptions):
        super().__init__(options)
        self.table = table
        self.words, self.amplitudes, self.representatives = pack(table, m)
        self.seed = seed

    def describe(self) -> str:
        return f"sampled noise ({self.table.side}x{self.table.side} table)"

    def _common(self, X: Sequence[Any]) -> tuple[Any, Any, Any, Any]:
        t = self.table
        Float = type(X[0])
        UInt32 = dr.uint32_array_t(Float)
        sampler = TableSampler(self.words, self.amplitudes, t.side, Float, len(X))
        norm = dr.opaque(Float, t.weight * unit_variance_scale(
            t.bandwidth, t.impulses_per_cell, len(X)))
        return sampler, norm, dr.opaque(UInt32, self.seed), dr.opaque(Float, t.bandwidth)

    def point(self, X: Sequence[Any], active: Any, total: Any) -> Any:
        sampler, norm, seed, a = self._common(X)
        out = _noise.gabor_noise(list(X), a, None, self.table.impulses_per_cell, seed, active,
                                 sampler=sampler)
        return dr.fma(norm, out, total)

    def gradient(self, X: Sequence[Any], active: Any, total: Any,
                 grad: list[Any]) -> tuple[Any, list[Any]]:
        sampler, norm, seed, a = self._common(X)
        g, gy = _noise.gabor_noise(list(X), a, None, self.table.impulses_per_cell, seed, active,
                                   gradient=True, sampler=sampler)
        grad = [dr.fma(norm, gi, acc) for gi, acc in zip(gy, grad)]
        return dr.fma(norm, g, total), grad

    def filtered(self, X: Sequence[Any], footprint: Sequence[Sequence[Any]], active: Any,
                 total: Any, removed_var: Any, evaluated: Any) -> tuple[Any, Any, Any]:
        t = self.table
        sampler, norm, seed, a = self._common(X)
        Float = type(X[0])
        UInt32 = dr.uint32_array_t(Float)
        dim = len(X)
        reps = self.representatives
        fdim = min(dim, 3)
        sigma = _filtering.covariance([f[:fdim] for f in footprint], fdim)
        q, _, amp, kept = _filtering.filtered_kernel(a, None, sigma, fdim)
        filtered = FilteredSampler(sampler, [2.0 * x for x in q], a, fdim)
        if dim == 4:  # time is not filtered: the unfiltered envelope along it
            q = [*q[:3], Float(0.0), *q[3:5], Float(0.0), *q[5:], Float(0.0)]
            q.append(math.pi * a * a)
        share = Float(0.0)
        for i in range(dr.width(reps[2])):
            idx = UInt32(i)
            share = dr.fma(dr.gather(Float, reps[2], idx),
                           filtered.kept(dr.gather(Float, reps[0], idx),
                                         dr.gather(Float, reps[1], idx)), share)
        reach, scale = None, 1.0  # filter_radius as for the Gabor noises
        if self.options.filter_radius > 1.0:
            reach = _filtering.reach(sigma, a, fdim, self.options.filter_radius)
            scale = Float(reach) * (1.0 / _noise.SUBDIVISION[dim])
        kept = kept * share * _filtering.truncation_kept(_filtering.sym_det(q, dim), a, dim,
                                                         scale)
        g = _noise.gabor_noise(list(X), a, None, t.impulses_per_cell, seed, active,
                               envelope=q, sampler=filtered, radius_cells=reach)
        # A select, not a product: a footprint too large for float32 gives inf * 0.
        total = dr.fma(dr.select(active, norm * amp, 0.0), g, total)
        w2 = t.weight * t.weight
        removed_var = removed_var + w2 * (1.0 - dr.select(active, dr.minimum(kept, 1.0), 0.0))
        return total, removed_var, evaluated


class TableSampler:
    """Per-impulse carrier draws from a :class:`~mi_gabor.spectral_table.SpectralTable`
    (Dr.Jit arrays).

    Parameters
    ----------
    words : UInt32
        :func:`~mi_gabor.spectral_table.alias_words` of the table's sampling distribution, opaque.
    amplitudes : Float
        Each bin's amplitude (:meth:`~mi_gabor.spectral_table.SpectralTable.sampling`), opaque.
    side : int
        The table's side.
    Float : type
        The Dr.Jit Float type of the evaluation.
    dim : int
        Dimensions of the noise: carriers get ``dim - 2`` zero components (a slice of the
        solid noise has the 2D noise's spectrum).
    scale : Float or float
        Noise-space units per example pixel (1: the noise is evaluated at ``X``).
    """

    def __init__(self, words: Any, amplitudes: Any, side: int, Float: Any, dim: int,
                 scale: Any = 1.0):
        self.words, self.amplitudes, self.Float, self.dim = words, amplitudes, Float, dim
        self.UInt32 = dr.uint32_array_t(Float)
        rows, cols = half_plane_shape(side)
        self.n = float(rows * cols)
        self.cols = float(cols)
        self.inv_cols = 1.0 / cols
        self.half = float(side // 2)
        self.step = (1.0 / side) / scale  # cycles per noise-space unit per bin

    def draw(self, rng: Any) -> tuple[Any, list[Any], Any, Any]:
        """``(rng, F, phase, amplitude)``: two generator steps (the bin and its coin; the
        phase), two gathers. ``F`` in cycles per noise-space unit, phase in turns."""
        Float, UInt32 = self.Float, self.UInt32
        rng = rng * _noise.LCG_MUL + _noise.LCG_ADD
        t = Float(rng >> 8) * (self.n / 16777216.0)  # uniform in [0, n)
        b = dr.minimum(UInt32(t), UInt32(int(self.n) - 1))
        coin = UInt32((t - Float(b)) * 65536.0)
        w = dr.gather(UInt32, self.words, b)
        b = dr.select(coin < (w & 0xFFFF), b, w >> 16)
        amp = dr.gather(Float, self.amplitudes, b)
        row = dr.floor((Float(b) + 0.5) * self.inv_cols)
        col = Float(b) - row * self.cols
        fx = (col - self.half) * self.step
        fy = row * self.step
        rng = rng * _noise.LCG_MUL + _noise.LCG_ADD
        phase = Float(rng >> 8) * (1.0 / 16777216.0)
        return rng, [fx, fy] + [Float(0.0)] * (self.dim - 2), phase, amp

    __call__ = draw


def unit_variance_scale(bandwidth: Any, impulses_per_cell: Any, dim: int) -> Any:
    """The factor that gives the sampled noise unit variance: with uniform phases the
    kernel's squared integral is ``(1/2) (2 a^2)^(-D/2)`` (no overlap term), so this is
    :func:`mi_gabor.noise.unit_variance_scale` at a carrier far from 0."""
    a2 = bandwidth * bandwidth
    density = impulses_per_cell / _noise.kernel_radius(bandwidth) ** dim
    # Not dr.rsqrt (CPU-dependent bits: see mi_gabor.noise.unit_variance_scale).
    return dr.rcp(dr.sqrt(density * 0.5 * (2.0 * a2) ** (-0.5 * dim)))


def pack(t: SpectralTable, m: Any) -> tuple[Any, Any, tuple[Any, Any, Any]]:
    """The table's alias words (UInt32), bin amplitudes (Float) and
    :func:`~mi_gabor.spectral_table.representatives` (three Floats), opaque arrays of
    the Dr.Jit module ``m``."""
    q, amp = t.sampling()
    words = m.UInt32(alias_words(q))
    amps = m.Float(amp.astype(np.float32).ravel().tolist())
    reps = tuple(m.Float(np.asarray(v, np.float32).tolist()) for v in representatives(t))
    dr.make_opaque(words, amps, *reps)
    return words, amps, reps


class FilteredSampler:
    """:class:`TableSampler` draws for a kernel filtered by a Gaussian footprint
    (:func:`mi_gabor.filtering.filtered_kernel` per impulse): the carrier ``F`` becomes
    ``mu = c0 C1^-1 F`` and the amplitude is multiplied by ``exp(-(e_F - e_mu) / 2)``,
    ``e_F = 2 pi |F|^2 / a^2``, ``e_mu = 4 pi^2 c0 F . mu``; the phase is kept.

    Parameters
    ----------
    base : TableSampler
    inverse : list of Float
        ``C1^-1`` (upper triangle, ``fdim`` = 2 or 3 spatial axes).
    bandwidth : Float or float
        ``a`` of the unfiltered kernel.
    fdim : int
        Spatial axes of the footprint; carriers keep their other components (0).
    """

    def __init__(self, base: TableSampler, inverse: list[Any], bandwidth: Any, fdim: int):
        self.base, self.fdim = base, fdim
        self.c0 = 1.0 / (2.0 * math.pi * bandwidth * bandwidth)
        self.rows = [[inverse[_filtering.sym_index(i, j, fdim)] * self.c0 for j in range(fdim)]
                     for i in range(fdim)]
        self.e_scale = 2.0 * math.pi / (bandwidth * bandwidth)

    def __call__(self, rng: Any) -> tuple[Any, list[Any], Any, Any]:
        rng, F, phase, amp = self.base(rng)
        mu = [F[0] * row[0] + F[1] * row[1] for row in self.rows]  # F has no 3rd component
        f2 = F[0] * F[0] + F[1] * F[1]
        f_mu = F[0] * mu[0] + F[1] * mu[1]
        # e_F - e_mu >= 0; 4 pi^2 c0 = 2 pi / a^2
        e = self.e_scale * (f2 - f_mu)
        return rng, mu + F[self.fdim:], phase, amp * dr.exp(-0.5 * e)

    def kept(self, fx: Any, fy: Any) -> Any:
        """``exp(e_mu - e_F)`` at the carrier ``(fx, fy)``: with ``sqrt(|C0| / |C1|)``,
        the fraction of a random-phase kernel's variance the footprint keeps."""
        mu = [fx * row[0] + fy * row[1] for row in self.rows[:2]]
        return dr.exp(-self.e_scale * (fx * fx + fy * fy - fx * mu[0] - fy * mu[1]))
