"""The kinds of noise a channel sums, one module each, behind one interface.

=========  ==================================  ==========================================
kind       descriptor field (per channel)      module
=========  ==================================  ==========================================
gabor      ``noises`` (:class:`GaborNoise`)    :mod:`mi_gabor.kinds.gabor`
sampled    ``spectrum`` (:class:`SpectralTable`, format 3)  :mod:`mi_gabor.kinds.sampled`
cosine     ``cosines`` (:class:`CosineWave`)   :mod:`mi_gabor.kinds.cosine`
lines      ``layers`` (:class:`LinesParams`, format 4)  :mod:`mi_gabor.kinds.lines`
=========  ==================================  ==========================================

Format 4 adds a channel's ``layers``: the kinds of :data:`LAYER_KINDS`, each with its
parameters (:class:`~mi_gabor.kinds.base.LayerParams`) and evaluator in its module.

Each module's :class:`~mi_gabor.kinds.base.Layer` evaluates its kind (point, gradient,
filtered); :func:`channel_layers` makes the layers of one channel, in the order the
texture sums them. Seeds: each kind draws its noises' seeds from its own slots of the
channel (:data:`SEED_SLOTS`), so adding a kind never changes another's realisation.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..descriptor import Channel
from . import registry as _registry
from .base import EvalOptions, Layer, LayerParams, jit_module, opaque
from .cosine import CosineLayer
from .gabor import GaborLayer
from .lines import LinesLayer
from .sampled import SampledLayer

__all__ = ["KINDS", "LAYER_KINDS", "LAYER_SEEDS", "SEED_SLOTS", "EvalOptions", "Layer",
           "LayerParams", "channel_layers", "jit_module", "opaque"]

#: Layer classes by kind name.
KINDS: dict[str, type[Layer]] = {cls.kind: cls for cls in (GaborLayer, SampledLayer, LinesLayer,
                                                          CosineLayer)}

#: Format-4 kinds (a channel's ``layers``): parameter classes by kind name, filled by
#: :func:`mi_gabor.kinds.registry.register` as their modules are imported above.
LAYER_KINDS: dict[str, type[LayerParams]] = _registry.LAYER_KINDS

#: First seed slot of each kind within a channel (slot ``k`` of channel ``c`` gets the
#: seed ``ProceduralTexture._noise_seed(c, k)``): Gabor noise ``k`` takes slot ``k``
#: (at most :data:`~mi_gabor.descriptor_limits.MAX_NOISES`), the sampled noise the
#: channel's last slot, layer ``j`` of ``layers`` the :data:`LAYER_SEEDS` slots from
#: ``SEED_SLOTS["layers"] + j * LAYER_SEEDS``.
SEED_SLOTS = {"gabor": 0, "layers": 1024, "sampled": 4095}
#: Seed slots of one format-4 layer (the noises it may sum).
LAYER_SEEDS = 64


def channel_layers(channel: Channel, seed: Callable[[int], int], m: Any,
                   options: EvalOptions) -> list[Layer]:
    """The layers of one channel for the Dr.Jit module ``m``.

    Parameters
    ----------
    channel : Channel
    seed : callable
        ``seed(slot)``: the 32-bit seed of a slot of this channel (:data:`SEED_SLOTS`).
    m : module
        ``drjit.llvm.ad`` or ``drjit.cuda.ad``.
    options : EvalOptions
        Shared by the texture and its layers.

    Returns
    -------
    list of Layer
        Gabor noises first (always present, possibly empty: it holds the traversed
        parameters), then the sampled noise if any, then the format-4 layers in order,
        then the cosines.
    """
    base = SEED_SLOTS["gabor"]
    layers: list[Layer] = [GaborLayer(channel.noises,
                                      [seed(base + k) for k in range(len(channel.noises))],
                                      m, options)]
    if channel.spectrum is not None:
        layers.append(SampledLayer(channel.spectrum, seed(SEED_SLOTS["sampled"]), m, options))
    for j, params in enumerate(channel.layers):
        first = SEED_SLOTS["layers"] + j * LAYER_SEEDS
        layers.append(params.layer(lambda i, first=first: seed(first + i), m, options))
    if channel.cosines:
        layers.append(CosineLayer(channel.cosines, m, options))
    return layers
