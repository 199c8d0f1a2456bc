"""The paper's Figure 3, measured: input, quilting, TSVQ, ours (and random-phase noise).

For each example: analyse it into a descriptor, synthesize ours through the
``gabor_noise`` evaluator, run the baselines at the same size and seed, and score every
result with :func:`mi_gabor.comparisons.metrics.compare`, beside the two references of
:func:`mi_gabor.comparisons.metrics.references` (random-phase pair: the estimator's floor;
histogram-matched white noise: the ceiling). Every ``structure_ratio`` is read against one
estimate of the example's Gaussian oracle (mean of 4 seeds at the figure's size).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mi_gabor import scenes as bundled
from mi_gabor.errors import MiGaborError
from mi_gabor.image_io import make_folder, read_image, write_image

from .baselines import run_baseline
from .gaussian_oracle import oracle_structure
from .metrics import compare, references
from .montage import Cell, montage
from .tables import LABELS, METHODS, write_tables

#: The paper's six textures, under the names of their bundled analogues, in its order.
FIGURE3_EXAMPLES = ("granite", "animal_skin", "carpet", "wood", "denim", "fur")


@dataclass
class TextureResult:
    """One row of the figure: the images of every method and their metrics."""

    name: str
    example: np.ndarray
    images: dict[str, np.ndarray] = field(default_factory=dict)
    metrics: dict[str, dict[str, float]] = field(default_factory=dict)
    references: dict[str, dict[str, float]] = field(default_factory=dict)
    analysis_s: dict[str, float] = field(default_factory=dict)
    counts: dict[str, str] = field(default_factory=dict)
    #: The Gaussian oracle's structure distance (:func:`.gaussian_oracle.oracle_structure`:
    #: mean, spread and seeds), the denominator of every ``structure_ratio``.
    oracle: dict[str, Any] = field(default_factory=dict)


def example_paths(examples: str | Path | None = None) -> list[Path]:
    """The examples of the figure: the six bundled ones, or every image in a folder
    (the six names first, in the paper's order, when the folder has them)."""
    folder = Path(examples) if examples else bundled.root() / "examples"
    if not folder.is_dir():
        raise MiGaborError(f"{folder}: no such folder of examples.")
    found = sorted(p for p in folder.iterdir()
                   if p.suffix.lower() in (".png", ".jpg", ".jpeg", ".tif", ".tiff"))
    if examples is None:
        found = [p for p in found if p.stem in FIGURE3_EXAMPLES]
    order = {n: i for i, n in enumerate(FIGURE3_EXAMPLES)}
    found.sort(key=lambda p: (order.get(p.stem, len(order)), p.name))
    if not found:
        raise MiGaborError(f"{folder}: no PNG, JPEG or TIFF example in this folder.")
    return found


def run_texture(path: Path, size: int, seed: int, fast: bool = False,
                progress: Callable[[str, float], None] | None = None) -> TextureResult:
    """Every method on one example, timed and measured; ``progress(stage, fraction)`` of
    this example (the analysis is about half of the work)."""

    def step(stage: str, fraction: float) -> None:
        if progress is not None:
            progress(f"{path.stem}: {stage}", fraction)

    from mi_gabor.analysis import analyze_with_details
    from mi_gabor.texture import synthesize

    example = read_image(path, min_size=16)
    res = TextureResult(path.stem, example)
    step("Gaussian oracle", 0.0)
    res.oracle = oracle_structure(example, (size, size))
    example_bytes = example.size  # 8 bits per channel: what example-based methods keep

    for k, (key, method) in enumerate((("ours", "spectral"), ("ours_paper", "paper"))):
        t0 = time.perf_counter()
        analysis = analyze_with_details(
            example, seed=seed, name=path.name, iterations=2 if fast else 6, method=method,
            progress=lambda st, f, k=k: step(st, 0.25 * (k + f)))
        res.analysis_s[key] = time.perf_counter() - t0
        desc = analysis.descriptor
        res.counts[key] = "/".join(f"{len(c.noises)}+{len(c.cosines)}" for c in desc.channels)

        t0 = time.perf_counter()
        ours = np.clip(synthesize(desc, size, size, seed=seed), 0.0, 1.0)
        ours_s = time.perf_counter() - t0
        if example.ndim == 2:
            ours = ours[..., 0]
        res.images[key] = ours
        res.metrics[key] = compare(example, ours, nbytes=desc.nbytes()["total"], seconds=ours_s,
                                   oracle_structure=res.oracle["structure"])

    for i, method in enumerate(("quilting", "tsvq", "rpn")):
        step(method, 0.6 + 0.1 * i)
        t0 = time.perf_counter()
        img = run_baseline(method, example, (size, size), seed=seed)
        seconds = time.perf_counter() - t0
        res.images[method] = img
        res.metrics[method] = compare(example, img, nbytes=example_bytes, seconds=seconds,
                                      oracle_structure=res.oracle["structure"])
    step("references", 0.9)
    res.references = references(example, (size, size), seed=seed,
                                oracle_structure=res.oracle["structure"])
    return res


def run_figure3(
    out: str | Path,
    *,
    examples: str | Path | None = None,
    size: int = 256,
    seed: int = 0,
    fast: bool = False,
    progress: Callable[[str, float], None] | None = None,
) -> list[TextureResult]:
    """Regenerate Figure 3 into ``out``: figure3.png, metrics.csv, metrics.md, report.html.

    Parameters
    ----------
    out : path
        Output folder (created). Per-method images go to ``out/images/``.
    examples : path, optional
        Folder of examples; default: the six bundled analogues of the paper's textures.
    size : int
        Side of every synthesized image, pixels.
    seed : int
        Seed of every method: the same seed gives the same files.
    fast : bool
        Quick settings (fewer relaxation iterations) for a look or a test.
    """

    if size < 16:
        raise MiGaborError(f"--size must be at least 16 pixels, got {size}.")
    paths = example_paths(examples)
    out = Path(out)
    make_folder(out / "images")
    results = []
    for i, p in enumerate(paths):
        if progress:
            progress(p.stem, i / len(paths))
        sub = None if progress is None else (
            lambda st, f, i=i: progress(st, (i + f) / len(paths)))
        results.append(run_texture(p, size, seed, fast, sub))
    if progress:
        progress("tables", 1.0)
    for r in results:
        write_image(out / "images" / f"{r.name}_input.png", r.example)
        for m in METHODS:
            write_image(out / "images" / f"{r.name}_{m}.png", r.images[m])
    figure = montage(
        [[Cell(r.example, f"{r.example.shape[1]}x{r.example.shape[0]}")]
         + [Cell(r.images[m]) for m in METHODS] for r in results],
        column_labels=[LABELS["input"]] + [LABELS[m] for m in METHODS],
        row_labels=[r.name.replace("_", " ") for r in results],
        cell=size,
        title="Figure 3: noisy textures by example (rows), by method (columns)",
    )
    write_image(out / "figure3.png", figure)
    write_tables(results, out)
    return results
