"""The texture descriptor: the one contract between analysis and evaluation.

An example image becomes a :class:`Descriptor` (``analysis``); a descriptor becomes
colours (``mi_gabor.texture``). Nothing else crosses that border. The JSON form is
documented field by field in ``docs/descriptor.md``.

Conventions
-----------
- Texture space is measured in example pixels: x to the right (image columns), y down
  (image rows). The example covers ``[0, width] x [0, height]``.
- Frequencies are in cycles per example pixel, angles in radians, measured from +x
  towards +y.
- Noise ``k`` of a channel is ``G_k(s_k * R(rotation_k) X)`` where ``G_k`` is an isotropic
  Gabor noise (Gaussian envelope ``exp(-pi a^2 |y|^2)``, carrier ``f (cos t, sin t)``),
  ``R`` the rotation matrix and ``s_k`` the per-axis scale: texture space is rotated,
  then scaled. This is the paper's ``G(R_a(s X))``: its spectral ellipse has axes
  ``s_k a / (2 sqrt(pi))`` at angle ``E_alpha = -a``, the paper's ``a = -E_alpha``; see
  :meth:`GaborNoise.spectral_ellipse`. (Scaling after the rotation is what lets the
  ellipse turn: a rotation after an axis scaling would leave it axis-aligned.)
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import MiGaborError

if TYPE_CHECKING:  # spectral_table imports Dr.Jit: loaded only where a table is used
    from .spectral_table import SpectralTable

FORMAT = "mi-gabor-descriptor"
#: The newest version. Version 4 adds a channel's optional ``layers``: noises of the kinds
#: registered in :mod:`mi_gabor.kinds` beyond the Gabor noises, cosines and sampled table
#: (each a JSON object with its ``kind``). Version 3 adds a channel's optional
#: ``spectrum`` (a sampled-frequency noise, :mod:`mi_gabor.spectral_table`).
#: :meth:`Descriptor.save` writes the oldest version that holds the descriptor (2 without
#: a table or layers, 3 with a table), so such files stay readable by older mi-gabor.
#: Version 1 (indented, float64 values, noises as objects, H as 128 floats) still loads.
VERSION = 4
READABLE_VERSIONS = (1, 2, 3, 4)
HISTOGRAM_BINS = 128

#: Power of the spectral blob relative to its peak on the ellipse that
#: :meth:`GaborNoise.spectral_ellipse` returns (the ``exp(-1/2)`` contour: one sigma).
ELLIPSE_LEVEL = math.exp(-0.5)


# ----------------------------------------------------------------------------- parts



def rotation_matrix(angle: float) -> np.ndarray:
    """The 2 x 2 rotation ``R(angle)`` (counter-clockwise in x-right, y-up axes; in
    image axes, with y down, clockwise), as ``[[cos, -sin], [sin, cos]]``."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True)
class GaborNoise:
    """One scaled, rotated Gabor noise of unit variance, times ``weight``.

    Attributes
    ----------
    weight : float
        Standard deviation of this noise's contribution (the noise itself has unit
        variance), in channel units. ``>= 0``.
    frequency : float
        Carrier frequency ``f`` of the isotropic noise before scaling, in cycles per
        pixel. ``>= 0``; 0 gives a low-pass (centred) blob.
    orientation : float
        Carrier direction ``theta`` in radians.
    scale : tuple of float
        ``(sx, sy)``, the per-axis scale applied after the rotation. ``> 0``.
    rotation : float
        Rotation ``alpha`` of texture space, radians; the spectral ellipse's first axis
        lies at ``-alpha``.
    bandwidth : float
        Envelope parameter ``a`` of the kernel ``exp(-pi a^2 |y|^2)``, cycles per pixel.
        ``> 0``. The kernel is truncated at radius ``kernel_radius(a)``.
    impulses_per_cell : int
        Impulse density: impulses per grid cell (cell side = kernel radius). ``>= 1``.
    """

    weight: float
    frequency: float
    orientation: float
    scale: tuple[float, float]
    rotation: float
    bandwidth: float
    impulses_per_cell: int = 8

    def transform(self) -> np.ndarray:
        """Matrix ``M`` (2, 2) that maps texture space to noise space: ``y = M x``."""
        return np.asarray(self.scale, dtype=float)[:, None] * rotation_matrix(self.rotation)

    def spectral_ellipse(self) -> tuple[np.ndarray, np.ndarray, float]:
        """The ellipse that this noise's power spectrum covers (one of its two mirrors).

        The isotropic noise has two Gaussian blobs ``exp(-2 pi |w -+ F0|^2 / a^2)`` at
        ``+-F0``; its one-sigma disk has radius ``a / (2 sqrt(pi))``. The domain transform
        ``y = M x`` maps frequency ``u`` of the noise to ``M^T u`` in texture space, so
        the disk becomes an ellipse of covariance ``rho^2 M^T M = rho^2 R(-alpha) S^2
        R(alpha)``: semi-axes ``rho s`` along the directions ``-alpha`` and
        ``-alpha + pi/2``.

        Returns
        -------
        centre : ndarray, shape (2,)
            ``(fx, fy)`` in cycles per pixel.
        radii : ndarray, shape (2,)
            Semi-axes in cycles per pixel, along ``angle`` and ``angle + pi/2``.
        angle : float
            Direction of the first semi-axis, radians.
        """
        # M^T f0 = R(alpha)^T (S f0), written out (a BLAS product rounds by CPU).
        c, s = math.cos(self.rotation), math.sin(self.rotation)
        u = self.frequency * math.cos(self.orientation) * self.scale[0]
        v = self.frequency * math.sin(self.orientation) * self.scale[1]
        centre = np.array([c * u + s * v, c * v - s * u])
        rho = self.bandwidth / (2.0 * math.sqrt(math.pi))
        radii = rho * np.asarray(self.scale, dtype=float)
        return centre, radii, -self.rotation

    @classmethod
    def from_spectral_ellipse(
        cls,
        centre: Any,
        radii: Any,
        angle: float,
        weight: float = 1.0,
        impulses_per_cell: int = 8,
    ) -> GaborNoise:
        """The noise whose :meth:`spectral_ellipse` is the given one (the inverse map).

        The base bandwidth is chosen so that the smaller scale is 1 (the kernel is as
        wide in space as the ellipse allows, which keeps the impulse count low).
        """
        radii = np.asarray(radii, dtype=float)
        if not np.all(radii > 0):
            raise MiGaborError(f"ellipse radii must be positive, got {radii.tolist()}")
        rho = float(radii.min())
        scale = radii / rho
        bandwidth = 2.0 * math.sqrt(math.pi) * rho
        rotation = -float(angle)  # the paper's alpha = -E_alpha
        # f0 = (M^T)^-1 centre = S^-1 R(alpha) centre (M = S R(alpha)), written out.
        cx, cy = (float(v) for v in np.asarray(centre, dtype=float))
        c, s = math.cos(rotation), math.sin(rotation)
        f0 = np.array([(c * cx - s * cy) / scale[0], (s * cx + c * cy) / scale[1]])
        return cls(
            weight=float(weight),
            frequency=float(np.hypot(*f0)),
            # A zero frequency has no direction: 0, not atan2's +-0 / +-pi by the zeros' signs.
            orientation=float(math.atan2(f0[1], f0[0])) if np.any(f0 != 0.0) else 0.0,
            scale=(float(scale[0]), float(scale[1])),
            rotation=rotation,
            bandwidth=bandwidth,
            impulses_per_cell=int(impulses_per_cell),
        )


@dataclass(frozen=True)
class CosineWave:
    """``amplitude * cos(2 pi (frequency . X) + phase)``.

    Attributes
    ----------
    amplitude : float
        Channel units, ``>= 0``.
    frequency : tuple of float
        ``(fx, fy)`` in cycles per pixel.
    phase : float
        Radians.
    """

    amplitude: float
    frequency: tuple[float, float]
    phase: float


@dataclass(frozen=True)
class HistogramMap:
    """The function H: noise-sum value -> channel value, 128 samples, piecewise linear.

    ``values[i]`` is H at ``lo + i (hi - lo) / 127``; H is clamped to the end values
    outside ``input_range``. ``values`` is non-decreasing.
    """

    input_range: tuple[float, float]
    values: tuple[float, ...]

    @classmethod
    def identity(cls, lo: float = -4.0, hi: float = 4.0) -> HistogramMap:
        """H(v) = v on ``[lo, hi]``."""
        return cls((lo, hi), tuple(np.linspace(lo, hi, HISTOGRAM_BINS).tolist()))


@dataclass(frozen=True)
class Channel:
    """One decorrelated colour channel: its noises, cosine waves and H, optionally one
    sampled-frequency noise (:class:`~mi_gabor.spectral_table.SpectralTable`) and
    layers of further kinds (:class:`~mi_gabor.kinds.base.LayerParams`, format 4)."""

    noises: tuple[GaborNoise, ...]
    cosines: tuple[CosineWave, ...]
    histogram: HistogramMap
    spectrum: SpectralTable | None = None
    layers: tuple[Any, ...] = ()


@dataclass(frozen=True)
class ColorTransform:
    """From channel values back to the example's (sRGB-encoded) RGB: ``rgb = mean + basis @ c``.

    Attributes
    ----------
    mean : tuple of float
        Shape (3,), the example's mean colour, sRGB-encoded values in [0, 1].
    basis : tuple of tuple of float
        Shape (3, n_channels): the PCA basis, one column per channel. A grayscale
        example has one channel and the basis ``((1,), (1,), (1,))``.
    """

    mean: tuple[float, float, float]
    basis: tuple[tuple[float, ...], ...]

    def matrix(self) -> np.ndarray:
        """``basis`` as an array of shape (3, n_channels)."""
        return np.asarray(self.basis, dtype=float).reshape(3, -1)


@dataclass(frozen=True)
class ExampleInfo:
    """What the descriptor remembers of its example."""

    width: int
    height: int
    channels: int
    name: str = ""


@dataclass(frozen=True)
class Descriptor:
    """A procedural texture: T(X) = H[sum_k w_k G_k(s_k R(a_k) X) + sum cosines] per channel,
    then ``color`` back to RGB.
    """

    example: ExampleInfo
    color: ColorTransform
    channels: tuple[Channel, ...]
    seed: int = 0
    version: int = field(default=VERSION)

    # ------------------------------------------------------------------ queries

    @property
    def n_channels(self) -> int:
        return len(self.channels)

    def n_noises(self) -> int:
        return sum(len(c.noises) for c in self.channels)

    def n_sampled(self) -> int:
        """Sampled-frequency noises (channels with a spectral table), apart from
        :meth:`n_noises`."""
        return sum(c.spectrum is not None for c in self.channels)

    def n_cosines(self) -> int:
        return sum(len(c.cosines) for c in self.channels)

    def n_layers(self) -> dict[str, int]:
        """Format-4 layers (:attr:`Channel.layers`) by kind, all channels together."""
        out: dict[str, int] = {}
        for c in self.channels:
            for layer in c.layers:
                out[layer.KIND] = out.get(layer.KIND, 0) + 1
        return out

    def nbytes(self) -> dict[str, int]:
        """Bytes that the evaluator keeps in memory, as float32/uint32 arrays.

        Returns a dict with ``noises``, ``cosines``, ``histogram``, ``color``, ``spectra``
        (sampled-frequency noises: per table bin a 32-bit alias word and a float32
        amplitude, 32 representative carriers and masses for filtering, weight,
        bandwidth, count and seed) and ``total``.
        """
        from .spectral_table import half_plane_shape

        # weight, frequency, orientation, scale (2), rotation, bandwidth, count, seed
        per_noise = 9 * 4
        per_cos = 4 * 4
        per_hist = (HISTOGRAM_BINS + 2) * 4
        out = {
            "noises": self.n_noises() * per_noise,
            "cosines": self.n_cosines() * per_cos,
            "histogram": self.n_channels * per_hist,
            "color": (3 + 3 * self.n_channels) * 4,
            "spectra": sum(8 * math.prod(half_plane_shape(c.spectrum.side)) + 400
                           for c in self.channels if c.spectrum is not None),
            "layers": sum(layer.nbytes() for c in self.channels for layer in c.layers),
        }
        out["total"] = sum(out.values())
        return out

    def example_nbytes(self) -> int:
        """Bytes of the example bitmap at 8 bits per channel."""
        return self.example.width * self.example.height * self.example.channels

    def replace(self, **changes: Any) -> Descriptor:
        """A copy with some top-level fields replaced."""
        from dataclasses import replace

        return replace(self, **changes)

    # ------------------------------------------------------------------ JSON

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (current version), as plain Python containers.

        Compact (``docs/descriptor.md``): every float is the shortest decimal that gives
        back the same float32 (what the evaluator computes in), noises and cosines are
        stored as columns (one list per parameter), and H as 16-bit values over its
        range, base64-encoded. Loading it gives :meth:`compact`, not ``self``.
        """
        sampled = any(c.spectrum is not None for c in self.channels)
        layered = any(c.layers for c in self.channels)
        return {
            "format": FORMAT,
            "version": 4 if layered else (3 if sampled else 2),
            "seed": self.seed,
            "example": {
                "width": self.example.width,
                "height": self.example.height,
                "channels": self.example.channels,
                "name": self.example.name,
            },
            "color": {
                "mean": _f32(self.color.mean, "color.mean"),
                "basis": [_f32(r, "color.basis") for r in self.color.basis],
            },
            "channels": [
                {
                    "noises": noise_columns(c.noises),
                    "cosines": {
                        "amplitude": _f32([w.amplitude for w in c.cosines], "amplitude"),
                        "frequency": [_f32(w.frequency, "frequency") for w in c.cosines],
                        "phase": _f32([w.phase for w in c.cosines], "phase"),
                    },
                    "histogram": _encode_histogram(c.histogram),
                    **({} if c.spectrum is None else {"spectrum": _encode_table(c.spectrum)}),
                    **({} if not c.layers else {
                        "layers": [{"kind": layer.KIND, **layer.to_json()} for layer in c.layers]}),
                }
                for c in self.channels
            ],
        }

    def to_json(self, indent: int | None = None) -> str:
        """JSON text of :meth:`to_dict`: one line unless ``indent`` (spaces per level).

        ``Descriptor.from_json(d.to_json()) == d.compact()``, and that one writes the
        same text again.
        """
        if indent is None:
            return json.dumps(self.to_dict(), separators=(",", ":"), allow_nan=False)
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    def compact(self) -> Descriptor:
        """The descriptor as stored: floats rounded to float32, H quantized to 16 bits.

        What :meth:`save` then :meth:`load` give back; it evaluates like ``self`` within
        float32 rounding (parameters) and 1/65535 of H's range.
        """
        return Descriptor.from_json(self.to_json(), "descriptor")

    def save(self, path: str | os.PathLike, indent: int | None = None) -> None:
        """Write the JSON form atomically (no partial file on failure).

        Parameters
        ----------
        path : path-like
            The ``.json`` file.
        indent : int, optional
            Spaces per level, for reading; default: one line (smallest file).
        """
        from .atomic import atomic_write

        path = Path(path)
        text = self.to_json(indent) + "\n"
        try:
            atomic_write(path, lambda tmp: tmp.write_text(text))
        except OSError as e:
            raise MiGaborError(f"{path}: cannot write the descriptor ({e.strerror}).") from e

    @classmethod
    def from_dict(cls, data: Any, source: str = "descriptor") -> Descriptor:
        """Validate and build; every problem is a :class:`MiGaborError` naming ``source``
        and the field."""
        from .descriptor_limits import check_limits

        d = _Parser(source).descriptor(data)
        check_limits(d, source)  # what the float32 evaluator can represent
        return d

    @classmethod
    def from_json(cls, text: str, source: str = "descriptor") -> Descriptor:
        from .descriptor_limits import JSONLimitError, check_depth, json_hooks

        check_depth(text, source)
        try:
            data = json.loads(text, **json_hooks())
        except json.JSONDecodeError as e:
            raise MiGaborError(f"{source}: not valid JSON ({e.msg} at line {e.lineno}).") from e
        except JSONLimitError as e:
            raise MiGaborError(f"{source}: the JSON {e}.") from e
        except (RecursionError, ValueError, OverflowError) as e:
            raise MiGaborError(f"{source}: not a readable JSON descriptor ({e}).") from e
        return cls.from_dict(data, source)

    @classmethod
    def load(cls, path: str | os.PathLike) -> Descriptor:
        """Read and validate a descriptor file."""
        from .descriptor_limits import MAX_FILE_BYTES

        path = Path(path)
        try:
            with open(path, "rb") as f:  # bounded: /dev/zero or a huge file is refused
                raw = f.read(MAX_FILE_BYTES + 1)
            if len(raw) > MAX_FILE_BYTES:
                raise MiGaborError(f"{path}: larger than {MAX_FILE_BYTES >> 20} MiB, not a "
                                   "descriptor file.")
            text = raw.decode("utf-8")
        except FileNotFoundError as e:
            raise MiGaborError(f"{path}: no such descriptor file.") from e
        except (OSError, UnicodeDecodeError) as e:
            raise MiGaborError(f"{path}: cannot read the descriptor ({e}).") from e
        return cls.from_json(text, str(path))


# ----------------------------------------------------------------------------- writing

#: The fields of a Gabor noise (a column each in versions 2 and up).
NOISE_FIELDS = frozenset({"weight", "frequency", "orientation", "scale", "rotation",
                          "bandwidth", "impulses_per_cell"})

#: H's values are stored as this many steps over their range (16 bits).
H_LEVELS = 65535


def noise_columns(noises: Any) -> dict[str, Any]:
    """Gabor noises as the descriptor's JSON stores them: one list per field (columns),
    floats as :func:`float32_json` writes them (a channel's ``noises``, and a kind's
    :meth:`LayerParams.to_json` that holds Gabor noises)."""
    ns = list(noises)
    return {
        "weight": _f32([n.weight for n in ns], "weight"),
        "frequency": _f32([n.frequency for n in ns], "frequency"),
        "orientation": _f32([n.orientation for n in ns], "orientation"),
        "scale": [_f32(n.scale, "scale") for n in ns],
        "rotation": _f32([n.rotation for n in ns], "rotation"),
        "bandwidth": _f32([n.bandwidth for n in ns], "bandwidth"),
        "impulses_per_cell": [n.impulses_per_cell for n in ns],
    }


def float32_json(values: Any, where: str) -> Any:
    """Floats as the descriptor's JSON stores them: the shortest decimals that give back
    the same float32 (a float or a list; for a kind's :meth:`LayerParams.to_json`)."""
    return _f32(values, where)


def _f32(values: Any, where: str) -> Any:
    """Floats -> the shortest decimals that give back the same float32 (a float or a list).

    ``str(np.float32(x))`` is that shortest form; ``float`` of it is a Python float whose
    ``repr`` (what ``json`` writes) is the same short text.
    """
    if isinstance(values, (list, tuple)):
        return [_f32(v, where) for v in values]
    with np.errstate(over="ignore"):
        v = np.float32(values)
    if not np.isfinite(v):
        raise MiGaborError(f"descriptor: field '{where}' value {values!r} does not fit a float32.")
    return float(str(v))


def _encode_histogram(h: HistogramMap) -> dict[str, Any]:
    """H as ``value_range`` [min, max] (float32) and 128 uint16 steps over it, base64."""
    import base64

    vals = np.asarray(h.values, dtype=np.float64)
    lo, hi = _f32([float(vals.min()), float(vals.max())], "histogram.values")
    span = hi - lo
    q = np.zeros(vals.shape) if span <= 0 else np.rint((vals - lo) / span * H_LEVELS)
    q = np.clip(q, 0, H_LEVELS).astype("<u2")  # clip: lo, hi were rounded to float32
    return {
        "input_range": _f32(h.input_range, "histogram.input_range"),
        "value_range": [lo, hi],
        "values_u16": base64.b64encode(q.tobytes()).decode("ascii"),
    }


def _encode_table(t: SpectralTable) -> dict[str, Any]:
    """A :class:`~mi_gabor.spectral_table.SpectralTable` as JSON (levels as base64 bytes)."""
    import base64

    return {
        "side": t.side,
        "weight": _f32(t.weight, "spectrum.weight"),
        "bandwidth": _f32(t.bandwidth, "spectrum.bandwidth"),
        "impulses_per_cell": t.impulses_per_cell,
        "exponent": _f32(t.exponent, "spectrum.exponent"),
        "levels_u8": base64.b64encode(bytes(t.levels)).decode("ascii"),
    }


def _decode_histogram_values(lo: float, hi: float, text: str) -> tuple[float, ...] | None:
    """The 128 values of a stored H, or None if ``text`` is not 128 base64 uint16."""
    import base64
    import binascii

    try:
        raw = base64.b64decode(text, validate=True)
    except (binascii.Error, ValueError):
        return None
    if len(raw) != 2 * HISTOGRAM_BINS:
        return None
    q = np.frombuffer(raw, dtype="<u2").astype(np.float64)
    # lo + span * t is monotone in t (a sum and a product by span >= 0 round monotonically)
    return tuple((lo + (hi - lo) * (q / H_LEVELS)).tolist())


# ----------------------------------------------------------------------------- parsing


def json_reader(source: str) -> Any:
    """The loader's strict reader of the JSON form (what a kind's
    :meth:`~mi_gabor.kinds.base.LayerParams.from_json` receives), its errors naming
    ``source``: for a kind that reads back its own JSON (e.g. to round a layer as a file
    stores it)."""
    return _Parser(source)


class _Parser:
    """Strict reader of the JSON form: exact key sets, exact types, finite numbers."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, where: str, problem: str) -> MiGaborError:
        return MiGaborError(f"{self.source}: field '{where}' {problem}.")

    def obj(self, data: Any, where: str, keys: set[str], optional: set[str] = frozenset()):
        if not isinstance(data, dict):
            raise self.fail(where or "(top level)", "must be a JSON object")
        missing = sorted(keys - set(data))
        if missing:
            raise self.fail(f"{where}.{missing[0]}" if where else missing[0], "is missing")
        extra = sorted(set(data) - keys - set(optional))
        if extra:
            raise self.fail(f"{where}.{extra[0]}" if where else extra[0], "is not a known field")
        return data

    def number(self, data: Any, where: str, lo: float | None = None, lo_open: bool = False):
        if isinstance(data, bool) or not isinstance(data, (int, float)):
            raise self.fail(where, f"must be a number, got {type(data).__name__}")
        if not math.isfinite(data):
            raise self.fail(where, "must be finite")
        if lo is not None and (data <= lo if lo_open else data < lo):
            raise self.fail(where, f"must be {'>' if lo_open else '>='} {lo:g}, got {data!r}")
        return data

    def integer(self, data: Any, where: str, lo: int | None = None) -> int:
        if isinstance(data, bool) or not isinstance(data, int):
            raise self.fail(where, f"must be an integer, got {type(data).__name__}")
        if lo is not None and data < lo:
            raise self.fail(where, f"must be >= {lo}, got {data}")
        return data

    def array(self, data: Any, where: str, length: int | None = None) -> list:
        if not isinstance(data, list):
            raise self.fail(where, f"must be a list, got {type(data).__name__}")
        if length is not None and len(data) != length:
            raise self.fail(where, f"must have {length} entries, got {len(data)}")
        return data

    def descriptor(self, data: Any) -> Descriptor:
        # Format and version first: a file of another version may have other fields.
        if not isinstance(data, dict):
            raise self.fail("(top level)", "must be a JSON object")
        if data.get("format") != FORMAT:
            raise self.fail("format", f"must be '{FORMAT}', got {data.get('format')!r}")
        version = self.integer(data.get("version"), "version")
        if version not in READABLE_VERSIONS:
            *first, last = map(str, READABLE_VERSIONS)
            raise self.fail("version", f"is {version}, this mi-gabor reads versions "
                                       f"{', '.join(first)} and {last}")
        self.version = version
        d = self.obj(data, "", {"format", "version", "seed", "example", "color", "channels"})
        seed = self.integer(d["seed"], "seed", 0)
        if seed >= 2**32:
            raise self.fail("seed", "must be below 2^32")
        e = self.obj(d["example"], "example", {"width", "height", "channels", "name"})
        example = ExampleInfo(
            width=self.integer(e["width"], "example.width", 1),
            height=self.integer(e["height"], "example.height", 1),
            channels=self.integer(e["channels"], "example.channels", 1),
            name=e["name"] if isinstance(e["name"], str) else self._str_fail("example.name"),
        )
        if example.channels not in (1, 3):
            raise self.fail("example.channels", f"must be 1 or 3, got {example.channels}")
        chans = self.array(d["channels"], "channels")
        if len(chans) not in (1, 3):
            raise self.fail("channels", f"must have 1 or 3 entries, got {len(chans)}")
        c = self.obj(d["color"], "color", {"mean", "basis"})
        mean = tuple(
            float(self.number(v, f"color.mean[{i}]"))
            for i, v in enumerate(self.array(c["mean"], "color.mean", 3))
        )
        rows = self.array(c["basis"], "color.basis", 3)
        basis = tuple(
            tuple(
                float(self.number(v, f"color.basis[{i}][{j}]"))
                for j, v in enumerate(self.array(r, f"color.basis[{i}]", len(chans)))
            )
            for i, r in enumerate(rows)
        )
        channels = tuple(self.channel(ch, f"channels[{i}]") for i, ch in enumerate(chans))
        return Descriptor(example, ColorTransform(mean, basis), channels, seed, version)

    def _str_fail(self, where: str):
        raise self.fail(where, "must be a string")

    def pair(self, data: Any, where: str, lo: float | None = None, lo_open: bool = False):
        a = self.array(data, where, 2)
        return tuple(float(self.number(v, f"{where}[{i}]", lo, lo_open)) for i, v in enumerate(a))

    def rows(self, data: Any, where: str, keys: set[str]) -> list[dict[str, Any]]:
        """Version 2 stores a list of objects as columns: ``{key: [v0, v1, ...]}``."""
        cols = self.obj(data, where, keys)
        n = None
        for k in sorted(keys):
            col = self.array(cols[k], f"{where}.{k}", n)
            n = len(col)
        return [{k: cols[k][i] for k in keys} for i in range(n or 0)]

    def compact_histogram(self, data: Any, where: str) -> dict[str, Any]:
        """Version 2's H (``value_range`` and base64 ``values_u16``) -> version 1's."""
        h = self.obj(data, where, {"input_range", "value_range", "values_u16"})
        lo, hi = self.pair(h["value_range"], f"{where}.value_range")
        if not hi >= lo:
            raise self.fail(f"{where}.value_range", f"must be [min, max], got [{lo}, {hi}]")
        text = h["values_u16"]
        values = _decode_histogram_values(lo, hi, text) if isinstance(text, str) else None
        if values is None:
            raise self.fail(f"{where}.values_u16", f"must be {HISTOGRAM_BINS} little-endian "
                                                   "uint16 values in base64")
        return {"input_range": h["input_range"], "values": list(values)}

    def spectrum(self, data: Any, where: str) -> SpectralTable:
        """Version 3's sampled-frequency noise (its limits: :mod:`.descriptor_limits`)."""
        import base64
        import binascii

        from .spectral_table import SpectralTable

        t = self.obj(data, where, {"side", "weight", "bandwidth", "impulses_per_cell",
                                   "exponent", "levels_u8"})
        text = t["levels_u8"]
        try:
            levels = tuple(base64.b64decode(text, validate=True)) if isinstance(
                text, str) else None
        except (binascii.Error, ValueError):
            levels = None
        if levels is None:
            raise self.fail(f"{where}.levels_u8", "must be bytes in base64")
        return SpectralTable(
            side=self.integer(t["side"], f"{where}.side", 1),
            weight=float(self.number(t["weight"], f"{where}.weight", 0.0)),
            bandwidth=float(self.number(t["bandwidth"], f"{where}.bandwidth", 0.0, True)),
            impulses_per_cell=self.integer(t["impulses_per_cell"],
                                           f"{where}.impulses_per_cell", 1),
            levels=levels,
            exponent=float(self.number(t["exponent"], f"{where}.exponent")),
        )

    def layers(self, data: Any, where: str) -> tuple[Any, ...]:
        """Version 4's layers: objects whose ``kind`` names a registered kind, each read
        by its own :meth:`~mi_gabor.kinds.base.LayerParams.from_json`."""
        from .kinds.registry import LAYER_KINDS  # runs mi_gabor.kinds: every kind registered

        out = []
        for i, item in enumerate(self.array(data, where)):
            w = f"{where}[{i}]"
            if not isinstance(item, dict):
                raise self.fail(w, "must be a JSON object")
            kind = item.get("kind")
            if kind not in LAYER_KINDS:
                known = ", ".join(sorted(LAYER_KINDS)) or "none"
                raise self.fail(f"{w}.kind", f"is {kind!r}, not a kind of noise this mi-gabor "
                                             f"evaluates (known: {known})")
            fields = {k: v for k, v in item.items() if k != "kind"}
            out.append(LAYER_KINDS[kind].from_json(self, fields, w))
        return tuple(out)

    def noise(self, data: Any, where: str) -> GaborNoise:
        """One Gabor noise from its object of :data:`NOISE_FIELDS`."""
        n = self.obj(data, where, NOISE_FIELDS)
        count = self.integer(n["impulses_per_cell"], f"{where}.impulses_per_cell", 1)
        if count > 64:
            raise self.fail(f"{where}.impulses_per_cell", f"must be <= 64, got {count}")
        return GaborNoise(
            weight=float(self.number(n["weight"], f"{where}.weight", 0.0)),
            frequency=float(self.number(n["frequency"], f"{where}.frequency", 0.0)),
            orientation=float(self.number(n["orientation"], f"{where}.orientation")),
            scale=self.pair(n["scale"], f"{where}.scale", 0.0, lo_open=True),
            rotation=float(self.number(n["rotation"], f"{where}.rotation")),
            bandwidth=float(self.number(n["bandwidth"], f"{where}.bandwidth", 0.0, True)),
            impulses_per_cell=count,
        )

    def noise_columns(self, data: Any, where: str) -> tuple[GaborNoise, ...]:
        """Gabor noises stored as columns (:func:`noise_columns`)."""
        return tuple(self.noise(n, f"{where}[{i}]")
                     for i, n in enumerate(self.rows(data, where, NOISE_FIELDS)))

    def channel(self, data: Any, where: str) -> Channel:
        version = getattr(self, "version", VERSION)
        optional = ({"spectrum"} if version >= 3 else set()) | (
            {"layers"} if version >= 4 else set())
        c = self.obj(data, where, {"noises", "cosines", "histogram"}, optional)
        spectrum = self.spectrum(c["spectrum"], f"{where}.spectrum") if "spectrum" in c else None
        layers = self.layers(c["layers"], f"{where}.layers") if "layers" in c else ()
        if getattr(self, "version", VERSION) >= 2:
            c = {
                "noises": self.rows(c["noises"], f"{where}.noises", NOISE_FIELDS),
                "cosines": self.rows(c["cosines"], f"{where}.cosines",
                                     {"amplitude", "frequency", "phase"}),
                "histogram": self.compact_histogram(c["histogram"], f"{where}.histogram"),
            }
        noises = [self.noise(n, f"{where}.noises[{i}]")
                  for i, n in enumerate(self.array(c["noises"], f"{where}.noises"))]
        cosines = []
        for i, k in enumerate(self.array(c["cosines"], f"{where}.cosines")):
            w = f"{where}.cosines[{i}]"
            k = self.obj(k, w, {"amplitude", "frequency", "phase"})
            cosines.append(
                CosineWave(
                    amplitude=float(self.number(k["amplitude"], f"{w}.amplitude", 0.0)),
                    frequency=self.pair(k["frequency"], f"{w}.frequency"),
                    phase=float(self.number(k["phase"], f"{w}.phase")),
                )
            )
        h = self.obj(c["histogram"], f"{where}.histogram", {"input_range", "values"})
        lo, hi = self.pair(h["input_range"], f"{where}.histogram.input_range")
        if not hi > lo:
            raise self.fail(
                f"{where}.histogram.input_range", f"must be increasing, got [{lo}, {hi}]"
            )
        vals = self.array(h["values"], f"{where}.histogram.values", HISTOGRAM_BINS)
        values = tuple(
            float(self.number(v, f"{where}.histogram.values[{i}]")) for i, v in enumerate(vals)
        )
        if any(b < a for a, b in zip(values, values[1:])):
            raise self.fail(f"{where}.histogram.values", "must be non-decreasing")
        return Channel(tuple(noises), tuple(cosines), HistogramMap((lo, hi), values), spectrum,
                       layers)
