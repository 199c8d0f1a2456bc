"""Descriptors the export tests share: a sampled-frequency one analysed from a bundled
example (tables, cosines, three channels) and the same with the widest tables the format
allows; a bundled one with lines layers; the filtered reference colours."""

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


@functools.cache
def lines_burlap() -> Descriptor:
    """The bundled burlap with a lines layer on channel 0 (a field of two noises, one with
    a carrier, and a one-sided profile, so that a slope sign or an index off by one
    shows) and another on channel 1 (two layers of the kind in the file)."""
    from dataclasses import replace

    from mi_gabor.descriptor import GaborNoise
    from mi_gabor.kinds.lines import PROFILE_BINS, LinesParams

    d = Descriptor.load(bundled.descriptor("burlap"))
    x = np.linspace(-1.5, 2.5, PROFILE_BINS)
    profile = tuple((np.exp(-((x - 0.3) ** 2) / 0.05) - 0.3 * (x > 1.0)).tolist())
    field = (GaborNoise(1.0, 0.0, 0.0, (1.5, 1.0), 0.7, 0.09, 16),
             GaborNoise(0.6, 0.04, 0.5, (1.0, 1.0), 0.0, 0.05, 8))
    a = LinesParams(0.08, field, (-1.5, 2.5), profile)
    b = LinesParams(0.02, field[:1], (-2.0, 2.0), profile[::-1])
    chans = list(d.channels)
    chans[0] = replace(chans[0], layers=(a,))
    chans[1] = replace(chans[1], layers=(b,))
    return d.replace(channels=tuple(chans)).compact()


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
