"""Plugin corners: the analytic eval_1_grad, to_uv in mi.traverse, spectral_resolution."""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

import mi_gabor

from .helpers import rgb_descriptor


@pytest.fixture
def desc_path(tmp_path):
    path = tmp_path / "tex.json"
    rgb_descriptor().save(path)
    mi_gabor.register()  # in the test variant (conftest.py)
    return path


def _texture(path, **params):
    return mi.load_dict({"type": "gabor_noise", "filename": str(path), **params})


def _si(u, v):
    si = dr.zeros(mi.SurfaceInteraction3f, len(u))
    si.uv = mi.Point2f(np.asarray(u, dtype=np.float32), np.asarray(v, dtype=np.float32))
    si.t = mi.Float(1.0)
    return si


def _finite_differences(tex, u, v, h):
    out = []
    for du, dv in ((h, 0.0), (0.0, h)):
        hi = np.asarray(tex.eval_1(_si(u + du, v + dv)), dtype=np.float64)
        lo = np.asarray(tex.eval_1(_si(u - du, v - dv)), dtype=np.float64)
        out.append((hi - lo) / (2 * h))
    return np.stack(out)


@pytest.mark.parametrize("params", [{}, {"raw": True}, {"to_uv": "rotated"}])
def test_eval_1_grad_matches_finite_differences(desc_path, params):
    if "to_uv" in params:
        params = {"to_uv": mi.ScalarTransform4f().rotate([0, 0, 1], 30).scale([3.0, 2.0, 1.0])}
    tex = _texture(desc_path, **params)
    rng = np.random.default_rng(4)
    u, v = rng.uniform(0, 2, 3000), rng.uniform(0, 2, 3000)
    grad = np.asarray(tex.eval_1_grad(_si(u, v)), dtype=np.float64)
    scale = 3.0 if "to_uv" in params else 1.0
    fd = _finite_differences(tex, u, v, h=2e-5 / scale)
    err = np.hypot(*(grad - fd)) / np.hypot(*fd).mean()
    # Kernels are truncated (a 1% step at their edge) and H is piecewise linear, so a few
    # central differences straddle a step; everywhere else they agree.
    assert np.median(err) < 0.01, np.median(err)
    assert np.mean(err < 0.05) > 0.95, np.mean(err < 0.05)
    assert np.hypot(*grad).mean() > 0.3  # a gradient, not zeros


def test_eval_1_grad_of_a_solid_texture_is_zero(desc_path):
    tex = _texture(desc_path, domain="solid")
    grad = np.asarray(tex.eval_1_grad(_si([0.2, 0.7], [0.4, 0.1])))
    assert np.array_equal(grad, np.zeros((2, 2)))


def test_bumpmap_renders_with_the_analytic_gradient(desc_path):
    def scene(bsdf):
        return mi.load_dict({
            "type": "scene",
            "integrator": {"type": "direct"},
            "sensor": {"type": "perspective",
                       "to_world": mi.ScalarTransform4f().look_at([0, 0, 3], [0, 0, 0],
                                                                   [0, 1, 0]),
                       "film": {"type": "hdrfilm", "width": 32, "height": 32},
                       "sampler": {"type": "independent", "sample_count": 4}},
            "emitter": {"type": "directional", "direction": [0.3, -0.2, -1]},
            "shape": {"type": "rectangle", "bsdf": bsdf},
        })

    flat = np.asarray(mi.render(scene({"type": "diffuse"}), seed=1))
    bumped = np.asarray(mi.render(scene({
        "type": "bumpmap",
        "arbitrary": {"type": "gabor_noise", "filename": str(desc_path)},
        "bsdf": {"type": "diffuse"},
    }), seed=1))
    assert np.all(np.isfinite(bumped))
    assert np.abs(bumped - flat).mean() > 0.01 * flat.mean()  # the bumps shade


def test_to_uv_is_traversable_like_bitmaps(desc_path):
    tex = _texture(desc_path)
    params = mi.traverse(tex)
    assert "to_uv" in params
    assert not params.flags("to_uv") & mi.ParamFlags.Differentiable.value
    u, v = np.linspace(0.05, 0.95, 50), np.linspace(0.9, 0.1, 50)
    before = np.asarray(tex.eval_1(_si(u, v)))
    assert "to_uv = identity" in str(tex)
    params["to_uv"] = mi.Transform3f(mi.ScalarTransform3f().rotate(25.0).scale([2.0, 0.5]))
    params.update()
    assert "to_uv = [[1.813," in str(tex)  # 2 cos 25 deg: to_string shows the new state
    moved = np.asarray(tex.eval_1(_si(u, v)))
    xml = mi.ScalarTransform4f().rotate([0, 0, 1], 25.0).scale([2.0, 0.5, 1.0])
    ref = np.asarray(_texture(desc_path, to_uv=xml).eval_1(_si(u, v)))
    np.testing.assert_allclose(moved, ref, atol=1e-5)
    assert np.abs(moved - before).max() > 0.01
    # the gradient follows the new to_uv (chain rule through its matrix)
    g = np.asarray(tex.eval_1_grad(_si(u, v)))
    g_ref = np.asarray(_texture(desc_path, to_uv=xml).eval_1_grad(_si(u, v)))
    np.testing.assert_allclose(g, g_ref, rtol=1e-4, atol=1e-4)
    # bitmap lists the same name
    bmp = mi.load_dict({"type": "bitmap", "data": mi.TensorXf(np.full((4, 4, 3), 0.5))})
    assert "to_uv" in mi.traverse(bmp)


def test_spectral_resolution_and_wavelength_range_answer(desc_path):
    tex = _texture(desc_path)
    assert tex.spectral_resolution() == 0.0  # not a sampled spectrum, like 'uniform'
    lo, hi = tex.wavelength_range()
    assert math.isclose(lo, 360.0) and math.isclose(hi, 830.0)
