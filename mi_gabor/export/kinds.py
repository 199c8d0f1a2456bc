"""The registry of noise kinds the exporter knows, and the context their pieces share.

A kind is the part of a channel that one layer of the evaluator computes
(:mod:`mi_gabor.kinds`: the channel's Gabor noises, its sampled-frequency noise, its
cosine waves). Each kind's module here (:mod:`.gabor`, :mod:`.sampled`, :mod:`.cosines`)
registers a :class:`Kind`: the :class:`~mi_gabor.descriptor.Channel` field it reads, the
evaluator's layer it stands for and, per language, a function that writes its
contribution to the channel's sum, point-sampled and filtered, and the table data it
reads, if any. A new kind adds one such module (and one line in :mod:`mi_gabor.export`'s
imports); a channel field that no registered kind reads, or a kind with no piece for the
language asked, is refused by :func:`check_supported` with one sentence naming the kind.
The pieces are summed in the order of the evaluator's layers
(:func:`mi_gabor.kinds.channel_layers`), so that the float32 sums round alike.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any

from ..descriptor import Channel, Descriptor
from ..errors import MiGaborError
from .lang import Language

#: Channel fields that are not a noise kind.
_NOT_KINDS = ("histogram",)
#: The channel field of format 4's layers of further kinds: each item names its kind
#: (``LayerParams.KIND``), and a registered :class:`Kind` for it reads ``field`` = that
#: name.
_LAYERS = "layers"


@dataclass
class Context:
    """What the pieces of one exported file share.

    Attributes
    ----------
    lang : Language
    prefix : str
        Prefix of every generated function name.
    descriptor : Descriptor
    tex : mi_gabor.texture.ProceduralTexture
        The evaluator's texture (seed and depth axis of the export): its per-noise
        values are what the kernels bake in.
    dim : int
        Coordinates of the points: 2 (uv), 3 (solid), 4 (solid_time).
    table_rows : dict
        GLSL: the first row of each block of the texture ``<prefix>_tables``, by
        ``(kind or "prefilter", channel)`` (:func:`mi_gabor.export.shader.table_layout`).
    table_width : int
        Texels per row of that texture.
    helpers : dict
        Shared functions by key, in the order first asked (each written once).
    uses_tables : bool
        Whether a piece written so far reads the texture.
    layer : mi_gabor.kinds.base.Layer or None
        While a piece is written (:func:`pieces`), the evaluator's layer it stands for
        (a kind with several layers in a channel reads its own), and ``layer_index`` its
        rank among the channel's layers of its kind.
    """

    lang: Language
    prefix: str
    descriptor: Descriptor
    tex: Any
    dim: int
    table_rows: dict[tuple[str, int], int] = field(default_factory=dict)
    table_width: int = 0
    helpers: dict[str, str] = field(default_factory=dict)
    uses_tables: bool = False
    layer: Any = None
    layer_index: int = 0

    def helper(self, key: str, make: Callable[[], str]) -> None:
        """Add the function ``make()`` under ``key`` unless it is already there."""
        if key not in self.helpers:
            self.helpers[key] = make()

    def table_row(self, key: tuple[str, int]) -> int:
        """The first texture row of a block (and note that the texture is read)."""
        self.uses_tables = True
        return self.table_rows[key]


#: ``piece(ctx, channel_index) -> statements``: point-sampled pieces update the float
#: ``v`` from the point ``x0 .. x{dim-1}``; filtered ones (2D) update ``v`` and the
#: removed variance ``rv`` from ``x0, x1`` and the footprint axes ``a00, a01`` (first
#: axis) and ``a10, a11`` (second), example pixels.
Piece = Callable[[Context, int], str]


@dataclass(frozen=True)
class Kind:
    """One noise kind.

    Attributes
    ----------
    name : str
        Its name in messages.
    field : str
        The :class:`~mi_gabor.descriptor.Channel` field it reads (or, for a format-4
        layer, the layer's ``KIND``).
    describe : str
        What it is, in a few words (said in a refusal).
    point, filtered : dict
        Its :data:`Piece` per language name, point-sampled and filtered.
    present : callable
        ``present(channel)``: whether the channel has this kind.
    layer_kind : str
        The ``kind`` of the evaluator's layer it stands for
        (:class:`mi_gabor.kinds.base.Layer`): the order of the sum.
    missing : dict
        Why a language has no piece, per language name (said in the refusal).
    texels : callable, optional
        ``texels(tex, channel) -> ndarray (n, 4)``: GLSL, the RGBA32F texels the pieces
        read from ``<prefix>_tables`` (``ctx.table_row((name, channel))``).
    """

    name: str
    field: str
    describe: str
    point: dict[str, Piece]
    filtered: dict[str, Piece]
    present: Callable[[Channel], bool]
    layer_kind: str
    missing: dict[str, str] = field(default_factory=dict)
    texels: Callable[[Any, int], Any] | None = None


#: Kinds by name.
KINDS: dict[str, Kind] = {}


def register(kind: Kind) -> Kind:
    """Add ``kind`` to :data:`KINDS` (its module does, when imported)."""
    KINDS[kind.name] = kind
    return kind


def _field_kind(name: str) -> Kind | None:
    return next((k for k in KINDS.values() if k.field == name), None)


def check_supported(d: Descriptor, lang: Language, filtered: bool, source: str) -> None:
    """Refuse, in one sentence naming the kind, a descriptor with a noise kind that has
    no piece in ``lang`` (or no filtered one, if ``filtered``), or that the exporter does
    not know at all."""
    for ci, ch in enumerate(d.channels):
        for f in fields(ch):
            if f.name in _NOT_KINDS:
                continue
            value = getattr(ch, f.name)
            if value is None or (isinstance(value, (tuple, list)) and not value):
                continue
            names = ([getattr(v, "KIND", type(v).__name__) for v in value]
                     if f.name == _LAYERS else [f.name])
            for name in names:
                _check_kind(name, ci, lang, filtered, source)


def _check_kind(field_name: str, ci: int, lang: Language, filtered: bool, source: str) -> None:
    """Refuse channel ``ci``'s kind read from ``field_name`` (a Channel field, or a
    format-4 layer's kind name) unless a registered kind has a piece for ``lang``."""
    kind = _field_kind(field_name)
    if kind is None:
        raise MiGaborError(f"{source}: channel {ci} has noise kind '{field_name}', which the "
                           "exporter does not know (no shader piece for it).")
    table = kind.filtered if filtered else kind.point
    if lang.name not in table:
        why = kind.missing.get(lang.name, "no piece for it yet")
        raise MiGaborError(
            f"{source}: channel {ci} has noise kind '{kind.name}' ({kind.describe}), which "
            f"has no {'filtered ' if filtered else ''}{lang.name.upper()} export ({why}).")


def pieces(ctx: Context, ci: int, filtered: bool) -> list[str]:
    """The statements of every kind present in channel ``ci``, in the order of the
    evaluator's layers."""
    ch = ctx.descriptor.channels[ci]
    by_layer = {k.layer_kind: k for k in KINDS.values()}
    out = []
    seen: dict[str, int] = {}
    for layer in ctx.tex.layers()[ci]:
        kind = by_layer.get(layer.kind)
        if kind is None:  # check_supported refuses such a descriptor first
            raise MiGaborError(f"channel {ci} has a layer of kind '{layer.kind}', which the "
                               "exporter does not know.")
        if kind.present(ch):
            table = kind.filtered if filtered else kind.point
            ctx.layer, ctx.layer_index = layer, seen.get(layer.kind, 0)
            seen[layer.kind] = ctx.layer_index + 1
            out.append(table[ctx.lang.name](ctx, ci))
    ctx.layer = None
    return out
