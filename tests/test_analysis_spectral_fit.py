"""The spectral method: the closed-form spectrum, its gradient, the fit, the budget.

The closed form is checked against the evaluator itself (the one noise implementation):
the mean periodogram of a large synthesis must match it bin for bin, which would fail
for a wrong normalisation, orientation, aliasing or cross term.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from mi_gabor import scenes as bundled
from mi_gabor.analysis import analyze
from mi_gabor.analysis.spectral_fit import fit_channels
from mi_gabor.analysis.spectral_model import (
    SpectralGrid,
    channel_spectrum,
    noise_theta,
    pool,
    theta_noise,
)
from mi_gabor.descriptor import (
    Channel,
    ColorTransform,
    Descriptor,
    ExampleInfo,
    GaborNoise,
    HistogramMap,
)
from mi_gabor.measure import hann_periodogram, symmetrize, tile_periodogram
from mi_gabor.texture import synthesize

DATA = Path(__file__).parent / "data"

THETAS = np.array([
    [math.log(0.01), 0.05, 0.02, math.log(0.04), math.log(0.02), 0.3],
    [math.log(0.02), 0.0, 0.0, math.log(0.3), math.log(0.2), -0.4],  # wide: aliased
    [math.log(0.02), 0.01, -0.02, math.log(0.03), math.log(0.05), 1.4],  # cross term
    [math.log(0.02), 0.45, -0.3, math.log(0.03), math.log(0.05), 1.4],  # near Nyquist
])


def test_packing_round_trip():
    for t in THETAS:
        back = noise_theta(theta_noise(t))
        assert np.allclose(back[[0, 3, 4]], t[[0, 3, 4]])
        # The same ellipse: centre up to the mirror, angle modulo pi.
        assert np.allclose(back[1:3], t[1:3]) or np.allclose(back[1:3], -t[1:3])
        assert math.isclose(math.cos(2 * (back[5] - t[5])), 1.0, abs_tol=1e-9)


@pytest.mark.parametrize("pooling", [1, 2])
def test_gradient_matches_central_differences(pooling):
    grid = SpectralGrid((30, 34), pool=pooling, widening=1 / 3)
    R = np.random.default_rng(0).normal(size=grid.shape)
    _, cache = grid.spectrum(THETAS)
    analytic = grid.gradient(cache, R)
    numeric = np.zeros_like(analytic)
    for k in range(len(THETAS)):
        for p in range(6):
            d = np.zeros_like(THETAS)
            d[k, p] = 1e-6
            numeric[k, p] = ((grid.spectrum(THETAS + d)[0] - grid.spectrum(THETAS - d)[0])
                             * R).sum() / 2e-6
    assert np.abs(numeric - analytic).max() < 1e-6 * np.abs(analytic).max()


def _oracle(thetas, shape, widening):
    """The closed form summed over the 3 x 3 aliases on the whole grid (no windows)."""
    from mi_gabor.measure import frequency_grid

    h, w = shape
    fx, fy = frequency_grid((h, w))
    X, Y = np.meshgrid(fx, fy)
    out = np.zeros((h, w))
    for logv, cx, cy, ls1, ls2, phi in thetas:
        v, s1, s2 = math.exp(logv), math.exp(ls1), math.exp(ls2)
        rot = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
        cov = rot @ np.diag([s1 * s1, s2 * s2]) @ rot.T
        c = np.array([cx, cy])
        e = math.exp(-0.5 * c @ np.linalg.solve(cov, c))
        wide = cov + np.eye(2) * widening / (h * w)
        inv = np.linalg.inv(wide)
        norm = 1.0 / (2 * math.pi * math.sqrt(np.linalg.det(wide)))
        for mean, coef in ((c, 1.0), (-c, 1.0), (0 * c, 2 * e)):
            for ax in (-1, 0, 1):
                for ay in (-1, 0, 1):
                    dx, dy = X - mean[0] - ax, Y - mean[1] - ay
                    q = inv[0, 0] * dx * dx + 2 * inv[0, 1] * dx * dy + inv[1, 1] * dy * dy
                    out += v / (2 + 2 * e) * coef * norm * np.exp(-0.5 * q)
    return out


def test_windowed_terms_match_the_whole_grid_oracle():
    # On 128 x 128 the narrow terms are evaluated on windows (and near the edge of the
    # grid the windows wrap): the result must be the all-aliases, whole-grid sum.
    thetas = THETAS.copy()
    thetas[:, 3:5] -= math.log(3.0)  # narrow: windows
    thetas = np.vstack([thetas, THETAS[1]])  # and a wide one on the whole grid
    grid = SpectralGrid((128, 128), widening=1 / 3)
    got = grid.spectrum(thetas)[0]
    want = _oracle(thetas, (128, 128), 1 / 3)
    assert np.abs(got - want).max() < 1e-4 * want.max()
    R = np.random.default_rng(1).normal(size=grid.shape)
    _, cache = grid.spectrum(thetas)
    analytic = grid.gradient(cache, R)
    for k, p in [(0, 1), (0, 5), (3, 2), (2, 3), (4, 4)]:
        d = np.zeros_like(thetas)
        d[k, p] = 1e-6
        numeric = ((grid.spectrum(thetas + d)[0] - grid.spectrum(thetas - d)[0])
                   * R).sum() / 2e-6
        assert numeric == pytest.approx(analytic[k, p], rel=1e-4, abs=1e-9)


def test_pooled_grid_is_the_mean_of_the_fine_one():
    wide = THETAS.copy()
    wide[:, 3:5] += math.log(1.5)
    fine = SpectralGrid((60, 66)).spectrum(wide)[0]
    coarse = SpectralGrid((60, 66), pool=2).spectrum(wide)[0]
    assert np.abs(pool(fine, 2) - coarse).max() < 0.005 * fine.max()


def test_closed_form_is_the_evaluators_spectrum():
    noises = (
        GaborNoise(0.1, 0.12, 0.4, (1.0, 2.5), 0.7, 0.08),
        GaborNoise(0.05, 0.0, 0.0, (1.0, 1.5), -0.3, 0.5),  # wide, low-pass: aliased
    )
    size = 64
    desc = Descriptor(ExampleInfo(size, size, 1), ColorTransform((0.5,) * 3, ((1.0,),) * 3),
                      (Channel(noises, (), HistogramMap.identity()),), seed=4)
    img = synthesize(desc, 16 * size, 16 * size, stage="noise")[..., 0]
    measured = tile_periodogram(img, (size, size))
    model = channel_spectrum(noises, (size, size))
    assert model.mean() == pytest.approx(0.1**2 + 0.05**2, rel=0.01)
    assert measured.mean() == pytest.approx(model.mean(), rel=0.05)
    # Bin for bin where the spectrum is (256 tiles: a bin's estimator has 6 % error; over
    # seeds 0-7 the median is 0.088-0.12 with the kernel before the issue-9 seeding
    # change, 0.096-0.108 with it, mean 0.101 for both).
    strong = model > 0.05 * model.max()
    assert np.median(np.abs(measured[strong] / model[strong] - 1)) < 0.13
    # The wrong orientation would be far off.
    assert np.median(np.abs(measured[strong] / model.T[strong] - 1)) > 0.3


def _covariance(noise):
    _, r, a = noise.spectral_ellipse()
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    return rot @ np.diag(np.square(r)) @ rot.T


def test_fit_recovers_two_noises_from_their_spectrum():
    # No proposals: the greedy steps alone find both blobs of one 128 px example.
    truth = [GaborNoise.from_spectral_ellipse((0.15, 0.05), (0.03, 0.012), 0.5, 0.1),
             GaborNoise.from_spectral_ellipse((0.0, 0.0), (0.08, 0.02), -1.0, 0.05)]
    size = 128
    desc = Descriptor(ExampleInfo(size, size, 1), ColorTransform((0.5,) * 3, ((1.0,),) * 3),
                      (Channel(tuple(truth), (), HistogramMap.identity()),), seed=2)
    img = synthesize(desc, size, size, stage="noise")[..., 0]
    power = symmetrize(hann_periodogram(img)[0])
    # With the truth's count the greedy steps find the two noises and their variance;
    # with a spare budget they still find both (the spare noises then follow this one
    # example's periodogram fluctuations around the narrow blob, so the variance sum is
    # only checked for the first).
    for budget in (2, 4):
        (fit,) = fit_channels([power], [[]], budget=budget)
        found = [theta_noise(t) for t in fit.thetas]
        for true in truth:
            tc = true.spectral_ellipse()[0]
            tcov = _covariance(true)

            def close(n, tc=tc, tcov=tcov):
                c = n.spectral_ellipse()[0]
                centre = min(np.hypot(*(c - tc)), np.hypot(*(c + tc)))
                # Same shape and orientation: covariances within 50 % (Frobenius;
                # measured 5 % and 40 %: one example of the wide blob is a small sample
                # of it; a quarter turn is 150 %).
                shape = np.linalg.norm(_covariance(n) - tcov) / np.linalg.norm(tcov)
                return centre < 0.015 and shape < 0.5

            assert any(close(n) for n in found), (budget, true, found)
        if budget == 2:
            # Whittle's estimate is the mean ratio over the bins, not their energy: on
            # the narrow blob's ~70 bins of one example it is 16 % below the example's
            # variance here; a wrong normalisation (a factor 2) is far outside.
            assert sum(n.weight**2 for n in found) == pytest.approx(img.var(), rel=0.25)


def test_budget_and_paper_cost_are_kept():
    path = bundled.example("wood")
    paper = analyze(path, method="paper")
    spectral = analyze(path)
    assert spectral.n_noises() <= paper.n_noises()
    assert analyze(path, noise_budget=3).n_noises() <= 3


def test_paper_method_reproduces_its_descriptors():
    # Noise geometry exactly (it does not depend on the evaluator); the relaxed
    # weights to 20 % (they follow the evaluator's kernel, which other changes touch:
    # 12 % since the file was written).
    ref = Descriptor.load(DATA / "paper_wood.json")  # the bundled wood of the paper method
    got = analyze(bundled.example("wood"), method="paper", name="wood")
    for a, b in zip(ref.channels, got.channels):
        assert len(a.noises) == len(b.noises) and a.cosines == b.cosines
        for n, m in zip(a.noises, b.noises):
            # The file holds float32 values. A zero-frequency noise has no orientation
            # (atan2 of signed zeros; the file has pi there, the analysis now writes 0).
            def geometry(x):
                return np.float32([x.frequency, x.orientation if x.frequency else 0.0,
                                   *x.scale, x.rotation, x.bandwidth])

            assert np.array_equal(geometry(n), geometry(m))
            assert m.weight == pytest.approx(n.weight, rel=0.2)


def test_a_solid_slice_of_a_fitted_texture_has_its_2d_spectrum_and_histogram():
    from mi_gabor.analysis.power_spectrum import smooth
    from mi_gabor.measure import total_variation_distance, wasserstein1

    desc = analyze(bundled.example("denim"))
    w = desc.example.width

    def channel(seed, **kw):
        return synthesize(desc, 4 * w, 4 * w, stage="channels", seed=seed, **kw)[..., 0]

    def spectrum(img):
        return smooth(tile_periodogram(img, (w, w)), 1.5)

    flat, other = channel(1), channel(2)
    solid = channel(1, domain="solid", z=31.5)
    s2, s3 = spectrum(flat), spectrum(solid)
    between_seeds = total_variation_distance(s2, spectrum(other))
    assert total_variation_distance(s2, s3) < 1.5 * between_seeds + 0.02
    assert total_variation_distance(s2, s3.T) > 2 * between_seeds + 0.05  # it can tell
    assert wasserstein1(flat, solid)[0] < 0.01
