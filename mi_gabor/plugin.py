"""The Mitsuba 3 texture plugin ``gabor_noise``.

``import mi_gabor; mi_gabor.register()`` makes the type known to the active variant and
to every variant set later. The class is defined inside :func:`_make_class` because a
Python plugin must subclass the *current* variant's ``mi.Texture``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import drjit as dr
import numpy as np

from .color import luminance, srgb_to_linear
from .descriptor import Descriptor
from .errors import MiGaborError
from .filtering import prefiltered_srgb_to_linear
from .texture import DOMAINS, FILTERS, ProceduralTexture, _jit_module, synthesize

PLUGIN = "gabor_noise"

_DOC = """
Procedural Gabor-noise texture (:monosp:`gabor_noise`)
-------------------------------------------------------

.. pluginparameters::

 * - filename
   - |string|
   - Descriptor file (JSON, from ``mi-gabor analyze``). Required. Relative paths are
     resolved like Mitsuba's own: from the scene file's folder first.
 * - domain
   - |string|
   - ``uv`` (default: the infinite plane of texture coordinates), ``solid`` (3D, from
     the shading point's position) or ``solid_time`` (4D: position and time).
 * - to_uv
   - |transform|
   - ``uv`` domain: transform of the texture coordinates, as in ``bitmap``; with the
     identity, uv in [0, 1]^2 covers one example. Default: identity.
 * - to_world
   - |transform|
   - Solid domains: placement of the texture in the scene. One local unit covers one
     example width. Default: identity.
 * - seed
   - |int|
   - Random realisation; default: the descriptor's seed.
 * - raw
   - |bool|
   - As ``bitmap``: ``false`` (default) linearises the example's sRGB-encoded values, so
     a gabor_noise and a bitmap of its synthesized image render alike; ``true`` returns
     them as they are.
 * - time_scale
   - |float|
   - ``solid_time``: example widths of noise travelled per unit of time. Default: 1.
 * - depth_axis
   - |string|
   - Solid domains: image axis (``x`` or ``y``) whose scale the extra dimensions take.
     Default: ``x``.

 * - filter
   - |string|
   - ``gabor`` (default): every noise is filtered by the lookup's pixel footprint
     (LLDD09: the Gabor kernel convolved with a Gaussian footprint, cosines attenuated,
     noises the footprint averages away not evaluated, H prefiltered), so distant
     texture neither aliases nor costs full price. ``none``: point evaluation.
     The footprint comes from the ray differentials of the primary hit
     (``si.duv_dx``, ``si.duv_dy``; for the solid domains ``dp_du duv + dp_dv duv`` in
     3D). Mitsuba's shipped integrators do not fill them (they stay zero): use the
     integrator ``path_footprint`` of this package (``path`` that keeps camera-ray
     differentials; same estimator and, unfiltered, the same image). Where no footprint
     is known (other integrators, deeper bounces, scalar variants) the texture is
     evaluated unfiltered, exactly as with ``none``. Sampled-spectrum channels
     (``analyze --method sampled``) filter each impulse's kernel with its own carrier.
     A lines layer (``lines``, format 4) filters its field's noises, then takes the
     footprint's mean model ``E[P(g_f + s Z)]`` of its profile, ``s^2`` the field's
     variance the footprint removed (mean and total variance right; 15-30 % more of
     the variance goes to the prefiltered H than an exact average would, at footprints
     of 0.7-4 pixels).
 * - filter_width
   - |float|
   - Standard deviation of the Gaussian footprint per ray-differential step (a pixel
     at 1 spp; Mitsuba scales differentials by 1/sqrt(spp), which is also the right
     rule across sample counts: the best width per step was the same at 1, 4 and 16
     spp). Default: 0.4, narrower than the ``gaussian`` reconstruction filter's 0.5:
     each pixel is the weighted mean of several jittered samples that the splat blurs
     again, so a narrower prefilter loses less detail than it adds jitter. Measured
     (``mi-gabor bench --filtering``, texture only, far half, 1 spp, against 256 spp):
     0.4 gives 0.95 of 0.5's error on the plane (0.99 on the solid), 0.6 gives 1.08x,
     1.0 gives 1.41x; 0.3 gives 0.96.
 * - filter_radius
   - |float|
   - Largest truncation radius of a filtered kernel, in unfiltered kernel radii (>= 1).
     A footprint widens each kernel; cut at the cells around its unfiltered radius it
     misses impulses, and the filtered value is then not the footprint's average where
     the footprint exceeds the kernel. Up to this radius more cells are visited, until 1 %
     of the widened kernel's energy is left beyond. ``mi-gabor bench --filtering``'s
     1-spp texture error on the plane, as a fraction of unfiltered: 0.42 at 1, 0.37 at
     2, 0.34 at 4 (an exact prefilter would leave 0.29); 2 costs about 1.2-1.6x the
     16-spp render time. Default: 1 (fastest).

Exposed parameters (``mi.traverse``): ``to_uv`` (``uv`` domain, as ``bitmap``'s; not
differentiable), ``channel<i>.weight`` and ``channel<i>.frequency`` (differentiable), one
value per noise of the channel's sum (a sampled-spectrum channel's table is not exposed:
its arrays are empty, or hold only its other noises), and ``channel<i>.lines.weight``
(``lines<j>.weight`` where a channel has several) per lines layer, its ``w``
(differentiable; its field and profile are not exposed). Derivatives flow to those
parameters, filtered or not; derivatives with respect to the footprint itself (the ray
differentials) are not supported (the filtered envelope's exponentials are bit-level
polynomials; autodiff through them is not the footprint's derivative).

``eval_1_grad`` (``bumpmap``) is the closed-form uv gradient of ``eval_1``, computed in the
same loops as the value (about 1.3x the cost of ``eval_1``; ``mi-gabor bench --plugin``),
of the point evaluation (no footprint filtering). A lines layer's gradient is
``w P'(g) g'`` with ``P'`` the slope of the profile's linear segment at ``g``: the
profile is piecewise linear, so at its 64 nodes (a set of measure zero) the derivative is
not defined and the segment above is used; outside its input range it is 0.
``spectral_resolution()`` is 0 (an RGB texture, not a sampled spectrum).
"""

#: Default ``filter_width``: footprint standard deviation per ray-differential step.
#: Chosen by measurement (see the parameter table), not equal to the reconstruction
#: filter's 0.5 (``texture.PIXEL_STD``, which ``synthesize(zoom=...)`` keeps: a
#: synthesized image has no jittered samples to average).
FOOTPRINT_STD = 0.4

_PARAMS = ("filename", "domain", "to_uv", "to_world", "seed", "raw", "time_scale", "depth_axis",
           "filter", "filter_width", "filter_radius")

_callback_installed = False


def _fail(param: str, problem: str) -> MiGaborError:
    return MiGaborError(f"{PLUGIN}: parameter '{param}' {problem}")


def _read_props(props: Any) -> dict[str, Any]:
    """Validate the XML parameters; every problem names the plugin and the parameter."""
    import mitsuba as mi

    if "filename" not in props:
        raise _fail("filename", "is required (a descriptor JSON file).")
    filename = props.get("filename")
    if not isinstance(filename, str):
        raise _fail("filename", "must be a string.")
    resolved = Path(str(mi.file_resolver().resolve(filename)))
    try:
        descriptor = Descriptor.load(resolved)
    except MiGaborError as e:
        raise _fail("filename", f"is not usable: {e}") from e
    domain = props.get("domain", "uv")
    if domain not in DOMAINS:
        raise _fail("domain", f"must be one of {', '.join(DOMAINS)}, got '{domain}'.")
    seed = props.get("seed", descriptor.seed)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**32:
        raise _fail("seed", f"must be an integer in [0, 2^32), got {seed!r}.")
    raw = props.get("raw", False)
    if not isinstance(raw, bool):
        raise _fail("raw", "must be a boolean.")
    time_scale = props.get("time_scale", 1.0)
    numeric = isinstance(time_scale, (int, float)) and not isinstance(time_scale, bool)
    if not numeric or not math.isfinite(time_scale):
        raise _fail("time_scale", f"must be a finite number, got {time_scale!r}.")
    depth_axis = props.get("depth_axis", "x")
    if depth_axis not in ("x", "y"):
        raise _fail("depth_axis", f"must be 'x' or 'y', got '{depth_axis}'.")
    filt = props.get("filter", "gabor")
    if filt not in FILTERS:
        raise _fail("filter", f"must be one of {', '.join(FILTERS)}, got '{filt}'.")
    filter_width = props.get("filter_width", FOOTPRINT_STD)
    numeric = isinstance(filter_width, (int, float)) and not isinstance(filter_width, bool)
    if not numeric or not (math.isfinite(filter_width) and filter_width > 0):
        raise _fail("filter_width", f"must be a positive number, got {filter_width!r}.")
    filter_radius = props.get("filter_radius", 1.0)
    numeric = isinstance(filter_radius, (int, float)) and not isinstance(filter_radius, bool)
    if not numeric or not (math.isfinite(filter_radius) and 1.0 <= filter_radius <= 4.0):
        raise _fail("filter_radius", f"must be a number in [1, 4], got {filter_radius!r}.")
    to_uv = props.get("to_uv", None)
    to_world = props.get("to_world", None)
    if to_uv is not None and domain != "uv":
        raise _fail("to_uv", f"applies to domain 'uv' only, this texture is '{domain}'.")
    if to_world is not None and domain == "uv":
        raise _fail("to_world", "applies to the solid domains only; use to_uv for 'uv'.")
    return {
        "filename": filename,
        "path": resolved,
        "descriptor": descriptor,
        "domain": domain,
        "seed": int(seed),
        "raw": raw,
        "time_scale": float(time_scale),
        "depth_axis": depth_axis,
        "filter": filt,
        "filter_width": float(filter_width),
        "filter_radius": float(filter_radius),
        "to_uv": None if to_uv is None else np.array(to_uv.matrix, dtype=np.float64),
        "to_world": None if to_world is None else np.array(to_world.matrix, dtype=np.float64),
    }


def _srgb_to_linear(c: Any) -> Any:
    return dr.srgb_to_linear(dr.clip(c, 0.0, 1.0))


def _make_class():
    import mitsuba as mi

    class GaborNoiseTexture(mi.Texture):
        __doc__ = _DOC

        def __init__(self, props: mi.Properties) -> None:
            mi.Texture.__init__(self, props)
            if mi.is_spectral:
                raise MiGaborError(
                    f"{PLUGIN}: spectral variants are not supported (variant "
                    f"'{mi.variant()}'); use an RGB or mono variant."
                )
            cfg = _read_props(props)
            self.cfg = cfg
            self.descriptor: Descriptor = cfg["descriptor"]
            self.tex = ProceduralTexture(self.descriptor, cfg["seed"], cfg["depth_axis"])
            self.tex.filter_radius = cfg["filter_radius"]
            ex = self.descriptor.example
            self._extent = (float(ex.width), float(ex.height))
            # Work arrays live on a JIT backend even in scalar variants (values identical).
            cuda = mi.variant().startswith("cuda")
            self._jit = dr.JitBackend.CUDA if cuda else dr.JitBackend.LLVM
            # to_uv as a 3x3 matrix of the 2D affine map (the 4x4 one's rows and columns
            # 0, 1, 3), kept as a JIT transform so that mi.traverse can update it.
            m4 = np.eye(4) if cfg["to_uv"] is None else cfg["to_uv"]
            m3 = m4[np.ix_((0, 1, 3), (0, 1, 3))]
            self._set_to_uv(m3)
            self._to_uv_param = None
            if dr.is_jit_v(mi.Float) and cfg["domain"] == "uv":
                self._to_uv_param = mi.Transform3f(mi.ScalarTransform3f(m3.tolist()))
            # Python floats: numpy scalars would try to convert symbolic Dr.Jit operands.
            self._from_world = (
                None if cfg["to_world"] is None else np.linalg.inv(cfg["to_world"]).tolist()
            )
            # Mean and max are computed on first request: rendering with a BSDF that never
            # asks (diffuse) skips their 256^2 evaluation and its kernel compile.
            self._stats: tuple[float, float] | None = None
            self._last = None  # (key, inputs, result) of the last evaluation
            if cfg["filter"] != "none":
                # Tables are built now: arrays made while Mitsuba records a symbolic loop
                # would be symbolic themselves.
                self.tex.prepare_filtering(self._jit, (DOMAINS[cfg["domain"]],))

        # -------------------------------------------------------------- helpers

        def _to_uv_text(self) -> str:
            if self.cfg["domain"] != "uv":
                return "(not used: solid domain)"
            if self._to_uv is None:
                return "identity"
            a, b, c, d, e, f = self._to_uv
            return f"[[{a:.4g}, {b:.4g}, {c:.4g}], [{d:.4g}, {e:.4g}, {f:.4g}]]"

        def _set_to_uv(self, m3: np.ndarray) -> None:
            m3 = np.asarray(m3, dtype=np.float64).reshape(3, 3)
            if np.array_equal(m3, np.eye(3)):
                self._to_uv = None  # identity: no arithmetic in the kernel
            else:
                self._to_uv = tuple(float(m3[i, j]) for i in (0, 1) for j in (0, 1, 2))
            self._uv_scale = max(float(np.linalg.norm(m3[:2, :2], 2)), 1e-12)  # stretch

        def _points(self, si: Any) -> list[Any]:
            """Texture-space points (example pixels) of the interactions, on the JIT backend."""
            m = _jit_module(self._jit)
            W, H = self._extent
            scalar = not dr.is_jit_v(mi.Float)
            domain = self.cfg["domain"]

            def jit(v: Any) -> Any:
                return m.Float(float(v)) if scalar else v

            if domain == "uv":
                u, v = jit(si.uv[0]), jit(si.uv[1])
                if self._to_uv is not None:
                    a, b, c, d, e, f = self._to_uv
                    u, v = a * u + b * v + c, d * u + e * v + f
                return [u * W, v * H]
            p = [jit(si.p[0]), jit(si.p[1]), jit(si.p[2])]
            if self._from_world is not None:
                A = self._from_world
                p = [A[i][0] * p[0] + A[i][1] * p[1] + A[i][2] * p[2] + A[i][3] for i in range(3)]
            X = [p[0] * W, p[1] * H, p[2] * W]
            if domain == "solid_time":
                X.append(jit(si.time) * (self.cfg["time_scale"] * W))
            return X

        def _footprint(self, si: Any) -> list[list[Any]] | None:
            """Footprint axes (example pixels) of the interactions, or None where the
            integrator gave no ray differentials: then evaluation is unfiltered."""
            if self.cfg["filter"] == "none" or not dr.is_jit_v(mi.Float):
                return None
            comps = [si.duv_dx[0], si.duv_dx[1], si.duv_dy[0], si.duv_dy[1]]
            # Shipped integrators leave the partials as literal zeros: known at trace time.
            if all(c.state == dr.VarState.Literal and c[0] == 0.0 for c in comps):
                return None
            W, H = self._extent
            k = self.cfg["filter_width"]
            domain = self.cfg["domain"]
            axes = []
            for d in (si.duv_dx, si.duv_dy):
                if domain == "uv":
                    du, dv = d[0], d[1]
                    if self._to_uv is not None:
                        a, b, _, c, e, _ = self._to_uv  # linear part only
                        du, dv = a * du + b * dv, c * du + e * dv
                    axes.append([k * W * du, k * H * dv])
                    continue
                dp = [si.dp_du[i] * d[0] + si.dp_dv[i] * d[1] for i in range(3)]
                if self._from_world is not None:
                    A = self._from_world
                    dp = [A[i][0] * dp[0] + A[i][1] * dp[1] + A[i][2] * dp[2] for i in range(3)]
                axis = [k * W * dp[0], k * H * dp[1], k * W * dp[2]]
                if domain == "solid_time":
                    axis.append(mi.Float(0.0))
                axes.append(axis)
            # Grazing silhouettes can make the partials non-finite: no footprint there.
            return [[dr.select(dr.isfinite(c), c, 0.0) for c in axis] for axis in axes]

        def _cache_key(self, si: Any) -> tuple | None:
            # Dr.Jit variables are immutable, so the same variable indices mean the same
            # values. Mitsuba's BSDFs evaluate a texture twice at one interaction (in
            # eval_pdf and in sample, under different masks); the second call reuses the
            # first one's result, computed on every valid interaction. The cache holds
            # the inputs themselves, so their indices cannot be recycled meanwhile.
            if not dr.is_jit_v(mi.Float):
                return None
            src = (si.uv, si.t) if self.cfg["domain"] == "uv" else (si.p, si.time, si.t)
            if self.cfg["filter"] != "none":
                src = (*src, si.duv_dx, si.duv_dy)
            key = []
            for v in src:
                for c in (v if dr.depth_v(v) > 1 else (v,)):
                    idx = getattr(c, "index", None)
                    if not idx:
                        return None
                    key.append(idx)
            return tuple(key), src

        def _linear_rgb(self, si: Any, active: Any = True) -> list[Any]:
            if not dr.is_jit_v(mi.Float):
                active = True
            else:
                # Evaluate every valid interaction (not only the caller's lanes), so that
                # the next call at the same interaction, under another mask, can reuse it.
                active = si.is_valid() | active
            cache = self._cache_key(si)
            if cache is not None and self._last is not None and self._last[0] == cache[0]:
                return self._last[2]
            rgb = self._compute_rgb(si, active)
            self._last = None if cache is None else (cache[0], cache[1], rgb)
            return rgb

        def _compute_rgb(self, si: Any, active: Any) -> list[Any]:
            rgb, var = self.tex.rgb_moments(self._points(si), self._footprint(si), active)
            if not self.cfg["raw"]:
                if var is None:
                    rgb = [_srgb_to_linear(c) for c in rgb]
                else:  # decoding is convex: decode what the footprint averages
                    rgb = [prefiltered_srgb_to_linear(c, dr.sqrt(v)) for c, v in zip(rgb, var)]
            else:
                rgb = [dr.maximum(c, 0.0) for c in rgb]
            if not dr.is_jit_v(mi.Float):
                dr.eval(rgb)
                rgb = [float(c[0]) for c in rgb]
            return rgb

        def noises_evaluated(self, si: Any, active: Any = True) -> Any:
            """Per interaction, the number of noises a lookup evaluates (all channels;
            all of them without a footprint). For benchmarks."""
            _, _, n = self.tex.filtered_noise_sum(self._points(si), self._footprint(si), active)
            return dr.select(active, n, 0.0)

        def _statistics(self) -> tuple[float, float]:
            if self._stats is None:
                self._stats = self._measure_statistics()
            return self._stats

        def _measure_statistics(self) -> tuple[float, float]:
            # Mean and max luminance over a patch of many example sizes: the texture is
            # stationary, so this estimates the mean over the infinite plane.
            W, H = self._extent
            img = synthesize(self.tex, 256, 256, zoom=256.0 / (8 * max(W, H)), backend=self._jit,
                             filter="none")
            img = np.clip(img.astype(np.float64), 0.0, None)
            if not self.cfg["raw"]:
                img = srgb_to_linear(img)
            lum = luminance(img)
            return float(lum.mean()), float(lum.max())

        # -------------------------------------------------------------- Texture API

        def eval(self, si: Any, active: Any = True) -> Any:
            r, g, b = self._linear_rgb(si, active)
            if mi.is_monochromatic:
                return mi.UnpolarizedSpectrum(mi.luminance(mi.Color3f(r, g, b)))
            return mi.Color3f(r, g, b)

        def eval_1(self, si: Any, active: Any = True) -> Any:
            r, g, b = self._linear_rgb(si, active)
            return mi.luminance(mi.Color3f(r, g, b))

        def eval_3(self, si: Any, active: Any = True) -> Any:
            r, g, b = self._linear_rgb(si, active)
            return mi.Color3f(r, g, b)

        def eval_1_grad(self, si: Any, active: Any = True) -> Any:
            # Closed form (the kernel's derivative, accumulated in the same loops as its
            # value), chained through H, the colour basis, the sRGB curve, the luminance
            # and to_uv. Solid textures do not depend on uv: their uv gradient is zero.
            if self.cfg["domain"] != "uv":
                return dr.zeros(mi.Vector2f, dr.width(si.uv))
            if not dr.is_jit_v(mi.Float):
                active = True
            X = self._points(si)
            rgb, d_rgb = self.tex.rgb_gradient(X, active=active)
            lum_w = (0.212671, 0.715160, 0.072169)  # mi.luminance's weights
            dL = [0.0, 0.0]  # d luminance / d X
            for w, c, g in zip(lum_w, rgb, d_rgb):
                if self.cfg["raw"]:
                    slope = dr.select(c > 0.0, 1.0, 0.0)
                else:  # derivative of srgb_to_linear(clip(c, 0, 1))
                    cc = dr.clip(c, 0.0, 1.0)
                    curve = 2.4 / 1.055 * dr.power((cc + 0.055) / 1.055, 1.4)
                    slope = dr.select(cc <= 0.04045, 1.0 / 12.92, curve)
                    slope = dr.select((c > 0.0) & (c < 1.0), slope, 0.0)
                dL = [dr.fma(w * slope, gi, acc) for gi, acc in zip(g, dL)]
            # X = (W u', H v') with (u', v') = A (u, v) + b
            W, H = self._extent
            a, b, _, d, e, _ = self._to_uv or (1.0, 0.0, 0.0, 0.0, 1.0, 0.0)
            du = W * a * dL[0] + H * d * dL[1]
            dv = W * b * dL[0] + H * e * dL[1]
            if not dr.is_jit_v(mi.Float):
                dr.eval(du, dv)
                du, dv = float(du[0]), float(dv[0])
            return mi.Vector2f(du, dv)

        def mean(self) -> float:
            return self._statistics()[0]

        def max(self) -> float:
            return self._statistics()[1]

        def is_spatially_varying(self) -> bool:
            return True

        def spectral_resolution(self) -> float:
            # An RGB function of position: no discretised spectrum, like ``uniform``.
            return 0.0

        def wavelength_range(self) -> Any:
            return mi.ScalarVector2f(mi.MI_CIE_MIN, mi.MI_CIE_MAX)

        def traverse(self, callback: Any) -> None:
            if self._jit == dr.JitBackend.LLVM and not dr.is_jit_v(mi.Float):
                return  # scalar variants have no differentiable parameters
            if self._to_uv_param is not None:  # as bitmap's to_uv
                callback.put("to_uv", self._to_uv_param, mi.ParamFlags.NonDifferentiable)
            for i, params in enumerate(self.tex.parameters(self._jit)):
                for name, value in params.items():
                    callback.put(f"channel{i}.{name}", value, mi.ParamFlags.Differentiable)

        def parameters_changed(self, keys: Any = None) -> None:
            # The packed arrays were updated in place; only the statistics depend on them
            # (not on to_uv: the texture is stationary).
            self._last = None
            if self._to_uv_param is not None and (not keys or "to_uv" in keys):
                self._set_to_uv(np.array(self._to_uv_param.matrix)[..., 0])
            if not keys or any(k != "to_uv" for k in keys):
                self.tex.refresh()
                self._stats = None

        def to_string(self) -> str:
            d = self.descriptor
            per_channel = "; ".join(
                ", ".join(layer.describe() for layer in layers)
                for layers in self.tex.layers(self._jit))
            return (
                f"GaborNoiseTexture[\n"
                f"  filename = \"{self.cfg['filename']}\",\n"
                f"  domain = {self.cfg['domain']},\n"
                f"  example = {d.example.width}x{d.example.height}x{d.example.channels}"
                f" \"{d.example.name}\",\n"
                f"  layers per channel = {per_channel},\n"
                f"  seed = {self.tex.seed},\n"
                f"  raw = {self.cfg['raw']},\n"
                f"  to_uv = {self._to_uv_text()},\n"
                f"  filter = {self.cfg['filter']} (width {self.cfg['filter_width']:g}, "
                f"radius {self.cfg['filter_radius']:g}),\n"
                f"  mean = {self._statistics()[0]:.6g},\n"
                f"  bytes = {d.nbytes()['total']}\n"
                f"]"
            )

    return GaborNoiseTexture


def _register_current() -> None:
    import mitsuba as mi

    variant = mi.variant()
    if variant is None:
        return
    cls = _make_class()
    mi.register_texture(PLUGIN, lambda props: cls(props))
    from .integrator import register_current as _register_integrator

    _register_integrator()


def register(variant: str | None = None) -> None:
    """Register the ``gabor_noise`` texture for the active variant and all later ones.

    Parameters
    ----------
    variant : str, optional
        Activate this variant first (default: keep the active one, or ``llvm_ad_rgb``).
    """
    global _callback_installed
    import mitsuba as mi

    from .variant import ensure_variant

    ensure_variant(variant)
    _register_current()
    if not _callback_installed:
        mi.detail.add_variant_callback(lambda old, new: _register_current())
        _callback_installed = True
