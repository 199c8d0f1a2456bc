"""What the evaluator can represent: the ranges and caps that a loaded descriptor must meet.

The evaluator works in float32 (Dr.Jit ``Float``), unrolls loops over noises and cosines
into one kernel, and hashes cells through 32-bit integers. A descriptor outside these
ranges would give NaN or infinite colours, a flat image, or a kernel that takes minutes
to compile; :func:`check_limits` refuses it with one sentence naming the field. Every
range is documented in ``docs/descriptor.md`` (section "Ranges and caps").

The checks run on the parsed :class:`~mi_gabor.descriptor.Descriptor`, so they hold for
every on-disk format version. :func:`json_hooks` are the ``json.loads`` hooks that refuse
what Python's JSON reader would accept silently or crash on: duplicate keys, integers of
thousands of digits, floats that overflow to infinity.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .errors import MiGaborError

#: Largest descriptor file read, bytes (a 3-channel file at every cap is about 1 MB).
MAX_FILE_BYTES = 16 * 2**20
#: Deepest JSON nesting accepted (a descriptor has 5 levels).
MAX_DEPTH = 16
#: Longest integer literal, digits.
MAX_INT_DIGITS = 20
#: Noises per channel (each one adds a kernel loop; 1000 took minutes to compile).
MAX_NOISES = 32
#: Cosine waves per channel.
MAX_COSINES = 32
#: Format-4 layers per channel (each is evaluated in a loop of its own).
MAX_LAYERS = 8
#: Largest example side, pixels (the uv mapping scales texture space by it).
MAX_EXAMPLE_SIDE = 65536
#: Longest example name, characters.
MAX_NAME = 4096

#: (lo, hi) closed ranges of the floats, in the units of docs/descriptor.md.
RANGES: dict[str, tuple[float, float]] = {
    "weight": (0.0, 100.0),
    "frequency": (0.0, 1.0),  # cycles/pixel: above the Nyquist square's corner (0.71)
    "angle": (-100.0, 100.0),  # orientation, rotation, phase: radians
    "scale": (1e-3, 1e3),
    "bandwidth": (1e-4, 8.0),  # cycles/pixel; kernel radius 1.21/a: 12100 px .. 0.15 px
    "cosine_amplitude": (0.0, 100.0),
    "cosine_frequency": (-1.0, 1.0),
    "histogram_range": (-1e4, 1e4),
    "histogram_value": (-1e3, 1e3),
    "color_mean": (-10.0, 10.0),
    "color_basis": (-100.0, 100.0),
    # a sampled-frequency noise's kernel: radius 1.21/a from 1210 px down to 1.2 px
    "spectrum_bandwidth": (1e-3, 1.0),
}
#: A spectral table's side: even, in this range (at most 65 x 128 = 8320 bins).
SPECTRUM_SIDE = (4, 128)
#: The H input range must be at least this wide relative to max(1, |lo|, |hi|), so that
#: float32 resolves its 127 intervals.
MIN_HISTOGRAM_WIDTH = 1e-4

_F32_MAX = float(np.finfo(np.float32).max)


def _fail(source: str, where: str, problem: str) -> MiGaborError:
    return MiGaborError(f"{source}: field '{where}' {problem}.")


def _in(source: str, where: str, value: float, kind: str) -> None:
    lo, hi = RANGES[kind]
    check_range(source, where, value, lo, hi)


def check_range(source: str, where: str, value: float, lo: float, hi: float) -> None:
    """Raise the loader's one-sentence error unless ``lo <= value <= hi`` (finite, within
    float32): for a kind's :meth:`~mi_gabor.kinds.base.LayerParams.check_limits`."""
    if not (math.isfinite(value) and abs(value) <= _F32_MAX and lo <= value <= hi):
        raise _fail(source, where, f"must be in [{lo:g}, {hi:g}], got {value!r}")


def check_limits(d: Any, source: str = "descriptor") -> None:
    """Raise :class:`MiGaborError` unless descriptor ``d`` meets every range and cap.

    Parameters
    ----------
    d : Descriptor
    source : str
        File name (or "descriptor") for the message.
    """
    ex = d.example
    for name, v in (("width", ex.width), ("height", ex.height)):
        if v > MAX_EXAMPLE_SIDE:
            raise _fail(source, f"example.{name}", f"must be <= {MAX_EXAMPLE_SIDE}, got {v}")
    if len(ex.name) > MAX_NAME:
        raise _fail(source, "example.name", f"must be at most {MAX_NAME} characters")
    for i, v in enumerate(d.color.mean):
        _in(source, f"color.mean[{i}]", v, "color_mean")
    for i, row in enumerate(d.color.basis):
        for j, v in enumerate(row):
            _in(source, f"color.basis[{i}][{j}]", v, "color_basis")
    for ci, ch in enumerate(d.channels):
        w = f"channels[{ci}]"
        if len(ch.noises) > MAX_NOISES:
            raise _fail(source, f"{w}.noises",
                        f"has {len(ch.noises)} entries, at most {MAX_NOISES} are allowed")
        if len(ch.cosines) > MAX_COSINES:
            raise _fail(source, f"{w}.cosines",
                        f"has {len(ch.cosines)} entries, at most {MAX_COSINES} are allowed")
        for k, n in enumerate(ch.noises):
            check_noise(source, f"{w}.noises[{k}]", n)
        for k, c in enumerate(ch.cosines):
            p = f"{w}.cosines[{k}]"
            _in(source, f"{p}.amplitude", c.amplitude, "cosine_amplitude")
            _in(source, f"{p}.frequency[0]", c.frequency[0], "cosine_frequency")
            _in(source, f"{p}.frequency[1]", c.frequency[1], "cosine_frequency")
            _in(source, f"{p}.phase", c.phase, "angle")
        h = ch.histogram
        lo, hi = h.input_range
        _in(source, f"{w}.histogram.input_range[0]", lo, "histogram_range")
        _in(source, f"{w}.histogram.input_range[1]", hi, "histogram_range")
        if hi - lo < MIN_HISTOGRAM_WIDTH * max(1.0, abs(lo), abs(hi)):
            raise _fail(source, f"{w}.histogram.input_range",
                        f"is too narrow for float32, got [{lo!r}, {hi!r}]")
        for i, v in enumerate(h.values):
            _in(source, f"{w}.histogram.values[{i}]", v, "histogram_value")
        if ch.spectrum is not None:
            _check_spectrum(source, f"{w}.spectrum", ch.spectrum)
        if len(ch.layers) > MAX_LAYERS:
            raise _fail(source, f"{w}.layers",
                        f"has {len(ch.layers)} entries, at most {MAX_LAYERS} are allowed")
        for k, layer in enumerate(ch.layers):  # each kind knows its own ranges
            layer.check_limits(source, f"{w}.layers[{k}]")


def check_noise(source: str, where: str, n: Any) -> None:
    """Raise the loader's one-sentence error unless the Gabor noise ``n`` (named
    ``where``) is within :data:`RANGES` (for a channel's noises and a kind's)."""
    _in(source, f"{where}.weight", n.weight, "weight")
    _in(source, f"{where}.frequency", n.frequency, "frequency")
    _in(source, f"{where}.orientation", n.orientation, "angle")
    _in(source, f"{where}.rotation", n.rotation, "angle")
    _in(source, f"{where}.scale[0]", n.scale[0], "scale")
    _in(source, f"{where}.scale[1]", n.scale[1], "scale")
    _in(source, f"{where}.bandwidth", n.bandwidth, "bandwidth")


def _check_spectrum(source: str, w: str, t: Any) -> None:
    from .spectral_table import LEVELS, half_plane_shape

    lo, hi = SPECTRUM_SIDE
    if not (lo <= t.side <= hi and t.side % 2 == 0):
        raise _fail(source, f"{w}.side", f"must be an even integer in [{lo}, {hi}], got {t.side}")
    rows, cols = half_plane_shape(t.side)
    if len(t.levels) != rows * cols:
        raise _fail(source, f"{w}.levels_u8", f"must hold {rows * cols} bytes for side "
                    f"{t.side} ({rows} rows of {cols}), got {len(t.levels)}")
    if any(not 0 <= q <= LEVELS for q in t.levels):  # a table built in code, not bytes
        raise _fail(source, f"{w}.levels_u8", f"must hold levels in [0, {LEVELS}]")
    if not any(t.levels):
        raise _fail(source, f"{w}.levels_u8", "must have at least one non-empty bin")
    _in(source, f"{w}.weight", t.weight, "weight")
    _in(source, f"{w}.bandwidth", t.bandwidth, "spectrum_bandwidth")
    if not 0.0 < t.exponent <= 1.0:
        raise _fail(source, f"{w}.exponent", f"must be in (0, 1], got {t.exponent!r}")
    if t.impulses_per_cell > 64:
        raise _fail(source, f"{w}.impulses_per_cell", f"must be <= 64, got {t.impulses_per_cell}")


# ----------------------------------------------------------------------------- JSON


class JSONLimitError(ValueError):
    """Raised by the hooks; the loader turns it into one sentence naming the file."""


def _pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise JSONLimitError(f"has the key '{k}' twice in one object")
        out[k] = v
    return out


def _int(text: str) -> int:
    if len(text.lstrip("-")) > MAX_INT_DIGITS:
        raise JSONLimitError(f"has an integer of {len(text.lstrip('-'))} digits "
                             f"(at most {MAX_INT_DIGITS})")
    return int(text)


def _float(text: str) -> float:
    v = float(text)
    if not math.isfinite(v) or abs(v) > _F32_MAX:
        raise JSONLimitError(f"has the number {text[:40]} beyond float32's range")
    return v


def _constant(name: str) -> float:
    raise JSONLimitError(f"has {name}, numbers must be finite")


def json_hooks() -> dict[str, Any]:
    """Keyword arguments for ``json.loads`` that apply this module's JSON limits."""
    return {"object_pairs_hook": _pairs, "parse_int": _int, "parse_float": _float,
            "parse_constant": _constant}


def check_depth(text: str, source: str) -> None:
    """Refuse JSON text nested deeper than :data:`MAX_DEPTH` (before the recursive reader
    sees it). Brackets inside strings are skipped."""
    import re

    depth = 0
    bare = re.sub(r'"(?:[^"\\]|\\.)*"', "", text)  # strings may hold brackets
    for m in re.finditer(r"[\[\]{}]", bare):
        depth += 1 if m.group() in "[{" else -1
        if depth > MAX_DEPTH:
            raise MiGaborError(f"{source}: JSON nested more than {MAX_DEPTH} levels deep.")
