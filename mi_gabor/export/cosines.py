"""The ``cosines`` kind: a channel's cosine waves ``A cos(2 pi (f . X) + phase)``
(:meth:`mi_gabor.texture.ProceduralTexture.filtered_noise_sum`), filtered by the
attenuation ``exp(-2 pi^2 f^T Sigma f)`` of :func:`mi_gabor.filtering.cosine_attenuation`
(the variance it removes goes to ``rv``)."""

from __future__ import annotations

import math

import numpy as np

from .kinds import Context, Kind, register


def point(ctx: Context, ci: int) -> str:
    L = ctx.lang
    out = []
    for j, c in enumerate(ctx.descriptor.channels[ci].cosines):
        fx, fy = (L.f(v) for v in c.frequency)
        out.append(f"    v = {L.f(c.amplitude)} * cos({L.f(2.0 * math.pi)} * "
                   f"({fx} * x0 + {fy} * x1) + {L.f(c.phase)}) + v; // cosine {j}\n")
    return "".join(out)


def filtered(ctx: Context, ci: int) -> str:
    L = ctx.lang
    out = []
    for j, c in enumerate(ctx.descriptor.channels[ci].cosines):
        fx, fy = (L.f(v) for v in c.frequency)
        amp = np.float32(c.amplitude)
        lines = [
            f"float p0 = {fx} * a00 + {fy} * a01;",
            f"float p1 = {fx} * a10 + {fy} * a11;",
            f"float att = exp({L.f(-2.0 * math.pi**2)} * (0.0 + p0 * p0 + p1 * p1));",
            f"rv = {L.f(np.float32(0.5) * amp * amp)} * (1.0 - att * att) + rv;",
            f"v = ({L.f(amp)} * att) * cos({L.f(2.0 * math.pi)} * ({fx} * x0 + {fy} * x1) + "
            f"{L.f(c.phase)}) + v;",
        ]
        out.append(f"    {{ // cosine {j}, filtered\n" + "".join(f"        {x}\n" for x in lines)
                   + "    }\n")
    return "".join(out)


register(Kind(
    name="cosines",
    field="cosines",
    describe="cosine waves",
    point={"glsl": point, "osl": point},
    filtered={"glsl": filtered},  # the OSL export is point-sampled
    present=lambda ch: bool(ch.cosines),
    layer_kind="cosine",
))
