"""Descriptor -> colour: T(X) = H[sum_k w_k G_k(s_k R(a_k) X) + cosines], then PCA to RGB.

:class:`ProceduralTexture` packs a :class:`~mi_gabor.descriptor.Descriptor` into Dr.Jit
arrays once and evaluates it at any points of texture space (in example pixels), in 2D
(``uv``), 3D (``solid``) or 4D (``solid_time``). The Mitsuba plugin, ``mi-gabor synth``,
the analysis's weight refinement and the benchmarks all go through it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import drjit as dr
import numpy as np

from . import filtering as _filtering
from . import noise as _noise
from . import spectral_table as _spectral_table
from .descriptor import HISTOGRAM_BINS, Descriptor
from .errors import MiGaborError

DOMAINS = {"uv": 2, "solid": 3, "solid_time": 4}

#: Evaluate the noises of a channel in symbolic loops (one per kind of noise) rather
#: than unrolled: a kernel of the same size for any number of noises.
SYMBOLIC_NOISES = True
STAGES = ("noise", "channels", "rgb")
#: Texture filtering: ``gabor`` filters each noise by the pixel footprint, ``none``
#: point-samples (the behaviour before filtering existed).
FILTERS = ("gabor", "none")
#: Standard deviation of the Gaussian pixel footprint, in pixels (that of Mitsuba's
#: default ``gaussian`` reconstruction filter).
PIXEL_STD = 0.5


def _jit_module(backend: Any):
    """The Dr.Jit AD array module of a backend (``drjit.llvm.ad`` or ``drjit.cuda.ad``)."""
    if backend == dr.JitBackend.CUDA:
        import drjit.cuda.ad as m
    else:
        import drjit.llvm.ad as m
    return m


def _opaque(cls: Any, values: Sequence[float], dtype: Any) -> Any:
    """An opaque Dr.Jit array of ``values`` (rounded to ``dtype``) in memory of its own.

    Built from a list, not from a numpy buffer: the LLVM backend maps a numpy buffer in
    place and flags it unaligned unless its address is a multiple of 64 bytes, and
    scalar loads from a flagged array compile to ``align 1`` instead of ``align 4``. The
    kernel's hash then depends on where numpy put the buffer, and a texture of the same
    structure misses the kernel cache now and then.
    """
    a = cls(np.asarray(values, dtype=dtype).ravel().tolist()) if len(values) else cls()
    dr.make_opaque(a)
    return a


@dataclass
class _ChannelArrays:
    """One channel's parameters as Dr.Jit arrays of one backend (see ``_pack``)."""

    weight: Any  # Float[K]   w_k (unit-variance noise times w_k)
    frequency: Any  # Float[K]
    orientation: Any  # Float[K]
    scale_x: Any  # Float[K]
    scale_y: Any  # Float[K]
    rotation: Any  # Float[K]
    bandwidth: Any  # Float[K]
    count: Any  # UInt32[K]
    seed: Any  # UInt32[K]
    cos_amplitude: Any  # Float[J]
    cos_fx: Any  # Float[J]
    cos_fy: Any  # Float[J]
    cos_phase: Any  # Float[J]
    hist_values: Any  # Float[128]
    hist_range: Any  # Float[2]
    n_noises: int
    n_cosines: int
    # Which noises have f = 0 (a structural fact the trace specialises on; see refresh())
    zero_frequency: list[bool]
    counts: list[int]  # impulses per cell of each noise, as Python ints
    # The channel's sampled-frequency noise (mi_gabor.spectral_table), if any
    table: Any = None  # SpectralTable
    table_words: Any = None  # (UInt32[bins], Float[bins]): alias table, amplitudes
    table_seed: int = 0
    # The filtered path's per-noise rows by dimension (UInt32[K * len(_ROW_FIELDS)]; see
    # ProceduralTexture._noise_table), rebuilt when the parameters change
    noise_rows: dict = field(default_factory=dict)


class _NoiseAt:
    """One noise's parameters gathered from a channel's arrays (index ``idx``, a UInt32),
    and the maps that every evaluation path needs: texture space -> noise space, the
    carrier, the unit-variance factor."""

    def __init__(self, arr: _ChannelArrays, idx: Any, Float: Any, depth_axis: str):
        UInt32 = dr.uint32_array_t(Float)
        self.Float = Float
        self.weight = dr.gather(Float, arr.weight, idx)
        self.frequency = dr.gather(Float, arr.frequency, idx)
        self.orientation = dr.gather(Float, arr.orientation, idx)
        self.scale_x = dr.gather(Float, arr.scale_x, idx)
        self.scale_y = dr.gather(Float, arr.scale_y, idx)
        alpha = dr.gather(Float, arr.rotation, idx)
        self.bandwidth = dr.gather(Float, arr.bandwidth, idx)
        self.count = dr.gather(UInt32, arr.count, idx)
        self.seed = dr.gather(UInt32, arr.seed, idx)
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


#: Per noise, what a filtered lookup needs that does not depend on the lookup: one row
#: of these words per noise (:meth:`ProceduralTexture._noise_table`), read with one
#: packet gather per noise and lookup instead of nine gathers and the transcendentals
#: (cos, sin, exp) and divisions that derive them, per lane. Computed with the same
#: Dr.Jit expressions as :class:`_NoiseAt` and :func:`mi_gabor.filtering.kernel_constants`
#: (once per noise instead of once per lane), so the values are the same.
#: A row is three packets, read separately: 8 words every noise needs first, 4 more,
#: and 4 only a noise with a carrier reads (a packet load transposes its words into
#: lanes, ~5 instructions a word: a Gaussian noise skips the last 4).
_ROW_FIELDS = ("cos_a", "sin_a", "scale_x", "scale_y", "weight", "weight_norm", "seed", "side",
               "inv_side", "c0", "trunc_r2", "bandwidth",
               "carrier_x", "carrier_y", "e_f", "overlap")
_ROW_PACKETS = ((0, 8), (8, 4), (12, 4))  # (first word, words)


class _FilteredNoiseAt(_NoiseAt):
    """:class:`_NoiseAt` for the filtered path: also the noise's weight times its
    unit-variance factor (``weight_norm``), its :class:`~mi_gabor.filtering.KernelConstants`
    (``constants``) and sub-cell side (``cell_side``), gathered from the noise's row of
    a per-noise table (``table``), or computed per lane without one."""

    def __init__(self, arr: _ChannelArrays, idx: Any, Float: Any, depth_axis: str, dim: int,
                 gaussian: bool, table: Any = None):
        fdim = min(dim, 3)
        if table is None:
            super().__init__(arr, idx, Float, depth_axis)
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
            # Packet p of row idx: words idx * len(_ROW_FIELDS) + first + [0, n).
            at = idx * (len(_ROW_FIELDS) // n) + first // n
            packet = dr.gather(_filtering.array_x(UInt32), table, at, shape=(n, dr.width(idx)))
            words += [packet[j] for j in range(n)]
        row = {name: dr.reinterpret_array(Float, w) for name, w in zip(_ROW_FIELDS, words)}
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
    def table_columns(arr: _ChannelArrays, Float: Any, depth_axis: str, dim: int) -> list[Any]:
        """The :data:`_ROW_FIELDS` of every noise of a channel, in order (Floats of one
        value per noise; the seed's bits reinterpreted as a Float)."""
        UInt32 = dr.uint32_array_t(Float)
        nz = _FilteredNoiseAt(arr, dr.arange(UInt32, arr.n_noises), Float, depth_axis, dim,
                              False)
        c = nz.constants
        side, inv_side = _noise.sub_cell_side(nz.bandwidth, dim)
        return [nz.cos_a, nz.sin_a, nz.scale_x, nz.scale_y, nz.weight, nz.weight_norm,
                dr.reinterpret_array(Float, nz.seed), side, inv_side, c.c0, c.trunc_r2,
                nz.bandwidth, nz.carrier_vec[0], nz.carrier_vec[1], c.e_f, c.overlap]


class ProceduralTexture:
    """A descriptor ready to evaluate.

    Parameters
    ----------
    descriptor : Descriptor
    seed : int, optional
        Overrides the descriptor's seed. Same descriptor and seed give the same values in
        any process; another seed gives another realisation.
    depth_axis : {"x", "y"}
        For ``solid`` and ``solid_time``, the image axis whose scale the extra dimensions
        take (the paper: "parameters from one of the two image axes").

    Notes
    -----
    Arrays are created per Dr.Jit backend on first use and kept (``self._packed``);
    they are opaque, so :meth:`set_weights` and in-place changes through ``mi.traverse``
    (then :meth:`refresh`) change values without recompiling.
    """

    def __init__(self, descriptor: Descriptor, seed: int | None = None, depth_axis: str = "x"):
        if depth_axis not in ("x", "y"):
            raise MiGaborError(f"depth_axis must be 'x' or 'y', got {depth_axis!r}.")
        if seed is not None and not (0 <= int(seed) < 2**32):
            raise MiGaborError(f"seed must be in [0, 2^32), got {seed}.")
        self.descriptor = descriptor
        self.seed = int(descriptor.seed if seed is None else seed)
        self.depth_axis = depth_axis
        #: Largest truncation radius of a filtered kernel, in unfiltered radii (1: the
        #: unfiltered radius; see :func:`mi_gabor.filtering.reach`).
        self.filter_radius = 1.0
        #: Unroll the point-sampled noises' rows of sub-cells (where
        #: :data:`mi_gabor.noise.UNROLL_ROWS_IMPULSES` allows): a faster kernel that
        #: takes longer to compile. :func:`synthesize` turns it off for small grids.
        self.unroll_rows = True
        self._packed: dict[Any, list[_ChannelArrays]] = {}
        self._color: dict[Any, tuple[Any, Any]] = {}
        self._prefilter: dict[Any, list[tuple[Any, Any]]] = {}

    # ------------------------------------------------------------------ packing

    def _noise_seed(self, channel: int, k: int) -> int:
        # Distinct, well-mixed seeds per (texture seed, channel, noise); computed in
        # Python so they are identical on every backend.
        mix = _noise.hash_u32_int
        return mix(self.seed ^ mix(0x9E3779B9 * (channel * 4096 + k + 1)))

    def _noise_seeds(self, channel: int, n: int) -> list[int]:
        return [self._noise_seed(channel, k) for k in range(n)]

    def _arrays(self, backend: Any) -> list[_ChannelArrays]:
        if backend not in self._packed:
            self._packed[backend] = self._pack(_jit_module(backend))
        return self._packed[backend]

    def _pack(self, m: Any) -> list[_ChannelArrays]:
        out = []
        for ci, ch in enumerate(self.descriptor.channels):
            ns, cs = ch.noises, ch.cosines

            def f(values: Sequence[float]):
                return _opaque(m.Float, values, np.float32)

            def u(values: Sequence[int]):
                return _opaque(m.UInt32, values, np.uint32)

            out.append(
                _ChannelArrays(
                    weight=f([n.weight for n in ns]),
                    frequency=f([n.frequency for n in ns]),
                    orientation=f([n.orientation for n in ns]),
                    scale_x=f([n.scale[0] for n in ns]),
                    scale_y=f([n.scale[1] for n in ns]),
                    rotation=f([n.rotation for n in ns]),
                    bandwidth=f([n.bandwidth for n in ns]),
                    count=u([n.impulses_per_cell for n in ns]),
                    seed=u(self._noise_seeds(ci, len(ns))),
                    cos_amplitude=f([c.amplitude for c in cs]),
                    cos_fx=f([c.frequency[0] for c in cs]),
                    cos_fy=f([c.frequency[1] for c in cs]),
                    cos_phase=f([c.phase for c in cs]),
                    hist_values=f(ch.histogram.values),
                    hist_range=f(ch.histogram.input_range),
                    n_noises=len(ns),
                    n_cosines=len(cs),
                    zero_frequency=[n.frequency == 0.0 for n in ns],
                    counts=[n.impulses_per_cell for n in ns],
                    table=ch.spectrum,
                    table_words=None if ch.spectrum is None else _spectral_table.pack(
                        ch.spectrum, m),
                    table_seed=self._noise_seed(ci, 4095),  # the last noise slot of the channel
                )
            )
        return out

    def _color_arrays(self, backend: Any):
        if backend not in self._color:
            m = _jit_module(backend)
            mean = _opaque(m.Float, self.descriptor.color.mean, np.float32)
            basis = _opaque(m.Float, self.descriptor.color.matrix().ravel(), np.float32)
            self._color[backend] = (mean, basis)
        return self._color[backend]

    def parameter_arrays(self, backend: Any = None) -> list[_ChannelArrays]:
        """The packed arrays of a backend (default LLVM), for ``traverse`` and AD."""
        return self._arrays(dr.JitBackend.LLVM if backend is None else backend)

    # ------------------------------------------------------------------ evaluation

    def noise_sum(
        self, X: Sequence[Any], footprint: Any = None, active: Any = True,
        gradient: bool = False,
    ) -> list[Any]:
        """Per channel, ``sum_k w_k G_k(...) + sum cosines`` (before H).

        Parameters
        ----------
        X : sequence of Float, length 2, 3 or 4
            Texture-space points in example pixels: (x, y[, z[, t]]).
        footprint : sequence of sequences of Float, optional
            Axes ``f_j`` of a Gaussian pixel footprint per point, in example pixels:
            covariance ``sum_j f_j f_j^T`` over the spatial axes (each ``f_j`` has
            ``len(X)`` components; a time component is ignored). Every noise and
            cosine is filtered by it (:mod:`mi_gabor.filtering`). ``None``: point
            evaluation, bit for bit as without filtering.
        active : Bool, optional
            Lanes to evaluate (Mitsuba's ``active`` mask); the others get 0.
        gradient : bool
            Also return each channel's exact derivative with respect to ``X``.

        Returns
        -------
        list of Float, one per channel.
        list of list of Float
            With ``gradient``: per channel, d sum / d X_i (per example pixel), length D.
        """
        if gradient:
            if footprint is not None:
                raise MiGaborError("the gradient is that of the point evaluation (no footprint).")
            grads: list[Any] = []
            return self.filtered_noise_sum(X, None, active, grads=grads)[0], grads
        return self.filtered_noise_sum(X, footprint, active)[0]

    def filtered_noise_sum(
        self, X: Sequence[Any], footprint: Any = None, active: Any = True,
        grads: list[Any] | None = None,
    ) -> tuple[list[Any], list[Any] | None, Any]:
        """:meth:`noise_sum` with what the footprint removed.

        ``grads``, a list, receives per channel d sum / d X (no footprint only).

        Returns
        -------
        sums : list of Float
            Per channel, the filtered sum (the unfiltered one without footprint).
        removed_std : list of Float or None
            Per channel, the standard deviation the footprint removed (noises faded out
            included); None without footprint.
        evaluated : Float
            Per point, the number of noises evaluated, all channels together.
        """
        dim = len(X)
        if dim not in (2, 3, 4):
            raise MiGaborError(f"texture points must have 2, 3 or 4 coordinates, got {dim}.")
        Float = type(X[0])
        UInt32 = dr.uint32_array_t(Float)
        backend = dr.backend_v(X[0])
        if footprint is not None:
            footprint = [list(f) for f in footprint]
            if any(len(f) != dim for f in footprint):
                raise MiGaborError(f"footprint axes must have {dim} components like the points.")
        out, removed, evaluated = [], [], Float(0.0)
        for arr in self._arrays(backend):
            total = dr.zeros(Float, dr.width(X[0]))
            removed_var = Float(0.0)
            grad = [dr.zeros(Float, dr.width(X[0])) for _ in range(dim)]
            plain = footprint is None and grads is None
            if plain:
                total = self._unfiltered_noises(arr, X, active, total)
            if arr.table is not None:
                total = self._sampled_noise(arr, X, footprint, active, total, grad, grads)
                if footprint is not None:
                    total, removed_sampled = total
                    removed_var = removed_var + removed_sampled
            if footprint is not None:
                total, removed_var, evaluated = self._filtered_noises(
                    arr, X, footprint, active, total, removed_var, evaluated)
            # The gradient path (no footprint, ``grads``) unrolls its noises.
            for k in range(arr.n_noises if footprint is None and grads is not None else 0):
                nz = _NoiseAt(arr, UInt32(k), Float, self.depth_axis)
                w, a, seed, ca, sa = nz.weight, nz.bandwidth, nz.seed, nz.cos_a, nz.sin_a
                sx, sy, s_extra = nz.scale_x, nz.scale_y, nz.scale_extra
                y = nz.to_noise(X)
                carrier = nz.carrier(arr.zero_frequency[k], dim)
                # The impulse count is structure (not a traversed parameter): a Python int
                # lets gabor_noise unroll the impulse loop.
                n_imp = arr.counts[k]
                norm = nz.norm(dim)
                g, gy = _noise.gabor_noise(y, a, carrier, n_imp, seed, active, gradient=True)
                total = dr.fma(w * norm, g, total)
                # d/dX = (S R(alpha))^T d/dy, the extra axes scaled like the chosen one
                gx = [sx * ca * gy[0] + sy * sa * gy[1], sy * ca * gy[1] - sx * sa * gy[0]]
                gx += [s_extra * gi for gi in gy[2:]]
                grad = [dr.fma(w * norm, gi, acc) for gi, acc in zip(gx, grad)]
            for j in range(arr.n_cosines):
                idx = UInt32(j)
                amp = dr.gather(Float, arr.cos_amplitude, idx)
                fx = dr.gather(Float, arr.cos_fx, idx)
                fy = dr.gather(Float, arr.cos_fy, idx)
                ph = dr.gather(Float, arr.cos_phase, idx)
                if footprint is not None:
                    att = _filtering.cosine_attenuation(fx, fy, footprint)
                    removed_var = dr.fma(0.5 * amp * amp, 1.0 - att * att, removed_var)
                    amp = amp * att
                arg = 2.0 * math.pi * (fx * X[0] + fy * X[1]) + ph
                total = dr.fma(amp, dr.cos(arg), total)
                if grads is not None:
                    slope = -2.0 * math.pi * amp * dr.sin(arg)
                    grad[0] = dr.fma(slope, fx, grad[0])
                    grad[1] = dr.fma(slope, fy, grad[1])
            out.append(total)
            if grads is not None:
                grads.append(grad)
            removed.append(dr.sqrt(dr.maximum(removed_var, 0.0)))
        if footprint is None:
            evaluated = Float(float(sum(a.n_noises for a in self._arrays(backend))))
            return out, None, evaluated
        return out, removed, evaluated

    def _unfiltered_noises(self, arr: _ChannelArrays, X: Sequence[Any], active: Any,
                           total: Any) -> Any:
        """``total + sum_k w_k G_k`` over the channel's noises, point-sampled."""
        def add(idx, gaussian, n_imp, unrolled, total):
            return (self._add_noise(arr, idx, X, gaussian, n_imp, active, total),)

        return self._loop_noises(arr, active, add, (total,), type(X[0]))[0]

    def _noise_groups(self, arr: _ChannelArrays) -> tuple[bool, dict[tuple[bool, int], list[int]]]:
        """The channel's noises by kind (Gaussian or not, impulse count), and whether
        they are unrolled (one copy each in the kernel) rather than looped over."""
        groups: dict[tuple[bool, int], list[int]] = {}
        for k in range(arr.n_noises):
            groups.setdefault((arr.zero_frequency[k], arr.counts[k]), []).append(k)
        # Reverse-mode derivatives through such a loop need Dr.Jit's general (taped) loop
        # differentiation: with derivatives enabled, the noises stay unrolled.
        unrolled = not SYMBOLIC_NOISES or dr.grad_enabled(arr.weight, arr.frequency)
        return unrolled, groups

    def _loop_noises(self, arr: _ChannelArrays, active: Any, add: Callable[..., Any],
                     state: tuple[Any, ...], Float: Any) -> tuple[Any, ...]:
        """``state = add(k, gaussian, n_imp, unrolled, *state)`` over the channel's
        noises ``k`` (UInt32): noises of one kind share one symbolic loop over their
        indices, so that the kernel, and its compile time, do not grow with the number
        of noises, and descriptors of other noise counts reuse it."""
        UInt32 = dr.uint32_array_t(Float)
        unrolled, groups = self._noise_groups(arr)
        for (gaussian, n_imp), ks in groups.items():
            if unrolled:
                for k in ks:
                    state = add(UInt32(k), gaussian, n_imp, True, *state)
                continue
            index = _opaque(UInt32, ks, np.uint32)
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

    def _filtered_noises(self, arr: _ChannelArrays, X: Sequence[Any], footprint: Any,
                         active: Any, total: Any, removed_var: Any, evaluated: Any):
        """``(total, removed_var, evaluated)`` plus the channel's noises filtered by the
        footprint: the sum, the variance the footprint removed, the noises evaluated."""
        Float = type(X[0])
        width = dr.width(X[0])
        # Loop state of the points' width (literals of width 1 would change width in it).
        state = tuple(v + dr.zeros(Float, width) for v in (total, removed_var, evaluated))

        table = self._noise_table(arr, len(X))

        def add(idx, gaussian, n_imp, unrolled, total, removed_var, evaluated):
            # Unrolled (derivatives enabled): per lane, so that they flow to the arrays.
            return self._add_filtered_noise(arr, idx, X, footprint, gaussian, n_imp,
                                            not unrolled, active, total, removed_var,
                                            evaluated, None if unrolled else table)

        return self._loop_noises(arr, active, add, state, Float)

    def _add_filtered_noise(self, arr: _ChannelArrays, idx: Any, X: Sequence[Any],
                            footprint: Any, gaussian: bool, n_imp: int, unroll_rows: bool,
                            active: Any, total: Any, removed_var: Any, evaluated: Any,
                            table: Any = None):
        """One noise (index ``idx``, UInt32) filtered by the footprint, added to
        ``(total, removed_var, evaluated)``. A noise whose kept variance is negligible is
        skipped (faded out) on the lanes where it is. ``table``: the channel's per-noise
        rows (:meth:`_noise_table`), or None to derive them per lane."""
        Float = type(X[0])
        dim = len(X)
        fdim = min(dim, 3)
        nz = _FilteredNoiseAt(arr, idx, Float, self.depth_axis, dim, gaussian, table)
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
        if self.filter_radius > 1.0:
            reach = _filtering.reach(sigma, a, fdim, self.filter_radius, consts.c0)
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

    def _sampled_noise(self, arr: _ChannelArrays, X: Sequence[Any], footprint: Any,
                       active: Any, total: Any, grad: list[Any], grads: Any) -> Any:
        """``total + w G(X)`` for the channel's sampled-frequency noise (its impulses draw
        their carriers from the table); with ``grads``, its derivative goes into ``grad``.
        With a footprint, ``(total, removed variance)``: every impulse's kernel is the
        filtered one (:class:`~mi_gabor.spectral_table.FilteredSampler`, on the same
        impulses), and the variance kept is the table's mean of the per-carrier fraction
        over its :func:`~mi_gabor.spectral_table.representatives`."""
        t = arr.table
        Float = type(X[0])
        UInt32 = dr.uint32_array_t(Float)
        dim = len(X)
        words, amps, reps = arr.table_words
        sampler = _spectral_table.TableSampler(words, amps, t.side, Float, dim)
        norm = dr.opaque(Float, t.weight * _spectral_table.unit_variance_scale(
            t.bandwidth, t.impulses_per_cell, dim))
        seed = dr.opaque(UInt32, arr.table_seed)
        a = dr.opaque(Float, t.bandwidth)
        if footprint is not None:
            fdim = min(dim, 3)
            sigma = _filtering.covariance([f[:fdim] for f in footprint], fdim)
            q, _, amp, kept = _filtering.filtered_kernel(a, None, sigma, fdim)
            filtered = _spectral_table.FilteredSampler(sampler, [2.0 * x for x in q], a, fdim)
            if dim == 4:  # time is not filtered: the unfiltered envelope along it
                q = [*q[:3], Float(0.0), *q[3:5], Float(0.0), *q[5:], Float(0.0)]
                q.append(math.pi * a * a)
            share = Float(0.0)
            for i in range(dr.width(reps[2])):
                idx = UInt32(i)
                share = dr.fma(dr.gather(Float, reps[2], idx),
                               filtered.kept(dr.gather(Float, reps[0], idx),
                                             dr.gather(Float, reps[1], idx)), share)
            reach, scale = None, 1.0  # filter_radius as for the other noises
            if self.filter_radius > 1.0:
                reach = _filtering.reach(sigma, a, fdim, self.filter_radius)
                scale = Float(reach) * (1.0 / _noise.SUBDIVISION[dim])
            kept = kept * share * _filtering.truncation_kept(_filtering.sym_det(q, dim), a, dim,
                                                             scale)
            g = _noise.gabor_noise(list(X), a, None, t.impulses_per_cell, seed, active,
                                   envelope=q, sampler=filtered, radius_cells=reach)
            # A select, not a product: a footprint too large for float32 gives inf * 0.
            total = dr.fma(dr.select(active, norm * amp, 0.0), g, total)
            w2 = t.weight * t.weight
            return total, w2 * (1.0 - dr.select(active, dr.minimum(kept, 1.0), 0.0))
        out = _noise.gabor_noise(list(X), a, None, t.impulses_per_cell, seed, active,
                                 gradient=grads is not None, sampler=sampler)
        if grads is None:
            return dr.fma(norm, out, total)
        g, gy = out
        for i, gi in enumerate(gy):
            grad[i] = dr.fma(norm, gi, grad[i])
        return dr.fma(norm, g, total)

    def _add_noise(self, arr: _ChannelArrays, idx: Any, X: Sequence[Any], gaussian: bool,
                   n_imp: int, active: Any, total: Any) -> Any:
        """``total + w_k G_k(S R X)`` for the noise of index ``idx`` (UInt32)."""
        nz = _NoiseAt(arr, idx, type(X[0]), self.depth_axis)
        y = nz.to_noise(X)
        carrier = nz.carrier(gaussian, len(X))
        # The impulse count is structure (not a traversed parameter): a Python int lets
        # gabor_noise unroll the impulse loop.
        g = _noise.gabor_noise(y, nz.bandwidth, carrier, n_imp, nz.seed, active,
                               unroll_rows=self.unroll_rows)
        return dr.fma(nz.weight * nz.norm(len(X)), g, total)

    def channels(
        self, X: Sequence[Any], footprint: Any = None, active: Any = True
    ) -> list[Any]:
        """Per channel, H applied to :meth:`noise_sum`; with a footprint, the prefiltered
        H ``E[H(v + s Z)]`` with ``s`` the standard deviation the footprint removed."""
        return self.channel_moments(X, footprint, active)[0]

    def channel_moments(
        self, X: Sequence[Any], footprint: Any = None, active: Any = True
    ) -> tuple[list[Any], list[Any] | None]:
        """Per channel, the mean and variance of H over the footprint.

        Returns
        -------
        mean : list of Float
            :meth:`channels`.
        var : list of Float or None
            ``Var[H(v + s Z)]``, what the pixel still averages within the footprint
            (None without footprint).
        """
        sums, removed, _ = self.filtered_noise_sum(X, footprint, active)
        backend = dr.backend_v(X[0])
        if removed is None:
            return [self._histogram(v, arr) for v, arr in zip(sums, self._arrays(backend))], None
        means, variances = [], []
        for v, s, (packed, affine) in zip(sums, removed, self._prefilter_tables(backend)):
            UInt32 = dr.uint32_array_t(type(v))
            lo, v_scale, s_scale = (dr.gather(type(v), affine, UInt32(i)) for i in range(3))
            m, m2 = _filtering.table_lookup(packed, 2, v, s, lo, v_scale, s_scale,
                                            HISTOGRAM_BINS, _filtering.PREFILTER_STDS)
            means.append(m)
            variances.append(dr.maximum(m2 - m * m, 0.0))
        return means, variances

    def prepare_filtering(self, backend: Any = None, dims: Sequence[int] = (2, 3, 4)) -> None:
        """Build the prefiltered-H and sRGB tables of a backend now (default LLVM), and
        the per-noise rows of points of ``dims`` coordinates; call it before filtered
        evaluations are traced inside a symbolic loop or a virtual call, where new
        arrays cannot be created."""
        backend = dr.JitBackend.LLVM if backend is None else backend
        self._prefilter_tables(backend)
        _filtering.srgb_table(backend)
        for arr in self._arrays(backend):
            for dim in dims:
                self._noise_table(arr, dim)

    def _noise_table(self, arr: _ChannelArrays, dim: int) -> Any:
        """The channel's per-noise rows for points of ``dim`` coordinates
        (:data:`_ROW_FIELDS`, UInt32 words), built on first use; None where they cannot
        be built now (inside a symbolic scope: the filtered path then derives them per
        lane, the same values) or the channel has no noise."""
        if not arr.n_noises:
            return None
        if dim not in arr.noise_rows:
            if dr.flag(dr.JitFlag.SymbolicScope):
                return None
            m = _jit_module(dr.backend_v(arr.weight))
            with dr.suspend_grad():
                cols = _FilteredNoiseAt.table_columns(arr, m.Float, self.depth_axis, dim)
                dr.eval(cols)
            words = np.stack([np.asarray(c, dtype=np.float32) for c in cols], axis=1)
            arr.noise_rows[dim] = _opaque(m.UInt32, words.view(np.uint32), np.uint32)
        return arr.noise_rows[dim]

    def _refresh_noise_tables(self, arr: _ChannelArrays) -> None:
        # New parameter values: rebuild the rows already built (not lazily: the next
        # evaluation may be traced where arrays cannot be created).
        dims = list(arr.noise_rows)
        arr.noise_rows = {}
        for dim in dims:
            self._noise_table(arr, dim)

    def _prefilter_tables(self, backend: Any) -> list[tuple[Any, Any]]:
        # Built on the first filtered evaluation only (a few ms per channel); H is not a
        # traversed parameter, so the tables never go stale.
        if backend not in self._prefilter:
            m = _jit_module(backend)
            tabs = []
            for ch in self.descriptor.channels:
                h = np.asarray(ch.histogram.values, dtype=np.float64)
                rng = ch.histogram.input_range
                t1, s_max = _filtering.prefiltered_histogram(h, rng)
                t2, _ = _filtering.prefiltered_histogram(h * h, rng)
                # E[H] and E[H^2] side by side: one packet gather per lookup.
                packed = _opaque(m.Float, _filtering.pack_corners([t1, t2]), np.float32)
                # Where a lookup falls, as opaque values (literals would make the
                # kernel depend on the histogram's range).
                scales = _filtering.table_scales(rng[0], rng[1], s_max, HISTOGRAM_BINS,
                                                 _filtering.PREFILTER_STDS)
                tabs.append((packed, _opaque(m.Float, [rng[0], *scales], np.float32)))
            self._prefilter[backend] = tabs
        return self._prefilter[backend]

    @staticmethod
    def _histogram(v: Any, arr: _ChannelArrays) -> Any:
        Float = type(v)
        UInt32 = dr.uint32_array_t(Float)
        lo = dr.gather(Float, arr.hist_range, UInt32(0))
        hi = dr.gather(Float, arr.hist_range, UInt32(1))
        t = dr.clip((v - lo) / (hi - lo) * (HISTOGRAM_BINS - 1), 0.0, HISTOGRAM_BINS - 1)
        i0 = dr.minimum(UInt32(t), HISTOGRAM_BINS - 2)
        frac = t - Float(i0)
        h0 = dr.gather(Float, arr.hist_values, i0)
        h1 = dr.gather(Float, arr.hist_values, i0 + 1)
        return dr.lerp(h0, h1, frac)

    @staticmethod
    def _histogram_slope(v: Any, arr: _ChannelArrays) -> Any:
        """dH/dv of :meth:`_histogram` (0 where H is clamped)."""
        Float = type(v)
        UInt32 = dr.uint32_array_t(Float)
        lo = dr.gather(Float, arr.hist_range, UInt32(0))
        hi = dr.gather(Float, arr.hist_range, UInt32(1))
        scale = (HISTOGRAM_BINS - 1) / (hi - lo)
        t = (v - lo) * scale
        i0 = dr.minimum(UInt32(dr.clip(t, 0.0, HISTOGRAM_BINS - 1)), HISTOGRAM_BINS - 2)
        h0 = dr.gather(Float, arr.hist_values, i0)
        h1 = dr.gather(Float, arr.hist_values, i0 + 1)
        return dr.select((t > 0.0) & (t < HISTOGRAM_BINS - 1), (h1 - h0) * scale, 0.0)

    def rgb_gradient(self, X: Sequence[Any], active: Any = True) -> tuple[list[Any], list[Any]]:
        """:meth:`rgb` and its exact derivative with respect to ``X`` (no footprint).

        Returns
        -------
        rgb : list of 3 Float
            As :meth:`rgb`.
        gradient : list of 3 lists of Float
            ``gradient[r][i]`` = d rgb_r / d X_i, per example pixel.
        """
        sums, sum_grads = self.noise_sum(X, None, active, gradient=True)
        backend = dr.backend_v(X[0])
        arrays = self._arrays(backend)
        chans = [self._histogram(v, arr) for v, arr in zip(sums, arrays)]
        slopes = [self._histogram_slope(v, arr) for v, arr in zip(sums, arrays)]
        chan_grads = [[k * g for g in gs] for k, gs in zip(slopes, sum_grads)]
        Float = type(X[0])
        UInt32 = dr.uint32_array_t(Float)
        mean, basis = self._color_arrays(backend)
        n = len(chans)
        rgb, grad = [], []
        for r in range(3):
            acc = dr.gather(Float, mean, UInt32(r))
            g = [dr.zeros(Float, dr.width(X[0])) for _ in X]
            for c in range(n):
                b = dr.gather(Float, basis, UInt32(r * n + c))
                acc = dr.fma(b, chans[c], acc)
                g = [dr.fma(b, gc, gi) for gc, gi in zip(chan_grads[c], g)]
            rgb.append(acc)
            grad.append(g)
        return rgb, grad

    def rgb(self, X: Sequence[Any], footprint: Any = None, active: Any = True) -> list[Any]:
        """sRGB-encoded colour ``mean + basis @ channels``, as three Floats."""
        return self.rgb_moments(X, footprint, active)[0]

    def rgb_moments(
        self, X: Sequence[Any], footprint: Any = None, active: Any = True
    ) -> tuple[list[Any], list[Any] | None]:
        """:meth:`rgb` and, with a footprint, each component's variance within it
        (channels are independent: ``sum_c basis[r, c]^2 Var_c``), for a prefiltered
        nonlinear colour transform (:func:`mi_gabor.filtering.prefiltered_srgb_to_linear`)."""
        chans, variances = self.channel_moments(X, footprint, active)
        Float = type(X[0])
        UInt32 = dr.uint32_array_t(Float)
        mean, basis = self._color_arrays(dr.backend_v(X[0]))
        n = len(chans)
        out, out_var = [], []
        for r in range(3):
            acc = dr.gather(Float, mean, UInt32(r))
            var = Float(0.0)
            for c in range(n):
                b = dr.gather(Float, basis, UInt32(r * n + c))
                acc = dr.fma(b, chans[c], acc)
                if variances is not None:
                    var = dr.fma(b * b, variances[c], var)
            out.append(acc)
            out_var.append(var)
        return out, (None if variances is None else out_var)

    def evaluate(self, X: Sequence[Any], stage: str = "rgb", footprint: Any = None) -> list[Any]:
        """One of :data:`STAGES` at the points ``X``."""
        if stage == "rgb":
            return self.rgb(X, footprint)
        if stage == "channels":
            return self.channels(X, footprint)
        if stage == "noise":
            return self.noise_sum(X, footprint)
        raise MiGaborError(f"stage must be one of {', '.join(STAGES)}, got {stage!r}.")

    # ------------------------------------------------------------------ parameters

    def refresh(self) -> None:
        """Re-read which noises have zero frequency after their arrays were changed in
        place (e.g. through ``mi.traverse``); the next evaluation traces accordingly."""
        for arrays in self._packed.values():
            for arr in arrays:
                if arr.n_noises:
                    arr.zero_frequency = (np.asarray(arr.frequency) == 0.0).tolist()
                self._refresh_noise_tables(arr)

    def set_weights(self, channel: int, weights: Sequence[float], backend: Any = None) -> None:
        """Replace one channel's noise weights (no recompilation)."""
        arrays = self._arrays(dr.JitBackend.LLVM if backend is None else backend)
        arr = arrays[channel]
        if len(weights) != arr.n_noises:
            raise MiGaborError(
                f"channel {channel} has {arr.n_noises} noises, got {len(weights)} weights."
            )
        m = _jit_module(dr.backend_v(arr.weight) if arr.n_noises else dr.JitBackend.LLVM)
        arr.weight = _opaque(m.Float, weights, np.float32)
        self._refresh_noise_tables(arr)


# ----------------------------------------------------------------------------- grids


def _grid_points(m: Any, width: int, row0: int, rows: int, offset, zoom, dim: int, z, t,
                 col0: int = 0):
    # ``width`` is the tile's width, its first column ``col0`` (tiles of one long row)
    # Size, zoom, offset, slice and tile row are opaque, not literals: one kernel then
    # serves every synthesis of a descriptor's structure, whatever the image size, zoom,
    # tile or slice (the analysis's stages and the tiles of a large image compile once).
    n = width * rows
    idx = dr.arange(m.UInt32, n)
    w = dr.opaque(m.UInt32, width)
    col = idx % w
    if col0:
        col = col + dr.opaque(m.UInt32, col0)
    row = idx // w + dr.opaque(m.UInt32, row0)
    zoom_ = dr.opaque(m.Float, zoom)
    x = (m.Float(col) + 0.5) / zoom_ + dr.opaque(m.Float, offset[0])
    y = (m.Float(row) + 0.5) / zoom_ + dr.opaque(m.Float, offset[1])
    X = [x, y]
    if dim >= 3:
        X.append(dr.opaque(m.Float, z) + dr.zeros(m.Float, n))
    if dim == 4:
        X.append(dr.opaque(m.Float, t) + dr.zeros(m.Float, n))
    return X


def zoom_footprint(zoom: float, dim: int = 2) -> list[list[float]] | None:
    """Footprint axes of an output pixel at ``zoom`` (< 1) output pixels per example pixel.

    The example itself is point-sampled at zoom 1 (that is what the analysis matched),
    so a pixel adds the Gaussian of standard deviation
    ``PIXEL_STD * sqrt(1 / zoom^2 - 1)`` example pixels: the image is then the zoom-1
    image seen through a pixel filter of ``PIXEL_STD`` output pixels. ``None`` at
    ``zoom >= 1``.
    """
    if zoom >= 1.0:
        return None
    sd = PIXEL_STD * math.sqrt(1.0 / zoom**2 - 1.0)
    return [[sd if i == k else 0.0 for i in range(dim)] for k in range(2)]


#: :func:`synthesize` unrolls the rows of sub-cells from this many points (see there).
UNROLL_ROWS_MIN_POINTS = 1 << 18


def synthesize(
    descriptor: Descriptor | ProceduralTexture,
    width: int,
    height: int,
    *,
    offset: tuple[float, float] = (0.0, 0.0),
    zoom: float = 1.0,
    stage: str = "rgb",
    seed: int | None = None,
    domain: str = "uv",
    z: float = 0.0,
    t: float = 0.0,
    tile_pixels: int = 1 << 20,
    progress: Callable[[str, float], None] | None = None,
    sink: Callable[[int, int, np.ndarray], None] | None = None,
    backend: Any = None,
    filter: str = "none",
) -> np.ndarray | None:
    """Evaluate a texture on a pixel grid.

    Pixel (row i, column j) samples the texture point
    ``X = offset + ((j + 0.5) / zoom, (i + 0.5) / zoom)`` (and ``z``, ``t`` for the solid
    domains), in example pixels. Large images are evaluated in row tiles of at most
    ``tile_pixels`` points (rows, or pieces of one row when a row is longer), so the
    evaluation's memory stays bounded at any size; with ``sink`` no whole image is kept
    either: each tile goes to ``sink(row0, col0, tile)`` (``tile`` of shape
    (rows, cols, C), float32, in row-major order) and the function returns None.

    Parameters
    ----------
    descriptor : Descriptor or ProceduralTexture
    width, height : int
        Output size in pixels, ``>= 1``.
    offset : (float, float)
        Texture-space position of the image's top-left corner, in example pixels.
    zoom : float
        Output pixels per example pixel, ``> 0``.
    stage : {"rgb", "channels", "noise"}
        ``"noise"``: per-channel noise sum before H; ``"channels"``: after H;
        ``"rgb"``: sRGB-encoded colour.
    seed : int, optional
        Overrides the descriptor's seed (ignored when a ProceduralTexture is given).
    domain : {"uv", "solid", "solid_time"}
        ``solid`` samples the slice ``z`` of the 3D texture, ``solid_time`` the slice
        ``(z, t)`` of the 4D one.
    backend : drjit.JitBackend, optional
        Default: CUDA if the active Mitsuba variant is a CUDA one, else LLVM.
    filter : {"gabor", "none"}
        With ``zoom < 1`` (an output pixel covering several example pixels), ``"gabor"``
        filters every noise by the pixel's footprint (:data:`FILTERS`); ``"none"``
        point-samples (the default, so that the analysis and the tests see point values;
        ``mi-gabor synth`` filters by default). At ``zoom >= 1`` both point-sample.

    Returns
    -------
    ndarray, shape (height, width, C), float32
        ``C`` = 3 for ``"rgb"``, else the number of channels.
    """
    if isinstance(descriptor, ProceduralTexture):
        tex = descriptor
    else:
        tex = ProceduralTexture(descriptor, seed=seed)
        # Unrolled rows compile ~0.27 s longer (carpet, empty kernel cache) for 12-20 %
        # less evaluation time (~0.15 s per 2^20 points). The analysis's H evaluates
        # 2^16 points: with the loop its cold run is 0.27 s shorter and a warm one 0.01 s
        # longer. From 512^2 on, rows are unrolled (kernels are usually cached by then).
        tex.unroll_rows = int(width) * int(height) >= UNROLL_ROWS_MIN_POINTS
    if int(width) < 1 or int(height) < 1:
        raise MiGaborError(f"size must be at least 1x1 pixels, got {width}x{height}.")
    if not (zoom > 0 and math.isfinite(zoom)):
        raise MiGaborError(f"zoom must be a positive number, got {zoom}.")
    for name, v in (("offset x", offset[0]), ("offset y", offset[1]), ("z", z), ("t", t)):
        if not math.isfinite(v):
            raise MiGaborError(f"{name} must be a finite number, got {v}.")
    if domain not in DOMAINS:
        raise MiGaborError(f"domain must be one of {', '.join(DOMAINS)}, got {domain!r}.")
    if stage not in STAGES:
        raise MiGaborError(f"stage must be one of {', '.join(STAGES)}, got {stage!r}.")
    if filter not in FILTERS:
        raise MiGaborError(f"filter must be one of {', '.join(FILTERS)}, got {filter!r}.")
    footprint = None
    if filter == "gabor" and zoom < 1.0:
        footprint = zoom_footprint(zoom, DOMAINS[domain])
    if backend is None:
        backend = _default_backend()
    m = _jit_module(backend)
    width, height = int(width), int(height)
    n_out = 3 if stage == "rgb" else tex.descriptor.n_channels
    try:
        image = None if sink is not None else np.empty((height, width, n_out), np.float32)
    except (MemoryError, ValueError):  # ValueError: larger than the address space
        gib = width * height * n_out * 4 / 2**30
        raise MiGaborError(
            f"a {width}x{height} image needs {gib:.1f} GiB of memory, more than is free."
        ) from None
    rows_per_tile = max(1, min(height, tile_pixels // width))
    cols_per_tile = min(width, max(1, tile_pixels))
    started = time.perf_counter()
    for row0 in range(0, height, rows_per_tile):
        rows = min(rows_per_tile, height - row0)
        for col0 in range(0, width, cols_per_tile):
            cols = min(cols_per_tile, width - col0)
            X = _grid_points(m, cols, row0, rows, offset, zoom, DOMAINS[domain], z, t, col0)
            values = tex.evaluate(X, stage, footprint)
            dr.eval(values)
            if image is None:
                tile = np.empty((rows, cols, n_out), dtype=np.float32)
            else:
                tile = image[row0 : row0 + rows, col0 : col0 + cols]
            for c, v in enumerate(values):
                tile[..., c] = np.asarray(v).reshape(rows, cols)
            if sink is not None:
                sink(row0, col0, tile)
            if progress is not None:
                done = row0 * width + (col0 + cols) * rows
                rate = done / max(time.perf_counter() - started, 1e-9) / 1e6
                progress(f"synthesize, {rate:.3g} Mpx/s", done / (height * width))
    return image


def _default_backend():
    import mitsuba as mi

    variant = mi.variant() or ""
    if variant.startswith("cuda"):
        return dr.JitBackend.CUDA
    return dr.JitBackend.LLVM

