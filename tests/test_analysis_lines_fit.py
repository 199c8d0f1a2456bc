"""The lines kind's fit (analysis.lines_fit): its closed-form pieces, and the analysis
keeps a lines layer where it lowers the structure distance (carpet) and none on a
Gaussian example."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mi_gabor.analysis import analyze
from mi_gabor.analysis import lines_fit as lf
from mi_gabor.descriptor import GaborNoise
from mi_gabor.measure import band_statistics, structure_distance
from mi_gabor.texture import synthesize

from .helpers import gray_descriptor


def test_a_lowpassed_lobe_is_the_product_of_the_two_gaussians():
    theta = np.array([[math.log(2.0), 0.08, -0.03, math.log(0.03), math.log(0.012), 0.6]])
    fc = 0.05
    out = lf.lowpass_lobes(theta, fc)[0]
    # numerically: N(f; c, C) exp(-|f|^2 / 2 fc^2) on a fine grid
    f = np.linspace(-0.4, 0.4, 801)
    fx, fy = np.meshgrid(f, f)
    c, s = math.cos(0.6), math.sin(0.6)
    u = c * (fx - 0.08) + s * (fy + 0.03)
    v = -s * (fx - 0.08) + c * (fy + 0.03)
    lobe = np.exp(-0.5 * ((u / 0.03) ** 2 + (v / 0.012) ** 2)) / (2 * math.pi * 0.03 * 0.012)
    prod = 2.0 * lobe * np.exp(-(fx**2 + fy**2) / (2 * fc**2))
    mass = prod.sum() * (f[1] - f[0]) ** 2
    mx, my = (np.sum(prod * g) / prod.sum() for g in (fx, fy))
    assert math.exp(out[0]) == pytest.approx(mass, rel=1e-3)
    assert (out[1], out[2]) == pytest.approx((mx, my), abs=1e-4)
    cov = np.cov(np.stack([fx.ravel(), fy.ravel()]), aweights=prod.ravel())
    got = np.sort(np.exp(2 * out[3:5]))
    assert got == pytest.approx(np.sort(np.linalg.eigvalsh(cov)), rel=1e-3)


def test_refit_weights_recovers_nonnegative_weights():
    rng = np.random.default_rng(0)
    unit = rng.random((5, 32, 32)) ** 3
    u_true = np.array([1e-3, 4e-3, 0.0, 3e-4, 6e-3])
    fixed = 0.2 * np.einsum("k,khw->hw", u_true, unit)
    target = np.einsum("k,khw->hw", u_true, unit) + fixed
    u = lf.refit_weights(unit, target, fixed, np.ones((32, 32), bool))
    assert np.all(u >= 0) and u == pytest.approx(u_true, abs=2e-5)


def test_carpet_gets_a_lines_layer_that_lowers_its_structure_distance():
    # The bundled carpet (fibres): measured by bench --structure, 1.02 -> 0.87 of the
    # Gaussian oracle's distance at 256^2, seeds 0-3, the spectrum unchanged.
    from mi_gabor import scenes
    from mi_gabor.image_io import read_image

    ex = read_image(scenes.example("carpet"))
    ours, plain = analyze(ex), analyze(ex, lines=False)
    assert ours.n_layers() == {"lines": 1} and plain.n_layers() == {}
    assert ours.channels[0].layers and not ours.channels[1].layers
    ref = band_statistics(ex)

    def distance(d):
        return np.mean([structure_distance(ref, np.clip(synthesize(d, 192, 192, seed=s), 0, 1))
                        for s in (5, 6)])

    assert distance(ours) < 0.95 * distance(plain)


def test_a_gaussian_example_gets_no_lines_layer():
    d = gray_descriptor([GaborNoise(0.3, 0.05, 0.3, (2.0, 1.0), 0.4, 0.08, 16),
                         GaborNoise(0.1, 0.0, 0.0, (1.0, 1.0), 0.0, 0.3, 16)], seed=2)
    v = synthesize(d, 128, 128, stage="noise")[..., 0].astype(np.float64)
    ex = np.clip(0.5 + 0.2 * v / v.std(), 0.0, 1.0)
    assert analyze(ex).n_layers() == {}
