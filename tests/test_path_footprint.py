"""The path_footprint integrator's next-event estimation over every emitter."""

from __future__ import annotations

import math

import mitsuba as mi
import numpy as np
import pytest

import mi_gabor

ALBEDO, SKY, SUN = 0.5, 0.6, 2.0


_LIGHTS = """<emitter type="constant"><rgb name="radiance" value="{SKY}"/>
    <float name="sampling_weight" value="{W}"/></emitter>
  <emitter type="directional"><vector name="direction" value="0,-1,0"/>
    <rgb name="irradiance" value="{SUN}"/></emitter>"""


def _plane(emitters: str, spp: int, res: int, max_depth: int, lights: str, bsdf: str):
    # A plane seen from above at an angle, under the given emitters and BSDF.
    return mi.load_string(f"""
<scene version="3.0.0">
  <integrator type="path_footprint"><integer name="max_depth" value="{max_depth}"/>
    <string name="emitters" value="{emitters}"/></integrator>
  <sensor type="perspective"><float name="fov" value="30"/>
    <transform name="to_world"><lookat origin="0,2,2" target="0,0,0" up="0,1,0"/></transform>
    <film type="hdrfilm"><integer name="width" value="{res}"/><integer name="height" value="{res}"/>
      <rfilter type="box"/></film>
    <sampler type="independent"><integer name="sample_count" value="{spp}"/></sampler>
  </sensor>
  {lights}
  <shape type="rectangle">
    <transform name="to_world"><rotate x="1" angle="-90"/><scale value="1000"/></transform>
    {bsdf}
  </shape>
</scene>""")


def _lit_plane(emitters: str, spp: int, res: int = 24, sky_weight: float = 1.0,
               lights: bool = True):
    # A diffuse plane under a constant sky and a vertical sun: every point sees the
    # whole sky, so its radiance is exactly albedo * (sky + sun / pi).
    return _plane(emitters, spp, res, 2,
                  _LIGHTS.format(SKY=SKY, SUN=SUN, W=sky_weight) if lights else "",
                  f'<bsdf type="diffuse"><rgb name="reflectance" value="{ALBEDO}"/></bsdf>')


def test_every_emitter_is_unbiased_and_less_noisy():
    mi_gabor.register()
    exact = ALBEDO * (SKY + SUN / math.pi)
    one = np.asarray(mi.render(_lit_plane("one", 1), seed=3))[..., 0]
    every = np.asarray(mi.render(_lit_plane("all", 1), seed=3))[..., 0]
    # Without the random choice of emitter the 1-spp error is several times smaller
    # (measured 0.24 of it here); both estimate the same radiance.
    err_one = np.sqrt(np.mean((one - exact) ** 2))
    err_all = np.sqrt(np.mean((every - exact) ** 2))
    assert err_all < 0.6 * err_one
    # MIS with every emitter sampled must drop the selection probability from the
    # emitters' density (a wrong density biases the mean).
    mean = np.asarray(mi.render(_lit_plane("all", 64), seed=4))[..., 0].mean()
    assert mean == pytest.approx(exact, rel=0.01)


def test_rejects_an_unknown_emitter_mode():
    mi_gabor.register()
    with pytest.raises(Exception, match="path_footprint: parameter 'emitters' must be one of"):
        _lit_plane("some", 1)


def test_every_emitter_with_unequal_sampling_weights_is_unbiased():
    # Mitsuba picks emitters in proportion to their sampling_weight: MIS under
    # emitters=all must use each emitter's own density, not the scene's times n
    # (that was 5.6 % low with the sky's weight 3).
    mi_gabor.register()
    exact = ALBEDO * (SKY + SUN / math.pi)
    mean = np.asarray(mi.render(_lit_plane("all", 64, sky_weight=3.0), seed=4))[..., 0].mean()
    assert mean == pytest.approx(exact, rel=0.01)


def test_every_emitter_without_emitters_renders_black():
    mi_gabor.register()
    img = np.asarray(mi.render(_lit_plane("all", 1, lights=False), seed=0))
    assert np.all(img == 0.0)


def _textured_plane(tmp_path, emitters: str):
    from .helpers import rgb_descriptor

    path = tmp_path / "d.json"
    rgb_descriptor().save(path)
    lights = (_LIGHTS.format(SKY=SKY, SUN=SUN, W=1.0)
              + '<emitter type="point"><point name="position" value="0,3,0"/>'
                '<rgb name="intensity" value="1"/></emitter>')
    return _plane(emitters, 1, 8, 3, lights,
                  '<bsdf type="diffuse"><texture type="gabor_noise" name="reflectance">'
                  f'<string name="filename" value="{path}"/></texture></bsdf>')


def test_every_emitter_evaluates_the_texture_once_per_vertex(tmp_path):
    # All BSDF work of a vertex is one virtual call, so the texture's per-interaction
    # cache serves every emitter's evaluation: tracing the render evaluates the texture
    # as often with three emitters sampled as with one (separate BSDF calls each
    # evaluated it again: 1.55x the render time on scenes/plane.xml).
    mi_gabor.register()
    counts = {}
    for mode in ("one", "all"):
        scene = _textured_plane(tmp_path, mode)
        (tex,) = [v[2] for k, v in mi.traverse(scene).properties.items()
                  if k.endswith("channel0.weight")]
        calls = []
        compute = tex._compute_rgb
        tex._compute_rgb = (lambda si, active, _c=compute, _n=calls:
                            _n.append(1) or _c(si, active))
        img = np.asarray(mi.render(scene, seed=1))
        assert np.isfinite(img).all() and img.mean() > 0
        counts[mode] = len(calls)
    assert counts["one"] > 0
    assert counts["all"] == counts["one"]
