"""What the exported kernels take from the Dr.Jit evaluator: its constants, its hash
functions and the per-noise values it computes, read from the modules it runs.

Nothing here is retyped: the polynomial coefficients, the LCG, the truncation and the
sub-cell division are the evaluator's module constants; the two 32-bit mixes are traced
from :func:`mi_gabor.noise.hash_u32` and :func:`mi_gabor.noise.mix_u32` themselves (run on a
recording stand-in for a UInt32 array, :class:`_Word`); the per-noise values (rotation
cosines, unit-variance factors, sub-cell sides, seeds, filtering constants) are the rows
that the evaluator's Gabor layer (:class:`mi_gabor.kinds.gabor.GaborLayer`) computes in
Dr.Jit for its filtered path; a sampled-frequency noise's table, seed and constants are
those of its :class:`mi_gabor.kinds.sampled.SampledLayer` and of the evaluator's own
sampler objects; the prefiltered H tables are the arrays that
:class:`mi_gabor.texture.ProceduralTexture` builds.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import filtering as _filtering
from .. import noise as _noise
from .. import texture as _texture
from ..kinds import gabor as _gabor
from ..kinds import sampled as _sampled
from .lang import Language

LCG_MUL = _noise.LCG_MUL
LCG_ADD = _noise.LCG_ADD
EXP2_C = _noise.EXP2_C
EXP2_NEG_C = _noise.EXP2_NEG_C
SIN_C = _noise.SIN_C
TRUNCATION = _noise.TRUNCATION
SUBDIVISION = _noise.SUBDIVISION
ROW_FIELDS = _gabor.ROW_FIELDS


class _Word:
    """A stand-in for a UInt32 array that records the operations applied to it as
    statements of a :class:`~mi_gabor.export.lang.Language` (``^``, ``>>``, ``*``, ``+``,
    ``&``, ``|`` with constants or other words)."""

    def __init__(self, lines: list[str], lang: Language, expr: str):
        self.lines, self.lang, self.expr = lines, lang, expr

    def _new(self, expr: str) -> _Word:
        name = f"t{len(self.lines)}"
        self.lines.append(f"{self.lang.uint} {name} = {expr};")
        return _Word(self.lines, self.lang, name)

    def _operand(self, other: Any) -> str:
        if isinstance(other, _Word):
            return other.expr
        if isinstance(other, int):
            return self.lang.u(other)
        raise TypeError(f"cannot trace an operation with {type(other).__name__}")

    def __rshift__(self, n: int) -> _Word:
        return self._new(self.lang.shr(self.expr, n))

    def __xor__(self, o: Any) -> _Word:
        return self._new(f"{self.expr} ^ {self._operand(o)}")

    def __and__(self, o: Any) -> _Word:
        return self._new(f"{self.expr} & {self._operand(o)}")

    def __or__(self, o: Any) -> _Word:
        return self._new(f"{self.expr} | {self._operand(o)}")

    def __mul__(self, o: Any) -> _Word:
        return self._new(f"{self.expr} * {self._operand(o)}")

    def __add__(self, o: Any) -> _Word:
        return self._new(f"{self.expr} + {self._operand(o)}")

    __rxor__, __rand__, __ror__, __rmul__, __radd__ = __xor__, __and__, __or__, __mul__, __add__


def traced_function(lang: Language, name: str, fn: Callable[[Any], Any]) -> str:
    """A shader function ``uint name(uint x)`` with the body of the evaluator's ``fn``
    (a function of one UInt32 array written with Python operators), traced."""
    lines: list[str] = []
    out = fn(_Word(lines, lang, "x"))
    body = "\n".join(f"    {line}" for line in lines)
    return f"{lang.uint} {name}({lang.uint} x) {{\n{body}\n    return {out.expr};\n}}\n"


def hash_functions(lang: Language) -> str:
    """``mg_hash`` (:func:`mi_gabor.noise.hash_u32`) and ``mg_mix`` (the per-sub-cell
    seed, ``noise.mix_u32``), and ``mg_lcg``, the impulse generator's step."""
    lcg = (f"{lang.uint} mg_lcg({lang.uint} x) {{\n    return x * {lang.u(LCG_MUL)} + "
           f"{lang.u(LCG_ADD)};\n}}\n")
    return (traced_function(lang, "mg_hash", _noise.hash_u32)
            + traced_function(lang, "mg_mix", _noise.mix_u32) + lcg)


# ----------------------------------------------------------------------------- values


@dataclass(frozen=True)
class NoiseValues:
    """One Gabor noise of a channel as the evaluator computes it (float32 values).

    ``row`` holds :data:`ROW_FIELDS` (``cos_a``, ``sin_a``, ``scale_x``, ``scale_y``,
    ``weight``, ``weight_norm`` (the weight times the unit-variance factor), ``seed``
    (an int), ``side``, ``inv_side`` (the sub-cell side and its reciprocal), ``c0``,
    ``trunc_r2``, ``bandwidth``, ``carrier_x``, ``carrier_y``, ``e_f``, ``overlap``) for
    points of ``dim`` coordinates.
    """

    index: int
    gaussian: bool
    impulses_per_cell: int
    row: dict[str, Any]


def texture_of(descriptor: Any, seed: int | None = None,
               depth_axis: str = "x") -> _texture.ProceduralTexture:
    """The evaluator's texture object of a descriptor (seed and depth axis as the plugin's)."""
    return _texture.ProceduralTexture(descriptor, seed=seed, depth_axis=depth_axis)


def noise_values(tex: _texture.ProceduralTexture, channel: int, dim: int) -> list[NoiseValues]:
    """The Gabor noises of one channel for points of ``dim`` coordinates: the rows of
    the evaluator's filtered path (the same Dr.Jit expressions as its point path)."""
    import drjit as dr

    return layer_noise_values(tex.parameter_arrays(dr.JitBackend.LLVM)[channel], dim)


def layer_noise_values(layer: _gabor.GaborLayer, dim: int) -> list[NoiseValues]:
    """:func:`noise_values` of any :class:`~mi_gabor.kinds.gabor.GaborLayer` (a
    channel's, or the field of a kind that sums Gabor noises)."""
    if not layer.n_noises:
        return []
    table = layer.row_values(dim)
    out = []
    for k in range(layer.n_noises):
        row = {name: float(v) for name, v in zip(ROW_FIELDS, table[k])}
        row["seed"] = int(table[k : k + 1, ROW_FIELDS.index("seed")].view(np.uint32)[0])
        out.append(NoiseValues(k, bool(layer.zero_frequency[k]), int(layer.counts[k]), row))
    return out


@dataclass(frozen=True)
class SampledValues:
    """A channel's sampled-frequency noise as the evaluator computes it for points of
    ``dim`` coordinates (:class:`mi_gabor.kinds.sampled.SampledLayer`; float32 values).

    Attributes
    ----------
    words : ndarray of uint32, shape (n,)
        The alias table, ``(alias << 16) | threshold`` per bin
        (:func:`mi_gabor.spectral_table.alias_words`).
    amplitudes : ndarray of float32, shape (n,)
        Each bin's amplitude.
    representatives : tuple of three float32 ndarrays
        ``(fx, fy, mass)`` of :func:`mi_gabor.spectral_table.representatives` (the
        filtered path's kept-variance estimate).
    seed : int
    impulses_per_cell : int
    bandwidth, side, inv_side : float
        ``a``, the sub-cell side (:func:`mi_gabor.noise.sub_cell_side`) and its reciprocal.
    norm : float
        The weight times the unit-variance factor.
    weight2 : float
        The weight squared (what the filtered path removes at most).
    draw_scale, columns, half, step : float
        :class:`~mi_gabor.kinds.sampled.TableSampler`'s: ``n / 2^24`` (a 24-bit word to
        a bin), the table's columns, the column of frequency 0, cycles per pixel per bin.
    c0, c0_squared, e_scale, trunc_r2 : float
        Filtered path (2D): ``1 / (2 pi a^2)`` and its square
        (:func:`mi_gabor.filtering.kernel_constants`), ``2 pi / a^2``
        (:class:`~mi_gabor.kinds.sampled.FilteredSampler`), the squared truncation radius.
    """

    words: np.ndarray
    amplitudes: np.ndarray
    representatives: tuple[np.ndarray, np.ndarray, np.ndarray]
    seed: int
    impulses_per_cell: int
    bandwidth: float
    side: float
    inv_side: float
    norm: float
    weight2: float
    draw_scale: float
    columns: int
    half: float
    step: float
    c0: float
    c0_squared: float
    e_scale: float
    trunc_r2: float


def sampled_values(tex: _texture.ProceduralTexture, channel: int, dim: int) -> SampledValues:
    """The sampled-frequency noise of one channel (the channel must have one)."""
    import drjit as dr
    import drjit.llvm.ad as m

    layer = next(x for x in tex.layers(dr.JitBackend.LLVM)[channel] if x.kind == "sampled")
    t = layer.table
    a = m.Float(t.bandwidth)
    side, inv_side = _noise.sub_cell_side(a, dim)
    sampler = _sampled.TableSampler(layer.words, layer.amplitudes, t.side, m.Float, dim)
    filtered = _sampled.FilteredSampler(sampler, [m.Float(0.0)] * 3, a, 2)
    k = _filtering.kernel_constants(a, None, 2)

    def one(x: Any) -> float:
        return float(np.asarray(x, dtype=np.float32).ravel()[0])

    return SampledValues(
        words=np.asarray(layer.words, dtype=np.uint32),
        amplitudes=np.asarray(layer.amplitudes, dtype=np.float32),
        representatives=tuple(np.asarray(r, dtype=np.float32) for r in layer.representatives),
        seed=int(layer.seed), impulses_per_cell=int(t.impulses_per_cell),
        bandwidth=one(a), side=one(side), inv_side=one(inv_side),
        # SampledLayer's factor, computed as it does (float64, rounded once)
        norm=float(np.float32(t.weight * _sampled.unit_variance_scale(
            t.bandwidth, t.impulses_per_cell, dim))),
        weight2=float(np.float32(t.weight * t.weight)),
        draw_scale=float(np.float32(sampler.n / 16777216.0)), columns=int(sampler.cols),
        half=sampler.half, step=float(np.float32(sampler.step)),
        c0=one(filtered.c0), c0_squared=one(k.c0_pow), e_scale=one(filtered.e_scale),
        trunc_r2=one(k.trunc_r2))


@dataclass(frozen=True)
class PrefilterTable:
    """A channel's prefiltered H, as the evaluator packs it
    (:func:`mi_gabor.filtering.pack_corners` of ``E[H]`` and ``E[H^2]``): per bilinear cell
    of ``PREFILTER_STDS - 1`` rows by ``HISTOGRAM_BINS - 1`` columns, 8 floats; and
    ``(lo, v_scale, s_scale)`` of :func:`mi_gabor.filtering.table_lookup`."""

    packed: np.ndarray  # float32, (rows - 1) * (bins - 1) * 8
    lo: float
    v_scale: float
    s_scale: float


def prefilter_tables(tex: _texture.ProceduralTexture) -> list[PrefilterTable]:
    """Every channel's :class:`PrefilterTable`, read from the evaluator's arrays."""
    import drjit as dr

    out = []
    for packed, affine in tex.prefilter_tables(dr.JitBackend.LLVM):
        lo, v_scale, s_scale = (float(v) for v in np.asarray(affine, dtype=np.float32))
        out.append(PrefilterTable(np.asarray(packed, dtype=np.float32), lo, v_scale, s_scale))
    return out

