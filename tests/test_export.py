"""The exporter without a browser or Blender: the languages' 32-bit arithmetic, the
registry's refusals, and the commands (one sentence, non-zero exit, no file on error).
The values themselves are checked in Chromium (test_export_webgl.py) and in Blender
(test_export_blender.py)."""

from __future__ import annotations

import dataclasses
import json
import re
from dataclasses import dataclass

import numpy as np
import pytest

from mi_gabor import export
from mi_gabor import scenes as bundled
from mi_gabor.app.cli import main
from mi_gabor.descriptor import Channel, Descriptor
from mi_gabor.errors import MiGaborError
from mi_gabor.export.lang import LANGUAGES
from mi_gabor.spectral_table import SpectralTable, alias_words, half_plane_shape
from mi_gabor.texture import synthesize

from .export_data import filtered_reference, sampled_burlap
from .helpers import rgb_descriptor

OSL = LANGUAGES["osl"]


def _osl_eval(expr: str, x: np.ndarray) -> np.ndarray:
    """Evaluate an OSL integer expression of ``x`` with OSL's semantics: int32, ``>>``
    arithmetic (numpy's on int32), two's complement wrap-around."""
    with np.errstate(over="ignore"):
        return eval(expr, {"x": x.astype(np.int32), "np": np})


def test_osl_words_behave_as_unsigned_32_bit_words():
    rng = np.random.default_rng(1)
    x = rng.integers(0, 2**32, 10000, dtype=np.uint64).astype(np.uint32)
    for n in (1, 8, 9, 15, 16, 31):
        got = _osl_eval(OSL.shr("x", n), x).view(np.uint32)
        assert np.array_equal(got, x >> np.uint32(n)), n
    for c in (0x7FEB352D, 0x846CA68B, 0x80000000, 0xFFFFFFFF, 1664525):
        lit = int(eval(OSL.u(c)))
        assert -(2**31) <= lit < 2**31 and lit & 0xFFFFFFFF == c
        prod = (x.astype(np.int32) * np.int32(lit)).view(np.uint32)
        assert np.array_equal(prod, x * np.uint32(c))
    signs = np.asarray(eval(OSL.sign_set("x"), {"x": x.astype(np.int32)}))
    assert np.array_equal(signs, (x & 0x80000000) != 0)


def test_hash_constants_are_traced_from_the_evaluator():
    from mi_gabor import noise

    text = export.glsl(rgb_descriptor(), export.Options(name="t"))
    body = text[text.index("uint mg_hash"):text.index("uint mg_mix")]
    # The multipliers in the text are those hash_u32_int computes with.
    lits = [int(m, 16) for m in __import__("re").findall(r"0x([0-9A-F]{8})u", body)]
    x = 0x12345678
    h = x ^ (x >> 16)
    h = (h * lits[0]) & 0xFFFFFFFF
    h ^= h >> 15
    h = (h * lits[1]) & 0xFFFFFFFF
    assert h ^ (h >> 16) == noise.hash_u32_int(x)


@pytest.mark.parametrize("domain", ["uv", "solid", "solid_time"])
def test_every_domain_exports_to_both_languages(domain):
    d = rgb_descriptor()
    opts = export.Options(name="tex", domain=domain)
    g = export.glsl(d, opts)
    o = export.osl(d, opts)
    dim = {"uv": 2, "solid": 3, "solid_time": 4}[domain]
    assert f"float mg_gabor{dim}_n8c(" in g and f"float mg_gabor{dim}_n8c(" in o
    assert ("tex_filtered_encoded" in g) == (domain == "uv")
    assert "shader tex(" in o and "uint" not in o and "0x" not in o


def _sampled(d: Descriptor) -> Descriptor:
    """``d`` with a sampled-frequency noise added to channel 0 (a 5 x 8 table, 37 bins
    drawn, 3 empty)."""
    p = np.linspace(0.0, 1.0, 40).reshape(half_plane_shape(8)) ** 2
    p[0, :3] = 0.0
    t = SpectralTable.from_probabilities(p, 0.2, 0.1, 4, exponent=0.5)
    ch = d.channels[0]
    return d.replace(channels=(Channel(ch.noises, ch.cosines, ch.histogram, t),
                               *d.channels[1:]))


@pytest.mark.parametrize("domain", ["uv", "solid", "solid_time"])
def test_a_sampled_noise_exports_with_its_table(domain):
    d = _sampled(rgb_descriptor())
    dim = {"uv": 2, "solid": 3, "solid_time": 4}[domain]
    opts = export.Options(name="tex", domain=domain)
    g, o = export.glsl(d, opts), export.osl(d, opts)
    # GLSL reads the table from the texture it declares; OSL carries it as constant arrays.
    assert f"float tex_sampled0_{dim}(" in g and "uniform highp sampler2D tex_tables;" in g
    assert ("float tex_sampled0_2f(" in g) == (domain == "uv")
    words = alias_words(d.channels[0].spectrum.sampling()[0])
    arrays = re.search(r"int tex_sw0\[(\d+)\] = \{([^}]*)\}", o)
    assert arrays and int(arrays[1]) == 40
    assert [int(w) for w in arrays[2].split(",")] == words
    assert "shader tex(" in o and "uint" not in o and "0x" not in o


def test_the_table_texture_holds_each_bins_draw():
    d = _sampled(rgb_descriptor())
    opts = export.Options(name="tex")
    tex = export.table_texture(d, opts)
    prefilter_rows = 63 * d.n_channels
    assert tex.shape == (prefilter_rows + 1, export.shader.TABLE_WIDTH, 4)
    q, amp = d.channels[0].spectrum.sampling()
    words = np.asarray(alias_words(q))
    bins = tex[prefilter_rows, :40]
    assert np.array_equal(bins[:, 0], words & 0xFFFF)  # the coin's threshold
    assert np.array_equal(bins[:, 1], words >> 16)  # the alias
    assert np.array_equal(bins[:, 2], amp.ravel().astype(np.float32))
    assert not tex[prefilter_rows, 40:].any()
    # The shader reads channel 0's bins from that row.
    assert f"{prefilter_rows} + int(b / 254u)" in export.glsl(d, opts)


def test_a_channels_pieces_are_summed_in_the_evaluators_order():
    # Gabor noises, the sampled noise, then the cosines (kinds.channel_layers): float32
    # sums in another order round otherwise.
    d = _sampled(rgb_descriptor())
    assert d.channels[0].noises and d.channels[0].cosines
    for text in (export.glsl(d, export.Options(name="t")), export.osl(d, export.Options(name="t"))):
        body = text[text.index("float t_sum0("):]
        body = body[: body.index("return v;")]
        at = [body.index(f"// {what}") for what in ("gabor noise 0", "sampled noise", "cosine 0")]
        assert at == sorted(at)


@dataclass(frozen=True)
class _ChannelWithPhasor(Channel):
    phasor: tuple = ()


def test_a_kind_without_a_piece_is_refused_by_name(monkeypatch):
    d = _sampled(rgb_descriptor())
    kind = export.KINDS["sampled"]
    monkeypatch.setitem(export.KINDS, "sampled", dataclasses.replace(
        kind, point={"glsl": kind.point["glsl"]}, missing={"osl": "no reason"}))
    export.glsl(d, export.Options(), "x.json")
    with pytest.raises(MiGaborError, match=r"^x\.json: channel 0 has noise kind 'sampled' "
                                           r"\(a sampled-frequency noise, .*\), which has no "
                                           r"OSL export \(no reason\)\.$"):
        export.osl(d, export.Options(), "x.json")
    plain = rgb_descriptor()
    ch = plain.channels[1]
    odd = plain.replace(channels=(plain.channels[0], _ChannelWithPhasor(
        ch.noises, ch.cosines, ch.histogram, phasor=("one",)), plain.channels[2]))
    with pytest.raises(MiGaborError, match=r"channel 1 has noise kind 'phasor', which the "
                                           r"exporter does not know"):
        export.glsl(odd, export.Options(), "x.json")


def test_export_writes_each_file_and_the_page_embeds_the_bundled_example(tmp_path, capsys):
    outs = {ext: tmp_path / f"w.{ext}" for ext in ("glsl", "html", "osl", "py")}
    assert main(["export", "wood", "--glsl", str(outs["glsl"]), "--html", str(outs["html"]),
                 "--osl", str(outs["osl"]), "--blender", str(outs["py"])]) == 0
    for p in outs.values():
        assert p.stat().st_size > 1000
    page = outs["html"].read_text()
    assert "data:image/png;base64," in page and "<script src" not in page
    assert "http://" not in page and "https://" not in page
    script = outs["py"].read_text()
    compile(script, "w.py", "exec")
    assert "OSL_SOURCE" in script and "shader wood(" in outs["osl"].read_text()


def test_the_page_says_when_the_example_is_absent(tmp_path):
    desc = tmp_path / "mine.json"
    rgb_descriptor().save(desc)
    out = tmp_path / "mine.html"
    assert main(["export", str(desc), "--html", str(out)]) == 0
    assert "is absent" in out.read_text()


@pytest.mark.parametrize(("args", "words"), [
    (["export", "{tmp}/none.json", "--glsl", "{tmp}/o.glsl"], ["none.json", "no such"]),
    (["export", "{tmp}/folder.json", "--glsl", "{tmp}/o.glsl"], ["folder.json", "cannot read"]),
    (["export", "{tmp}/odd.json", "--osl", "{tmp}/o.osl"], ["odd.json", "valid JSON"]),
    (["export", "{tmp}/phasor.json", "--glsl", "{tmp}/o.glsl"], ["phasor.json", "'phasor'"]),
    (["export", "{desc}", "--glsl", "{tmp}/o.glsl", "--osl", "/proc/o.osl"],
     ["/proc/o.osl", "cannot write"]),
    (["export", "{desc}", "--html", "{tmp}/o.html", "--example", "{tmp}/odd.json"],
     ["odd.json", "not a PNG or JPEG"]),
    (["export", "{desc}", "--glsl", "{tmp}/folder.json/o"], ["must end in .glsl"]),
    (["export", "{desc}", "--glsl", "{tmp}/nodir/o.glsl"], ["nodir", "does not exist"]),
    (["export", "{desc}", "--osl", "{tmp}/o.txt"], ["o.txt", ".osl"]),
    (["export", "{desc}", "--glsl", "/proc/o.glsl"], ["/proc/o.glsl", "write"]),
    (["export", "{desc}"], ["nothing to export"]),
    (["export", "{desc}", "--glsl", "{tmp}/o.glsl", "--name", "1bad"], ["identifier"]),
    (["export", "{desc}", "--html", "{tmp}/o.html", "--domain", "solid"], ["--html", "uv"]),
    (["export", "{desc}", "--osl", "{tmp}/o.osl", "--domain", "solid_time", "--time-scale",
      "inf"], ["time_scale", "finite"]),
])
def test_export_errors_are_one_sentence_and_write_nothing(tmp_path, capsys, args, words):
    desc = tmp_path / "d.json"
    rgb_descriptor().save(desc)
    (tmp_path / "folder.json").mkdir()
    (tmp_path / "odd.json").write_text("{ not json")
    layered = json.loads(desc.read_text())
    layered["version"] = 4
    layered["channels"][0]["layers"] = [{"kind": "phasor"}]
    (tmp_path / "phasor.json").write_text(json.dumps(layered))
    argv = [a.format(tmp=tmp_path, desc=desc) for a in args]
    before = set(tmp_path.iterdir())
    assert main(argv) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("mi-gabor export: error:"), err
    for w in words:
        assert w in err, (w, err)
    assert set(tmp_path.iterdir()) == before


def test_view_writes_the_page_without_opening_it(capsys):
    assert main(["view", "wood", "--no-open"]) == 0
    out = capsys.readouterr().out
    path = out.split("wrote ", 1)[1].split()[0]
    from pathlib import Path

    page = Path(path)
    assert page.is_file() and "WebGL2" in page.read_text()
    page.unlink()
    page.parent.rmdir()


def test_every_bundled_descriptor_exports_each_noise_and_cosine_once():
    for name in bundled.names("descriptor"):
        d = Descriptor.load(bundled.descriptor(name))
        text = export.glsl(d, export.Options(name="t"))
        assert "vec3 t(vec2 uv)" in text and "vec3 t_filtered_encoded(" in text
        for ci, ch in enumerate(d.channels):
            point = text[text.index(f"float t_sum{ci}("):]
            point = point[: point.index("return v;")]
            filt = text[text.index(f"float t_sumf{ci}("):]
            filt = filt[: filt.index("return v;")]
            for body, suffix in ((point, "\n"), (filt, ", filtered\n")):
                assert [body.count(f"// gabor noise {k}{suffix}") for k in range(len(ch.noises))
                        ] == [1] * len(ch.noises), (name, ci)
                assert body.count("// cosine ") == len(ch.cosines), (name, ci)


class _PhasorParams:
    """Stands for a format-4 layer of a kind the exporter has no piece for."""

    KIND = "phasor"


def test_a_format_4_layer_is_refused_by_its_kind_name(tmp_path):
    d = rgb_descriptor()
    ch = d.channels[2]
    odd = d.replace(channels=(*d.channels[:2], Channel(ch.noises, ch.cosines, ch.histogram,
                                                       layers=(_PhasorParams(),))))
    for make in (export.glsl, export.osl):
        with pytest.raises(MiGaborError, match=r"^x\.json: channel 2 has noise kind 'phasor', "
                                               r"which the exporter does not know"):
            make(odd, export.Options(), "x.json")


def test_the_filtered_reference_is_synth_for_gabor_noises():
    # What test_export_webgl.py checks the filtered GLSL against: synth --zoom's grid and
    # footprint, the axes as Dr.Jit arrays (the plugin's); the same as synth there.
    d = Descriptor.load(bundled.descriptor("burlap"))
    ref = synthesize(d, 24, 24, offset=(3.25, -7.5), zoom=0.3, filter="gabor")
    assert np.abs(filtered_reference(d, 24, (3.25, -7.5), 0.3) - ref).max() < 1e-6


def test_synth_zoom_filters_a_sampled_noise_as_the_plugin_does():
    d = sampled_burlap()
    ref = synthesize(d, 24, 24, offset=(3.25, -7.5), zoom=0.3, filter="gabor")
    assert np.abs(filtered_reference(d, 24, (3.25, -7.5), 0.3) - ref).max() < 1e-6


def test_the_frame_rate_command_refuses_bad_arguments_in_one_sentence(capsys):
    from mi_gabor.app.bench_export import main

    for argv, words in ((["--viewer-fps", "--size", "big"], "WIDTHxHEIGHT"),
                        (["--viewer-fps", "--names", "wood,nope"], "no bundled descriptor nope")):
        assert main(argv) == 1
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and words in err, err


@pytest.mark.parametrize("domain", ["uv", "solid", "solid_time"])
def test_lines_layers_export_with_their_profiles_and_tables(domain):
    from mi_gabor.kinds.lines import FILTERED_STDS, PROFILE_BINS

    from .export_data import lines_burlap

    d = lines_burlap()
    opts = export.Options(name="t", domain=domain)
    g, o = export.glsl(d, opts), export.osl(d, opts)
    for text in (g, o):
        # each layer once, after the channel's Gabor noises and before its cosines
        for ci, layers in enumerate(len(c.layers) for c in d.channels):
            body = text[text.index(f"float t_sum{ci}("):]
            body = body[: body.index("return v;")]
            assert body.count("// lines layer\n") == layers
            if layers:
                at = [body.rindex("// gabor noise "), body.index("// lines layer"),
                      body.index("// cosine 0")]
                assert at == sorted(at)
                # its field's own noises (two on channel 0, one on channel 1)
                assert body.count("// lines field noise ") == len(d.channels[ci].layers[0].noises)
    tex = _texture_of(d)
    for ci in (0, 1):
        layer = next(x for x in tex.layers()[ci] if x.kind == "lines")
        arr = re.search(rf"t_lines{ci}_0\[{PROFILE_BINS}\] = \S*?[({{]([^)}}]*)[)}}]", o)
        assert arr, ci
        np.testing.assert_array_equal(np.float32([float(v) for v in arr[1].split(",")]),
                                      np.asarray(layer.values, np.float32))
    if domain == "uv":
        assert g.count("// lines layer, filtered\n") == 2
        table = export.table_texture(d, opts)
        rows = 63 * d.n_channels
        cells = (FILTERED_STDS - 1) * (PROFILE_BINS - 1)
        for ci, first in ((0, rows), (1, rows + -(-2 * cells // 254))):
            layer = next(x for x in tex.layers()[ci] if x.kind == "lines")
            packed = np.asarray(layer.filtered_tables()[0], np.float32).reshape(-1, 4)
            flat = table[first:].reshape(-1, 4)[: 2 * cells]
            np.testing.assert_array_equal(flat, packed)
            assert f"{first} + lat / 254" in g


def _texture_of(d):
    from mi_gabor.export import constants

    return constants.texture_of(d)
