"""mi-gabor: descriptor -> colour. The Dr.Jit Gabor-noise texture and its Mitsuba 3 plugin.

The public names are imported on first use (PEP 562), so that ``import mi_gabor`` (and
``mi-gabor --help``, ``info``, ``analyze``) does not load Dr.Jit and the plugin before a
command needs them.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .errors import MiGaborError

if TYPE_CHECKING:
    from .descriptor import Descriptor
    from .plugin import register
    from .texture import ProceduralTexture, synthesize

__version__ = "0.1.0"
__all__ = [
    "Descriptor",
    "MiGaborError",
    "ProceduralTexture",
    "__version__",
    "register",
    "synthesize",
]

#: Where each lazily imported public name lives.
_LAZY = {
    "Descriptor": ".descriptor",
    "register": ".plugin",
    "ProceduralTexture": ".texture",
    "synthesize": ".texture",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'mi_gabor' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
