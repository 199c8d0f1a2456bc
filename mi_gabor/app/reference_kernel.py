"""The evaluator of commit 8185dc7 as it landed, frozen: the yardstick of ``mi-gabor
bench``'s ``points_per_s_vs_8185dc7``.

Nothing renders or analyses with it. It is the whole point evaluator of 8185dc7
(``mi_gabor/texture.py`` and ``mi_gabor/noise.py`` of that commit, the last before the
speed work of issue 9), not only its noise kernel: the packing of a descriptor into
opaque Dr.Jit arrays, the noises unrolled one after another with their parameters
gathered at literal indices, the cosines, H, the PCA back to RGB, and the pixel grid of
``synthesize``. It reads the descriptor's public fields only and imports nothing of
today's evaluator, so later changes of the evaluator cannot move the yardstick.

The noise: cells of side ``r`` (3^D around a point), ``N`` impulses per cell, three LCG
draws per impulse (two positions, a weight uniform in [-1, 1]), Dr.Jit's ``exp`` and
``cos``, impulses unrolled up to 16 per cell.

How it was verified (2-core AMD Zen 4 shared with other sessions, load 2.5-6; Dr.Jit
1.5.0, LLVM 19; the commit's tree extracted with ``git archive 8185dc7`` and imported
from there with the same virtual environment):

- code: the LLVM kernel this copy traces for a 64x48 grid is the commit's, instruction
  for instruction (9931 operations; the noises' parameters are 104 scalar loads, and
  only H's 7 lookups are gathers), apart from the ``align`` attributes of those loads
  (numpy's buffer alignment).
- values: on the bench descriptor, 64x48 and 1024^2 RGB, the commit's ``synthesize``
  output bit for bit, with AVX-512 (16 lanes) and restricted to AVX2 (8 lanes,
  ``haswell``); the two targets differ by at most 1.7e-7. ``tests/test_bench.py``
  checks five pixels and the mean against values the commit printed.
- speed: 1024^2, fastest of 5 CPU-second timings per process, the commit's process and
  this copy's alternated, three pairs per target: this copy ran at 0.996-1.07x the
  commit's points per CPU-second with AVX-512 (0.92-0.98e6 against 0.92-0.94e6) and
  0.97-1.02x restricted to AVX2 (0.70-0.73e6 against 0.69-0.74e6).

The yardstick this replaces (c95cbe5's ``gabor_noise`` swapped into today's texture)
gave the same values but ran inside today's symbolic loop over the noises (13183ad),
each noise's parameters gathered per lane (38 gathers in the kernel against 7): in
one process, alternated with this copy, it took 1.02-1.04x this copy's time on both
targets here, and it would follow any later change of the evaluator around the kernel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import drjit as dr
import numpy as np

from ..descriptor import Descriptor

#: The commit's constants (``mi_gabor/noise.py`` of 8185dc7).
_TRUNCATION = 0.01
_UNROLL_IMPULSES = 16
_WEIGHT_MOMENT2 = 1.0 / 3.0
_LCG_MUL = 1664525
_LCG_ADD = 1013904223
_INV_2_24 = 1.0 / 16777216.0
_TILE_PIXELS = 1 << 20


def _kernel_radius(bandwidth: Any) -> Any:
    return math.sqrt(-math.log(_TRUNCATION) / math.pi) / bandwidth


def _unit_variance_scale(bandwidth: Any, frequency: Any, impulses_per_cell: Any,
                         dim: int) -> Any:
    a2 = bandwidth * bandwidth
    r = _kernel_radius(bandwidth)
    density = impulses_per_cell / r**dim
    integral = 0.5 * (2.0 * a2) ** (-0.5 * dim) * (1.0 + dr.exp(-2.0 * math.pi * frequency**2 / a2))
    return dr.rsqrt(density * _WEIGHT_MOMENT2 * integral)


def _hash_u32(x: Any) -> Any:
    x = x ^ (x >> 16)
    x = x * 0x7FEB352D
    x = x ^ (x >> 15)
    x = x * 0x846CA68B
    return x ^ (x >> 16)


def _gabor_noise(y: list[Any], bandwidth: Any, carrier: list[Any] | None,
                 impulses_per_cell: Any, seed: Any) -> Any:
    """8185dc7's ``noise.gabor_noise``, called as its texture called it (``active`` the
    Python ``True`` of a synthesized grid)."""
    active = True
    Float = type(y[0])
    UInt32 = dr.uint32_array_t(Float)
    Int32 = dr.int32_array_t(Float)
    dim = len(y)
    radius = _kernel_radius(bandwidth)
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
            h = _hash_u32(h ^ (cu + UInt32(o)))
        rel = [f - Float(o) for f, o in zip(frac, offsets)]

        def impulse(i, rng, acc):
            r2, phase = Float(0.0), Float(0.0)
            for k in range(dim):
                rng = rng * _LCG_MUL + _LCG_ADD
                d = rel[k] - Float(rng >> 8) * _INV_2_24
                r2 = dr.fma(d, d, r2)
                if two_pi_fr is not None:
                    phase = dr.fma(two_pi_fr[k], d, phase)
            rng = rng * _LCG_MUL + _LCG_ADD
            weight = dr.fma(Float(rng >> 8), 2.0 * _INV_2_24, -1.0)
            value = weight * dr.exp(-pa2r2 * r2)
            if two_pi_fr is not None:
                value = value * dr.cos(phase)
            return i + 1, rng, acc + dr.select(r2 < 1.0, value, 0.0)

        rng = _hash_u32(h)
        if isinstance(impulses_per_cell, int) and impulses_per_cell <= _UNROLL_IMPULSES:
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


@dataclass
class _Channel:
    weight: Any
    frequency: Any
    orientation: Any
    scale_x: Any
    scale_y: Any
    rotation: Any
    bandwidth: Any
    count: Any
    seed: Any
    cos_amplitude: Any
    cos_fx: Any
    cos_fy: Any
    cos_phase: Any
    hist_values: Any
    hist_range: Any
    bins: int
    zero_frequency: list[bool]
    counts: list[int]


def _mix(x: int) -> int:
    x &= 0xFFFFFFFF
    x ^= x >> 16
    x = (x * 0x7FEB352D) & 0xFFFFFFFF
    x ^= x >> 15
    x = (x * 0x846CA68B) & 0xFFFFFFFF
    return x ^ (x >> 16)


class ReferenceTexture:
    """A descriptor packed as 8185dc7's ``ProceduralTexture`` packed it (LLVM backend,
    ``uv`` domain, the descriptor's seed)."""

    def __init__(self, descriptor: Descriptor):
        import drjit.llvm.ad as m

        self.m = m
        seed = int(descriptor.seed)

        def f(values):
            a = m.Float(np.asarray(values, dtype=np.float32)) if len(values) else m.Float()
            dr.make_opaque(a)
            return a

        def u(values):
            a = m.UInt32(np.asarray(values, dtype=np.uint32)) if len(values) else m.UInt32()
            dr.make_opaque(a)
            return a

        self.channels = []
        for ci, ch in enumerate(descriptor.channels):
            ns, cs = ch.noises, ch.cosines
            seeds = [_mix(seed ^ _mix(0x9E3779B9 * (ci * 4096 + k + 1))) for k in range(len(ns))]
            self.channels.append(_Channel(
                weight=f([n.weight for n in ns]), frequency=f([n.frequency for n in ns]),
                orientation=f([n.orientation for n in ns]),
                scale_x=f([n.scale[0] for n in ns]), scale_y=f([n.scale[1] for n in ns]),
                rotation=f([n.rotation for n in ns]), bandwidth=f([n.bandwidth for n in ns]),
                count=u([n.impulses_per_cell for n in ns]), seed=u(seeds),
                cos_amplitude=f([c.amplitude for c in cs]),
                cos_fx=f([c.frequency[0] for c in cs]), cos_fy=f([c.frequency[1] for c in cs]),
                cos_phase=f([c.phase for c in cs]),
                hist_values=f(ch.histogram.values), hist_range=f(ch.histogram.input_range),
                bins=len(ch.histogram.values),
                zero_frequency=[n.frequency == 0.0 for n in ns],
                counts=[n.impulses_per_cell for n in ns]))
        self.mean = m.Float(np.asarray(descriptor.color.mean, dtype=np.float32))
        self.basis = m.Float(descriptor.color.matrix().astype(np.float32).ravel())
        dr.make_opaque(self.mean, self.basis)

    def _noise_sum(self, X: list[Any], arr: _Channel) -> Any:
        Float, UInt32 = self.m.Float, self.m.UInt32
        total = dr.zeros(Float, dr.width(X[0]))
        for k in range(len(arr.counts)):
            idx = UInt32(k)
            w = dr.gather(Float, arr.weight, idx)
            f = dr.gather(Float, arr.frequency, idx)
            theta = dr.gather(Float, arr.orientation, idx)
            sx = dr.gather(Float, arr.scale_x, idx)
            sy = dr.gather(Float, arr.scale_y, idx)
            alpha = dr.gather(Float, arr.rotation, idx)
            a = dr.gather(Float, arr.bandwidth, idx)
            count = dr.gather(UInt32, arr.count, idx)
            seed = dr.gather(UInt32, arr.seed, idx)
            ca, sa = dr.cos(alpha), dr.sin(alpha)
            y = [sx * (ca * X[0] - sa * X[1]), sy * (sa * X[0] + ca * X[1])]
            carrier = None if arr.zero_frequency[k] else [f * dr.cos(theta), f * dr.sin(theta)]
            n_imp = arr.counts[k] if arr.counts[k] <= _UNROLL_IMPULSES else count
            g = _gabor_noise(y, a, carrier, n_imp, seed)
            norm = _unit_variance_scale(a, f, Float(count), 2)
            total = dr.fma(w * norm, g, total)
        for j in range(dr.width(arr.cos_amplitude)):
            idx = UInt32(j)
            amp = dr.gather(Float, arr.cos_amplitude, idx)
            fx = dr.gather(Float, arr.cos_fx, idx)
            fy = dr.gather(Float, arr.cos_fy, idx)
            ph = dr.gather(Float, arr.cos_phase, idx)
            total = dr.fma(amp, dr.cos(2.0 * math.pi * (fx * X[0] + fy * X[1]) + ph), total)
        return total

    def _histogram(self, v: Any, arr: _Channel) -> Any:
        Float, UInt32 = self.m.Float, self.m.UInt32
        lo = dr.gather(Float, arr.hist_range, UInt32(0))
        hi = dr.gather(Float, arr.hist_range, UInt32(1))
        t = dr.clip((v - lo) / (hi - lo) * (arr.bins - 1), 0.0, arr.bins - 1)
        i0 = dr.minimum(UInt32(t), arr.bins - 2)
        frac = t - Float(i0)
        h0 = dr.gather(Float, arr.hist_values, i0)
        h1 = dr.gather(Float, arr.hist_values, i0 + 1)
        return dr.lerp(h0, h1, frac)

    def rgb(self, X: list[Any]) -> list[Any]:
        """``mean + basis @ H(noise sums)`` at the points ``X`` (x, y in example pixels)."""
        Float, UInt32 = self.m.Float, self.m.UInt32
        sums = [self._noise_sum(X, arr) for arr in self.channels]
        chans = [self._histogram(v, arr) for v, arr in zip(sums, self.channels)]
        n = len(chans)
        out = []
        for r in range(3):
            acc = dr.gather(Float, self.mean, UInt32(r))
            for c in range(n):
                acc = dr.fma(dr.gather(Float, self.basis, UInt32(r * n + c)), chans[c], acc)
            out.append(acc)
        return out


def synthesize(tex: ReferenceTexture, width: int, height: int) -> np.ndarray:
    """8185dc7's ``synthesize(tex, width, height)``: RGB at the pixel centres
    ``((j + 0.5), (i + 0.5))``, in row tiles of at most 2^20 points; (height, width, 3)."""
    m = tex.m
    image = np.empty((height, width, 3), dtype=np.float32)
    rows_per_tile = max(1, min(height, _TILE_PIXELS // width))
    for row0 in range(0, height, rows_per_tile):
        rows = min(rows_per_tile, height - row0)
        idx = dr.arange(m.UInt32, width * rows)
        x = (m.Float(idx % width) + 0.5) / 1.0 + 0.0
        y = (m.Float(idx // width + row0) + 0.5) / 1.0 + 0.0
        values = tex.rgb([x, y])
        dr.eval(values)
        for c, v in enumerate(values):
            image[row0:row0 + rows, :, c] = np.asarray(v).reshape(rows, width)
    return image
