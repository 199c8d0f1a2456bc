"""The format-4 kinds by name: what the descriptor's loader reads a layer with.

A dictionary of its own (no import of any kind module) so that
:mod:`mi_gabor.descriptor` can read it without depending on the kinds: importing it runs
the package's ``__init__``, which imports every kind module and registers their
parameter classes here (:func:`register`).
"""

from __future__ import annotations

from typing import Any

#: Parameter classes (:class:`~mi_gabor.kinds.base.LayerParams`) by kind name.
LAYER_KINDS: dict[str, Any] = {}


def register(cls: Any) -> Any:
    """Register a :class:`~mi_gabor.kinds.base.LayerParams` subclass under its ``KIND``
    (usable as a class decorator); a name registered twice is a programming error."""
    if not cls.KIND or (cls.KIND in LAYER_KINDS and LAYER_KINDS[cls.KIND] is not cls):
        raise ValueError(f"layer kind {cls.KIND!r} is empty or registered twice")
    LAYER_KINDS[cls.KIND] = cls
    return cls
