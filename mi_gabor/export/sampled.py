"""The ``sampled`` kind: a channel's sampled-frequency Gabor noise (Galerne et al. 2012,
:mod:`mi_gabor.kinds.sampled`, descriptor format 3), as shader text.

The noise's impulses are those of :mod:`.impulses`' loop; after its position each impulse
draws, as :class:`~mi_gabor.kinds.sampled.TableSampler` does, a bin of the table by the
alias method (one 24-bit uniform gives the bin and a 16-bit coin; the coin against the
bin's threshold keeps it or takes its alias), the bin's carrier and amplitude, and a
uniform phase. The table travels as data the function reads:

- GLSL: texels of the sampler ``<name>_tables`` (:func:`mi_gabor.export.table_texture`),
  one per bin: ``(threshold, alias, amplitude, 0)``, exact in RGBA32F (integers below
  2^24), read with ``texelFetch``;
- OSL: two constant arrays per channel (the alias words as ints, the amplitudes),
  declared in the channel's sum and passed to the noise function.

Filtered (GLSL, 2D), as :meth:`~mi_gabor.kinds.sampled.SampledLayer.filtered`: the
footprint's filtered envelope on the same impulses, each impulse's carrier mapped through
``c0 C1^-1`` and its amplitude attenuated (:class:`~mi_gabor.kinds.sampled.FilteredSampler`),
and the variance kept from the table's representatives and the truncation share.
"""

from __future__ import annotations

import math

import numpy as np

from . import constants as ev
from .impulses import Draw, block, footprint_lines, noise_function, whitening_lines
from .kinds import Context, Kind, register

_F = np.float32


def texels(tex, ci: int) -> np.ndarray:
    """Channel ``ci``'s table as RGBA32F texels, one per bin, shape ``(n, 4)``:
    ``(threshold, alias, amplitude, 0)``."""
    sv = ev.sampled_values(tex, ci, 2)
    w = sv.words.astype(np.uint32)
    out = np.zeros((w.size, 4), np.float32)
    out[:, 0] = w & 0xFFFF
    out[:, 1] = w >> 16
    out[:, 2] = sv.amplitudes
    return out


def _draw(ctx: Context, ci: int, sv: ev.SampledValues, filtered: bool) -> Draw:
    """The per-impulse draw of channel ``ci``'s table in ``ctx.lang``."""
    L = ctx.lang
    n = sv.words.size
    if L.name == "glsl":
        row0 = ctx.table_row(("sampled", ci))
        width = ctx.table_width

        def fetch(b: str) -> str:
            return (f"texelFetch({ctx.prefix}_tables, ivec2(int({b} % {width}u), {row0} + "
                    f"int({b} / {width}u)), 0)")

        read = [f"vec4 wb = {fetch('b')};", "float amp = wb.z;",
                "if (coin >= uint(wb.x)) {", "    b = uint(wb.y);",
                f"    amp = {fetch('b')}.z;", "}"]
        args: tuple[str, ...] = ()
    else:
        read = ["int wb = table_words[b];", "float amp = table_amps[b];",
                f"if (coin >= (wb & {0xFFFF})) {{", f"    b = {L.shr('wb', 16)};",
                "    amp = table_amps[b];", "}"]
        args = ("int table_words[]", "float table_amps[]")
    cols = sv.columns

    def statements(lang) -> list[str]:
        u = lang.uint
        frac = f"(tb - {lang.to_float('b')}) * 65536.0"
        lines = [
            "rng = mg_lcg(rng);",  # the bin and its coin from the top 24 bits
            f"float tb = {lang.to_float(lang.shr('rng', 8))} * {lang.f(sv.draw_scale)};",
            f"{u} b = min({lang.int_to_word(lang.to_int('tb'))}, {lang.u(n - 1)});",
            f"{u} coin = {lang.int_to_word(lang.to_int(frac))};",
            *read,
            f"{u} brow = b / {lang.u(cols)};",  # row and column: exact in integers
            f"float fx = ({lang.to_float(f'b - brow * {lang.u(cols)}')} - {lang.f(sv.half)}) * "
            f"{lang.f(sv.step)};",
            f"float fy = {lang.to_float('brow')} * {lang.f(sv.step)};",
            "rng = mg_lcg(rng);",
            f"float ph = {lang.to_float(lang.shr('rng', 8))} * {lang.f(1.0 / 16777216.0)};",
        ]
        if filtered:  # FilteredSampler: mu = c0 C1^-1 F, amplitude exp(-(e_F - e_mu) / 2)
            lines += ["float mx = fx * m00 + fy * m01;", "float my = fx * m01 + fy * m11;",
                      "float fe = fx * fx + fy * fy - (fx * mx + fy * my);",
                      f"amp = amp * exp(-0.5 * ({lang.f(sv.e_scale)} * fe));",
                      "fx = mx;", "fy = my;"]
        return lines

    if filtered:
        args = (*args, "float m00", "float m01", "float m11")
    return Draw(statements, args)


def _function(ctx: Context, ci: int, sv: ev.SampledValues, dim: int, filtered: bool) -> str:
    name = f"{ctx.prefix}_sampled{ci}_{dim}{'f' if filtered else ''}"
    return noise_function(ctx, name, dim, sv.impulses_per_cell, filtered, "sampled",
                          _draw(ctx, ci, sv, filtered))


def _osl_tables(ctx: Context, ci: int, sv: ev.SampledValues) -> tuple[list[str], list[str]]:
    """OSL: (declarations of the channel's constant arrays, their names)."""
    L, P = ctx.lang, ctx.prefix
    words, amps = f"{P}_sw{ci}", f"{P}_sa{ci}"
    return ([L.word_array(words, [int(w) for w in sv.words]),
             L.float_array(amps, [float(a) for a in sv.amplitudes])], [words, amps])


def _kept_function(ctx: Context) -> str:
    """``mg_sampled_kept``: :meth:`~mi_gabor.kinds.sampled.FilteredSampler.kept`, the
    fraction of a random-phase kernel's variance that the footprint keeps at the carrier
    ``(fx, fy)`` (with ``sqrt(|C0| / |C1|)``)."""
    name = "mg_sampled_kept"
    ctx.helper(name, lambda: (
        f"float {name}(float fx, float fy, float m00, float m01, float m11, float e) {{\n"
        "    float mx = fx * m00 + fy * m01;\n    float my = fx * m01 + fy * m11;\n"
        "    return exp((-e) * (fx * fx + fy * fy - fx * mx - fy * my));\n}\n"))
    return name


def point(ctx: Context, ci: int) -> str:
    """Statements adding the channel's sampled noise, point-sampled, to ``v``."""
    L, dim = ctx.lang, ctx.dim
    sv = ev.sampled_values(ctx.tex, ci, dim)
    fn = _function(ctx, ci, sv, dim, False)
    args = [f"x{i} * {L.f(sv.inv_side)}" for i in range(dim)] + [L.u(sv.seed), L.f(sv.side)]
    lines = []
    if L.name == "osl":
        decls, names = _osl_tables(ctx, ci, sv)
        lines += decls
        args += names
    lines.append(f"v = {L.f(sv.norm)} * {fn}({', '.join(args)}) + v;")
    return block(lines, "sampled noise")


def filtered(ctx: Context, ci: int) -> str:
    """Statements adding the channel's sampled noise filtered by the footprint (axes
    ``a00 a01``, ``a10 a11``, example pixels) to ``v``, and the variance it loses to
    ``rv`` (2D, GLSL)."""
    L = ctx.lang
    sv = ev.sampled_values(ctx.tex, ci, 2)
    fn = _function(ctx, ci, sv, 2, True)
    x0 = -2.0 * math.log(ev.TRUNCATION)  # the unfiltered ball: 1 - exp(-x0) of the kernel
    lines = footprint_lines("a0", "a1", L.f(sv.c0), L.f(sv.c0_squared))
    lines += [
        "float amp = sqrt(ratio);",
        # filtering.truncation_kept of the envelope Q = C1^-1 / 2, at the unfiltered radius
        "float qd = (0.5 * i0) * (0.5 * i2) - (0.5 * i1) * (0.5 * i1);",
        f"float tr = (1.0 - mg_exp2(max(((2.0 * sqrt(qd)) * {L.f(sv.trunc_r2)}) * "
        f"{L.f(-math.log2(math.e))}, -60.0))) * {L.f(1.0 / (1.0 - math.exp(-x0)))};",
        f"float m00 = i0 * {L.f(sv.c0)};", f"float m01 = i1 * {L.f(sv.c0)};",
        f"float m11 = i2 * {L.f(sv.c0)};",
        "float share = 0.0;",
    ]
    # The kept fraction at each representative carrier, by mass.
    kept_fn = _kept_function(ctx)
    e = L.f(sv.e_scale)
    for fx, fy, mass in zip(*sv.representatives):
        if mass > 0:
            lines.append(f"share = {L.f(mass)} * {kept_fn}({L.f(fx)}, {L.f(fy)}, m00, m01, m11, "
                         f"{e}) + share;")
    scale = _F(_F(sv.side) * _F(sv.side)) * _F(math.log2(math.e))
    lines += ["float kept = amp * share * tr;", *whitening_lines(L.f(scale))]
    args = [f"x{i} * {L.f(sv.inv_side)}" for i in range(2)] + [
        L.u(sv.seed), "u00", "u01", "u11", L.f(sv.side), "m00", "m01", "m11"]
    lines += [f"float g = {fn}({', '.join(args)});",
              f"v = ({L.f(sv.norm)} * amp) * g + v;",
              f"rv = rv + {L.f(sv.weight2)} * (1.0 - min(kept, 1.0));"]
    return block(lines, "sampled noise, filtered")


register(Kind(
    name="sampled",
    field="spectrum",
    describe="a sampled-frequency noise, analyze --method sampled",
    point={"glsl": point, "osl": point},
    filtered={"glsl": filtered},  # the OSL export is point-sampled
    present=lambda ch: ch.spectrum is not None,
    texels=texels,
    layer_kind="sampled",
))
