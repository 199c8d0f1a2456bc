"""Descriptors of a folder of examples: ``scenes/examples/*.png -> scenes/descriptors/``.

``python -m mi_gabor.analysis.bundle`` re-analyses the bundled examples into the bundled
descriptors with the default analysis (what ``tests/test_bundled_descriptors.py`` checks
them against, byte for byte, on this CPU and as on an AVX2 one).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mi_gabor.errors import MiGaborError
from mi_gabor.image_io import make_folder

from .pipeline import analyze_with_details


def bundle_examples(
    example_dir: str | os.PathLike,
    out_dir: str | os.PathLike,
    *,
    progress: Callable[[str, float], None] | None = None,
    **analysis: Any,
) -> list[dict[str, Any]]:
    """Analyse every PNG of a folder and write ``<name>.json`` descriptors.

    Parameters
    ----------
    example_dir : path-like
        Folder of ``*.png`` examples (not searched recursively).
    out_dir : path-like
        Folder for the descriptors (created if missing). Each file is written
        atomically; existing ones are replaced.
    progress : callable, optional
        ``progress(name, fraction of the examples done)``.
    **analysis
        Passed to :func:`mi_gabor.analysis.analyze_with_details` (defaults otherwise).

    Returns
    -------
    list of dict
        Per example, in name order: ``name``, ``path`` (of the descriptor), ``size``,
        ``noises`` and ``cosines`` (per channel), ``seconds``.

    Raises
    ------
    MiGaborError
        The folder is missing or holds no PNG, or an example cannot be analysed (the
        message names it; descriptors already written stay).
    """
    src = Path(example_dir)
    if not src.is_dir():
        raise MiGaborError(f"{src}: no such folder of examples.")
    pngs = sorted(p for p in src.iterdir() if p.suffix.lower() == ".png" and p.is_file())
    if not pngs:
        raise MiGaborError(f"{src}: the folder holds no PNG example.")
    dst = make_folder(out_dir, "descriptor folder")
    rows = []
    for i, png in enumerate(pngs):
        start = time.perf_counter()
        result = analyze_with_details(png, **analysis)
        seconds = time.perf_counter() - start
        d = result.descriptor
        out = dst / f"{png.stem}.json"
        d.save(out)
        rows.append({
            "name": png.stem,
            "path": str(out),
            "size": f"{d.example.width}x{d.example.height}",
            "noises": [len(c.noises) for c in d.channels],
            "cosines": [len(c.cosines) for c in d.channels],
            "seconds": seconds,
        })
        if progress is not None:
            progress(png.stem, (i + 1) / len(pngs))
    return rows


def main(argv: list[str] | None = None) -> int:
    """``python -m mi_gabor.analysis.bundle [EXAMPLES OUT]``: default analysis of every
    example (default: the bundled ones, into the bundled descriptors' folder)."""
    from mi_gabor import scenes
    from mi_gabor.variant import ensure_variant

    args = sys.argv[1:] if argv is None else argv
    if len(args) not in (0, 2):
        print("usage: python -m mi_gabor.analysis.bundle [EXAMPLES_DIR OUT_DIR]",
              file=sys.stderr)
        return 2
    src, dst = args or (scenes.root() / "examples", scenes.root() / "descriptors")
    ensure_variant()
    try:
        rows = bundle_examples(src, dst)
    except MiGaborError as e:
        print(f"bundle: {e}", file=sys.stderr)
        return 1
    for r in rows:
        print(f"wrote {r['path']} ({r['size']}, noises {r['noises']}, {r['seconds']:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
