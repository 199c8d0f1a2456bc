"""The exported GLSL in a real WebGL2: headless Chromium with SwiftShader (a CPU
rasterizer), one browser for the module. Against the Dr.Jit evaluator on the same grids,
for a descriptor of Gabor noises and cosines and for a sampled-frequency one: point values
(RGBA32F), filtered values with a footprint, the solid domains; the hashes and impulse
bits (RGBA32UI, bit for bit), the sampled noise itself; and the viewer page loads with no
error.

Chromium is Debian's ``chromium`` (``./setup.sh --with-browser``; CI installs it). The
module skips, saying so, only where no Chromium executable exists.
"""

from __future__ import annotations

import numpy as np
import pytest

from mi_gabor import export
from mi_gabor import scenes as bundled
from mi_gabor.app.browser import Browser, chromium
from mi_gabor.descriptor import Descriptor
from mi_gabor.texture import synthesize, zoom_footprint

from .export_data import filtered_reference, lines_burlap, sampled_burlap, widest_tables

pytestmark = pytest.mark.skipif(
    chromium() is None, reason="no Chromium executable (Debian: apt-get install chromium, or "
    "./setup.sh --with-browser); set MI_GABOR_CHROMIUM to another")

OFFSET = (3.25, -7.5)
#: burlap: three channels, 11 Gabor noises (both kinds), 7 cosines; sampled: burlap
#: analysed with --method sampled (a 48 x 48 table per channel, 7 cosines).
DESCRIPTORS = {"burlap": lambda: Descriptor.load(bundled.descriptor("burlap")),
               "sampled": sampled_burlap, "widest": widest_tables, "lines": lines_burlap}


@pytest.fixture(scope="module")
def browser():
    with Browser() as b:
        yield b


def _fragment(source: str, main: str, out: str = "vec4") -> str:
    return f"#version 300 es\n{source}\nout {out} o;\nvoid main() {{\n{main}\n}}\n"


def _render(browser, desc, frag, n, **kw):
    """Render ``frag`` (n x n) with the texture ``tex_tables`` of ``desc`` bound."""
    table = export.table_texture(desc, export.Options(name="tex"))
    return browser.render(frag, n, n, table=table, table_name="tex_tables", **kw)


@pytest.mark.parametrize("name", ["burlap", "sampled", "widest", "lines"])
def test_point_values_match_synth(browser, name):
    desc = DESCRIPTORS[name]()
    src = export.glsl(desc, export.Options(name="tex"), filtered=False)
    main = "vec2 X = gl_FragCoord.xy / u_zoom + u_offset;\no = vec4(tex_encoded(X), 1.0);"
    frag = _fragment(src + "uniform vec2 u_offset; uniform float u_zoom;", main)
    n, zoom = 256, 1.5
    img, timing = _render(browser, desc, frag, n,
                          uniforms={"u_offset": list(OFFSET), "u_zoom": zoom})
    ref = synthesize(desc, n, n, offset=OFFSET, zoom=zoom)
    err = np.abs(img[..., :3] - ref).max(axis=-1)
    print(f"{name} {n}^2 point: share within 1e-3 {np.mean(err <= 1e-3):.5f}, max "
          f"{err.max():.2e}, compile and first frame {timing['first_ms']:.0f} ms")
    assert np.mean(err <= 1e-3) >= 0.99
    assert err.max() <= 2 / 255
    assert np.std(ref) > 0.02  # a texture, not a constant


def test_hashes_and_impulse_bits_are_equal_bit_for_bit(browser):
    import drjit as dr
    import drjit.llvm as m

    from mi_gabor import noise

    src = export.glsl(Descriptor.load(bundled.descriptor("wood")), export.Options(name="t"),
                      filtered=False)
    main = ("uint n = uint(gl_FragCoord.y) * 64u + uint(gl_FragCoord.x);\n"
            "uint x = n * 0x9E3779B9u + 12345u;\n"
            "uint r = mg_lcg(mg_mix(x));\n"
            "o = uvec4(mg_hash(x), mg_mix(x), r, floatBitsToUint("
            "uintBitsToFloat((r >> 9u) | 0x3F800000u) - float(x >> 16u)));")
    img, _ = browser.render(_fragment(src, main, "uvec4"), 64, 64, integer=True)
    n = np.arange(64 * 64, dtype=np.uint64)
    x = ((n * 0x9E3779B9 + 12345) & 0xFFFFFFFF).astype(np.uint32)
    X = m.UInt32(x)
    r = noise.mix_u32(X) * noise.LCG_MUL + noise.LCG_ADD
    pos = dr.reinterpret_array(m.Float, (r >> 9) | 0x3F800000) - m.Float(X >> 16)
    got = img.reshape(-1, 4)
    assert np.array_equal(got[:, 0], np.asarray(noise.hash_u32(X)))
    assert np.array_equal(got[:, 1], np.asarray(noise.mix_u32(X)))
    assert np.array_equal(got[:, 2], np.asarray(r))
    assert np.array_equal(got[:, 3], np.asarray(pos, dtype=np.float32).view(np.uint32))


@pytest.mark.parametrize("name", ["burlap", "sampled", "lines"])
@pytest.mark.parametrize("zoom", [0.2, 0.6])
def test_filtered_values_match_synth_with_the_same_footprint(browser, name, zoom):
    desc = DESCRIPTORS[name]()
    src = export.glsl(desc, export.Options(name="tex"))
    main = ("vec2 X = gl_FragCoord.xy / u_zoom + u_offset; vec3 var;\n"
            "o = vec4(tex_filtered_encoded(X, u_a0, u_a1, var), var.x);")
    frag = _fragment(src + "uniform vec2 u_offset, u_a0, u_a1; uniform float u_zoom;", main)
    n = 96
    a0, a1 = zoom_footprint(zoom)
    img, _ = _render(browser, desc, frag, n, uniforms={"u_offset": list(OFFSET), "u_zoom": zoom,
                                                        "u_a0": a0, "u_a1": a1})
    ref = filtered_reference(desc, n, OFFSET, zoom)
    point = synthesize(desc, n, n, offset=OFFSET, zoom=zoom, filter="none")
    err = np.abs(img[..., :3] - ref).max(axis=-1)
    print(f"{name} {n}^2 filtered at zoom {zoom}: max {err.max():.2e}")
    assert err.max() <= 1e-2
    # The footprint did filter: far from the point values, with a variance.
    assert np.abs(ref - point).max() > 0.05
    assert np.all(img[..., 3] >= 0) and img[..., 3].max() > 0


@pytest.mark.parametrize(("name", "domain"), [("burlap", "solid"), ("sampled", "solid"),
                                              ("sampled", "solid_time"), ("lines", "solid"),
                                              ("lines", "solid_time")])
def test_the_solid_domains_match_synth(browser, name, domain):
    desc = DESCRIPTORS[name]()
    src = export.glsl(desc, export.Options(name="tex", domain=domain))
    X = "vec3(gl_FragCoord.xy / 0.5 + vec2(-40.0, 9.0), 17.25)"
    if domain == "solid_time":
        X = f"vec4({X}, -3.5)"
    img, _ = _render(browser, desc, _fragment(src, f"o = vec4(tex_encoded({X}), 1.0);"), 48)
    ref = synthesize(desc, 48, 48, offset=(-40.0, 9.0), zoom=0.5, domain=domain, z=17.25,
                     t=-3.5)
    err = np.abs(img[..., :3] - ref).max(axis=-1)
    assert np.mean(err <= 1e-3) >= 0.99 and err.max() <= 2 / 255
    assert np.std(ref) > 0.02


@pytest.mark.parametrize("dim", [2, 3])
def test_the_sampled_noise_is_the_evaluators_impulse_for_impulse(browser, dim):
    # The noise alone (before weight and H), against noise.gabor_noise with the
    # evaluator's TableSampler on the same points: a single impulse drawing another bin,
    # carrier or phase would be off by the order of the kernel's peak (~0.1 of the std).
    import drjit as dr
    import drjit.llvm.ad as m

    from mi_gabor import noise
    from mi_gabor.export.constants import sampled_values, texture_of
    from mi_gabor.kinds.sampled import TableSampler

    desc = widest_tables()
    n = 64
    src = export.glsl(desc, export.Options(name="tex", domain="uv" if dim == 2 else "solid"),
                      filtered=False)
    tex = texture_of(desc)
    sv = sampled_values(tex, 1, dim)
    coords = ", ".join([f"X.{c} * {sv.inv_side!r}" for c in "xy"]
                       + [f"5.5 * {sv.inv_side!r}"] * (dim - 2))
    main = ("vec2 X = gl_FragCoord.xy * 1.37 - vec2(40.0, 13.0);\n"
            f"o = uvec4(floatBitsToUint(tex_sampled1_{dim}({coords}, {sv.seed}u, "
            f"{sv.side!r})), 0u, 0u, 0u);")
    img, _ = _render(browser, desc, _fragment(src, main, "uvec4"), n, integer=True)
    got = img[..., 0].view(np.float32)
    rows, cols = np.mgrid[0:n, 0:n].astype(np.float32) + np.float32(0.5)
    X = [m.Float((cols * np.float32(1.37) - np.float32(40.0)).ravel()),
         m.Float((rows * np.float32(1.37) - np.float32(13.0)).ravel())]
    X += [m.Float(np.full(n * n, 5.5, np.float32))] * (dim - 2)
    layer = next(x for x in tex.layers()[1] if x.kind == "sampled")
    sampler = TableSampler(layer.words, layer.amplitudes, layer.table.side, m.Float, dim)
    ref = np.asarray(noise.gabor_noise(X, dr.opaque(m.Float, layer.table.bandwidth), None,
                                       layer.table.impulses_per_cell,
                                       dr.opaque(m.UInt32, layer.seed), True,
                                       sampler=sampler)).reshape(n, n)
    diff = np.abs(got - ref).max()
    print(f"sampled noise {dim}D, {n}^2: max difference {diff:.2e} (std {ref.std():.2f})")
    assert ref.std() > 0.3 and diff <= 1e-4 * ref.std()


@pytest.mark.parametrize("name", ["wood", "sampled"])
def test_the_viewer_page_loads_alone_and_shows_its_frame_time(browser, tmp_path, name):
    from mi_gabor.app.cli import main

    page = tmp_path / f"{name}.html"
    if name == "sampled":  # a descriptor file, its example named
        src = tmp_path / "sampled.json"
        d = sampled_burlap()
        d.save(src)
        args = [str(src), "--example", str(bundled.example("burlap"))]
    else:
        d = Descriptor.load(bundled.descriptor(name))
        args = [name]
    assert main(["export", *args, "--html", str(page)]) == 0
    seen = browser.open(page, "size=96")
    p = seen["page"]
    p.wait_for_function("() => window.mgStatus && (window.mgStatus.frames > 0 || "
                        "window.mgStatus.error)", timeout=120_000)
    status = p.evaluate("() => window.mgStatus")
    text = p.evaluate("() => document.getElementById('info').textContent")
    p.click("#filter")  # filtering off: a second frame, point-sampled
    p.wait_for_function("() => window.mgStatus.frames > 1", timeout=120_000)
    off = p.evaluate("() => window.mgStatus")
    shown = p.evaluate("() => Array.from(document.images).map(i => [i.complete, "
                       "i.naturalWidth])")
    p.close()
    print(f"viewer: {text}")
    assert status["error"] is None and status["frame_ms"] > 0
    assert text.startswith("frame ") and " ms " in text
    assert off["filtering"] is False and off["frame_ms"] > 0
    assert shown == [[True, d.example.width]]  # the bundled example, embedded
    errors = [m for m in seen["messages"] if m[0] in ("error", "pageerror")]
    assert not errors, errors
    assert not seen["failed"], seen["failed"]
    assert seen["requests"] == [page.resolve().as_uri()]  # the page itself, nothing else


def test_the_viewer_frame_rate_is_measured_and_says_what_ran_it(browser, capsys):
    # What tests/gpu/run.sh prints, here on SwiftShader at a tiny size.
    from mi_gabor.app.bench_export import run_viewer_fps

    out = run_viewer_fps((32, 18), ["wood"], repeats=1, browser=browser)
    assert out["software"] and "SwiftShader" in out["renderer"]
    assert [(r["view"], r["filtered"]) for r in out["rows"]] == [
        ("above", True), ("above", False), ("grazing", True), ("grazing", False)]
    assert all(r["fps"] > 0 for r in out["rows"])
    assert "wood" in capsys.readouterr().out

