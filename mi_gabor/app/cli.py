"""The ``mi-gabor`` command line.

Every user mistake is one line on stderr and exit status 1 (2 for a usage error, as
argparse does); no command leaves a partial output file behind.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings

from ..errors import MiGaborError


def _int_in(lo: int, hi: int | None, what: str):
    """An argparse type: an integer in [lo, hi), described as ``what`` in errors."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got '{text}'") from None
        if v < lo or (hi is not None and v >= hi):
            raise argparse.ArgumentTypeError(f"expected {what}, got {v}")
        return v

    return parse


_positive_int = _int_in(1, None, "a positive integer")
_non_negative_int = _int_in(0, None, "an integer >= 0")
_seed = _int_in(0, 2**32, "a seed in [0, 2^32)")


# ----------------------------------------------------------------------------- commands


def cmd_info(args: argparse.Namespace) -> None:
    import os

    from ..descriptor import Descriptor

    d = Descriptor.load(args.descriptor)
    print(describe(d, args.descriptor, file_bytes=os.path.getsize(args.descriptor)))


def _printable(text: str) -> str:
    """``text`` with control and other non-printable characters escaped (\\x1b, \\n)."""
    return "".join(c if c.isprintable() else ascii(c)[1:-1] for c in text)


def describe(d, source: str = "", file_bytes: int | None = None) -> str:
    """Readable summary of a descriptor (what ``mi-gabor info`` prints)."""
    import numpy as np

    ex = d.example
    nb = d.nbytes()
    lines = [
        f"descriptor {source} (format version {d.version}, seed {d.seed})",
        f"example    {_printable(ex.name) or '?'}: {ex.width}x{ex.height}, "
        f"{'gray' if ex.channels == 1 else 'RGB'}",
        f"channels   {d.n_channels}  noises {d.n_noises()}"
        + (f" + {d.n_sampled()} sampled" if d.n_sampled() else "")
        + f"  cosines {d.n_cosines()}"
        + "".join(f"  {kind} {n}" for kind, n in sorted(d.n_layers().items())),
    ]
    for i, ch in enumerate(d.channels):
        lines.append(f"  channel {i}: {len(ch.noises)} noises, {len(ch.cosines)} cosines, "
                     f"H on [{ch.histogram.input_range[0]:.3g}, {ch.histogram.input_range[1]:.3g}]")
        for n in ch.noises:
            c, r, _ = n.spectral_ellipse()
            lines.append(
                f"    noise  w={n.weight:.4g} f={n.frequency:.4g}"
                f" theta={np.degrees(n.orientation):.1f}deg"
                f" s=({n.scale[0]:.3g},{n.scale[1]:.3g}) alpha={np.degrees(n.rotation):.1f}deg"
                f" a={n.bandwidth:.4g} N={n.impulses_per_cell}"
                f"  | ellipse at ({c[0]:.3f},{c[1]:.3f}) radii ({r[0]:.3f},{r[1]:.3f})"
            )
        t = ch.spectrum
        if t is not None:
            lines.append(f"    sampled noise  w={t.weight:.4g} a={t.bandwidth:.4g} "
                         f"N={t.impulses_per_cell} table {t.side}x{t.side} (half plane, "
                         f"{sum(q > 0 for q in t.levels)} bins used) exponent {t.exponent:g}")
        for layer in ch.layers:
            lines.append(f"    {layer.describe()}")
        for w in ch.cosines:
            lines.append(f"    cosine A={w.amplitude:.4g} f=({w.frequency[0]:.4g},"
                         f"{w.frequency[1]:.4g}) phase={w.phase:.3f}")
    lines.append(
        f"memory     {nb['total']} bytes in the evaluator (noises {nb['noises']}, cosines "
        f"{nb['cosines']}, H {nb['histogram']}, colour {nb['color']}"
        + (f", spectral tables {nb['spectra']}" if nb["spectra"] else "")
        + (f", layers {nb['layers']}" if nb["layers"] else "") + ")"
    )
    if file_bytes is not None:
        compact = len(d.to_json()) + 1
        version = d.to_dict()["version"]
        lines.append(f"file       {file_bytes} bytes on disk"
                     + ("" if file_bytes <= compact else
                        f" ({compact} once saved again, in format version {version})"))
    lines.append(
        f"example    {d.example_nbytes()} bytes as an 8-bit bitmap: the descriptor is "
        f"{d.example_nbytes() / max(nb['total'], 1):.1f}x smaller"
    )
    return "\n".join(lines)


#: ``synth`` to PNG streams row bands straight into the file above this many pixels, so
#: its memory no longer grows with the image (16384^2 in well under 1 GB).
STREAM_PIXELS = 1 << 24


def cmd_synth(args: argparse.Namespace) -> None:
    from ..budget import check
    from ..descriptor import Descriptor
    from ..image_io import check_not_inputs, check_writable, write_image
    from ..progress import ProgressBar
    from ..texture import synthesize
    from ..variant import ensure_variant

    out = check_writable(args.output, (".png", ".jpg", ".jpeg", ".exr", ".tif", ".tiff"))
    check_not_inputs({"the output": out}, {"the descriptor": args.descriptor})
    w, h = args.size
    for name, v in (("--offset x", args.offset[0]), ("--offset y", args.offset[1])):
        if abs(v) > MAX_OFFSET:
            raise MiGaborError(f"{name} must be within +-{MAX_OFFSET:g} example pixels "
                               f"(float32 resolves 1/8 pixel there), got {v:g}.")
    if w * h > MAX_SYNTH_PIXELS:
        raise MiGaborError(f"--size {w} {h} is {w * h:.3g} pixels, more than the "
                           f"{MAX_SYNTH_PIXELS:.3g} that synth makes (days of work).")
    stream = out.suffix.lower() == ".png" and w * h > STREAM_PIXELS
    # Whole image: float32, its 8/16-bit copy and the writer's buffers (~36 bytes/pixel).
    # A PNG stream holds one band: a tile's rows (2^20 pixels), or one whole row when a
    # row is longer (float pieces, their join, the bytes: ~32 bytes/pixel).
    need = 32 * max(w, 1 << 20) if stream else 36 * w * h
    check(need + 2**28, f"synthesizing {w}x{h} pixels" + ("" if stream else
                                                           f" as {out.suffix} (.png streams)"))
    d = Descriptor.load(args.descriptor)
    ensure_variant(args.variant)
    bar = ProgressBar("synth")
    kwargs = dict(offset=tuple(args.offset), zoom=args.zoom, seed=args.seed,
                  domain=args.domain, z=args.z, t=args.t, progress=bar,
                  filter=args.filter)
    if stream:
        _synth_png_stream(d, out, w, h, kwargs)
        bar.close()
        print(f"wrote {out} ({w}x{h}, streamed)")
        return
    img = synthesize(d, w, h, **kwargs)
    bar.close()
    if out.suffix.lower() == ".exr":
        from ..color import srgb_to_linear

        img = srgb_to_linear(img).astype("float32")
    write_image(out, img)
    print(f"wrote {out} ({w}x{h})")


#: Most pixels that synth makes (2^34: 131072^2).
MAX_SYNTH_PIXELS = 2**34
#: Largest |offset| that synth accepts: texture coordinates are float32 (24-bit mantissa),
#: so at 2^20 example pixels one step is 1/8 pixel; beyond, the image turns blocky.
MAX_OFFSET = float(2**20)


def _synth_png_stream(d, out, width: int, height: int, kwargs: dict) -> None:
    """Synthesize straight into a PNG file, one band of rows at a time (atomically)."""
    import numpy as np

    from ..atomic import atomic_write
    from ..image_io import PngStream, failure_reason
    from ..texture import synthesize

    def write(tmp):
        with open(tmp, "wb") as f:
            png = PngStream(f, width, height, 3)
            band = {}

            def sink(row0, col0, tile):
                if tile.shape[1] == width:
                    png.write_rows(tile)
                    return
                band[col0] = tile  # pieces of one long row: joined when it is complete
                if col0 + tile.shape[1] == width:
                    png.write_rows(np.concatenate([band[k] for k in sorted(band)], axis=1))
                    band.clear()

            synthesize(d, width, height, sink=sink, **kwargs)
            png.close()

    try:
        atomic_write(out, write)
    except OSError as e:
        raise MiGaborError(f"{out}: cannot write the image ({failure_reason(e)}).") from e



def _scene_file(arg: str):
    """A scene argument: a file, or the name of a bundled scene (``plane``)."""
    from pathlib import Path

    from .. import scenes as bundled

    path = Path(arg)
    if path.exists() or path.suffix or len(path.parts) > 1:
        return path
    if arg in bundled.names("scene"):
        return bundled.scene(arg)
    raise MiGaborError(
        f"{arg}: no such scene file, nor a bundled scene ({', '.join(bundled.names('scene'))})."
    )


def cmd_render(args: argparse.Namespace) -> None:
    from ..image_io import check_not_inputs
    from ..render import parse_defines, render_scene

    scene = _scene_file(args.scene)
    defines = parse_defines(args.define)
    check_not_inputs({"the output": args.output},
                     {"the scene": scene, **{f"-D {k}": v for k, v in defines.items()}})
    from ..progress import ProgressBar

    start = time.perf_counter()
    with ProgressBar("render") as bar:
        render_scene(scene, args.output, spp=args.spp, variant=args.variant,
                     defines=defines, seed=args.seed, progress=bar)
    print(f"wrote {args.output} in {time.perf_counter() - start:.1f}s")


def _analysis_kwargs(args: argparse.Namespace) -> dict:
    """The analysis options given on the command line (the others keep their defaults);
    one list for a single example and for a batch."""
    out = {k: getattr(args, k) for k in ("levels", "max_ellipses_per_area", "min_gain",
                                          "iterations", "seed", "method", "noise_budget")
           if getattr(args, k, None) is not None}
    if getattr(args, "no_lines", False):
        out["lines"] = False
    return out


def _is_batch(args: argparse.Namespace) -> bool:
    """Several examples, a folder of them, or an output folder: one descriptor each."""
    from pathlib import Path

    out = Path(args.output)
    return (len(args.examples) > 1 or any(Path(e).is_dir() for e in args.examples)
            or out.is_dir() or args.output.endswith(("/", os.sep)))


def cmd_analyze_batch(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..image_io import make_folder
    from ..progress import ProgressBar
    from . import batch

    if args.report:
        raise MiGaborError("--report applies to one example, not to a batch.")
    if args.scheduler is not None and args.jobs is not None:
        raise MiGaborError("--jobs applies to the local process pool, not with --scheduler.")
    examples = batch.collect_examples(args.examples)
    out_dir = Path(args.output)
    if out_dir.suffix.lower() == ".json" and not out_dir.is_dir():
        raise MiGaborError(f"{out_dir}: with several examples -o names an output folder, "
                           "not a .json file.")
    kwargs = _analysis_kwargs(args)
    cores = os.cpu_count() or 1
    jobs = max(1, min(args.jobs or cores, len(examples)))
    # Dr.Jit threads per task: the cores shared by the local processes (on a cluster, the
    # same count, so that both give the same work per task).
    threads = max(1, cores // jobs)
    tasks = batch.plan(examples, out_dir, kwargs, args.indent, threads)
    make_folder(out_dir)
    where = (f"the Dask cluster at {args.scheduler}" if args.scheduler
             else f"{jobs} process{'es' if jobs > 1 else ''}")
    print(f"analysing {len(tasks)} examples on {where} into {out_dir}/")
    bar = ProgressBar("analyze", unit="examples")
    bar.count(0, len(tasks))

    def report(row: dict) -> None:
        if row["status"] != "ok":
            bar.close()
            print(f"mi-gabor analyze: error: {row['error']}", file=sys.stderr)

    start = time.perf_counter()
    rows = batch.run_batch(tasks, jobs=jobs, scheduler=args.scheduler,
                           progress=lambda n, t, name: bar.count(n, t, name), on_row=report)
    bar.close()
    seconds = time.perf_counter() - start
    summary = out_dir / "summary.csv"
    batch.write_summary(rows, summary)
    ok = [r for r in rows if r["status"] == "ok"]
    for r in ok:
        print(f"wrote {r['descriptor']}")
    print(f"wrote {summary}")
    print(f"analysed {len(ok)} of {len(rows)} examples in {seconds:.1f}s "
          f"({60.0 * len(rows) / max(seconds, 1e-9):.1f} examples per minute)"
          + (f"; {len(rows) - len(ok)} failed (see {summary})" if len(ok) < len(rows) else ""))
    return 1 if len(ok) < len(rows) else 0


def cmd_analyze(args: argparse.Namespace) -> int | None:
    if _is_batch(args):
        return cmd_analyze_batch(args)
    args.example = args.examples[0]
    if args.jobs is not None or args.scheduler is not None:
        raise MiGaborError("--jobs and --scheduler apply to a batch (several examples or a "
                           "folder, -o a folder).")
    from mi_gabor.analysis import analyze_with_details
    from mi_gabor.analysis.example_input import WORKING_SIDE
    from mi_gabor.analysis.report import write_report

    from ..image_io import check_not_inputs, check_writable, image_header, make_folder
    from ..progress import ProgressBar
    from ..variant import ensure_texture_backend

    out = check_writable(args.output, (".json",))
    outputs = {"the descriptor": out}
    if args.report:
        from pathlib import Path

        outputs.update({f"the report's {n}": Path(args.report) / n
                        for n in ("report.png", "report.json")})
    check_not_inputs(outputs, {"the example": args.example})
    if args.report:
        make_folder(args.report, "report folder")
    ensure_texture_backend()
    kwargs = _analysis_kwargs(args)
    bar = ProgressBar("analyze")
    start = time.perf_counter()
    result = analyze_with_details(args.example, progress=bar, **kwargs)
    bar.close()
    seconds = time.perf_counter() - start
    if args.report:  # first: a failed report must not leave a descriptor behind
        write_report(result, args.report)
    result.descriptor.save(out, indent=args.indent)
    d = result.descriptor
    per = ", ".join(f"{len(c.noises)} noises + {len(c.cosines)} cosines"
                    + ("" if c.spectrum is None else " + 1 sampled noise")
                    + "".join(f" + {layer.KIND}" for layer in c.layers) for c in d.channels)
    print(f"wrote {out}: {d.n_channels} channel(s): {per}; {seconds:.2f}s")
    w, h = image_header(args.example)[:2]
    if max(w, h) > WORKING_SIDE:
        print(f"analysed the centred {min(w, WORKING_SIDE)}x{min(h, WORKING_SIDE)} crop of the "
              f"{w}x{h} example (a crop keeps the spectrum in cycles per pixel; larger "
              "examples add no information to a stationary texture's spectrum)")


def cmd_bench(args: argparse.Namespace) -> None:
    if args.fidelity:
        from .bench_fidelity import run_bench_fidelity

        run_bench_fidelity(as_json=args.json)
        return
    if args.structure:
        from .bench_structure import run_bench_structure

        run_bench_structure(as_json=args.json)
        return
    if args.filtering:
        from .bench_filtering import run_bench_filtering

        run_bench_filtering(as_json=args.json)
        return
    if args.memory:
        from .bench_memory import run_bench_memory

        run_bench_memory(args.photo_size, args.synth_size, as_json=args.json)
        return
    if getattr(args, "export", False):
        from .bench_export import run_bench_export

        run_bench_export(as_json=args.json)
        return
    if args.plugin:
        from .bench_plugin import run_plugin_bench

        run_plugin_bench(as_json=args.json)
        return
    from .bench import run_bench

    run_bench(as_json=args.json, analysis=not args.no_analysis, render=not args.no_render)


#: Measured peak bytes per pixel (of the larger image) of ``metrics`` (~2.8 KB at
#: 1024^2: spectra, local statistics, in float64), with a margin.
METRICS_BYTES_PER_PIXEL = 3200
#: Measured peak bytes per output pixel of each baseline, with a margin.
BASELINE_BYTES_PER_PIXEL = {"quilting": 400, "tsvq": 400, "rpn": 400}


def cmd_baseline(args: argparse.Namespace) -> None:
    from mi_gabor.comparisons.baselines import run_baseline

    from ..budget import check
    from ..image_io import check_not_inputs, check_writable, read_image, write_image
    from ..progress import ProgressBar

    out = check_writable(args.output, (".png", ".tif", ".tiff"))
    check_not_inputs({"the output": out}, {"the example": args.example})
    w, h = args.size
    check(BASELINE_BYTES_PER_PIXEL.get(args.method, 400) * w * h,
          f"{args.method} at {w}x{h} pixels")
    example = read_image(args.example, min_size=8)
    start = time.perf_counter()
    bar = ProgressBar(f"baseline {args.method}")
    img = run_baseline(args.method, example, tuple(args.size), seed=args.seed, progress=bar)
    bar.close()
    write_image(out, img)
    print(f"wrote {out} ({args.method}, {time.perf_counter() - start:.2f}s)")


def cmd_metrics(args: argparse.Namespace) -> None:
    from mi_gabor.comparisons.metrics import compare

    from ..budget import check
    from ..image_io import image_header, read_image

    pixels = max(image_header(p)[0] * image_header(p)[1]
                 for p in (args.example, args.synthesized))
    check(METRICS_BYTES_PER_PIXEL * pixels, f"metrics on {pixels} pixels")
    example = read_image(args.example, min_size=8)
    synth = read_image(args.synthesized, min_size=8)
    if (example.ndim == 3) != (synth.ndim == 3):
        raise MiGaborError(
            f"{args.synthesized}: is {'colour' if synth.ndim == 3 else 'gray'} but "
            f"{args.example} is {'colour' if example.ndim == 3 else 'gray'}."
        )
    # bytes and seconds are unknown for a file: leave them out (JSON has no NaN)
    m = {k: v for k, v in compare(example, synth).items() if v == v}
    if args.json:
        print(json.dumps(m, indent=1, allow_nan=False))
    else:
        width = max(map(len, m), default=0)  # the longest name sets the column
        for k, v in m.items():
            print(f"{k:{width}s}  {v:.6g}")


def cmd_figure(args: argparse.Namespace) -> None:
    from mi_gabor.comparisons.figures import make_figure

    make_figure(args.number, out=args.out, examples=args.examples, size=args.size, seed=args.seed,
                fast=args.fast)


def cmd_scenes(args: argparse.Namespace) -> None:
    from .. import scenes as bundled

    if args.copy is None:
        for kind in ("scene", "example", "descriptor"):
            print(f"{kind}s: {', '.join(bundled.names(kind))}")
        print(f"bundled in {bundled.root()}")
        return
    written = bundled.copy_to(args.copy)
    print(f"copied {len(written)} files into {args.copy} "
          f"(existing files kept); render one with: mi-gabor render {args.copy}/plane.xml -o x.png")


def cmd_demo(args: argparse.Namespace) -> None:
    from .demo import run_demo

    run_demo(args.out, example=args.example, spp=args.spp)


# ----------------------------------------------------------------------------- export, view


def _descriptor_argument(arg: str):
    """A descriptor argument: a file, or the name of a bundled descriptor (``wood``)."""
    from pathlib import Path

    from .. import scenes as bundled

    path = Path(arg)
    if not path.exists() and not path.suffix and len(path.parts) == 1 \
            and arg in bundled.names("descriptor"):
        path = bundled.descriptor(arg)
    return path


def _export_options(args: argparse.Namespace, path):
    from ..export import Options, identifier

    name = args.name or identifier(path.stem)
    return Options(name=name, domain=args.domain, seed=args.seed, depth_axis=args.depth_axis,
                   time_scale=args.time_scale)


def _example_for(args: argparse.Namespace, path, d):
    from pathlib import Path

    from ..export.viewer import find_example

    if args.example:
        example = Path(args.example)
        if not example.is_file():
            raise MiGaborError(f"{example}: no such example image.")
        return example
    return find_example(path, d)


def cmd_export(args: argparse.Namespace) -> None:
    from pathlib import Path

    from ..descriptor import Descriptor
    from ..export.files import FORMATS, render_texts, write_texts
    from ..image_io import check_not_inputs, check_writable

    outputs = {fmt: getattr(args, fmt) for fmt in FORMATS if getattr(args, fmt)}
    if not outputs:
        raise MiGaborError("nothing to export: give --glsl, --html, --osl or --blender OUT.")
    path = _descriptor_argument(args.descriptor)
    outputs = {fmt: check_writable(p, FORMATS[fmt][0]) for fmt, p in outputs.items()}
    check_not_inputs({f"the {FORMATS[f][1]}": p for f, p in outputs.items()},
                     {"the descriptor": path})
    d = Descriptor.load(path)
    opts = _export_options(args, path)
    example = _example_for(args, path, d) if "html" in outputs else None
    texts = render_texts(d, outputs, opts, str(path), example)
    for out in write_texts(texts):
        print(f"wrote {out} ({Path(out).stat().st_size} bytes)")
    if "html" in outputs and example is None:
        print(f"(no example image next to {path}: the page says it is absent; --example "
              "IMAGE embeds one)")


def cmd_view(args: argparse.Namespace) -> None:
    import tempfile
    import webbrowser
    from pathlib import Path

    from ..descriptor import Descriptor
    from ..export.files import render_texts, write_texts

    path = _descriptor_argument(args.descriptor)
    d = Descriptor.load(path)
    args.domain = "uv"
    opts = _export_options(args, path)
    folder = Path(tempfile.mkdtemp(prefix="mi-gabor-view-"))
    page = folder / f"{opts.name}.html"
    write_texts(render_texts(d, {"html": page}, opts, str(path), _example_for(args, path, d)))
    print(f"wrote {page}")
    if not args.no_open and not webbrowser.open(page.as_uri()):
        print("no browser to open it with: open the file above in one")


def _add_export_commands(command, bench: argparse.ArgumentParser) -> None:
    """The ``export`` and ``view`` subcommands (``command(name, help)`` makes a parser),
    and ``bench --export``."""
    s = command("export", "a descriptor as GLSL (WebGL2), a viewer page, OSL or a Blender "
                          "script, evaluating the same values as the Dr.Jit evaluator")
    s.add_argument("descriptor", help="descriptor file (.json), or a bundled descriptor's name")
    s.add_argument("--glsl", metavar="OUT", help="GLSL ES 3.00 functions (.glsl)")
    s.add_argument("--html", metavar="OUT",
                   help="a self-contained WebGL2 viewer page (.html)")
    s.add_argument("--osl", metavar="OUT", help="an OSL shader for Blender Cycles (.osl)")
    s.add_argument("--blender", metavar="OUT",
                   help="a script (.py) that builds the material with the OSL Script node "
                        "when run in Blender")
    s.add_argument("--name", default=None,
                   help="prefix of the generated functions (default: from the file name)")
    s.add_argument("--domain", choices=["uv", "solid", "solid_time"], default="uv",
                   help="uv: texture coordinates; solid: position; solid_time: position "
                        "and time (--glsl and --osl)")
    s.add_argument("--seed", type=_seed, default=None,
                   help="noise seed, integer in [0, 2^32) (default: the descriptor's)")
    s.add_argument("--depth-axis", choices=["x", "y"], default="x",
                   help="solid domains: the image axis whose scale the extra dimensions take")
    s.add_argument("--time-scale", type=float, default=1.0,
                   help="solid_time: example widths travelled per unit of time")
    s.add_argument("--example", default=None, metavar="IMAGE",
                   help="--html: the example image to show (default: <name>.png next to "
                        "the descriptor, if there is one)")
    s.set_defaults(func=cmd_export)

    s = command("view", "write the viewer page to a temporary folder and open it")
    s.add_argument("descriptor", help="descriptor file (.json), or a bundled descriptor's name")
    s.add_argument("--name", default=None, help="prefix of the generated functions")
    s.add_argument("--seed", type=_seed, default=None,
                   help="noise seed, integer in [0, 2^32) (default: the descriptor's)")
    s.add_argument("--example", default=None, metavar="IMAGE",
                   help="the example image to show (default: <name>.png next to the "
                        "descriptor)")
    s.add_argument("--no-open", action="store_true", help="only write the page")
    s.set_defaults(func=cmd_view, depth_axis="x", time_scale=1.0)

    bench.add_argument("--export", action="store_true",
                       help="the exported GLSL in headless Chromium (SwiftShader, CPU) against "
                            "the Dr.Jit LLVM evaluator, 512^2 frames, point and filtered")


# ----------------------------------------------------------------------------- parser

#: The analysis's defaults, as shown in ``analyze --help`` (a test checks them against
#: ``AnalysisOptions``; the library is not imported to build the parser).
ANALYSIS_DEFAULTS = {"levels": 3, "max_ellipses_per_area": 2, "min_gain": 2.0,
                     "iterations": 6, "seed": 0, "method": "spectral", "noise_budget": 0,
                     "lines": True}


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows "(default: X)" for options with a real default; none for None and flags."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if ("%(default)" in text or default is None or default is argparse.SUPPRESS
                or isinstance(default, bool) or default == []
                or not action.option_strings):
            return text
        if isinstance(default, (list, tuple)):
            return f"{text} (default: {' '.join(str(v) for v in default)})"
        return text + " (default: %(default)s)"


def _version() -> str:
    from importlib import metadata

    from .. import __version__
    from ..descriptor import VERSION

    def v(name: str) -> str:
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return "not installed"

    return (f"mi-gabor {__version__} (mitsuba {v('mitsuba')}, drjit {v('drjit')}, "
            f"descriptor format version {VERSION})")


def _add_variant(s: argparse.ArgumentParser) -> None:
    s.add_argument("-m", "--variant", default=None, metavar="VARIANT",
                   help="Mitsuba variant, as mitsuba -m (default: the active one, else "
                        "$MI_GABOR_VARIANT, else llvm_ad_rgb, the CPU one)")


def build_parser() -> argparse.ArgumentParser:
    from ..render import DISPLAY_FORMATS, LINEAR_FORMATS

    p = argparse.ArgumentParser(
        prog="mi-gabor",
        description="Procedural descriptions of noisy textures by example (Gilet & Dischler 2010).",
        formatter_class=_HelpFormatter,
    )
    p.add_argument("--version", action="version", version=_version())
    # Options every command takes, after the command's name.
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("-q", "--quiet", action="store_true",
                        help="no progress bar (it is shown only on a terminal anyway)")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, help: str, description: str | None = None) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=help, description=description or help,
                              parents=[common], formatter_class=_HelpFormatter)

    s = command("info", "summarise a descriptor: parameters, sizes on disk and in memory")
    s.add_argument("descriptor", help="descriptor file (.json)")
    s.set_defaults(func=cmd_info)

    s = command("synth", "evaluate a descriptor on a pixel grid")
    s.add_argument("descriptor", help="descriptor file (.json)")
    s.add_argument("-o", "--output", required=True,
                   help="output image: .png or .jpg (sRGB 8 bit), .tif (sRGB 16 bit), "
                        ".exr (linear float)")
    s.add_argument("--size", nargs=2, type=_positive_int, default=[512, 512], metavar=("W", "H"),
                   help="output size, pixels")
    s.add_argument("--domain", choices=["uv", "solid", "solid_time"], default="uv",
                   help="uv: 2D texture; solid: a z slice of the 3D noise; solid_time: a "
                        "z slice at time t")
    s.add_argument("--offset", nargs=2, type=float, default=[0.0, 0.0], metavar=("X", "Y"),
                   help="texture-space position of the top-left corner, example pixels")
    s.add_argument("--zoom", type=float, default=1.0, help="output pixels per example pixel")
    s.add_argument("--filter", choices=["gabor", "none"], default="gabor",
                   help="zoom < 1: filter each noise by the pixel footprint (gabor, default) "
                        "or point-sample (none)")
    s.add_argument("--z", type=float, default=0.0, help="slice depth (solid domains), pixels")
    s.add_argument("--t", type=float, default=0.0, help="slice time (solid_time), pixels")
    s.add_argument("--seed", type=_seed, default=None,
                   help="noise seed, integer in [0, 2^32) (default: the descriptor's)")
    _add_variant(s)
    s.set_defaults(func=cmd_synth)

    s = command("render", "render a Mitsuba scene that uses gabor_noise")
    s.add_argument("scene", help="scene file, or the name of a bundled scene (mi-gabor scenes)")
    s.add_argument("-o", "--output", required=True,
                   help=f"output image: {' '.join(DISPLAY_FORMATS)} (sRGB 8 bit) or "
                        f"{' '.join(LINEAR_FORMATS)} (linear float)")
    s.add_argument("--spp", type=_int_in(1, 65537, "samples per pixel in [1, 65536]"),
                   default=None,
                   help="samples per pixel (default: the scene's sampler's sample_count)")
    _add_variant(s)
    s.add_argument("--seed", type=_seed, default=0,
                   help="sampler seed, integer in [0, 2^32)")
    s.add_argument("-D", dest="define", action="append", default=[], metavar="NAME=VALUE",
                   help="set a scene parameter ($NAME in the XML), as mitsuba -D; repeatable "
                        "(the bundled scenes take res, spp, texture, ...)")
    s.set_defaults(func=cmd_render)

    a = ANALYSIS_DEFAULTS
    s = command("analyze", "example image -> descriptor (or many: a folder, -o a folder)")
    s.add_argument("examples", nargs="+", metavar="EXAMPLE",
                   help="example image: PNG, JPEG or TIFF, at least 16x16 pixels; several, "
                        "or folders of them, for a batch")
    s.add_argument("-o", "--output", required=True,
                   help="descriptor file to write (.json); for a batch, the output folder "
                        "(one <name>.json per example and summary.csv)")
    s.add_argument("--levels", type=_positive_int, default=None,
                   help=f"quantization levels q of the spectrum, 1 to 8 (default: {a['levels']})")
    s.add_argument("--max-ellipses-per-area", type=_positive_int, default=None,
                   help="ellipses fitted per connected area of the quantized spectrum, 1 or 2 "
                        f"(default: {a['max_ellipses_per_area']})")
    s.add_argument("--min-gain", type=float, default=None,
                   help="a second ellipse is kept only if it divides the area's XOR pixel "
                        f"count by this factor, >= 1 (default: {a['min_gain']})")
    s.add_argument("--iterations", type=_non_negative_int, default=None,
                   help="weight relaxation rounds, syntheses of the whole texture; 0 keeps "
                        f"the energy-based weights (default: {a['iterations']})")
    s.add_argument("--seed", type=_seed, default=None,
                   help=f"the descriptor's seed, integer in [0, 2^32) (default: {a['seed']})")
    s.add_argument("--method", choices=("spectral", "paper", "sampled"), default=None,
                   help="paper: the paper's noises, one per quantized spectrum area, weights "
                        "relaxed through the evaluator; spectral: one moment ellipse per area "
                        "as a start, all noises fitted jointly on the whole spectrum, at most "
                        "one noise per area; sampled: per channel one noise whose impulses "
                        "draw their frequencies from a table fitted to the spectrum "
                        "(Galerne et al. 2012; descriptor format 3) "
                        f"(default: {a['method']})")
    s.add_argument("--noise-budget", type=_non_negative_int, default=None,
                   help="spectral method: most noises over all channels; 0: the count of "
                        "the paper's selected areas (one noise each) for the example, plus "
                        "extra noises only where they lower the predicted spectral distance, "
                        "never more than the paper method's count "
                        f"(default: {a['noise_budget']})")
    s.add_argument("--no-lines", action="store_true",
                   help="spectral method: no lines layer (by default the channel of most "
                        "variance gets one where it lowers the structure distance, issue 17: "
                        "a Gaussian field through H then, as before descriptor format 4)")
    s.add_argument("--report", default=None, metavar="DIR",
                   help="also write the analysis's figure (the paper's Figure 2) into DIR")
    s.add_argument("--jobs", type=_positive_int, default=None, metavar="N",
                   help="batch: worker processes (default: one per core)")
    s.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="batch: run on this Dask distributed scheduler (tcp://host:8786; "
                        "pip install 'mi-gabor[distributed]'); workers must see the inputs "
                        "at the same paths")
    s.add_argument("--indent", type=_non_negative_int, default=None, metavar="N",
                   help="indent the descriptor's JSON by N spaces per level, for reading "
                        "(default: one line, the smallest file)")
    s.set_defaults(func=cmd_analyze)

    s = command("bench", "print speed figures (evaluations/s, render and analysis times)")
    s.add_argument("--json", action="store_true", help="print the figures as JSON")
    s.add_argument("--no-analysis", action="store_true", help="skip the analysis benchmark")
    s.add_argument("--no-render", action="store_true", help="skip the render benchmark")
    s.add_argument("--fidelity", action="store_true",
                   help="the analysis's fidelity targets on every bundled example at 256^2: "
                        "spectral, paper and sampled methods against random phase (a few minutes)")
    s.add_argument("--structure", action="store_true",
                   help="structure distance and ratio (band statistics against the Gaussian "
                        "oracle) of random phase, the oracle, ours, sampled, TSVQ and quilting "
                        "on the bundled examples and 5 unseen crops, 256^2, seeds 0-3 "
                        "(about 10 minutes)")
    s.add_argument("--filtering", action="store_true",
                   help="footprint filtering figures instead (plane and solid, 512^2, minutes)")
    s.add_argument("--memory", action="store_true",
                   help="peak memory and time of analyze on a large photo and of a large "
                        "streamed synth, each in a child process")
    s.add_argument("--photo-size", type=_positive_int, default=4096, metavar="N",
                   help="--memory: side of the photo analysed, pixels")
    s.add_argument("--synth-size", type=_positive_int, default=8192, metavar="N",
                   help="--memory: side of the synthesized PNG, pixels (16384: ~10 min)")
    s.add_argument("--plugin", action="store_true",
                   help="only the plugin's eval_1_grad against eval_1 (CPU-seconds, ratio)")
    s.set_defaults(func=cmd_bench)

    s = command("baseline", "run a comparison method on an example")
    s.add_argument("method", choices=["quilting", "tsvq", "rpn"],
                   help="quilting (Efros-Freeman), tsvq (Wei-Levoy), rpn (random phase noise)")
    s.add_argument("example", help="example image: PNG, JPEG or TIFF")
    s.add_argument("-o", "--output", required=True,
                   help="output image: .png (8 bit) or .tif (16 bit)")
    s.add_argument("--size", nargs=2, type=_positive_int, default=[256, 256], metavar=("W", "H"),
                   help="output size, pixels")
    s.add_argument("--seed", type=_seed, default=0, help="random seed, integer in [0, 2^32)")
    s.set_defaults(func=cmd_baseline)

    s = command("metrics", "texture metrics of a synthesized image against its example "
                          "(spectra, structure, histograms, colour)")
    s.add_argument("example", help="example image")
    s.add_argument("synthesized", help="synthesized image to score")
    s.add_argument("--json", action="store_true", help="print the metrics as JSON")
    s.set_defaults(func=cmd_metrics)

    s = command("figure", "regenerate one of the paper's figures (or 7: issue 17's structure "
                          "comparison)")
    s.add_argument("number", type=int, choices=range(1, 8), metavar="N",
                   help="figure number, 1 to 6 (the paper's) or 7")
    s.add_argument("--out", default="out/figures", metavar="DIR",
                   help="output folder (created)")
    s.add_argument("--examples", default=None, metavar="DIR",
                   help="figure 3: folder of examples; figure 2: an example image or folder "
                        "(default: the bundled examples)")
    s.add_argument("--size", type=_positive_int, default=256,
                   help="side of each synthesized or rendered image, pixels")
    s.add_argument("--seed", type=_seed, default=0, help="random seed, integer in [0, 2^32)")
    s.add_argument("--fast", action="store_true",
                   help="small sizes, few samples and iterations, for a quick look")
    s.set_defaults(func=cmd_figure)

    s = command("scenes", "list the bundled scenes, examples and descriptors")
    s.add_argument("--copy", default=None, metavar="DIR",
                   help="copy them into DIR, as editable files")
    s.set_defaults(func=cmd_scenes)

    s = command("demo", "analyze a bundled example and render it in scenes")
    s.add_argument("--out", default="out/demo", metavar="DIR", help="output folder (created)")
    s.add_argument("--example", default=None,
                   help="example image (default: the bundled wood.png)")
    s.add_argument("--spp", type=_positive_int, default=32,
                   help="samples per pixel of the renders")
    s.set_defaults(func=cmd_demo)
    _add_export_commands(command, sub.choices["bench"])
    for name in ("synth", "render", "analyze", "baseline", "metrics"):
        sub.choices[name].add_argument(
            "--memory-budget", default=None, metavar="SIZE",
            help="most memory the command may plan to use, e.g. 4G or 512M (default: half "
                 "of the machine's memory, or $MI_GABOR_MEMORY_BUDGET); larger work is "
                 "refused with one sentence")
    return p


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that every ``finally`` and temporary-file clean-up runs."""


def _on_sigterm(signum, frame):
    raise Terminated()


def _quiet_stdout() -> None:
    """Point stdout at devnull, so that the interpreter's exit flush cannot fail again
    (what the Python docs recommend for SIGPIPE)."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    import signal
    import threading

    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return _run(args)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        if argv is None:  # the program itself (tests pass argv): the process ends next
            import gc

            # Out of the collector's reach, so that interpreter shutdown does not traverse
            # every object: with scipy loaded that was 0.1-0.2 CPU-s of each analyze.
            gc.freeze()


def _run(args: argparse.Namespace) -> int:
    import errno

    from ..progress import quiet

    with warnings.catch_warnings(), quiet(args.quiet):
        # Library warnings (alpha ignored, ...) become one line each, not a stack.
        warnings.simplefilter("default")
        warnings.formatwarning = lambda msg, cat, *a, **k: f"mi-gabor: warning: {msg}\n"
        try:
            if getattr(args, "memory_budget", None) is not None:
                from ..budget import set_budget

                set_budget(args.memory_budget)
            status = args.func(args)  # None, or a status (a batch with failed examples)
            sys.stdout.flush()  # inside the try: a closed pipe or a full disk shows here
            if status:
                return int(status)
        except MiGaborError as e:
            print(f"mi-gabor {args.command}: error: {e}", file=sys.stderr)
            return 1
        except BrokenPipeError:
            _quiet_stdout()
            return 1
        except Terminated:
            print(f"mi-gabor {args.command}: terminated", file=sys.stderr)
            return 143
        except KeyboardInterrupt:
            print(f"mi-gabor {args.command}: interrupted", file=sys.stderr)
            return 130
        except MemoryError:
            print(f"mi-gabor {args.command}: error: out of memory (try a smaller size or "
                  "--memory-budget).", file=sys.stderr)
            return 1
        except OSError as e:
            if e.errno not in (errno.ENOSPC, errno.EFBIG, errno.EDQUOT, errno.EIO):
                raise
            where = f"{e.filename}: " if e.filename else "standard output: "
            print(f"mi-gabor {args.command}: error: {where}cannot write "
                  f"({e.strerror or 'write failed'}).", file=sys.stderr)
            _quiet_stdout()
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
