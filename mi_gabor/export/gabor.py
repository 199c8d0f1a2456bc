"""The ``gabor`` kind: a channel's sum of scaled, rotated Gabor noises
(:func:`mi_gabor.noise.gabor_noise`, called by :mod:`mi_gabor.texture`), as shader text.

One function per (dimension, impulses per cell, Gaussian or not) evaluates a noise in
sub-cell units, as the evaluator's loops do: the rows of ``(2k + 1)^D`` sub-cells around
the point (``k = SUBDIVISION[D]``), a row's hash chained from the noise's seed, a
sub-cell's seed from ``mg_mix``, its sign word and extra-impulse draw from that seed,
impulse positions from the LCG's top 23 bits, the kernel ``2^(c |d|^2)`` truncated at
``|d| < k`` (the polynomial ``mg_exp2``), the carrier's ``mg_cos_2pi``. Each noise then
calls it with its own values (rotation, scales, sub-cell side, weight times the
unit-variance factor, seed, carrier), which the evaluator computed
(:func:`~mi_gabor.export.constants.noise_values`).

Filtered (2D): the footprint's covariance in noise space, the filtered kernel, its kept
variance (truncation share included), the fade, and the whitened envelope of the
evaluator's filtered path (:mod:`mi_gabor.filtering`), in the same order.
"""

from __future__ import annotations

import math

import numpy as np

from .. import filtering as _filtering
from . import constants as ev
from .common import add_math
from .kinds import Context, Kind, register

_F = np.float32


def _groups(values: list[ev.NoiseValues]) -> list[ev.NoiseValues]:
    """Noises in the evaluator's order: by kind (Gaussian or not, impulse count) in order
    of first appearance, then by index (``ProceduralTexture._loop_noises``)."""
    keys: dict[tuple[bool, int], list[ev.NoiseValues]] = {}
    for nv in values:
        keys.setdefault((nv.gaussian, nv.impulses_per_cell), []).append(nv)
    return [nv for group in keys.values() for nv in group]


def _noise_function(ctx: Context, dim: int, count: int, gaussian: bool, filtered: bool) -> str:
    """Add (once) and name the function that evaluates one noise of this structure."""
    L = ctx.lang
    name = f"mg_gabor{dim}{'f' if filtered else ''}_n{count}{'g' if gaussian else 'c'}"
    add_math(ctx)

    def make() -> str:
        k = ev.SUBDIVISION[dim]
        reach = 2 * k + 1
        n_sub = k**dim
        base, rem = divmod(count, n_sub)
        n_max = base + (rem > 0)
        exp2_scale = -math.log2(1.0 / ev.TRUNCATION) / (k * k)
        args = [f"float s{i}" for i in range(dim)] + [f"{L.uint} seed"]
        if filtered:
            args += ["float u00", "float u01", "float u11"]
        if not gaussian:
            args += ["float f0", "float f1"]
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
            if not gaussian:
                b += ["        float fa0 = f0 * p0;", "        fa0 = f1 * r1 + fa0;"]
        b.append(f"        for (int ox = -{k}; ox <= {k}; ox++) {{")
        b.append(f"            {L.uint} rng = mg_mix(h ^ (w0 + {L.int_to_word('ox')}));")
        b.append(f"            {L.uint} words = rng;")
        b.append(f"            float r0 = p0 - {L.int_to_float('ox')};")
        if filtered:
            b.append(f"            float white0 = u00 * (-{L.int_to_float('ox')}) + at0;")
            if not gaussian:
                b.append(f"            float frel = f0 * (-{L.int_to_float('ox')}) + fa0;")
        keep = ""
        if rem:
            b.append(f"            {L.bool} extra = {L.to_float(f'rng & {L.u(0xFFFF)}')} * "
                     f"{L.f(1.0 / 65536.0)} < {L.f(rem / n_sub)};")
            keep = f" && (i != {base} || extra)"
        b.append(f"            for (int i = 0; i < {n_max}; i++) {{")
        if n_max > 16:
            b.append("                if (i > 0 && (i & 15) == 0) { rng = mg_lcg(rng); "
                     "words = rng; }")
        for ax in range(dim):
            b += ["                rng = mg_lcg(rng);",
                  f"                float q{ax} = {L.mantissa_float('rng')};"]
        if not filtered:
            for ax in range(dim):
                b.append(f"                float d{ax} = r{ax} - q{ax};")
            b.append("                float r2 = d0 * d0;")
            for ax in range(1, dim):
                b.append(f"                r2 = d{ax} * d{ax} + r2;")
            b.append(f"                float value = mg_exp2(r2 * {L.f(exp2_scale)});")
            inside = f"r2 < {L.f(k * k)}"
            if not gaussian:
                b += ["                float ph = f0 * d0;", "                ph = f1 * d1 + ph;",
                      "                value = value * mg_cos_2pi(ph);"]
        else:
            b += ["                float e0 = (-u00) * q0 + white0;",
                  "                e0 = (-u01) * q1 + e0;",
                  "                float e1 = (-u11) * q1 + oth;",
                  "                float s2 = e0 * e0;",
                  "                s2 = e1 * e1 + s2;",
                  "                float value = mg_exp2_neg(s2);"]
            inside = f"s2 < {L.f(-math.log2(ev.TRUNCATION))}"
            if not gaussian:
                b += ["                float ph = (-f0) * q0 + frel;",
                      "                ph = (-f1) * q1 + ph;",
                      "                value = value * mg_cos_2pi(ph);"]
        b.append(f"                if ({L.sign_set('words << (i & 15)')}) value = -value;")
        b.append(f"                if ({inside}{keep}) acc = value + acc;")
        b += ["            }", "        }", "    }", "    return acc;", "}"]
        return "\n".join(b) + "\n"

    ctx.helper(name, make)
    return name


def _to_noise(L, r: dict, dim: int, depth_axis: str, src: str, dst: str) -> list[str]:
    """``dst_i = (S R(alpha) src)_i`` (``texture._NoiseAt.to_noise``)."""
    ca, sa, sx, sy = (L.f(r[n]) for n in ("cos_a", "sin_a", "scale_x", "scale_y"))
    se = sx if depth_axis == "x" else sy
    lines = [f"float {dst}0 = {sx} * ({ca} * {src}0 - {sa} * {src}1);",
             f"float {dst}1 = {sy} * ({sa} * {src}0 + {ca} * {src}1);"]
    lines += [f"float {dst}{i} = {se} * {src}{i};" for i in range(2, dim)]
    return lines


def point(ctx: Context, ci: int) -> str:
    """Statements adding the channel's Gabor noises, point-sampled, to ``v``."""
    L, dim = ctx.lang, ctx.dim
    out = []
    for nv in _groups(ev.noise_values(ctx.tex, ci, dim)):
        r = nv.row
        fn = _noise_function(ctx, dim, nv.impulses_per_cell, nv.gaussian, False)
        lines = _to_noise(L, r, dim, ctx.tex.depth_axis, "x", "y")
        args = [f"y{i} * {L.f(r['inv_side'])}" for i in range(dim)] + [L.u(r["seed"])]
        if not nv.gaussian:  # the carrier per sub-cell side, f * side as Dr.Jit rounds it
            args += [L.f(_F(r["carrier_x"]) * _F(r["side"])),
                     L.f(_F(r["carrier_y"]) * _F(r["side"]))]
        lines.append(f"v = {L.f(r['weight_norm'])} * {fn}({', '.join(args)}) + v;")
        out.append(_block(lines, f"gabor noise {nv.index}"))
    return "".join(out)


def filtered(ctx: Context, ci: int) -> str:
    """Statements adding the channel's Gabor noises filtered by the footprint (axes
    ``a00 a01``, ``a10 a11``) to ``v``, and the variance they lose to ``rv`` (2D)."""
    L = ctx.lang
    x0 = -2.0 * math.log(ev.TRUNCATION)  # filtering.truncation_kept_root, 2D
    inv_unfiltered = 1.0 / (1.0 - math.exp(-x0))
    out = []
    for nv in _groups(ev.noise_values(ctx.tex, ci, 2)):
        r = nv.row
        fn = _noise_function(ctx, 2, nv.impulses_per_cell, nv.gaussian, True)
        c0 = L.f(r["c0"])
        lines = _to_noise(L, r, 2, ctx.tex.depth_axis, "x", "y")
        lines += _to_noise(L, r, 2, ctx.tex.depth_axis, "a0", "b0")
        lines += _to_noise(L, r, 2, ctx.tex.depth_axis, "a1", "b1")
        lines += [
            # Sigma (filtering.covariance), C1 = C0 + Sigma, its inverse (filtered_kernel)
            "float sg0 = b00 * b00;", "sg0 = b10 * b10 + sg0;",
            "float sg1 = b00 * b01;", "sg1 = b10 * b11 + sg1;",
            "float sg2 = b01 * b01;", "sg2 = b11 * b11 + sg2;",
            f"float k0 = sg0 + {c0};", f"float k2 = sg2 + {c0};",
            "float inv_det = 1.0 / (k0 * k2 - sg1 * sg1);",
            "float i0 = k2 * inv_det;", "float i1 = (-sg1) * inv_det;",
            "float i2 = k0 * inv_det;",
            f"float ratio = {L.f(_F(r['c0']) * _F(r['c0']))} * inv_det;",
        ]
        if nv.gaussian:
            lines += ["float amp = sqrt(ratio);", "float kept = amp;", "float root = amp;"]
        else:
            fx, fy = L.f(r["carrier_x"]), L.f(r["carrier_y"])
            overlap = r["overlap"]
            lines += [
                f"float m0 = {c0} * (0.0 + i0 * {fx} + i1 * {fy});",
                f"float m1 = {c0} * (0.0 + i1 * {fx} + i2 * {fy});",
                f"float fm = 0.0 + {fx} * m0 + {fy} * m1;",
                f"float e_mu = {L.f(4.0 * math.pi**2)} * {c0} * fm;",
                f"float hf = exp(-0.5 * ({L.f(r['e_f'])} - e_mu));",
                "float root = sqrt(ratio);", "float amp = root * hf;",
                f"float kept = root * (hf * hf + {L.f(overlap)}) / "
                f"{L.f(_F(1.0) + _F(overlap))};",
            ]
        lines += [
            # truncation_kept_root (2D) and fade
            f"float ball = 1.0 - mg_exp2(max({L.f(x0)} * root * "
            f"{L.f(-math.log2(math.e))}, -60.0));",
            f"kept = kept * (ball * {L.f(inv_unfiltered)});",
            f"float ft = clamp((kept - {L.f(_filtering.FADE_END)}) / "
            f"{L.f(_filtering.FADE_START - _filtering.FADE_END)}, 0.0, 1.0);",
            "float fw = ft * ft * (3.0 - 2.0 * ft);",
            "float kept_eval = 0.0;",
            "if (fw > 0.0) {",
        ]
        scale = _F(_F(r["side"]) * _F(r["side"])) * _F(math.log2(math.e))
        inner = [
            # U^T U = log2(e) Q in sub-cell units (noise._cholesky_upper)
            f"float P0 = (0.5 * i0) * {L.f(scale)};", f"float P1 = (0.5 * i1) * {L.f(scale)};",
            f"float P2 = (0.5 * i2) * {L.f(scale)};",
            "float iv0 = inversesqrt(max(P0, 1e-30));",
            "float u00 = P0 * iv0;", "float u01 = P1 * iv0;",
            "float pv = (-u01) * u01 + P2;", "float u11 = pv * inversesqrt(max(pv, 1e-30));",
        ]
        args = [f"y{i} * {L.f(r['inv_side'])}" for i in range(2)] + [
            L.u(r["seed"]), "u00", "u01", "u11"]
        if not nv.gaussian:
            side = L.f(r["side"])
            args += [f"m0 * {side}", f"m1 * {side}"]
        inner += [f"float g = {fn}({', '.join(args)});",
                  f"v = ({L.f(r['weight_norm'])} * amp * fw) * g + v;",
                  "kept_eval = fw * fw * min(kept, 1.0);"]
        lines += [f"    {x}" for x in inner] + ["}"]
        w2 = _F(r["weight"]) * _F(r["weight"])
        lines.append(f"rv = {L.f(w2)} * (1.0 - kept_eval) + rv;")
        out.append(_block(lines, f"gabor noise {nv.index}, filtered"))
    return "".join(out)


def _block(lines: list[str], what: str) -> str:
    return f"    {{ // {what}\n" + "".join(f"        {x}\n" for x in lines) + "    }\n"


register(Kind(
    name="gabor",
    field="noises",
    describe="a sum of scaled, rotated Gabor noises",
    point={"glsl": point, "osl": point},
    filtered={"glsl": filtered, "osl": filtered},
    present=lambda ch: bool(ch.noises),
))
