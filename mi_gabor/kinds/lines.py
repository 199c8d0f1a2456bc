"""Lines: a spiky profile of a smooth Gaussian field (issue 17's structure kind).

A sum of Gabor noises is a Gaussian field, and H is pointwise and monotone: grain
lines, veins, cracks and fibres come out as soft speckle. This kind adds, inside a
channel's sum (before H),

    w (P(g(X)) - E[P]),

with ``g`` a unit-variance Gaussian field (the sum of the layer's own Gabor noises, their
weights normalised so that ``sum w_k^2 = 1``: :func:`mi_gabor.noise.gabor_noise` through
:class:`~mi_gabor.kinds.gabor.GaborLayer`) and ``P`` a profile of
:data:`PROFILE_BINS` values at equally spaced ``g`` over ``input_range``, read like H
(linear between, constant outside). A narrow peak of ``P`` at a level ``g0`` draws thin
lines along the level set ``g = g0`` of a smooth field (the analysis fits the field to
the low frequencies of the example's spectrum, :mod:`mi_gabor.analysis.lines_fit`);
``E[P]``, for ``g ~ N(0, 1)``, keeps the channel's sum zero-mean.

Statistics (for a Gaussian ``g``; the impulses of a sparse-convolution noise make it
nearly so): with ``rho`` the field's correlation at a lag, the layer's covariance there
is Mehler's series ``w^2 sum_{n >= 1} b_n^2 rho^n`` (:func:`hermite_series`:
``b_n = E[P(Z) He_n(Z)] / sqrt(n!)``, exact for the piecewise-linear ``P``), so its power
spectrum is ``w^2 sum_n b_n^2 S_g^{*n}``, ``S_g^{*n}`` the ``n``-fold self-convolution of
the field's spectrum; the terms beyond :data:`HERMITE_ORDER` are nearly white on the
pixel grid and are put at lag 0 (:func:`profile_covariance`).

Filtered by a Gaussian footprint, the field's noises are filtered as any Gabor noise
(``g_f``, and the share ``s^2`` of ``g``'s variance the footprint removed), and the layer
is the footprint's mean model ``w (E[P(g_f + s Z)] - E[P])``, which removes
``w^2 (E[P^2] - E[P]^2)`` (over ``Z``) for the prefiltered H; both are tabulated over
``(g_f, s)`` exactly for the piecewise-linear ``P`` (:func:`prefiltered_tables`, the
prefiltered H's :func:`mi_gabor.filtering.prefiltered_histogram`). Far away (``s -> 1``)
the layer fades to 0 and its whole variance goes to H. The gradient is ``w P'(g) g'``
with ``P'`` the slope of the profile's segment (0 outside ``input_range``); at a node
of ``P`` it is the slope of the segment above.
"""

from __future__ import annotations

import base64
import binascii
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import drjit as dr
import numpy as np

from .. import filtering as _filtering
from ..descriptor import GaborNoise, float32_json, noise_columns
from ..descriptor_limits import check_noise, check_range
from ..errors import MiGaborError
from .base import EvalOptions, Layer, LayerParams, opaque
from .gabor import GaborLayer
from .registry import register

#: Values of a profile (equally spaced over its ``input_range``).
PROFILE_BINS = 64
#: A profile's values are stored as this many steps over their range (8 bits).
PROFILE_LEVELS = 255
#: Noises of a layer's field, at most.
MAX_FIELD_NOISES = 4
#: ``|input_range|`` ends at most (the field has unit variance), and its width at least.
INPUT_LIMIT = 8.0
MIN_INPUT_WIDTH = 0.01
#: Profile values and weights, at most (channel units).
VALUE_LIMIT = 1e3
#: Removed standard deviations of the field tabulated for the filtered path, over [0, 1].
FILTERED_STDS = 64
#: Hermite terms of the spectral model (the rest is put at lag 0).
HERMITE_ORDER = 256


@register
@dataclass(frozen=True)
class LinesParams(LayerParams):
    """One lines layer of a channel.

    Attributes
    ----------
    weight : float
        ``w``, channel units, ``>= 0`` (the sign of the lines is the profile's).
    noises : tuple of GaborNoise
        The field ``g``'s noises (1 to :data:`MAX_FIELD_NOISES`); their weights are
        relative (the evaluator divides them by ``sqrt(sum w_k^2)``).
    input_range : (float, float)
        ``[lo, hi]`` of ``g`` that the profile covers.
    profile : tuple of float
        ``P`` at ``lo + i (hi - lo) / (PROFILE_BINS - 1)``.
    """

    KIND = "lines"
    weight: float
    noises: tuple[GaborNoise, ...]
    input_range: tuple[float, float]
    profile: tuple[float, ...]

    def to_json(self) -> dict[str, Any]:
        vals = np.asarray(self.profile, dtype=np.float64)
        lo, hi = float32_json([float(vals.min()), float(vals.max())], "profile.value_range")
        span = hi - lo
        q = np.zeros(vals.shape) if span <= 0 else np.rint((vals - lo) / span * PROFILE_LEVELS)
        q = np.clip(q, 0, PROFILE_LEVELS).astype(np.uint8)
        return {
            "weight": float32_json(self.weight, "weight"),
            "noises": noise_columns(self.noises),
            "profile": {
                "input_range": float32_json(list(self.input_range), "profile.input_range"),
                "value_range": [lo, hi],
                "values_u8": base64.b64encode(q.tobytes()).decode("ascii"),
            },
        }

    @classmethod
    def from_json(cls, reader: Any, data: dict[str, Any], where: str) -> LinesParams:
        d = reader.obj(data, where, {"weight", "noises", "profile"})
        weight = float(reader.number(d["weight"], f"{where}.weight", 0.0))
        noises = reader.noise_columns(d["noises"], f"{where}.noises")
        w = f"{where}.profile"
        p = reader.obj(d["profile"], w, {"input_range", "value_range", "values_u8"})
        lo, hi = reader.pair(p["input_range"], f"{w}.input_range")
        if not hi > lo:
            raise reader.fail(f"{w}.input_range", f"must be increasing, got [{lo}, {hi}]")
        vlo, vhi = reader.pair(p["value_range"], f"{w}.value_range")
        if not vhi >= vlo:
            raise reader.fail(f"{w}.value_range", f"must be [min, max], got [{vlo}, {vhi}]")
        text = p["values_u8"]
        try:
            raw = base64.b64decode(text, validate=True) if isinstance(text, str) else None
        except (binascii.Error, ValueError):
            raw = None
        if raw is None or len(raw) != PROFILE_BINS:
            raise reader.fail(f"{w}.values_u8", f"must be {PROFILE_BINS} bytes in base64")
        q = np.frombuffer(raw, dtype=np.uint8).astype(np.float64)
        values = tuple((vlo + (vhi - vlo) * (q / PROFILE_LEVELS)).tolist())
        return cls(weight, noises, (lo, hi), values)

    def check_limits(self, source: str, where: str) -> None:
        check_range(source, f"{where}.weight", self.weight, 0.0, 100.0)
        n = len(self.noises)
        if not 1 <= n <= MAX_FIELD_NOISES:
            raise MiGaborError(f"{source}: field '{where}.noises' has {n} entries, 1 to "
                               f"{MAX_FIELD_NOISES} are allowed.")
        for k, noise in enumerate(self.noises):
            check_noise(source, f"{where}.noises[{k}]", noise)
        if not sum(noise.weight**2 for noise in self.noises) > 1e-30:
            raise MiGaborError(f"{source}: field '{where}.noises.weight' must not be all 0 "
                               "(the field is normalised by its weights).")
        lo, hi = self.input_range
        check_range(source, f"{where}.profile.input_range[0]", lo, -INPUT_LIMIT, INPUT_LIMIT)
        check_range(source, f"{where}.profile.input_range[1]", hi, -INPUT_LIMIT, INPUT_LIMIT)
        if not hi - lo >= MIN_INPUT_WIDTH:
            raise MiGaborError(f"{source}: field '{where}.profile.input_range' must be at least "
                               f"{MIN_INPUT_WIDTH:g} wide, got [{lo!r}, {hi!r}].")
        if len(self.profile) != PROFILE_BINS:
            raise MiGaborError(f"{source}: field '{where}.profile' must have {PROFILE_BINS} "
                               f"values, got {len(self.profile)}.")
        for i, v in enumerate(self.profile):
            check_range(source, f"{where}.profile[{i}]", v, -VALUE_LIMIT, VALUE_LIMIT)

    def nbytes(self) -> int:
        # per noise as a channel's (36), the profile, its range, w and E[P]
        return 36 * len(self.noises) + 4 * (PROFILE_BINS + 4)

    def describe(self) -> str:
        lo, hi = self.input_range
        p = np.asarray(self.profile)
        return (f"lines: weight {self.weight:.4g}, field of {len(self.noises)} "
                f"noise{'s' if len(self.noises) != 1 else ''}, profile over g in "
                f"[{lo:.3g}, {hi:.3g}] from {p.min():.3g} to {p.max():.3g}")

    def layer(self, seed: Callable[[int], int], m: Any, options: EvalOptions) -> LinesLayer:
        return LinesLayer(self, [seed(i) for i in range(len(self.noises))], m, options)

    def unit_noises(self) -> tuple[GaborNoise, ...]:
        """The field's noises with weights normalised to ``sum w_k^2 = 1`` (float32
        arithmetic, as the evaluator packs them)."""
        w = np.asarray([n.weight for n in self.noises], dtype=np.float32)
        norm = np.float32(np.sqrt(np.sum(w.astype(np.float64) ** 2)))
        return tuple(replace(n, weight=float(np.float32(wk) / norm))
                     for n, wk in zip(self.noises, w))

    def stored(self) -> LinesParams:
        """The layer as a descriptor file stores it (float32 numbers, 8-bit profile):
        what a saved and loaded descriptor evaluates."""
        from ..descriptor import json_reader

        return LinesParams.from_json(json_reader("lines"), self.to_json(), "lines")

    def mean(self) -> float:
        """``E[P(Z)]``, ``Z ~ N(0, 1)`` (what the layer subtracts)."""
        return profile_moments(self.input_range, self.profile)[0]


class LinesLayer(Layer):
    """A lines layer packed for one Dr.Jit backend: its field (a
    :class:`~mi_gabor.kinds.gabor.GaborLayer` of unit variance) and its profile.

    Parameters
    ----------
    params : LinesParams
    seeds : sequence of int
        One 32-bit seed per field noise (the layer's own slots).
    m : module
        The Dr.Jit array module.
    options : EvalOptions
    """

    kind = "lines"

    def __init__(self, params: LinesParams, seeds: Sequence[int], m: Any, options: EvalOptions):
        super().__init__(options)
        self.params = params
        self.field = GaborLayer(params.unit_noises(), seeds, m, options)
        self.values = opaque(m.Float, params.profile, np.float32)
        self.constants = profile_constants(params)
        self.weight = opaque(m.Float, [params.weight], np.float32)
        # (lo, (bins - 1) / (hi - lo), E[P]) as the evaluator reads them
        self.affine = opaque(m.Float, self.constants[:3], np.float32)
        self._tables: tuple[Any, Any] | None = None
        self._m = m

    # ------------------------------------------------------------------ state

    def noises_per_lookup(self) -> int:
        return self.field.noises_per_lookup()

    def parameters(self) -> dict[str, Any]:
        return {"weight": self.weight}

    def describe(self) -> str:
        lo, hi = self.params.input_range
        return f"lines ({self.field.n_noises} field noises, profile over [{lo:.3g}, {hi:.3g}])"

    def prepare(self, dims: Sequence[int]) -> None:
        self.field.prepare(dims)
        self.filtered_tables()

    def refresh(self) -> None:
        self.field.refresh()

    def filtered_tables(self) -> tuple[Any, Any]:
        """``(packed, scales)``: ``E[P(v + s Z)]`` and ``E[P^2]`` over (v, s)
        (:func:`prefiltered_tables`) packed for :func:`mi_gabor.filtering.table_lookup`,
        and ``(v_scale, s_scale)``; built on first use (opaque Float arrays)."""
        if self._tables is None:
            t1, t2 = prefiltered_tables(self.params.input_range, self.params.profile)
            lo, hi = self.params.input_range
            scales = _filtering.table_scales(lo, hi, 1.0, PROFILE_BINS, FILTERED_STDS)
            self._tables = (
                opaque(self._m.Float, _filtering.pack_corners([t1, t2]), np.float32),
                opaque(self._m.Float, list(scales), np.float32))
        return self._tables

    # ------------------------------------------------------------------ evaluation

    def _read(self, g: Any) -> tuple[Any, Any, Any, Any]:
        """``(P(g), slope, E[P], weight)``: the profile at ``g`` (linear between its
        values, clamped outside) and its segment's slope (0 outside)."""
        Float = type(g)
        UInt32 = dr.uint32_array_t(Float)
        lo, scale, mean = (dr.gather(Float, self.affine, UInt32(i)) for i in range(3))
        w = dr.gather(Float, self.weight, UInt32(0))
        n = PROFILE_BINS
        t = (g - lo) * scale
        tc = dr.clip(t, 0.0, n - 1)
        i0 = dr.minimum(UInt32(tc), n - 2)
        frac = tc - Float(i0)
        p0 = dr.gather(Float, self.values, i0)
        p1 = dr.gather(Float, self.values, i0 + 1)
        slope = dr.select((t >= 0.0) & (t < n - 1), (p1 - p0) * scale, 0.0)
        return dr.lerp(p0, p1, frac), slope, mean, w

    def point(self, X: Sequence[Any], active: Any, total: Any) -> Any:
        Float = type(X[0])
        g = self.field.point(X, active, dr.zeros(Float, dr.width(X[0])))
        p, _, mean, w = self._read(g)
        return dr.fma(w, p - mean, total)

    def gradient(self, X: Sequence[Any], active: Any, total: Any,
                 grad: list[Any]) -> tuple[Any, list[Any]]:
        Float = type(X[0])
        n = dr.width(X[0])
        g, gg = self.field.gradient(X, active, dr.zeros(Float, n),
                                    [dr.zeros(Float, n) for _ in X])
        p, slope, mean, w = self._read(g)
        k = w * slope
        return dr.fma(w, p - mean, total), [dr.fma(k, gi, acc) for gi, acc in zip(gg, grad)]

    def filtered(self, X: Sequence[Any], footprint: Sequence[Sequence[Any]], active: Any,
                 total: Any, removed_var: Any, evaluated: Any) -> tuple[Any, Any, Any]:
        Float = type(X[0])
        UInt32 = dr.uint32_array_t(Float)
        zeros = dr.zeros(Float, dr.width(X[0]))
        g, removed_g, evaluated = self.field.filtered(X, footprint, active, zeros, zeros,
                                                      evaluated)
        packed, scales = self.filtered_tables()
        lo, _, mean = (dr.gather(Float, self.affine, UInt32(i)) for i in range(3))
        v_scale, s_scale = (dr.gather(Float, scales, UInt32(i)) for i in range(2))
        w = dr.gather(Float, self.weight, UInt32(0))
        s = dr.sqrt(dr.clip(removed_g, 0.0, 1.0))
        m1, m2 = _filtering.table_lookup(packed, 2, g, s, lo, v_scale, s_scale,
                                         PROFILE_BINS, FILTERED_STDS)
        total = dr.fma(w, m1 - mean, total)
        removed_var = dr.fma(w * w, dr.maximum(m2 - m1 * m1, 0.0), removed_var)
        return total, removed_var, evaluated


# ----------------------------------------------------------------------------- model


def profile_constants(params: LinesParams) -> list[float]:
    """``[lo, (PROFILE_BINS - 1) / (hi - lo), E[P]]`` in float32, as the evaluator (and
    the exporters) read them."""
    lo, hi = (float(np.float32(v)) for v in params.input_range)
    scale = float(np.float32((PROFILE_BINS - 1) / (hi - lo)))
    return [lo, scale, float(np.float32(params.mean()))]


def _nodes_and_kinks(input_range: Sequence[float],
                     values: Sequence[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The profile's nodes ``x``, values ``h`` and slope changes ``dm`` at each node
    (slopes are 0 outside the range): ``P = h_0 + sum_k dm_k relu(x - x_k)``."""
    h = np.asarray(values, dtype=np.float64)
    lo, hi = float(input_range[0]), float(input_range[1])
    x = np.linspace(lo, hi, len(h))
    slopes = np.concatenate([[0.0], np.diff(h) / np.diff(x), [0.0]])
    return x, h, np.diff(slopes)


# The C library's exp and erfc, one value at a time (a profile has 64 nodes): numpy's
# float64 exp rounds differently with AVX-512, and what the analysis derives from these
# must have the same bits on every CPU (issue 18).


def _phi(x: np.ndarray) -> np.ndarray:
    c = 1.0 / math.sqrt(2.0 * math.pi)
    return np.array([c * math.exp(-0.5 * v * v) for v in np.ravel(x).tolist()]).reshape(
        np.shape(x))


def _cdf(x: np.ndarray) -> np.ndarray:
    r = 1.0 / math.sqrt(2.0)
    return np.array([0.5 * math.erfc(-v * r) for v in np.ravel(x).tolist()]).reshape(
        np.shape(x))


def profile_moments(input_range: Sequence[float], values: Sequence[float]) -> tuple[float, float]:
    """``(E[P(Z)], Var[P(Z)])``, ``Z ~ N(0, 1)``, exactly for the piecewise-linear
    profile (segment by segment, with the constant tails)."""
    x, h, dm = _nodes_and_kinks(input_range, values)
    mean = float(h[0] + np.sum(dm * (_phi(x) - x * _cdf(-x))))
    # E[P^2]: per segment [x_i, x_i+1], P = a + b z, int (a + b z)^2 phi over it.
    lo, up = x[:-1], x[1:]
    b = np.diff(h) / np.diff(x)
    a = h[:-1] - b * lo
    m0 = _cdf(up) - _cdf(lo)
    m1 = _phi(lo) - _phi(up)
    m2 = m0 + lo * _phi(lo) - up * _phi(up)
    second = float(np.sum(a * a * m0 + 2 * a * b * m1 + b * b * m2)
                   + h[0] ** 2 * _cdf(x[0]) + h[-1] ** 2 * _cdf(-x[-1]))
    return mean, max(second - mean * mean, 0.0)


@dataclass(frozen=True)
class HermiteSeries:
    """A profile's Hermite coefficients: ``P(Z) = sum_n b_n He_n(Z) / sqrt(n!)``.

    Attributes
    ----------
    b : ndarray, shape (order + 1,)
        ``b_0 = E[P]``, ``b_n = E[P(Z) He_n(Z)] / sqrt(n!)``.
    variance : float
        ``Var[P(Z)] = sum_{n >= 1} b_n^2`` (exact, :func:`profile_moments`).
    """

    b: np.ndarray
    variance: float

    @property
    def tail(self) -> float:
        """The variance of the terms beyond the series' order."""
        return max(self.variance - float(np.sum(self.b[1:] ** 2)), 0.0)


def hermite_series(input_range: Sequence[float], values: Sequence[float],
                   order: int = HERMITE_ORDER) -> HermiteSeries:
    """The Hermite coefficients of the piecewise-linear profile, exactly: by Gaussian
    integration by parts ``E[P He_n] = E[P^(n)]``, and ``P''`` is the sum of the slope
    changes ``dm_k`` at the nodes ``x_k``, so for ``n >= 2``
    ``E[P He_n] = sum_k dm_k He_{n-2}(x_k) phi(x_k)`` (``E[P He_1] = sum_k dm_k
    Phi(-x_k)``); the normalised polynomials ``He_n / sqrt(n!)`` by their stable
    recurrence."""
    x, _, dm = _nodes_and_kinks(input_range, values)
    mean, var = profile_moments(input_range, values)
    b = np.zeros(order + 1)
    b[0] = mean
    if order >= 1:
        b[1] = float(np.sum(dm * _cdf(-x)))
    w = dm * _phi(x)
    h_prev, h = np.zeros_like(x), np.ones_like(x)  # h_{m-1}, h_m (m = 0)
    for n in range(2, order + 1):
        m = n - 2  # b_n from h_m = He_m / sqrt(m!)
        b[n] = float(np.sum(w * h)) / math.sqrt(n * (n - 1))
        h_prev, h = h, (x * h - math.sqrt(m) * h_prev) / math.sqrt(m + 1)
    return HermiteSeries(b, var)


def profile_covariance(rho: np.ndarray, series: HermiteSeries) -> np.ndarray:
    """``Cov[P(g(0)), P(g(tau))] = sum_{n >= 1} b_n^2 rho(tau)^n`` (Mehler) for the
    field's correlations ``rho`` (any shape; Horner's rule), without the tail
    (:attr:`HermiteSeries.tail`), which belongs at lag 0."""
    coef = series.b[1:] ** 2
    acc = np.full(np.shape(rho), coef[-1])
    for c in coef[-2::-1]:
        acc = acc * rho + c
    return acc * rho


def prefiltered_tables(input_range: Sequence[float],
                       values: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """``E[P(v + s Z)]`` and ``E[P(v + s Z)^2]`` (the latter from ``P^2`` at the nodes,
    as the prefiltered H), shape ``(FILTERED_STDS, PROFILE_BINS)``: rows ``s`` equally
    spaced over [0, 1] (the field has unit variance), columns the profile's nodes."""
    h = np.asarray(values, dtype=np.float64)
    t1, _ = _filtering.prefiltered_histogram(h, input_range, FILTERED_STDS, 1.0)
    t2, _ = _filtering.prefiltered_histogram(h * h, input_range, FILTERED_STDS, 1.0)
    return t1, t2


__all__ = ["FILTERED_STDS", "HERMITE_ORDER", "MAX_FIELD_NOISES", "PROFILE_BINS",
           "HermiteSeries", "LinesLayer", "LinesParams", "hermite_series",
           "prefiltered_tables", "profile_constants", "profile_covariance",
           "profile_moments"]
