"""Arithmetic that gives the same bits on every x86-64 CPU with AVX2.

The analysis must turn one example into one descriptor, byte for byte, whatever CPU runs
it. numpy and scipy choose code by the CPU they find, and some of it rounds differently
(measured on numpy 2.4 / OpenBLAS 0.3.31, AVX-512 against AVX2 kernels on one machine):

- numpy's ``exp``, ``log``, ``log10``, ``log2``, ``power``, ``arctan2`` (``angle``),
  ``expm1``, ``log1p``, ``cbrt``, ``arcsin``, ``arccos``, ``arctan``, ``sinh``, ``exp2``
  and ``tan`` on float64 have AVX-512 loops that differ from the AVX2 / C-library ones
  in the last bit. ``sin``, ``cos`` and ``tanh`` have one SIMD algorithm (with FMA) for
  both widths and give the same bits (measured, and checked by CI's emulated AVX2
  run; not on a CPU without AVX2, which numpy serves from the C library); ``sqrt``,
  ``hypot``, the arithmetic, the sums, ``einsum``, the FFT and ``scipy.ndimage``'s
  filters do not depend on the CPU;
- OpenBLAS picks its kernels by core type (SkylakeX, Haswell, Zen, ...), and its dot
  products and matrix products sum in a kernel's own order: ``@``, ``np.dot``,
  ``np.tensordot``, ``np.linalg`` (LAPACK on OpenBLAS) and scipy's L-BFGS-B (which calls
  ``ddot``, ``dpotrf``, ``dtrtrs``) all change with it.

What the analysis computes with instead, here:

- :func:`exp`, :func:`log`, :func:`log10`: the C library's, one value at a time (glibc's
  ``exp`` and ``log`` take their FMA code on every CPU with AVX2 and FMA, Intel or AMD,
  and are what numpy itself calls on an AVX2 CPU); about 50 ns a value, for the arrays
  the analysis has outside its hot loop. (Dr.Jit's float64 polynomials would be the same
  on every target too, but a kernel launch between numpy steps costs 0.2-3 ms, measured:
  its threads sleep in between.);
- :func:`exp_neg`: ``e^x`` for ``x <= 0`` at the speed of a few numpy passes, from
  ``tanh`` (above), with an absolute error of at most 2^-52: the spectral model's
  Gaussians (:mod:`.spectral_model`), a billion values an analysis;
- :func:`matmul`: ``np.einsum``, which sums in its own fixed order without BLAS;
- :func:`eigh`, :func:`inv`, :func:`det`: closed forms (2 x 2) or Jacobi rotations in
  Python floats;
- :func:`gaussian_filter`: ``scipy.ndimage.gaussian_filter`` with its kernel's weights
  computed by the C library (scipy's own takes them from numpy's ``exp``);
- :func:`hermegauss`: Gauss-Hermite nodes and weights by Newton's method in Python
  floats (numpy's come from LAPACK).

The L-BFGS-B minimiser is :mod:`.lbfgsb`, for the same reason.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np
from scipy import ndimage

#: Largest argument of exp below overflow.
_EXP_MAX = 709.782712893384


# ----------------------------------------------------------------------------- exp, log


def _each(fn: Callable[[float], float], a: np.ndarray) -> np.ndarray:
    return np.fromiter(map(fn, a.ravel().tolist()), np.float64, a.size).reshape(a.shape)


def _exp1(v: float) -> float:
    return math.exp(v) if v <= _EXP_MAX else math.inf


def exp(x):
    """``e^x``, elementwise, by the C library.

    Parameters
    ----------
    x : float or array_like

    Returns
    -------
    float or ndarray of float64
        Same shape; inf above 709.78, subnormals and 0 below -708.4, as numpy's.
    """
    if isinstance(x, (float, int)) and not isinstance(x, bool):
        return _exp1(x)
    a = np.asarray(x, dtype=np.float64)
    if a.size <= 64:
        return np.array([_exp1(v) for v in a.ravel().tolist()]).reshape(a.shape)
    over = a > _EXP_MAX
    out = _each(math.exp, np.where(over, 0.0, a))
    out[over] = np.inf
    return out


def log(x):
    """Natural logarithm, elementwise, by the C library: ``-inf`` at 0, NaN below (as
    numpy, silently)."""
    if isinstance(x, (float, int)) and not isinstance(x, bool):
        return math.log(x) if x > 0 else (-math.inf if x == 0 else math.nan)
    a = np.asarray(x, dtype=np.float64)
    pos = a > 0.0
    out = _each(math.log, np.where(pos, a, 1.0))
    out[~pos] = np.where(a[~pos] == 0.0, -np.inf, np.nan)
    return out


def sum_log(x: np.ndarray) -> float:
    """``sum(log(x))`` of positive values, without a logarithm per value: the exponents
    of ``frexp`` summed exactly, the mantissas (in [1/2, 1)) multiplied 32 at a time
    (``np.prod`` multiplies in order) and renormalised, one ``math.log`` at the end.
    Relative error about ``n`` ulp."""
    m, e = np.frexp(np.asarray(x, dtype=np.float64).ravel())
    if not np.all(m > 0.0):
        raise ValueError("sum_log: values must be positive")
    total = int(e.sum())
    while m.size > 1:
        pad = -m.size % 32
        if pad:
            m = np.concatenate([m, np.ones(pad)])
        m, e = np.frexp(np.prod(m.reshape(-1, 32), axis=1))  # each >= 2^-32
        total += int(e.sum())
    return math.log(float(m[0])) + total * _LN2


#: ln 2, for :func:`sum_log`.
_LN2 = math.log(2.0)


def exp_neg(x: np.ndarray, half: bool = False) -> np.ndarray:
    """``e^x`` for ``x <= 0`` (any float array), as ``(1 + t) / (1 - t)``, ``t =
    tanh(x / 2)``; with ``half``, ``x`` is that half exponent already (``e^(2 x)``, one
    pass fewer).

    The absolute error is at most 2^-52 (the relative error grows as ``e^x`` shrinks:
    4e-14 at ``e^x = 10^-3``), and the result is 0 below about -37: for sums of Gaussian
    densities, whose tails need no relative accuracy. 3 or 4 numpy passes and a
    ``tanh``: about 4x numpy's own ``exp`` on AVX-512, 2x on AVX2.
    """
    t = np.tanh(np.asarray(x, dtype=np.float64) if half else np.multiply(x, 0.5))
    den = 1.0 - t
    t += 1.0
    t /= den
    return t


#: log10(e), for :func:`log10`.
_LOG10_E = 1.0 / math.log(10.0)


def log10(x):
    """Decimal logarithm, elementwise, as ``log(x) * log10(e)``."""
    return log(x) * _LOG10_E


# ----------------------------------------------------------------------------- matrices


def matmul(a, b) -> np.ndarray:
    """``a @ b`` for 1-D and 2-D operands (and stacks of 2-D ones), summed by
    ``np.einsum`` in a fixed order (no BLAS)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.ndim == 1 and b.ndim == 1:
        return np.einsum("i,i->", a, b)
    if a.ndim == 1:
        return np.einsum("j,...jk->...k", a, b)
    if b.ndim == 1:
        return np.einsum("...ij,j->...i", a, b)
    return np.einsum("...ij,...jk->...ik", a, b)


def det(a) -> float:
    """Determinant of a 2 x 2 matrix."""
    m = _square(a, 2)
    return float(m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0])


def inv(a) -> np.ndarray:
    """Inverse of a 2 x 2 matrix (by its adjugate; a singular one gives inf / NaN)."""
    m = _square(a, 2)
    d = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.array([[m[1, 1], -m[0, 1]], [-m[1, 0], m[0, 0]]]) / d


def eigh(a) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (ascending) and unit eigenvectors (columns) of a small symmetric
    matrix, as ``np.linalg.eigh``; the lower triangle is used.

    2 x 2: closed form (the rotation angle ``atan2(2 b, a - d) / 2``); larger ones (the
    colour PCA's 3 x 3): cyclic Jacobi rotations to full precision. The signs of the
    eigenvectors are this function's own (numpy's differ between CPUs too).
    """
    m = np.asarray(a, dtype=np.float64)
    if m.ndim != 2 or m.shape[0] != m.shape[1] or m.shape[0] == 0:
        raise ValueError(f"eigh: expected a square matrix, got shape {m.shape}")
    n = m.shape[0]
    if n == 1:
        return np.array([float(m[0, 0])]), np.ones((1, 1))
    if n == 2:
        p, q, r = float(m[0, 0]), float(m[1, 0]), float(m[1, 1])
        half = 0.5 * (p - r)
        rad = math.hypot(half, q)
        mid = 0.5 * (p + r)
        # The root of larger magnitude loses nothing to cancellation; the other is the
        # determinant over it.
        far = mid + math.copysign(rad, mid)
        near = (p * r - q * q) / far if far != 0.0 else 0.0
        larger, smaller = (far, near) if mid >= 0.0 else (near, far)
        phi = 0.5 * math.atan2(q, half)  # direction of the larger eigenvalue's vector
        c, s = math.cos(phi), math.sin(phi)
        return np.array([smaller, larger]), np.array([[-s, c], [c, s]])
    A = [[float(m[max(i, j), min(i, j)]) for j in range(n)] for i in range(n)]
    V = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    for _ in range(64):
        off = sum(A[i][j] * A[i][j] for i in range(n) for j in range(i + 1, n))
        scale = sum(A[i][i] * A[i][i] for i in range(n))
        if off <= 1e-34 * scale or off == 0.0:
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                if A[p][q] == 0.0:
                    continue
                theta = (A[q][q] - A[p][p]) / (2.0 * A[p][q])
                t = math.copysign(1.0, theta) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):  # A <- A J (columns p, q)
                    akp, akq = A[k][p], A[k][q]
                    A[k][p], A[k][q] = c * akp - s * akq, s * akp + c * akq
                for k in range(n):  # A <- J^T A (rows p, q)
                    apk, aqk = A[p][k], A[q][k]
                    A[p][k], A[q][k] = c * apk - s * aqk, s * apk + c * aqk
                A[p][q] = A[q][p] = 0.0
                for k in range(n):
                    vkp, vkq = V[k][p], V[k][q]
                    V[k][p], V[k][q] = c * vkp - s * vkq, s * vkp + c * vkq
    vals = [A[i][i] for i in range(n)]
    order = sorted(range(n), key=lambda i: (vals[i], i))
    return (np.array([vals[i] for i in order]),
            np.array([[V[k][i] for i in order] for k in range(n)]))


def _square(a, n: int) -> np.ndarray:
    m = np.asarray(a, dtype=np.float64)
    if m.shape != (n, n):
        raise ValueError(f"expected a {n} x {n} matrix, got shape {m.shape}")
    return m


# ----------------------------------------------------------------------------- filters


def gaussian_filter(x: np.ndarray, sigma: float, mode: str = "reflect",
                    truncate: float = 4.0) -> np.ndarray:
    """``scipy.ndimage.gaussian_filter`` (same kernel: radius ``int(truncate sigma +
    0.5)``, normalised weights), its weights from the C library's ``exp``.

    Parameters
    ----------
    x : ndarray
        Filtered along every axis.
    sigma : float
        Standard deviation in samples, ``> 0``.
    mode : str
        As scipy's (``"wrap"`` for a periodic grid).
    """
    radius = int(truncate * float(sigma) + 0.5)
    k = -0.5 / (float(sigma) * float(sigma))
    phi = np.array([math.exp(k * i * i) for i in range(-radius, radius + 1)])
    weights = phi / phi.sum()
    out = np.asarray(x, dtype=np.float64)
    for axis in range(out.ndim):
        out = ndimage.correlate1d(out, weights, axis=axis, mode=mode)
    return out


# ----------------------------------------------------------------------------- quadrature


@functools.lru_cache(maxsize=8)
def _hermegauss(n: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    # Roots of the physicists' H_n by Newton's method on the orthonormal recurrence,
    # from the usual asymptotic starting points, largest first; the probabilists'
    # nodes are sqrt(2) times them.
    nodes, weights = [0.0] * n, [0.0] * n
    z = 0.0
    for i in range((n + 1) // 2):
        if i == 0:
            z = math.sqrt(2 * n + 1) - 1.85575 * (2 * n + 1) ** (-0.16667)
        elif i == 1:
            z -= 1.14 * n**0.426 / z
        elif i == 2:
            z = 1.86 * z - 0.86 * nodes[0]
        elif i == 3:
            z = 1.91 * z - 0.91 * nodes[1]
        else:
            z = 2.0 * z - nodes[i - 2]
        pp = 1.0
        for _ in range(100):
            p1, p2 = math.pi ** -0.25, 0.0
            for j in range(1, n + 1):
                p1, p2 = z * math.sqrt(2.0 / j) * p1 - math.sqrt((j - 1) / j) * p2, p1
            pp = math.sqrt(2.0 * n) * p2
            step = p1 / pp
            z -= step
            if abs(step) <= 3e-14:
                break
        nodes[i], nodes[n - 1 - i] = z, -z
        weights[i] = weights[n - 1 - i] = 2.0 / (pp * pp)
    if n % 2:
        nodes[n // 2] = 0.0
    root2 = math.sqrt(2.0)
    return (tuple(-root2 * v for v in nodes), tuple(root2 * w for w in weights))


def hermegauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Hermite (probabilists') nodes, ascending, and weights, as
    ``np.polynomial.hermite_e.hermegauss``: ``sum w f(x) ~ int f(x) exp(-x^2 / 2) dx``."""
    if n < 1:
        raise ValueError(f"hermegauss: n must be >= 1, got {n}")
    x, w = _hermegauss(int(n))
    return np.array(x), np.array(w)
