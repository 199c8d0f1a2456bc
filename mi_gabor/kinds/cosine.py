"""Cosine waves: ``amplitude cos(2 pi (f . X) + phase)``, the paper's sharp spectral peaks.

Each :class:`~mi_gabor.descriptor.CosineWave` of a channel puts the power
``amplitude^2 / 2`` into two opposite frequency bins. Filtered by a Gaussian footprint of
covariance ``Sigma`` a wave keeps its phase and is attenuated by
``exp(-2 pi^2 f^T Sigma f)`` (:func:`mi_gabor.filtering.cosine_attenuation`); the
variance it loses goes to the prefiltered H. Cosines live in the texture plane: in the
solid domains they depend on the first two coordinates only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import drjit as dr
import numpy as np

from .. import filtering as _filtering
from ..descriptor import CosineWave
from .base import EvalOptions, Layer, opaque


class CosineLayer(Layer):
    """A channel's cosine waves as opaque Dr.Jit arrays of one backend (unrolled: a
    channel has few, and each is a handful of operations)."""

    kind = "cosine"

    def __init__(self, cosines: Sequence[CosineWave], m: Any, options: EvalOptions):
        super().__init__(options)

        def f(values: Sequence[float]):
            return opaque(m.Float, values, np.float32)

        cs = list(cosines)
        self.amplitude = f([c.amplitude for c in cs])
        self.fx = f([c.frequency[0] for c in cs])
        self.fy = f([c.frequency[1] for c in cs])
        self.phase = f([c.phase for c in cs])
        self.n_cosines = len(cs)

    def describe(self) -> str:
        return f"{self.n_cosines} cosines"

    def _wave(self, j: int, Float: Any) -> tuple[Any, Any, Any, Any]:
        idx = dr.uint32_array_t(Float)(j)
        return tuple(dr.gather(Float, a, idx)
                     for a in (self.amplitude, self.fx, self.fy, self.phase))

    def point(self, X: Sequence[Any], active: Any, total: Any) -> Any:
        for j in range(self.n_cosines):
            amp, fx, fy, ph = self._wave(j, type(X[0]))
            arg = 2.0 * math.pi * (fx * X[0] + fy * X[1]) + ph
            total = dr.fma(amp, dr.cos(arg), total)
        return total

    def gradient(self, X: Sequence[Any], active: Any, total: Any,
                 grad: list[Any]) -> tuple[Any, list[Any]]:
        grad = list(grad)
        for j in range(self.n_cosines):
            amp, fx, fy, ph = self._wave(j, type(X[0]))
            arg = 2.0 * math.pi * (fx * X[0] + fy * X[1]) + ph
            total = dr.fma(amp, dr.cos(arg), total)
            slope = -2.0 * math.pi * amp * dr.sin(arg)
            grad[0] = dr.fma(slope, fx, grad[0])
            grad[1] = dr.fma(slope, fy, grad[1])
        return total, grad

    def filtered(self, X: Sequence[Any], footprint: Sequence[Sequence[Any]], active: Any,
                 total: Any, removed_var: Any, evaluated: Any) -> tuple[Any, Any, Any]:
        for j in range(self.n_cosines):
            amp, fx, fy, ph = self._wave(j, type(X[0]))
            att = _filtering.cosine_attenuation(fx, fy, footprint)
            removed_var = dr.fma(0.5 * amp * amp, 1.0 - att * att, removed_var)
            amp = amp * att
            arg = 2.0 * math.pi * (fx * X[0] + fy * X[1]) + ph
            total = dr.fma(amp, dr.cos(arg), total)
        return total, removed_var, evaluated
