"""The ``sampled`` kind: a channel's sampled-frequency Gabor noise (Galerne et al. 2012,
:mod:`mi_gabor.spectral_table`, descriptor format 3). Not exported yet: each impulse draws
its carrier from an alias table of up to 65 x 128 words and amplitudes, which GLSL would
read from a texture and OSL from a constant array of that size; registered so that a
descriptor with one is refused by name."""

from __future__ import annotations

from .kinds import Kind, register

register(Kind(
    name="sampled",
    field="spectrum",
    describe="a sampled-frequency noise, analyze --method sampled",
    point={},
    filtered={},
    present=lambda ch: ch.spectrum is not None,
    missing={"glsl": "its per-impulse alias-table draws are not written yet",
             "osl": "its per-impulse alias-table draws are not written yet"},
))
