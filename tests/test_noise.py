"""The Dr.Jit Gabor noise, measured: spectrum, variance, seams, determinism, domains, H."""

from __future__ import annotations

import math
import subprocess
import sys

import drjit as dr
import numpy as np
import pytest
from scipy.stats import wasserstein_distance

from mi_gabor.descriptor import CosineWave, Descriptor, GaborNoise, HistogramMap
from mi_gabor.measure import hann_periodogram
from mi_gabor.noise import kernel_radius
from mi_gabor.texture import ProceduralTexture, synthesize

from .helpers import anisotropic_noise, blob_moments, border_jumps, gray_descriptor

SIZE = 512


def _mean_power(noise, seeds=(1, 2, 3), size=SIZE, **kw):
    P = None
    for s in seeds:
        img = synthesize(gray_descriptor([noise], seed=s), size, size, stage="noise", **kw)[..., 0]
        p, fx, fy = hann_periodogram(img)
        P = p if P is None else P + p
    return P / len(seeds), fx, fy


def test_anisotropic_noise_spectrum_matches_its_ellipse():
    n = anisotropic_noise()
    centre, radii, angle = n.spectral_ellipse()
    P, fx, fy = _mean_power(n)
    c, cov = blob_moments(P, fx, fy, centre)
    bin_ = 1.0 / SIZE
    assert np.all(np.abs(c - centre) <= bin_), (c, centre)
    evals, evecs = np.linalg.eigh(cov)
    major = evecs[:, 1]
    measured_angle = math.atan2(major[1], major[0])
    diff = (measured_angle - angle + math.pi / 2) % math.pi - math.pi / 2
    assert abs(math.degrees(diff)) < 5.0
    # One-sigma radii of the blob are the ellipse's semi-axes.
    ratio = math.sqrt(evals[1] / evals[0])
    assert ratio == pytest.approx(radii.max() / radii.min(), rel=0.10)
    assert math.sqrt(evals[1]) == pytest.approx(radii.max(), rel=0.10)


def test_peak_bin_of_the_spectrum_is_the_ellipse_centre():
    n = anisotropic_noise()
    centre, _, _ = n.spectral_ellipse()
    P, fx, fy = _mean_power(n)
    from scipy.ndimage import gaussian_filter

    # Smoothing by 8 bins (the blob's radii are 4 and 12 bins): over 8 groups of three
    # realisations the peak then lands within 1.6 bins of the centre, while with 3 bins
    # of smoothing it wandered by up to 6.6 bins (for every kernel tried).
    Ps = gaussian_filter(P, 8.0) * ((fx * centre[0] + fy * centre[1]) > 0)
    i, j = np.unravel_index(np.argmax(Ps), P.shape)
    assert abs(fx[i, j] - centre[0]) <= 2.0 / SIZE + 1e-12
    assert abs(fy[i, j] - centre[1]) <= 2.0 / SIZE + 1e-12


@pytest.mark.parametrize(
    "noise",
    [
        anisotropic_noise(),
        GaborNoise(1.0, 0.0, 0.0, (1.0, 1.0), 0.0, 0.05, 8),  # low-pass: blobs overlap
        GaborNoise(1.0, 0.02, 1.0, (2.0, 1.0), 0.3, 0.06, 3),  # few impulses, f < a
    ],
    ids=["anisotropic", "zero-frequency", "sparse"],
)
def test_one_noise_of_weight_one_has_unit_variance(noise):
    # Average over realisations: one 512^2 image holds a few hundred kernel areas.
    v = [synthesize(gray_descriptor([noise], seed=s), 512, 512, zoom=0.5, stage="noise").var()
         for s in range(4)]
    assert np.mean(v) == pytest.approx(1.0, abs=0.05)


def test_solid_noise_has_unit_variance():
    n = anisotropic_noise()
    v = synthesize(gray_descriptor([n]), 256, 256, zoom=0.5, stage="noise", domain="solid",
                   z=12.5).var()
    v4 = synthesize(gray_descriptor([n]), 256, 256, zoom=0.5, stage="noise", domain="solid_time",
                    z=3.0, t=7.0).var()
    assert v == pytest.approx(1.0, abs=0.08)
    assert v4 == pytest.approx(1.0, abs=0.1)


def test_no_seams_at_cell_borders():
    # Isotropic noise without transform: cell borders at x = k r in texture space.
    a = 0.08
    n = GaborNoise(1.0, 0.05, 0.7, (1.0, 1.0), 0.0, a, 8)
    tex = ProceduralTexture(gray_descriptor([n]))
    r = kernel_radius(a)
    at_border, elsewhere = border_jumps(tex, r)
    # A grid-dependent sum would jump at every border by the kernel's tail (~1e-2);
    # a smooth one changes by |dv/dx| * 2 eps (~1e-3) there as anywhere.
    assert np.median(at_border) < 2.0 * np.median(elsewhere) + 1e-4
    assert np.percentile(at_border, 90) < 3.0 * np.percentile(elsewhere, 90) + 1e-4


_SNIPPET = """
import hashlib
from mi_gabor.variant import ensure_variant
ensure_variant('llvm_ad_rgb')  # and $MI_GABOR_LLVM_TARGET, as in this process
from mi_gabor.descriptor import Descriptor
from mi_gabor.texture import synthesize
d = Descriptor.from_json(open({path!r}).read())
print(hashlib.sha256(synthesize(d, 64, 48).tobytes()).hexdigest())
"""


def test_same_descriptor_and_seed_same_image_in_two_processes(tmp_path):
    import hashlib

    from .helpers import rgb_descriptor

    path = tmp_path / "d.json"
    rgb_descriptor().save(path)
    d = Descriptor.load(path)  # what the other process reads
    here = hashlib.sha256(synthesize(d, 64, 48).tobytes()).hexdigest()
    there = subprocess.run([sys.executable, "-c", _SNIPPET.format(path=str(path))],
                           capture_output=True, text=True, check=True).stdout.strip()
    assert here == there
    other = synthesize(d, 64, 48, seed=d.seed + 1)
    assert not np.allclose(other, synthesize(d, 64, 48))
    # Different seeds decorrelate the noise.
    a = synthesize(d, 128, 128, stage="noise")[..., 0].ravel()
    b = synthesize(d, 128, 128, stage="noise", seed=99)[..., 0].ravel()
    assert abs(np.corrcoef(a, b)[0, 1]) < 0.2


def test_solid_slice_has_the_2d_spectrum():
    n = anisotropic_noise()
    # Six realisations: with three, the profile distance below ranged 0.02-0.22 over ten
    # seed groups (for the kernel before the sub-cells too); with six, 0.02-0.12.
    seeds = (1, 2, 3, 4, 5, 6)
    P2, fx, fy = _mean_power(n, seeds=seeds)
    P3, _, _ = _mean_power(n, seeds=seeds, domain="solid", z=17.25)
    c2, cov2 = blob_moments(P2, fx, fy, n.spectral_ellipse()[0])
    c3, cov3 = blob_moments(P3, fx, fy, n.spectral_ellipse()[0])
    assert np.all(np.abs(c2 - c3) <= 1.0 / SIZE)
    np.testing.assert_allclose(np.linalg.eigvalsh(cov3), np.linalg.eigvalsh(cov2), rtol=0.12)
    # Radially binned spectra agree too (relative L1 distance of the profiles).
    rad = np.hypot(fx, fy)
    bins = np.linspace(0, 0.5, 21)
    h2 = np.histogram(rad, bins, weights=P2)[0]
    h3 = np.histogram(rad, bins, weights=P3)[0]
    # Realisations differ by ~2-12% at this size; a wrong third axis differs by ~100%.
    assert np.abs(h2 - h3).sum() / h2.sum() < 0.15


def test_4d_texture_changes_continuously_with_time():
    d = gray_descriptor([anisotropic_noise()])
    f0 = synthesize(d, 96, 96, stage="noise", domain="solid_time", t=5.0)
    small = synthesize(d, 96, 96, stage="noise", domain="solid_time", t=5.01)
    medium = synthesize(d, 96, 96, stage="noise", domain="solid_time", t=5.5)
    far = synthesize(d, 96, 96, stage="noise", domain="solid_time", t=400.0)
    d_small = np.abs(small - f0).mean()
    d_medium = np.abs(medium - f0).mean()
    d_far = np.abs(far - f0).mean()
    assert d_small < 0.02
    assert d_small < d_medium < d_far
    assert d_far > 0.5  # another time, another realisation


def test_histogram_map_produces_the_target_histogram():
    n = GaborNoise(1.0, 0.03, 0.4, (2.0, 1.0), 0.2, 0.06, 8)
    rng = np.random.default_rng(5)
    target = rng.beta(2.0, 5.0, 200_000)  # a skewed distribution on [0, 1]
    # Test oracle for H: example quantiles at the noise CDF (estimated on another seed).
    # Sparse sampling (zoom 1/4) gives nearly independent values.
    sample = synthesize(gray_descriptor([n], seed=11), 384, 384, zoom=0.25, stage="noise").ravel()
    lo, hi = np.quantile(sample, [0.0005, 0.9995])
    v = np.linspace(lo, hi, 128)
    cdf = np.searchsorted(np.sort(sample), v) / sample.size
    H = HistogramMap((float(lo), float(hi)), tuple(np.quantile(target, cdf).tolist()))
    d = gray_descriptor([n], histogram=H, seed=3)
    out = synthesize(d, 384, 384, zoom=0.25, stage="channels").ravel()
    assert wasserstein_distance(out, target) < 0.01
    # The identity H leaves values alone inside its range.
    ident = gray_descriptor([n], histogram=HistogramMap.identity(-8, 8), seed=3)
    np.testing.assert_allclose(
        synthesize(ident, 64, 64, stage="channels"), synthesize(ident, 64, 64, stage="noise"),
        atol=1e-5,
    )


def test_cosine_wave_is_exact():
    w = CosineWave(0.3, (1 / 16, -1 / 32), 0.7)
    d = gray_descriptor([], cosines=[w])
    img = synthesize(d, 64, 32, stage="noise")[..., 0]
    x = np.arange(64) + 0.5
    y = np.arange(32)[:, None] + 0.5
    ref = 0.3 * np.cos(2 * np.pi * (x / 16 - y / 32) + 0.7)
    np.testing.assert_allclose(img, ref, atol=2e-5)


def test_rgb_is_mean_plus_basis_times_channels():
    from .helpers import rgb_descriptor

    d = rgb_descriptor()
    ch = synthesize(d, 32, 32, stage="channels")
    rgb = synthesize(d, 32, 32, stage="rgb")
    ref = np.asarray(d.color.mean) + ch @ d.color.matrix().T
    np.testing.assert_allclose(rgb, ref, atol=1e-5)


def test_offset_and_zoom_address_texture_space():
    from .helpers import rgb_descriptor

    d = rgb_descriptor()
    big = synthesize(d, 64, 64)
    part = synthesize(d, 16, 16, offset=(32.0, 16.0))
    np.testing.assert_allclose(part, big[16:32, 32:48], atol=1e-5)
    # zoom 2: pixel 2j samples X = (2j + 0.5) / 2 = j + 0.25
    zoomed = synthesize(d, 64, 64, zoom=2.0)
    np.testing.assert_allclose(zoomed[::2, ::2], synthesize(d, 32, 32, offset=(-0.25, -0.25)),
                               atol=1e-5)
    tiled = synthesize(d, 40, 30, tile_pixels=200)
    np.testing.assert_allclose(tiled, synthesize(d, 40, 30), atol=1e-6)


def test_weights_change_without_rebuilding():
    d = gray_descriptor([anisotropic_noise(weight=1.0)])
    tex = ProceduralTexture(d)
    a = synthesize(tex, 64, 64, stage="noise")
    tex.set_weights(0, [0.5])
    b = synthesize(tex, 64, 64, stage="noise")
    np.testing.assert_allclose(b, 0.5 * a, rtol=1e-5, atol=1e-6)


def test_gradient_with_respect_to_weights():
    import drjit.llvm.ad as m

    d = gray_descriptor([anisotropic_noise(weight=0.7), GaborNoise(0.3, 0.0, 0, (1, 1), 0, 0.1, 8)])
    tex = ProceduralTexture(d)
    arr = tex.parameter_arrays()[0]
    dr.enable_grad(arr.weight)
    X = [m.Float(np.linspace(0, 50, 100)), m.Float(np.linspace(3, 20, 100))]
    total = dr.sum(tex.noise_sum(X)[0])
    dr.backward(total)
    grad = np.asarray(dr.grad(arr.weight))
    # d total / d w_k = total of noise k alone at unit weight.
    for k, w in enumerate((0.7, 0.3)):
        weights = [0.0, 0.0]
        weights[k] = 1.0
        one = ProceduralTexture(d)
        one.set_weights(0, weights)
        ref = float(dr.sum(one.noise_sum(X)[0])[0])
        assert grad[k] == pytest.approx(ref, rel=1e-4, abs=1e-4), (k, w)


def test_bad_synthesis_arguments():
    from mi_gabor.errors import MiGaborError

    d = gray_descriptor([anisotropic_noise()])
    with pytest.raises(MiGaborError, match="size"):
        synthesize(d, 0, 10)
    with pytest.raises(MiGaborError, match="zoom"):
        synthesize(d, 10, 10, zoom=-1)
    with pytest.raises(MiGaborError, match="domain"):
        synthesize(d, 10, 10, domain="5d")
    with pytest.raises(MiGaborError, match="stage"):
        synthesize(d, 10, 10, stage="final")


def test_gradient_with_respect_to_frequency_through_the_loops():
    import drjit.llvm.ad as m

    d = gray_descriptor([anisotropic_noise(weight=0.7)])
    X = [m.Float(np.linspace(0, 50, 100)), m.Float(np.linspace(3, 20, 100))]
    tex = ProceduralTexture(d)
    arr = tex.parameter_arrays()[0]
    dr.enable_grad(arr.frequency)
    dr.backward(dr.sum(tex.noise_sum(X)[0]))
    grad = float(dr.grad(arr.frequency)[0])

    def total(f):
        from dataclasses import replace

        n = replace(d.channels[0].noises[0], frequency=f)
        other = gray_descriptor([n])
        return float(dr.sum(ProceduralTexture(other).noise_sum(X)[0])[0])

    f0, h = d.channels[0].noises[0].frequency, 1e-4
    fd = (total(f0 + h) - total(f0 - h)) / (2 * h)
    assert abs(fd) > 1.0
    assert grad == pytest.approx(fd, rel=1e-2)


def test_zero_frequency_shortcut_matches_the_general_kernel():
    # f = 0 skips the cosine; a tiny carrier must give (almost) the same values, and
    # making the frequency non-zero in place must be picked up by refresh().
    n0 = GaborNoise(1.0, 0.0, 0.0, (2.0, 1.0), 0.3, 0.07, 8)
    n1 = GaborNoise(1.0, 1e-7, 0.0, (2.0, 1.0), 0.3, 0.07, 8)
    a = synthesize(gray_descriptor([n0]), 48, 48, stage="noise")
    b = synthesize(gray_descriptor([n1]), 48, 48, stage="noise")
    np.testing.assert_allclose(a, b, atol=1e-4)
    import drjit.llvm.ad as m

    tex = ProceduralTexture(gray_descriptor([n0]))
    arr = tex.parameter_arrays()[0]
    assert arr.zero_frequency == [True]
    arr.frequency = m.Float([0.1])
    tex.refresh()
    assert arr.zero_frequency == [False]
    moved = synthesize(tex, 48, 48, stage="noise")
    ref = synthesize(gray_descriptor([GaborNoise(1.0, 0.1, 0.0, (2.0, 1.0), 0.3, 0.07, 8)]), 48,
                     48, stage="noise")
    np.testing.assert_allclose(moved, ref, atol=1e-4)


def test_unrolled_and_symbolic_impulse_loops_agree():
    import drjit.llvm.ad as m

    from mi_gabor.noise import gabor_noise

    rng = np.random.default_rng(4)
    y = [m.Float(rng.uniform(-50, 50, 500)), m.Float(rng.uniform(-50, 50, 500))]
    a, f = m.Float(0.07), [m.Float(0.05), m.Float(-0.02)]
    unrolled = gabor_noise(y, a, f, 6, m.UInt32(77))
    symbolic = gabor_noise(y, a, f, m.UInt32(6), m.UInt32(77))
    np.testing.assert_allclose(np.asarray(unrolled), np.asarray(symbolic), atol=1e-6)
    assert np.asarray(unrolled).std() > 0.1


def test_python_twin_of_the_hash_gives_the_same_bits():
    import drjit as dr

    from mi_gabor.noise import hash_u32, hash_u32_int

    xs = [0, 1, 2, 0x9E3779B9, 0xFFFFFFFF, 123456789, 2**31]
    got = hash_u32(dr.llvm.UInt32(xs))
    assert [int(v) for v in got] == [hash_u32_int(x) for x in xs]
    assert len(set(hash_u32_int(x) for x in range(1000))) == 1000  # a bijection
    assert hash_u32_int(2**32 + 5) == hash_u32_int(5)  # taken modulo 2^32


def test_unrolled_rows_give_the_same_texture():
    # synthesize keeps the rows of sub-cells in a loop below UNROLL_ROWS_MIN_POINTS (a
    # shorter compile) and the plugin unrolls them: both must be the same texture.
    from mi_gabor import scenes
    from mi_gabor.descriptor import Descriptor
    from mi_gabor.texture import UNROLL_ROWS_MIN_POINTS, ProceduralTexture, synthesize

    d = Descriptor.load(scenes.descriptor("wood"))
    assert {n.impulses_per_cell for c in d.channels for n in c.noises} == {4}
    assert 96 * 96 < UNROLL_ROWS_MIN_POINTS
    looped = synthesize(d, 96, 96, stage="noise")
    tex = ProceduralTexture(d)
    assert tex.unroll_rows
    unrolled = synthesize(tex, 96, 96, stage="noise")
    np.testing.assert_allclose(unrolled, looped, atol=1e-6)
    assert looped[..., 0].std() > 0.02  # not a flat image
