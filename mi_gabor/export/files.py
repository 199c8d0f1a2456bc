"""Writing exports: every text is made first (a refused descriptor writes nothing), then
the files are written all or none: each to a temporary file beside it
(:func:`mi_gabor.atomic.atomic_write`), renamed into place only once every file is
written, so a failure writing one leaves no output of the command."""

from __future__ import annotations

from pathlib import Path

from ..atomic import atomic_write
from ..descriptor import Descriptor
from ..errors import MiGaborError
from .blender import blender_script
from .shader import Options, glsl, osl
from .viewer import viewer_html

#: Output kind -> (extensions, what it is).
FORMATS = {
    "glsl": ((".glsl", ".frag", ".txt"), "GLSL ES 3.00 functions"),
    "html": ((".html", ".htm"), "the WebGL2 viewer page"),
    "osl": ((".osl",), "the OSL shader"),
    "blender": ((".py",), "the Blender script"),
}


def render_texts(d: Descriptor, outputs: dict[str, Path], opts: Options, source: str,
                 example: Path | None = None) -> dict[Path, str]:
    """The text of each requested output (``outputs``: format -> path)."""
    texts: dict[Path, str] = {}
    osl_text = None
    for fmt, path in outputs.items():
        if fmt == "glsl":
            texts[path] = glsl(d, opts, source)
        elif fmt == "html":
            if opts.domain != "uv":
                raise MiGaborError("--html shows the uv domain (a plane); export the solid "
                                   "domains with --glsl or --osl.")
            texts[path] = viewer_html(d, opts, source, example)
        elif fmt in ("osl", "blender"):
            osl_text = osl_text or osl(d, opts, source)
            texts[path] = osl_text if fmt == "osl" else blender_script(
                osl_text, opts.name, source, d.example.width, d.example.height)
        else:
            raise MiGaborError(f"unknown export format {fmt!r}.")
    return texts


def write_texts(texts: dict[Path, str]) -> list[Path]:
    """Write each text to its path, all or none; returns the paths written."""
    items = list(texts.items())

    def write_from(i: int) -> None:
        # File i is renamed into place after files i + 1 ... are: a failure anywhere
        # removes the temporary files of i and those before it, none of them renamed.
        if i == len(items):
            return
        path, text = items[i]

        def write(tmp: Path) -> None:
            try:
                tmp.write_text(text, encoding="utf-8")
            except OSError as e:
                raise MiGaborError(f"{path}: cannot write ({e.strerror or e}).") from e
            write_from(i + 1)

        try:
            atomic_write(path, write)
        except OSError as e:  # the temporary file or the rename
            raise MiGaborError(f"{path}: cannot write ({e.strerror or e}).") from e

    write_from(0)
    return [path for path, _ in items]
