"""Fidelity metrics: each gives its known value on constructed cases and tells them apart."""

import math

import numpy as np
import pytest
from scipy import ndimage

from mi_gabor.comparisons.fidelity import (
    fidelity_metrics,
    orientation_difference,
    out_of_gamut_fraction,
    radial_frequency_ratio,
    spectrum_tv,
    structure,
    verbatim_fraction,
)
from mi_gabor.comparisons.random_phase import random_phase_noise


def _noise(size=64, seed=0, sigma=1.5):
    img = ndimage.gaussian_filter(np.random.default_rng(seed).normal(size=(size, size)), sigma,
                                  mode="wrap")
    return 0.5 + 0.15 * img / img.std()


def _stripes(angle_deg, size=64, period=6.0, seed=0):
    y, x = np.mgrid[0:size, 0:size].astype(float)
    t = math.radians(angle_deg)
    phase = 2 * math.pi * (x * math.cos(t) + y * math.sin(t)) / period
    jitter = 0.02 * np.random.default_rng(seed).normal(size=(size, size))
    return 0.5 + 0.3 * np.cos(phase) + jitter


def test_verbatim_copies_are_found_at_any_offset_and_only_them():
    ex = _noise()
    assert verbatim_fraction(ex, ex) == 1.0
    # A toroidal shift and a tiling are still copies, at any offset.
    shifted = np.roll(ex, (13, 29), axis=(0, 1))
    assert verbatim_fraction(ex, np.tile(shifted, (2, 2))) == 1.0
    # 3/255 brighter is not a copy (tolerance 2/255); 1/255 is.
    assert verbatim_fraction(ex, shifted + 3 / 255) == 0.0
    assert verbatim_fraction(ex, shifted + 1 / 255) == 1.0
    # Random phase keeps the spectrum, copies nothing.
    assert verbatim_fraction(ex, random_phase_noise(ex, (128, 128), seed=1)) == 0.0
    # Half the patches copied.
    half = random_phase_noise(ex, (64, 64), seed=2)
    half[:32] = shifted[:32]
    assert verbatim_fraction(ex, half) == pytest.approx(0.5)


def test_flat_patches_are_not_counted_as_copies():
    # An example half flat (as brick's mortar and faces), half noise: a flat synthesis
    # matches the flat half at every patch, and proves nothing; noise is not copied.
    ex = _noise()
    ex[:, :32] = 0.5
    flat = np.full((64, 64), 0.5) + 0.5 / 255 * np.random.default_rng(3).normal(size=(64, 64))
    assert verbatim_fraction(ex, flat) == 0.0
    other = random_phase_noise(_noise(seed=4), (64, 64), seed=5)
    other[:, :32] = 0.5  # flat where the example is flat, new noise elsewhere
    assert verbatim_fraction(ex, other) == 0.0
    # ...while a copy of the textured half still counts, among the patches with detail.
    copy = other.copy()
    copy[:, 32:] = ex[:, 32:]
    assert verbatim_fraction(ex, copy) == 1.0
    # A copy of the example with its flat half: half its patches are flat, all the others
    # copied.
    assert verbatim_fraction(ex, ex) == 1.0


def test_out_of_gamut_counts_only_foreign_colours():
    rng = np.random.default_rng(0)
    ex = np.stack([0.6 + 0.05 * rng.normal(size=(32, 32)), 0.4 + 0.05 * rng.normal(size=(32, 32)),
                   np.full((32, 32), 0.2)], axis=-1)
    assert out_of_gamut_fraction(ex, ex) == 0.0
    out = ex[rng.permutation(32)].copy()
    out[:8] = (0.1, 0.2, 0.9)  # blue: far from every brown
    assert out_of_gamut_fraction(ex, out) == pytest.approx(0.25)
    out[:8] = ex[:8] + 0.01  # within a few Delta E
    assert out_of_gamut_fraction(ex, out) == 0.0


def test_radial_frequency_ratio_says_blurred():
    ex = _noise(sigma=0.7)
    assert radial_frequency_ratio(ex, ex) == pytest.approx(1.0)
    assert radial_frequency_ratio(ex, random_phase_noise(ex, (128, 128))) == pytest.approx(
        1.0, abs=0.05)
    assert radial_frequency_ratio(ex, ndimage.gaussian_filter(ex, 1.5)) < 0.7


def test_structure_tensor_anisotropy_and_orientation():
    an, angle = structure(_stripes(30))
    assert an > 0.9 and orientation_difference(angle, 30) < 3  # central differences: 2.3
    an_iso, _ = structure(_noise())
    assert an_iso < 0.15
    m = fidelity_metrics(_stripes(30), _stripes(120, seed=1))
    assert m["orientation_difference_deg"] == pytest.approx(90, abs=3)
    assert abs(m["anisotropy_difference"]) < 0.05
    assert fidelity_metrics(_stripes(30), _noise())["anisotropy_difference"] < -0.7
    assert orientation_difference(175, 5) == pytest.approx(10)


def test_spectrum_tv():
    ex = _stripes(30)
    assert spectrum_tv(ex, ex) == 0.0
    assert spectrum_tv(ex, random_phase_noise(ex, (128, 128))) < 0.25
    assert spectrum_tv(ex, _stripes(120)) > 0.6
