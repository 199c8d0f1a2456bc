"""The Gabor-noise kernel as it was before issue 9 (commit c95cbe5), frozen: the yardstick
of ``mi-gabor bench``'s ``points_per_s_vs_original``.

Nothing renders or analyses with it. The issue's throughput target is a ratio to this
kernel ("points per second on the bench descriptor >= 2x today's"); a ratio measured
against a figure from another day on a shared machine moved by +-10 % with the
neighbours' load, so the bench times this kernel and the current one alternately in one
process, on the same points, through the same :class:`~mi_gabor.texture.ProceduralTexture`
(H, PCA and sRGB included), and divides the fastest of each.

The original: cells of side ``r`` (3^D around a point), ``N`` impulses per cell, three
LCG draws per impulse (two positions, a weight uniform in [-1, 1]), Dr.Jit's ``exp`` and
``cos``.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator, Sequence
from typing import Any

import drjit as dr

from .. import noise as _noise

_WEIGHT_MOMENT2 = 1.0 / 3.0  # weights uniform in [-1, 1]
_INV_2_24 = 1.0 / 16777216.0


def unit_variance_scale(bandwidth: Any, frequency: Any, impulses_per_cell: Any,
                        dim: int) -> Any:
    """The original kernel's normalisation (``E[w^2] = 1/3``)."""
    a2 = bandwidth * bandwidth
    r = _noise.kernel_radius(bandwidth)
    density = impulses_per_cell / r**dim
    integral = 0.5 * (2.0 * a2) ** (-0.5 * dim) * (1.0 + dr.exp(-2.0 * math.pi * frequency**2 / a2))
    return dr.rsqrt(density * _WEIGHT_MOMENT2 * integral)


def gabor_noise(y: Sequence[Any], bandwidth: Any, carrier: Sequence[Any] | None,
                impulses_per_cell: Any, seed: Any, active: Any = True,
                unroll_rows: bool | None = None) -> Any:
    """The original point-sampled kernel (same arguments as :func:`mi_gabor.noise.gabor_noise`
    without ``envelope`` and ``gradient``; ``unroll_rows`` is accepted and ignored: the
    original had no rows of sub-cells)."""
    Float = type(y[0])
    UInt32 = dr.uint32_array_t(Float)
    Int32 = dr.int32_array_t(Float)
    dim = len(y)
    radius = _noise.kernel_radius(bandwidth)
    inv_radius = dr.rcp(radius)
    scaled = [yi * inv_radius for yi in y]
    cell = [dr.floor(s) for s in scaled]
    frac = [s - c for s, c in zip(scaled, cell)]
    cell_u = [UInt32(Int32(c)) for c in cell]
    pa2r2 = math.pi * bandwidth * bandwidth * radius * radius
    two_pi_fr = None if carrier is None else [2.0 * math.pi * radius * f for f in carrier]
    n_cells = 3**dim

    def outer_body(c, acc):
        offsets, rest = [], c
        for _ in range(dim):
            offsets.append(Int32(rest % 3) - 1)
            rest = rest // 3
        h = UInt32(seed)
        for cu, o in zip(cell_u, offsets):
            h = _noise.hash_u32(h ^ (cu + UInt32(o)))
        rel = [f - Float(o) for f, o in zip(frac, offsets)]

        def impulse(i, rng, acc):
            r2, phase = Float(0.0), Float(0.0)
            for k in range(dim):
                rng = rng * 1664525 + 1013904223
                d = rel[k] - Float(rng >> 8) * _INV_2_24
                r2 = dr.fma(d, d, r2)
                if two_pi_fr is not None:
                    phase = dr.fma(two_pi_fr[k], d, phase)
            rng = rng * 1664525 + 1013904223
            weight = dr.fma(Float(rng >> 8), 2.0 * _INV_2_24, -1.0)
            value = weight * dr.exp(-pa2r2 * r2)
            if two_pi_fr is not None:
                value = value * dr.cos(phase)
            return i + 1, rng, acc + dr.select(r2 < 1.0, value, 0.0)

        rng = _noise.hash_u32(h)
        if isinstance(impulses_per_cell, int) and impulses_per_cell <= _noise.UNROLL_IMPULSES:
            for i in range(impulses_per_cell):
                _, rng, acc = impulse(i, rng, acc)
        else:
            _, _, acc = dr.while_loop(
                state=(UInt32(0), rng, acc),
                cond=lambda i, rng, acc: (i < impulses_per_cell) & active,
                body=impulse, labels=("i", "rng", "acc"), max_iterations=-1)
        return c + 1, acc

    _, acc = dr.while_loop(
        state=(UInt32(0), dr.zeros(Float, dr.width(y[0]))),
        cond=lambda c, acc: (c < n_cells) & active,
        body=outer_body, labels=("cell", "acc"), max_iterations=-1)
    return acc


@contextlib.contextmanager
def original_kernel() -> Iterator[None]:
    """Within the block, :mod:`mi_gabor.noise`'s point-sampled kernel and normalisation
    are the original ones (for the bench only: not thread-safe, not for renders)."""
    saved = _noise.gabor_noise, _noise.unit_variance_scale
    _noise.gabor_noise, _noise.unit_variance_scale = gabor_noise, unit_variance_scale
    try:
        yield
    finally:
        _noise.gabor_noise, _noise.unit_variance_scale = saved
