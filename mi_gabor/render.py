"""Loading and rendering Mitsuba scenes that use ``gabor_noise``.

Mitsuba's ``mitsuba`` program runs the C++ binary and cannot see Python plugins, so this
is the entry point: it registers the plugin, loads the scene and writes the image.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .errors import MiGaborError
from .image_io import atomic_write, check_writable, failure_reason
from .variant import ensure_variant

#: What Mitsuba 3.9.1's ``Bitmap.write`` writes (it reads .bmp and .tga but cannot write
#: them): 8-bit display formats get the sRGB curve, float formats stay linear.
DISPLAY_FORMATS = (".png", ".jpg", ".jpeg", ".ppm")
LINEAR_FORMATS = (".exr", ".hdr", ".rgbe", ".pfm")
RENDER_FORMATS = DISPLAY_FORMATS + LINEAR_FORMATS


def _scene_error(path: str, err: Exception) -> MiGaborError:
    """One sentence from Mitsuba's nested loader message."""
    text = str(err)
    # Our own plugin's errors come nested inside "failed to instantiate ..." chains.
    ours = re.search(r"(gabor_noise: [^\n]*)", text)
    if ours:
        return MiGaborError(f"{path}: {ours.group(1).strip()}")
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    unused = [ln[2:] for ln in lines if ln.startswith("- $")]
    if unused:
        return MiGaborError(f"{path}: the scene has no parameter {', '.join(unused)} (-D).")
    # Mitsuba puts the most specific cause last; drop its source location prefix.
    msg = lines[-1] if lines else type(err).__name__
    msg = re.sub(r"^(RuntimeError|Exception):\s*", "", msg)
    msg = re.sub(r"^\[[\w.]+:\d+\]\s*", "", msg)
    return MiGaborError(f"{path}: cannot load the scene ({msg})")


def parse_defines(defines: list[str] | None) -> dict[str, str]:
    """``["name=value", ...]`` -> dict, as ``mitsuba -D``."""
    out = {}
    for d in defines or []:
        if "=" not in d:
            raise MiGaborError(f"-D expects name=value, got '{d}'.")
        k, v = d.split("=", 1)
        if not k.isidentifier():
            raise MiGaborError(f"-D: '{k}' is not a valid parameter name.")
        out[k] = v
    return out


def load_scene(path: str | os.PathLike, defines: dict[str, str] | None = None,
               variant: str | None = None) -> Any:
    """Register the plugin for ``variant`` and load a scene file."""
    import mitsuba as mi

    from .plugin import register

    path = Path(path)
    if path.is_dir():
        raise MiGaborError(f"{path}: is a folder, not a scene file.")
    if not path.is_file():
        raise MiGaborError(f"{path}: no such scene file.")
    register(variant)
    try:
        # parallel=False: Mitsuba numbers a scene's emitters, shapes and BSDFs in the
        # order their (thread-pool) constructors start, and bakes some of those numbers
        # into the render kernel as literals (the environment emitter's, for one). Loaded
        # in parallel, plane.xml's two emitters swapped numbers in 6 of 40 fresh
        # processes: another kernel hash, a recompile with a warm cache. In file order
        # they are the same in every process; the bundled scenes load no slower.
        return mi.load_file(str(path), parallel=False, **(defines or {}))
    except Exception as e:  # Mitsuba raises RuntimeError / ValueError with nested text
        raise _scene_error(str(path), e) from e


def load_scene_without(path: str | os.PathLike, emitter_type: str,
                       defines: dict[str, str] | None = None,
                       variant: str | None = None) -> Any:
    """:func:`load_scene` with the scene's emitters of one plugin type left out.

    For figures and benchmarks that show a texture's own noise at low sample counts:
    with two emitters, next-event estimation picks one at random, a noise that does not
    depend on the texture. Paths in the scene resolve from its folder, as with
    :func:`load_scene`.
    """
    import re

    import mitsuba as mi

    path = Path(path)
    load_scene(path, defines, variant)  # registers the plugins; errors name the file
    text = re.sub(rf'<emitter type="{re.escape(emitter_type)}"\s*>.*?</emitter>|'
                  rf'<emitter type="{re.escape(emitter_type)}"[^>]*/>', "",
                  path.read_text(), flags=re.S)
    saved = mi.FileResolver(mi.file_resolver())
    mi.file_resolver().prepend(str(path.parent.resolve()))
    try:
        return mi.load_string(text, parallel=False, **(defines or {}))  # see load_scene
    except Exception as e:
        raise _scene_error(str(path), e) from e
    finally:
        mi.set_file_resolver(saved)


#: Largest film side and sample count that ``render`` accepts (Mitsuba's own counters are
#: 32-bit: width x height x spp must stay below 2^32 samples per pass).
MAX_RENDER_SIDE = 32768
MAX_SPP = 65536
#: Measured peak bytes per film pixel of an LLVM render (film, the passes' float64 sum,
#: image, conversions: ~113 at 1024^2 and 2048^2, independent of spp), with a margin.
RENDER_BYTES_PER_PIXEL = 128


def _check_define_files(defines: dict[str, str] | None) -> None:
    """A -D value that names a device or a FIFO (``/dev/zero``) would be read forever."""
    import stat

    for k, v in (defines or {}).items():
        try:
            mode = os.stat(v).st_mode
        except (OSError, ValueError):
            continue
        if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
            raise MiGaborError(f"-D {k}={v}: not a regular file.")


def _check_render_size(scene: Any, spp: int | None, path: str) -> None:
    """Film size and samples within Mitsuba's counters and the memory budget."""
    from .budget import check

    sensors = scene.sensors()
    if not sensors:
        raise MiGaborError(f"{path}: the scene has no sensor to render.")
    sensor = sensors[0]
    w, h = (int(v) for v in sensor.film().crop_size())
    if not (1 <= w <= MAX_RENDER_SIDE and 1 <= h <= MAX_RENDER_SIDE):
        raise MiGaborError(f"{path}: the film is {w}x{h} pixels, each side must be in "
                           f"[1, {MAX_RENDER_SIDE}] (-D res=...).")
    n = int(spp or sensor.sampler().sample_count())
    if not 1 <= n <= MAX_SPP:
        raise MiGaborError(f"{path}: {n} samples per pixel, must be in [1, {MAX_SPP}].")
    per_pass = -(-n // min(n, MAX_PASSES))  # the largest pass of pass_plan
    if w * h * per_pass >= 2**32:
        raise MiGaborError(f"{path}: {w}x{h} pixels at {n} samples per pixel is over 2^32 "
                           "samples in one pass; lower the resolution or --spp.")
    check(RENDER_BYTES_PER_PIXEL * w * h + 2**28, f"rendering {w}x{h} pixels")


def render_scene(
    path: str | os.PathLike,
    output: str | os.PathLike,
    *,
    spp: int | None = None,
    variant: str | None = None,
    defines: dict[str, str] | None = None,
    seed: int = 0,
    progress: Callable[[str, float], None] | None = None,
) -> np.ndarray:
    """Render a scene to ``output``, in passes of samples (:func:`render_passes`).

    ``output`` ends in one of :data:`RENDER_FORMATS`: ``.png``, ``.jpg``, ``.ppm`` are
    written as sRGB 8 bit; ``.exr``, ``.hdr``/``.rgbe`` (Radiance), ``.pfm`` as linear
    32-bit float. ``progress(stage, fraction)`` is called after each pass.

    Returns
    -------
    ndarray, shape (H, W, C)
        The linear image as rendered.
    """
    import mitsuba as mi

    output = check_writable(output, RENDER_FORMATS)  # before a render that may be long
    if spp is not None and not 1 <= spp <= MAX_SPP:
        raise MiGaborError(f"--spp must be in [1, {MAX_SPP}], got {spp}.")
    _check_define_files(defines)
    ensure_variant(variant)
    scene = load_scene(path, defines, variant)
    _check_render_size(scene, spp, str(path))
    img = render_passes(scene, spp, seed, progress)
    write_rendered(output, mi.TensorXf(img))
    return img


#: At most this many passes: a progress bar moves in steps of 1/16 or finer than the spp.
MAX_PASSES = 16


def pass_plan(spp: int, seed: int) -> list[tuple[int, int]]:
    """``(samples, seed)`` of each pass of a ``spp`` render: ``min(spp, MAX_PASSES)``
    passes of near-equal sample counts. Pass ``i`` uses the seed ``seed + i * 0x9E3779B9``
    (mod 2^32): pass 0 is the render's own seed, the others independent sample streams.
    The plan depends on ``spp`` and ``seed`` only, never on whether a bar is shown."""
    n = max(1, min(int(spp), MAX_PASSES))
    base, extra = divmod(int(spp), n)
    return [(base + (i < extra), (int(seed) + i * 0x9E3779B9) & 0xFFFFFFFF) for i in range(n)]


def render_passes(scene: Any, spp: int | None, seed: int = 0,
                  progress: Callable[[str, float], None] | None = None) -> np.ndarray:
    """Render ``scene`` with ``spp`` samples per pixel as the sample-weighted mean of the
    passes of :func:`pass_plan` (each a ``mi.render`` of its samples and seed).

    The mean of the passes' images is the image of all their samples (each pass's film
    normalises by its own filter weights, which differ from the whole render's by sampling
    noise only). Same scene, spp and seed: the same passes and the same image (up to
    Mitsuba's own ~1e-6 run-to-run differences); not bit-identical to a one-call render.

    Returns
    -------
    ndarray, shape (H, W, C), float32
        The linear image.
    """
    import mitsuba as mi

    if not spp:
        spp = scene.sensors()[0].sampler().sample_count()
    import time

    plan = pass_plan(spp, seed)
    acc = None
    done = 0
    start = time.perf_counter()
    for i, (n, s) in enumerate(plan):
        img = mi.render(scene, spp=n, seed=s)
        part = np.asarray(img, dtype=np.float64) * n
        acc = part if acc is None else acc + part
        del img
        done += n
        if progress is not None:
            rate = done / max(time.perf_counter() - start, 1e-9)
            progress(f"pass {i + 1}/{len(plan)}, {rate:.3g} spp/s", done / spp)
    return (acc / spp).astype(np.float32)


def write_rendered(output: str | os.PathLike, img: Any) -> None:
    """Write a rendered (linear) image atomically: 8-bit formats (:data:`DISPLAY_FORMATS`)
    get the sRGB curve, float formats (:data:`LINEAR_FORMATS`) stay linear."""
    import mitsuba as mi

    output = Path(output)
    bmp = mi.Bitmap(img)
    ext = output.suffix.lower()
    if ext in DISPLAY_FORMATS:
        bmp = bmp.convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.UInt8, srgb_gamma=True)
    elif ext in (".hdr", ".rgbe", ".pfm"):  # these hold RGB float only, no alpha
        bmp = bmp.convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, srgb_gamma=False)

    def _write(tmp: Path) -> None:
        bmp.write(str(tmp))

    try:
        atomic_write(output, _write)
    except (OSError, RuntimeError) as e:  # Mitsuba's Bitmap.write raises RuntimeError
        raise MiGaborError(f"{output}: cannot write the image ({failure_reason(e)}).") from e
