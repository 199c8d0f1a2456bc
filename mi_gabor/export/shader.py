"""A descriptor as one GLSL ES 3.00 or OSL source: the noise kinds' pieces per channel
(:mod:`.kinds`), H, the colour matrix and the sRGB decoding, in the evaluator's order
(:meth:`mi_gabor.texture.ProceduralTexture.rgb_moments`)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from .. import filtering as _filtering
from .. import texture as _texture
from ..descriptor import HISTOGRAM_BINS, Descriptor
from ..errors import MiGaborError
from . import constants as ev
from .kinds import KINDS, Context, check_supported, pieces
from .lang import LANGUAGES, Language

DOMAINS = _texture.DOMAINS
_F = np.float32
#: Texels per row of the texture ``<name>_tables``: a channel's prefiltered H, 63 rows of
#: 127 cells of two texels.
TABLE_WIDTH = 2 * (HISTOGRAM_BINS - 1)


@dataclass(frozen=True)
class Options:
    """What an export bakes in besides the descriptor.

    Attributes
    ----------
    name : str
        Prefix of the generated functions (a C identifier).
    domain : {"uv", "solid", "solid_time"}
    seed : int or None
        The realisation (default: the descriptor's), as the plugin's ``seed``.
    depth_axis : {"x", "y"}
        Solid domains: the image axis whose scale the extra dimensions take.
    time_scale : float
        ``solid_time``: example widths travelled per unit of time.
    """

    name: str = "mi_gabor"
    domain: str = "uv"
    seed: int | None = None
    depth_axis: str = "x"
    time_scale: float = 1.0


def identifier(text: str) -> str:
    """A C identifier made from ``text`` (a file stem, an example name)."""
    name = re.sub(r"[^A-Za-z0-9_]", "_", text).strip("_") or "texture"
    name = re.sub(r"_+", "_", name)
    return ("t_" + name) if name[0].isdigit() else name


def _context(d: Descriptor, lang: Language, opts: Options, source: str) -> Context:
    """Check the options and make the :class:`Context` of one exported file."""
    if opts.domain not in DOMAINS:
        raise MiGaborError(f"domain must be one of {', '.join(DOMAINS)}, got {opts.domain!r}.")
    if not (math.isfinite(opts.time_scale) and abs(opts.time_scale) < 1e30):
        raise MiGaborError(f"time_scale must be a finite number, got {opts.time_scale!r}.")
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", opts.name) or opts.name.startswith("gl_"):
        raise MiGaborError(f"the function name must be an identifier, got {opts.name!r}.")
    tex = ev.texture_of(d, opts.seed, opts.depth_axis)
    rows = {key: row for key, row, _ in table_layout(d, tex)}
    return Context(lang, opts.name, d, tex, DOMAINS[opts.domain], rows, TABLE_WIDTH)


def table_layout(d: Descriptor, tex) -> list[tuple[tuple[str, int], int, np.ndarray]]:
    """The blocks of the texture ``<name>_tables``: ``(key, first row, texels)`` with
    texels of shape ``(rows, TABLE_WIDTH, 4)``; first every channel's prefiltered H
    (key ``("prefilter", channel)``), then the table of each kind with texels
    (:attr:`~mi_gabor.export.kinds.Kind.texels`; key ``(kind, channel)``), a bin per
    texel, row by row."""
    rows = _filtering.PREFILTER_STDS - 1
    blocks = [(("prefilter", c), t.packed.reshape(rows, TABLE_WIDTH, 4))
              for c, t in enumerate(ev.prefilter_tables(tex))]
    for kind in KINDS.values():
        if kind.texels is None:
            continue
        for ci, ch in enumerate(d.channels):
            if kind.present(ch):
                t = np.asarray(kind.texels(tex, ci), np.float32)
                padded = np.zeros((-(-len(t) // TABLE_WIDTH) * TABLE_WIDTH, 4), np.float32)
                padded[: len(t)] = t
                blocks.append(((kind.name, ci), padded.reshape(-1, TABLE_WIDTH, 4)))
    out, row = [], 0
    for key, texels in blocks:
        out.append((key, row, texels))
        row += texels.shape[0]
    return out


def _histogram(ctx: Context, ci: int) -> tuple[str, str]:
    """(global declarations, function) of channel ``ci``'s H (``texture._histogram``)."""
    L, P = ctx.lang, ctx.prefix
    h = ctx.descriptor.channels[ci].histogram
    lo, hi = (_F(v) for v in h.input_range)
    table = f"{P}_H{ci}"
    decl = L.float_array(table, [float(v) for v in np.asarray(h.values, np.float32)])
    n = HISTOGRAM_BINS
    body = [
        f"float t = clamp((v - {L.f(lo)}) / {L.f(hi - lo)} * {L.f(n - 1)}, 0.0, {L.f(n - 1)});",
        f"int i0 = {L.to_int('t')};",
        f"if (i0 > {n - 2}) i0 = {n - 2};",
        f"float fr = t - {L.int_to_float('i0')};",
        f"float h0 = {table}[i0];", f"float h1 = {table}[i0 + 1];",
        "return h1 * fr + (h0 * (-fr) + h0);",  # dr.lerp: fma(b, t, fma(a, -t, a))
    ]
    if L.name == "osl":  # no global arrays: a constant local one
        body.insert(0, decl)
        decl = ""
    fn = f"float {P}_h{ci}(float v) {{\n" + "".join(f"    {b}\n" for b in body) + "}\n"
    return (decl + "\n") if decl else "", fn


def _coords(dim: int) -> list[str]:
    """The names of a point's coordinates in the generated functions."""
    return [f"x{i}" for i in range(dim)]


def _sum_function(ctx: Context, ci: int, filtered: bool) -> str:
    """``float P_sum{ci}(x0, ...)`` (filtered: ``P_sumf{ci}(x0, x1, a00, a01, a10, a11,
    out rv)``): the channel's kinds' pieces summed before H."""
    L, P = ctx.lang, ctx.prefix
    args = [f"float {x}" for x in _coords(ctx.dim)]
    if filtered:
        args += ["float a00", "float a01", "float a10", "float a11",
                 ("out" if L.name == "glsl" else "output") + " float rv"]
    body = "".join(pieces(ctx, ci, filtered))
    name = f"{P}_sum{'f' if filtered else ''}{ci}"
    init = "    float v = 0.0;\n" + ("    rv = 0.0;\n" if filtered else "")
    return f"float {name}({', '.join(args)}) {{\n{init}{body}    return v;\n}}\n"


def _color_lines(ctx: Context, chans: list[str], var: list[str] | None = None) -> list[str]:
    """``rgb = mean + basis @ channels`` (and the variance ``sum basis^2 var``)."""
    L = ctx.lang
    d = ctx.descriptor
    mean = np.asarray(d.color.mean, np.float32)
    basis = np.asarray(d.color.matrix(), np.float32)
    lines = []
    for r in range(3):
        lines.append(f"float c{r} = {L.f(mean[r])};")
        for c, ch in enumerate(chans):
            lines.append(f"c{r} = {L.f(basis[r, c])} * {ch} + c{r};")
        if var is not None:
            lines.append(f"float s{r} = 0.0;")
            for c, vc in enumerate(var):
                lines.append(f"s{r} = {L.f(basis[r, c] * basis[r, c])} * {vc} + s{r};")
    return lines


def _prefilter_glsl(ctx: Context) -> str:
    """The prefiltered-H lookup (``filtering.table_lookup`` of the evaluator's packed
    tables), from the sampler ``<prefix>_tables``: channel c's cell (j, i) is texels
    (2 i, r_c + j) (E[H] corners) and (2 i + 1, r_c + j) (E[H^2] corners), r_c its
    block's first row."""
    P = ctx.prefix
    L = ctx.lang
    rows, n = _filtering.PREFILTER_STDS, HISTOGRAM_BINS
    tabs = ev.prefilter_tables(ctx.tex)
    parts = []
    for c, t in enumerate(tabs):
        parts.append(f"    if (c == {c}) {{ lo = {L.f(t.lo)}; vs = {L.f(t.v_scale)}; "
                     f"ss = {L.f(t.s_scale)}; r = {ctx.table_row(('prefilter', c))}; }}\n")
    return (
        f"vec2 {P}_prefiltered(int c, float v, float s) {{\n"
        "    float lo = 0.0, vs = 0.0, ss = 0.0;\n    int r = 0;\n" + "".join(parts) +
        f"    float t = clamp((v - lo) * vs, 0.0, {L.f(n - 1)});\n"
        f"    int i0 = min(int(t), {n - 2});\n"
        "    float fi = t - float(i0);\n"
        f"    float u = clamp(s * ss, 0.0, {L.f(rows - 1)});\n"
        f"    int j0 = min(int(u), {rows - 2});\n"
        "    float fj = u - float(j0);\n"
        "    ivec2 at = ivec2(2 * i0, r + j0);\n"
        f"    vec4 a = texelFetch({P}_tables, at, 0);\n"
        f"    vec4 b = texelFetch({P}_tables, at + ivec2(1, 0), 0);\n"
        "    float m = mg_lerp(mg_lerp(a.x, a.y, fi), mg_lerp(a.z, a.w, fi), fj);\n"
        "    float m2 = mg_lerp(mg_lerp(b.x, b.y, fi), mg_lerp(b.z, b.w, fi), fj);\n"
        "    return vec2(m, max(m2 - m * m, 0.0));\n"
        "}\n")


def table_texture(d: Descriptor, opts: Options) -> np.ndarray:
    """The data of the sampler ``<name>_tables`` that the GLSL functions read (the
    filtered ones, and the point-sampled ones of a sampled-frequency noise): float32
    RGBA texels, shape ``(rows, TABLE_WIDTH, 4)`` (:func:`table_layout`)."""
    tex = ev.texture_of(d, opts.seed, opts.depth_axis)
    return np.concatenate([t for _, _, t in table_layout(d, tex)], axis=0).astype(np.float32)


_LERP = "float mg_lerp(float a, float b, float t) {\n    return b * t + (a * (-t) + a);\n}\n"
_SRGB = ("float mg_srgb_to_linear(float c) {\n"
         "    float x = clamp(c, 0.0, 1.0);\n"
         "    return x <= 0.04045 ? x / 12.92 : pow((x + 0.055) / 1.055, 2.4);\n}\n")


def _header(d: Descriptor, opts: Options, lang: Language, source: str) -> str:
    ex = d.example
    seed = d.seed if opts.seed is None else opts.seed
    return (
        f"// mi-gabor texture '{ex.name}' ({ex.width}x{ex.height} example pixels), seed "
        f"{seed}, domain {opts.domain}, exported from {source}.\n"
        "// Generated by `mi-gabor export`: the Dr.Jit evaluator's hash, impulses, kernel,\n"
        "// cosines, H and colour matrix, with its constants and per-noise values baked in.\n")


def glsl(d: Descriptor, opts: Options | None = None, source: str = "descriptor",
         filtered: bool = True) -> str:
    """The descriptor as GLSL ES 3.00 functions (no ``#version`` line, no ``main``).

    Parameters
    ----------
    d : Descriptor
    opts : Options, optional
        Name prefix ``P``, domain, seed, depth axis, time scale.
    source : str
        What the descriptor came from, for the header and the refusals.
    filtered : bool
        Also the filtered functions (uv domain only).

    Returns
    -------
    str
        ``vec3 P_encoded(X)`` (the sRGB-encoded value of ``mi-gabor synth`` at ``X``,
        example pixels: ``vec2``, ``vec3`` or ``vec4`` by domain), ``vec3 P(vec2 uv)``
        (uv: linear RGB, uv in [0, 1]^2 one example) or ``vec3 P(vec3 p[, float t])``
        (solid domains: one unit one example width); with ``filtered`` (uv),
        ``vec3 P_filtered_encoded(vec2 X, vec2 a0, vec2 a1, out vec3 variance)`` and
        ``void P_screen_footprint(vec2 X, out vec2 a0, out vec2 a1)``. Functions that
        read tables declare ``uniform highp sampler2D P_tables`` (texels:
        :func:`table_texture`).

    Raises
    ------
    MiGaborError
        A noise kind without a GLSL piece, or bad options, in one sentence.
    """
    opts = opts or Options()
    L = LANGUAGES["glsl"]
    check_supported(d, L, False, source)
    filtered = filtered and opts.domain == "uv"
    if filtered:
        check_supported(d, L, True, source)
    ctx = _context(d, L, opts, source)
    P, dim = ctx.prefix, ctx.dim
    nch = d.n_channels
    decls, funcs = [], []
    for ci in range(nch):
        decl, fn = _histogram(ctx, ci)
        decls.append(decl)
        funcs.append(fn)
        funcs.append(_sum_function(ctx, ci, False))
        if filtered:
            funcs.append(_sum_function(ctx, ci, True))
    ex = d.example
    W, H = L.f(ex.width), L.f(ex.height)
    xs = ", ".join(f"X[{i}]" for i in range(dim))
    vec = {2: "vec2", 3: "vec3", 4: "vec4"}[dim]
    chans = [f"{P}_h{c}({P}_sum{c}({xs}))" for c in range(nch)]
    body = [f"float ch{c} = {ch};" for c, ch in enumerate(chans)]
    body += _color_lines(ctx, [f"ch{c}" for c in range(nch)])
    api = [f"// sRGB-encoded colour at X (example pixels), point-sampled: `mi-gabor synth`'s.\n"
           f"vec3 {P}_encoded({vec} X) {{\n" + "".join(f"    {b}\n" for b in body)
           + "    return vec3(c0, c1, c2);\n}\n"]
    lin = "vec3(mg_srgb_to_linear(e.x), mg_srgb_to_linear(e.y), mg_srgb_to_linear(e.z))"
    if opts.domain == "uv":
        api.append(
            "// Linear RGB at texture coordinates uv, as the gabor_noise plugin (raw false,\n"
            "// to_uv identity: uv in [0,1]^2 covers one example), point-sampled.\n"
            f"vec3 {P}(vec2 uv) {{\n    vec3 e = {P}_encoded(uv * vec2({W}, {H}));\n"
            f"    return {lin};\n}}\n")
    else:
        tscale = L.f(_F(opts.time_scale) * _F(ex.width))
        extra = f", t * {tscale}" if dim == 4 else ""
        targ = ", float t" if dim == 4 else ""
        api.append(
            "// Linear RGB at a local position p (one unit = one example width), as the\n"
            "// gabor_noise plugin's solid domains (raw false), point-sampled.\n"
            f"vec3 {P}(vec3 p{targ}) {{\n"
            f"    vec3 e = {P}_encoded({vec}(p.x * {W}, p.y * {H}, p.z * {W}{extra}));\n"
            f"    return {lin};\n}}\n")
    if filtered:
        funcs.append(_prefilter_glsl(ctx))
        fb = []
        for c in range(nch):
            fb += [f"float rv{c};",
                   f"float v{c} = {P}_sumf{c}(X.x, X.y, a0.x, a0.y, a1.x, a1.y, rv{c});",
                   f"vec2 m{c} = {P}_prefiltered({c}, v{c}, sqrt(max(rv{c}, 0.0)));"]
        fb += _color_lines(ctx, [f"m{c}.x" for c in range(nch)],
                           [f"m{c}.y" for c in range(nch)])
        api.append(
            "// Filtered by a Gaussian footprint of axes a0, a1 (example pixels; covariance\n"
            "// a0 a0^T + a1 a1^T): the sRGB-encoded mean and per-component variance over it,\n"
            "// as `mi-gabor synth --zoom` (texture.ProceduralTexture.rgb_moments).\n"
            f"vec3 {P}_filtered_encoded(vec2 X, vec2 a0, vec2 a1, out vec3 variance) {{\n"
            + "".join(f"    {b}\n" for b in fb)
            + "    variance = vec3(s0, s1, s2);\n    return vec3(c0, c1, c2);\n}\n")
        api.append(
            "// The footprint of the screen pixel at X from its screen derivatives: the\n"
            f"// pixel filter of std {_texture.PIXEL_STD} pixels minus the example's own "
            "point-sampled pixel,\n"
            "// per screen axis (`mi-gabor synth --zoom`'s rule for an isotropic zoom).\n"
            f"void {P}_screen_footprint(vec2 X, out vec2 a0, out vec2 a1) {{\n"
            "    vec2 dx = dFdx(X), dy = dFdy(X);\n"
            f"    a0 = dx * ({L.f(_texture.PIXEL_STD)} * sqrt(max(1.0 - 1.0 / max(dot(dx, dx), "
            "1e-30), 0.0)));\n"
            f"    a1 = dy * ({L.f(_texture.PIXEL_STD)} * sqrt(max(1.0 - 1.0 / max(dot(dy, dy), "
            "1e-30), 0.0)));\n}\n")
    sampler = f"uniform highp sampler2D {P}_tables;\n" if ctx.uses_tables else ""
    parts = [_header(d, opts, L, source), "precision highp float;\nprecision highp int;\n",
             sampler, *decls, *ctx.helpers.values(), _LERP, _SRGB, *funcs, *api]
    return "\n".join(p for p in parts if p)


def osl(d: Descriptor, opts: Options | None = None, source: str = "descriptor") -> str:
    """The descriptor as an OSL shader for Blender Cycles' Script node, point-sampled.

    Parameters
    ----------
    d, opts, source
        As :func:`glsl`.

    Returns
    -------
    str
        ``shader P(point UV = point(u, v, 0), int Raw = 0, output color Color, output
        color Encoded)`` (solid domains: ``point Position = P`` and, ``solid_time``,
        ``float Time``); tables are constant arrays in the shader.

    Raises
    ------
    MiGaborError
        A noise kind without an OSL piece, or bad options, in one sentence.
    """
    opts = opts or Options()
    L = LANGUAGES["osl"]
    check_supported(d, L, False, source)
    ctx = _context(d, L, opts, source)
    P, dim = ctx.prefix, ctx.dim
    nch = d.n_channels
    funcs = []
    for ci in range(nch):
        _, fn = _histogram(ctx, ci)
        funcs += [fn, _sum_function(ctx, ci, False)]
    ex = d.example
    W, H = L.f(ex.width), L.f(ex.height)
    if opts.domain == "uv":
        params = ["point UV = point(u, v, 0)"]
        # Blender's v points up, image rows down: row = (1 - v) H, so a [0,1]^2 UV square
        # shows one example the right way up, as an Image Texture node of it would.
        pts = [f"float x0 = UV[0] * {W};", f"float x1 = (1.0 - UV[1]) * {H};"]
    else:
        params = ["point Position = P"]
        pts = [f"float x0 = Position[0] * {W};", f"float x1 = Position[1] * {H};",
               f"float x2 = Position[2] * {W};"]
        if dim == 4:
            params.append("float Time = 0.0")
            pts.append(f"float x3 = Time * {L.f(_F(opts.time_scale) * _F(ex.width))};")
    params += ["int Raw = 0", "output color Color = 0", "output color Encoded = 0"]
    xs = ", ".join(_coords(dim))
    body = pts + [f"float ch{c} = {P}_h{c}({P}_sum{c}({xs}));" for c in range(nch)]
    body += _color_lines(ctx, [f"ch{c}" for c in range(nch)])
    body += ["Encoded = color(c0, c1, c2);",
             "if (Raw) Color = max(Encoded, color(0.0));",
             "else Color = color(mg_srgb_to_linear(c0), mg_srgb_to_linear(c1), "
             "mg_srgb_to_linear(c2));"]
    shader = (f"shader {P}(\n" + ",\n".join(f"    {p}" for p in params) + ")\n{\n"
              + "".join(f"    {b}\n" for b in body) + "}\n")
    doc = ("// Blender: a Script node (Cycles, Open Shading Language on, CPU). Color is linear\n"
           "// (as the gabor_noise plugin with raw false), Encoded the sRGB-encoded value of\n"
           "// `mi-gabor synth`; Raw = 1 gives max(Encoded, 0) as Color.\n")
    parts = [_header(d, opts, L, source), doc, *ctx.helpers.values(), _SRGB, *funcs, shader]
    return "\n".join(parts)
