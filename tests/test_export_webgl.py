"""The exported GLSL in a real WebGL2: headless Chromium with SwiftShader (a CPU
rasterizer), one browser for the module. Against the Dr.Jit evaluator on the same grids:
point values (RGBA32F), the hashes and impulse bits (RGBA32UI, bit for bit), filtered
values with a footprint, the solid domain; and the viewer page loads with no error.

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

pytestmark = pytest.mark.skipif(
    chromium() is None, reason="no Chromium executable (Debian: apt-get install chromium, or "
    "./setup.sh --with-browser); set MI_GABOR_CHROMIUM to another")

#: Three channels, 11 Gabor noises (both kinds), 7 cosines.
NAME = "burlap"
OFFSET = (3.25, -7.5)


@pytest.fixture(scope="module")
def browser():
    with Browser() as b:
        yield b


@pytest.fixture(scope="module")
def desc() -> Descriptor:
    return Descriptor.load(bundled.descriptor(NAME))


def _fragment(source: str, main: str, out: str = "vec4") -> str:
    return f"#version 300 es\n{source}\nout {out} o;\nvoid main() {{\n{main}\n}}\n"


def test_point_values_match_synth(browser, desc):
    src = export.glsl(desc, export.Options(name="tex"), filtered=False)
    main = "vec2 X = gl_FragCoord.xy / u_zoom + u_offset;\no = vec4(tex_encoded(X), 1.0);"
    frag = _fragment(src + "uniform vec2 u_offset; uniform float u_zoom;", main)
    n, zoom = 256, 1.5
    img, timing = browser.render(frag, n, n, uniforms={"u_offset": list(OFFSET), "u_zoom": zoom})
    ref = synthesize(desc, n, n, offset=OFFSET, zoom=zoom)
    err = np.abs(img[..., :3] - ref).max(axis=-1)
    print(f"{NAME} {n}^2 point: share within 1e-3 {np.mean(err <= 1e-3):.5f}, max "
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


def test_filtered_values_match_synth_with_the_same_footprint(browser, desc):
    opts = export.Options(name="tex")
    src = export.glsl(desc, opts)
    main = ("vec2 X = gl_FragCoord.xy / u_zoom + u_offset; vec3 var;\n"
            "o = vec4(tex_filtered_encoded(X, u_a0, u_a1, var), var.x);")
    frag = _fragment(src + "uniform vec2 u_offset, u_a0, u_a1; uniform float u_zoom;", main)
    n, zoom = 96, 0.2
    a0, a1 = zoom_footprint(zoom)
    img, _ = browser.render(frag, n, n, table=export.prefilter_texture(desc, opts),
                            table_name="tex_tables",
                            uniforms={"u_offset": list(OFFSET), "u_zoom": zoom, "u_a0": a0,
                                      "u_a1": a1})
    ref = synthesize(desc, n, n, offset=OFFSET, zoom=zoom, filter="gabor")
    point = synthesize(desc, n, n, offset=OFFSET, zoom=zoom, filter="none")
    err = np.abs(img[..., :3] - ref).max(axis=-1)
    print(f"{NAME} {n}^2 filtered at zoom {zoom}: max {err.max():.2e}")
    assert err.max() <= 1e-2
    # The footprint did filter: far from the point values, smoother, with a variance.
    assert np.abs(ref - point).max() > 0.05
    assert np.all(img[..., 3] >= 0) and img[..., 3].max() > 0


def test_the_solid_domain_matches_synth(browser, desc):
    src = export.glsl(desc, export.Options(name="tex", domain="solid"))
    main = "o = vec4(tex_encoded(vec3(gl_FragCoord.xy / 0.5 + vec2(-40.0, 9.0), 17.25)), 1.0);"
    img, _ = browser.render(_fragment(src, main), 48, 48)
    ref = synthesize(desc, 48, 48, offset=(-40.0, 9.0), zoom=0.5, domain="solid", z=17.25)
    err = np.abs(img[..., :3] - ref).max(axis=-1)
    assert np.mean(err <= 1e-3) >= 0.99 and err.max() <= 2 / 255


def test_the_viewer_page_loads_alone_and_shows_its_frame_time(browser, tmp_path):
    from mi_gabor.app.cli import main

    page = tmp_path / "wood.html"
    assert main(["export", "wood", "--html", str(page)]) == 0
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
    assert shown == [[True, 50]]  # the bundled example, embedded
    errors = [m for m in seen["messages"] if m[0] in ("error", "pageerror")]
    assert not errors, errors
    assert not seen["failed"], seen["failed"]
    assert seen["requests"] == [page.resolve().as_uri()]  # the page itself, nothing else
