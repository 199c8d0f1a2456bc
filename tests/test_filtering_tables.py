"""The filtered lookup's precomputed data: packed bilinear tables and per-noise rows.

They only move work (one packet gather instead of scattered ones; per noise instead of
per lane), so the values must be those of the direct computation, and the rows must
follow parameter changes.
"""

from __future__ import annotations

import drjit as dr
import drjit.llvm.ad as m
import numpy as np
import pytest

from mi_gabor import filtering, scenes
from mi_gabor.descriptor import Descriptor, GaborNoise
from mi_gabor.kinds.gabor import GaborLayer
from mi_gabor.texture import ProceduralTexture

from .helpers import gray_descriptor, rgb_descriptor


def _points(n, dim, seed=0, extent=3000.0):
    rng = np.random.default_rng(seed)
    return [m.Float(c) for c in rng.uniform(0, extent, (dim, n)).astype(np.float32)]


def _footprint(n, dim, seed=1):
    # Footprints from far below to far above the kernels' sizes (example pixels).
    rng = np.random.default_rng(seed)
    scale = np.exp(rng.uniform(np.log(0.01), np.log(200.0), n))
    axes = rng.normal(size=(2, dim, n)) * scale
    return [[m.Float(c.astype(np.float32)) for c in axis] for axis in axes]


def _bilinear(table, v, s, lo, hi, s_max):
    # Oracle: clamp to the table's edges, interpolate between the four neighbours.
    rows, n = table.shape
    t = np.clip((v - lo) / (hi - lo) * (n - 1), 0, n - 1)
    u = np.clip(s * (rows - 1) / s_max, 0, rows - 1)
    i0 = np.minimum(t.astype(int), n - 2)
    j0 = np.minimum(u.astype(int), rows - 2)
    fi, fj = t - i0, u - j0
    top = table[j0, i0] * (1 - fi) + table[j0, i0 + 1] * fi
    bottom = table[j0 + 1, i0] * (1 - fi) + table[j0 + 1, i0 + 1] * fi
    return top * (1 - fj) + bottom * fj


def test_packed_table_lookup_is_the_bilinear_interpolation():
    rng = np.random.default_rng(4)
    t1, t2 = rng.normal(size=(2, 9, 17))
    lo, hi, s_max = -2.0, 3.0, 0.8
    v = rng.uniform(-3.0, 4.0, 5000)  # beyond the range on both sides: clamped
    s = rng.uniform(0.0, 1.0, 5000)
    packed = m.Float(filtering.pack_corners([t1, t2]).tolist())
    got = filtering.table_lookup(packed, 2, m.Float(v), m.Float(s), m.Float(lo),
                                 *filtering.table_scales(lo, hi, s_max, 17, 9), 17, 9)
    for table, g in zip((t1, t2), got):
        np.testing.assert_allclose(np.asarray(g), _bilinear(table, v, s, lo, hi, s_max),
                                   atol=2e-5)  # float32 positions


def test_pack_corners_puts_a_cells_corners_together():
    t = np.arange(12.0).reshape(3, 4)
    p = filtering.pack_corners([t]).reshape(2, 3, 4)
    assert p[1, 2].tolist() == [t[1, 2], t[1, 3], t[2, 2], t[2, 3]]


def _wood() -> Descriptor:
    return Descriptor.load(scenes.descriptor("wood"))


@pytest.mark.parametrize("dim", [2, 3, 4])
@pytest.mark.parametrize("make", [_wood, rgb_descriptor])
def test_per_noise_rows_give_the_per_lane_values(dim, make, monkeypatch):
    n = 6000
    X, f = _points(n, dim), _footprint(n, dim)
    tex = ProceduralTexture(make())
    tex.filter_radius = 2.0
    with_rows = tex.filtered_noise_sum(X, f)
    assert all(arr.noise_rows.get(dim) is not None for arr in tex.parameter_arrays()
               if arr.n_noises)
    # The same lookups with the rows derived per lane (what a trace does where the
    # table cannot be built).
    monkeypatch.setattr(GaborLayer, "noise_table", lambda self, dim: None)
    per_lane = tex.filtered_noise_sum(X, f)
    for a, b in zip(with_rows[0] + with_rows[1] + [with_rows[2]],
                    per_lane[0] + per_lane[1] + [per_lane[2]]):
        assert np.array_equal(np.asarray(a), np.asarray(b))


def test_rows_follow_new_weights_and_frequencies():
    n0 = GaborNoise(1.0, 0.0, 0.0, (2.0, 1.0), 0.3, 0.07, 8)
    n1 = GaborNoise(0.5, 0.0, 0.0, (1.0, 1.0), 0.0, 0.2, 4)
    tex = ProceduralTexture(gray_descriptor([n0, n1]))
    X, f = _points(4000, 2), _footprint(4000, 2)
    before = np.asarray(tex.filtered_noise_sum(X, f)[0][0])
    tex.set_weights(0, [0.25, 2.0])
    reweighted = ProceduralTexture(gray_descriptor([_with(n0, weight=0.25),
                                                    _with(n1, weight=2.0)]))
    got = np.asarray(tex.filtered_noise_sum(X, f)[0][0])
    assert np.abs(got - before).max() > 1e-3
    np.testing.assert_array_equal(got, np.asarray(reweighted.filtered_noise_sum(X, f)[0][0]))
    # In place (as mi.traverse does), then refresh().
    arr = tex.parameter_arrays()[0]
    arr.frequency = m.Float([0.0, 0.05])
    tex.refresh()
    moved = ProceduralTexture(gray_descriptor([_with(n0, weight=0.25),
                                               _with(n1, weight=2.0, frequency=0.05)]))
    np.testing.assert_array_equal(np.asarray(tex.filtered_noise_sum(X, f)[0][0]),
                                  np.asarray(moved.filtered_noise_sum(X, f)[0][0]))


def _with(n: GaborNoise, **kw) -> GaborNoise:
    from dataclasses import replace

    return replace(n, **kw)


def test_rows_are_not_built_inside_a_symbolic_scope():
    # Arrays created while a symbolic loop is recorded would be symbolic: the filtered
    # path derives the rows per lane there instead, with the same values.
    tex = ProceduralTexture(gray_descriptor([GaborNoise(1.0, 0.0, 0.0, (1.0, 1.0), 0.0,
                                                        0.1, 4)]))
    arr = tex.parameter_arrays()[0]
    seen = []

    def body(i):
        seen.append(arr.noise_table(2))
        return (i + 1,)

    dr.while_loop((m.UInt32(0),), lambda i: i < 1, body)
    assert seen and all(t is None for t in seen)
    assert arr.noise_table(2) is not None


@pytest.mark.parametrize("dim", [2, 3])
def test_anisotropic_filtered_noise_is_the_footprint_average(dim):
    # The filtered kernel's envelope is whitened per lane (noise._cholesky_upper): with
    # a rotated, stretched noise and a sheared footprint every entry of Q matters.
    # Oracle: the mean of point values over Gaussian samples of the footprint.
    noise = GaborNoise(1.0, 0.0, 0.0, (2.5, 1.0), 0.7, 0.12, 4)
    tex = ProceduralTexture(gray_descriptor([noise]))
    tex.filter_radius = 3.0
    n, samples = 800, 1024
    rng = np.random.default_rng(2)
    centre = rng.uniform(0, 300, (dim, n)).astype(np.float32)
    axes = np.array([[2.5, 1.5, 0.7][:dim], [-0.8, 1.0, -0.9][:dim]], dtype=np.float32)
    z = rng.standard_normal((2, samples)).astype(np.float32)
    pts = centre[:, :, None] + np.einsum("ad,as->ds", axes, z)[:, None, :]
    oracle = np.asarray(tex.noise_sum([m.Float(p.ravel()) for p in pts])[0])
    oracle = oracle.reshape(n, samples).mean(1)
    fp = [[m.Float(float(c)) for c in axis] for axis in axes]
    v = np.asarray(tex.noise_sum([m.Float(c) for c in centre], fp)[0])
    # Measured 0.034 (2D), 0.026 (3D), a mirrored footprint 0.25; the oracle's own
    # error is about 1 / sqrt(1024) of the point values' std 1.
    assert np.sqrt(np.mean((v - oracle) ** 2)) < 0.045
    assert np.corrcoef(v, oracle)[0, 1] > 0.99  # measured 0.999; a mirrored footprint 0.94
