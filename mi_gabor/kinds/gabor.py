"""Gabor noises: the paper's scaled, rotated sparse-convolution noises of a channel.

Noise ``k`` of a channel (:class:`~mi_gabor.descriptor.GaborNoise`) is
``w_k G_k(S_k R(alpha_k) X)``, with ``G_k`` the unit-variance Gabor noise of
:func:`mi_gabor.noise.gabor_noise` (bandwidth ``a_k``, carrier ``f_k`` along
``theta_k``). Its closed-form power spectrum, which the analysis fits, is
:mod:`mi_gabor.analysis.spectral_model`'s.

Evaluation: the channel's noises are grouped by structure (Gaussian or not, impulse
count) and each group is one symbolic loop over its noises' indices, so that the kernel,
and its compile time, do not grow with the number of noises and descriptors of other
noise counts reuse it. Filtered, each noise's kernel is convolved with the footprint
(:mod:`mi_gabor.filtering`), faded out and skipped where the footprint averages it away.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import drjit as dr
import numpy as np

from .. import filtering as _filtering
from .. import noise as _noise
from ..descriptor import GaborNoise
from .base import EvalOptions, Layer, jit_module, opaque

#: Evaluate the noises of a channel in symbolic loops (one per kind of noise) rather
#: than unrolled: a kernel of the same size for any number of noises.
SYMBOLIC_NOISES = True

#: Per noise, what a filtered lookup needs that does not depend on the lookup: one row
#: of these words per noise (:meth:`GaborLayer.noise_table`), read with one packet
#: gather per noise and lookup instead of nine gathers and the transcendentals (cos,
#: sin, exp) and divisions that derive them, per lane. Computed with the same Dr.Jit
#: expressions as :class:`_NoiseAt` and :func:`mi_gabor.filtering.kernel_constants`
#: (once per noise instead of once per lane), so the values are the same.
#: A row is three packets, read separately: 8 words every noise needs first, 4 more,
#: and 4 only a noise with a carrier reads (a packet load transposes its words into
#: lanes, ~5 instructions a word: a Gaussian noise skips the last 4).
ROW_FIELDS = ("cos_a", "sin_a", "scale_x", "scale_y", "weight", "weight_norm", "seed", "side",
              "inv_side", "c0", "trunc_r2", "bandwidth",
              "carrier_x", "carrier_y", "e_f", "overlap")
_ROW_PACKETS = ((0, 8), (8, 4), (12, 4))  # (first word, words)


class GaborLayer(Layer):
    """A channel's Gabor noises as opaque Dr.Jit arrays of one backend.

    Parameters
    ----------
    noises : sequence of GaborNoise
    seeds : sequence of int
        One 32-bit seed per noise (the texture's, mixed with the channel and index).
    m : module
        The Dr.Jit array module (:func:`~mi_gabor.kinds.base.jit_module`).
    options : EvalOptions
    """

    kind = "gabor"

    def __init__(self, noises: Sequence[GaborNoise], seeds: Sequence[int], m: Any,
                 options: EvalOptions):
        super().__init__(options)

        def f(values: Sequence[float]):
            return opaque(m.Float, values, np.float32)

        ns = list(noises)
        self.weight = f([n.weight for n in ns])  # Float[K]: w_k (unit-variance noise times w_k)
        self.frequency = f([n.frequency for n in ns])
        self.orientation = f([n.orientation for n in ns])
        self.scale_x = f([n.scale[0] for n in ns])
        self.scale_y = f([n.scale[1] for n in ns])
        self.rotation = f([n.rotation for n in ns])
        self.bandwidth = f([n.bandwidth for n in ns])
        self.count = opaque(m.UInt32, [n.impulses_per_cell for n in ns], np.uint32)
        self.seed = opaque(m.UInt32, list(seeds), np.uint32)
        self.n_noises = len(ns)
        # Which noises have f = 0 (a structural fact the trace specialises on; see
        # refresh()), and the impulses per cell of each, as Python ints.
        self.zero_frequency = [n.frequency == 0.0 for n in ns]
        self.counts = [n.impulses_per_cell for n in ns]
        # The filtered path's per-noise rows by dimension (UInt32[K * len(ROW_FIELDS)];
        # see noise_table), rebuilt when the parameters change.
        self.noise_rows: dict[int, Any] = {}

    # ------------------------------------------------------------------ state

    def noises_per_lookup(self) -> int:
        return self.n_noises

    def parameters(self) -> dict[str, Any]:
        return {"weight": self.weight, "frequency": self.frequency}

    def describe(self) -> str:
        return f"{self.n_noises} noises"

    def refresh(self) -> None:
        if self.n_noises:
            self.zero_frequency = (np.asarray(self.frequency) == 0.0).tolist()
        self._rebuild_noise_tables()

    def set_weights(self, weights: Sequence[float]) -> None:
        """Replace the noises' weights (no recompilation)."""
        m = jit_module(dr.backend_v(self.weight) if self.n_noises else dr.JitBackend.LLVM)
        self.weight = opaque(m.Float, weights, np.float32)
        self._rebuild_noise_tables()

    def prepare(self, dims: Sequence[int]) -> None:
        for dim in dims:
            self.noise_table(dim)

    def noise_table(self, dim: int) -> Any:
        """The per-noise rows for points of ``dim`` coordinates (:data:`ROW_FIELDS`,
        UInt32 words), built on first use; None where they cannot be built now (inside a
        symbolic scope: the filtered path then derives them per lane, the same values)
        or the channel has no noise."""
        if not self.n_noises:
            return None
        if dim not in self.noise_rows:
            if dr.flag(dr.JitFlag.SymbolicScope):
                return None
            m = jit_module(dr.backend_v(self.weight))
            words = self.row_values(dim)
            self.noise_rows[dim] = opaque(m.UInt32, words.view(np.uint32), np.uint32)
        return self.noise_rows[dim]

    def row_values(self, dim: int) -> np.ndarray:
        """The per-noise rows for points of ``dim`` coordinates as numpy: shape
        ``(n_noises, len(ROW_FIELDS))``, float32 (the ``seed`` column holds the seed's
        bits: ``.view(np.uint32)``). Computed in Dr.Jit with the point path's
        expressions; what the filtered path reads, and what the exporters bake in."""
        m = jit_module(dr.backend_v(self.weight))
        with dr.suspend_grad():
            cols = _FilteredNoiseAt.table_columns(self, m.Float, self.options.depth_axis, dim)
            dr.eval(cols)
        return np.stack([np.asarray(c, dtype=np.float32) for c in cols], axis=1)

    def _rebuild_noise_tables(self) -> None:
        # New parameter values: rebuild the rows already built (not lazily: the next
        # evaluation may be traced where arrays cannot be created).
        dims = list(self.noise_rows)
        self.noise_rows = {}
        for dim in dims:
            self.noise_table(dim)

    # ------------------------------------------------------------------ evaluation

    def point(self, X: Sequence[Any], active: Any, total: Any) -> Any:
        def add(idx, gaussian, n_imp, unrolled, total):
            return (self._add_noise(idx, X, gaussian, n_imp, active, total),)

        return self._loop_noises(active, add, (total,), type(X[0]))[0]

    def gradient(self, X: Sequence[Any], active: Any, total: Any,
                 grad: list[Any]) -> tuple[Any, list[Any]]:
        # The gradient path unrolls its noises.
        Float = type(X[0])
        UInt32 = dr.uint32_array_t(Float)
        dim = len(X)
        for k in range(self.n_noises):
            nz = _NoiseAt(self, UInt32(k), Float, self.options.depth_axis)
            w, a, seed, ca, sa = nz.weight, nz.bandwidth, nz.seed, nz.cos_a, nz.sin_a
            sx, sy, s_extra = nz.scale_x, nz.scale_y, nz.scale_extra
            y = nz.to_noise(X)
            carrier = nz.carrier(self.zero_frequency[k], dim)
            # The impulse count is structure (not a traversed parameter): a Python int
            # lets gabor_noise unroll the impulse loop.
            n_imp = self.counts[k]
            norm = nz.norm(dim)
            g, gy = _noise.gabor_noise(y, a, carrier, n_imp, seed, active, gradient=True)
            total = dr.fma(w * norm, g, total)
            # d/dX = (S R(alpha))^T d/dy, the extra axes scaled like the chosen one
            gx = [sx * ca * gy[0] + sy * sa * gy[1], sy * ca * gy[1] - sx * sa * gy[0]]
            gx += [s_extra * gi for gi in gy[2:]]
            grad = [dr.fma(w * norm, gi, acc) for gi, acc in zip(gx, grad)]
        return total, grad

    def filtered(self, X: Sequence[Any], footprint: Sequence[Sequence[Any]], active: Any,
                 total: Any, removed_var: Any, evaluated: Any) -> tuple[Any, Any, Any]:
        Float = type(X[0])
        width = dr.width(X[0])
        # Loop state of the points' width (literals of width 1 would change width in it).
        state = tuple(v + dr.zeros(Float, width) for v in (total, removed_var, evaluated))
        table = self.noise_table(len(X))

        def add(idx, gaussian, n_imp, unrolled, total, removed_var, evaluated):
            # Unrolled (derivatives enabled): per lane, so that they flow to the arrays.
            return self._add_filtered_noise(idx, X, footprint, gaussian, n_imp,
                                            not unrolled, active, total, removed_var,
                                            evaluated, None if unrolled else table)

        return self._loop_noises(active, add, state, Float)

    def _noise_groups(self) -> tuple[bool, dict[tuple[bool, int], list[int]]]:
        """The noises by kind (Gaussian or not, impulse count), and whether they are
        unrolled (one copy each in the kernel) rather than looped over."""
        groups: dict[tuple[bool, int], list[int]] = {}
        for k in range(self.n_noises):
            groups.setdefault((self.zero_frequency[k], self.counts[k]), []).append(k)
        # Reverse-mode derivatives through such a loop need Dr.Jit's general (taped) loop
        # differentiation: with derivatives enabled, the noises stay unrolled.
        unrolled = not SYMBOLIC_NOISES or dr.grad_enabled(self.weight, self.frequency)
        return unrolled, groups

    def _loop_noises(self, active: Any, add: Callable[..., Any], state: tuple[Any, ...],
                     Float: Any) -> tuple[Any, ...]:
        """``state = add(k, gaussian, n_imp, unrolled, *state)`` over the noises ``k``
        (UInt32): noises of one kind share one symbolic loop over their indices."""
        UInt32 = dr.uint32_array_t(Float)
        unrolled, groups = self._noise_groups()
        for (gaussian, n_imp), ks in groups.items():
            if unrolled:
                for k in ks:
                    state = add(UInt32(k), gaussian, n_imp, True, *state)
                continue
            index = opaque(UInt32, ks, np.uint32)
            n = dr.opaque(UInt32, len(ks))

            def body(i, state, index=index, gaussian=gaussian, n_imp=n_imp):
                k = dr.gather(UInt32, index, i)
                return i + 1, add(k, gaussian, n_imp, False, *state)

            _, state = dr.while_loop(
                state=(UInt32(0), tuple(state)),
                cond=lambda i, state, n=n: (i < n) & active,
                body=body,
                labels=("noise", "state"),
                max_iterations=-1,
            )
        return tuple(state)

    def _add_noise(self, idx: Any, X: Sequence[Any], gaussian: bool, n_imp: int,
                   active: Any, total: Any) -> Any:
        """``total + w_k G_k(S R X)`` for the noise of index ``idx`` (UInt32)."""
        nz = _NoiseAt(self, idx, type(X[0]), self.options.depth_axis)
        y = nz.to_noise(X)
        carrier = nz.carrier(gaussian, len(X))
        # The impulse count is structure (not a traversed parameter): a Python int lets
        # gabor_noise unroll the impulse loop.
        g = _noise.gabor_noise(y, nz.bandwidth, carrier, n_imp, nz.seed, active,
                               unroll_rows=self.options.unroll_rows)
        return dr.fma(nz.weight * nz.norm(len(X)), g, total)

    def _add_filtered_noise(self, idx: Any, X: Sequence[Any], footprint: Any,
                            gaussian: bool, n_imp: int, unroll_rows: bool, active: Any,
                            total: Any, removed_var: Any, evaluated: Any,
                            table: Any = None):
        """One noise (index ``idx``, UInt32) filtered by the footprint, added to
        ``(total, removed_var, evaluated)``. A noise whose kept variance is negligible is
        skipped (faded out) on the lanes where it is. ``table``: the per-noise rows
        (:meth:`noise_table`), or None to derive them per lane."""
        Float = type(X[0])
        dim = len(X)
        fdim = min(dim, 3)
        nz = _FilteredNoiseAt(self, idx, Float, self.options.depth_axis, dim, gaussian, table)
        w, a, seed, consts = nz.weight, nz.bandwidth, nz.seed, nz.constants
        y = nz.to_noise(X)
        carrier = nz.carrier_vec
        sigma = _filtering.covariance([nz.to_noise(fj)[:fdim] for fj in footprint], fdim)
        q, mu, amp, kept, root = _filtering.filtered_kernel(
            a, None if carrier is None else carrier[:fdim], sigma, fdim, consts, with_root=True
        )
        if dim == 4:  # time is not filtered: the unfiltered envelope along it
            q = [*q[:3], Float(0.0), *q[3:5], Float(0.0), *q[5:], Float(0.0)]
            q.append(math.pi * a * a)
            if mu is not None:
                mu = [*mu, Float(0.0)]
        # Truncated farther than unfiltered: a widened kernel cut at the
        # unfiltered radius misses impulses and is not the footprint's average.
        reach, scale = None, 1.0
        filter_radius = self.options.filter_radius
        if filter_radius > 1.0:
            reach = _filtering.reach(sigma, a, fdim, filter_radius, consts.c0)
            scale = Float(reach) * (1.0 / _noise.SUBDIVISION[dim])
        if dim == 4:  # the time axis's unfiltered envelope is in det Q
            kept = kept * _filtering.truncation_kept(_filtering.sym_det(q, dim), a, dim, scale,
                                                     consts.trunc_r2)
        else:  # the same from |C0| / |C1|, without Q's determinant
            kept = kept * _filtering.truncation_kept_root(root, dim, scale)
        weight = _filtering.fade(kept)
        live = (weight > 0.0) & active
        # The impulse count is structure (not a traversed parameter): a Python int lets
        # gabor_noise unroll the impulse loop (and, inside the loop over noises, its rows).
        g = _noise.gabor_noise(y, a, mu, n_imp, seed, live, envelope=q, radius_cells=reach,
                               unroll_rows=unroll_rows, cell_side=nz.cell_side)
        # Selects, not products: a footprint too large for float32 makes amp and
        # kept inf * 0 = NaN on lanes that drop the noise anyway.
        total = dr.fma(dr.select(live, nz.weight_norm * amp * weight, 0.0), g, total)
        kept_eval = dr.select(live, weight * weight * dr.minimum(kept, 1.0), 0.0)
        removed_var = dr.fma(w * w, 1.0 - kept_eval, removed_var)
        evaluated = evaluated + dr.select(live, 1.0, 0.0)
        return total, removed_var, evaluated


class _NoiseAt:
    """One noise's parameters gathered from a :class:`GaborLayer` (index ``idx``, a
    UInt32), and the maps that every evaluation path needs: texture space -> noise
    space, the carrier, the unit-variance factor."""

    def __init__(self, layer: GaborLayer, idx: Any, Float: Any, depth_axis: str):
        UInt32 = dr.uint32_array_t(Float)
        self.Float = Float
        self.weight = dr.gather(Float, layer.weight, idx)
        self.frequency = dr.gather(Float, layer.frequency, idx)
        self.orientation = dr.gather(Float, layer.orientation, idx)
        self.scale_x = dr.gather(Float, layer.scale_x, idx)
        self.scale_y = dr.gather(Float, layer.scale_y, idx)
        alpha = dr.gather(Float, layer.rotation, idx)
        self.bandwidth = dr.gather(Float, layer.bandwidth, idx)
        self.count = dr.gather(UInt32, layer.count, idx)
        self.seed = dr.gather(UInt32, layer.seed, idx)
        self.cos_a, self.sin_a = dr.cos(alpha), dr.sin(alpha)
        # Extra (solid, time) dimensions are scaled like the chosen image axis.
        self.scale_extra = self.scale_x if depth_axis == "x" else self.scale_y

    def to_noise(self, P: Sequence[Any]) -> list[Any]:
        """``y = S R(alpha) P`` (2 to 4 coordinates)."""
        ca, sa, sx, sy = self.cos_a, self.sin_a, self.scale_x, self.scale_y
        y = [sx * (ca * P[0] - sa * P[1]), sy * (sa * P[0] + ca * P[1])]
        return y + [self.scale_extra * Pi for Pi in P[2:]]

    def carrier(self, gaussian: bool, dim: int) -> list[Any] | None:
        """The carrier frequency vector, or None for a Gaussian kernel (no cosine)."""
        if gaussian:
            return None
        f, theta = self.frequency, self.orientation
        return [f * dr.cos(theta), f * dr.sin(theta)] + [self.Float(0.0)] * (dim - 2)

    def norm(self, dim: int) -> Any:
        """The factor that gives the noise unit variance."""
        return _noise.unit_variance_scale(self.bandwidth, self.frequency,
                                          self.Float(self.count), dim)


class _FilteredNoiseAt(_NoiseAt):
    """:class:`_NoiseAt` for the filtered path: also the noise's weight times its
    unit-variance factor (``weight_norm``), its :class:`~mi_gabor.filtering.KernelConstants`
    (``constants``) and sub-cell side (``cell_side``), gathered from the noise's row of
    a per-noise table (``table``), or computed per lane without one."""

    def __init__(self, layer: GaborLayer, idx: Any, Float: Any, depth_axis: str, dim: int,
                 gaussian: bool, table: Any = None):
        fdim = min(dim, 3)
        if table is None:
            super().__init__(layer, idx, Float, depth_axis)
            self.weight_norm = self.weight * self.norm(dim)
            carrier = self.carrier(gaussian, dim)
            self.carrier_vec = carrier
            self.constants = _filtering.kernel_constants(
                self.bandwidth, None if carrier is None else carrier[:fdim], fdim)
            self.cell_side = None
            return
        UInt32 = dr.uint32_array_t(Float)
        words = []
        for first, n in _ROW_PACKETS[:2] if gaussian else _ROW_PACKETS:
            # Packet p of row idx: words idx * len(ROW_FIELDS) + first + [0, n).
            at = idx * (len(ROW_FIELDS) // n) + first // n
            packet = dr.gather(_filtering.array_x(UInt32), table, at, shape=(n, dr.width(idx)))
            words += [packet[j] for j in range(n)]
        row = {name: dr.reinterpret_array(Float, w) for name, w in zip(ROW_FIELDS, words)}
        self.Float = Float
        self.cos_a, self.sin_a = row["cos_a"], row["sin_a"]
        self.scale_x, self.scale_y = row["scale_x"], row["scale_y"]
        self.scale_extra = self.scale_x if depth_axis == "x" else self.scale_y
        self.bandwidth = row["bandwidth"]
        self.seed = dr.reinterpret_array(UInt32, row["seed"])
        self.weight, self.weight_norm = row["weight"], row["weight_norm"]
        self.cell_side = (row["side"], row["inv_side"])
        self.carrier_vec = None
        e_f = overlap = None
        if not gaussian:
            self.carrier_vec = [row["carrier_x"], row["carrier_y"]] + [Float(0.0)] * (dim - 2)
            e_f, overlap = row["e_f"], row["overlap"]
        c0 = row["c0"]
        self.constants = _filtering.KernelConstants(c0, dr.power(c0, fdim), e_f, overlap,
                                                    row["trunc_r2"])

    @staticmethod
    def table_columns(layer: GaborLayer, Float: Any, depth_axis: str, dim: int) -> list[Any]:
        """The :data:`ROW_FIELDS` of every noise of a layer, in order (Floats of one
        value per noise; the seed's bits reinterpreted as a Float)."""
        UInt32 = dr.uint32_array_t(Float)
        nz = _FilteredNoiseAt(layer, dr.arange(UInt32, layer.n_noises), Float, depth_axis, dim,
                              False)
        c = nz.constants
        side, inv_side = _noise.sub_cell_side(nz.bandwidth, dim)
        return [nz.cos_a, nz.sin_a, nz.scale_x, nz.scale_y, nz.weight, nz.weight_norm,
                dr.reinterpret_array(Float, nz.seed), side, inv_side, c.c0, c.trunc_r2,
                nz.bandwidth, nz.carrier_vec[0], nz.carrier_vec[1], c.e_f, c.overlap]
