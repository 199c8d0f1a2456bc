"""The filtered kernel's cheaper per-lane forms against exact float64 oracles: the
truncation share from ``|C0| / |C1|`` (filtering.truncation_kept_root) against the
chi-squared form of Q's determinant, and the envelope's degree-4 2^-s (noise._exp2_neg)."""

from __future__ import annotations

import math

import drjit.llvm.ad as m
import numpy as np
import pytest

from mi_gabor import filtering, noise

X0 = -2.0 * math.log(noise.TRUNCATION)


def _ball(x: float, dim: int) -> float:
    # P(chi^2_D <= 2 x), the oracle (float64, math.erf).
    if dim == 2:
        return 1.0 - math.exp(-x)
    return math.erf(math.sqrt(x)) - 2.0 * math.sqrt(x / math.pi) * math.exp(-x)


def _exact(a: float, sigma: np.ndarray, scale: float) -> float:
    # The definition: Q = C1^-1 / 2, the isotropic envelope of the same determinant,
    # the ball of the truncation radius, relative to the unfiltered kernel's.
    dim = len(sigma)
    c0 = 1.0 / (2.0 * math.pi * a * a)
    q = np.linalg.inv(c0 * np.eye(dim) + sigma) / 2.0
    b = np.linalg.det(q) ** (1.0 / dim)
    r2 = -math.log(noise.TRUNCATION) / (math.pi * a * a)
    return _ball(2.0 * b * r2 * scale * scale, dim) / _ball(X0, dim)


def _upper(s: np.ndarray) -> list[float]:
    d = len(s)
    return [float(s[i, j]) for i in range(d) for j in range(i, d)]


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("scale", [1.0, 1.5])
def test_truncation_from_the_root_is_the_exact_form(dim, scale):
    rng = np.random.default_rng(dim * 10 + int(scale * 2))
    worst = 0.0
    for _ in range(200):
        a = float(rng.uniform(0.05, 0.5))
        f = rng.normal(size=(2, dim)) * (10.0 ** rng.uniform(-2.0, 1.0)) / a
        sigma = f.T @ f
        q, _, _, _, root = filtering.filtered_kernel(
            m.Float(a), None, [m.Float(v) for v in _upper(sigma)], dim, with_root=True)
        got = filtering.truncation_kept_root(root, dim, scale)
        old = filtering.truncation_kept(filtering.sym_det(q, dim), m.Float(a), dim, scale)
        ref = _exact(a, sigma, scale)
        if float(root[0]) ** (1.0 / 3.0) < filtering._TRUNC3_S_MIN and dim == 3 and scale == 1.0:
            # Below the fit's range the noise is dropped whatever the factor.
            assert float(got[0]) * float(root[0]) < filtering.FADE_END
            continue
        worst = max(worst, abs(float(got[0]) - ref))
        assert abs(float(old[0]) - ref) < 1e-4
    # The fit's 1.2e-6 plus float32 rounding of the footprint's root (the per-lane
    # exact form from Q's float32 determinant is only within 1e-4 for wide footprints).
    assert worst < 1e-5, worst


def test_polynomial_fit_error_over_its_whole_range():
    # Dense sweep of root = s^3 over [1/64, 1]: the stated 1.2e-6 of the fit (plus float32).
    s = np.linspace(filtering._TRUNC3_S_MIN, 1.0, 20001)
    got = np.asarray(filtering.truncation_kept_root(m.Float(s**3), 3))
    ref = np.array([_ball(X0 * v * v, 3) / _ball(X0, 3) for v in s])
    assert np.abs(got - ref).max() < 2e-6
    # Without footprint the factor is 1 (filtered value = unfiltered).
    assert abs(float(filtering.truncation_kept_root(m.Float(1.0), 3)[0]) - 1.0) < 1e-6


def test_cube_root_on_the_unit_range():
    x = np.linspace(1.0 / 64.0, 1.0, 50001)
    got = np.asarray(filtering._cbrt_unit(m.Float(x)))
    assert np.abs(got / np.cbrt(x) - 1.0).max() < 1e-6


def test_truncation_from_the_root_rejects_other_dimensions():
    with pytest.raises(ValueError, match="dim"):
        filtering.truncation_kept_root(m.Float(0.5), 4)


def test_filtered_envelope_exponential_error():
    # 2^-s over the whole range the filtered kernel uses ([0, -log2 TRUNCATION] where
    # it reaches, up to 60 on discarded lanes): the stated 2.7e-6 relative (plus float32).
    x = np.concatenate([np.linspace(0.0, -math.log2(noise.TRUNCATION), 40001),
                        np.linspace(0.0, 60.0, 20001)]).astype(np.float32).astype(np.float64)
    got = np.asarray(noise._exp2_neg(m.Float(x), m.Float, m.Int32), dtype=np.float64)
    assert np.abs(got / 2.0**-x - 1.0).max() < 3.2e-6
    # The point kernel's polynomial stays the more accurate one.
    pt = np.asarray(noise._exp2(m.Float(-x), m.Float, m.Int32), dtype=np.float64)
    assert np.abs(pt / 2.0**-x - 1.0).max() < 3e-7
