"""Descriptors the export tests share: a sampled-frequency one analysed from a bundled
example (tables, cosines, three channels) and the same with the widest tables the format
allows; the filtered reference colours."""

from __future__ import annotations

import functools

import numpy as np

from mi_gabor import scenes as bundled
from mi_gabor.descriptor import Channel, Descriptor
from mi_gabor.spectral_table import SpectralTable, half_plane_shape
from mi_gabor.texture import ProceduralTexture, zoom_footprint

#: The largest table side of format 3 (65 x 128 bins).
MAX_SIDE = 128


@functools.cache
def sampled_burlap() -> Descriptor:
    """``mi-gabor analyze burlap.png --method sampled``: three channels, each a sampled
    noise (48 x 48 table), and cosines on two of them."""
    from mi_gabor.analysis.pipeline import analyze

    d = analyze(bundled.example("burlap"), method="sampled")
    assert all(c.spectrum is not None for c in d.channels)
    assert any(c.cosines for c in d.channels)
    return d


@functools.cache
def widest_tables() -> Descriptor:
    """:func:`sampled_burlap` with every channel's table replaced by a random one of
    ``MAX_SIDE`` (8320 bins, all drawn), bandwidth 0.02 cycles per pixel."""
    d = sampled_burlap()
    rng = np.random.default_rng(5)
    chans = []
    for ch in d.channels:
        p = rng.random(half_plane_shape(MAX_SIDE)) ** 3
        t = SpectralTable.from_probabilities(p, ch.spectrum.weight, 0.02, 8, 0.5)
        chans.append(Channel(ch.noises, ch.cosines, ch.histogram, t))
    return d.replace(channels=tuple(chans))


def filtered_reference(desc: Descriptor, n: int, offset, zoom: float) -> np.ndarray:
    """``synth --zoom``'s filtered colours (the grid and footprint of
    :func:`~mi_gabor.texture.synthesize`), with the footprint's axes as Dr.Jit arrays, as
    the plugin passes them: ``synthesize`` passes Python floats, which
    ``filtering.covariance`` mis-sums (test_export.py's xfail says so)."""
    import drjit.llvm.ad as m

    rows, cols = np.mgrid[0:n, 0:n].astype(np.float32) + np.float32(0.5)
    z = np.float32(zoom)
    X = [m.Float((cols / z + np.float32(offset[0])).ravel()),
         m.Float((rows / z + np.float32(offset[1])).ravel())]
    axes = [[m.Float(v) for v in axis] for axis in zoom_footprint(zoom)]
    rgb = ProceduralTexture(desc).rgb(X, axes)
    return np.stack([np.asarray(c).reshape(n, n) for c in rgb], axis=-1)
