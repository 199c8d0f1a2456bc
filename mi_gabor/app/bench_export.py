"""``mi-gabor bench --export``: the exported GLSL in headless Chromium (SwiftShader, a CPU
rasterizer: no GPU here) against the Dr.Jit LLVM evaluator on the same 512^2 grid, point-
sampled and filtered (zoom 1/4), for a few bundled descriptors.

Both are wall-clock times per frame on this machine (SwiftShader runs in Chromium's GPU
process, on its own threads, so CPU-seconds of this process would not count it): the
median of alternated repeats, after a warm-up frame each (shader compile, kernel compile).
The ratio GLSL / Dr.Jit is the figure; the times say how loaded the machine was too.
"""

from __future__ import annotations

import json
import os
import statistics
import time

from .. import export
from .. import scenes as bundled
from ..descriptor import Descriptor
from ..texture import synthesize, zoom_footprint

DESCRIPTORS = ("wood", "burlap", "granite")
SIZE = 512
ZOOM = 1.0
FILTER_ZOOM = 0.25
REPEATS = 3


def _glsl_frame(browser, d: Descriptor, filtered: bool, repeats: int) -> tuple[float, float]:
    opts = export.Options(name="tex")
    src = export.glsl(d, opts, filtered=filtered)
    if filtered:
        main = ("vec2 X = gl_FragCoord.xy / u_zoom; vec3 var;\n"
                "o = vec4(tex_filtered_encoded(X, u_a0, u_a1, var), 1.0);")
        a0, a1 = zoom_footprint(FILTER_ZOOM)
        uniforms = {"u_zoom": FILTER_ZOOM, "u_a0": a0, "u_a1": a1}
    else:
        main = "o = vec4(tex_encoded(gl_FragCoord.xy / u_zoom), 1.0);"
        uniforms = {"u_zoom": ZOOM}
    table = export.table_texture(d, opts)  # read by the filtered and the sampled kinds
    frag = (f"#version 300 es\n{src}\nuniform float u_zoom; uniform vec2 u_a0, u_a1;\n"
            f"out vec4 o;\nvoid main() {{\n{main}\n}}\n")
    _, timing = browser.render(frag, SIZE, SIZE, table=table, table_name="tex_tables",
                               uniforms=uniforms, repeats=repeats)
    return timing["first_ms"], statistics.median(timing["frame_ms"])


def _drjit_frame(d: Descriptor, filtered: bool) -> float:
    zoom = FILTER_ZOOM if filtered else ZOOM
    t = time.perf_counter()
    synthesize(d, SIZE, SIZE, zoom=zoom, filter="gabor" if filtered else "none")
    return 1e3 * (time.perf_counter() - t)


def run_bench_export(as_json: bool = False) -> dict:
    from .browser import Browser

    load = os.getloadavg()[0]
    rows = []
    with Browser() as browser:
        for name in DESCRIPTORS:
            d = Descriptor.load(bundled.descriptor(name))
            for filtered in (False, True):
                _drjit_frame(d, filtered)  # warm-up: kernel compile
                first, glsl_ms, drjit_ms = None, [], []
                for _ in range(REPEATS):  # alternated
                    f, g = _glsl_frame(browser, d, filtered, 1)
                    first = f if first is None else first
                    glsl_ms.append(g)
                    drjit_ms.append(_drjit_frame(d, filtered))
                g, j = statistics.median(glsl_ms), statistics.median(drjit_ms)
                rows.append({"descriptor": name, "filtered": filtered, "size": SIZE,
                             "zoom": FILTER_ZOOM if filtered else ZOOM,
                             "glsl_ms_per_frame": round(g, 1),
                             "drjit_ms_per_frame": round(j, 1),
                             "glsl_over_drjit": round(g / j, 2),
                             "glsl_first_frame_ms": round(first, 0)})
    out = {"device": "headless Chromium, WebGL2 on SwiftShader (CPU); no GPU lent",
           "cpus": os.cpu_count(), "load_before": round(load, 2),
           "load_after": round(os.getloadavg()[0], 2), "rows": rows}
    if as_json:
        print(json.dumps(out, indent=1))
    else:
        print(f"{out['device']}; {out['cpus']} CPUs, load {out['load_before']} -> "
              f"{out['load_after']}; {SIZE}^2 grid, wall ms per frame (median of {REPEATS})")
        for r in rows:
            kind = f"filtered (zoom {r['zoom']:g})" if r["filtered"] else "point"
            print(f"  {r['descriptor']:8s} {kind:20s} GLSL {r['glsl_ms_per_frame']:8.1f}  "
                  f"Dr.Jit LLVM {r['drjit_ms_per_frame']:7.1f}  ratio "
                  f"{r['glsl_over_drjit']:5.2f}  (GLSL compile + first frame "
                  f"{r['glsl_first_frame_ms']:.0f})")
    return out
