"""``mi-gabor figure N``: regenerate the figures of Gilet & Dischler 2010 (N = 1...6).

1. Gabor noise and its spectrum: isotropic with a carrier (two disks), scaled (ellipses),
   rotated, and with zero frequency (a centred ellipse).
2. The analysis of one example (the report of ``mi-gabor analyze --report``).
3. Input, quilting, TSVQ, ours (and random-phase noise), with the metric report.
4. Textures on surfaces in Mitsuba: the infinite plane, a uv-mapped sphere (distortion at
   the pole, a seam) and the same sphere with the solid texture.
5. A solid texture inside objects cut open, and frames of a 4D (animated) texture.
6. Sub-texture synthesis: small noisy pieces cropped from structured textures, analysed
   and synthesized.
7. (Issue 17, not the paper's.) Example | Gaussian oracle | ours without lines layers |
   ours (with the lines layers the analysis keeps), each with its structure ratio, and
   their band statistics (kurtosis and magnitude CV per band) as a small plot.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np

from mi_gabor import scenes as bundled
from mi_gabor.errors import MiGaborError
from mi_gabor.image_io import make_folder, read_image, write_image
from mi_gabor.measure import log_spectrum_image

from .montage import Cell, montage


def make_figure(
    number: int,
    *,
    out: str | Path = "out/figures",
    examples: str | Path | None = None,
    size: int = 256,
    seed: int = 0,
    fast: bool = False,
) -> list[Path]:
    """Write figure ``number`` into ``out`` and return the files written."""
    from mi_gabor.variant import ensure_variant

    makers = {1: figure1, 2: figure2, 3: figure3, 4: figure4, 5: figure5, 6: figure6,
              7: figure7}
    if number not in makers:
        raise MiGaborError(f"there is no figure {number}; the paper has figures 1 to 6, "
                           "and 7 is issue 17's structure comparison.")
    # Inputs first, so that a bad one leaves no empty output folder behind.
    if number == 2:
        examples = _figure2_example(examples)
    elif number == 3:
        from .figure3 import example_paths

        example_paths(examples)
    elif examples is not None:
        raise MiGaborError(f"--examples applies to figures 2 and 3, not to figure {number}.")
    out = make_folder(out)
    ensure_variant()
    files = makers[number](out, examples=examples, size=size, seed=seed, fast=fast)
    for f in files:
        print(f"wrote {f}")
    return files


# ----------------------------------------------------------------------------- helpers


def _descriptor(name: str):
    """A bundled descriptor (analysed example) or, if the bundle lacks it, an analysis."""
    from mi_gabor.descriptor import Descriptor

    path = bundled.descriptor(name)
    if path.is_file():
        return Descriptor.load(path), path
    raise MiGaborError(f"{path}: bundled descriptor missing; run 'mi-gabor analyze' first.")


def _render(scene: str, defines: dict[str, str], res: int, spp: int, seed: int,
            sun_only: bool = False) -> np.ndarray:
    """Render a bundled scene and return its sRGB-encoded image in [0, 1]; ``sun_only``
    leaves its constant (sky) emitter out."""
    import mitsuba as mi

    from mi_gabor.progress import ProgressBar
    from mi_gabor.render import load_scene, load_scene_without, render_passes

    defines = {"res": str(res), "spp": str(spp), **defines}
    if sun_only:
        sc = load_scene_without(bundled.scene(scene), "constant", defines)
    else:
        sc = load_scene(bundled.scene(scene), defines)
    with ProgressBar(f"render {scene}") as bar:
        img = mi.TensorXf(render_passes(sc, spp, seed, progress=bar))
    bmp = mi.Bitmap(img).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32,
                                 srgb_gamma=True)
    return np.clip(np.asarray(bmp), 0, 1)


# ----------------------------------------------------------------------------- figures


def figure1(out: Path, *, size: int = 256, seed: int = 0, **_) -> list[Path]:
    """Gabor noise spectral properties."""
    from mi_gabor.descriptor import (
        Channel,
        ColorTransform,
        Descriptor,
        ExampleInfo,
        GaborNoise,
        HistogramMap,
    )
    from mi_gabor.texture import synthesize

    a, f = 0.08, 0.15
    cases = [
        ("isotropic, f > 0: two disks", GaborNoise(1.0, f, 0.0, (1.0, 1.0), 0.0, a)),
        ("scaled s = (2.5, 1): ellipses", GaborNoise(1.0, f / 2.5, 0.0, (2.5, 1.0), 0.0, a)),
        ("scaled and rotated 35 deg", GaborNoise(1.0, f / 2.5, 0.0, (2.5, 1.0),
                                                 math.radians(-35), a)),
        ("f = 0: centred ellipse", GaborNoise(1.0, 0.0, 0.0, (2.5, 1.0), math.radians(-35), a)),
    ]
    cells_noise, cells_spec = [], []
    for caption, n in cases:
        d = Descriptor(ExampleInfo(size, size, 1, caption),
                       ColorTransform((0.5,) * 3, ((1.0,),) * 3),
                       (Channel((n,), (), HistogramMap.identity(-4, 4)),), seed=seed)
        img = synthesize(d, size, size, stage="noise")[..., 0]
        cells_noise.append(Cell(np.clip(0.5 + img / 6.0, 0, 1)))
        cells_spec.append(Cell(log_spectrum_image(img), caption))
    fig = montage([cells_noise, cells_spec], cell=size,
                  row_labels=["noise", "log10 power spectrum: black to white over up to 4 "
                              "decades; centre: zero frequency; edges: +-1/2 cycle/px"],
                  title="Figure 1: Gabor noise (top) and its power spectrum (bottom)")
    path = out / "figure1.png"
    write_image(path, fig)
    return [path]


def figure2(out: Path, *, examples: str | Path | None = None, seed: int = 0, **_) -> list[Path]:
    """The analysis of one example (default: the bundled wood)."""
    from mi_gabor.analysis import analyze_with_details
    from mi_gabor.analysis.report import write_report

    example = _figure2_example(examples)
    result = analyze_with_details(example, seed=seed)
    write_report(result, out / "figure2_report")
    path = out / "figure2.png"
    shutil.copyfile(out / "figure2_report" / "report.png", path)
    descriptor = out / f"figure2_{example.stem}.json"
    result.descriptor.save(descriptor)
    return [path, descriptor, out / "figure2_report" / "report.png",
            out / "figure2_report" / "report.json"]


def _figure2_example(examples: str | Path | None) -> Path:
    """The example of figure 2: a given image, the first image of a folder, or wood."""
    from .figure3 import example_paths

    if examples is None:
        return bundled.example("wood")
    path = Path(examples)
    if path.is_dir():
        return example_paths(path)[0]
    if not path.is_file():
        raise MiGaborError(f"{path}: no such example image or folder.")
    return path


def figure3(out: Path, *, examples: str | Path | None = None, size: int = 256, seed: int = 0,
            fast: bool = False) -> list[Path]:
    """Figure 3 and its metric reports (:func:`mi_gabor.comparisons.figure3.run_figure3`)."""
    from mi_gabor.progress import ProgressBar

    from .figure3 import run_figure3

    bar = ProgressBar("figure 3")
    results = run_figure3(out, examples=examples, size=96 if fast else size, seed=seed,
                          fast=fast, progress=bar)
    bar.close()
    from .tables import METHODS

    images = [out / "images" / f"{r.name}_{m}.png" for r in results for m in ("input", *METHODS)]
    return [out / n for n in ("figure3.png", "metrics.csv", "metrics.md", "report.html")] + images


def figure4(out: Path, *, size: int = 256, seed: int = 0, fast: bool = False, **_) -> list[Path]:
    """Textures on 3D surfaces: infinite plane; uv sphere (distortion, seam); solid sphere;
    the plane at 1 spp unfiltered and filtered, and a high-spp reference."""
    res, spp = (96, 4) if fast else (size, 32)
    _, wood = _descriptor("wood")
    plane = _render("plane.xml", {"texture": str(wood)}, res, spp, seed)
    bitmap = _render("plane_bitmap.xml", {}, res, spp, seed)
    spheres = _render("surface.xml", {"texture": str(wood)}, res, spp, seed)
    # Antialiasing: the plane at 1 spp point-sampled (path) and filtered by the pixel
    # footprint (path_footprint keeps the camera-ray differentials), and a reference.
    # Sun only (the sky emitter left out): at 1 spp the noise left is the texture's.
    ref_spp = 16 if fast else 256
    point = {"texture": str(wood), "integrator": "path", "filter": "none"}
    unfiltered = _render("plane.xml", point, res, 1, seed, sun_only=True)
    filtered = _render("plane.xml", {"texture": str(wood)}, res, 1, seed, sun_only=True)
    reference = _render("plane.xml", point, res, ref_spp, seed, sun_only=True)
    fig = montage(
        [[Cell(plane, "gabor_noise: no repetition"), Cell(bitmap, "bitmap tiled: repetition"),
          Cell(spheres, "left: uv (pole, seam); right: solid")],
         [Cell(unfiltered, "sun only, 1 spp, point-sampled: aliasing"),
          Cell(filtered, "sun only, 1 spp, filtered by the pixel footprint"),
          Cell(reference, f"sun only, reference: {ref_spp} spp point-sampled")]],
        cell=res, title="Figure 4: textures on surfaces (Mitsuba 3, gabor_noise plugin)",
    )
    path = out / "figure4.png"
    write_image(path, fig)
    return [path]


def figure5(out: Path, *, size: int = 256, seed: int = 0, fast: bool = False, **_) -> list[Path]:
    """Solid texture inside objects cut open; frames of a 4D texture."""
    res, spp = (96, 4) if fast else (size, 32)
    _, wood = _descriptor("wood")
    _, granite = _descriptor("granite")
    # A wider view than the scene's default (the sphere whole) and more samples: the grey
    # floor is lit by the sky, whose Monte Carlo noise shows at few samples.
    solid = _render("solid.xml", {"texture": str(wood), "fov": "55"}, res, max(16, 2 * spp),
                    seed)
    frames = []
    times = (0.0, 0.25, 0.5, 1.0)
    for t in times:
        frame = _render("animated.xml", {"texture": str(granite), "time": str(t)}, res,
                        max(1, spp // 2), seed)
        frames.append(frame)
        write_image(out / f"figure5_frame_t{t:.2f}.png", frame)
    # How much each frame moved away from t = 0: the slow evolution is hard to see by eye.
    gain = 4.0
    diffs = [np.clip(np.abs(f - frames[0]) * gain, 0, 1) for f in frames]
    fig = montage(
        [[Cell(solid, "solid texture: a block cut open (inside = its top face), a sphere")],
         [Cell(f, f"t = {t}") for f, t in zip(frames, times)],
         [Cell(d, f"|frame(t = {t}) - frame(0)| x {gain:g}") for d, t in zip(diffs, times)]],
        cell=res, row_labels=["3D", "4D frames", "change since t = 0"],
        title="Figure 5: solid (3D) and animated (4D) textures",
    )
    path = out / "figure5.png"
    write_image(path, fig)
    return [path] + [out / f"figure5_frame_t{t:.2f}.png" for t in times]


#: (source, crop box (row, col, height, width) or None: the quietest window, what it is)
SUBTEXTURES = (
    ("bark.png", (10, 8, 40, 40), "bark"),
    ("brick", (None, None, 64, 24), "brick wall: inside one brick"),
    ("chelsea", (20, 200, 48, 48), "cat: forehead fur"),
)


def _source(name: str) -> np.ndarray:
    """A bundled example, or one of scikit-image's CC0 images (brick, chelsea)."""
    if name in ("brick", "chelsea"):
        from skimage import data

        return getattr(data, name)().astype(np.float64) / 255.0
    return read_image(bundled.example(name))


def _quietest_window(image: np.ndarray, h: int, w: int) -> tuple[int, int]:
    """Top-left corner of the h x w window whose brightest pixel is darkest: on a brick
    wall, a window inside one brick (the mortar is bright)."""
    from scipy.ndimage import maximum_filter

    gray = image if image.ndim == 2 else image.mean(axis=2)
    peak = maximum_filter(gray, size=(h, w), mode="constant", cval=np.inf)
    # maximum_filter centres the window; keep only windows fully inside the image
    valid = peak[h // 2: gray.shape[0] - (h - 1 - h // 2), w // 2: gray.shape[1] - (w - 1 - w // 2)]
    r, c = np.unravel_index(np.argmin(valid), valid.shape)
    return int(r), int(c)


def _mark_box(image: np.ndarray, r: int, c: int, h: int, w: int, cell: int) -> np.ndarray:
    """The image in RGB with a red box (black-edged, so it shows on red too) around the
    window, thick enough to stay 2 px wide once the montage shrinks it to ``cell``."""
    out = np.array(image if image.ndim == 3 else np.repeat(image[..., None], 3, 2))
    t = max(1, math.ceil(2 * max(out.shape[:2]) / cell))  # source pixels per 2 shown
    H, W = out.shape[:2]
    for colour, grow in (((0, 0, 0), t), ((1, 0, 0), 0)):
        top, left = max(r - t - grow, 0), max(c - t - grow, 0)
        bottom, right = min(r + h + t + grow, H), min(c + w + t + grow, W)
        band = t + grow
        out[top:top + band, left:right] = colour
        out[bottom - band:bottom, left:right] = colour
        out[top:bottom, left:left + band] = colour
        out[top:bottom, right - band:right] = colour
    out[r:r + h, c:c + w] = np.array(image if image.ndim == 3 else
                                     np.repeat(image[..., None], 3, 2))[r:r + h, c:c + w]
    return out


def figure6(out: Path, *, size: int = 256, seed: int = 0, fast: bool = False, **_) -> list[Path]:
    """Sub-texture synthesis: small noisy pieces of structured textures."""
    from mi_gabor.analysis import analyze
    from mi_gabor.texture import synthesize

    size = 96 if fast else size
    rows = []
    for src, (r, c, h, w), what in SUBTEXTURES:
        image = _source(src)
        if r is None:
            r, c = _quietest_window(image, h, w)
        piece = image[r:r + h, c:c + w]
        marked = _mark_box(image, r, c, h, w, size)
        d = analyze(piece, seed=seed, name=f"{what} piece", iterations=2 if fast else 6)
        synth = np.clip(synthesize(d, size, size, seed=seed), 0, 1)
        rows.append([Cell(marked, "source (red box: the piece)"), Cell(piece, f"piece {w}x{h}"),
                     Cell(synth, f"{d.n_noises()} noises, {d.n_cosines()} cosines")])
    fig = montage(rows, cell=size, row_labels=[s[2].split(":")[0] for s in SUBTEXTURES],
                  title="Figure 6: sub-texture synthesis from structured textures")
    path = out / "figure6.png"
    write_image(path, fig)
    return [path]


#: Figure 7's examples: unseen crops and bundled examples with lines, veins and grain.
FIGURE7_EXAMPLES = ("gravel", "marble_veins", "carpet", "grass", "coffee_wood")
#: Seeds whose mean structure distance each caption gives (the images are of ``seed``).
FIGURE7_SEEDS = (0, 1, 2, 3)
#: Plot colours: example, oracle, ours without lines, ours.
_PLOT_COLOURS = ((0, 0, 0), (150, 150, 150), (40, 90, 220), (220, 40, 40))


def _example_by_name(name: str) -> np.ndarray:
    """A bundled example or an unseen crop (:mod:`.unseen`), by name."""
    from .unseen import CROPS, unseen_example

    if name in CROPS:
        return unseen_example(name)
    return read_image(bundled.example(name), min_size=16)


def _stats_plot(stats: list, size: int) -> np.ndarray:
    """The band statistics of each image as two small plots, one above the other: ln
    kurtosis and magnitude CV against the band (scales fine to coarse, the orientations
    of each scale in turn), one polyline per image (:data:`_PLOT_COLOURS`); dashed the
    Gaussian field's values (ln 3, 0.523)."""
    from PIL import Image, ImageDraw, ImageFont

    from mi_gabor.band_statistics import GAUSSIAN_KURTOSIS, RAYLEIGH_CV

    font = ImageFont.load_default()
    img = Image.new("RGB", (size, size), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    half = size // 2
    panels = [("ln kurt", [np.log(s.kurtosis).ravel() for s in stats],
               math.log(GAUSSIAN_KURTOSIS)),
              ("mag CV", [s.magnitude_cv.ravel() for s in stats], RAYLEIGH_CV)]
    for k, (label, series, gauss) in enumerate(panels):
        y0, y1 = k * half + 14, (k + 1) * half - 4
        lo = min(min(float(np.min(v)) for v in series), gauss)
        hi = max(max(float(np.max(v)) for v in series), gauss)
        span = max(hi - lo, 1e-6)

        def pt(i: int, v: float, n: int, y0=y0, y1=y1, lo=lo, span=span) -> tuple[int, int]:
            return (6 + round(i * (size - 12) / max(n - 1, 1)),
                    round(y1 - (v - lo) / span * (y1 - y0)))

        n = len(series[0])
        gy = pt(0, gauss, n)[1]
        for x in range(6, size - 6, 6):
            draw.line([(x, gy), (x + 3, gy)], fill=(190, 190, 190))
        for v, colour in zip(series, _PLOT_COLOURS):
            draw.line([pt(i, float(v[i]), n) for i in range(n)], fill=colour, width=2)
        draw.text((6, k * half + 1), f"{label} {lo:.2f}..{hi:.2f}", fill=(0, 0, 0), font=font)
    return np.asarray(img, dtype=np.float64) / 255.0


def figure7(out: Path, *, size: int = 256, seed: int = 0, fast: bool = False, **_) -> list[Path]:
    """Issue 17's structure comparison (see the module notes); also ``figure7.json``, the
    structure ratios (means over ``FIGURE7_SEEDS``) and which channels got lines."""
    import json

    from mi_gabor.analysis import analyze
    from mi_gabor.measure import band_statistics, structure_distance
    from mi_gabor.texture import synthesize

    from .gaussian_oracle import STRUCTURE_ORACLE, gaussian_oracle, oracle_structure

    names = FIGURE7_EXAMPLES[:2] if fast else FIGURE7_EXAMPLES
    size = 96 if fast else size
    seeds = FIGURE7_SEEDS[:2] if fast else FIGURE7_SEEDS
    shape = (size, size)
    rows, table = [], {}
    for name in names:
        ex = _example_by_name(name)
        ref = band_statistics(ex)
        oracle = oracle_structure(ex, shape, seeds)["structure"]
        today = analyze(ex, seed=0, lines=False, name=name)
        ours = analyze(ex, seed=0, name=name)

        def image(d, s, gray=ex.ndim == 2):
            img = np.clip(synthesize(d, size, size, seed=s), 0.0, 1.0)
            return img[..., 0] if gray else img

        makers = {"oracle": lambda s, ex=ex: gaussian_oracle(ex, shape, s, **STRUCTURE_ORACLE),
                  "today": lambda s, d=today: image(d, s), "ours": lambda s, d=ours: image(d, s)}
        ratios = {m: float(np.mean([structure_distance(ref, make(s)) for s in seeds])) / oracle
                  for m, make in makers.items()}
        shown = {m: np.clip(make(seed), 0.0, 1.0) for m, make in makers.items()}
        lines = [c for c, ch in enumerate(ours.channels) if ch.layers]
        table[name] = {"structure_ratio": ratios, "lines_channels": lines}
        plot = _stats_plot([ref] + [band_statistics(shown[m]) for m in makers], size)
        rows.append([
            Cell(ex, f"example {ex.shape[1]}x{ex.shape[0]}"),
            Cell(shown["oracle"], f"Gaussian oracle: ratio {ratios['oracle']:.2f}"),
            Cell(shown["today"], f"ours without lines: ratio {ratios['today']:.2f}"),
            Cell(shown["ours"], f"ours: ratio {ratios['ours']:.2f}, lines on "
                                + (f"channel {', '.join(map(str, lines))}" if lines
                                   else "no channel")),
            Cell(plot, "band statistics: example black, oracle gray, without lines blue, "
                       "ours red"),
        ])
    fig = montage(rows, cell=size, row_labels=list(names),
                  title=f"Figure 7 (issue 17): structure ratio = structure distance over the "
                        f"Gaussian oracle's (means of seeds {list(seeds)}; images of seed {seed})")
    path = out / "figure7.png"
    write_image(path, fig)
    data = out / "figure7.json"
    data.write_text(json.dumps({"size": size, "seeds": list(seeds), "textures": table},
                               indent=1) + "\n")
    return [path, data]
