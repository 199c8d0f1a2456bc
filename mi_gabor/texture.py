"""Descriptor -> colour: T(X) = H[sum of the channel's layers], then PCA to RGB.

:class:`ProceduralTexture` packs a :class:`~mi_gabor.descriptor.Descriptor` into Dr.Jit
arrays once and evaluates it at any points of texture space (in example pixels), in 2D
(``uv``), 3D (``solid``) or 4D (``solid_time``). Each channel is a sum of layers, one
per kind of noise it holds (:mod:`mi_gabor.kinds`: Gabor noises, the sampled-frequency
noise, cosine waves), mapped through the channel's H; the channels then go through the
colour transform. This module composes them and knows nothing of any kind. The Mitsuba
plugin, ``mi-gabor synth``, the analysis's weight refinement and the benchmarks all go
through it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import drjit as dr
import numpy as np

from . import filtering as _filtering
from . import noise as _noise
from .descriptor import HISTOGRAM_BINS, Descriptor
from .errors import MiGaborError
from .kinds import EvalOptions, Layer, channel_layers
from .kinds import jit_module as _jit_module
from .kinds import opaque as _opaque
from .kinds.gabor import GaborLayer

DOMAINS = {"uv": 2, "solid": 3, "solid_time": 4}

STAGES = ("noise", "channels", "rgb")
#: Texture filtering: ``gabor`` filters each noise by the pixel footprint, ``none``
#: point-samples (the behaviour before filtering existed).
FILTERS = ("gabor", "none")
#: Standard deviation of the Gaussian pixel footprint, in pixels (that of Mitsuba's
#: default ``gaussian`` reconstruction filter).
PIXEL_STD = 0.5


@dataclass
class _ChannelPack:
    """One channel packed for one backend: its layers and its H."""

    layers: list[Layer]
    hist_values: Any  # Float[128]
    hist_range: Any  # Float[2]

    @property
    def gabor(self) -> GaborLayer:
        """The channel's Gabor-noise layer (always its first, possibly empty)."""
        return self.layers[0]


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
    Arrays are created per Dr.Jit backend on first use and kept; they are opaque, so
    :meth:`set_weights` and in-place changes through ``mi.traverse`` (then
    :meth:`refresh`) change values without recompiling.
    """

    def __init__(self, descriptor: Descriptor, seed: int | None = None, depth_axis: str = "x"):
        if depth_axis not in ("x", "y"):
            raise MiGaborError(f"depth_axis must be 'x' or 'y', got {depth_axis!r}.")
        if seed is not None and not (0 <= int(seed) < 2**32):
            raise MiGaborError(f"seed must be in [0, 2^32), got {seed}.")
        self.descriptor = descriptor
        self.seed = int(descriptor.seed if seed is None else seed)
        self.options = EvalOptions(depth_axis=depth_axis)
        self._packed: dict[Any, list[_ChannelPack]] = {}
        self._color: dict[Any, tuple[Any, Any]] = {}
        self._prefilter: dict[Any, list[tuple[Any, Any]]] = {}

    @property
    def depth_axis(self) -> str:
        return self.options.depth_axis

    @property
    def filter_radius(self) -> float:
        """Largest truncation radius of a filtered kernel, in unfiltered radii (1: the
        unfiltered radius; see :func:`mi_gabor.filtering.reach`)."""
        return self.options.filter_radius

    @filter_radius.setter
    def filter_radius(self, value: float) -> None:
        self.options.filter_radius = float(value)

    @property
    def unroll_rows(self) -> bool:
        """Unroll the point-sampled noises' rows of sub-cells (where
        :data:`mi_gabor.noise.UNROLL_ROWS_IMPULSES` allows): a faster kernel that takes
        longer to compile. :func:`synthesize` turns it off for small grids."""
        return self.options.unroll_rows

    @unroll_rows.setter
    def unroll_rows(self, value: bool) -> None:
        self.options.unroll_rows = bool(value)

    # ------------------------------------------------------------------ packing

    def _noise_seed(self, channel: int, k: int) -> int:
        # Distinct, well-mixed seeds per (texture seed, channel, slot k); computed in
        # Python so they are identical on every backend (slots: mi_gabor.kinds.SEED_SLOTS).
        mix = _noise.hash_u32_int
        return mix(self.seed ^ mix(0x9E3779B9 * (channel * 4096 + k + 1)))

    def _arrays(self, backend: Any) -> list[_ChannelPack]:
        if backend not in self._packed:
            self._packed[backend] = self._pack(_jit_module(backend))
        return self._packed[backend]

    def _pack(self, m: Any) -> list[_ChannelPack]:
        out = []
        for ci, ch in enumerate(self.descriptor.channels):
            layers = channel_layers(ch, lambda k, ci=ci: self._noise_seed(ci, k), m,
                                    self.options)
            out.append(_ChannelPack(layers, _opaque(m.Float, ch.histogram.values, np.float32),
                                    _opaque(m.Float, ch.histogram.input_range, np.float32)))
        return out

    def _color_arrays(self, backend: Any):
        if backend not in self._color:
            m = _jit_module(backend)
            mean = _opaque(m.Float, self.descriptor.color.mean, np.float32)
            basis = _opaque(m.Float, self.descriptor.color.matrix().ravel(), np.float32)
            self._color[backend] = (mean, basis)
        return self._color[backend]

    def layers(self, backend: Any = None) -> list[list[Layer]]:
        """Per channel, its packed layers for a backend (default LLVM)."""
        return [c.layers for c in self._arrays(dr.JitBackend.LLVM if backend is None
                                               else backend)]

    def parameter_arrays(self, backend: Any = None) -> list[GaborLayer]:
        """Per channel, its Gabor-noise layer for a backend (default LLVM): the arrays
        that ``traverse`` exposes and AD differentiates."""
        return [c.gabor for c in self._arrays(dr.JitBackend.LLVM if backend is None
                                              else backend)]

    def parameters(self, backend: Any = None) -> list[dict[str, Any]]:
        """Per channel, its layers' differentiable arrays by name
        (:meth:`mi_gabor.kinds.base.Layer.parameters`): the Gabor noises' as they are
        (``weight``, ``frequency``), another layer's as ``<kind>.<name>``, or
        ``<kind><i>.<name>`` where the channel has several layers of the kind."""
        out = []
        for layers in self.layers(backend):
            params: dict[str, Any] = dict(layers[0].parameters())
            kinds = [layer.kind for layer in layers[1:]]
            for i, layer in enumerate(layers[1:]):
                prefix = layer.kind if kinds.count(layer.kind) == 1 else (
                    f"{layer.kind}{kinds[:i].count(layer.kind)}")
                params.update({f"{prefix}.{k}": v for k, v in layer.parameters().items()})
            out.append(params)
        return out

    # ------------------------------------------------------------------ evaluation

    def noise_sum(
        self, X: Sequence[Any], footprint: Any = None, active: Any = True,
        gradient: bool = False,
    ) -> list[Any]:
        """Per channel, the sum of its layers (before H).

        Parameters
        ----------
        X : sequence of Float, length 2, 3 or 4
            Texture-space points in example pixels: (x, y[, z[, t]]).
        footprint : sequence of sequences of Float, optional
            Axes ``f_j`` of a Gaussian pixel footprint per point, in example pixels:
            covariance ``sum_j f_j f_j^T`` over the spatial axes (each ``f_j`` has
            ``len(X)`` components; a time component is ignored). Every layer is
            filtered by it (:mod:`mi_gabor.filtering`). ``None``: point evaluation, bit
            for bit as without filtering.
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
        backend = dr.backend_v(X[0])
        if footprint is not None:
            footprint = [list(f) for f in footprint]
            if any(len(f) != dim for f in footprint):
                raise MiGaborError(f"footprint axes must have {dim} components like the points.")
        out, removed, evaluated = [], [], Float(0.0)
        packs = self._arrays(backend)
        for pack in packs:
            total = dr.zeros(Float, dr.width(X[0]))
            removed_var = Float(0.0)
            grad = [dr.zeros(Float, dr.width(X[0])) for _ in range(dim)]
            for layer in pack.layers:
                if footprint is not None:
                    total, removed_var, evaluated = layer.filtered(
                        X, footprint, active, total, removed_var, evaluated)
                elif grads is not None:
                    total, grad = layer.gradient(X, active, total, grad)
                else:
                    total = layer.point(X, active, total)
            out.append(total)
            if grads is not None:
                grads.append(grad)
            removed.append(dr.sqrt(dr.maximum(removed_var, 0.0)))
        if footprint is None:
            n = sum(layer.noises_per_lookup() for pack in packs for layer in pack.layers)
            return out, None, Float(float(n))
        return out, removed, evaluated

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
        for v, s, (packed, affine) in zip(sums, removed, self.prefilter_tables(backend)):
            UInt32 = dr.uint32_array_t(type(v))
            lo, v_scale, s_scale = (dr.gather(type(v), affine, UInt32(i)) for i in range(3))
            m, m2 = _filtering.table_lookup(packed, 2, v, s, lo, v_scale, s_scale,
                                            HISTOGRAM_BINS, _filtering.PREFILTER_STDS)
            means.append(m)
            variances.append(dr.maximum(m2 - m * m, 0.0))
        return means, variances

    def prepare_filtering(self, backend: Any = None, dims: Sequence[int] = (2, 3, 4)) -> None:
        """Build the prefiltered-H and sRGB tables of a backend now (default LLVM), and
        what each layer builds on first use for points of ``dims`` coordinates; call it
        before filtered evaluations are traced inside a symbolic loop or a virtual call,
        where new arrays cannot be created."""
        backend = dr.JitBackend.LLVM if backend is None else backend
        self.prefilter_tables(backend)
        _filtering.srgb_table(backend)
        for pack in self._arrays(backend):
            for layer in pack.layers:
                layer.prepare(dims)

    def prefilter_tables(self, backend: Any) -> list[tuple[Any, Any]]:
        """Per channel, the prefiltered H of a backend: ``E[H]`` and ``E[H^2]`` packed by
        :func:`~mi_gabor.filtering.pack_corners`, and ``(lo, v_scale, s_scale)`` of
        :func:`~mi_gabor.filtering.table_lookup` (opaque Float arrays)."""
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
    def _histogram(v: Any, arr: _ChannelPack) -> Any:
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
    def _histogram_slope(v: Any, arr: _ChannelPack) -> Any:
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
        """Re-read what the layers derive from their parameters after those were changed
        in place (e.g. through ``mi.traverse``); the next evaluation traces accordingly."""
        for packs in self._packed.values():
            for pack in packs:
                for layer in pack.layers:
                    layer.refresh()

    def set_weights(self, channel: int, weights: Sequence[float], backend: Any = None) -> None:
        """Replace one channel's Gabor-noise weights (no recompilation)."""
        layer = self._arrays(dr.JitBackend.LLVM if backend is None else backend)[channel].gabor
        if len(weights) != layer.n_noises:
            raise MiGaborError(
                f"channel {channel} has {layer.n_noises} noises, got {len(weights)} weights."
            )
        layer.set_weights(weights)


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
    import sys

    # Not imported means no variant is active: no need to import Mitsuba to know it.
    mi = sys.modules.get("mitsuba")
    variant = (mi.variant() or "") if mi is not None else ""
    if variant.startswith("cuda"):
        return dr.JitBackend.CUDA
    return dr.JitBackend.LLVM

