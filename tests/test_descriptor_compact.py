"""Compact descriptor files (format version 2): float32 decimals, columns, 16-bit H.

Sizes on disk, what loading a stored file gives back, that old (version 1) files still
load, and that the stored form evaluates like the full-precision one within float32
rounding and H's 16-bit quantization.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from mi_gabor import scenes as bundled
from mi_gabor.app.cli import main
from mi_gabor.descriptor import (
    H_LEVELS,
    HISTOGRAM_BINS,
    VERSION,
    Channel,
    ColorTransform,
    CosineWave,
    Descriptor,
    ExampleInfo,
    GaborNoise,
    HistogramMap,
)
from mi_gabor.errors import MiGaborError
from mi_gabor.texture import synthesize

from .helpers import legacy_v1_dict, rgb_descriptor

DATA = Path(__file__).parent / "data"


def _random_descriptor(seed: int = 7) -> Descriptor:
    """Full float64 parameters and a curved H, unlike anything already float32."""
    rng = np.random.default_rng(seed)
    basis = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    channels = []
    for _ in range(3):
        noises = tuple(
            GaborNoise(float(rng.uniform(0.02, 0.1)), float(rng.uniform(0, 0.15)),
                       float(rng.uniform(-math.pi, math.pi)), (float(rng.uniform(1, 4)), 1.0),
                       float(rng.uniform(-math.pi, math.pi)), float(rng.uniform(0.04, 0.1)), 8)
            for _ in range(3)
        )
        fx, fy = rng.uniform(-0.2, 0.2, 2).tolist()
        cos = (CosineWave(float(rng.uniform(0, 0.05)), (fx, fy), float(rng.uniform(0, 6))),)
        lo, hi = sorted(rng.uniform(-0.5, 0.5, 2).tolist())
        values = np.sort(rng.normal(0, 0.3, HISTOGRAM_BINS)) ** 3
        channels.append(Channel(noises, cos, HistogramMap((lo, hi), tuple(values.tolist()))))
    return Descriptor(ExampleInfo(64, 64, 3, "random"),
                      ColorTransform(tuple(rng.uniform(0.2, 0.8, 3).tolist()),
                                     tuple(tuple(r) for r in basis.tolist())),
                      tuple(channels), seed=5)


def _quantization_bound(d: Descriptor) -> float:
    """Largest RGB change that H's 16-bit steps allow (half a step per channel, through the
    colour basis), plus float32 rounding of everything else."""
    spans = np.array([max(c.histogram.values) - min(c.histogram.values) for c in d.channels])
    return float((np.abs(d.color.matrix()) @ (spans / (2 * H_LEVELS))).max()) + 1e-5


def _floats(obj):
    if isinstance(obj, float):
        yield obj
    elif isinstance(obj, dict):
        for v in obj.values():
            yield from _floats(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _floats(v)


@pytest.mark.parametrize("name", bundled.names("descriptor"))
def test_bundled_descriptors_are_compact(name):
    path = bundled.descriptor(name)
    text = path.read_text()
    data = json.loads(text)
    # No sampled-spectrum table: version 2 (readable by older mi-gabor) unless it has
    # format-4 layers (the default analysis's lines)
    layered = any("layers" in ch for ch in data["channels"])
    assert data["version"] == (4 if layered else 2) and VERSION == 4
    assert path.stat().st_size <= 4096, f"{name}: {path.stat().st_size} bytes"
    assert text.count("\n") == 1  # one line
    for ch in data["channels"]:
        assert len(json.dumps(ch["histogram"], separators=(",", ":"))) <= 512
    # every float is the shortest decimal of a float32 value
    for x in _floats(data):
        assert float(str(np.float32(x))) == x
    assert text == Descriptor.load(path).to_json() + "\n"  # re-saved, not hand-edited


def test_floats_are_the_shortest_float32_decimals():
    d = _random_descriptor()
    data = json.loads(d.to_json())
    floats = list(_floats(data))
    assert len(floats) > 40
    for x in floats:
        digits = len(repr(x).lstrip("-").replace(".", "").lstrip("0").split("e")[0])
        assert digits <= 9  # float32 needs at most 9 significant digits
    w = d.channels[0].noises[0].weight
    stored = data["channels"][0]["noises"]["weight"][0]
    assert stored != w and abs(stored - w) <= abs(w) * 2.0**-24  # float32 rounding only


def test_stored_form_evaluates_like_the_full_precision_one(tmp_path):
    d = _random_descriptor()
    d.save(tmp_path / "d.json")
    stored = Descriptor.load(tmp_path / "d.json")
    for a, b in zip(d.channels, stored.channels):
        span = max(a.histogram.values) - min(a.histogram.values)
        err = np.abs(np.subtract(a.histogram.values, b.histogram.values)).max()
        assert 0 < err <= span / (2 * H_LEVELS) * (1 + 1e-6)  # quantized, half a step at most
        assert np.all(np.diff(b.histogram.values) >= 0)
    full = synthesize(d, 96, 96)
    small = synthesize(stored, 96, 96)
    diff = np.abs(full - small).max()
    assert 0 < diff <= _quantization_bound(d), diff
    assert full.std() > 100 * _quantization_bound(d)  # the bound is small against the texture


def test_version_1_files_still_load_and_evaluate_like_their_resaved_form(tmp_path):
    # the bundled wood as it was before the bundle was re-saved in version 2
    old = Descriptor.load(DATA / "wood_v1.json")
    assert old.version == 1
    old.save(tmp_path / "wood.json")
    new = Descriptor.load(tmp_path / "wood.json")
    assert new.version == 2 and new == old.compact()
    diff = np.abs(synthesize(old, 128, 128) - synthesize(new, 128, 128)).max()
    assert 0 < diff <= _quantization_bound(old), diff
    # a version 1 file written from the code's oracle loads to the same object
    d = rgb_descriptor()
    path = tmp_path / "v1.json"
    path.write_text(json.dumps(legacy_v1_dict(d), indent=1))
    assert Descriptor.load(path) == d.replace(version=1)


def _edit_v2(edit):
    data = json.loads(rgb_descriptor().to_json())
    edit(data)
    return json.dumps(data)


@pytest.mark.parametrize(
    ("edit", "field", "words"),
    [
        (lambda d: d["channels"][0]["noises"]["weight"].append(0.1),
         "channels[0].noises", "entries"),
        (lambda d: d["channels"][0]["noises"].pop("rotation"),
         "channels[0].noises.rotation", "missing"),
        (lambda d: d["channels"][0]["cosines"].update(phase=1.0),
         "channels[0].cosines.phase", "list"),
        (lambda d: d["channels"][0]["histogram"].update(values_u16="not base64!"),
         "channels[0].histogram.values_u16", "base64"),
        (lambda d: d["channels"][0]["histogram"].update(values_u16="AAAA"),
         "channels[0].histogram.values_u16", "128"),
        (lambda d: d["channels"][0]["histogram"].update(value_range=[1.0, 0.0]),
         "channels[0].histogram.value_range", "[min, max]"),
        (lambda d: d["channels"][1]["noises"]["bandwidth"].__setitem__(0, 0.0),
         "channels[1].noises[0].bandwidth", "> 0"),
        # the loader's limits hold for the compact form too
        (lambda d: d["channels"][0]["noises"]["weight"].__setitem__(0, 1e30),
         "channels[0].noises[0].weight", "[0, 100]"),
        (lambda d: d["channels"][0]["histogram"].update(value_range=[0.0, 1e6]),
         "channels[0].histogram.values", "1000"),
    ],
)
def test_each_invalid_compact_field_is_one_clear_error(tmp_path, edit, field, words):
    path = tmp_path / "bad.json"
    path.write_text(_edit_v2(edit))
    with pytest.raises(MiGaborError) as e:
        Descriptor.load(path)
    msg = str(e.value)
    assert str(path) in msg and field in msg and words in msg, msg
    assert "\n" not in msg


def test_indent_is_for_reading_only(tmp_path, capsys):
    d = rgb_descriptor()
    d.save(tmp_path / "a.json", indent=2)
    text = (tmp_path / "a.json").read_text()
    assert text.count("\n") > 50 and '\n  "format"' in text
    assert Descriptor.load(tmp_path / "a.json") == d.compact()
    ex = bundled.example("granite")
    for args, lines in ((["--indent", "1"], lambda n: n > 50), ([], lambda n: n == 1)):
        out = tmp_path / f"g{len(args)}.json"
        assert main(["analyze", str(ex), "-o", str(out), "--iterations", "0", *args]) == 0
        assert lines(out.read_text().count("\n"))


def test_info_shows_the_bytes_on_disk_and_in_the_evaluator(capsys, tmp_path):
    assert main(["info", str(DATA / "wood_v1.json")]) == 0
    out = capsys.readouterr().out
    assert "format version 1" in out
    size = (DATA / "wood_v1.json").stat().st_size
    Descriptor.load(DATA / "wood_v1.json").save(tmp_path / "w.json")
    resaved = (tmp_path / "w.json").stat().st_size
    assert f"file       {size} bytes on disk ({resaved} once saved again" in out
    assert "bytes in the evaluator" in out
