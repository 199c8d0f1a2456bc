"""Footprint filtering: filtered noise, prefiltered H, the filter parameter, ray differentials."""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

import mi_gabor
from mi_gabor import filtering
from mi_gabor.descriptor import CosineWave, GaborNoise, HistogramMap
from mi_gabor.errors import MiGaborError
from mi_gabor.texture import ProceduralTexture, synthesize

from .helpers import gray_descriptor, rgb_descriptor


def _points(n=40000, seed=0, extent=4000.0):
    import drjit.llvm.ad as m

    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, extent, (2, n)).astype(np.float32)
    return [m.Float(xy[0]), m.Float(xy[1])]


def _iso(sd):
    import drjit.llvm.ad as m

    return [[m.Float(sd), m.Float(0.0)], [m.Float(0.0), m.Float(sd)]]


@pytest.mark.parametrize("radius", [1.0, 2.0])
def test_tiny_footprint_gives_the_unfiltered_value(radius):
    d = rgb_descriptor()
    a = synthesize(d, 48, 48, zoom=0.999999, filter="none")
    tex = ProceduralTexture(d)
    tex.filter_radius = radius
    b = synthesize(tex, 48, 48, zoom=0.999999, filter="gabor")
    assert np.abs(a - b).max() < 1e-4
    # ...and the two are not the same code path: a real footprint changes the values.
    c = synthesize(d, 48, 48, zoom=0.5, filter="gabor")
    assert np.abs(c - synthesize(d, 48, 48, zoom=0.5)).max() > 1e-3


@pytest.mark.parametrize("sd", [3.0, 6.0])
def test_filtered_variance_is_the_analytic_remaining_variance(sd):
    # Oracle: a Gaussian kernel (f = 0) of bandwidth a convolved with an isotropic
    # Gaussian of std sd keeps the variance fraction 1 / (1 + 2 pi a^2 sd^2) in 2D.
    a = 0.05
    tex = ProceduralTexture(gray_descriptor([GaborNoise(1.0, 0.0, 0.0, (1.0, 1.0), 0.0, a, 8)]))
    X = _points()
    v, removed, _ = tex.filtered_noise_sum(X, _iso(sd))
    measured = float(np.var(np.asarray(v[0])))
    expected = 1.0 / (1.0 + 2.0 * math.pi * a * a * sd * sd)
    assert measured == pytest.approx(expected, rel=0.12)
    # What it removed is accounted for: kept + removed = the unfiltered variance.
    assert float(np.mean(np.asarray(removed[0]) ** 2)) == pytest.approx(1 - expected, rel=0.05)


def test_cosine_is_attenuated_by_the_footprint():
    f, sd = 0.05, 4.0
    tex = ProceduralTexture(gray_descriptor([], [CosineWave(1.0, (f, 0.0), 0.0)]))
    X = _points()
    v = np.asarray(tex.noise_sum(X, _iso(sd))[0])
    u = np.asarray(tex.noise_sum(X)[0])
    ratio = float(np.linalg.lstsq(u[:, None], v, rcond=None)[0][0])
    assert ratio == pytest.approx(math.exp(-2 * math.pi**2 * f * f * sd * sd), rel=1e-3)


def test_prefiltered_h_converges_to_the_texture_mean():
    # A strongly nonlinear H (a step): decoding the filtered mean would give H(0).
    values = np.where(np.linspace(-3, 3, 128) > 0.7, 1.0, 0.0)
    n = GaborNoise(1.0, 0.0, 0.0, (1.0, 1.0), 0.0, 0.1, 8)
    h = HistogramMap((-3.0, 3.0), tuple(values))
    tex = ProceduralTexture(gray_descriptor([n], histogram=h))
    X = _points()
    point = float(np.mean(np.asarray(tex.channels(X)[0])))  # unfiltered mean over the plane
    assert 0.15 < point < 0.35
    for sd in (5.0, 50.0, 5000.0):
        far = np.asarray(tex.channels(X, _iso(sd))[0])
        assert float(far.mean()) == pytest.approx(point, abs=0.01)
    # Far away every noise is dropped: the colour is constant, the mean.
    assert float(far.std()) < 1e-6
    _, _, evaluated = tex.filtered_noise_sum(X, _iso(5000.0))
    assert float(dr.max(evaluated)[0]) == 0.0


def test_noises_fade_out_before_they_are_dropped():
    # No jump where a noise stops being evaluated: its filtered value is already ~0 there.
    tex = ProceduralTexture(gray_descriptor([GaborNoise(1.0, 0.0, 0.0, (1.0, 1.0), 0.0, 0.05, 8)]))
    X = _points(n=4096)
    last_live = None
    for sd in np.geomspace(2.0, 80.0, 30):
        v, _, n = tex.filtered_noise_sum(X, _iso(float(sd)))
        v = np.asarray(v[0])
        n = np.broadcast_to(np.asarray(n), v.shape)
        if last_live is not None:
            dropped = (last_live[1] > 0) & (n == 0)
            if dropped.any():
                assert np.abs(last_live[0][dropped]).max() < 0.03
        last_live = (v, n)
    assert n.max() == 0.0  # at the end, dropped everywhere


def test_synthesize_rejects_an_unknown_filter():
    with pytest.raises(MiGaborError, match="filter must be one of gabor, none"):
        synthesize(rgb_descriptor(), 8, 8, zoom=0.5, filter="box")


def _plane_scene(path, integrator: str, filt: str, res: int, rfilter: str, tiles: int,
                 texture_extra: str = "", emitter: str = ""):
    # A textured plane to the horizon, seen from scenes/plane.xml's camera.
    return mi.load_string(f"""
<scene version="3.0.0">
  {integrator}
  <sensor type="perspective"><float name="fov" value="55"/>
    <transform name="to_world"><lookat origin="0,1.2,0" target="0,0.55,-4" up="0,1,0"/></transform>
    <film type="hdrfilm"><integer name="width" value="{res}"/><integer name="height" value="{res}"/>
      <rfilter type="{rfilter}"/></film>
    <sampler type="independent"><integer name="sample_count" value="1"/></sampler>
  </sensor>
  {emitter}
  <shape type="rectangle">
    <transform name="to_world"><rotate x="1" angle="-90"/><scale value="1000"/></transform>
    <bsdf type="diffuse"><texture type="gabor_noise" name="reflectance">
      <string name="filename" value="{path}"/><string name="filter" value="{filt}"/>
      {texture_extra}<transform name="to_uv"><scale value="{tiles}"/></transform></texture></bsdf>
  </shape>
</scene>""")


def _plane(tmp_path, integrator: str, filt: str, res: int = 32, radius: str = "1"):
    path = tmp_path / "d.json"
    rgb_descriptor().save(path)
    return _plane_scene(
        path, f'<integrator type="{integrator}"><integer name="max_depth" value="2"/>'
              '</integrator>', filt, res, "box", 2000,
        f'<float name="filter_radius" value="{radius}"/>',
        '<emitter type="directional"><vector name="direction" value="0,-1,0"/></emitter>')


def test_footprint_integrator_filters_the_distance(tmp_path):
    mi_gabor.register()
    unf = np.asarray(mi.render(_plane(tmp_path, "path", "gabor"), seed=1))
    fil = np.asarray(mi.render(_plane(tmp_path, "path_footprint", "gabor"), seed=1))
    none = np.asarray(mi.render(_plane(tmp_path, "path_footprint", "none"), seed=1))
    # `path` gives no footprint (unfiltered, as filter=none); path_footprint is the same
    # estimator, so unfiltered it renders the same image.
    assert np.abs(unf - none).max() < 1e-5
    far = slice(12, 18)  # rows just below the horizon
    assert fil[far].std(axis=1).mean() < 0.2 * none[far].std(axis=1).mean()
    # Same mean colour, far away too.
    np.testing.assert_allclose(fil[far].mean(axis=(0, 1)), none[far].mean(axis=(0, 1)),
                               rtol=0.05)


def test_plugin_rejects_a_bad_filter(tmp_path):
    mi_gabor.register()
    with pytest.raises(Exception, match="gabor_noise: parameter 'filter' must be one of"):
        _plane(tmp_path, "path", "box")
    with pytest.raises(Exception, match="gabor_noise: parameter 'filter_radius' must be a "
                                        "number in"):
        _plane(tmp_path, "path", "gabor", radius="0.5")
    from mi_gabor.app.bench_filtering import _textures

    (tex,) = _textures(_plane(tmp_path, "path_footprint", "gabor", radius="2"))
    assert tex.tex.filter_radius == 2.0 and "radius 2" in str(tex)


def test_filtering_bench_runs_on_a_tiny_image():
    from mi_gabor.app.bench_filtering import bench_scene

    mi_gabor.register()
    r = bench_scene("plane", res=16, ref_spp=16, time_spp=2, repeats=1, sky=False,
                    decompose=True)
    for key in ("far_rmse_filtered", "far_rmse_unfiltered", "far_mean_error",
                "time_filtered_over_unfiltered", "noises_per_lookup_mean"):
        assert math.isfinite(r[key]) and r[key] >= 0
    for part in ("texture_only", "emitters_all"):
        values = [v for k, v in r[part].items() if not isinstance(v, dict)]
        assert all(math.isfinite(v) and v >= 0 for v in values)
    floors = r["texture_only"]["exact_prefilter_ratio_by_width"]
    assert set(floors) == {"0.3", "0.4", "0.5", "0.6", "0.8"}
    assert all(math.isfinite(v) and v > 0 for v in floors.values())
    assert r["texture_only"]["exact_prefilter_ratio"] == floors["0.4"]  # the default
    from mi_gabor.descriptor import Descriptor

    wood = Descriptor.load(mi_gabor.scenes.descriptor("wood"))  # the plane's texture
    assert r["noises_per_lookup_mean"] < r["noises_per_lookup_unfiltered"] == wood.n_noises()


def test_load_scene_without_leaves_one_emitter_type_out():
    from mi_gabor import scenes
    from mi_gabor.render import load_scene, load_scene_without

    d = {"res": "8"}
    full = load_scene(scenes.scene("plane"), d)
    sun = load_scene_without(scenes.scene("plane"), "constant", d)
    assert len(full.emitters()) == 2 and len(sun.emitters()) == 1
    assert "Directional" in str(sun.emitters()[0])


def test_exact_prefilter_floor_reconstructs_smooth_images():
    from mi_gabor.app.bench_filtering import exact_prefilter_floor

    # A constant stays itself (weights normalised, edges included).
    flat = np.full((24, 24, 3), 0.3)
    np.testing.assert_allclose(exact_prefilter_floor(flat), flat, rtol=1e-12)
    # A ramp of slope 1 per pixel: the samples' positions are centred on each pixel's
    # centre (an off-by-half-pixel bug gives a mean error of 0.5); bilinear
    # interpolation between pixel centres is exact on it.
    ramp = np.broadcast_to(np.arange(32.0)[None, :, None], (32, 32, 1)).copy()
    err = exact_prefilter_floor(ramp, seed=1)[4:-4, 4:-4] - ramp[4:-4, 4:-4]
    assert abs(err.mean()) < 0.02
    # ... and the jitter is within the pixel: the error stays a fraction of a pixel.
    assert err.std() < 0.35


def test_exact_prefilter_floor_from_a_finer_reference():
    from mi_gabor.app.bench_filtering import (
        _gaussian_blur,
        exact_prefilter_floor,
        reference_at_film,
    )

    # The blur is exact for a sampled sinusoid, also far below a pixel (a kernel sampled
    # on the grid would keep only ~20 % of a 0.33-px Gaussian's variance).
    x = np.arange(96.0)
    wave = np.broadcast_to(np.cos(2 * np.pi * x / 8)[None, :, None], (8, 96, 1)).copy()
    for sigma in (0.33, 1.5):
        out = _gaussian_blur(wave, sigma, pad=16)[:, 24:-24]
        gain = np.exp(-2 * np.pi**2 * sigma**2 / 64)
        np.testing.assert_allclose(out, gain * wave[:, 24:-24], atol=2e-3)
    # A ramp at twice the film's resolution (hi-res pixel j at film position (j+.5)/2):
    # the film's pixel centres and the samples land where they should.
    ramp2 = np.broadcast_to(((np.arange(64.0) + 0.5) / 2)[None, :, None], (64, 64, 1)).copy()
    film = reference_at_film(ramp2, 2)
    assert film.shape == (32, 32, 1)
    np.testing.assert_allclose(film[4:-4, 4:-4, 0],
                               np.tile(np.arange(32.0)[4:-4] + 0.5, (24, 1)), atol=1e-3)
    err = exact_prefilter_floor(ramp2, seed=1, width=0.4, upsample=2)[4:-4, 4:-4] - film[4:-4, 4:-4]
    assert abs(err.mean()) < 0.02 and err.std() < 0.35
    with pytest.raises(ValueError, match="below the reference's own filter"):
        exact_prefilter_floor(ramp2, width=0.2, upsample=2)


def test_wider_truncation_is_the_footprint_average():
    # A footprint larger than the kernel widens it beyond its unfiltered radius: cut
    # at the usual sub-cells, the filtered value misses impulses; with filter_radius 2
    # it is the average
    # of the point values over the footprint (a Monte Carlo oracle), several times closer.
    # The extra sub-cells must hold the same impulses as the first ones: another
    # realisation there would make it worse, not better.
    import drjit.llvm.ad as m

    tex = ProceduralTexture(gray_descriptor([GaborNoise(1.0, 0.0, 0.0, (1.0, 1.0), 0.0, 0.3, 8)]))
    n, samples, sd = 2000, 1024, 2.0  # the kernel's std is 1.33 (a = 0.3)
    xy = np.random.default_rng(0).uniform(0, 400, (2, n)).astype(np.float32)
    z = np.random.default_rng(1).standard_normal((2, samples)).astype(np.float32)
    px, py = ((xy[i][:, None] + sd * z[i][None, :]).ravel() for i in range(2))
    oracle = np.asarray(tex.noise_sum([m.Float(px), m.Float(py)])[0]).reshape(n, -1).mean(1)
    errors = {}
    for radius in (1.0, 2.0):
        tex.filter_radius = radius
        v = np.asarray(tex.noise_sum([m.Float(xy[0]), m.Float(xy[1])], _iso(sd))[0])
        errors[radius] = np.sqrt(np.mean((v - oracle) ** 2))
    # Measured 0.059 and 0.024 (0.044 with other impulses in the extra sub-cells); the
    # oracle's own error is about 1 / sqrt(1024) = 0.03 of the point values' 1.
    assert errors[2.0] < 0.032 < 0.6 * errors[1.0]


def test_wider_truncation_is_the_footprint_average_in_3d():
    # The same in a solid domain: the extra cells cover a cube shell.
    import drjit.llvm.ad as m

    tex = ProceduralTexture(gray_descriptor([GaborNoise(1.0, 0.0, 0.0, (1.0, 1.0), 0.0, 0.3, 4)]))
    n, samples, sd = 1000, 2048, 2.0
    xyz = np.random.default_rng(0).uniform(0, 200, (3, n)).astype(np.float32)
    z = np.random.default_rng(1).standard_normal((3, samples)).astype(np.float32)
    pts = [m.Float((xyz[i][:, None] + sd * z[i][None, :]).ravel()) for i in range(3)]
    oracle = np.asarray(tex.noise_sum(pts)[0]).reshape(n, -1).mean(1)
    axes = [[m.Float(sd if j == i else 0.0) for j in range(3)] for i in range(3)]
    errors = {}
    for radius in (1.0, 2.0):
        tex.filter_radius = radius
        v = np.asarray(tex.noise_sum([m.Float(c) for c in xyz], axes)[0])
        errors[radius] = np.sqrt(np.mean((v - oracle) ** 2))
    # Measured 0.038 and 0.020; the oracle's own error is about 0.4 / sqrt(2048) = 0.009.
    assert errors[2.0] < 0.7 * errors[1.0]


def _receding_plane(path, filt: str, width: float | None, res: int = 96):
    # The plane under Mitsuba's default gaussian reconstruction, lit by nothing (the
    # test renders the albedo alone).
    w = "" if width is None else f'<float name="filter_width" value="{width}"/>'
    return _plane_scene(path, '<integrator type="path_footprint"/>', filt, res, "gaussian",
                        500, w)


def test_default_footprint_width_minimises_the_one_spp_error(tmp_path):
    # At 1 spp a pixel is the Gaussian-weighted mean of a few jittered samples, blurred
    # again by the splat: the footprint that minimises the error against a many-spp
    # reference is narrower than the 0.5-px reconstruction filter. Measured here
    # (texture alone, 6 seeds): 0.25 -> 1.08x the default's error, 0.5 -> 1.04x,
    # 0.8 -> 1.36x. A default at the reconstruction's width, or half or twice the
    # chosen one, fails.
    from mi_gabor.app.bench_filtering import _albedo_integrator

    mi_gabor.register()
    path = tmp_path / "d.json"
    rgb_descriptor().save(path)
    alb = _albedo_integrator()
    unf = _receding_plane(path, "none", None)
    ref = sum(np.asarray(mi.render(unf, spp=64, seed=100 + k, integrator=alb))
              for k in range(4)) / 4
    mask = ref.sum(-1) > 0
    mask[96 // 2 + 96 // 8:] = False  # the far rows, down to below the horizon

    def err(width):
        sc = _receding_plane(path, "gabor", width)
        return np.sqrt(np.mean([np.mean((np.asarray(mi.render(sc, spp=1, seed=s,
                                                              integrator=alb))[mask]
                                         - ref[mask]) ** 2) for s in range(6)]))

    default = err(None)
    assert default < err(0.5)
    assert default < 0.95 * err(0.25)
    assert default < 0.95 * err(0.8)


def test_covariance_sums_every_axis_given_as_floats_or_arrays():
    # Python floats (synthesize's zoom footprint) and Dr.Jit arrays (the plugin's) alike.
    import drjit.llvm.ad as m

    axes = [[1.0, 0.5], [-0.25, 2.0]]
    expected = [1.0 + 0.0625, 0.5 - 0.5, 0.25 + 4.0]
    assert filtering.covariance(axes, 2) == pytest.approx(expected)
    got = filtering.covariance([[m.Float(v) for v in a] for a in axes], 2)
    assert [float(g[0]) for g in got] == pytest.approx(expected)
