"""XOR ellipse fitting: recovery of rasterised ellipses, the second-ellipse rule, symmetry."""

import math

import numpy as np
import pytest

from mi_gabor.analysis.ellipse_fit import (
    Ellipse,
    ellipse_iou,
    fit_ellipses,
    moment_ellipse,
    rasterize,
)
from mi_gabor.errors import MiGaborError


def _angle_diff(a, b):
    """Difference of two axis directions, degrees in [-90, 90)."""
    return math.degrees((a - b + math.pi / 2) % math.pi - math.pi / 2)


def _assert_close(found: Ellipse, true: Ellipse, centre_px=0.35, radius_px=0.6, angle_deg=2.0):
    """Within what the pixel grid can tell: a rasterised ellipse is the same set of
    pixels for radii a fraction of a pixel apart."""
    assert np.hypot(*(np.subtract(found.centre, true.centre))) < centre_px, (found, true)
    np.testing.assert_allclose(found.radii, true.radii, atol=radius_px, rtol=0)
    assert abs(_angle_diff(found.angle, true.angle)) < angle_deg, (found, true)


@pytest.mark.parametrize("seed", range(5))
def test_a_rasterised_ellipse_is_recovered(seed):
    rng = np.random.default_rng(seed)
    true = Ellipse((rng.uniform(25, 40), rng.uniform(25, 40)),
                   (rng.uniform(8, 16), rng.uniform(3, 6)), rng.uniform(-1.5, 1.5))
    true = Ellipse.from_covariance(true.centre, true.covariance())  # canonical form
    mask = rasterize(true, (64, 64))
    fit = fit_ellipses(mask)
    assert len(fit.ellipses) == 1  # a second ellipse cannot halve a near-zero XOR
    _assert_close(fit.ellipses[0], true)
    assert fit.xor <= 0.03 * mask.sum()  # the true ellipse has 0
    assert fit.area == mask.sum()


@pytest.mark.parametrize("seed", range(3))
def test_the_moment_ellipse_of_a_rasterised_ellipse_is_that_ellipse(seed):
    # The spectral method's proposals: no search, but a filled ellipse's moments give it
    # back to within the pixel grid (a rotated or shifted one would fail).
    rng = np.random.default_rng(seed)
    true = Ellipse((rng.uniform(25, 40), rng.uniform(25, 40)),
                   (rng.uniform(8, 16), rng.uniform(3, 6)), rng.uniform(-1.5, 1.5))
    true = Ellipse.from_covariance(true.centre, true.covariance())
    mask = rasterize(true, (64, 64))
    fit = moment_ellipse(mask)
    assert len(fit.ellipses) == 1 and fit.area == mask.sum()
    _assert_close(fit.ellipses[0], true)
    assert fit.xor <= 0.06 * mask.sum()
    sym = rasterize(Ellipse((0.0, 0.0), (11.0, 4.0), 0.5), (64, 64), origin=(32, 32))
    centred = moment_ellipse(sym, symmetric=True, origin=(32, 32))
    assert centred.ellipses[0].centre == (0.0, 0.0)
    _assert_close(centred.ellipses[0], Ellipse((0.0, 0.0), (11.0, 4.0), 0.5))


def test_two_separate_ellipses_give_two():
    a = Ellipse((20, 30), (10, 3), 0.3)
    b = Ellipse((44, 30), (8, 4), -0.9)
    mask = rasterize([a, b], (64, 72))
    fit = fit_ellipses(mask)
    assert len(fit.ellipses) == 2
    assert fit.xor * 2 <= fit.xor_single
    found = sorted(fit.ellipses, key=lambda e: e.centre[0])
    _assert_close(found[0], a)
    _assert_close(found[1], b)
    one = fit_ellipses(mask, max_ellipses=1)
    assert len(one.ellipses) == 1 and one.xor == fit.xor_single


def test_min_gain_decides_whether_the_second_ellipse_stays():
    # Two overlapping ellipses: the second one lowers the XOR, but not 100-fold.
    mask = rasterize([Ellipse((30, 30), (14, 5), 0.0), Ellipse((30, 30), (5, 12), 0.0)],
                     (64, 64))
    two = fit_ellipses(mask, min_gain=2.0)
    assert len(two.ellipses) == 2 and two.xor * 2 <= two.xor_single
    strict = fit_ellipses(mask, min_gain=100.0)
    assert len(strict.ellipses) == 1


def test_a_symmetric_area_is_fitted_by_a_centred_ellipse():
    true = Ellipse((0.0, 0.0), (11.0, 4.0), 0.5)
    mask = rasterize(true, (64, 64), origin=(32, 32))
    fit = fit_ellipses(mask, symmetric=True, origin=(32, 32))
    assert fit.symmetric and len(fit.ellipses) == 1
    assert fit.ellipses[0].centre == (0.0, 0.0)
    _assert_close(fit.ellipses[0], true)


def test_two_lobes_joined_through_the_origin_give_a_mirrored_pair():
    lobe = Ellipse((7.0, 3.0), (8.0, 3.0), 0.4)
    mask = rasterize(lobe, (64, 64), origin=(32, 32), symmetric=True)
    assert mask[32, 32]  # one connected, point-symmetric area
    fit = fit_ellipses(mask, symmetric=True, origin=(32, 32))
    assert len(fit.ellipses) == 2
    pair = [e for e in fit.ellipses if e.centre != (0.0, 0.0)]
    assert len(pair) == 1
    e = pair[0] if pair[0].centre[0] > 0 else pair[0].mirrored()
    _assert_close(e, lobe, centre_px=0.6, radius_px=1.0, angle_deg=4.0)
    redraw = rasterize(fit.ellipses, (64, 64), origin=(32, 32), symmetric=True)
    assert (redraw ^ mask).sum() == fit.xor


def test_ellipse_iou():
    a = Ellipse((0.0, 0.0), (4.0, 4.0), 0.0)
    assert ellipse_iou(a, a) == pytest.approx(1.0)
    assert ellipse_iou(a, a.scaled(0.5)) == pytest.approx(0.25, abs=0.03)
    assert ellipse_iou(a, Ellipse((20.0, 0.0), (4.0, 4.0), 0.0)) == 0.0


def test_ellipse_maps_and_canonical_form():
    e = Ellipse.from_covariance((1.0, 2.0), Ellipse((0, 0), (2.0, 5.0), 0.2).covariance())
    assert e.radii[0] >= e.radii[1] and -math.pi / 2 <= e.angle < math.pi / 2
    assert e.radii == pytest.approx((5.0, 2.0))
    assert _angle_diff(e.angle, 0.2 + math.pi / 2) == pytest.approx(0.0, abs=1e-9)
    t = e.transformed(np.diag([2.0, 2.0]))
    assert t.centre == pytest.approx((2.0, 4.0)) and t.radii == pytest.approx((10.0, 4.0))


def test_bad_input_is_an_error():
    with pytest.raises(MiGaborError, match="non-empty"):
        fit_ellipses(np.zeros((8, 8), bool))
    mask = rasterize(Ellipse((4, 4), (2, 2), 0), (8, 8))
    with pytest.raises(MiGaborError, match="max_ellipses_per_area"):
        fit_ellipses(mask, max_ellipses=3)
    with pytest.raises(MiGaborError, match="min_gain"):
        fit_ellipses(mask, min_gain=0.5)
