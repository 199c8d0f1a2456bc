"""Export a descriptor to other renderers: GLSL ES 3.00 (WebGL2, real time) with a
self-contained viewer page, and OSL (Blender Cycles), matching the Dr.Jit evaluator.

The kernels are written once (:mod:`.lang` formats them per language) from the
evaluator's own constants and per-noise values (:mod:`.constants`); each noise kind of the
descriptor format has one module here (:mod:`.gabor`, :mod:`.cosines`, :mod:`.sampled`,
:mod:`.lines`)
registered in :data:`.kinds.KINDS`.
"""

from __future__ import annotations

from . import cosines, gabor, lines, sampled  # noqa: F401  (register the kinds)
from .kinds import KINDS
from .shader import Options, glsl, identifier, osl, table_texture

__all__ = ["KINDS", "Options", "glsl", "identifier", "osl", "table_texture"]
