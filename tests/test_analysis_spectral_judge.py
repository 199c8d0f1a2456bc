"""The judge: predicted Welch spectra and distances of fitted noises, H included, and the
fit's use of it (the polish, the error-driven extra noises)."""

from __future__ import annotations

import numpy as np
import pytest

from mi_gabor.analysis.spectral_fit import fit_channels
from mi_gabor.analysis.spectral_judge import Judge, _cosine_welch
from mi_gabor.analysis.spectral_model import noise_theta
from mi_gabor.descriptor import CosineWave, GaborNoise
from mi_gabor.measure import hann_periodogram, symmetrize, welch_spectrum
from mi_gabor.texture import synthesize

from .helpers import gray_descriptor

NOISES = (GaborNoise.from_spectral_ellipse((0.12, 0.05), (0.02, 0.05), 0.4, 0.08),
          GaborNoise.from_spectral_ellipse((0.0, 0.0), (0.04, 0.04), 0.0, 0.05))


def _noise_image(size: int, seed: int = 0) -> np.ndarray:
    # The noise sum before H, so gray_descriptor's H does not matter.
    desc = gray_descriptor(NOISES, seed=seed, size=size)
    return synthesize(desc, size, size, stage="noise")[..., 0]


def _thetas():
    return np.array([noise_theta(n) for n in NOISES])


def test_welch_window_is_scipys_periodic_hann():
    # measure.welch_spectrum writes the window out (scipy.signal's import is slow).
    from scipy.signal.windows import hann

    x = np.random.default_rng(0).random((40, 40))
    crop = 16
    win = np.outer(hann(crop, sym=False), hann(crop, sym=False))
    crops = [x[i:i + crop, j:j + crop] for i in (0, 8, 16, 24) for j in (0, 8, 16, 24)]
    want = np.mean([np.abs(np.fft.fft2((c - (c * win).sum() / win.sum()) * win)) ** 2
                    for c in crops], axis=0) / (win * win).sum()
    np.testing.assert_allclose(welch_spectrum(x, crop)[0], want, rtol=1e-10, atol=1e-20)


def test_predicted_spectrum_is_the_measured_welch_spectrum():
    # The expected Welch spectrum of a synthesis: measured on a large one (many crops).
    big = _noise_image(512, seed=3)
    judge = Judge(_noise_image(128)[..., None], np.ones((3, 1)), [[]], gray=True)
    predicted = judge.channel_spectrum(_thetas())
    measured = welch_spectrum(big, judge.crop)[0]
    strong = predicted > 0.01 * predicted.max()
    assert np.median(np.abs(np.log(measured[strong] / predicted[strong]))) < 0.12
    # Rotated by a quarter turn it is far off: the comparison sees orientation.
    assert np.median(np.abs(np.log(measured[strong] / predicted.T[strong]))) > 0.5


def test_h_aware_spectrum_follows_a_nonlinear_map():
    # A skewed H (here Phi(x / sigma)^4: bounded, as H's values are) spreads energy to
    # self-convolutions of the spectrum; the H-aware prediction follows the measured
    # spectrum where the linear one, scaled to the same variance, falls far short.
    from scipy.special import ndtr

    def skew(x):
        return ndtr(x / x.std()) ** 4

    example = skew(_noise_image(128))
    judge = Judge((example - example.mean())[..., None], np.ones((3, 1)), [[]], gray=True)
    th = _thetas()
    with_h = judge.channel_spectrum_h(th, 0)
    lin = judge.channel_spectrum(th) * with_h.mean() / judge.channel_spectrum(th).mean()
    measured = welch_spectrum(skew(_noise_image(512, seed=5)), judge.crop)[0]
    live = np.ones_like(measured, bool)
    live[0, 0] = False
    floor = 1e-3 * measured[live].mean()  # the log distance's floor

    def err(p):
        return np.median(np.abs(np.log((measured[live] + floor) / (p[live] + floor))))

    # Measured 0.11 and 1.96 (natural log), variance within 2 %.
    assert err(with_h) < 0.2
    assert err(with_h) < 0.25 * err(lin)
    assert with_h.mean() == pytest.approx(measured.mean(), rel=0.05)


def test_cosine_welch_is_the_measured_one():
    size, c = 256, 32
    wave = CosineWave(0.2, (5.3 / c, -2.6 / c), 0.4)
    y, x = np.mgrid[0:size, 0:size]
    img = wave.amplitude * np.cos(2 * np.pi * (wave.frequency[0] * x + wave.frequency[1] * y)
                                  + wave.phase)
    predicted = _cosine_welch(wave, c)
    measured = welch_spectrum(img, c)[0]
    strong = predicted > 1e-2 * predicted.max()
    assert np.median(np.abs(measured[strong] / predicted[strong] - 1)) < 0.1


@pytest.mark.parametrize("tv_weight", [0.0, 1.0])
def test_loss_gradient_is_the_finite_difference(tv_weight):
    rng = np.random.default_rng(1)
    rgb = rng.random((64, 64, 3))
    values = rgb - rgb.mean(axis=(0, 1))
    mixing = np.linalg.qr(rng.standard_normal((3, 3)))[0]
    judge = Judge(values @ mixing, mixing, [[], [], []])
    th = [_thetas(), _thetas()[1:] * [1, 0, 0, 1.2, 1, 1], _thetas()[:1]]
    value, grads = judge.loss_h(th, tv_weight)
    assert value == pytest.approx(judge.judged(th)[0] + tv_weight * judge.judged(th)[1])
    for k in range(3):
        for i in range(len(th[k])):
            for p in (0, 1, 3, 5):
                if th[k][i, 1] == 0 and p == 1:
                    continue
                up = [t.copy() for t in th]
                dn = [t.copy() for t in th]
                up[k][i, p] += 1e-6
                dn[k][i, p] -= 1e-6
                num = (judge.loss_h(up, tv_weight)[0] - judge.loss_h(dn, tv_weight)[0]) / 2e-6
                assert grads[k][i, p] == pytest.approx(num, rel=1e-3, abs=1e-7)


def test_judge_makes_the_fit_closer_and_extra_noises_are_bounded():
    example = _noise_image(128, seed=0)
    power = symmetrize(hann_periodogram(example)[0])
    judge = Judge(example[..., None], np.ones((3, 1)), [[]], gray=True)
    (plain,) = fit_channels([power], [[]], budget=1)
    (judged,) = fit_channels([power], [[]], budget=1, judge=judge, extra=0)
    (more,) = fit_channels([power], [[]], budget=1, judge=judge, extra=1)
    d_plain = judge.judged([plain.thetas])[0]
    assert judge.judged([judged.thetas])[0] <= d_plain
    assert len(judged.thetas) == 1 and len(more.thetas) <= 2
    # The example has two noises: the extra one is taken, and it helps.
    assert len(more.thetas) == 2
    assert judge.judged([more.thetas])[0] < 0.97 * judge.judged([judged.thetas])[0]


def test_extra_noises_stop_at_the_cap():
    example = _noise_image(128, seed=0)
    power = symmetrize(hann_periodogram(example)[0])
    judge = Judge(example[..., None], np.ones((3, 1)), [[]], gray=True)
    asked = []

    def cap():
        asked.append(1)
        return 1

    (fit,) = fit_channels([power], [[]], budget=1, judge=judge, extra=2, cap=cap)
    # The judge would keep a second noise (test above); the cap, asked once, forbids it.
    assert len(fit.thetas) == 1 and asked == [1]
    fit_channels([power], [[]], budget=1, judge=judge, extra=0, cap=cap)  # no extension
    assert asked == [1]


def test_default_analysis_has_no_more_noises_than_the_paper():
    from mi_gabor import scenes
    from mi_gabor.analysis import analyze
    from mi_gabor.image_io import read_image

    # Denim takes extra noises (3 proposals; measured 6 with the paper's 6).
    ex = read_image(scenes.example("denim"), min_size=16)
    ours, paper = analyze(ex), analyze(ex, method="paper")
    assert 3 < ours.n_noises() <= paper.n_noises()
