"""The descriptor: JSON round trip, validation errors, the ellipse convention."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mi_gabor import scenes as bundled
from mi_gabor.descriptor import Descriptor, GaborNoise
from mi_gabor.errors import MiGaborError

from .helpers import legacy_v1_dict, rgb_descriptor


def test_json_round_trip_is_exact(tmp_path):
    d = rgb_descriptor()
    text = d.to_json()
    again = Descriptor.from_json(text)
    assert again == d.compact()
    assert again.to_json() == text  # the stored form is a fixed point
    assert again.compact() == again
    path = tmp_path / "d.json"
    d.save(path)
    assert Descriptor.load(path) == again
    assert path.read_text() == text + "\n"
    assert not list(tmp_path.glob("*.part"))


def test_bundled_handmade_descriptors_load():

    root = bundled.root() / "descriptors"
    for name in ("handmade_isotropic.json", "handmade_anisotropic.json"):
        d = Descriptor.load(root / name)
        assert d.n_noises() >= 1
    assert Descriptor.load(root / "handmade_anisotropic.json").n_cosines() == 1


def _broken(edit):
    data = legacy_v1_dict(rgb_descriptor())
    edit(data)
    return json.dumps(data)


@pytest.mark.parametrize(
    ("edit", "field", "words"),
    [
        (lambda d: d.update(version=99), "version", "versions 1, 2, 3 and 4"),
        (lambda d: d.pop("seed"), "seed", "missing"),
        (lambda d: d.update(colour=1), "colour", "not a known field"),
        (lambda d: d["example"].update(width="64"), "example.width", "integer"),
        (lambda d: d["channels"][0]["noises"][0].update(weight="x"), "channels[0].noises[0].weight",
         "number"),
        (lambda d: d["channels"][0]["noises"][0].update(scale=[1.0, 0.0]),
         "channels[0].noises[0].scale[1]", "> 0"),
        (lambda d: d["channels"][0]["noises"][0].update(scale=[1.0, -2.0]),
         "channels[0].noises[0].scale[1]", "> 0"),
        (lambda d: d["channels"][1]["noises"][0].update(bandwidth=0),
         "channels[1].noises[0].bandwidth", "> 0"),
        (lambda d: d["channels"][0]["histogram"].update(values=[0.0] * 127),
         "channels[0].histogram.values", "128 entries"),
        (lambda d: d["channels"][0]["histogram"].update(values=list(range(128))[::-1]),
         "channels[0].histogram.values", "non-decreasing"),
        (lambda d: d["channels"][0]["histogram"].update(input_range=[1.0, 1.0]),
         "channels[0].histogram.input_range", "increasing"),
        (lambda d: d["color"].update(basis=[[1.0], [1.0], [1.0]]), "color.basis[0]", "3 entries"),
        (lambda d: d.update(format="png"), "format", "mi-gabor-descriptor"),
        (lambda d: d["channels"][0]["cosines"][0].pop("phase"), "channels[0].cosines[0].phase",
         "missing"),
        (lambda d: d["channels"][0]["noises"][0].update(impulses_per_cell=0),
         "channels[0].noises[0].impulses_per_cell", ">= 1"),
    ],
)
def test_each_invalid_field_is_one_clear_error(tmp_path, edit, field, words):
    path = tmp_path / "bad.json"
    path.write_text(_broken(edit))
    with pytest.raises(MiGaborError) as e:
        Descriptor.load(path)
    msg = str(e.value)
    assert str(path) in msg
    assert f"'{field}'" in msg
    assert words in msg
    assert "\n" not in msg


@pytest.mark.parametrize("constant", ["NaN", "Infinity", "-Infinity"])
def test_non_finite_numbers_are_rejected(tmp_path, constant):
    text = rgb_descriptor().to_json().replace('"weight":[0.12', f'"weight":[{constant}', 1)
    assert constant in text
    with pytest.raises(MiGaborError, match="finite"):
        Descriptor.from_json(text, "x.json")


def test_unreadable_and_missing_files(tmp_path):
    with pytest.raises(MiGaborError, match="no such descriptor file"):
        Descriptor.load(tmp_path / "nope.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{ not json")
    with pytest.raises(MiGaborError, match="not valid JSON"):
        Descriptor.load(bad)


def test_spectral_ellipse_inverse():
    rng = np.random.default_rng(0)
    for _ in range(20):
        centre = rng.uniform(-0.3, 0.3, 2)
        radii = rng.uniform(0.003, 0.05, 2)
        angle = rng.uniform(-math.pi, math.pi)
        n = GaborNoise.from_spectral_ellipse(centre, radii, angle)
        c, r, a = n.spectral_ellipse()
        np.testing.assert_allclose(c, centre, atol=1e-12)
        np.testing.assert_allclose(r, radii, rtol=1e-12)
        assert math.isclose(a, angle, abs_tol=1e-12)
        assert min(n.scale) == pytest.approx(1.0)


def test_memory_summary_counts_histograms():
    d = rgb_descriptor()
    nb = d.nbytes()
    assert nb["total"] == sum(v for k, v in nb.items() if k != "total")
    assert nb["histogram"] == 3 * 130 * 4
    assert d.example_nbytes() == 64 * 48 * 3
