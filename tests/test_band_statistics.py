"""Band statistics and the structure distance: Gaussian fields read as Gaussian, lines and
spots far from it, a texture against its own tiling near 0, no seam measured."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from mi_gabor import scenes
from mi_gabor.band_statistics import (
    GAUSSIAN_KURTOSIS,
    GROUPS,
    ORIENTATIONS,
    RAYLEIGH_CV,
    SCALES,
    band_responses,
)
from mi_gabor.comparisons.gaussian_oracle import oracle_structure
from mi_gabor.comparisons.random_phase import random_phase_noise
from mi_gabor.errors import MiGaborError
from mi_gabor.image_io import read_image
from mi_gabor.measure import band_statistics, structure_distance, structure_distances


def _field(shape, seed, f0=0.12, theta=0.5, bw=0.03) -> np.ndarray:
    """A periodic Gaussian field: white noise through an oriented band-pass lobe pair."""
    rng = np.random.default_rng(seed)
    fy = np.fft.fftfreq(shape[0])[:, None]
    fx = np.fft.fftfreq(shape[1])[None, :]
    u = fx * math.cos(theta) + fy * math.sin(theta)
    v = -fx * math.sin(theta) + fy * math.cos(theta)
    g = np.exp(-((np.abs(u) - f0) ** 2 + v**2) / (2 * bw**2))
    return np.real(np.fft.ifft2(np.fft.fft2(rng.standard_normal(shape)) * g))


def _lines(shape, seed, count=14) -> np.ndarray:
    """Thin bright lines at random angles on a dark ground (a blurred line drawing)."""
    rng = np.random.default_rng(seed)
    img = np.zeros(shape)
    y, x = np.mgrid[0:shape[0], 0:shape[1]]
    for _ in range(count):
        t = rng.uniform(0, np.pi)
        d = x * math.cos(t) + y * math.sin(t) - rng.uniform(0, max(shape))
        img += np.exp(-0.5 * (d / 0.8) ** 2)
    return img


def _spots(shape, seed, count=60, torus=False) -> np.ndarray:
    """Sparse small blobs (mode 'wrap' makes the image periodic)."""
    rng = np.random.default_rng(seed)
    img = np.zeros(shape)
    img[rng.integers(0, shape[0], count), rng.integers(0, shape[1], count)] = 1.0
    return gaussian_filter(img, 1.5, mode="wrap" if torus else "reflect")


def _weighted(stats, values) -> float:
    return float(np.sum(stats.energy * values) / np.sum(stats.energy))


@pytest.mark.parametrize("seed", [0, 1])
def test_gaussian_fields_measure_the_gaussian_values(seed):
    for img in (np.random.default_rng(seed).standard_normal((256, 256)),
                _field((256, 256), seed)):
        s = band_statistics(img)
        assert s.kurtosis.shape == s.magnitude_cv.shape == (len(SCALES), ORIENTATIONS)
        # Energy-weighted: a band the field barely reaches has few effective samples.
        assert _weighted(s, np.abs(np.log(s.kurtosis / GAUSSIAN_KURTOSIS))) < 0.05
        assert _weighted(s, np.abs(s.magnitude_cv - RAYLEIGH_CV)) < 0.02
    white = band_statistics(np.random.default_rng(seed).standard_normal((256, 256)))
    np.testing.assert_allclose(white.kurtosis, GAUSSIAN_KURTOSIS, atol=0.2)
    np.testing.assert_allclose(white.magnitude_cv, RAYLEIGH_CV, atol=0.03)


@pytest.mark.parametrize("make", [_lines, _spots])
def test_lines_and_spots_are_far_from_gaussian(make):
    img = make((256, 256), 3)
    s = band_statistics(img)
    assert _weighted(s, s.kurtosis) > 2 * GAUSSIAN_KURTOSIS
    assert _weighted(s, s.magnitude_cv) > 1.5 * RAYLEIGH_CV
    # Its random-phase twin has the same spectrum and Gaussian statistics: it is far, and
    # two twins are near each other.
    twin = random_phase_noise(img, (256, 256), seed=1)
    other = random_phase_noise(img, (256, 256), seed=2)
    far, near = structure_distance(img, twin), structure_distance(twin, other)
    assert far > 0.3
    assert near < 0.25 * far


def test_cross_band_correlations_see_edges():
    """A step edge lights every scale and orientation at once; a Gaussian field with the
    same spectrum does not."""
    rng = np.random.default_rng(4)
    img = np.zeros((192, 192))
    for _ in range(20):
        r, c = rng.integers(0, 180, 2)
        img[r:r + rng.integers(6, 30), c:c + rng.integers(6, 30)] += 1.0
    edges, gauss = band_statistics(img), band_statistics(random_phase_noise(img, (192, 192), 0))
    assert edges.scale_correlation.mean() > gauss.scale_correlation.mean() + 0.15
    assert edges.orientation_correlation.mean() > gauss.orientation_correlation.mean() + 0.15


def test_texture_against_its_own_tiling_is_near_zero():
    tile = _spots((64, 64), 5, count=25, torus=True)  # periodic: tiling adds no seam
    spots = structure_distance(tile, np.tile(tile, (4, 4)))
    twin = structure_distance(tile, random_phase_noise(tile, (256, 256), 0))
    # Not 0: the tile alone is measured with mirrored borders, a band's support wide.
    assert spots < 0.1 * twin
    # A photograph does not tile seamlessly; its tiling is still far nearer than its
    # Gaussian oracle.
    wood = read_image(scenes.example("bark"), min_size=16)
    tiled = structure_distance(wood, np.tile(wood, (3, 3, 1)))
    assert tiled < 0.25 * oracle_structure(wood, (256, 256), seeds=(0, 1))["structure"]


def test_zero_on_identical_images_and_affine_changes():
    img = _lines((96, 128), 0)
    d = structure_distances(img, img.copy())
    assert set(d) == {"structure", *GROUPS}
    assert all(v == 0.0 for v in d.values())
    assert structure_distance(img, 0.3 + 2.5 * img) == pytest.approx(0.0, abs=1e-9)
    # Colour: measured on the channel mean, so a gray image and its RGB copy agree.
    rgb = np.repeat(img[..., None], 3, axis=2)
    assert structure_distance(img, rgb) == pytest.approx(0.0, abs=1e-12)
    # Seeded inputs give the same figures run after run; the distance is near symmetric
    # between two realisations of one field (its weights are the reference's energies).
    a, b = _field((128, 128), 7), _field((128, 128), 8)
    assert structure_distance(a, b) == structure_distance(a.copy(), b.copy())
    assert structure_distance(a, b) == pytest.approx(structure_distance(b, a), rel=0.2)
    # Reused statistics give the same distance as images.
    assert structure_distance(band_statistics(a), b) == structure_distance(a, b)


def test_mirror_extension_measures_no_seam():
    """A ramp is smooth inside the image; a circular FFT would see a step at its border."""
    x = np.mgrid[0:128, 0:128][1]
    ramp = band_statistics(x / 128.0)
    step = band_statistics((x > 64).astype(float))
    # The mirror leaves a kink (a change of slope), not a step: 1.4e-3 of it, measured.
    assert ramp.energy.sum() < 5e-3 * step.energy.sum()


@pytest.mark.parametrize("degrees", [0, 45, 90, 135])
def test_orientation_convention(degrees):
    """A cosine of frequency f at angle t (from +x towards +y) lights orientation t / 45."""
    y, x = np.mgrid[0:128, 0:128]
    t = math.radians(degrees)
    img = np.cos(2 * np.pi * SCALES[1] * (x * math.cos(t) + y * math.sin(t)))
    energy = np.abs(band_responses(img)) ** 2
    s, o = np.unravel_index(np.argmax(energy.mean(axis=(2, 3))), energy.shape[:2])
    assert (s, o) == (1, degrees // 45)


def test_bad_inputs():
    with pytest.raises(MiGaborError, match="constant"):
        structure_distance(np.full((32, 32), 0.5), _lines((32, 32), 0))
    bad = _lines((32, 32), 0)
    bad[3, 3] = np.nan
    with pytest.raises(MiGaborError, match="non-finite"):
        band_statistics(bad)
    with pytest.raises(MiGaborError, match="shape"):
        band_statistics(np.zeros((4, 4, 3, 2)))
    # A constant image measured against a texture: Gaussian values, a finite distance.
    flat = band_statistics(np.full((32, 32), 0.5))
    assert np.all(flat.kurtosis == GAUSSIAN_KURTOSIS) and np.all(flat.energy == 0)
    assert np.isfinite(structure_distance(_lines((32, 32), 0), np.full((32, 32), 0.5)))
