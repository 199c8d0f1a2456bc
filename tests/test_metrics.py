"""Texture metrics: zero on identical images, floor and ceiling, orientation, scales."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from mi_gabor.comparisons.metrics import KEYS, ciede2000, compare, references
from mi_gabor.comparisons.random_phase import random_phase_noise
from mi_gabor.errors import MiGaborError
from mi_gabor.measure import (
    N_ANGLES,
    _angular_bins,
    angular_profile_distance,
    crop_size,
    log_spectrum_distance,
    radial_profile_distance,
    wasserstein1,
    welch_spectrum,
)

DISTANCES = ("log_spectrum", "radial_profile", "angular_profile", "structure", "structure_ratio",
             "wasserstein1", "ciede2000")


def _oriented(shape, f0, theta, bw, seed, channels=0) -> np.ndarray:
    """Periodic band-pass noise around frequency f0 at angle theta (from +x towards +y)."""
    rng = np.random.default_rng(seed)
    full = shape + ((channels,) if channels else ())
    noise = rng.standard_normal(full)
    fy = np.fft.fftfreq(shape[0])[:, None]
    fx = np.fft.fftfreq(shape[1])[None, :]
    u = fx * np.cos(theta) + fy * np.sin(theta)
    v = -fx * np.sin(theta) + fy * np.cos(theta)
    g = np.exp(-((np.abs(u) - f0) ** 2 + v**2) / (2 * bw**2))
    if channels:
        g = g[..., None]
    out = np.real(np.fft.ifft2(np.fft.fft2(noise, axes=(0, 1)) * g, axes=(0, 1)))
    return 0.5 + 0.15 * out / out.std()


@pytest.fixture(scope="module")
def texture() -> np.ndarray:
    img = _oriented((128, 128), 0.1, math.radians(30), 0.025, seed=0, channels=3)
    img[..., 1] = 0.5 * img[..., 0] + 0.5 * img[..., 1]
    return img


def test_identical_images_score_zero(texture):
    m = compare(texture, texture.copy())
    for k in DISTANCES:
        assert m[k] == pytest.approx(0.0, abs=1e-12), k
    gray = texture[..., 0]
    g = compare(gray, gray.copy())
    assert all(g[k] == pytest.approx(0.0, abs=1e-12) for k in DISTANCES)


def test_keys_are_stable(texture):
    m = compare(texture, texture, nbytes=1234, seconds=0.5)
    assert set(KEYS) | {"wasserstein1_ch0", "wasserstein1_ch1", "wasserstein1_ch2"} == set(m)
    assert m["bytes"] == 1234.0 and m["seconds"] == 0.5
    bare = compare(texture[..., 0], texture[..., 0])
    assert set(KEYS) | {"wasserstein1_ch0"} == set(bare)
    assert math.isnan(bare["bytes"]) and math.isnan(bare["seconds"])


def test_floor_below_ceiling(texture):
    refs = references(texture, (192, 160), seed=0)
    rpn, pair, white = refs["rpn"], refs["rpn_pair"], refs["white_noise"]
    for k in ("log_spectrum", "radial_profile", "angular_profile"):
        assert rpn[k] < 0.4 * white[k], k
        assert pair[k] < 0.4 * white[k], k
    # Band-pass against flat: white noise is far on the log spectrum (decades)...
    assert white["log_spectrum"] > 1.0
    # ...while its value histogram is the example's.
    assert white["wasserstein1"] < 0.01
    assert "bytes" not in rpn


def test_structure_ratio_reads_against_the_gaussian_oracle(texture):
    """A Gaussian field scores about the oracle's 1; spots with its spectrum far above."""
    rpn = random_phase_noise(texture, (160, 160), seed=3)
    m = compare(texture, rpn)
    assert 0.5 < m["structure_ratio"] < 2.0
    spots = np.zeros((160, 160, 3))
    rng = np.random.default_rng(0)
    spots[rng.integers(0, 160, 40), rng.integers(0, 160, 40)] = 1.0
    spots = 0.3 + gaussian_filter(spots, (2.0, 2.0, 0))
    assert compare(texture, spots)["structure_ratio"] > 3.0
    given = compare(texture, rpn, oracle_structure=2 * m["structure"])
    assert given["structure_ratio"] == pytest.approx(0.5)


def test_rotated_texture_scores_worse_on_orientation(texture):
    other = random_phase_noise(texture, (160, 160), seed=1)  # same spectrum, new phase
    same = angular_profile_distance(texture, other)
    rotated = angular_profile_distance(texture, np.rot90(other))
    assert rotated > 5 * same
    # A rotation keeps the radial profile (up to the estimate's noise).
    assert (
        radial_profile_distance(texture, np.rot90(other))
        < 3 * radial_profile_distance(texture, other) + 0.02
    )


@pytest.mark.parametrize("degrees", [0.0, 30.0, 67.5, 90.0, 135.0, 172.5])
def test_angular_bins_follow_the_texture_convention(degrees):
    """Frequency angle from +x (columns) towards +y (rows): a cosine along that direction
    puts its energy in bin ``degrees / 7.5``."""
    y, x = np.mgrid[0:128, 0:128]
    t = math.radians(degrees)
    img = 0.5 + 0.3 * np.cos(2 * np.pi * 0.2 * (x * np.cos(t) + y * np.sin(t)) + 0.3)
    spectrum = welch_spectrum(img, 64)[0]
    index, n = _angular_bins(64)
    keep = index >= 0
    profile = np.bincount(index[keep], spectrum[keep], minlength=n)
    assert np.argmax(profile) == round(degrees / (180.0 / N_ANGLES)) % N_ANGLES
    assert profile.max() > 0.5 * profile.sum()


def test_radial_profile_sees_blur():
    rng = np.random.default_rng(3)
    broadband = gaussian_filter(rng.random((128, 128)), 0.7, mode="wrap")
    other = random_phase_noise(broadband, (128, 128), seed=2)
    blurred = gaussian_filter(other, 1.5, mode="wrap")
    near = radial_profile_distance(broadband, other)
    assert radial_profile_distance(broadband, blurred) > 5 * near


def test_log_spectrum_is_in_decades():
    rng = np.random.default_rng(0)
    a = 0.5 + 0.1 * rng.standard_normal((96, 96))
    b = 0.5 + 2.0 * (a - 0.5)  # power x 4 at every frequency
    assert log_spectrum_distance(a, b) == pytest.approx(math.log10(4.0), abs=0.005)
    # A constant offset changes no spectral figure (DC is left out).
    shifted = a + 0.2
    assert log_spectrum_distance(a, shifted) < 1e-9
    assert radial_profile_distance(a, shifted) < 1e-9
    assert angular_profile_distance(a, shifted) < 1e-9


def test_welch_normalisation_on_white_noise():
    rng = np.random.default_rng(1)
    img = 0.1 * rng.standard_normal((128, 128, 2))
    s = welch_spectrum(img, 32)
    assert s.shape == (2, 32, 32)
    assert s[:, 0, 0] == pytest.approx([0.0, 0.0], abs=1e-20)
    assert np.mean(s[:, 1:, 1:]) == pytest.approx(0.01, rel=0.03)


def test_crop_size():
    assert crop_size(np.zeros((128, 128)), np.zeros((256, 300))) == 64
    assert crop_size(np.zeros((50, 50, 3)), np.zeros((256, 256, 3))) == 24
    assert crop_size(np.zeros((64, 100)), np.zeros((300, 300))) == 32


def test_wasserstein_of_a_shift_is_the_shift(texture):
    w = wasserstein1(texture, texture + 0.07)
    np.testing.assert_allclose(w, [0.07, 0.07, 0.07], atol=1e-12)
    m = compare(texture, texture - 0.03)
    assert m["wasserstein1"] == pytest.approx(0.03, abs=1e-12)
    assert m["wasserstein1_ch2"] == pytest.approx(0.03, abs=1e-12)


def test_ciede2000():
    black, white = np.zeros((16, 16, 3)), np.ones((16, 16, 3))
    assert ciede2000(black, black) == pytest.approx(0.0, abs=1e-9)
    assert ciede2000(black, white) == pytest.approx(100.0, abs=0.01)
    assert ciede2000(np.zeros((16, 16)), np.ones((16, 16))) == pytest.approx(100.0, abs=0.01)
    # Mean colours average linear light: half black, half white looks like the sRGB
    # value that encodes linear 0.5 (0.7354), not like sRGB 0.5.
    halves = np.zeros((16, 16, 3))
    halves[:, 8:] = 1.0
    mid = 1.055 * 0.5 ** (1 / 2.4) - 0.055
    assert ciede2000(halves, np.full((16, 16, 3), mid)) < 0.01
    assert ciede2000(halves, np.full((16, 16, 3), 0.5)) > 15.0


def test_bad_inputs(texture):
    with pytest.raises(MiGaborError, match="channels"):
        compare(texture, texture[..., 0])
    with pytest.raises(MiGaborError, match="at least 16x16"):
        compare(texture, texture[:10, :10])
    bad = texture.copy()
    bad[3, 3, 1] = np.nan
    with pytest.raises(MiGaborError, match="non-finite"):
        compare(texture, bad)
    with pytest.raises(MiGaborError, match="shape"):
        log_spectrum_distance(np.zeros((4, 4, 4, 4)), np.zeros((4, 4, 4, 4)))
