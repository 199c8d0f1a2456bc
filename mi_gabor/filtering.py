"""Footprint filtering of Gabor noise and a prefiltered H (antialiasing, level of detail).

After Lagae, Lefebvre, Drettakis & Dutré 2009, §5: a pixel averages the texture over its
footprint, modelled as a Gaussian of covariance ``Sigma``. Convolving the kernel

    g(d) = exp(-pi a^2 |d|^2) cos(2 pi F . d) = Re[exp(-d^T C0^-1 d / 2) e^{2 pi i F.d}],
    C0 = I / (2 pi a^2),

with the normalised Gaussian ``N(0, Sigma)`` gives another (anisotropic) Gabor kernel

    h(d) = amp exp(-d^T Q d) cos(2 pi mu . d),   C1 = C0 + Sigma,   Q = C1^-1 / 2,
    mu = C1^-1 C0 F,   amp = sqrt(|C0| / |C1|) exp(-2 pi^2 (F^T C0 F - mu^T C1 mu)),

(each noise's spectrum multiplied by the footprint's), evaluated on the same impulses,
so the filtered noise is the same realisation seen through the footprint. Its variance
relative to the unfiltered noise is

    rho = amp^2 sqrt(|C1| / |C0|) (1 + exp(-4 pi^2 mu^T C1 mu)) / (1 + exp(-2 pi |F|^2 / a^2)).

The kernel stays truncated at the unfiltered radius (the cells do not change), so a
kernel widened by a large footprint loses part of its energy: :func:`truncation_kept`
estimates that part (:func:`truncation_kept_root` the same from ``|C0| / |C1|``, per
lane and noise without a determinant, root or ``erf``). A noise whose kept variance
falls below :data:`FADE_END` is faded out (smoothly from :data:`FADE_START`) and then
not evaluated at all, so the cost of a lookup falls with distance; cosine waves are
attenuated by ``exp(-2 pi^2 f^T Sigma f)``.

What the footprint removed is not lost: H is not linear, so the colour of a filtered
region is ``E[H(v + s Z)]`` with ``v`` the filtered sum, ``s`` the standard deviation
removed and ``Z ~ N(0, 1)`` (Heitz & Neyret 2018 prefilter their inverse CDF the same
way). :func:`prefiltered_histogram` tabulates it exactly for the piecewise-linear H over
(value, removed std), so far away (``v -> 0``, ``s -> total std``) the colour converges
to the texture's mean with no bias in between.

The Dr.Jit functions here work on lists of Floats (symmetric matrices as their upper
triangle, row by row) and are called by :mod:`mi_gabor.texture` inside the one noise
evaluation; :func:`prefiltered_histogram` is numpy, run once per texture.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from typing import Any, NamedTuple

import drjit as dr
import numpy as np

from . import noise as _noise

#: Kept variance fraction of a noise at which its fade-out starts.
FADE_START = 0.1
#: Kept variance fraction below which a noise is dropped (not evaluated).
FADE_END = 0.02
#: Removed standard deviations tabulated by :func:`prefiltered_histogram`, over
#: ``[0, PREFILTER_STD_RANGE * (hi - lo)]`` of the histogram's input range.
PREFILTER_STDS = 64
PREFILTER_STD_RANGE = 0.5
#: With a truncation radius beyond the unfiltered one, a filtered kernel is truncated
#: where the share of its squared integral beyond the radius falls to this (along its
#: widest axis).
REACH_TAIL = 0.01


def sym_index(i: int, j: int, dim: int) -> int:
    """Position of entry (i, j) of a symmetric ``dim x dim`` matrix in its upper
    triangle stored row by row."""
    if i > j:
        i, j = j, i
    return i * dim - i * (i - 1) // 2 + (j - i)


def covariance(axes: Sequence[Sequence[Any]], dim: int) -> list[Any]:
    """``Sigma = sum_j f_j f_j^T`` of footprint axes, as an upper triangle.

    Parameters
    ----------
    axes : sequence of sequences of Float
        Each axis has at least ``dim`` components (only the first ``dim`` are used).
    """
    out = []
    for i in range(dim):
        for j in range(i, dim):
            acc = None
            for f in axes:
                acc = f[i] * f[j] if acc is None else dr.fma(f[i], f[j], acc)
            out.append(acc)
    return out


def _det_adj(c: list[Any], dim: int) -> tuple[Any, list[Any]]:
    """Determinant and adjugate (upper triangle) of a symmetric 2x2 or 3x3 matrix."""
    if dim == 2:
        a, b, d = c
        return a * d - b * b, [d, -b, a]
    a, b, cc, d, e, f = c  # [[a b c] [b d e] [c e f]]
    A = d * f - e * e
    B = cc * e - b * f
    C = b * e - cc * d
    D = a * f - cc * cc
    E = b * cc - a * e
    F = a * d - b * b
    return a * A + b * B + cc * C, [A, B, C, D, E, F]


class KernelConstants(NamedTuple):
    """What :func:`filtered_kernel`, :func:`truncation_kept` and :func:`reach` need of a
    noise that does not depend on the footprint (per noise, the same on every lane): a
    caller that evaluates many lookups can compute them once per noise
    (:func:`kernel_constants`) instead of once per lookup."""

    c0: Any  # 1 / (2 pi a^2), the unfiltered envelope's variance
    c0_pow: Any  # c0^dim = |C0|
    e_f: Any  # 2 pi |F|^2 / a^2 (None without carrier)
    overlap: Any  # exp(-e_f) (None without carrier)
    trunc_r2: Any  # -ln(TRUNCATION) / (pi a^2), the squared truncation radius


def kernel_constants(bandwidth: Any, carrier: Sequence[Any] | None, dim: int) -> KernelConstants:
    """The :class:`KernelConstants` of a kernel of bandwidth ``a`` and carrier ``F``
    (None: ``F = 0``) in ``dim`` (2 or 3) filtered dimensions; floats or Dr.Jit arrays
    (one value per noise, or per lane)."""
    c0 = 1.0 / (2.0 * math.pi * bandwidth * bandwidth)
    e_f = overlap = None
    if carrier is not None:
        f2 = 0.0
        for i in range(dim):
            f2 = f2 + carrier[i] * carrier[i]
        # 4 pi^2 F^T C0 F = 2 pi |F|^2 / a^2
        e_f = 2.0 * math.pi * f2 / (bandwidth * bandwidth)
        overlap = dr.exp(-e_f)
    trunc_r2 = -math.log(_noise.TRUNCATION) / math.pi / (bandwidth * bandwidth)
    return KernelConstants(c0, dr.power(c0, dim), e_f, overlap, trunc_r2)


def filtered_kernel(
    bandwidth: Any, carrier: Sequence[Any] | None, sigma: list[Any], dim: int,
    constants: KernelConstants | None = None, with_root: bool = False,
) -> tuple[Any, ...]:
    """The Gabor kernel convolved with a Gaussian footprint (all in noise space).

    Parameters
    ----------
    bandwidth : Float
        ``a`` of the unfiltered kernel.
    carrier : sequence of Float (length ``dim``) or None
        ``F`` (None: ``F = 0``).
    sigma : list of Float
        Footprint covariance over the first ``dim`` noise-space axes (upper triangle);
        ``dim`` is 2 or 3.
    constants : KernelConstants, optional
        :func:`kernel_constants` of ``bandwidth`` and ``carrier`` (computed here if
        not given; the same values either way).

    Returns
    -------
    envelope : list of Float
        ``Q = C1^-1 / 2`` (upper triangle), for ``gabor_noise(..., envelope=...)``.
    carrier : list of Float or None
        ``mu`` (None when ``F = 0``: it stays 0).
    amplitude : Float
        ``amp``.
    kept : Float
        ``rho``, variance of the filtered noise over the unfiltered one (no truncation).
    root : Float
        With ``with_root`` only: ``sqrt(|C0| / |C1|)``, for :func:`truncation_kept_root`.
    """
    k = kernel_constants(bandwidth, carrier, dim) if constants is None else constants
    c0 = k.c0
    c1 = list(sigma)
    for i in range(dim):
        j = sym_index(i, i, dim)
        c1[j] = c1[j] + c0
    det, adj = _det_adj(c1, dim)
    inv_det = dr.rcp(det)
    inv = [x * inv_det for x in adj]
    envelope = [0.5 * x for x in inv]
    ratio = k.c0_pow * inv_det  # |C0| / |C1|
    if carrier is None:
        amp = dr.sqrt(ratio)
        return (envelope, None, amp, amp) + ((amp,) if with_root else ())
    mu = []
    for i in range(dim):
        acc = 0.0
        for j in range(dim):
            acc = acc + inv[sym_index(i, j, dim)] * carrier[j]
        mu.append(c0 * acc)
    f_mu = 0.0
    for i in range(dim):
        f_mu = f_mu + carrier[i] * mu[i]
    # mu^T C1 mu = c0 F . mu
    e_mu = 4.0 * math.pi**2 * c0 * f_mu
    # One exponential for both: exp(e_mu - e_f) is half^2 (per lookup and noise, these
    # transcendentals are most of the filtering's own cost besides the impulse loop).
    half = dr.exp(-0.5 * (k.e_f - e_mu))
    root = dr.sqrt(ratio)
    overlap = k.overlap
    amp = root * half
    kept = root * dr.fma(half, half, overlap) / (1.0 + overlap)
    return (envelope, mu, amp, kept) + ((root,) if with_root else ())


def reach(sigma: list[Any], bandwidth: Any, dim: int, max_radius: float,
          c0: Any = None) -> Any:
    """Truncation radius of a filtered kernel, in sub-cells of :func:`noise.gabor_noise`
    (UInt32, from ``k = SUBDIVISION[dim]``, the unfiltered radius ``r``, to
    ``floor(k max_radius)``).

    The filtered envelope ``exp(-d^T Q d)`` has covariance ``C1 = C0 + Sigma``; along
    its widest axis its standard deviation is ``s1 = sqrt(c0 + lambda_max(Sigma))``
    against ``s0 = sqrt(c0)`` unfiltered. Its squared envelope leaves the share
    ``exp(-R^2 / s1^2)`` beyond ``R``, so ``R = s1 sqrt(ln(1 / REACH_TAIL))``; the
    unfiltered radius is ``r = s0 sqrt(-2 ln TRUNCATION)``.

    Parameters
    ----------
    sigma : list of Float
        Footprint covariance in noise space (upper triangle), ``dim`` 2 or 3.
    c0 : Float, optional
        ``KernelConstants.c0`` of ``bandwidth`` (computed if not given).
    """
    UInt32 = dr.uint32_array_t(type(bandwidth))
    if c0 is None:
        c0 = 1.0 / (2.0 * math.pi * bandwidth * bandwidth)
    if dim == 2:
        a, b, d = sigma
        lam = 0.5 * (a + d) + dr.sqrt(dr.fma(0.25 * (a - d), a - d, b * b))
    else:  # the trace bounds the largest eigenvalue
        lam = sigma[0] + sigma[3] + sigma[5]
    k = _noise.SUBDIVISION[dim]
    per_s = k * math.sqrt(math.log(1.0 / REACH_TAIL) / (-2.0 * math.log(_noise.TRUNCATION)))
    sub = dr.ceil(per_s * dr.sqrt(1.0 + lam / c0) - 1e-4)
    # Non-finite footprints (dropped lanes) clip to the largest reach.
    top = float(int(k * max_radius))
    sub = dr.select(dr.isfinite(sub), sub, top)
    return UInt32(dr.clip(sub, float(k), top))


def truncation_kept(envelope_det: Any, bandwidth: Any, dim: int,
                    radius_scale: Any = 1.0, trunc_r2: Any = None) -> Any:
    """Fraction of a filtered kernel's squared integral that its truncation radius
    (``radius_scale`` times the unfiltered one) keeps, relative to the unfiltered
    kernel's (1 without footprint).

    The squared envelope ``exp(-2 d^T Q d)`` is approximated by the isotropic one with
    the same determinant; a ball of radius ``r`` then holds the fraction
    ``P(chi^2_D <= 2 b r^2)`` of its integral. ``trunc_r2``: ``r^2`` unfiltered
    (``KernelConstants.trunc_r2``, computed if not given).
    """
    r2 = trunc_r2
    if r2 is None:
        r2 = -math.log(_noise.TRUNCATION) / math.pi / (bandwidth * bandwidth)
    root = dr.sqrt(envelope_det) if dim == 2 else (
        dr.cbrt(envelope_det) if dim == 3 else dr.sqrt(dr.sqrt(envelope_det)))
    # Unfiltered, b0 r^2 = 2 pi a^2 r^2 = -2 ln(TRUNCATION) whatever a: a constant.
    unfiltered = _ball_fraction(-2.0 * math.log(_noise.TRUNCATION), dim)
    return _ball_fraction(2.0 * root * r2 * radius_scale * radius_scale, dim) * (
        1.0 / unfiltered)


#: :func:`truncation_kept_root` in 3D at the unfiltered radius, as a polynomial in
#: ``z = (s - 5/8) / (3/8)``, ``s = (|C0| / |C1|)^(1/6)`` in ``[1/4, 1]`` (coefficients of
#: ``z^0, z^1, ...``): a least-squares fit of degree 11 to the exact
#: ``P(chi^2_3 <= 2 x0 s^2) / P(chi^2_3 <= 2 x0)``, maximum absolute error 1.2e-6 in
#: float32 (``tests/test_filtering.py`` checks it). Below ``s = 1/4`` the kept variance
#: is below ``s^3 < FADE_END``: the noise is dropped whatever the factor.
TRUNC3_C = (0.93441810937378, 0.25312966965768224, -0.3945547677999377,
             0.27037880141869763, 0.016184646408041577, -0.16510891762886148,
             0.09802795944719479, 0.015145304159807516, -0.04272469448705394,
             0.012095486280248173, 0.006337381581509446, -0.003329105442248077)
_TRUNC3_S_MIN = 0.25


def truncation_kept_root(root: Any, dim: int, radius_scale: Any = 1.0) -> Any:
    """:func:`truncation_kept` of a kernel filtered along all its ``dim`` (2 or 3) axes,
    from ``root = sqrt(|C0| / |C1|)`` (:func:`filtered_kernel` ``with_root``), with no
    determinant, root or ``erf`` per lane.

    With ``det Q = 1 / (2^D |C1|)`` and ``r^2 = x0 c0`` (``x0 = -2 ln TRUNCATION``), the
    ball's ``b r^2 = x0 s^2 root^(2 / D)`` (``s`` = ``radius_scale``): in 2D the exact
    ``1 - exp(-x)``; in 3D at the unfiltered radius (``radius_scale`` the float 1) the
    polynomial :data:`TRUNC3_C` in ``root^(1/3)`` (error 1.2e-6), else the exact form.
    """
    x0 = -2.0 * math.log(_noise.TRUNCATION)
    unfiltered = _ball_fraction(x0, dim)
    if dim == 2:
        return _ball_fraction(x0 * radius_scale * radius_scale * root, 2) * (1.0 / unfiltered)
    if dim != 3:
        raise ValueError("truncation_kept_root: dim must be 2 or 3")
    if isinstance(radius_scale, float) and radius_scale == 1.0:
        s = _cbrt_unit(dr.clip(root, _TRUNC3_S_MIN**3, 1.0))
        z = (s - 0.625) * (1.0 / 0.375)
        p = dr.fma(z, TRUNC3_C[-1], TRUNC3_C[-2])
        for c in TRUNC3_C[-3::-1]:
            p = dr.fma(p, z, c)
        return p
    return _ball_fraction(x0 * radius_scale * radius_scale * dr.cbrt(root * root), 3) * (
        1.0 / unfiltered)


def _cbrt_unit(x: Any) -> Any:
    # x^(1/3) for x in [2^-6, 1] (relative error 4.4e-7): the bit-level guess of
    # x^(-1/3) and three Newton steps y <- y (4 - x y^3) / 3, no division (dr.cbrt's
    # frexp, selects and division cost about twice as much).
    Float = type(x)
    UInt32 = dr.uint32_array_t(Float)
    y = dr.reinterpret_array(Float, 0x54A2FA8C - dr.reinterpret_array(UInt32, x) // 3)
    for _ in range(3):
        y = y * dr.fma(-x * y, y * y, 4.0) * (1.0 / 3.0)
    return x * y * y


def _ball_fraction(x: Any, dim: int) -> Any:
    # P(chi^2_D <= 2x): share of exp(-b |d|^2)'s integral inside |d|^2 < x / b.
    lib = math if isinstance(x, float) else dr
    if lib is math:
        e = math.exp(-x)
    else:  # per lane and noise: the noise's own 2^t polynomial (1.7e-7), not dr.exp
        Float = type(x)
        e = _noise._exp2(dr.maximum(x * -math.log2(math.e), -60.0), Float,
                         dr.int32_array_t(Float))
    if dim == 2:
        return 1.0 - e
    if dim == 3:
        return lib.erf(lib.sqrt(x)) - 2.0 * lib.sqrt(x / math.pi) * e
    return 1.0 - (1.0 + x) * e


def sym_det(c: list[Any], dim: int) -> Any:
    """Determinant of a symmetric matrix given as its upper triangle (dim 2, 3, 4;
    dim 4 only block-diagonal with the last axis apart)."""
    if dim == 4:
        return _det_adj([c[sym_index(i, j, 4)] for i in range(3) for j in range(i, 3)], 3)[
            0
        ] * c[sym_index(3, 3, 4)]
    return _det_adj(c, dim)[0]


def fade(kept: Any) -> Any:
    """Weight of a noise whose kept variance fraction is ``kept``: 1 above
    :data:`FADE_START`, 0 below :data:`FADE_END`, smooth (C1) in between."""
    t = dr.clip((kept - FADE_END) / (FADE_START - FADE_END), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def cosine_attenuation(fx: Any, fy: Any, axes: Sequence[Sequence[Any]]) -> Any:
    """``exp(-2 pi^2 f^T Sigma f)`` for a cosine of frequency (fx, fy) in texture space
    (cycles per example pixel) and footprint axes in texture space."""
    acc = 0.0
    for f in axes:
        p = fx * f[0] + fy * f[1]
        acc = acc + p * p
    return dr.exp(-2.0 * math.pi**2 * acc)


def prefiltered_histogram(
    values: Sequence[float], input_range: Sequence[float], n_stds: int = PREFILTER_STDS,
    s_max: float | None = None,
) -> tuple[np.ndarray, float]:
    """Table of ``E[H(v + s Z)]``, ``Z ~ N(0, 1)``, for the piecewise-linear H.

    Parameters
    ----------
    values : sequence of float, length B
        H at B equally spaced inputs over ``input_range`` (linear in between, constant
        outside, as the evaluator reads it).
    input_range : (lo, hi)
    n_stds : int
        Rows: ``s_j = j * s_max / (n_stds - 1)``.
    s_max : float, optional
        Default ``PREFILTER_STD_RANGE (hi - lo)``.

    Returns
    -------
    table : ndarray, shape (n_stds, B), float64
        Row 0 is H itself; column i is at input ``v_i``, the i-th histogram input.
    s_max : float
    """
    h = np.asarray(values, dtype=np.float64)
    lo, hi = float(input_range[0]), float(input_range[1])
    n = len(h)
    step = (hi - lo) / (n - 1)
    if s_max is None:
        s_max = PREFILTER_STD_RANGE * (hi - lo)
    # H = h_0 + sum_k dm_k relu(x - x_k) with dm_k the slope changes at the inputs
    # (slopes 0 outside the range), and E[relu(u + s Z)] = u Phi(u/s) + s phi(u/s). The
    # inputs are equally spaced, so per std the sum is one convolution with that ramp.
    slopes = np.concatenate([[0.0], np.diff(h) / step, [0.0]])
    dm = np.diff(slopes)  # (n,)
    u = np.arange(-(n - 1), n) * step  # (2n - 1,)
    table = np.empty((n_stds, n))
    table[0] = h
    for j, sd in enumerate(np.linspace(0.0, s_max, n_stds)[1:], start=1):
        z = u / sd
        ramp = u * _ndtr(z) + sd * _exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi)
        # np.convolve's dot products go through BLAS (rounding by CPU); einsum does not.
        windows = np.lib.stride_tricks.sliding_window_view(ramp, n)
        table[j] = h[0] + np.einsum("ij,j->i", windows, dm[::-1])
    return table, s_max


_erf = np.vectorize(math.erf, otypes=[np.float64])
# The C library's exp: numpy's rounds differently with AVX-512.
_exp = np.vectorize(math.exp, otypes=[np.float64])


def _ndtr(z: np.ndarray) -> np.ndarray:
    # The normal CDF without importing scipy at render load time.
    return 0.5 * (1.0 + _erf(z / math.sqrt(2.0)))


def pack_corners(tables: Sequence[np.ndarray]) -> np.ndarray:
    """Tables of one shape ``(rows, n)`` laid out for :func:`table_lookup`: per bilinear
    cell ``(j, i)`` (``j < rows - 1``, ``i < n - 1``, row-major), the corners ``(j, i)``,
    ``(j, i + 1)``, ``(j + 1, i)``, ``(j + 1, i + 1)`` of each table in turn.

    A lookup then reads its ``4 T`` values with one packet gather (contiguous, one
    cache line for ``T <= 2``) instead of ``4 T`` scattered gathers; the values, and so
    the results, are the same.

    Returns
    -------
    ndarray, shape ((rows - 1) * (n - 1) * 4 * T,), float32
    """
    corners = [np.stack([t[:-1, :-1], t[:-1, 1:], t[1:, :-1], t[1:, 1:]], axis=-1)
               for t in (np.asarray(t, dtype=np.float32) for t in tables)]
    return np.concatenate(corners, axis=-1).ravel()


def table_lookup(packed: Any, n_tables: int, v: Any, s: Any, lo: Any, v_scale: Any,
                 s_scale: Any, n: int, rows: int) -> list[Any]:
    """Bilinear lookups at (value ``v``, std ``s``) of ``n_tables`` tables from
    :func:`prefiltered_histogram` (``rows`` stds by ``n`` columns), packed by
    :func:`pack_corners`: column ``(v - lo) v_scale``, row ``s s_scale``, with
    ``v_scale = (n - 1) / (hi - lo)`` and ``s_scale = (rows - 1) / s_max`` (see
    :func:`table_scales`); values and stds beyond the tables are clamped to their edges."""
    Float = type(v)
    UInt32 = dr.uint32_array_t(Float)
    t = dr.clip((v - lo) * v_scale, 0.0, n - 1)
    i0 = dr.minimum(UInt32(t), n - 2)
    fi = t - Float(i0)
    u = dr.clip(s * s_scale, 0.0, rows - 1)
    j0 = dr.minimum(UInt32(u), rows - 2)
    fj = u - Float(j0)
    size = 4 * n_tables
    c = dr.gather(array_x(Float), packed, j0 * (n - 1) + i0, shape=(size, dr.width(v)))
    return [dr.lerp(dr.lerp(c[4 * k], c[4 * k + 1], fi), dr.lerp(c[4 * k + 2], c[4 * k + 3], fi),
                    fj) for k in range(n_tables)]


def table_scales(lo: float, hi: float, s_max: float, n: int, rows: int) -> tuple[float, float]:
    """``(v_scale, s_scale)`` of :func:`table_lookup` for a table over ``[lo, hi]`` and
    stds up to ``s_max``: multiplications instead of divisions per lookup."""
    return (n - 1) / (hi - lo), (rows - 1) / s_max


def array_x(cls: Any) -> Any:
    """The dynamically sized array (``ArrayXf``, ``ArrayXu``) of a Dr.Jit array type's
    elements, for packet gathers (``dr.gather(array_x(Float), ..., shape=(n, width))``)."""
    suffix = {dr.VarType.Float32: "f", dr.VarType.UInt32: "u"}[dr.type_v(cls)]
    return getattr(sys.modules[cls.__module__], "ArrayX" + suffix)


#: The sRGB decoding table: inputs over [lo, hi] (clipped to [0, 1] first, as the plugin
#: does), stds up to SRGB_STD_MAX.
SRGB_RANGE = (-0.5, 1.5)
SRGB_BINS = 512
SRGB_STD_MAX = 0.25
_srgb_tables: dict[Any, Any] = {}


def srgb_to_linear(c: Any) -> Any:
    """sRGB decoding of values clipped to [0, 1] (Dr.Jit or numpy)."""
    if isinstance(c, np.ndarray):
        c = np.clip(c, 0.0, 1.0)
        return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    c = dr.clip(c, 0.0, 1.0)
    return dr.select(c <= 0.04045, c / 12.92, dr.power((c + 0.055) / 1.055, 2.4))


def prefiltered_srgb_to_linear(c: Any, std: Any) -> Any:
    """``E[srgb_to_linear(c + std Z)]``: decoding of a colour component that still
    varies with standard deviation ``std`` over the footprint (the decoding is convex,
    so decoding the mean would darken distant texture).

    Exact decoding plus a tabulated correction that is exactly 0 at ``std = 0``, so
    without a footprint the result is :func:`srgb_to_linear`'s to the bit.
    """
    lo, hi = SRGB_RANGE
    (corr,) = table_lookup(srgb_table(dr.backend_v(c)), 1, c, std, lo,
                           *table_scales(lo, hi, SRGB_STD_MAX, SRGB_BINS, PREFILTER_STDS),
                           SRGB_BINS, PREFILTER_STDS)
    return srgb_to_linear(c) + corr


def srgb_table(backend: Any) -> Any:
    """The correction table of :func:`prefiltered_srgb_to_linear` on a backend (built on
    first use, once per process)."""
    if backend not in _srgb_tables:
        x = np.linspace(SRGB_RANGE[0], SRGB_RANGE[1], SRGB_BINS)
        table, _ = prefiltered_histogram(srgb_to_linear(x), SRGB_RANGE, s_max=SRGB_STD_MAX)
        table = table - table[0][None, :]  # the correction
        if backend == dr.JitBackend.CUDA:
            import drjit.cuda.ad as m
        else:
            import drjit.llvm.ad as m
        # From a list: an array mapped from a numpy buffer may be flagged unaligned,
        # which rules out packet gathers (see mi_gabor.kinds.base.opaque).
        a = m.Float(pack_corners([table]).tolist())
        dr.make_opaque(a)
        _srgb_tables[backend] = a
    return _srgb_tables[backend]
