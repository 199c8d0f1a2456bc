"""Sparse-convolution Gabor noise in Dr.Jit: the one implementation of the noise.

After Lagae, Lefebvre, Drettakis & Dutré 2009. Impulses have density ``N / r^D`` (``N``
impulses per cell of side ``r``, the kernel radius), uniformly random positions and
random-sign weights (+1 or -1), drawn from a generator seeded by a hash of the cell
coordinates and the noise's seed. The noise at ``y`` is the sum of the truncated kernels

    g(d) = exp(-pi a^2 |d|^2) cos(2 pi F . d),   |d| < r,   d = y - y_impulse,

over the impulses that can reach ``y``. Truncating at ``|d| < r`` (rather than "in the
neighbouring cells") makes the value independent of the grid, so cell borders leave no
seams.

To waste fewer impulse-point pairs, the 2D grid has sub-cells of side ``r / 2`` holding
``N / 4`` impulses each (``N`` not a multiple of 4: ``floor(N / 4)``, plus one with
probability ``(N mod 4) / 4``): the 5 x 5 sub-cells around a point cover ``6.25 r^2``
where 3 x 3 cells of side ``r`` cover ``9 r^2`` (the kernel's disk is ``pi r^2``). With
independent zero-mean weights the spectrum depends on the impulse density only, so
this changes no second-order statistic. ``exp`` and ``cos`` are short polynomials
(errors below 2e-7). 3D and 4D keep cells of side ``r``.

Everything here is written on Dr.Jit arrays of whatever backend the input points have
(LLVM on the CPU, CUDA on a GPU); the loop over rows of cells is symbolic
(``dr.while_loop``) so the kernel stays small (except the point-sampled 2D path, see
:data:`UNROLL_ROWS_IMPULSES`), and parameters arrive as opaque arrays so
new values never trigger a recompile.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import drjit as dr

#: Kernel truncation: the envelope is cut where it falls to this fraction of its peak.
TRUNCATION = 0.01

#: Impulse loops up to this count are unrolled into the kernel (10-20% faster renders);
#: longer ones stay symbolic so that the kernel, and its compile time, stay small.
UNROLL_IMPULSES = 16

#: Sub-cells per kernel radius along each axis, per dimension. In 2D the (2k + 1)^2
#: sub-cells of side r / 2 around a point cover 6.25 r^2 instead of the 9 r^2 of 3 x 3
#: cells of side r (the kernel's disk is pi r^2): 30% fewer impulse-point pairs.
SUBDIVISION = {2: 2, 3: 1, 4: 1}

#: E[w^2] for random-sign impulse weights (+1 or -1).
_WEIGHT_MOMENT2 = 1.0

#: In 2D, point-sampled (no envelope, no gradient), the 5 rows of sub-cells are unrolled
#: too when a sub-cell holds at most this many impulses (N <= 4, the analysis default):
#: 12-20 % faster than the symbolic row loop, same bits. That path has one body per kind
#: of noise (texture.py loops over noises symbolically), but with 2 impulses per
#: sub-cell the bench descriptor's first call compiled 0.7 s longer (2.0-2.3 s against
#: the 2 s target). The filtered path loops over its noises the same way and unrolls its
#: rows under the same rule (``unroll_rows``; 16-spp plane -3 %, 1 spp -6 %, first cold
#: render +0.1 s); the gradient path unrolls its noises, and keeps the row loop. 0 turns
#: it off.
UNROLL_ROWS_IMPULSES = 1

#: The impulse generator: ``rng <- rng * LCG_MUL + LCG_ADD`` (mod 2^32), Numerical
#: Recipes' LCG. These constants, and the polynomials below, are the algorithm's
#: definition: the exported shaders (:mod:`mi_gabor.export`) read them from here.
LCG_MUL = 1664525
LCG_ADD = 1013904223

#: 2^t on [-1/2, 1/2] and sin(2 pi s) / s in s^2 on [-1/4, 1/4]: Chebyshev fits, max
#: errors 1.7e-7 (relative) and 3e-8 (absolute). (Degree 4 for 2^t, 2.7e-6, saved one FMA
#: per impulse, within the timing noise, and tipped the greedy spectral fit of a test.)
EXP2_C = (1.0000000755142244, 0.6931472067162208, 0.24022107265229553, 0.05550327202259954,
          0.00967604192991675, 0.0013400436945358244)
#: 2^t for the filtered kernel only (:func:`_exp2_neg`): degree 4, relative error 2.7e-6
#: (a relative-error minimax fit), one FMA fewer per impulse. The point path and the
#: analysis keep EXP2_C's bits; filtered colours move by at most 7e-7 (the bench's 16-spp
#: solid from afar and plane; the solid's texture alone then takes 0.93-0.95x the time).
EXP2_NEG_C = (0.9999992615941886, 0.6931218641180361, 0.24024747962216822,
              0.05591747869382372, 0.00956984101430348)
#: sin(2 pi s) / s as a polynomial in s^2 (see EXP2_C).
SIN_C = (6.283185280254754, -41.34168066379871, 81.60248033349706, -76.58127233317532,
         39.7606102947985)


def kernel_radius(bandwidth: Any) -> Any:
    """Truncation radius of the kernel ``exp(-pi a^2 |d|^2)``, in noise-space units
    (floats or Dr.Jit arrays)."""
    return math.sqrt(-math.log(TRUNCATION) / math.pi) / bandwidth


def pairs_per_lookup(impulses_per_cell: float, dim: int = 2) -> float:
    """Impulse-point pairs one noise evaluates per lookup, on average: the
    ``(2k + 1)^D`` sub-cells around a point (``k = SUBDIVISION[D]``) times their
    ``N / k^D`` impulses (2D: ``6.25 N``; 3D and 4D: ``3^D N``)."""
    k = SUBDIVISION[dim]
    return (2 * k + 1) ** dim * impulses_per_cell / k**dim


def unit_variance_scale(bandwidth: Any, frequency: Any, impulses_per_cell: Any,
                        dim: int) -> Any:
    """Factor that gives the noise unit variance (works on floats and Dr.Jit arrays).

    For a Poisson-like field of density ``lambda = N / r^D`` with weights of second
    moment ``E[w^2]`` (1 for random signs), Var = lambda E[w^2] integral(g^2), and in D
    dimensions

        integral(g^2) = (1/2) (2 a^2)^(-D/2) (1 + exp(-2 pi f^2 / a^2)),

    the second term being the overlap of the two spectral blobs (matters when f < a).
    Truncation removes a fraction ``TRUNCATION^2`` of it, which is neglected.
    """
    a2 = bandwidth * bandwidth
    r = kernel_radius(bandwidth)
    density = impulses_per_cell / r**dim
    integral = 0.5 * (2.0 * a2) ** (-0.5 * dim) * (1.0 + dr.exp(-2.0 * math.pi * frequency**2 / a2))
    # sqrt and a division, not dr.rsqrt: the LLVM backend lowers rsqrt to the CPU's
    # approximate instruction (rsqrt14 with AVX-512, rsqrtps with AVX2) plus a Newton
    # step, whose last bits differ between CPUs; sqrt and division are IEEE-exact.
    return dr.rcp(dr.sqrt(density * _WEIGHT_MOMENT2 * integral))


def sub_cell_side(bandwidth: Any, dim: int) -> tuple[Any, Any]:
    """Side of :func:`gabor_noise`'s sub-cells, ``kernel_radius(bandwidth) / k`` with
    ``k = SUBDIVISION[dim]``, and its reciprocal."""
    side = kernel_radius(bandwidth) * (1.0 / SUBDIVISION[dim])
    return side, dr.rcp(side)


def hash_u32(x: Any) -> Any:
    """32-bit integer mix (lowbias32): a well-spread hash of a UInt32 array."""
    x = x ^ (x >> 16)
    x = x * 0x7FEB352D
    x = x ^ (x >> 15)
    x = x * 0x846CA68B
    return x ^ (x >> 16)


def mix_u32(x: Any) -> Any:
    """:func:`hash_u32` without its last xorshift, the per-sub-cell seed: its top bits
    (the signs, and through the LCG's multiply every position) are as well mixed; the
    last xorshift only spreads them into the low bits."""
    x = x ^ (x >> 16)
    x = x * 0x7FEB352D
    x = x ^ (x >> 15)
    return x * 0x846CA68B


def hash_u32_int(x: int) -> int:
    """:func:`hash_u32` on a Python int (taken modulo 2^32): the same bits, for seeds
    computed once on the host so that every backend gets identical ones."""
    x &= 0xFFFFFFFF
    x ^= x >> 16
    x = (x * 0x7FEB352D) & 0xFFFFFFFF
    x ^= x >> 15
    x = (x * 0x846CA68B) & 0xFFFFFFFF
    return x ^ (x >> 16)


def gabor_noise(
    y: Sequence[Any],
    bandwidth: Any,
    carrier: Sequence[Any] | None,
    impulses_per_cell: Any,
    seed: Any,
    active: Any = True,
    envelope: Sequence[Any] | None = None,
    gradient: bool = False,
    sampler: Any = None,
    radius_cells: Any = None,
    unroll_rows: bool | None = None,
    cell_side: tuple[Any, Any] | None = None,
) -> Any:
    """One Gabor noise in D = len(y) dimensions, not normalised.

    Parameters
    ----------
    y : sequence of Float, length D (2, 3 or 4)
        Points in noise space (after the noise's scaling and rotation).
    bandwidth : Float
        Envelope parameter ``a`` (cycles per noise-space unit).
    carrier : sequence of Float, length D, or None
        Carrier frequency vector ``F`` (cycles per noise-space unit). ``None`` means
        ``F = 0``: the kernel is a plain Gaussian and its cosine (a third of the work
        per impulse) is skipped. Most analysed noises are of this kind.
    impulses_per_cell : int or UInt32
        Impulse density ``N``: impulses per square (cube) of side ``r``. A Python int
        (the descriptor's structure) unrolls the impulse loop when a sub-cell holds at
        most :data:`UNROLL_IMPULSES`; otherwise it stays symbolic.
    seed : UInt32
        Per-noise seed (already hashed with the noise index).
    active : Bool, optional
        Lanes to evaluate; others return 0. Masked lanes leave the loops at once, so a
        SIMD packet of rays that missed the surface costs nothing.
    envelope : sequence of Float, optional
        Per-lane anisotropic envelope ``exp(-d^T Q d)`` replacing ``exp(-pi a^2 |d|^2)``
        (a filtered kernel, see :mod:`mi_gabor.filtering`): the upper triangle of the
        symmetric ``Q`` row by row, ``D (D + 1) / 2`` Floats in noise-space units.
        Impulses, cells and the truncation radius (``kernel_radius(bandwidth)``) stay
        those of the unfiltered noise, so both are the same realisation. ``None``: the
        isotropic envelope, bit for bit as without it.
    radius_cells : UInt32, optional
        With ``envelope`` only: per lane, the truncation radius in sub-cells (side
        ``r / k``, ``k = SUBDIVISION[D]``), at least ``k`` (the unfiltered radius ``r``).
        A filtered envelope is wider than the kernel; cut at ``r`` it loses the impulses
        beyond, and the filtered value is then not the footprint's average. Sub-cells
        beyond the usual ``(2k + 1)^D`` block are visited by a second loop that lanes of
        reach ``k`` skip, so they cost nothing there; the impulses are the same, so the
        value is that of the same realisation, truncated farther. ``None``: ``r``.
    gradient : bool
        Also return the exact derivative with respect to ``y``, accumulated in the same
        loops from the same impulses (the kernel's closed-form derivative); with the
        isotropic envelope only (``envelope`` None).
    sampler : callable, optional
        Per-impulse carriers (Galerne et al. 2012): ``sampler(rng) -> (rng, F, phase,
        amplitude)`` draws from the impulse's generator state ``rng`` (UInt32) a carrier
        ``F`` (list of D Floats, cycles per noise-space unit), a phase (in turns) and an
        amplitude (Float), e.g. :meth:`mi_gabor.spectral_table.TableSampler.draw`;
        ``carrier`` must be None. The kernel is then
        ``amplitude exp(-pi a^2 |d|^2) cos(2 pi (F . d + phase))``.
    unroll_rows : bool, optional
        In 2D without gradient, unroll the rows of sub-cells when a sub-cell holds at
        most :data:`UNROLL_ROWS_IMPULSES` impulses. Default: without ``envelope`` only.
        A caller that traces this function once per kind of noise (inside its own
        symbolic loop over noises) can afford it with an envelope too; one that traces
        it once per noise should not (the kernel's compile time grows with the copies).
    cell_side : (Float, Float), optional
        The sub-cells' side and its reciprocal (:func:`sub_cell_side`), for a caller
        that computed them once per noise; default: computed here from ``bandwidth``
        (the same values).

    Returns
    -------
    Float
        Sum of truncated kernels times impulse weights; variance
        ``1 / unit_variance_scale(...)**2``.
    list of Float, length D
        With ``gradient``: d value / d y_i, per noise-space unit.
    """
    if gradient and envelope is not None:
        raise ValueError("gabor_noise: the gradient is that of the isotropic envelope only")
    if sampler is not None and carrier is not None:
        raise ValueError("gabor_noise: a sampler draws the carriers; carrier must be None")
    Float = type(y[0])
    UInt32 = dr.uint32_array_t(Float)
    Int32 = dr.int32_array_t(Float)
    dim = len(y)
    k = SUBDIVISION[dim]
    n_sub = k**dim  # sub-cells per cell of side r
    reach = 2 * k + 1  # sub-cells per axis around the point that the kernel can reach
    # Everything below is in sub-cell units (side r / k): the kernel's radius is k.
    side, inv_side = sub_cell_side(bandwidth, dim) if cell_side is None else cell_side
    scaled = [yi * inv_side for yi in y]
    cell = [dr.floor(s) for s in scaled]
    # Point relative to its sub-cell, plus 1: impulse offsets are drawn in [1, 2).
    frac1 = [s - c + 1.0 for s, c in zip(scaled, cell)]
    cell_u = [UInt32(Int32(c)) for c in cell]
    # exp(-pi a^2 |d|^2) = 2^(exp2_scale |d_sub|^2), since pi a^2 r^2 = ln(1 / TRUNCATION).
    exp2_scale = -math.log2(1.0 / TRUNCATION) / (k * k)
    limit2 = float(k * k)
    if radius_cells is not None:
        if envelope is None:
            raise ValueError("gabor_noise: radius_cells is for a filtered envelope only")
        radius_cells = dr.maximum(UInt32(radius_cells), k)
    # Carrier in cycles per sub-cell side.
    f_sub = None if carrier is None else [f * side for f in carrier]
    chol = neg_chol = neg_f = None
    if envelope is not None:
        # exp(-d^T Q d) = 2^(-|U d|^2) with U^T U = log2(e) Q in sub-cell units (d = side
        # d_sub): U, upper triangular, whitens the envelope. A sub-cell's whitened point
        # U rel is computed once (see ``local``), and an impulse's |U (rel - u)|^2 costs
        # D (D + 1) / 2 FMAs and D for the squares: 2 operations fewer per impulse in 2D
        # (3 in 3D) than the quadratic form of d = rel - u.
        scale = side * side * math.log2(math.e)
        chol = _cholesky_upper([x * scale for x in envelope], dim)
        neg_chol = [[-u for u in row] for row in chol]
        if f_sub is not None:
            neg_f = [-f for f in f_sub]

    # Impulses per sub-cell: `base`, plus one with probability rem / n_sub (so that the
    # density is N / r^D exactly, in expectation, whatever N).
    if isinstance(impulses_per_cell, int):
        base, rem = divmod(impulses_per_cell, n_sub)
        extra_p = rem / n_sub
        n_max = base + (rem > 0)
        unrolled = n_max <= UNROLL_IMPULSES
    else:
        count = UInt32(impulses_per_cell)
        base, extra_p = count // n_sub, Float(count % n_sub) * (1.0 / n_sub)
        unrolled = False

    # d/dd of 2^(s |d|^2) is 2 ln(2) s d times it (d in sub-cell units)
    env_slope = 2.0 * math.log(2.0) * exp2_scale

    def impulse(i, rng, words, rel, keep, acc):
        """Impulse ``i`` of a sub-cell (rel: point relative to the sub-cell, plus 1; with
        an envelope, what ``local`` makes of it). ``acc`` is the value, or with
        ``gradient`` the tuple (value, d/dd_0, ...)."""
        us = []
        for _ in range(dim):
            rng = rng * LCG_MUL + LCG_ADD
            us.append(dr.reinterpret_array(Float, (rng >> 9) | 0x3F800000))  # in [1, 2)
        if chol is None:
            d = [r - u for r, u in zip(rel, us)]
            r2 = d[0] * d[0]
            for dk in d[1:]:
                r2 = dr.fma(dk, dk, r2)
            value = env = _exp2(r2 * exp2_scale, Float, Int32)
            within = r2 < limit2
        else:
            raw, white, f_rel = rel
            # d = raw - u only where a sampler's per-impulse carrier needs it.
            d = None if raw is None else [r - u for r, u in zip(raw, us)]
            s2 = None
            for i_ in range(dim):
                w = white[i_]  # (U (rel - u))_i
                for nu, u in zip(neg_chol[i_], us[i_:]):
                    w = dr.fma(nu, u, w)
                s2 = w * w if s2 is None else dr.fma(w, w, s2)
            # A filtered kernel is cut where its envelope falls to TRUNCATION of its
            # peak, as the unfiltered one (without footprint: |d| < r), within the
            # sub-cells visited; no |d| then (3 operations fewer per impulse). Where
            # the kernel reaches, the exponent is in [log2(TRUNCATION), 0]; lanes
            # outside are discarded below whatever _exp2_neg gives them.
            value = env = _exp2_neg(s2, Float, Int32)
            within = s2 < -math.log2(TRUNCATION)
        f_imp = f_sub
        if sampler is not None:  # this impulse's carrier (per sub-cell side), phase, weight
            rng, f_imp, phase, amp = sampler(rng)
            f_imp = [f * side for f in f_imp]
            env = env * amp
        if f_imp is not None:
            if sampler is None and chol is not None:  # f . (rel - u), f . rel per sub-cell
                phase = f_rel
                for nf, u in zip(neg_f, us):
                    phase = dr.fma(nf, u, phase)
            else:
                phase = f_imp[0] * d[0] if sampler is None else dr.fma(f_imp[0], d[0], phase)
                for fk, dk in zip(f_imp[1:], d[1:]):
                    phase = dr.fma(fk, dk, phase)
            value = env * _cos_2pi(phase, Float)
        # Random sign from bit 31 - (i mod 16) of the sub-cell's sign word.
        sign = (words << (i % 16)) & 0x80000000
        inside = keep & within
        if not gradient:
            value = _flip_sign(value, sign, Float, UInt32)
            return rng, dr.select(inside, value, 0.0) + acc
        # d/dd_k [env cos(2 pi f.d)] = env_slope d_k value - 2 pi f_k env sin(2 pi f.d)
        grads = [env_slope * dk * value for dk in d]
        if f_imp is not None:
            env_sin = env * _cos_2pi(phase - 0.25, Float)  # cos(2 pi (p - 1/4)) = sin(2 pi p)
            grads = [dr.fma(-2.0 * math.pi * fk, env_sin, g) for fk, g in zip(f_imp, grads)]
        terms = [_flip_sign(t, sign, Float, UInt32) for t in (value, *grads)]
        return rng, tuple(dr.select(inside, t, 0.0) + a for t, a in zip(terms, acc))

    def sub_cell(h, rel, acc):
        # The seed itself is the sign word (its top 16 bits, the best mixed) and the
        # extra-impulse draw (low 16 bits); positions come from the LCG steps after it.
        # (A separate LCG step for the word cost 5 % of the evaluation for nothing.)
        rng = words = h
        if unrolled:
            extra = None
            if isinstance(impulses_per_cell, int) and rem:
                extra = Float(rng & 0xFFFF) * (1.0 / 65536.0) < extra_p
            for i in range(n_max):
                if i and i % 16 == 0:
                    rng = rng * LCG_MUL + LCG_ADD
                    words = rng
                keep = extra if (i == base and extra is not None) else True
                rng, acc = impulse(i, rng, words, rel, keep, acc)
            return acc
        draw = Float(rng & 0xFFFF) * (1.0 / 65536.0)
        n_here = dr.select(draw < extra_p, UInt32(base + 1), UInt32(base))

        def cond(i, rng, words, acc):
            return (i < n_here) & active

        def body(i, rng, words, acc):
            refill = (i > 0) & ((i & 15) == 0)
            stepped = rng * LCG_MUL + LCG_ADD
            rng = dr.select(refill, stepped, rng)
            words = dr.select(refill, stepped, words)
            rng, acc = impulse(i & 15, rng, words, rel, True, acc)
            return i + 1, rng, words, acc

        _, _, _, acc = dr.while_loop(
            state=(UInt32(0), rng, words, acc),
            cond=cond,
            body=body,
            labels=("i", "rng", "words", "acc"),
            max_iterations=-1,
        )
        return acc

    # The symbolic loop runs over the rows (all axes but x) of the reach^D block of
    # sub-cells around the point; the reach sub-cells of a row are unrolled.
    n_rows = reach ** (dim - 1)

    def row_cond(c, acc):
        return (c < n_rows) & active

    def row_body(c, acc):
        h = UInt32(seed)
        rest = c
        rel_rows = []
        for ax in range(1, dim):
            o = Int32(rest % reach) - k  # offset in [-k, k]
            rest = rest // reach
            h = hash_u32(h ^ (cell_u[ax] + UInt32(o)))
            rel_rows.append(frac1[ax] - Float(o))
        # The sub-cell's seed is a third of the work per sub-cell: a cheaper mix (mean
        # periodograms over 32 seeds unchanged; a one-multiply one correlated the signs
        # of neighbouring sub-cells and lost half of a sparse noise's variance).
        row = None if chol is None else row_local(rel_rows)
        for ox in range(-k, k + 1):
            hc = mix_u32(h ^ (cell_u[0] + (ox & 0xFFFFFFFF)))
            rel = [frac1[0] - float(ox), *rel_rows] if chol is None or sampler else None
            acc = sub_cell(hc, rel if chol is None else row(ox, rel), acc)
        return c + 1, acc

    def row_local(rel_rows):
        """For a row of sub-cells (offsets ``rel_rows`` along the axes but x): a function
        of the x offset ``ox`` (and the sub-cell's rel, or None) giving what ``impulse``
        needs with an envelope: (rel, U rel, f . rel), at one FMA per sub-cell and
        component that depends on x."""
        # U rel = U[:, 0] (frac_x - ox) + U[:, 1:] rel_rows: only row 0 of U sees x.
        rest0 = None
        for uj, rj in zip(chol[0][1:], rel_rows):
            rest0 = uj * rj if rest0 is None else dr.fma(uj, rj, rest0)
        at0 = dr.fma(chol[0][0], frac1[0], rest0)
        others = []
        for i_ in range(1, dim):
            acc_i = None
            for uj, rj in zip(chol[i_], rel_rows[i_ - 1:]):
                acc_i = uj * rj if acc_i is None else dr.fma(uj, rj, acc_i)
            others.append(acc_i)
        f_at0 = None
        if f_sub is not None:
            f_at0 = f_sub[0] * frac1[0]
            for fj, rj in zip(f_sub[1:], rel_rows):
                f_at0 = dr.fma(fj, rj, f_at0)

        def at(ox, rel):
            if ox == 0:
                return rel, [at0, *others], f_at0
            white0 = dr.fma(chol[0][0], -float(ox), at0)
            f_rel = None if f_at0 is None else dr.fma(f_sub[0], -float(ox), f_at0)
            return rel, [white0, *others], f_rel

        return at

    def local(rel):
        """What ``impulse`` needs of a sub-cell at ``rel`` (any offset): rel itself, or
        with an envelope (rel, U rel, f . rel)."""
        if chol is None:
            return rel
        white = []
        for i_ in range(dim):
            acc_i = None
            for uj, rj in zip(chol[i_], rel[i_:]):
                acc_i = uj * rj if acc_i is None else dr.fma(uj, rj, acc_i)
            white.append(acc_i)
        f_rel = None
        if f_sub is not None:
            f_rel = f_sub[0] * rel[0]
            for fj, rj in zip(f_sub[1:], rel[1:]):
                f_rel = dr.fma(fj, rj, f_rel)
        return (rel if sampler is not None else None), white, f_rel

    width = dr.width(y[0])
    init = tuple(dr.zeros(Float, width) for _ in range(dim + 1)) if gradient else (
        dr.zeros(Float, width))
    if unroll_rows is None:
        unroll_rows = envelope is None
    if (dim == 2 and unroll_rows and not gradient and unrolled
            and n_max <= UNROLL_ROWS_IMPULSES):
        if envelope is None:
            acc = init
            for c in range(n_rows):
                _, acc = row_body(UInt32(c), acc)
            # Without the loop's mask, lanes outside ``active`` computed too: they return 0.
            acc = dr.select(active, acc, 0.0)
        else:
            # A filtered noise is often inactive on whole packets (faded out by a large
            # footprint): a loop of at most one iteration lets those packets skip it.
            def once_body(c, acc):
                for c_ in range(n_rows):
                    _, acc = row_body(UInt32(c_), acc)
                return c + 1, acc

            _, acc = dr.while_loop(
                state=(UInt32(0), init),
                cond=lambda c, acc: (c < 1) & active,
                body=once_body,
                labels=("once", "acc"),
                max_iterations=-1,
            )
    else:
        _, acc = dr.while_loop(
            state=(UInt32(0), init),
            cond=row_cond,
            body=row_body,
            labels=("row", "acc"),
            max_iterations=-1,
        )
    if radius_cells is not None:
        acc = _ring(seed, cell_u, frac1, k, radius_cells, active, acc,
                    lambda h, rel, acc: sub_cell(h, local(rel), acc), Float, UInt32, Int32)
    if gradient:  # per sub-cell side -> per noise-space unit
        return acc[0], [g * inv_side for g in acc[1:]]
    return acc


def _ring(seed, cell_u, frac1, k, reach, active, acc, sub_cell, Float, UInt32, Int32):
    """The sub-cells at offsets in ``[-reach, reach]^D`` outside ``[-k, k]^D`` (what the
    row loop of :func:`gabor_noise` covers), one per iteration of a symbolic loop, with
    the row loop's hashes (the same impulses). Lanes of reach ``k`` do not enter it."""
    dim = len(cell_u)
    K = Int32(reach)

    def cond(o, acc):
        return (o[-1] <= K) & (K > k) & active

    def body(o, acc):
        h = UInt32(seed)
        rel = [frac1[0] - Float(o[0])]
        for ax in range(1, dim):
            h = hash_u32(h ^ (cell_u[ax] + UInt32(o[ax])))
            rel.append(frac1[ax] - Float(o[ax]))
        acc = sub_cell(mix_u32(h ^ (cell_u[0] + UInt32(o[0]))), rel, acc)
        # Next offset (x fastest), jumping over the block the row loop covered.
        o = list(o)
        carry = None
        for ax in range(dim):
            step = (o[ax] + 1) if ax == 0 else dr.select(carry, o[ax] + 1, o[ax])
            carry = step > K if ax == 0 else carry & (step > K)
            o[ax] = dr.select(carry, -K, step) if ax < dim - 1 else step
        inner = o[0] == -k
        for ax in range(1, dim):
            inner &= dr.abs(o[ax]) <= k
        o[0] = dr.select(inner, Int32(k + 1), o[0])
        return tuple(o), acc

    _, acc = dr.while_loop(
        state=(tuple(-K for _ in range(dim)), acc),
        cond=cond,
        body=body,
        labels=("offset", "acc"),
        max_iterations=-1,
    )
    return acc


def _cholesky_upper(p: Sequence[Any], dim: int) -> list[list[Any]]:
    """Upper-triangular ``U`` with ``U^T U = P``, of a symmetric positive-definite ``P``
    given as its upper triangle row by row; row ``i`` of the result holds
    ``U[i, i:]``. A degenerate pivot is clamped to a tiny positive value."""
    it = iter(p)
    P = [[None] * dim for _ in range(dim)]
    for i in range(dim):
        for j in range(i, dim):
            P[i][j] = next(it)
    U = [[None] * dim for _ in range(dim)]
    for i in range(dim):
        piv = P[i][i]
        for k in range(i):
            piv = dr.fma(-U[k][i], U[k][i], piv)
        root = dr.sqrt(dr.maximum(piv, 1e-30))  # not dr.rsqrt: see unit_variance_scale
        inv = dr.rcp(root)
        U[i][i] = root
        for j in range(i + 1, dim):
            v = P[i][j]
            for k in range(i):
                v = dr.fma(-U[k][i], U[k][j], v)
            U[i][j] = v * inv
    return [U[i][i:] for i in range(dim)]


def _flip_sign(value: Any, sign_bit: Any, Float: Any, UInt32: Any) -> Any:
    """``-value`` where ``sign_bit`` (0 or 0x80000000) is set: one XOR on the bits, or a
    select when derivatives flow through ``value`` (bit casts have none)."""
    if dr.grad_enabled(value):
        return dr.select(sign_bit != 0, -value, value)
    return dr.reinterpret_array(Float, dr.reinterpret_array(UInt32, value) ^ sign_bit)


def _exp2(x: Any, Float: Any, Int32: Any) -> Any:
    """2^x for x in [-60, 0]: round, a degree-5 polynomial on [-1/2, 1/2] (relative
    error 1.7e-7), and the exponent added to the float's bits. With derivatives
    enabled on ``x``, Dr.Jit's own exp2 (the bit cast would drop them)."""
    if dr.grad_enabled(x):
        return dr.exp2(x)
    n = dr.round(x)
    t = x - n
    p = dr.fma(t, EXP2_C[5], EXP2_C[4])
    for c in EXP2_C[3::-1]:
        p = dr.fma(p, t, c)
    bits = dr.reinterpret_array(Int32, p) + (Int32(n) << 23)
    return dr.reinterpret_array(Float, bits)


def _exp2_neg(s: Any, Float: Any, Int32: Any) -> Any:
    """2^-s for s in [0, 60], as :func:`_exp2` without negating s (round, ``t = n - s``
    in [-1/2, 1/2], the exponent subtracted from the bits) and with the degree-4
    :data:`EXP2_NEG_C` (relative error 2.7e-6): the filtered kernel's envelope."""
    n = dr.round(s)
    t = n - s
    p = dr.fma(t, EXP2_NEG_C[4], EXP2_NEG_C[3])
    for c in EXP2_NEG_C[2::-1]:
        p = dr.fma(p, t, c)
    bits = dr.reinterpret_array(Int32, p) - (Int32(n) << 23)
    return dr.reinterpret_array(Float, bits)


def _cos_2pi(u: Any, Float: Any) -> Any:
    """cos(2 pi u) for any u: cos(2 pi v) = sin(2 pi (1/4 - |v|)), v = u - round(u),
    an odd degree-9 polynomial on [-1/4, 1/4] (absolute error 3e-8)."""
    s = 0.25 - dr.abs(u - dr.round(u))
    s2 = s * s
    p = dr.fma(s2, SIN_C[4], SIN_C[3])
    for c in SIN_C[2::-1]:
        p = dr.fma(p, s2, c)
    return p * s
