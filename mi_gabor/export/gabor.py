"""The ``gabor`` kind: a channel's sum of scaled, rotated Gabor noises
(:func:`mi_gabor.noise.gabor_noise`, called by :mod:`mi_gabor.texture`), as shader text.

One noise function per (dimension, impulses per cell, Gaussian or not), the impulse loop
of :mod:`.impulses`; each noise calls it with its own values (rotation, scales, sub-cell
side, weight times the unit-variance factor, seed, carrier), which the evaluator computed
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
from .impulses import block, footprint_lines, noise_function, whitening_lines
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
    name = f"mg_gabor{dim}{'f' if filtered else ''}_n{count}{'g' if gaussian else 'c'}"
    return noise_function(ctx, name, dim, count, filtered, "gaussian" if gaussian else "fixed")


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
    return point_blocks(ctx, ev.noise_values(ctx.tex, ci, ctx.dim))


def point_blocks(ctx: Context, values: list[ev.NoiseValues], out: str = "v",
                 what: str = "gabor noise") -> str:
    """Statements adding the Gabor noises of ``values`` (:func:`~.constants.noise_values`
    of a channel, or of any Gabor layer), point-sampled, to the float ``out``."""
    L, dim = ctx.lang, ctx.dim
    parts = []
    for nv in _groups(values):
        r = nv.row
        fn = _noise_function(ctx, dim, nv.impulses_per_cell, nv.gaussian, False)
        lines = _to_noise(L, r, dim, ctx.tex.depth_axis, "x", "y")
        args = [f"y{i} * {L.f(r['inv_side'])}" for i in range(dim)] + [L.u(r["seed"])]
        if not nv.gaussian:  # the carrier per sub-cell side, f * side as Dr.Jit rounds it
            args += [L.f(_F(r["carrier_x"]) * _F(r["side"])),
                     L.f(_F(r["carrier_y"]) * _F(r["side"]))]
        lines.append(f"{out} = {L.f(r['weight_norm'])} * {fn}({', '.join(args)}) + {out};")
        parts.append(block(lines, f"{what} {nv.index}"))
    return "".join(parts)


def filtered(ctx: Context, ci: int) -> str:
    """Statements adding the channel's Gabor noises filtered by the footprint (axes
    ``a00 a01``, ``a10 a11``) to ``v``, and the variance they lose to ``rv`` (2D)."""
    return filtered_blocks(ctx, ev.noise_values(ctx.tex, ci, 2))


def filtered_blocks(ctx: Context, values: list[ev.NoiseValues], out: str = "v",
                    removed: str = "rv", what: str = "gabor noise") -> str:
    """Statements adding the Gabor noises of ``values`` filtered by the footprint to
    ``out``, and the variance they lose to ``removed`` (2D)."""
    L = ctx.lang
    x0 = -2.0 * math.log(ev.TRUNCATION)  # filtering.truncation_kept_root, 2D
    inv_unfiltered = 1.0 / (1.0 - math.exp(-x0))
    parts = []
    for nv in _groups(values):
        r = nv.row
        fn = _noise_function(ctx, 2, nv.impulses_per_cell, nv.gaussian, True)
        c0 = L.f(r["c0"])
        lines = _to_noise(L, r, 2, ctx.tex.depth_axis, "x", "y")
        lines += _to_noise(L, r, 2, ctx.tex.depth_axis, "a0", "b0")
        lines += _to_noise(L, r, 2, ctx.tex.depth_axis, "a1", "b1")
        # Sigma (filtering.covariance), C1 = C0 + Sigma, its inverse (filtered_kernel)
        lines += footprint_lines("b0", "b1", c0, L.f(_F(r["c0"]) * _F(r["c0"])))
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
        inner = whitening_lines(L.f(scale))  # U^T U = log2(e) Q in sub-cell units
        args = [f"y{i} * {L.f(r['inv_side'])}" for i in range(2)] + [
            L.u(r["seed"]), "u00", "u01", "u11"]
        if not nv.gaussian:
            side = L.f(r["side"])
            args += [f"m0 * {side}", f"m1 * {side}"]
        inner += [f"float g = {fn}({', '.join(args)});",
                  f"{out} = ({L.f(r['weight_norm'])} * amp * fw) * g + {out};",
                  "kept_eval = fw * fw * min(kept, 1.0);"]
        lines += [f"    {x}" for x in inner] + ["}"]
        w2 = _F(r["weight"]) * _F(r["weight"])
        lines.append(f"{removed} = {L.f(w2)} * (1.0 - kept_eval) + {removed};")
        parts.append(block(lines, f"{what} {nv.index}, filtered"))
    return "".join(parts)


register(Kind(
    name="gabor",
    field="noises",
    describe="a sum of scaled, rotated Gabor noises",
    point={"glsl": point, "osl": point},
    filtered={"glsl": filtered},  # the OSL export is point-sampled
    present=lambda ch: bool(ch.noises),
    layer_kind="gabor",
))
