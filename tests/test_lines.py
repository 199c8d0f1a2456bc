"""The lines kind (mi_gabor.kinds.lines): its JSON and limits, its values in every
evaluation (point, gradient, filtered; 2D to 4D), and its closed-form model (moments,
Hermite series, spectrum) against measurements of the evaluator's syntheses."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import drjit as dr
import numpy as np
import pytest

from mi_gabor import kinds
from mi_gabor.analysis.lines_model import lines_spectrum
from mi_gabor.analysis.spectral_model import SpectralGrid
from mi_gabor.descriptor import Descriptor, GaborNoise
from mi_gabor.errors import MiGaborError
from mi_gabor.kinds.lines import (
    PROFILE_BINS,
    LinesLayer,
    LinesParams,
    hermite_series,
    profile_covariance,
    profile_moments,
)
from mi_gabor.measure import hann_periodogram
from mi_gabor.texture import ProceduralTexture, synthesize

from .helpers import gray_descriptor

m = dr.llvm.ad


def _ridge(eps=0.15, lo=-2.0, hi=2.0, level=0.0, sign=1.0):
    x = np.linspace(lo, hi, PROFILE_BINS)
    return tuple((sign * np.exp(-((x - level) ** 2) / (2 * eps * eps))).tolist())


def _params(weight=0.5, eps=0.15, bandwidth=0.08, count=16, scale=(1.0, 1.0), **kw):
    field = (GaborNoise(1.0, 0.0, 0.0, scale, 0.5, bandwidth, count),)
    return LinesParams(weight, field, (-2.0, 2.0), _ridge(eps, **kw))


def _with(params, noises=()) -> Descriptor:
    d = gray_descriptor(list(noises))
    return d.replace(channels=(replace(d.channels[0], layers=(params,)),)).compact()


def _profile(lp, g):
    """Test oracle: the profile read as documented (linear, clamped)."""
    return np.interp(g, np.linspace(*lp.input_range, PROFILE_BINS), lp.profile)


def _points(n=20000, seed=0, extent=3000.0, dim=2):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, extent, (dim, n)).astype(np.float32)
    return [m.Float(v) for v in xy]


# ----------------------------------------------------------------------------- format


def test_round_trips_as_format_4_and_is_compact():
    d = _with(_params())
    data = d.to_dict()
    assert data["version"] == 4
    layer = data["channels"][0]["layers"][0]
    assert layer["kind"] == "lines" and set(layer) == {"kind", "weight", "noises", "profile"}
    assert len(layer["profile"]["values_u8"]) == 88  # 64 bytes in base64
    back = Descriptor.from_json(d.to_json())
    assert back.to_json() == d.to_json()
    lp = back.channels[0].layers[0]
    assert isinstance(lp, LinesParams) and len(lp.profile) == PROFILE_BINS
    # 8-bit profile: within half a step of the ridge
    assert np.abs(np.asarray(lp.profile) - np.asarray(_ridge())).max() <= 0.5 / 255 + 1e-6
    assert lp.nbytes() == 36 + 4 * (PROFILE_BINS + 4)
    assert d.nbytes()["layers"] == lp.nbytes()
    from mi_gabor.app.cli import describe

    assert "lines 1" in describe(back, "x.json") and "lines: weight 0.5" in describe(back)


@pytest.mark.parametrize("change, message", [
    (lambda L: L.update(weight=200.0), r"layers\[0\]\.weight' must be in \[0, 100\]"),
    (lambda L: L["profile"].update(input_range=[1.0, -1.0]), r"input_range' must be increasing"),
    (lambda L: L["profile"].update(input_range=[-20.0, 1.0]),
     r"input_range\[0\]' must be in \[-8, 8\]"),
    (lambda L: L["profile"].update(values_u8="AAAA"), r"values_u8' must be 64 bytes in base64"),
    (lambda L: L["profile"].update(value_range=[1.0, 0.0]), r"value_range' must be \[min, max\]"),
    (lambda L: L["noises"].update(weight=[0.0]), r"noises\.weight' must not be all 0"),
    (lambda L: L["noises"].update(bandwidth=[-1.0]), r"noises\[0\]\.bandwidth' must be > 0"),
    (lambda L: L.update(size=3), r"layers\[0\]\.size' is not a known field"),
])
def test_bad_fields_are_one_sentence(change, message):
    data = _with(_params()).to_dict()
    change(data["channels"][0]["layers"][0])
    with pytest.raises(MiGaborError, match=message):
        Descriptor.from_json(json.dumps(data), "x.json")


def test_too_many_field_noises_are_refused():
    lp = _params()
    lp = replace(lp, noises=lp.noises * 5)
    with pytest.raises(MiGaborError, match=r"noises' has 5 entries, 1 to 4"):
        Descriptor.from_json(_with_raw(lp).to_json(), "x.json")


def _with_raw(params) -> Descriptor:
    d = gray_descriptor([])
    return d.replace(channels=(replace(d.channels[0], layers=(params,)),))


# ----------------------------------------------------------------------------- model


def test_moments_and_hermite_series_are_exact():
    lp = _params(eps=0.2)
    rng = np.random.default_rng(0)
    z = rng.standard_normal(4_000_000)
    p = _profile(lp, z)
    mean, var = profile_moments(lp.input_range, lp.profile)
    assert mean == pytest.approx(p.mean(), abs=3e-4)
    assert var == pytest.approx(p.var(), rel=3e-3)
    s = hermite_series(lp.input_range, lp.profile)
    assert s.b[0] == pytest.approx(mean, abs=1e-12)
    # b_n = E[P He_n] / sqrt(n!) against Monte Carlo for the first few
    he = np.polynomial.hermite_e.hermeval
    for n in (1, 2, 4, 6):
        coef = np.zeros(n + 1)
        coef[n] = 1.0
        mc = float(np.mean(p * he(z, coef))) / math.sqrt(math.factorial(n))
        assert s.b[n] == pytest.approx(mc, abs=3e-3)
    # Mehler: Cov[P(X), P(Y)] at correlation rho; the series converges to the variance
    for rho in (0.3, 0.8, 0.95):
        y = rho * z + math.sqrt(1 - rho * rho) * rng.standard_normal(z.size)
        mc = float(np.cov(p, _profile(lp, y))[0, 1])
        assert float(profile_covariance(np.array(rho), s)) == pytest.approx(mc, rel=0.02)
    assert float(profile_covariance(np.array(1.0), s)) + s.tail == pytest.approx(var, rel=1e-9)


@pytest.mark.parametrize("count, scale, tolerance", [(64, (1.0, 1.0), 0.04),
                                                     (16, (3.0, 1.0), 0.12)])
def test_spectrum_model_matches_the_synthesis(count, scale, tolerance):
    # Mehler's series of the field's closed-form correlation against the Hann-windowed
    # periodograms of a synthesis (the window's kernel applied to the model at every
    # lag, as the spectral judge does); a sparse field (fewer impulses) is less Gaussian.
    lp = _with(_params(count=count, scale=scale)).channels[0].layers[0]
    d = _with(lp)
    n = 128
    img = synthesize(d, 1536, 1536, stage="noise")[..., 0].astype(np.float64)
    tiles = img.reshape(12, n, 12, n).transpose(0, 2, 1, 3).reshape(-1, n, n)
    measured = np.mean([hann_periodogram(t)[0] for t in tiles], axis=0)
    lag = 2.0 / 3.0 + np.cos(2.0 * np.pi * np.arange(n) / n) / 3.0
    model = lines_spectrum(lp, SpectralGrid((n, n)), lag_window=np.outer(lag, lag))
    c = n // 2
    r = np.hypot(*np.meshgrid(np.arange(n) - c, np.arange(n) - c))
    for lo in range(0, 64, 8):
        ring = (r >= lo) & (r < lo + 8)
        assert measured[ring].mean() / model[ring].mean() == pytest.approx(1.0, abs=tolerance)
    # ...and it is a spectrum the field alone does not have: spread to high frequencies
    assert model[r > 40].mean() > 1e-3 * model.max()


# ----------------------------------------------------------------------------- evaluation


def test_point_values_are_the_profile_of_a_unit_field():
    lp = _with(_params()).channels[0].layers[0]
    tex = ProceduralTexture(_with(lp))
    layer = tex.layers()[0][1]
    assert isinstance(layer, LinesLayer)
    X = _points()
    g = np.asarray(layer.field.point(X, True, dr.zeros(m.Float, dr.width(X[0]))))
    assert g.var() == pytest.approx(1.0, rel=0.05)
    v = np.asarray(tex.noise_sum(X)[0])
    mean, var = profile_moments(lp.input_range, lp.profile)
    np.testing.assert_allclose(v, lp.weight * (_profile(lp, g) - mean), atol=2e-6)
    assert v.mean() == pytest.approx(0.0, abs=0.05 * math.sqrt(var) * lp.weight)
    # ...thin lines: most of the plane is near the profile's floor, a few % on the ridge
    assert np.mean(v > 0.5 * lp.weight) == pytest.approx(0.1, abs=0.06)


def test_the_layer_draws_seeds_of_its_own_and_sums_with_the_noises():
    noise = GaborNoise(0.3, 0.05, 0.2, (1.0, 2.0), 0.4, 0.1, 4)
    lp = _params()
    tex = ProceduralTexture(_with(lp, [noise]), seed=5)
    gabor, lines = tex.layers()[0]
    assert lines.field.seed is not None
    field_seed = int(np.asarray(lines.field.seed)[0])
    assert field_seed == tex._noise_seed(0, kinds.SEED_SLOTS["layers"])
    assert field_seed not in set(np.asarray(gabor.seed).tolist())
    X = _points(4000)
    both = np.asarray(tex.noise_sum(X)[0])
    alone = np.asarray(ProceduralTexture(_with(lp), seed=5).noise_sum(X)[0])
    plain = np.asarray(ProceduralTexture(gray_descriptor([noise]), seed=5).noise_sum(X)[0])
    np.testing.assert_allclose(both, alone + plain, atol=1e-5)


@pytest.mark.parametrize("dim", [3, 4])
def test_solid_domains_have_the_same_statistics(dim):
    lp = _with(_params()).channels[0].layers[0]
    tex = ProceduralTexture(_with(lp))
    v2 = np.asarray(tex.noise_sum(_points())[0])
    v = np.asarray(tex.noise_sum(_points(dim=dim, seed=1))[0])
    assert np.all(np.isfinite(v))
    assert v.std() == pytest.approx(v2.std(), rel=0.1)
    assert np.mean(v > 0.5 * lp.weight) == pytest.approx(np.mean(v2 > 0.5 * lp.weight), abs=0.02)


def test_gradient_is_the_profile_slope_times_the_field_gradient():
    lp = _with(_params(eps=0.3)).channels[0].layers[0]
    tex = ProceduralTexture(_with(lp))
    X = _points(3000, seed=2, extent=200.0)
    v, grads = tex.noise_sum(X, gradient=True)
    np.testing.assert_allclose(np.asarray(v[0]), np.asarray(tex.noise_sum(X)[0]), atol=1e-6)
    h = 1e-2
    for axis in range(2):
        Xp = [x + (h if i == axis else 0.0) for i, x in enumerate(X)]
        Xm = [x - (h if i == axis else 0.0) for i, x in enumerate(X)]
        fd = (np.asarray(tex.noise_sum(Xp)[0]) - np.asarray(tex.noise_sum(Xm)[0])) / (2 * h)
        g = np.asarray(grads[0][axis])
        # piecewise-linear profile: exact except at the few points whose +-h straddle a node
        err = np.abs(fd - g) / g.std()
        assert np.mean(err < 0.02) > 0.9 and np.median(err) < 0.005


@pytest.mark.parametrize("sd", [0.7, 1.5, 4.0, 30.0])
def test_filtered_mean_and_variance_are_the_footprints(sd):
    # Oracle: the footprint average of the point values (Gaussian samples around each
    # lookup) and their variance within it. The layer's model (the unresolved part of
    # the field as an independent N(0, s^2)) keeps the mean and the total; it puts
    # 15-30 % more of the variance in the removed part than the oracle (measured at
    # footprints of 0.7 to 4 pixels), which the prefiltered H then averages.
    lp = _with(_params(bandwidth=0.06)).channels[0].layers[0]
    tex = ProceduralTexture(_with(lp))
    n, k = 2000, 128
    X = _points(n, seed=3)
    rng = np.random.default_rng(4)
    off = rng.standard_normal((2, k)) * sd
    xs = [np.repeat(np.asarray(x), k) + np.tile(o, n) for x, o in zip(X, off)]
    pts = np.asarray(tex.noise_sum([m.Float(x.astype(np.float32)) for x in xs])[0]).reshape(n, k)
    avg, within = pts.mean(axis=1), pts.var(axis=1)
    fp = [[m.Float(sd), m.Float(0.0)], [m.Float(0.0), m.Float(sd)]]
    sums, removed, evaluated = tex.filtered_noise_sum(X, fp)
    f = np.asarray(sums[0])
    rem = np.asarray(removed[0]) ** 2
    total = lp.weight**2 * profile_moments(lp.input_range, lp.profile)[1]
    assert f.var() + rem.mean() == pytest.approx(total, rel=0.1)
    assert f.mean() == pytest.approx(avg.mean(), abs=0.05 * math.sqrt(total))
    assert 0.95 < rem.mean() / within.mean() < 1.4
    if sd < 2:
        assert np.corrcoef(f, avg)[0, 1] > 0.9
        assert np.sqrt(np.mean((f - avg) ** 2)) < 0.25 * math.sqrt(total)
    if sd > 10:  # far away: nothing left of the layer, all of it removed
        assert f.var() < 0.01 * total and rem.mean() == pytest.approx(total, rel=0.05)
    assert float(np.asarray(evaluated)[0]) <= 1.0


# ----------------------------------------------------------------------------- plugin


def test_the_plugin_renders_and_filters_a_lines_layer_and_exposes_its_weight(tmp_path):
    import mitsuba as mi

    import mi_gabor

    from .test_filtering import _plane_scene

    mi_gabor.register()
    path = tmp_path / "lines.json"
    lp = _params(weight=0.4, bandwidth=0.05)
    d = _with(lp)
    d = d.replace(channels=(replace(d.channels[0], histogram=replace(
        d.channels[0].histogram, input_range=(-1.0, 1.0), values=tuple(
            np.linspace(0.1, 0.9, 128).tolist()))),))
    d.save(path)
    scenes = {f: _plane_scene(path, '<integrator type="path_footprint"><integer name="max_depth" '
                                    'value="2"/></integrator>', f, 32, "box", 2000, "",
                              '<emitter type="directional"><vector name="direction" '
                              'value="0,-1,0"/></emitter>') for f in ("gabor", "none")}
    fil, none = (np.asarray(mi.render(scenes[f], seed=1)) for f in ("gabor", "none"))
    assert np.all(np.isfinite(fil)) and none.std() > 0.01
    far = slice(12, 18)  # just below the horizon: filtered flat, at the same mean
    assert fil[far].std(axis=1).mean() < 0.3 * none[far].std(axis=1).mean()
    np.testing.assert_allclose(fil[far].mean(), none[far].mean(), rtol=0.08)
    tex = mi.load_dict({"type": "gabor_noise", "filename": str(path)})
    assert "lines (1 field noises" in str(tex)
    params = mi.traverse(tex)
    assert "channel0.lines.weight" in params.keys()
    si = dr.zeros(mi.SurfaceInteraction3f, 4)
    si.uv = mi.Point2f([0.1, 0.3, 0.5, 0.7], [0.2, 0.6, 0.4, 0.9])
    before = np.asarray(tex.eval_1(si))
    grad = np.asarray(tex.eval_1_grad(si).x)
    assert np.all(np.isfinite(grad))
    params["channel0.lines.weight"] = mi.Float(0.0)
    params.update()
    after = np.asarray(tex.eval_1(si))
    assert np.abs(after - before).max() > 1e-3  # the weight is the layer's, live
