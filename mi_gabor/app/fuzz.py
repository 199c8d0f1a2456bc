"""Fuzz benchmark: hostile descriptors and images through the command line.

``python -m mi_gabor.app.fuzz --descriptors 1000 --images 100`` builds seeded cases (bundled
descriptors, and one for each kind of format-4 layer, with one field or one piece of JSON
text replaced by a hostile value; odd,
degenerate and corrupt image files), runs each in a worker process (``info`` and ``synth``
for a descriptor, ``analyze`` for an image, then an evaluation of what was accepted) and
prints: cases tried, accepted, clean errors (exit 1 with one line), tracebacks (anything
else that escapes, or an error of several lines), crashes (the worker died), hangs (no
answer within ``--timeout`` seconds), non-finite outputs and leftover files (anything in
a case's output folder beyond the expected outputs). The test suite runs a small seeded
round (``tests/test_fuzz.py``).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import select
import shutil
import struct
import subprocess
import sys
import tempfile
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

_TOKEN = "@@RAW@@"

#: Raw JSON tokens and values that a hostile file may hold in place of one field.
_HOSTILE_TEXT = ["NaN", "Infinity", "-Infinity", "1e39", "-1e39", "1e400", "1e-400",
                 "9" * 400, "7" * 5000, "4294967296", "-2147483649", "1e308", "3.5e38",
                 "[" * 1000 + "]" * 1000, '"\\u001b[2J\\r"', "true", "null", '""', "[]", "{}",
                 "[1, 2, 3]", "0", "-0.0", "-1", "1e-45", "1e-20", "1e7", "1e30", "65537",
                 "100000", "0.5", "1", "64", "65", "2", "3", '"x"', "1.0000001"]


@dataclass
class Tally:
    """What a fuzz run found."""

    tried: int = 0
    accepted: int = 0
    clean_errors: int = 0
    tracebacks: int = 0
    crashes: int = 0
    hangs: int = 0
    non_finite: int = 0
    leftovers: int = 0
    failures: list[str] = field(default_factory=list)

    def add(self, case: str, outcome: str, detail: str = "") -> None:
        self.tried += 1
        attr = {"ok": "accepted", "clean": "clean_errors", "traceback": "tracebacks",
                "crash": "crashes", "hang": "hangs", "nonfinite": "non_finite"}[outcome]
        setattr(self, attr, getattr(self, attr) + 1)
        if outcome not in ("ok", "clean"):
            self.failures.append(f"{case}: {outcome}: {detail}")

    def bad(self) -> int:
        return self.tracebacks + self.crashes + self.hangs + self.non_finite + self.leftovers

    def lines(self) -> list[str]:
        return [f"cases tried        {self.tried}",
                f"accepted (finite)  {self.accepted}",
                f"clean errors       {self.clean_errors}",
                f"tracebacks         {self.tracebacks}",
                f"crashes            {self.crashes}",
                f"hangs              {self.hangs}",
                f"non-finite outputs {self.non_finite}",
                f"leftover files     {self.leftovers}"]


# ----------------------------------------------------------------------------- cases


def _leaves(node, path=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(node, list) and node:
        # every entry of a short list; a few of a long one (H has 128)
        idx = range(len(node)) if len(node) <= 8 else (0, 1, len(node) // 2, len(node) - 1)
        for i in idx:
            yield from _leaves(node[i], (*path, i))
    yield path


def _set(node, path, value):
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value


def descriptor_case(rng: np.random.Generator, bases: list[str]) -> str:
    """One hostile descriptor file's text."""
    text = bases[rng.integers(len(bases))]
    kind = rng.integers(10)
    if kind == 0:  # damage the text itself
        cut = int(rng.integers(1, len(text)))
        how = rng.integers(4)
        if how == 0:
            return text[:cut]
        if how == 1:
            return text[:cut] + chr(int(rng.integers(0, 0x250))) + text[cut + 1:]
        if how == 2:
            return text.replace("{", '{"seed": 1, ', 1) if rng.random() < 0.5 else text * 2
        return text[:cut] + text[cut:][::-1]
    data = json.loads(text)
    paths = [p for p in _leaves(data) if p]
    for _ in range(1 if kind < 8 else int(rng.integers(2, 5))):
        path = paths[rng.integers(len(paths))]
        node = data
        try:  # an earlier change may have replaced a container on this path
            for k in path[:-1]:
                node = node[k]
            if not isinstance(node, (dict, list)):
                continue
            old = node[path[-1]]
        except (TypeError, KeyError, IndexError):
            continue
        pick = rng.integers(6)
        if pick == 0 and isinstance(old, (int, float)) and not isinstance(old, bool):
            value = float(old) * float(rng.choice([-1.0, 0.0, 1e-30, 1.0001, 10.0, 1e6, 1e38]))
        elif pick == 1 and isinstance(old, list) and old:
            value = old * int(rng.choice([2, 10, 40, 1000]))  # more noises, cosines, entries
        elif pick == 2 and isinstance(old, (int, float)) and not isinstance(old, bool):
            value = float(rng.uniform(-1e6, 1e6)) if rng.random() < 0.5 else float(
                rng.normal(old, abs(old) + 1e-3))
        else:
            value = _TOKEN + _HOSTILE_TEXT[rng.integers(len(_HOSTILE_TEXT))]
        _set(data, path, value)
    out = json.dumps(data)
    # raw tokens replace their quoted sentinel (json.dumps escapes nothing in them)
    while f'"{_TOKEN}' in out:
        i = out.index(f'"{_TOKEN}')
        j = out.index('"', i + 1 + len(_TOKEN)) if not out[i + 1 + len(_TOKEN):].startswith(
            '\\"') else out.index('\\""', i) + 2
        raw = json.loads(out[i:j + 1])[len(_TOKEN):]
        out = out[:i] + raw + out[j + 1:]
    return out


def _png_header(w: int, h: int) -> bytes:
    def chunk(kind, data):
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b""))


def image_case(rng: np.random.Generator, folder: Path, i: int) -> Path:
    """One odd, degenerate or corrupt example file in ``folder``."""
    import imageio.v3 as iio

    kind = int(rng.integers(16))
    n = int(rng.integers(16, 160))
    m = int(rng.integers(16, 160))
    y, x = np.mgrid[0:n, 0:m]
    period = int(rng.integers(2, 12))
    path = folder / f"img{i:04d}.png"
    if kind == 0:
        img = rng.random((n, m, 3))
    elif kind == 1:
        img = rng.random((int(rng.integers(1, 16)), int(rng.integers(1, 400))))
    elif kind == 2:
        img = np.full((n, m, 3), rng.random(3))
    elif kind == 3:
        img = ((x if rng.random() < 0.5 else y) // period % 2).astype(float)
    elif kind == 4:
        img = ((x // period + y // period) % 2).astype(float)
    elif kind == 5:
        img = np.zeros((n, m))
        img[rng.integers(n), rng.integers(m)] = 1.0
    elif kind == 6:
        img = x / max(m - 1, 1)
    elif kind == 7:  # 16-bit RGBA TIFF
        path = path.with_suffix(".tif")
        iio.imwrite(path, (rng.random((n, m, 4)) * 65535).astype(np.uint16))
        return path
    elif kind == 8:  # float TIFF with a NaN or out-of-range values
        path = path.with_suffix(".tif")
        a = rng.normal(0.5, 1.0, (n, m)).astype(np.float32)
        if rng.random() < 0.5:
            a[0, 0] = np.nan
        iio.imwrite(path, a)
        return path
    elif kind == 9:  # a truncated PNG
        iio.imwrite(path, (rng.random((n, m, 3)) * 255).astype(np.uint8))
        data = path.read_bytes()
        path.write_bytes(data[: int(rng.integers(1, len(data)))])
        return path
    elif kind == 10:  # random bytes, an empty file, text
        path.write_bytes(rng.bytes(int(rng.integers(0, 2000))) if rng.random() < 0.7 else b"hi")
        return path
    elif kind == 11:  # a header claiming a huge image
        path.write_bytes(_png_header(int(rng.integers(20000, 100000)),
                                     int(rng.integers(20000, 100000))))
        return path
    elif kind == 12:  # JPEG with an EXIF orientation
        from PIL import Image

        path = path.with_suffix(".jpg")
        im = Image.fromarray((rng.random((n, m, 3)) * 255).astype(np.uint8))
        exif = im.getexif()
        exif[0x0112] = int(rng.integers(1, 9))
        im.save(path, exif=exif)
        return path
    elif kind == 13:  # gray stored as RGB, 16 bit
        g = rng.random((n, m))
        import mitsuba as mi

        from ..variant import ensure_variant

        ensure_variant()
        mi.Bitmap((np.stack([g] * 3, -1) * 65535).astype(np.uint16)).write(str(path))
        return path
    elif kind == 14:  # large: analysed on its crop
        s = int(rng.integers(513, 900))
        img = np.clip(0.5 + 0.2 * rng.normal(size=(s, s + 7)), 0, 1)
    else:  # two values
        img = (rng.random((n, m)) < 0.5).astype(float)
    iio.imwrite(path, (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8))
    return path


# ----------------------------------------------------------------------------- worker


def _run_cli(args: list[str]) -> tuple[str, str]:
    """Run the CLI in this process; ("ok"|"clean"|"traceback", detail)."""
    from .cli import main

    err = io.StringIO()
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
            rc = main(args)
    except SystemExit as e:
        rc = e.code if isinstance(e.code, int) else 2
    except BaseException as e:  # the bug this benchmark looks for
        return "traceback", f"{type(e).__name__}: {str(e)[:200]}"
    lines = [ln for ln in err.getvalue().splitlines()
             if ln.strip() and not ln.startswith("mi-gabor: warning:")]
    if rc == 0:
        return "ok", ""
    if rc in (1, 2) and len([ln for ln in lines if "error:" in ln]) == 1 and (
            rc == 2 or len(lines) == 1):
        return "clean", lines[-1][:200]
    return "traceback", f"exit {rc}: " + " | ".join(lines)[:300]


def _finite_synth(desc: Path) -> bool:
    """The descriptor evaluates to finite values: synthesize, far from the origin, and the
    plugin's mean() (which several BSDFs call at load)."""
    import mitsuba as mi

    from ..descriptor import Descriptor
    from ..plugin import register
    from ..texture import synthesize

    d = Descriptor.load(desc)
    if not (np.all(np.isfinite(synthesize(d, 12, 8))) and np.all(
            np.isfinite(synthesize(d, 6, 4, offset=(1e5, -3e4), stage="noise")))):
        return False
    register()
    tex = mi.load_dict({"type": "gabor_noise", "filename": str(desc)})
    return bool(np.isfinite(float(tex.mean())))


def _work(case: Path) -> tuple[str, str]:
    out = case.parent / "out"
    out.mkdir(exist_ok=True)
    if case.suffix == ".json":
        outcome, detail = _run_cli(["info", str(case)])
        if outcome != "ok":
            return outcome, detail
        outcome, detail = _run_cli(["synth", str(case), "-o", str(out / "s.png"),
                                    "--size", "16", "12"])
        if outcome == "ok" and not _finite_synth(case):
            return "nonfinite", "synthesize gave NaN or infinity"
        return outcome, detail
    outcome, detail = _run_cli(["analyze", str(case), "-o", str(out / "d.json"),
                                "--iterations", "1"])
    if outcome == "ok" and not _finite_synth(out / "d.json"):
        return "nonfinite", "the analysed descriptor evaluates to NaN or infinity"
    return outcome, detail


def _worker() -> None:
    import warnings

    from ..variant import ensure_variant

    warnings.simplefilter("ignore")
    ensure_variant()
    for line in sys.stdin:
        case = Path(line.strip())
        try:
            outcome, detail = _work(case)
        except BaseException as e:  # a traceback outside the CLI (e.g. in the check)
            outcome, detail = "traceback", f"{type(e).__name__}: {str(e)[:200]}"
        sys.stdout.write(json.dumps({"outcome": outcome, "detail": detail}) + "\n")
        sys.stdout.flush()


# ----------------------------------------------------------------------------- driver


class _Worker:
    def __init__(self) -> None:
        self.proc: subprocess.Popen | None = None

    def start(self) -> None:
        self.proc = subprocess.Popen([sys.executable, "-m", "mi_gabor.app.fuzz", "--worker"],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.DEVNULL, text=True, bufsize=1)

    def run(self, case: Path, timeout: float) -> tuple[str, str]:
        if self.proc is None or self.proc.poll() is not None:
            self.start()
        try:
            self.proc.stdin.write(f"{case}\n")
            self.proc.stdin.flush()
        except BrokenPipeError:
            self.stop()
            return "crash", "the worker died before the case"
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        if not ready:
            self.stop()
            return "hang", f"no answer in {timeout:g} s"
        line = self.proc.stdout.readline()
        if not line:
            code = self.proc.wait()
            self.proc = None
            return "crash", f"the worker died (exit {code})"
        r = json.loads(line)
        return r["outcome"], r["detail"]

    def stop(self) -> None:
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc = None


def _bundled_texts() -> list[str]:
    """The bundled descriptors' texts, and each kind of format-4 layer in one: a bundled
    descriptor without that kind with a layer of it on channel 0 (:func:`_with_layers`)."""
    from .. import scenes as bundled

    texts = [bundled.descriptor(n).read_text() for n in bundled.names("descriptor")]
    return texts + _with_layers(texts)


def _with_layers(texts: list[str]) -> list[str]:
    """For each format-4 kind no text holds, the first text with a layer of it added to
    channel 0 (a lines layer: the channel's first noise as its field, a ridge profile)."""
    from dataclasses import replace

    from ..descriptor import Descriptor
    from ..kinds.lines import PROFILE_BINS, LinesParams

    out = []
    if not any('"kind":"lines"' in t for t in texts):
        d = Descriptor.from_json(texts[0])
        ch = d.channels[0]
        x = np.linspace(-2.0, 2.0, PROFILE_BINS)
        layer = LinesParams(0.5 * ch.noises[0].weight, (replace(ch.noises[0], weight=1.0),),
                            (-2.0, 2.0), tuple(np.exp(-x * x / 0.125).tolist()))
        chans = (replace(ch, layers=(*ch.layers, layer)), *d.channels[1:])
        out.append(d.replace(channels=chans).to_json())
    return out


def run_fuzz(descriptors: int, images: int, seed: int = 0, timeout: float = 120.0,
             keep: str | os.PathLike | None = None, verbose: bool = False) -> Tally:
    """Run the benchmark; returns the :class:`Tally` (see the module notes)."""
    rng = np.random.default_rng(seed)
    tally = Tally()
    bases = _bundled_texts()
    work = Path(tempfile.mkdtemp(prefix="mi-gabor-fuzz-"))
    worker = _Worker()
    try:
        cases = [("d", i) for i in range(descriptors)] + [("i", i) for i in range(images)]
        for kind, i in cases:
            folder = work / f"{kind}{i:05d}"
            folder.mkdir()
            if kind == "d":
                case = folder / "case.json"
                case.write_text(descriptor_case(rng, bases))
            else:
                case = image_case(rng, folder, i)
            outcome, detail = worker.run(case, timeout)
            tally.add(case.name if kind == "i" else f"descriptor {i}", outcome, detail)
            expected = {"s.png", "d.json"}
            extra = [p.name for p in (folder / "out").glob("*") if p.name not in expected] \
                if (folder / "out").is_dir() else []
            if extra:
                tally.leftovers += len(extra)
                tally.failures.append(f"{folder.name}: leftover files {extra}")
            if keep and (outcome not in ("ok", "clean") or extra):
                shutil.copytree(folder, Path(keep) / folder.name, dirs_exist_ok=True)
            if verbose and tally.tried % 50 == 0:
                print(f"fuzz: {tally.tried}/{len(cases)} cases, {tally.bad()} problems",
                      file=sys.stderr, flush=True)
            shutil.rmtree(folder, ignore_errors=True)
    finally:
        worker.stop()
        shutil.rmtree(work, ignore_errors=True)
    return tally


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mi_gabor.app.fuzz", description=__doc__.split(
        "\n\n")[0])
    p.add_argument("--descriptors", type=int, default=1000)
    p.add_argument("--images", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--timeout", type=float, default=120.0, help="seconds per case")
    p.add_argument("--keep", default=None, metavar="DIR", help="copy failing cases here")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.worker:
        _worker()
        return 0
    start = time.perf_counter()
    tally = run_fuzz(args.descriptors, args.images, args.seed, args.timeout, args.keep,
                     verbose=True)
    print(f"fuzz: seed {args.seed}, {args.descriptors} descriptors, {args.images} images, "
          f"{time.perf_counter() - start:.0f} s")
    print("\n".join(tally.lines()))
    for f in tally.failures[:30]:
        print(f"  {f}")
    return 1 if tally.bad() else 0


if __name__ == "__main__":
    sys.exit(main())
