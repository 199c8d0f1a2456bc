"""``mi-gabor bench --export``: the exported GLSL in headless Chromium (SwiftShader, a CPU
rasterizer: no GPU here) against the Dr.Jit LLVM evaluator on the same 512^2 grid, point-
sampled and filtered (zoom 1/4), for a few bundled descriptors.

Both are wall-clock times per frame on this machine (SwiftShader runs in Chromium's GPU
process, on its own threads, so CPU-seconds of this process would not count it): the
median of alternated repeats, after a warm-up frame each (shader compile, kernel compile).
The ratio GLSL / Dr.Jit is the figure; the times say how loaded the machine was too.

``python -m mi_gabor.app.bench_export --viewer-fps`` (:func:`run_viewer_fps`, what
``tests/gpu/run.sh`` runs; ``--help`` for its options):
the viewer page's own fragment shader at 1920x1080 for the bundled descriptors, both views
(from above at the page's opening zoom, and the plane at a grazing angle), filtering on
and off, in headless Chromium on the machine's GPU (:data:`~mi_gabor.app.browser.GPU_FLAGS`;
``--swiftshader`` for the CPU rasterizer): frames per second from the median frame time
(draw and a one-texel read, which waits for the frame), with the renderer WebGL reports.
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


def _machine(load_before: float) -> dict:
    """The CPUs and the load average before and now: how busy the machine was."""
    return {"cpus": os.cpu_count(), "load_before": round(load_before, 2),
            "load_after": round(os.getloadavg()[0], 2)}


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
           **_machine(load), "rows": rows}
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


#: The viewer's frame for :func:`run_viewer_fps`.
VIEWER_SIZE = (1920, 1080)


def _viewer_uniforms(d: Descriptor, size: tuple[int, int], mode: int, filtered: bool) -> dict:
    from ..export.viewer import OPENING_SCALE

    return {"u_origin": [0.0, 0.0], "u_size": [float(size[0]), float(size[1])],
            "u_mode": float(mode), "u_center": [0.5 * d.example.width, 0.5 * d.example.height],
            "u_scale": OPENING_SCALE, "u_filter": 1.0 if filtered else 0.0}


def run_viewer_fps(size: tuple[int, int] = VIEWER_SIZE, names: list[str] | None = None,
                   repeats: int = 5, gpu: bool = True, as_json: bool = False,
                   browser=None) -> dict:
    """Frames per second of the viewer's shader (see the module's docstring).

    Parameters
    ----------
    size : (int, int)
        Width and height of the frame, pixels.
    names : list of str, optional
        Bundled descriptors (default: all).
    repeats : int
        Frames timed per case, after one that compiles.
    gpu : bool
        Chromium on the GPU (else SwiftShader, the CPU).
    browser : mi_gabor.app.browser.Browser, optional
        One already open (``gpu`` is then its business): Playwright's synchronous API
        runs one browser at a time.
    """
    if browser is None:
        from .browser import FLAGS, GPU_FLAGS, Browser

        with Browser(flags=GPU_FLAGS if gpu else FLAGS) as b:
            return run_viewer_fps(size, names, repeats, gpu, as_json, b)
    from ..export.viewer import viewer_fragment

    names = list(names or bundled.names("descriptor"))
    rows = []
    load = os.getloadavg()[0]
    # What WebGL runs on, said before the long compiles (a software GL, llvmpipe,
    # takes minutes per shader).
    _, t = browser.render("#version 300 es\nprecision highp float;\nout vec4 o;\n"
                          "void main() { o = vec4(1.0); }\n", 1, 1)
    renderer = t["renderer"]
    software = any(w in renderer for w in ("SwiftShader", "llvmpipe", "softpipe"))
    if not as_json:
        print(f"WebGL2 on {renderer}" + (" (software: a CPU rasterizer, not a GPU)"
                                         if software else ""), flush=True)
    for name in names:
        d = Descriptor.load(bundled.descriptor(name))
        opts = export.Options(name="tex")
        frag = viewer_fragment(d, opts, name)
        table = export.table_texture(d, opts)
        for mode, view in ((0, "above"), (1, "grazing")):
            for filtered in (True, False):
                _, t = browser.render(frag, size[0], size[1], table=table,
                                      table_name="tex_tables", repeats=repeats,
                                      readback=False,
                                      uniforms=_viewer_uniforms(d, size, mode, filtered))
                ms = statistics.median(t["frame_ms"])
                rows.append({"descriptor": name, "view": view, "filtered": filtered,
                             "ms_per_frame": round(ms, 2), "fps": round(1e3 / ms, 1),
                             "compile_and_first_frame_ms": round(t["first_ms"], 0)})
    out = {"renderer": renderer, "software": software, "size": list(size), "repeats": repeats,
           **_machine(load), "rows": rows}
    if as_json:
        print(json.dumps(out, indent=1))
    else:
        print(f"viewer shader, {size[0]}x{size[1]}; median of {repeats} frames; load "
              f"{out['load_before']} -> {out['load_after']} on {out['cpus']} CPUs")
        for r in rows:
            print(f"  {r['descriptor']:22s} {r['view']:8s} filtering "
                  f"{'on ' if r['filtered'] else 'off'} {r['fps']:8.1f} fps "
                  f"({r['ms_per_frame']:.1f} ms; compile + first frame "
                  f"{r['compile_and_first_frame_ms']:.0f} ms)")
    return out


def main(argv: list[str] | None = None) -> int:
    """``python -m mi_gabor.app.bench_export``: :func:`run_bench_export`, or with
    ``--viewer-fps`` :func:`run_viewer_fps`."""
    import argparse

    from ..errors import MiGaborError

    p = argparse.ArgumentParser(prog="python -m mi_gabor.app.bench_export",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--viewer-fps", action="store_true",
                   help="the viewer's frames per second instead (GPU Chromium)")
    p.add_argument("--size", default="{}x{}".format(*VIEWER_SIZE), metavar="WxH",
                   help="--viewer-fps: the frame, pixels (default: %(default)s)")
    p.add_argument("--names", default="", metavar="A,B",
                   help="--viewer-fps: bundled descriptors (default: all)")
    p.add_argument("--repeats", type=int, default=5,
                   help="--viewer-fps: frames timed per case (default: %(default)s)")
    p.add_argument("--swiftshader", action="store_true",
                   help="--viewer-fps: Chromium's CPU rasterizer instead of the GPU")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = p.parse_args(argv)
    try:
        if not args.viewer_fps:
            run_bench_export(as_json=args.json)
            return 0
        try:
            w, h = (int(v) for v in args.size.lower().split("x"))
        except ValueError:
            raise MiGaborError(f"--size must be WIDTHxHEIGHT, got {args.size!r}.") from None
        if not (0 < w <= 8192 and 0 < h <= 8192) or args.repeats < 1:
            raise MiGaborError("--size must be within 8192x8192 and --repeats at least 1.")
        names = [n for n in args.names.split(",") if n]
        unknown = sorted(set(names) - set(bundled.names("descriptor")))
        if unknown:
            raise MiGaborError(f"no bundled descriptor {', '.join(unknown)} (known: "
                               f"{', '.join(bundled.names('descriptor'))}).")
        run_viewer_fps((w, h), names or None, args.repeats, not args.swiftshader, args.json)
    except MiGaborError as e:
        print(f"bench_export: error: {e}", file=__import__("sys").stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
