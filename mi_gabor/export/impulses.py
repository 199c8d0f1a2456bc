"""The impulse loop of :func:`mi_gabor.noise.gabor_noise` as shader text, for every noise
kind that sums impulses (:mod:`.gabor`, :mod:`.sampled`), and the per-lane algebra of a
footprint-filtered kernel (:func:`mi_gabor.filtering.filtered_kernel`) they share.

A noise function evaluates one noise in sub-cell units, as the evaluator's loops do: the
rows of ``(2k + 1)^D`` sub-cells around the point (``k = SUBDIVISION[D]``), a row's hash
chained from the noise's seed, a sub-cell's seed from ``mg_mix``, its sign word and
extra-impulse draw from that seed, impulse positions from the LCG's top 23 bits, the
kernel ``2^(c |d|^2)`` truncated at ``|d| < k`` (the polynomial ``mg_exp2``; filtered: the
whitened envelope ``2^-|U d|^2`` and ``mg_exp2_neg``), and the carrier's ``mg_cos_2pi``.
The carrier is one of three (:data:`CARRIERS`): none (a Gaussian kernel), the noise's own
(arguments ``f0, f1``, cycles per sub-cell side), or drawn per impulse after its position
by a sampler's statements (:class:`Draw`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from . import constants as ev
from .common import add_math
from .kinds import Context

#: ``gaussian``: no carrier; ``fixed``: the noise's carrier ``(f0, f1)``; ``sampled``:
#: one drawn per impulse (:class:`Draw`).
CARRIERS = ("gaussian", "fixed", "sampled")


@dataclass(frozen=True)
class Draw:
    """A sampler's per-impulse draw (``sampler(rng) -> (rng, F, phase, amplitude)`` of
    :func:`mi_gabor.noise.gabor_noise`) as statements.

    Attributes
    ----------
    statements : callable
        ``statements(lang) -> list of str``: advance the word ``rng`` and define the
        floats ``fx, fy`` (carrier, cycles per noise-space unit), ``ph`` (phase, turns)
        and ``amp``.
    args : tuple of str
        Further parameters of the noise function the statements read (declarations).
    """

    statements: Callable[..., list[str]]
    args: tuple[str, ...] = ()


def noise_function(ctx: Context, name: str, dim: int, count: int, filtered: bool,
                   carrier: str, draw: Draw | None = None) -> str:
    """Add (once, under ``name``) the function that evaluates one noise of ``count``
    impulses per cell; returns ``name``.

    Its parameters: the point in sub-cell units ``s0 .. s{dim-1}``, the seed; filtered
    (2D), the whitening ``u00, u01, u11``; then ``f0, f1`` (``fixed``) or the sub-cell
    side ``side`` and ``draw.args`` (``sampled``).
    """
    if carrier not in CARRIERS or (carrier == "sampled") != (draw is not None):
        raise ValueError(f"noise_function: carrier {carrier!r} with draw {draw!r}")
    L = ctx.lang
    add_math(ctx)

    def make() -> str:
        k = ev.SUBDIVISION[dim]
        reach = 2 * k + 1
        base, rem = divmod(count, k**dim)
        n_max = base + (rem > 0)
        exp2_scale = -math.log2(1.0 / ev.TRUNCATION) / (k * k)
        args = [f"float s{i}" for i in range(dim)] + [f"{L.uint} seed"]
        if filtered:
            args += ["float u00", "float u01", "float u11"]
        if carrier == "fixed":
            args += ["float f0", "float f1"]
        elif carrier == "sampled":
            args += ["float side", *draw.args]
        b = [f"float {name}({', '.join(args)}) {{"]
        for i in range(dim):
            b += [f"    float c{i} = floor(s{i});",
                  f"    float p{i} = s{i} - c{i} + 1.0;",
                  f"    {L.uint} w{i} = {L.int_to_word(L.to_int(f'c{i}'))};"]
        b.append("    float acc = 0.0;")
        b.append(f"    for (int row = 0; row < {reach ** (dim - 1)}; row++) {{")
        b.append("        int rest = row;")
        b.append(f"        {L.uint} h = seed;")
        for ax in range(1, dim):
            b += [f"        int o{ax} = rest % {reach} - {k};",
                  f"        rest = rest / {reach};",
                  f"        h = mg_hash(h ^ (w{ax} + {L.int_to_word(f'o{ax}')}));",
                  f"        float r{ax} = p{ax} - {L.int_to_float(f'o{ax}')};"]
        if filtered:  # the row's part of U rel and f . rel (noise.gabor_noise's row_local)
            b += ["        float at0 = u00 * p0 + u01 * r1;", "        float oth = u11 * r1;"]
            if carrier == "fixed":
                b += ["        float fa0 = f0 * p0;", "        fa0 = f1 * r1 + fa0;"]
        b.append(f"        for (int ox = -{k}; ox <= {k}; ox++) {{")
        b.append(f"            {L.uint} rng = mg_mix(h ^ (w0 + {L.int_to_word('ox')}));")
        b.append(f"            {L.uint} words = rng;")
        b.append(f"            float r0 = p0 - {L.int_to_float('ox')};")
        if filtered:
            b.append(f"            float white0 = u00 * (-{L.int_to_float('ox')}) + at0;")
            if carrier == "fixed":
                b.append(f"            float frel = f0 * (-{L.int_to_float('ox')}) + fa0;")
        keep = ""
        if rem:
            b.append(f"            {L.bool} extra = {L.to_float(f'rng & {L.u(0xFFFF)}')} * "
                     f"{L.f(1.0 / 65536.0)} < {L.f(rem / k**dim)};")
            keep = f" && (i != {base} || extra)"
        b.append(f"            for (int i = 0; i < {n_max}; i++) {{")
        inner = []
        if n_max > 16:
            inner.append("if (i > 0 && (i & 15) == 0) { rng = mg_lcg(rng); words = rng; }")
        for ax in range(dim):
            inner += ["rng = mg_lcg(rng);", f"float q{ax} = {L.mantissa_float('rng')};"]
        if not filtered or carrier == "sampled":  # d = rel - u
            inner += [f"float d{ax} = r{ax} - q{ax};" for ax in range(dim)]
        if not filtered:
            inner.append("float r2 = d0 * d0;")
            inner += [f"r2 = d{ax} * d{ax} + r2;" for ax in range(1, dim)]
            inner.append(f"float value = mg_exp2(r2 * {L.f(exp2_scale)});")
            inside = f"r2 < {L.f(k * k)}"
        else:
            inner += ["float e0 = (-u00) * q0 + white0;", "e0 = (-u01) * q1 + e0;",
                      "float e1 = (-u11) * q1 + oth;", "float s2 = e0 * e0;",
                      "s2 = e1 * e1 + s2;", "float value = mg_exp2_neg(s2);"]
            inside = f"s2 < {L.f(-math.log2(ev.TRUNCATION))}"
        if carrier == "fixed" and not filtered:
            inner += ["float ph = f0 * d0;", "ph = f1 * d1 + ph;",
                      "value = value * mg_cos_2pi(ph);"]
        elif carrier == "fixed":
            inner += ["float ph = (-f0) * q0 + frel;", "ph = (-f1) * q1 + ph;",
                      "value = value * mg_cos_2pi(ph);"]
        elif carrier == "sampled":
            # The carrier per sub-cell side; a slice of the solid noise has carriers
            # with zero components beyond the first two (their terms add nothing).
            inner += [*draw.statements(L), "value = value * amp;",
                      "ph = (fx * side) * d0 + ph;", "ph = (fy * side) * d1 + ph;",
                      "value = value * mg_cos_2pi(ph);"]
        inner.append(f"if ({L.sign_set('words << (i & 15)')}) value = -value;")
        inner.append(f"if ({inside}{keep}) acc = value + acc;")
        b += [f"                {x}" for x in inner]
        b += ["            }", "        }", "    }", "    return acc;", "}"]
        return "\n".join(b) + "\n"

    ctx.helper(name, make)
    return name


def footprint_lines(a0: str, a1: str, c0: str, c0_squared: str) -> list[str]:
    """Statements for the footprint's covariance ``Sigma`` (:func:`mi_gabor.filtering.
    covariance` of the axes named ``{a0}0, {a0}1`` and ``{a1}0, {a1}1``), ``C1 = C0 +
    Sigma``, its inverse ``i0 i1 i2`` and ``ratio = |C0| / |C1|``
    (:func:`mi_gabor.filtering.filtered_kernel`); ``c0`` and ``c0_squared`` are literals."""
    return [
        f"float sg0 = {a0}0 * {a0}0;", f"sg0 = {a1}0 * {a1}0 + sg0;",
        f"float sg1 = {a0}0 * {a0}1;", f"sg1 = {a1}0 * {a1}1 + sg1;",
        f"float sg2 = {a0}1 * {a0}1;", f"sg2 = {a1}1 * {a1}1 + sg2;",
        f"float k0 = sg0 + {c0};", f"float k2 = sg2 + {c0};",
        "float inv_det = 1.0 / (k0 * k2 - sg1 * sg1);",
        "float i0 = k2 * inv_det;", "float i1 = (-sg1) * inv_det;", "float i2 = k0 * inv_det;",
        f"float ratio = {c0_squared} * inv_det;",
    ]


def whitening_lines(scale: str) -> list[str]:
    """Statements for ``u00, u01, u11``: the upper Cholesky factor of ``scale Q``, ``Q =
    C1^-1 / 2`` from ``i0 i1 i2`` (``scale`` = side^2 log2(e), a literal: what
    :func:`mi_gabor.noise.gabor_noise` whitens a filtered envelope with, ``_cholesky_upper``
    with its clamp, square roots and division)."""
    return [
        f"float P0 = (0.5 * i0) * {scale};", f"float P1 = (0.5 * i1) * {scale};",
        f"float P2 = (0.5 * i2) * {scale};",
        "float u00 = sqrt(max(P0, 1e-30));", "float u01 = P1 * (1.0 / u00);",
        "float pv = (-u01) * u01 + P2;", "float u11 = sqrt(max(pv, 1e-30));",
    ]


def block(lines: list[str], what: str) -> str:
    """Statements in a block of their own, with a comment saying what they are."""
    return f"    {{ // {what}\n" + "".join(f"        {x}\n" for x in lines) + "    }\n"
