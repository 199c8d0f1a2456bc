"""``mi-gabor bench --filtering``: what footprint filtering buys on the bundled scenes.

For ``scenes/plane.xml`` and ``scenes/solid.xml`` seen from afar it renders a reference
(point-sampled texture, ``path``, many spp), then at 1 spp the scene unfiltered
(``path``, ``filter=none``: the behaviour before filtering) and filtered
(``path_footprint``, ``filter=gabor``), and compares the far half of the textured pixels
in linear RGB. Times are CPU-seconds (``time.process_time``, min of alternated repeats)
of 16-spp renders, filtered and unfiltered side by side in one process; the unfiltered
render with ``path_footprint`` is timed too, to separate the integrator from the filter.
It prints figures and asserts nothing.

The error at 1 spp has three parts, measured apart on the scenes with sun and sky
(``decompose``): the lighting's (the sun-only runs show how much the sky's adds), the
texture's alone (``texture_only``: the primary hit's reflectance, no light, through the
same footprint), and under the texture's the floor that Mitsuba's 1-spp reconstruction
leaves even with an exact prefilter (``exact_prefilter_ratio``, at the plugin's default
footprint width, and ``exact_prefilter_ratio_by_width``; see :func:`exact_prefilter_floor`,
fed with a reference rendered at twice the film's resolution), and the far half split at
geometric edges (shape changes, grown by the splat's 2 px), where 1-spp aliasing is the
geometry's. ``emitters_all`` is the same scene rendered by ``path_footprint`` with
next-event estimation over every emitter (``far_rmse_ratio``, both sides so;
``far_rmse_ratio_over_path``, against the unfiltered ``path`` of the main keys).
"""

from __future__ import annotations

import json
import math
import time
from typing import Any

import numpy as np

from .. import scenes as bundled

#: The solid scene's camera is moved this many times farther from its target.
SOLID_AFAR = 4.0
#: ``filter_radius`` of the scenes' second filtered run.
WIDE_RADIUS = 2.0
#: ``filter_width`` before it was chosen by measurement (the reconstruction filter's).
LEGACY_WIDTH = 0.5
#: Footprint widths (film pixels) at which the exact-prefilter floor is reported.
FLOOR_WIDTHS = (0.3, 0.4, 0.5, 0.6, 0.8)


def _load(name: str, res: int, integrator: str, filt: str, sky: bool = True):
    """A bundled scene; ``sky=False`` leaves its constant emitter out (sun only), so that
    at 1 spp the only noise left is the texture's (see ``load_scene_without``)."""
    from ..render import load_scene, load_scene_without

    defines = {"res": str(res), "integrator": integrator, "filter": filt}
    path = bundled.scene(name)
    if sky:
        return load_scene(path, defines)
    return load_scene_without(path, "constant", defines)


def _far_sensor(scene: Any, factor: float):
    """The scene's sensor moved ``factor`` times farther from what it looks at."""
    import mitsuba as mi

    s = scene.sensors()[0]
    params = mi.traverse(s)
    to_world = np.array(params["to_world"].matrix, dtype=np.float64).reshape(4, 4)
    origin = to_world[:3, 3]
    forward = to_world[:3, 2]
    # Keep the point the camera looks at (the scene's centre of interest) in view.
    target = origin + forward * float(np.linalg.norm(origin))
    new_origin = target + factor * (origin - target)
    m = to_world.copy()
    m[:3, 3] = new_origin
    film = s.film()
    size = film.size()
    return mi.load_dict({
        "type": "perspective",
        "fov": float(params["x_fov"][0]),
        "to_world": mi.ScalarTransform4f(m.tolist()),
        "film": {"type": "hdrfilm", "width": int(size[0]), "height": int(size[1]),
                 "rfilter": {"type": "gaussian"}},
        "sampler": {"type": "independent", "sample_count": 1},
    })


def _render(scene: Any, sensor: Any, spp: int, seed: int, integrator: Any = None) -> np.ndarray:
    import mitsuba as mi

    return np.asarray(mi.render(scene, sensor=sensor, spp=spp, seed=seed,
                                integrator=integrator), dtype=np.float64)


def _reference(scene: Any, sensor: Any, spp: int, passes_spp: int = 16,
               integrator: Any = None) -> np.ndarray:
    # Passes of a few spp keep memory bounded at 512^2 x 256 spp.
    n = max(1, spp // passes_spp)
    acc = 0.0
    for p in range(n):
        acc = acc + _render(scene, sensor, passes_spp, seed=1000 + p, integrator=integrator)
    return acc / n


#: The texture term alone: an integrator that returns the diffuse reflectance of the
#: primary hit, seen through the same camera footprint as ``path_footprint``'s.
ALBEDO_INTEGRATOR = "albedo_footprint"


def _albedo_integrator() -> Any:
    """An instance of :data:`ALBEDO_INTEGRATOR` (registered on first use): no light, no
    bounce, so its 1-spp error is the texture's aliasing and reconstruction alone."""
    import drjit as dr
    import mitsuba as mi

    class AlbedoFootprint(mi.SamplingIntegrator):
        def __init__(self, props: Any) -> None:
            mi.SamplingIntegrator.__init__(self, props)
            props.get("max_depth", 1)  # the scenes' integrator block names it

        def sample(self, scene, sampler, ray, medium=None, active=True):
            si = scene.ray_intersect(mi.Ray3f(ray), ray_flags=mi.RayFlags.All,
                                     coherent=True, active=active)
            si.compute_uv_partials(ray)
            valid = si.is_valid() & active
            albedo = si.bsdf(ray).eval_diffuse_reflectance(si, valid)
            return dr.select(valid, albedo, 0.0), valid, []

        def aov_names(self) -> list[str]:
            return []

        def to_string(self) -> str:
            return "AlbedoFootprint[]"

    mi.register_integrator(ALBEDO_INTEGRATOR, lambda props: AlbedoFootprint(props))
    return mi.load_dict({"type": ALBEDO_INTEGRATOR})


def _gaussian_weight(x: np.ndarray, stddev: float = 0.5) -> np.ndarray:
    # Mitsuba's ``gaussian`` reconstruction filter: radius 4 stddev, shifted to 0 there.
    radius = 4.0 * stddev
    return np.maximum(np.exp(-x * x / (2 * stddev**2)) - np.exp(-radius**2 / (2 * stddev**2)),
                      0.0)


def exact_prefilter_floor(reference: np.ndarray, seed: int = 0, width: float = 0.5,
                          upsample: int = 1) -> np.ndarray:
    """A 1-spp render whose every sample would carry the exact prefiltered value.

    Each pixel gets one sample at a uniformly jittered position (Mitsuba's
    ``independent`` sampler), whose value is the texture seen through a Gaussian
    footprint of standard deviation ``width`` pixels there: ``reference``, rendered at
    ``upsample`` times the film's resolution (so already filtered by Mitsuba's
    Gaussian of 0.5 of its own pixels), is blurred up to ``width`` film pixels and
    interpolated bilinearly at the sample. Samples are splatted with Mitsuba's
    ``gaussian`` filter (stddev 0.5 px, radius 2 px) and each pixel divided by its
    weights. Its error against the reference is what remains with perfect texture
    filtering: the jitter and the second blur of Mitsuba's 1-spp reconstruction.

    With ``upsample`` 1 the bilinear interpolation between film pixels blurs the
    samples once more (a tent one pixel wide): on the plane that floor is 1.27x the
    one from a 2x reference (see :func:`reference_at_film`).

    Parameters
    ----------
    reference : ndarray, shape (upsample * H, upsample * W, C)
    width : float
        Footprint standard deviation in film pixels, at least ``0.5 / upsample``.
    upsample : int
        Resolution of ``reference`` in film pixels per axis.

    Returns
    -------
    ndarray, shape (H, W, C)
    """
    f = int(upsample)
    native = 0.5 / f
    if width < native - 1e-12:
        raise ValueError(f"width {width} is below the reference's own filter ({native} px)")
    reference = _gaussian_blur(reference, f * math.sqrt(max(width**2 - native**2, 0.0)))
    rng = np.random.default_rng(seed)
    big_h, big_w, c = reference.shape
    h, w = big_h // f, big_w // f
    ys = np.arange(h)[:, None] + rng.random((h, w))
    xs = np.arange(w)[None, :] + rng.random((h, w))
    # Bilinear interpolation between the reference's pixel centres (film position
    # (i + 0.5) / f), edges clamped.
    fy = np.clip(ys * f - 0.5, 0, big_h - 1)
    fx = np.clip(xs * f - 0.5, 0, big_w - 1)
    y0 = np.minimum(fy.astype(int), big_h - 2)
    x0 = np.minimum(fx.astype(int), big_w - 2)
    ty, tx = (fy - y0)[..., None], (fx - x0)[..., None]
    r = reference
    vals = ((r[y0, x0] * (1 - tx) + r[y0, x0 + 1] * tx) * (1 - ty)
            + (r[y0 + 1, x0] * (1 - tx) + r[y0 + 1, x0 + 1] * tx) * ty)
    num = np.zeros((h, w, c))
    den = np.zeros((h, w, 1))
    cy, cx = np.arange(h)[:, None] + 0.5, np.arange(w)[None, :] + 0.5
    for dy in range(-2, 3):
        for dx in range(-2, 3):
            # The sample of pixel (i + dy, j + dx) lands on pixel (i, j) (no wrap-around).
            sy = np.roll(ys, -dy, 0)
            sx = np.roll(xs, -dx, 1)
            sv = np.roll(np.roll(vals, -dy, 0), -dx, 1)
            wgt = _gaussian_weight(sy - cy) * _gaussian_weight(sx - cx)
            if dy:
                wgt[(slice(-dy, None) if dy > 0 else slice(None, -dy))] = 0.0
            if dx:
                wgt[:, (slice(-dx, None) if dx > 0 else slice(None, -dx))] = 0.0
            num += wgt[..., None] * sv
            den += wgt[..., None]
    return num / np.maximum(den, 1e-30)


def _gaussian_blur(img: np.ndarray, sigma: float, pad: int = 16) -> np.ndarray:
    """``img`` (H, W, C) convolved with a Gaussian of ``sigma`` pixels, exactly for a
    band-limited image (a product in the Fourier domain: a kernel sampled on the pixel
    grid loses most of its variance below a pixel), edges mirrored."""
    if sigma <= 0:
        return img
    p = np.pad(img, ((pad, pad), (pad, pad), (0, 0)), mode="reflect")
    fy = np.fft.fftfreq(p.shape[0])[:, None]
    fx = np.fft.rfftfreq(p.shape[1])[None, :]
    g = np.exp(-2.0 * math.pi**2 * sigma**2 * (fy**2 + fx**2))[..., None]
    out = np.fft.irfft2(np.fft.rfft2(p, axes=(0, 1)) * g, s=p.shape[:2], axes=(0, 1))
    return out[pad:-pad, pad:-pad]


def reference_at_film(reference: np.ndarray, upsample: int) -> np.ndarray:
    """A reference rendered at ``upsample`` times the film's resolution, as the film
    would show it: blurred to the film's 0.5-px Gaussian and interpolated at the film's
    pixel centres (for ``upsample`` 2, the mean of each 2x2 block)."""
    f = int(upsample)
    if f == 1:
        return reference
    r = _gaussian_blur(reference, f * math.sqrt(0.25 - (0.5 / f) ** 2))
    if f % 2:  # film centres fall on the reference's pixel centres
        return r[f // 2::f, f // 2::f]
    return 0.25 * (r[f // 2 - 1::f, f // 2 - 1::f] + r[f // 2::f, f // 2 - 1::f]
                   + r[f // 2 - 1::f, f // 2::f] + r[f // 2::f, f // 2::f])


def _edges(scene: Any, sensor: Any, grow: int = 2) -> np.ndarray:
    """Pixels within ``grow`` pixels (the splat's radius) of a change of shape or of a
    miss: there the image has geometric edges, aliased at 1 spp whatever the texture."""
    import drjit as dr
    import mitsuba as mi
    from scipy.ndimage import binary_dilation

    si, w, h = _primary_hits(scene, sensor)
    ids = np.where(np.asarray(si.is_valid()),
                   np.asarray(dr.reinterpret_array(mi.UInt32, si.shape)), 0).reshape(h, w)
    edge = np.zeros((h, w), dtype=bool)
    edge[1:] |= ids[1:] != ids[:-1]
    edge[:-1] |= ids[1:] != ids[:-1]
    edge[:, 1:] |= ids[:, 1:] != ids[:, :-1]
    edge[:, :-1] |= ids[:, 1:] != ids[:, :-1]
    return binary_dilation(edge, iterations=grow) if grow else edge


def _primary_hits(scene: Any, sensor: Any) -> tuple[Any, int, int]:
    """The primary hits through the pixel centres (row-major), and the film's width and
    height."""
    import drjit as dr
    import mitsuba as mi

    w, h = (int(v) for v in sensor.film().size())
    idx = dr.arange(mi.UInt32, w * h)
    pos = mi.Point2f((mi.Float(idx % w) + 0.5) / w, (mi.Float(idx // w) + 0.5) / h)
    ray, _ = sensor.sample_ray(0.0, 0.5, pos, mi.Point2f(0.5))
    return scene.ray_intersect(ray), w, h


def _geometry(scene: Any, sensor: Any) -> tuple[np.ndarray, np.ndarray]:
    """Per pixel: hit distance (inf on a miss) and world position of the primary hit,
    through the pixel centre."""
    si, w, h = _primary_hits(scene, sensor)
    t = np.where(np.asarray(si.is_valid()), np.asarray(si.t), np.inf).reshape(h, w)
    p = np.stack([np.asarray(si.p[i]) for i in range(3)], -1).reshape(h, w, 3)
    return t, p


def _lookup_noises(scene: Any, sensor: Any, spp: int, texture: Any) -> float:
    """Mean number of noises evaluated per primary lookup with the footprint of an
    ``spp`` render (ray differentials scaled by 1/sqrt(spp), as Mitsuba does)."""
    si, valid, _ = _footprint_hits(scene, sensor, spp)
    counts = np.asarray(texture.noises_evaluated(si, si.is_valid()))
    return float(counts[valid].mean()) if valid.any() else 0.0


def _footprint_hits(scene: Any, sensor: Any, spp: int) -> tuple[Any, np.ndarray, np.ndarray]:
    """The primary hits through the pixel centres with the footprint of an ``spp`` render
    (ray differentials scaled by 1/sqrt(spp), as Mitsuba does): the interactions, and
    per pixel (row-major) whether it hit and the hit distance."""
    import drjit as dr
    import mitsuba as mi

    w, h = (int(v) for v in sensor.film().size())
    idx = dr.arange(mi.UInt32, w * h)
    pos = mi.Point2f((mi.Float(idx % w) + 0.5) / w, (mi.Float(idx // w) + 0.5) / h)
    ray, _ = sensor.sample_ray_differential(0.0, 0.5, pos, mi.Point2f(0.5))
    ray.scale_differential(1.0 / math.sqrt(spp))
    si = scene.ray_intersect(mi.Ray3f(ray), mi.RayFlags.All, True)
    si.compute_uv_partials(ray)
    valid = np.asarray(si.is_valid())
    return si, valid, np.where(valid, np.asarray(si.t), np.inf)


def lookup_cost_by_distance(scene: Any, sensor: Any, texture: Any, lookups: np.ndarray,
                            dist: np.ndarray, spp: int = 16, bands: int = 4,
                            repeats: int = 5, min_lookups: int = 1 << 20) -> dict[str, Any]:
    """CPU time and work of the texture's lookups by distance from the camera.

    The primary hits of ``lookups`` (a mask over the film's pixels, row-major; the
    footprint of an ``spp`` render) are split at their distance quantiles into ``bands``
    bands of equal counts, nearest first, and into the near and far halves (the median,
    as the bench's far half). Each band's lookups, in pixel order (SIMD packets hold
    neighbouring pixels, as in a render), are gathered into one array and evaluated by
    ``texture.eval`` alone, in its own kernel, repeated to at least ``min_lookups``
    lookups; CPU-seconds are the fastest of ``repeats``, the bands alternated, each time
    on a fresh copy of the interactions (so that the plugin's per-interaction cache
    cannot answer). Per band: CPU nanoseconds
    per lookup, noises evaluated per lookup, and impulse-point pairs per lookup (noises
    evaluated times the pairs of one noise's block, :func:`mi_gabor.noise.pairs_per_lookup`,
    exact where every noise has the same impulse count and ``filter_radius`` is 1; else
    the mean over the descriptor's noises).
    """
    import drjit as dr
    import mitsuba as mi

    from ..noise import pairs_per_lookup

    si, valid, _ = _footprint_hits(scene, sensor, spp)
    pixels = np.flatnonzero(lookups.ravel() & valid)
    d = dist.ravel()[pixels]
    edges = np.quantile(d, np.linspace(0.0, 1.0, bands + 1))
    median = float(np.median(d))
    groups: dict[str, np.ndarray] = {}
    for b in range(bands):
        upper = d <= edges[b + 1] if b == bands - 1 else d < edges[b + 1]
        groups[f"band{b}"] = pixels[(d >= edges[b]) & upper]
    groups["near"] = pixels[d < median]
    groups["far"] = pixels[d >= median]
    descriptor = texture.tex.descriptor
    dim = 2 if texture.cfg["domain"] == "uv" else 3
    pairs = [pairs_per_lookup(n.impulses_per_cell, dim) for c in descriptor.channels
             for n in c.noises]
    pairs_per_noise = float(np.mean(pairs)) if pairs else 0.0

    def gathered(ix: np.ndarray, tiles: int = 1) -> Any:
        sub = dr.gather(type(si), si, mi.UInt32(np.tile(ix, tiles).astype(np.uint32)))
        dr.eval(sub)
        return sub

    # Each timing evaluates a band's lookups repeated to about ``min_lookups`` (in pixel
    # order each time): tens of milliseconds, well above the launch overheads.
    tiles = {k: max(1, -(-min_lookups // max(ix.size, 1))) for k, ix in groups.items()}

    times: dict[str, list[float]] = {k: [] for k in groups}
    for k, ix in groups.items():  # compile, and allocate each size once, untimed
        dr.eval(texture.eval(gathered(ix, tiles[k]), True))
        dr.sync_thread()
    for r in range(repeats):
        for k in (list(groups) if r % 2 == 0 else list(groups)[::-1]):
            sub = gathered(groups[k], tiles[k])
            t0 = time.process_time()
            dr.eval(texture.eval(sub, True))
            dr.sync_thread()  # the LLVM backend returns before its threads are done
            times[k].append((time.process_time() - t0) / tiles[k])
    out: dict[str, Any] = {"spp_footprint": spp, "bands": []}
    for k, ix in groups.items():
        sub = gathered(ix)
        noises = float(np.mean(np.asarray(texture.noises_evaluated(sub, True))))
        row = {
            "distance": [float(d[np.isin(pixels, ix)].min()), float(d[np.isin(pixels, ix)].max())],
            "lookups": int(ix.size),
            "cpu_ns_per_lookup": 1e9 * min(times[k]) / ix.size,
            "noises_per_lookup": noises,
            "pairs_per_lookup": noises * pairs_per_noise,
        }
        if k.startswith("band"):
            out["bands"].append(row)
        else:
            out[k] = row
    out["far_over_near_cpu"] = out["far"]["cpu_ns_per_lookup"] / out["near"]["cpu_ns_per_lookup"]
    return out


def _textures(scene: Any) -> list[Any]:
    import mitsuba as mi

    out = []
    props = mi.traverse(scene).properties
    for key, value in props.items():
        node = value[2]
        if key.endswith("channel0.weight") and hasattr(node, "noises_evaluated"):
            out.append(node)
    return out


def bench_scene(name: str, res: int = 512, ref_spp: int = 256, time_spp: int = 16,
                repeats: int = 3, afar: float = 1.0, sky: bool = True,
                decompose: bool = False) -> dict[str, Any]:
    """Figures of one bundled scene (see the module docstring); ``decompose`` adds the
    texture term alone (``texture_only``) and next-event estimation over every emitter
    (``emitters_all``)."""
    unf = _load(name, res, "path", "none", sky)
    fil = _load(name, res, "path_footprint", "gabor", sky)
    sensor = unf.sensors()[0] if afar == 1.0 else _far_sensor(unf, afar)
    dist, pos = _geometry(unf, sensor)
    # Textured pixels: every hit on the plane; on the solid scene, above the floor (y=0).
    textured = np.isfinite(dist)
    if name != "plane":
        textured &= pos[..., 1] > 1e-3
    far = textured & (dist >= np.median(dist[textured]))

    ref = _reference(unf, sensor, ref_spp)
    img_u = _render(unf, sensor, 1, seed=7)
    img_f = _render(fil, sensor, 1, seed=7)

    def rmse_to(img, reference):
        return float(np.sqrt(np.mean((img[far] - reference[far]) ** 2)))

    def rmse(img):
        return rmse_to(img, ref)

    # Warm the kernels up, then time 16-spp renders alternately (CPU-seconds, min).
    fnone = _load(name, res, "path_footprint", "none", sky)
    # The same filtered scene with kernels truncated up to twice farther (filter_radius).
    wide = _load(name, res, "path_footprint", "gabor", sky)
    for t in _textures(wide):
        t.cfg["filter_radius"] = t.tex.filter_radius = WIDE_RADIUS
    img_w = _render(wide, sensor, 1, seed=7)
    runs = {"unf": unf, "fil": fil, "fnone": fnone, "wide": wide}
    times: dict[str, list[float]] = {k: [] for k in runs}
    for sc in runs.values():
        _render(sc, sensor, time_spp, 1)
    for _ in range(repeats):
        for k, sc in runs.items():
            t0 = time.process_time()
            _render(sc, sensor, time_spp, 2)
            times[k].append(time.process_time() - t0)
    t_u, t_f, t_n, t_w = (min(times[k]) for k in ("unf", "fil", "fnone", "wide"))
    img16 = _render(fil, sensor, time_spp, seed=3)
    ref_mean = ref[far].mean(axis=0)
    mean_err = float(np.max(np.abs(img16[far].mean(axis=0) - ref_mean) / ref_mean))
    mean_err_1 = float(np.max(np.abs(img_f[far].mean(axis=0) - ref_mean) / ref_mean))
    texs = _textures(fil)
    per_lookup = float(np.mean([_lookup_noises(fil, sensor, time_spp, t) for t in texs]))
    per_lookup_1 = float(np.mean([_lookup_noises(fil, sensor, 1, t) for t in texs]))
    total = float(np.mean([sum(len(c.noises) for c in t.tex.descriptor.channels)
                           for t in texs]))
    by_distance = lookup_cost_by_distance(fil, sensor, texs[0], textured, dist, time_spp,
                                          repeats=repeats, min_lookups=min(1 << 20, 4 * res**2))
    extra: dict[str, Any] = {}
    if decompose:
        import mitsuba as mi

        # The texture term alone (no light, no bounce): its reference, its 1-spp
        # renders, and what an exact prefilter would leave under Mitsuba's 1-spp jitter
        # and Gaussian splatting (exact_prefilter_floor), per footprint width, from a
        # reference at twice the resolution (as many samples in all).
        from ..plugin import FOOTPRINT_STD

        alb = _albedo_integrator()
        ref_a = _reference(unf, sensor, ref_spp, integrator=alb)
        a_u = _render(unf, sensor, 1, seed=7, integrator=alb)
        a_f = _render(fil, sensor, 1, seed=7, integrator=alb)
        a_w = _render(wide, sensor, 1, seed=7, integrator=alb)
        for t in _textures(fil):
            t.cfg["filter_width"] = LEGACY_WIDTH
        a_l = _render(fil, sensor, 1, seed=7, integrator=alb)
        for t in _textures(fil):
            t.cfg["filter_width"] = FOOTPRINT_STD
        unf2 = _load(name, 2 * res, "path", "none", sky)
        sensor2 = unf2.sensors()[0] if afar == 1.0 else _far_sensor(unf2, afar)
        ref2 = _reference(unf2, sensor2, max(1, ref_spp // 4), passes_spp=4, integrator=alb)
        ref2_film = reference_at_film(ref2, 2)
        u_a = rmse_to(a_u, ref_a)
        # The default width always among them (exact_prefilter_ratio is its entry).
        floor_rmse = {f"{wd:g}": rmse_to(exact_prefilter_floor(ref2, 7, wd, 2), ref2_film)
                      for wd in sorted({*FLOOR_WIDTHS, FOOTPRINT_STD})}
        by_width = {k: v / u_a for k, v in floor_rmse.items()}
        edge = _edges(unf, sensor)
        inner, rim = far & ~edge, far & edge

        def part_ratio(img, mask):
            if not mask.any():
                return float("nan")
            a = np.sqrt(np.mean((img[mask] - ref_a[mask]) ** 2))
            return float(a / np.sqrt(np.mean((a_u[mask] - ref_a[mask]) ** 2)))

        grid_floor = exact_prefilter_floor(ref_a, seed=7)
        extra["texture_only"] = {
            "far_rmse_filtered": rmse_to(a_f, ref_a),
            "far_rmse_unfiltered": u_a,
            "far_rmse_ratio": rmse_to(a_f, ref_a) / u_a,
            "far_rmse_ratio_filter_radius_2": rmse_to(a_w, ref_a) / u_a,
            f"far_rmse_ratio_filter_width_{LEGACY_WIDTH:g}": rmse_to(a_l, ref_a) / u_a,
            "far_rmse_exact_prefilter": floor_rmse[f"{FOOTPRINT_STD:g}"],
            "exact_prefilter_ratio": by_width[f"{FOOTPRINT_STD:g}"],
            "exact_prefilter_ratio_by_width": by_width,
            "exact_prefilter_ratio_pixel_grid": rmse_to(grid_floor, ref_a) / u_a,
            "reference_noise": rmse_to(ref2_film, ref_a) / math.sqrt(2.0),
            "far_edge_fraction": float(rim.sum() / max(far.sum(), 1)),
            "far_rmse_ratio_interior": part_ratio(a_f, inner),
            "far_rmse_ratio_edges": part_ratio(a_f, rim),
        }
        every = mi.load_dict({"type": "path_footprint", "max_depth": 3, "emitters": "all"})
        e_u = _render(unf, sensor, 1, seed=7, integrator=every)
        e_f = _render(fil, sensor, 1, seed=7, integrator=every)
        extra["emitters_all"] = {
            "far_rmse_filtered": rmse(e_f),
            "far_rmse_unfiltered": rmse(e_u),
            "far_rmse_ratio": rmse(e_f) / rmse(e_u),
            # Against the key's baseline (Mitsuba's path, one emitter, unfiltered): two
            # changes at once, the estimator's and the filter's.
            "far_rmse_ratio_over_path": rmse(e_f) / rmse(img_u),
        }
    return extra | {
        "far_rmse_filtered": rmse(img_f),
        "far_rmse_unfiltered": rmse(img_u),
        "far_rmse_ratio": rmse(img_f) / rmse(img_u),
        "far_mean_error": mean_err,
        "far_mean_error_1spp": mean_err_1,
        "far_rmse_ratio_filter_radius_2": rmse(img_w) / rmse(img_u),
        "time_filtered_over_unfiltered": t_f / t_u,
        "time_filter_radius_2_over_unfiltered": t_w / t_u,
        "time_filtered_s": t_f,
        "time_unfiltered_s": t_u,
        "time_footprint_integrator_unfiltered_s": t_n,
        "noises_per_lookup_mean": per_lookup,
        "noises_per_lookup_mean_1spp": per_lookup_1,
        "noises_per_lookup_unfiltered": total,
        "lookup_by_distance": by_distance,
        "far_pixels": int(far.sum()),
    }


def run_bench_filtering(as_json: bool = False, res: int = 512, ref_spp: int = 256,
                        repeats: int = 5) -> dict[str, Any]:
    """Print (and return) the filtering figures of ``plane`` and ``solid`` (from afar)."""
    from ..variant import ensure_variant

    ensure_variant()
    out: dict[str, Any] = bench_scene("plane", res, ref_spp, repeats=repeats, decompose=True)
    out["config"] = {"res": res, "ref_spp": ref_spp, "time_spp": 16, "repeats": repeats,
                     "solid_afar": SOLID_AFAR}
    # The same without the sky emitter: what remains at 1 spp is the texture's aliasing.
    out["sun_only"] = bench_scene("plane", res, ref_spp, repeats=1, sky=False)
    out["solid"] = bench_scene("solid", res, ref_spp, repeats=repeats, afar=SOLID_AFAR,
                               decompose=True)
    out["solid_sun_only"] = bench_scene("solid", res, ref_spp, repeats=1, afar=SOLID_AFAR,
                                        sky=False)
    if as_json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k}: {v}")
    return out
