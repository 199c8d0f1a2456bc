"""The interface every noise kind implements, and what the kinds share.

A channel of a descriptor is a sum of *layers*, one per kind of noise it holds (its
Gabor noises, its cosine waves, its sampled-frequency noise, ...). Each kind is one
module of :mod:`mi_gabor.kinds`; its :class:`Layer` subclass holds the kind's parameters
for one channel as Dr.Jit arrays of one backend and adds the kind's contribution to the
channel's sum at given points, in the three ways the texture evaluates:

- :meth:`Layer.point`: the value at the points (the analysis, ``synth``, the plugin
  unfiltered);
- :meth:`Layer.gradient`: the value and its exact derivative (``eval_1_grad``);
- :meth:`Layer.filtered`: the value filtered by a Gaussian pixel footprint, the variance
  the footprint removed (which the prefiltered H puts back as a mean) and the number of
  noises evaluated (:mod:`mi_gabor.filtering`).

:class:`~mi_gabor.texture.ProceduralTexture` composes the layers of each channel with H
and the colour transform; it knows nothing of any kind.

A new kind is a new module with two classes, registered in :data:`mi_gabor.kinds.KINDS`
and :data:`mi_gabor.kinds.LAYER_KINDS`:

- its parameters, a frozen dataclass deriving from :class:`LayerParams`: the
  descriptor's part for the kind (format 4 stores it in a channel's ``layers`` list as a
  JSON object with a ``kind`` field), with its JSON form, its ranges and its bytes;
- its :class:`Layer`, which :meth:`LayerParams.layer` builds for a backend.

The kind's closed-form statistics (its power spectrum, ...) and its fit belong with it:
the model in the kind's module, the fit in ``analysis/``, which calls it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import drjit as dr
import numpy as np


def jit_module(backend: Any) -> Any:
    """The Dr.Jit AD array module of a backend (``drjit.llvm.ad`` or ``drjit.cuda.ad``).

    Every evaluation gets its arrays' module here, so this is also where a library user
    who never called :func:`mi_gabor.variant.ensure_variant` gets the LLVM target of
    ``MI_GABOR_LLVM_TARGET`` applied (:func:`mi_gabor.variant.apply_llvm_target`) before
    the texture's first kernel.
    """
    if backend == dr.JitBackend.CUDA:
        import drjit.cuda.ad as m
    else:
        from ..variant import apply_llvm_target

        apply_llvm_target()
        import drjit.llvm.ad as m
    return m


def opaque(cls: Any, values: Sequence[float], dtype: Any) -> Any:
    """An opaque Dr.Jit array of ``values`` (rounded to ``dtype``) in memory of its own.

    Built from a list, not from a numpy buffer: the LLVM backend maps a numpy buffer in
    place and flags it unaligned unless its address is a multiple of 64 bytes, and
    scalar loads from a flagged array compile to ``align 1`` instead of ``align 4``. The
    kernel's hash then depends on where numpy put the buffer, and a texture of the same
    structure misses the kernel cache now and then. Opaque: new values never recompile.
    """
    a = cls(np.asarray(values, dtype=dtype).ravel().tolist()) if len(values) else cls()
    dr.make_opaque(a)
    return a


@dataclass
class EvalOptions:
    """How a texture evaluates, shared by all its layers (the texture may change them
    between evaluations).

    Attributes
    ----------
    depth_axis : {"x", "y"}
        Solid domains: the image axis whose scale the extra dimensions take.
    filter_radius : float
        Largest truncation radius of a filtered kernel, in unfiltered radii (>= 1; see
        :func:`mi_gabor.filtering.reach`).
    unroll_rows : bool
        Unroll the point-sampled noises' rows of sub-cells where
        :data:`mi_gabor.noise.UNROLL_ROWS_IMPULSES` allows: a faster kernel that takes
        longer to compile.
    """

    depth_axis: str = "x"
    filter_radius: float = 1.0
    unroll_rows: bool = True


class Layer:
    """One kind's part of one channel, packed for one Dr.Jit backend.

    Subclasses set :attr:`kind` and implement :meth:`point`, :meth:`gradient` and
    :meth:`filtered`; the rest has defaults for a kind without traversed parameters.
    All methods take points ``X`` (2 to 4 Floats, example pixels), an ``active`` mask
    (lanes outside it may return anything finite; the texture masks them) and return
    updated per-lane sums; they trace Dr.Jit code and may be called inside symbolic
    loops and virtual calls (where no new array can be created: see :meth:`prepare`).
    """

    #: The kind's name (its module in :mod:`mi_gabor.kinds`).
    kind: ClassVar[str] = ""

    def __init__(self, options: EvalOptions):
        self.options = options

    # ------------------------------------------------------------------ evaluation

    def point(self, X: Sequence[Any], active: Any, total: Any) -> Any:
        """``total`` plus the layer's value at ``X``."""
        raise NotImplementedError

    def gradient(self, X: Sequence[Any], active: Any, total: Any,
                 grad: list[Any]) -> tuple[Any, list[Any]]:
        """``(total, grad)`` plus the layer's value and its derivative d/dX_i (per
        example pixel; ``grad`` has ``len(X)`` Floats)."""
        raise NotImplementedError

    def filtered(self, X: Sequence[Any], footprint: Sequence[Sequence[Any]], active: Any,
                 total: Any, removed_var: Any, evaluated: Any) -> tuple[Any, Any, Any]:
        """``(total, removed_var, evaluated)`` plus the layer's value filtered by the
        Gaussian footprint of axes ``footprint`` (each ``len(X)`` Floats: covariance
        ``sum_j f_j f_j^T``), the variance that the footprint removed from it, and the
        number of noises evaluated at each lane."""
        raise NotImplementedError

    # ------------------------------------------------------------------ state

    def noises_per_lookup(self) -> int:
        """Noises an unfiltered lookup evaluates (the ``evaluated`` count of a lookup
        without footprint)."""
        return 0

    def parameters(self) -> dict[str, Any]:
        """Differentiable parameter arrays by name (``mi.traverse`` exposes them as
        ``channel<i>.<name>``; they may be changed in place, then :meth:`refresh`)."""
        return {}

    def refresh(self) -> None:
        """Re-read what is derived from :meth:`parameters` after they changed in place."""

    def prepare(self, dims: Sequence[int]) -> None:
        """Build now whatever a filtered evaluation of points of ``dims`` coordinates
        would build on first use (called before tracing inside a symbolic scope)."""

    def describe(self) -> str:
        """A few words for ``to_string`` (e.g. "4 noises")."""
        return self.kind


class LayerParams:
    """Base of a format-4 kind's parameters: a frozen dataclass in the kind's module,
    one instance per layer of a channel (:attr:`mi_gabor.descriptor.Channel.layers`).

    The descriptor's loader finds the class by :attr:`KIND` and validates with
    :meth:`from_json` then :meth:`check_limits`; :meth:`to_json` then
    :meth:`from_json` must give back what ``compact()`` stores (floats rounded to
    float32 with :func:`mi_gabor.descriptor.float32_json`).
    """

    #: The kind's name, the ``kind`` field of its JSON object.
    KIND: ClassVar[str] = ""

    def to_json(self) -> dict[str, Any]:
        """The JSON object's fields (without ``kind``)."""
        raise NotImplementedError

    @classmethod
    def from_json(cls, reader: Any, data: dict[str, Any], where: str) -> LayerParams:
        """Read the fields (``kind`` removed); ``reader`` is the descriptor's strict
        reader (its ``obj``, ``number``, ``integer``, ``array``, ``pair`` and ``fail``
        give the loader's one-sentence errors naming ``where``)."""
        raise NotImplementedError

    def check_limits(self, source: str, where: str) -> None:
        """Raise :class:`~mi_gabor.errors.MiGaborError` unless the evaluator can
        represent the layer (:func:`mi_gabor.descriptor_limits.check_range`)."""
        raise NotImplementedError

    def nbytes(self) -> int:
        """Bytes the evaluator keeps for the layer (float32 / uint32 words)."""
        raise NotImplementedError

    def describe(self) -> str:
        """One line for ``mi-gabor info``: the kind and its parameters."""
        return self.KIND

    def layer(self, seed: Callable[[int], int], m: Any, options: EvalOptions) -> Layer:
        """The layer's evaluator for the Dr.Jit module ``m``; ``seed(i)`` gives the
        32-bit seed of the layer's ``i``-th noise (``0 <= i <``
        :data:`mi_gabor.kinds.LAYER_SEEDS`)."""
        raise NotImplementedError
