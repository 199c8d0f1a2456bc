"""The ``lines`` kind (:mod:`mi_gabor.kinds.lines`, a format-4 layer): a profile of a
unit-variance field of Gabor noises, as shader text.

Per layer, its field's noises are the :mod:`.gabor` pieces with the field layer's own
values (:func:`~.constants.layer_noise_values`: unit weights, the layer's seeds), summed
into ``field_g``; the profile is read as the evaluator's
:meth:`~mi_gabor.kinds.lines.LinesLayer._read` does (clamp, index, ``dr.lerp``) from a
constant array, and ``w (P - E[P])`` is added. Filtered (GLSL, 2D): the field's noises'
filtered pieces give ``field_g`` and the removed share ``field_rv``, and the layer's
tables ``E[P(v + s Z)]``, ``E[P^2]`` (packed as the evaluator packs them,
:func:`mi_gabor.filtering.pack_corners`: per cell a texel of each table's four corners)
are read from the sampler ``<name>_tables``.
"""

from __future__ import annotations

import numpy as np

from ..kinds import lines as _lines
from . import constants as ev
from .gabor import filtered_blocks, point_blocks
from .kinds import Context, Kind, register

_F = np.float32
#: Texels per layer in ``<name>_tables``: two per bilinear cell.
_CELLS = (_lines.FILTERED_STDS - 1) * (_lines.PROFILE_BINS - 1)


def _layers(tex, ci: int) -> list:
    return [layer for layer in tex.layers()[ci] if layer.kind == "lines"]


def texels(tex, ci: int) -> np.ndarray:
    """Channel ``ci``'s lines layers' filtered tables as RGBA32F texels, layer after
    layer: per cell ``(j, i)`` the corners of ``E[P]``, then those of ``E[P^2]``."""
    parts = []
    for layer in _layers(tex, ci):
        packed, _ = layer.filtered_tables()
        parts.append(np.asarray(packed, np.float32).reshape(-1, 4))
    return np.concatenate(parts) if parts else np.zeros((0, 4), np.float32)


def _constants(layer) -> tuple[float, float, float, float, np.ndarray]:
    """``(lo, scale, E[P], w, profile)`` as the evaluator holds them (float32)."""
    lo, scale, mean = (float(v) for v in np.asarray(layer.affine, np.float32))
    w = float(np.asarray(layer.weight, np.float32)[0])
    return lo, scale, mean, w, np.asarray(layer.values, np.float32)


def _indent(text: str) -> list[str]:
    return [line[4:] if line.startswith("    ") else line for line in text.splitlines()]


def _profile_array(ctx: Context, ci: int, values: np.ndarray) -> tuple[str, list[str]]:
    """The profile's constant array: its name, and the local declaration (OSL) or none
    (GLSL: a global one, added once)."""
    L = ctx.lang
    name = f"{ctx.prefix}_lines{ci}_{ctx.layer_index}"
    decl = L.float_array(name, [float(v) for v in values])
    if L.name == "osl":  # no global arrays: a constant local one
        return name, [decl]
    ctx.helper(name, lambda: decl + "\n")
    return name, []


def point(ctx: Context, ci: int) -> str:
    """Statements adding the layer ``ctx.layer``, point-sampled, to ``v``."""
    L, layer = ctx.lang, ctx.layer
    lo, scale, mean, w, values = _constants(layer)
    name, decl = _profile_array(ctx, ci, values)
    n = _lines.PROFILE_BINS
    noises = point_blocks(ctx, ev.layer_noise_values(layer.field, ctx.dim), "field_g",
                          "lines field noise")
    lines = [*decl, "float field_g = 0.0;", *_indent(noises),
             f"float lt = clamp((field_g - {L.f(lo)}) * {L.f(scale)}, 0.0, {L.f(n - 1)});",
             f"int li = {L.to_int('lt')};", f"if (li > {n - 2}) li = {n - 2};",
             f"float lfr = lt - {L.int_to_float('li')};",
             f"float lp0 = {name}[li];", f"float lp1 = {name}[li + 1];",
             "float lp = lp1 * lfr + (lp0 * (-lfr) + lp0);",
             f"v = {L.f(w)} * (lp - {L.f(mean)}) + v;"]
    return "    { // lines layer\n" + "".join(f"        {x}\n" for x in lines) + "    }\n"


def filtered(ctx: Context, ci: int) -> str:
    """Statements adding the layer ``ctx.layer`` filtered by the footprint to ``v`` and
    the variance it loses to ``rv`` (2D, GLSL)."""
    L, layer = ctx.lang, ctx.layer
    lo, _, mean, w, _ = _constants(layer)
    v_scale, s_scale = (float(v) for v in np.asarray(layer.filtered_tables()[1], np.float32))
    n, rows = _lines.PROFILE_BINS, _lines.FILTERED_STDS
    row0 = ctx.table_row(("lines", ci))
    first = ctx.layer_index * 2 * _CELLS
    width = ctx.table_width
    noises = filtered_blocks(ctx, ev.layer_noise_values(layer.field, 2), "field_g",
                             "field_rv", "lines field noise")

    def fetch(at: str) -> str:
        return (f"texelFetch({ctx.prefix}_tables, ivec2({at} % {width}, {row0} + {at} / "
                f"{width}), 0)")

    lines = ["float field_g = 0.0;", "float field_rv = 0.0;", *_indent(noises),
             "float ls = sqrt(clamp(field_rv, 0.0, 1.0));",
             f"float lt = clamp((field_g - {L.f(lo)}) * {L.f(v_scale)}, 0.0, {L.f(n - 1)});",
             f"int li = min(int(lt), {n - 2});", "float lfi = lt - float(li);",
             f"float lu = clamp(ls * {L.f(s_scale)}, 0.0, {L.f(rows - 1)});",
             f"int lj = min(int(lu), {rows - 2});", "float lfj = lu - float(lj);",
             f"int lat = {first} + 2 * (lj * {n - 1} + li);",
             f"vec4 la = {fetch('lat')};", f"vec4 lb = {fetch('(lat + 1)')};",
             "float lm = mg_lerp(mg_lerp(la.x, la.y, lfi), mg_lerp(la.z, la.w, lfi), lfj);",
             "float lm2 = mg_lerp(mg_lerp(lb.x, lb.y, lfi), mg_lerp(lb.z, lb.w, lfi), lfj);",
             f"v = {L.f(w)} * (lm - {L.f(mean)}) + v;",
             f"rv = {L.f(_F(w) * _F(w))} * max(lm2 - lm * lm, 0.0) + rv;"]
    return "    { // lines layer, filtered\n" + "".join(f"        {x}\n" for x in lines) + "    }\n"


register(Kind(
    name="lines",
    field="lines",
    describe="a profile of a smooth field of Gabor noises",
    point={"glsl": point, "osl": point},
    filtered={"glsl": filtered},  # the OSL export is point-sampled
    present=lambda ch: any(getattr(x, "KIND", "") == "lines" for x in ch.layers),
    layer_kind="lines",
    texels=texels,
))
