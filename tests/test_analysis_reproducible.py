"""The analysis's CPU-independent arithmetic: accurate, and the same bits under other kernels.

Each function is checked against numpy / scipy / the C library (the oracles, within
their own accuracy, or equal where it is the C library's), and the whole set is hashed
in a second process that runs the other kernels this machine can emulate (OpenBLAS's
Haswell kernels, numpy without its AVX-512 loops, Dr.Jit compiled for AVX2): on an
AVX-512 machine that is another CPU's code, and the hashes must be equal. (On an AVX2
machine the second process runs the same code, and the test still checks the accuracy.)
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy import ndimage

from mi_gabor.analysis import reproducible as rp

from .helpers import OTHER_CPU, native_env


def test_exp_and_log_are_the_c_librarys():
    rng = np.random.default_rng(5)
    for n in (5, 65, 20000):
        x = rng.uniform(-740.0, 30.0, n)
        assert np.array_equal(rp.exp(x), [math.exp(v) for v in x])
        p = np.abs(x) * 1e-3 + 1e-300
        assert np.array_equal(rp.log(p), [math.log(v) for v in p])
        assert np.allclose(rp.log10(p), np.log10(p), rtol=1e-15, atol=0)
    assert rp.exp(0.0) == 1.0 and rp.exp(-1e4) == 0.0 and rp.exp(1e4) == math.inf
    assert rp.exp(np.array([1e4] * 100))[0] == np.inf
    assert np.array_equal(rp.log(np.array([0.0, -1.0, 1.0])), [-np.inf, np.nan, 0.0],
                          equal_nan=True)
    assert rp.exp(np.zeros((3, 4))).shape == (3, 4)


def test_exp_neg_and_sum_log_are_accurate_where_they_are_used():
    x = np.random.default_rng(6).uniform(-60.0, 0.0, 100000)
    ref = np.exp(x)
    got = rp.exp_neg(x)
    # An absolute error of 2^-52 (what a sum of Gaussian densities needs): it catches a
    # wrong identity (a factor 2 in the argument is off by far more) or a lost sign.
    assert np.max(np.abs(got - ref)) <= 2.0**-52
    big = ref > 1e-3
    assert np.max(np.abs(got - ref)[big] / ref[big]) < 1e-13
    assert rp.exp_neg(np.array([-800.0]))[0] == 0.0 and rp.exp_neg(np.zeros(1))[0] == 1.0
    p = np.random.default_rng(7).uniform(1e-30, 1e10, 3001)
    assert rp.sum_log(p) == pytest.approx(float(np.sum(np.log(p))), rel=1e-13)
    assert rp.sum_log(np.array([2.0])) == pytest.approx(math.log(2.0), rel=1e-15)
    with pytest.raises(ValueError, match="positive"):
        rp.sum_log(np.array([1.0, 0.0]))


def test_small_linear_algebra_agrees_with_lapack():
    rng = np.random.default_rng(1)
    for _ in range(300):
        a = rng.normal(size=(2, 2))
        a = a @ a.T * 10 ** rng.uniform(-8, 4)
        vals, vecs = rp.eigh(a)
        ref = np.linalg.eigvalsh(a)
        assert np.allclose(vals, ref, rtol=1e-12, atol=1e-14 * abs(ref).max())
        assert np.allclose(vecs @ np.diag(vals) @ vecs.T, a, rtol=0, atol=1e-13 * abs(a).max())
        assert np.allclose(vecs.T @ vecs, np.eye(2), atol=1e-15)
        assert np.allclose(rp.inv(a) @ a, np.eye(2), atol=1e-6)
        assert rp.det(a) == pytest.approx(np.linalg.det(a), rel=1e-10, abs=1e-300)
        assert np.allclose(rp.matmul(a, a.T), a @ a.T, rtol=1e-14, atol=0)
    m = rng.normal(size=(40, 3))
    s = m.T @ m
    vals, vecs = rp.eigh(s)
    assert np.allclose(vals, np.linalg.eigvalsh(s), rtol=1e-13)
    assert np.allclose(vecs @ np.diag(vals) @ vecs.T, s, atol=1e-12 * abs(s).max())
    assert np.allclose(vecs.T @ vecs, np.eye(3), atol=1e-14)
    assert np.array_equal(rp.eigh(np.diag([3.0, 1.0, 2.0]))[0], [1.0, 2.0, 3.0])


def test_gaussian_filter_and_hermite_nodes_match_scipy_and_numpy():
    x = np.random.default_rng(2).normal(size=(40, 33))
    for sigma in (0.4, 1.5, 3.0):
        assert np.allclose(rp.gaussian_filter(x, sigma, mode="wrap"),
                           ndimage.gaussian_filter(x, sigma, mode="wrap"), rtol=0, atol=1e-14)
    for n in (1, 8, 64):
        z, w = rp.hermegauss(n)
        zr, wr = np.polynomial.hermite_e.hermegauss(n)
        assert np.allclose(z, zr, rtol=0, atol=1e-12) and np.allclose(w, wr, rtol=1e-11)


_HASH = """
import hashlib, numpy as np
from mi_gabor.analysis import reproducible as rp
rng = np.random.default_rng(5)
h = hashlib.sha256()
for n in (5, 65, 20000):
    x = rng.uniform(-740.0, 30.0, n)
    for v in (rp.exp(x), rp.log(np.abs(x) + 1e-3), rp.log10(np.abs(x) + 1e-3),
              rp.exp_neg(-np.abs(x)), rp.sum_log(np.abs(x) + 1e-3)):
        h.update(np.asarray(v).tobytes())
for _ in range(200):
    a = rng.normal(size=(3, 3)); a = a @ a.T
    for v in (*rp.eigh(a), *rp.eigh(a[:2, :2]), rp.inv(a[:2, :2]), rp.det(a[:2, :2]),
              rp.matmul(a, a)):
        h.update(np.asarray(v).tobytes())
h.update(rp.gaussian_filter(rng.normal(size=(30, 20)), 1.5, mode="wrap").tobytes())
h.update(np.concatenate(rp.hermegauss(64)).tobytes())
print(h.hexdigest())
"""


def _hash(env=None):
    out = subprocess.run([sys.executable, "-c", _HASH], env=env, capture_output=True,
                         text=True, check=True)
    return out.stdout.strip()


def test_the_same_bits_under_another_cpus_kernels():
    native = native_env()
    assert _hash(native) == _hash(dict(native, **OTHER_CPU))
