"""The sampled-frequency noise (one noise per channel, carriers drawn from a table):
its spectrum follows the table, unit variance, no seams, determinism, the format."""

from __future__ import annotations

import base64
import json
import subprocess
import sys

import numpy as np
import pytest

from mi_gabor.descriptor import Channel, ColorTransform, Descriptor, ExampleInfo, HistogramMap
from mi_gabor.errors import MiGaborError
from mi_gabor.measure import welch_spectrum
from mi_gabor.spectral_table import SpectralTable, alias_words, half_plane_shape
from mi_gabor.texture import ProceduralTexture, synthesize

SIDE = 32


def _table(bins: dict[tuple[int, int], float], side: int = SIDE, exponent: float = 1.0,
           impulses: int = 16, blur_bins: float = 1.0) -> SpectralTable:
    """A table with mass ``bins[(kx, ky)]`` (ky >= 0), bandwidth for ``blur_bins``."""
    p = np.zeros(half_plane_shape(side))
    for (kx, ky), v in bins.items():
        p[ky, kx + side // 2] = v
    a = 2.0 * np.sqrt(np.pi) * blur_bins / side
    return SpectralTable.from_probabilities(p, 1.0, a, impulses, exponent)


def _descriptor(table: SpectralTable, seed: int = 0) -> Descriptor:
    return Descriptor(
        ExampleInfo(64, 64, 1, "sampled test"),
        ColorTransform((0.5, 0.5, 0.5), ((1.0,), (1.0,), (1.0,))),
        (Channel((), (), HistogramMap.identity(-4.0, 4.0), table),),
        seed=seed,
    )


def _bump_power(S: np.ndarray, kx: int, ky: int, radius: float = 2.5) -> float:
    """Power of a Welch spectrum within ``radius`` bins of +-(kx, ky)."""
    n = S.shape[0]
    f = np.fft.fftfreq(n) * n
    fy, fx = f[:, None], f[None, :]
    total = 0.0
    for s in (1, -1):
        dx = (fx - s * kx + n / 2) % n - n / 2
        dy = (fy - s * ky + n / 2) % n - n / 2
        total += S[np.hypot(dx, dy) <= radius].sum()
    return float(total)


@pytest.mark.parametrize("exponent, domain", [(1.0, "uv"), (0.5, "uv"), (1.0, "solid"),
                                              (0.5, "solid_time")])
def test_measured_spectrum_follows_the_table(exponent, domain):
    # Three quarters of the power at (6, 3), a quarter at (-9, 7) bins of 1/32 cycle/px;
    # a slice of the 3D and 4D noises has the same 2D spectrum.
    t = _table({(6, 3): 0.75, (-9, 7): 0.25}, exponent=exponent)
    img = np.concatenate([synthesize(_descriptor(t, s), 256, 256, stage="noise",
                                     domain=domain, z=2.5, t=0.7)[..., 0]
                          for s in (1, 2)])
    S = welch_spectrum(img, SIDE)[0]
    a, b = _bump_power(S, 6, 3), _bump_power(S, -9, 7)
    # Nearly all power sits around the two bins (kernel blur 1 bin, window, jitter) ...
    assert (a + b) / S.sum() > 0.85
    # ... in the table's ratio (3), not another one (a wrong bin layout gives 0 or inf)
    assert a / b == pytest.approx(3.0, rel=0.2)


def test_unit_variance_then_weight():
    rng = np.random.default_rng(0)
    p = rng.random(half_plane_shape(SIDE)) ** 4  # a spread, uneven table
    for exponent in (1.0, 0.5):
        t = SpectralTable.from_probabilities(p, 0.3, 0.11, 16, exponent)
        v = synthesize(_descriptor(t), 384, 384, stage="noise")[..., 0]
        assert v.var() == pytest.approx(0.09, rel=0.1)
        v3 = synthesize(_descriptor(t), 256, 256, stage="noise", domain="solid", z=3.0)[..., 0]
        assert v3.var() == pytest.approx(0.09, rel=0.15)


def test_alias_words_reproduce_the_probabilities():
    rng = np.random.default_rng(1)
    p = rng.random(300) ** 3
    p[rng.random(300) < 0.2] = 0.0
    p /= p.sum()
    words = np.asarray(alias_words(p), dtype=np.int64)
    keep, alias = (words & 0xFFFF) / 65536.0, words >> 16
    mass = keep / p.size
    np.add.at(mass, alias, (1.0 - keep) / p.size)
    # Full bins keep with 65535/65536, their own alias: exact up to the 16-bit coin
    np.testing.assert_allclose(mass, p, atol=2.0 / (65536 * p.size))


def test_no_seams_at_cell_borders():
    from mi_gabor.noise import kernel_radius

    from .helpers import border_jumps

    t = _table({(5, 2): 0.5, (-3, 4): 0.5})
    tex = ProceduralTexture(_descriptor(t))
    side = kernel_radius(t.bandwidth) / 2.0  # the 2D sub-cell side
    at_border, elsewhere = border_jumps(tex, side)
    assert np.median(at_border) < 2.0 * np.median(elsewhere) + 1e-4
    assert np.percentile(at_border, 90) < 3.0 * np.percentile(elsewhere, 90) + 1e-4


def test_gradient_matches_finite_differences():
    import drjit.llvm.ad as m

    t = _table({(5, 2): 0.5, (-3, 4): 0.5})
    tex = ProceduralTexture(_descriptor(t))
    rng = np.random.default_rng(2)
    x, y = rng.uniform(0, 200, 300), rng.uniform(0, 200, 300)
    _, (g,) = tex.noise_sum([m.Float(x), m.Float(y)], gradient=True)
    h = 1e-2
    for axis in (0, 1):
        d = [h * (axis == 0), h * (axis == 1)]
        hi = np.asarray(tex.noise_sum([m.Float(x + d[0]), m.Float(y + d[1])])[0])
        lo = np.asarray(tex.noise_sum([m.Float(x - d[0]), m.Float(y - d[1])])[0])
        fd = (hi - lo) / (2 * h)
        err = np.abs(np.asarray(g[axis]) - fd)
        assert np.median(err) < 0.01 * np.median(np.abs(fd)) + 1e-4


_SNIPPET = """
import hashlib
from mi_gabor.variant import ensure_variant
ensure_variant('llvm_ad_rgb')  # and $MI_GABOR_LLVM_TARGET, as in this process
from mi_gabor.descriptor import Descriptor
from mi_gabor.texture import synthesize
d = Descriptor.load({path!r})
print(hashlib.sha256(synthesize(d, 64, 48).tobytes()).hexdigest())
"""


def test_same_bits_in_two_processes_and_round_trip(tmp_path):
    import hashlib

    t = _table({(5, 2): 0.6, (-3, 4): 0.3, (0, 1): 0.1}, exponent=0.5)
    d = _descriptor(t)
    path = tmp_path / "s.json"
    d.save(path)
    data = json.loads(path.read_text())
    assert data["version"] == 3 and "spectrum" in data["channels"][0]
    back = Descriptor.load(path)
    assert back.channels[0].spectrum.levels == t.levels  # exact
    assert back == d.compact() and back.compact().to_json() == back.to_json()
    here = hashlib.sha256(synthesize(back, 64, 48).tobytes()).hexdigest()
    there = subprocess.run([sys.executable, "-c", _SNIPPET.format(path=str(path))],
                           capture_output=True, text=True, check=True).stdout.strip()
    assert here == there
    assert not np.allclose(synthesize(back, 64, 48, seed=5), synthesize(back, 64, 48))


def test_descriptor_without_table_is_still_written_as_version_2():
    from .helpers import rgb_descriptor

    assert json.loads(rgb_descriptor().to_json())["version"] == 2


@pytest.mark.parametrize(
    "change, words",
    [
        (lambda s: s.update(side=31), ["spectrum.side", "even integer"]),
        (lambda s: s.update(side=256), ["spectrum.side", "[4, 128]"]),
        (lambda s: s.update(levels_u8="AAAA"), ["spectrum.levels_u8", "544 bytes"]),
        (lambda s: s.update(levels_u8="not base64!"), ["spectrum.levels_u8", "base64"]),
        (lambda s: s.update(levels_u8=base64.b64encode(bytes(544)).decode()),
         ["spectrum.levels_u8", "non-empty bin"]),
        (lambda s: s.update(bandwidth=5.0), ["spectrum.bandwidth", "[0.001, 1]"]),
        (lambda s: s.update(weight=-1.0), ["spectrum.weight", ">= 0"]),
        (lambda s: s.update(exponent=0.0), ["spectrum.exponent", "(0, 1]"]),
        (lambda s: s.update(impulses_per_cell=65), ["spectrum.impulses_per_cell", "64"]),
        (lambda s: s.update(extra=1), ["spectrum.extra", "not a known field"]),
    ],
)
def test_bad_tables_give_one_line_errors(change, words):
    data = json.loads(_descriptor(_table({(5, 2): 1.0})).to_json())
    change(data["channels"][0]["spectrum"])
    with pytest.raises(MiGaborError) as e:
        Descriptor.from_dict(data, "bad.json")
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith("bad.json: field 'channels[0].")
    for w in words:
        assert w in msg


def test_version_2_file_may_not_hold_a_table():
    data = json.loads(_descriptor(_table({(5, 2): 1.0})).to_json())
    data["version"] = 2
    with pytest.raises(MiGaborError, match=r"channels\[0\]\.spectrum' is not a known field"):
        Descriptor.from_dict(data, "old.json")


def test_tiny_footprint_gives_the_point_value():
    import drjit.llvm.ad as m

    tex = ProceduralTexture(_descriptor(_table({(5, 2): 0.5, (-3, 4): 0.5})))
    rng = np.random.default_rng(4)
    X = [m.Float(rng.uniform(0, 300, 500)), m.Float(rng.uniform(0, 300, 500))]
    tiny = [[m.Float(1e-4), m.Float(0.0)], [m.Float(0.0), m.Float(1e-4)]]
    point = np.asarray(tex.noise_sum(X)[0])
    filt = np.asarray(tex.noise_sum(X, tiny)[0])
    assert np.max(np.abs(filt - point)) < 1e-4 * max(1.0, np.max(np.abs(point)))


@pytest.mark.parametrize("k, sd", [((6, 3), 1.0), ((2, 1), 2.0)])
def test_filtered_variance_matches_the_spectrum_through_the_footprint(k, sd):
    # One bin F0 blurred by the kernel (std s_k = a / (2 sqrt(pi))), seen through an
    # isotropic Gaussian footprint of std sd: Var = int S(f) exp(-4 pi^2 sd^2 |f|^2) df
    # = exp(-4 pi^2 sd^2 |F0|^2 / (1 + 8 pi^2 sd^2 s_k^2)) / (1 + 8 pi^2 sd^2 s_k^2).
    t = _table({k: 1.0})
    f0 = np.hypot(*k) / SIDE
    sk2 = t.bandwidth**2 / (4 * np.pi)
    g = 1.0 + 8 * np.pi**2 * sd**2 * sk2
    expected = np.exp(-4 * np.pi**2 * sd**2 * f0**2 / g) / g
    import drjit.llvm.ad as m

    tex = ProceduralTexture(_descriptor(t))
    n = 256
    idx = np.arange(n * n)
    X = [m.Float(idx % n + 0.5), m.Float(idx // n + 0.5)]
    foot = [[m.Float(sd), m.Float(0.0)], [m.Float(0.0), m.Float(sd)]]
    v = np.asarray(tex.noise_sum(X, foot)[0])
    _, removed, _ = tex.filtered_noise_sum(X, foot)
    assert v.var() == pytest.approx(expected, rel=0.12)
    # What the footprint removed, as the prefiltered H sees it
    assert float(np.asarray(removed[0])[0]) ** 2 == pytest.approx(1.0 - expected, abs=0.03)


def test_plugin_filters_a_sampled_descriptor(tmp_path):
    import mitsuba as mi

    import mi_gabor

    path = tmp_path / "s.json"
    _descriptor(_table({(5, 2): 1.0})).save(path)
    mi.set_variant("llvm_ad_rgb")
    mi_gabor.register()
    for filt in ("gabor", "none"):
        tex = mi.load_dict({"type": "gabor_noise", "filename": str(path), "filter": filt})
        assert f"filter = {filt}" in str(tex)
        assert "0 noises, sampled noise (32x32 table)" in str(tex)  # to_string shows the table


def test_sampled_analysis_recovers_the_spectrum():
    from mi_gabor.analysis import analyze
    from mi_gabor.measure import log_spectrum_distance

    from .helpers import anisotropic_noise, gray_descriptor

    # An example with a known spectrum (one anisotropic Gabor noise, blob away from 0)
    example = synthesize(gray_descriptor([anisotropic_noise()], seed=3), 128, 128,
                         stage="channels")[..., 0]
    # 0.5 +- 3.3 sigma: a realisation can reach a little past [0, 1] (clipped: a few pixels)
    example = np.clip(0.5 + 0.15 * example / example.std(), 0.0, 1.0)
    d = analyze(example, method="sampled")
    assert [c.spectrum is not None and not c.noises for c in d.channels] == [True]
    out = synthesize(d, 256, 256)[..., 0]
    E, S = welch_spectrum(example, 64)[0], welch_spectrum(out, 64)[0]
    # The peak is where the example's is (up to one bin), and the spectra agree overall
    pe = np.unravel_index(np.argmax(E), E.shape)
    ps = np.unravel_index(np.argmax(S), S.shape)
    dist = [min(abs(a - b), 64 - abs(a - b)) for a, b in zip(pe, ps)]
    mirror = [min(abs(a + b) % 64, 64 - abs(a + b) % 64) for a, b in zip(pe, ps)]
    assert max(dist) <= 1 or max(mirror) <= 1
    # Measured 0.30 (random phase of this example: 0.82; the spectral method, whose own
    # family it is: 0.11); the kernel's blur of one bin widens the narrow blob's flanks.
    assert log_spectrum_distance(example, out) < 0.4
    assert out.std() == pytest.approx(example.std(), rel=0.15)


def test_levels_out_of_range_are_named_as_such():
    # A table built in code (not decoded from bytes) can hold a level above 255: the
    # limits say so, not that the table is empty.
    from dataclasses import replace

    from mi_gabor.descriptor_limits import check_limits

    t = _table({(5, 2): 1.0})
    bad = replace(t, levels=(300, *t.levels[1:]))
    with pytest.raises(MiGaborError, match=r"spectrum\.levels_u8' must hold levels in \[0, 255\]"):
        check_limits(_descriptor(bad), "code")
    empty = replace(t, levels=(0,) * len(t.levels))
    with pytest.raises(MiGaborError, match="at least one non-empty bin"):
        check_limits(_descriptor(empty), "code")


@pytest.mark.parametrize("shape", [(5,), (4, 7), (3, 3, 4), (1, 0), (3, 8)])
def test_from_probabilities_refuses_what_is_not_a_half_plane(shape):
    # Odd sides (4 x 7 is the half plane of 7) and non-2D arrays are refused in one
    # sentence, not with a numpy error or a table that the format cannot hold.
    with pytest.raises(MiGaborError, match=r"of shape \(side/2 \+ 1, side\) with an even side"):
        SpectralTable.from_probabilities(np.ones(shape), 1.0, 0.1, 4)
