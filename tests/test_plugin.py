"""The gabor_noise Mitsuba plugin: loading, rendering, statistics, parameters, errors."""

from __future__ import annotations

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

import mi_gabor
from mi_gabor.image_io import write_image
from mi_gabor.texture import synthesize

from .helpers import rgb_descriptor

LUM = np.array([0.212671, 0.715160, 0.072169])


def _srgb_to_linear(c):
    c = np.clip(c, 0, 1)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _scene(texture_xml: str, res: int = 64, spp: int = 4, integrator: str = "albedo") -> str:
    """A square filling an orthographic camera's view under a uniform white sky.

    ``integrator="albedo"`` renders the BSDF albedo AOV: each pixel is the texture's
    linear reflectance averaged over the pixel, free of lighting noise. ``"direct"``
    renders radiance (equal to the reflectance in expectation).
    """
    integ = ('<integrator type="aov"><string name="aovs" value="a:albedo"/></integrator>'
             if integrator == "albedo" else f'<integrator type="{integrator}"/>')
    return f"""
<scene version="3.0.0">
  {integ}
  <sensor type="orthographic">
    <transform name="to_world"><lookat origin="0,0,3" target="0,0,0" up="0,1,0"/></transform>
    <film type="hdrfilm"><integer name="width" value="{res}"/><integer name="height" value="{res}"/>
      <rfilter type="box"/></film>
    <sampler type="independent"><integer name="sample_count" value="{spp}"/></sampler>
  </sensor>
  <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
  <shape type="rectangle"><bsdf type="diffuse">{texture_xml}</bsdf></shape>
</scene>"""


def _gabor(path, extra: str = "") -> str:
    return (f'<texture type="gabor_noise" name="reflectance">'
            f'<string name="filename" value="{path}"/>{extra}</texture>')


@pytest.fixture
def desc_path(tmp_path):
    path = tmp_path / "tex.json"
    rgb_descriptor().save(path)
    mi_gabor.register()  # in the test variant (conftest.py)
    return path


def test_loads_from_string_and_renders_with_the_mean_of_mean(desc_path):
    scene = mi.load_string(_scene(_gabor(desc_path, '<transform name="to_uv"><scale value="8"/>'
                                                    '</transform>'), res=96, integrator="direct"))
    tex = scene.shapes()[0].bsdf()
    text = str(tex)
    assert "GaborNoiseTexture" in text and "tex.json" in text and "domain = uv" in text
    img = np.asarray(mi.render(scene))
    assert img.shape == (96, 96, 3)
    assert np.all(np.isfinite(img))
    # 8 x 8 examples are visible: the image mean estimates the plane's mean luminance.
    tex_obj = _texture(desc_path)
    assert (img @ LUM).mean() == pytest.approx(tex_obj.mean(), rel=0.03)
    assert tex_obj.max() >= tex_obj.mean()


def _texture(path, **params):
    """A gabor_noise texture object, as a scene would make it."""
    return mi.load_dict({"type": "gabor_noise", "filename": str(path), **params})


def test_loads_from_a_scene_file_with_a_relative_descriptor(tmp_path):
    rgb_descriptor().save(tmp_path / "wood.json")
    scene_file = tmp_path / "scene.xml"
    scene_file.write_text(_scene(_gabor("wood.json")))
    from mi_gabor.render import render_scene

    out = tmp_path / "out.png"
    img = render_scene(scene_file, out, spp=2)
    assert out.is_file() and img.shape == (64, 64, 3)


def test_rendered_plane_agrees_with_a_bitmap_of_synth_output(tmp_path, desc_path):
    d = rgb_descriptor()
    # uv in [0, 1]^2 covers one example: synthesize exactly that square.
    # The example is 64 x 48: both renders show the square [0, 64]^2 of texture space.
    size = 128
    img = synthesize(d, size, size, zoom=size / d.example.width)
    png = tmp_path / "synth.png"
    write_image(png, img)
    scale = '<transform name="to_uv"><scale x="1" y="1.3333333"/></transform>'
    g = np.asarray(mi.render(mi.load_string(_scene(_gabor(desc_path, scale), res=64, spp=8))))
    b = np.asarray(mi.render(mi.load_string(_scene(
        f'<texture type="bitmap" name="reflectance"><string name="filename" value="{png}"/>'
        '</texture>', res=64, spp=8))))
    np.testing.assert_allclose(g.mean(axis=(0, 1)), b.mean(axis=(0, 1)), rtol=0.03)
    # And the pictures are the same texture, the same way up, not just the same mean.
    assert np.corrcoef(g[..., 0].ravel(), b[..., 0].ravel())[0, 1] > 0.9


def test_eval_variants_agree(desc_path):
    tex = _texture(desc_path)
    si = dr.zeros(mi.SurfaceInteraction3f, 5)
    si.uv = mi.Point2f(np.linspace(0.1, 0.9, 5), np.linspace(0.3, 0.2, 5))
    rgb = np.stack([np.asarray(c) for c in tex.eval(si)], axis=-1)
    rgb3 = np.stack([np.asarray(c) for c in tex.eval_3(si)], axis=-1)
    lum = np.asarray(tex.eval_1(si))
    np.testing.assert_allclose(rgb, rgb3, atol=1e-6)
    np.testing.assert_allclose(lum, rgb @ LUM, atol=1e-5)
    # Against the grid synthesis: sRGB values linearised (raw = false).
    X = np.stack([np.asarray(si.uv.x) * 64, np.asarray(si.uv.y) * 48], axis=-1)
    for (x, y), ref in zip(X, rgb):
        val = synthesize(rgb_descriptor(), 1, 1, offset=(x - 0.5, y - 0.5))[0, 0]
        np.testing.assert_allclose(_srgb_to_linear(val), ref, atol=2e-5)
    grad = np.asarray(tex.eval_1_grad(si).y)
    # One-sided differences: a kernel's truncation edge (a step of 1 % of its peak) can
    # lie within h of a point (it did, 2e-5 from one, for one realisation), and then on
    # one side only: the gradient must match the difference on at least one side.
    h = 2e-5
    vals = {}
    for sign in (1, 0, -1):
        si2 = mi.SurfaceInteraction3f(si)
        si2.uv = mi.Point2f(si.uv.x, si.uv.y + sign * h)
        vals[sign] = np.asarray(tex.eval_1(si2))
    sides = [(vals[1] - vals[0]) / h, (vals[0] - vals[-1]) / h]
    error = np.minimum(*(np.abs(grad - fd) / (0.05 + 0.05 * np.abs(fd)) for fd in sides))
    assert error.max() <= 1.0, (grad, sides)
    assert np.abs(sides[0]).max() > 0.1  # the test point is not on a flat part


def test_raw_returns_the_encoded_values(desc_path):
    s_lin = _texture(desc_path)
    s_raw = _texture(desc_path, raw=True)
    si = dr.zeros(mi.SurfaceInteraction3f, 3)
    si.uv = mi.Point2f([0.1, 0.5, 0.7], [0.2, 0.4, 0.9])
    lin = np.stack([np.asarray(c) for c in s_lin.eval(si)], -1)
    raw = np.stack([np.asarray(c) for c in s_raw.eval(si)], -1)
    np.testing.assert_allclose(lin, _srgb_to_linear(raw), atol=1e-5)


def test_weights_are_exposed_and_updating_them_changes_the_render(desc_path):
    scene = mi.load_string(_scene(_gabor(desc_path), res=32))
    before = np.asarray(mi.render(scene, spp=4))
    params = mi.traverse(scene)
    keys = [k for k in params.keys() if ".weight" in k and "reflectance" in k]
    assert len(keys) == 3
    assert any(k.endswith("channel0.frequency") for k in params.keys())
    for k in keys:
        params[k] = dr.zeros(mi.Float, dr.width(params[k]))
    params.update()
    after = np.asarray(mi.render(scene, spp=4))
    # Only the cosine wave (frequency along v) is left: each image row is constant.
    along_u = after.std(axis=1).mean()
    assert along_u < 0.1 * before.std(axis=1).mean()
    assert after.std(axis=0).mean() > 5 * along_u


def test_solid_domains_render(tmp_path, desc_path):
    for domain in ("solid", "solid_time"):
        xml = _scene(_gabor(desc_path, f'<string name="domain" value="{domain}"/>'), res=32)
        img = np.asarray(mi.render(mi.load_string(xml), spp=2))
        assert np.all(np.isfinite(img)) and img.std() > 0.005


@pytest.mark.parametrize(
    ("extra", "param"),
    [
        ('<string name="domain" value="volume"/>', "domain"),
        ('<integer name="seed" value="-3"/>', "seed"),
        ('<string name="depth_axis" value="z"/>', "depth_axis"),
        ('<string name="domain" value="solid"/><transform name="to_uv"><scale value="2"/>'
         '</transform>', "to_uv"),
    ],
)
def test_bad_parameters_name_the_plugin_and_parameter(desc_path, extra, param):
    with pytest.raises(Exception) as e:
        mi.load_string(_scene(_gabor(desc_path, extra)))
    assert f"gabor_noise: parameter '{param}'" in str(e.value)


def test_missing_or_invalid_descriptor_file(tmp_path):
    mi_gabor.register()  # in the test variant (conftest.py)
    with pytest.raises(Exception, match=r"gabor_noise: parameter 'filename'.*no such descriptor"):
        mi.load_string(_scene(_gabor(tmp_path / "none.json")))
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "mi-gabor-descriptor", "version": 7}')
    with pytest.raises(Exception, match="'version'"):
        mi.load_string(_scene(_gabor(bad)))
    with pytest.raises(Exception, match="parameter 'filename' is required"):
        mi.load_string(_scene('<texture type="gabor_noise" name="reflectance"/>'))


def test_scene_file_errors_are_one_sentence(tmp_path):
    from mi_gabor.errors import MiGaborError
    from mi_gabor.render import load_scene

    scene_file = tmp_path / "scene.xml"
    scene_file.write_text(_scene(_gabor("missing.json")))
    with pytest.raises(MiGaborError) as e:
        load_scene(scene_file)
    msg = str(e.value)
    assert str(scene_file) in msg and "gabor_noise: parameter 'filename'" in msg
    assert "\n" not in msg


def test_registration_follows_variant_changes(desc_path):
    variant = mi.variant()  # the test variant (conftest.py): a JIT one
    mi.set_variant("scalar_rgb")
    tex = _texture(desc_path)
    si = mi.SurfaceInteraction3f()
    si.uv = mi.Point2f(0.3, 0.6)
    si.t = 1.0
    scalar_rgb = np.array([float(c) for c in tex.eval(si)])
    mi.set_variant(variant)
    tex = _texture(desc_path)
    si = dr.zeros(mi.SurfaceInteraction3f, 1)
    si.uv = mi.Point2f(0.3, 0.6)
    si.t = mi.Float(1.0)
    jit_rgb = np.array([np.asarray(c)[0] for c in tex.eval(si)])
    np.testing.assert_allclose(scalar_rgb, jit_rgb, atol=1e-6)


def test_spectral_variants_are_refused(desc_path):
    mi.set_variant("llvm_ad_spectral")
    with pytest.raises(Exception, match="spectral variants are not supported"):
        mi.load_string(_scene(_gabor(desc_path)))
