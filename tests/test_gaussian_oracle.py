"""The stationary Gaussian oracle: its spectrum follows the estimate, colours and
histograms are the example's, seeded determinism, one-line errors."""

from __future__ import annotations

import numpy as np
import pytest

from mi_gabor.analysis.color_pca import decorrelate
from mi_gabor.comparisons.gaussian_oracle import (
    exact_histogram,
    gaussian_field,
    gaussian_oracle,
    oracle_scores,
    oracle_spectrum,
    oracle_structure,
)
from mi_gabor.comparisons.random_phase import random_phase_noise
from mi_gabor.errors import MiGaborError
from mi_gabor.measure import frequency_grid, periodic_component


def _blob_spectrum(shape=(40, 48)) -> np.ndarray:
    """Two oriented Gaussian lobes at +-(0.15, 0.05) cycles/px plus a weak floor."""
    fx, fy = frequency_grid(shape)
    FX, FY = np.meshgrid(fx, fy)
    s = np.zeros(shape)
    for sign in (1.0, -1.0):
        dx, dy = FX - sign * 0.15, FY - sign * 0.05
        s += np.exp(-0.5 * ((dx / 0.02) ** 2 + (dy / 0.06) ** 2))
    s += 0.01
    s[shape[0] // 2, shape[1] // 2] = 0.0
    return s


def _colour_example(shape=(48, 56), seed=1) -> np.ndarray:
    """Correlated colour noise with an oriented spectrum, in [0, 1]."""
    rng = np.random.default_rng(seed)
    h, w = shape
    base = np.real(np.fft.ifft2(np.fft.fft2(rng.standard_normal((h, w)))
                                * np.fft.ifftshift(np.sqrt(_blob_spectrum((h, w))))))
    base /= base.std()
    other = rng.standard_normal((h, w))
    rgb = np.stack([0.5 + 0.12 * base, 0.4 + 0.1 * base + 0.03 * other,
                    0.3 - 0.05 * base + 0.04 * other], axis=-1)
    return np.clip(rgb, 0.0, 1.0)


def test_measured_spectrum_follows_the_estimate():
    s = _blob_spectrum()
    h, w = s.shape
    n = 200
    acc = np.zeros_like(s)
    rng = np.random.default_rng(0)
    for _ in range(n):
        z = gaussian_field(s, (w, h), rng)
        acc += np.abs(np.fft.fftshift(np.fft.fft2(z))) ** 2 / z.size
    acc /= n
    live = s > 0
    # 200 exponential bins average to 1 +- 0.07: the log ratio's median is ~0.05.
    ratio = np.log(acc[live] / s[live])
    assert np.median(np.abs(ratio)) < 0.1
    assert abs(np.mean(acc) / np.mean(s) - 1.0) < 0.02
    # The peak is where the estimate puts it (the lobe at +(0.15, 0.05) or its mirror).
    fx, fy = frequency_grid(s.shape)
    i, j = np.unravel_index(np.argmax(acc), acc.shape)
    assert abs(abs(fx[j]) - 0.15) <= 1.0 / w and abs(abs(fy[i]) - 0.05) <= 1.0 / h


def test_variance_on_a_larger_canvas():
    s = _blob_spectrum()
    z = gaussian_field(s, (256, 192), np.random.default_rng(3))
    assert z.shape == (192, 256)
    assert abs(z.var() / s.mean() - 1.0) < 0.1


def test_oracle_spectrum_is_the_smoothed_periodogram():
    ex = _colour_example()[..., 0]
    raw = oracle_spectrum(ex, smoothing=0.0)
    p = periodic_component(ex)
    want = np.abs(np.fft.fftshift(np.fft.fft2(p - p.mean()))) ** 2 / p.size
    np.testing.assert_allclose(raw, want, rtol=1e-9, atol=1e-15)
    smooth = oracle_spectrum(ex, smoothing=1.5)
    h, w = smooth.shape
    assert smooth[h // 2, w // 2] == 0.0
    np.testing.assert_allclose(smooth.mean(), p.var(), rtol=1e-9)
    # Smoothing lowers the bin-to-bin spread (a periodogram's is ~100 %).
    live = want > 1e-9 * want.max()
    live[h // 2, w // 2] = False
    rough = np.std(np.diff(np.log(want[live])))
    assert np.std(np.diff(np.log(smooth[live]))) < 0.5 * rough


def test_colours_and_histograms_are_the_examples():
    ex = _colour_example()
    h, w = ex.shape[:2]
    out = gaussian_oracle(ex, (w, h), seed=2, histogram=True)
    pca = decorrelate(ex)
    basis = pca.transform.matrix()
    mine = (out - np.asarray(pca.transform.mean)) @ basis
    for c in range(3):
        np.testing.assert_allclose(np.sort(mine[..., c].ravel()),
                                   np.sort(pca.channels[..., c].ravel()), atol=1e-12)
    # Without the histogram: the colour covariance (PCA channels independent, with the
    # example's variances) on a large canvas.
    big = gaussian_oracle(ex, (256, 256), seed=2).reshape(-1, 3)
    cov_ex = np.cov(ex.reshape(-1, 3).T)
    cov = np.cov(big.T)
    assert np.abs(cov - cov_ex).max() < 0.15 * np.abs(cov_ex).max()
    np.testing.assert_allclose(big.mean(axis=0), ex.reshape(-1, 3).mean(axis=0), atol=0.01)


def test_gray_example():
    ex = _colour_example()[..., 1]
    out = gaussian_oracle(ex, (64, 32), seed=0)
    assert out.shape == (32, 64)
    assert abs(out.mean() - ex.mean()) < 0.02


def test_seeded_determinism():
    ex = _colour_example()
    a = gaussian_oracle(ex, (70, 60), seed=5)
    b = gaussian_oracle(ex, (70, 60), seed=5)
    c = gaussian_oracle(ex, (70, 60), seed=6)
    assert np.array_equal(a, b)
    assert np.abs(a - c).mean() > 0.01


def test_scores_over_seeds():
    ex = _colour_example()
    r = oracle_scores(ex, (96, 96), seeds=(0, 1), smoothing=1.5)
    assert len(r["log_spectrum_seeds"]) == 2 and r["log_spectrum_seeds"][0] != r[
        "log_spectrum_seeds"][1]
    assert r["log_spectrum"] == pytest.approx(np.mean(r["log_spectrum_seeds"]))
    # A field with the example's smoothed spectrum is far closer than white noise.
    white = np.clip(0.5 + 0.1 * np.random.default_rng(0).standard_normal((96, 96, 3)), 0, 1)
    from mi_gabor.measure import spectral_distances
    assert r["log_spectrum"] < 0.5 * spectral_distances(ex, white)["log_spectrum"]


def test_exact_histogram_gives_the_examples_pca_histograms():
    ex = _colour_example()
    img = random_phase_noise(ex, (80, 72), seed=1)
    out = exact_histogram(img, ex)
    assert out.shape == img.shape
    pca = decorrelate(ex)
    mine = (out - np.asarray(pca.transform.mean)) @ pca.transform.matrix()
    for c in range(3):  # the quantiles of the example's channel, on more pixels
        q = np.linspace(0.02, 0.98, 25)
        np.testing.assert_allclose(np.quantile(mine[..., c], q),
                                   np.quantile(pca.channels[..., c], q), atol=5e-3)
    # Rank order is kept: the map is monotone per channel.
    first = (img - np.asarray(pca.transform.mean)) @ pca.transform.matrix()[:, 0]
    order = np.argsort(first.ravel())
    assert np.all(np.diff(mine[..., 0].ravel()[order]) >= -1e-12)
    gray = exact_histogram(img[..., 0], ex[..., 0])
    np.testing.assert_allclose(np.quantile(gray, q), np.quantile(ex[..., 0], q), atol=5e-3)
    with pytest.raises(MiGaborError, match="like with like"):
        exact_histogram(img, ex[..., 0])


def test_oracle_structure_over_seeds():
    ex = _colour_example()
    r = oracle_structure(ex, (96, 96), seeds=(0, 1, 2))
    assert len(r["structure_seeds"]) == 3
    assert r["structure"] == pytest.approx(np.mean(r["structure_seeds"]))
    assert r["structure_std"] == pytest.approx(np.std(r["structure_seeds"], ddof=1))
    # The example is itself a Gaussian field (through a clip): its oracle is near it.
    assert 0 < r["structure"] < 0.1
    assert oracle_structure(ex, (96, 96), seeds=(0,))["structure_std"] == 0.0


@pytest.mark.parametrize("kwargs, match", [
    ({"smoothing": -1.0}, "smoothing"),
    ({"smoothing": float("nan")}, "smoothing"),
])
def test_bad_smoothing(kwargs, match):
    with pytest.raises(MiGaborError, match=match):
        gaussian_oracle(_colour_example(), (32, 32), **kwargs)


def test_bad_example():
    with pytest.raises(MiGaborError, match="shape"):
        gaussian_oracle(np.zeros((8, 8, 2)), (32, 32))
    with pytest.raises(MiGaborError, match="non-finite"):
        gaussian_oracle(np.full((8, 8), np.nan), (32, 32))
