"""Example image -> :class:`~mi_gabor.descriptor.Descriptor`: the whole of section 3.

Stages, each in its own module:

1. ``color_pca``: decorrelated channels;
2. ``power_spectrum`` (on :func:`mi_gabor.measure.periodogram`): the periodogram of the
   periodic component, per channel, and its smoothing;
3. ``cosine_waves``: one-bin peaks become cosines and leave the spectrum;
4. ``quantize``: q nested levels of log power, their connected areas;
5. ``ellipse_fit`` and ``blob_selection``: one or two ellipses per area, minimising the
   XOR count (``method="paper"``; the spectral method takes each area's moment ellipse,
   without the search), for the areas that stand for a spectral feature;
   ``residual_floor``: one more noise for the energy outside every ellipse
   (``channel_analysis`` chains 2-5);
6. ``ellipse_to_gabor``: area ellipse -> one-sigma blob -> Gabor noise;
7. ``energy_weights`` then ``weight_relaxation``: weights from the energy under each
   ellipse, refined through the evaluator (``method="paper"``); or, by default,
   ``spectral_descriptor``: the ellipses become proposals and every parameter of every
   noise is fitted to the whole spectrum (``spectral_fit``);
8. ``histogram_map``: H per channel from a synthesis through the evaluator.

``method="sampled"`` keeps 1, 3 (the cosines) and 8 and replaces the rest by
``sampled_spectrum``: one sampled-frequency noise per channel, fitted to the Welch
spectrum of what the cosines leave.

This module only orchestrates them; the parameters are one
:class:`~mi_gabor.analysis.options.AnalysisOptions`.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from mi_gabor.descriptor import Channel, Descriptor, ExampleInfo, HistogramMap
from mi_gabor.errors import MiGaborError
from mi_gabor.texture import synthesize

from .channel_analysis import ChannelAnalysis, analyze_channel
from .color_pca import ColorPCA, decorrelate
from .ellipse_fit import fit_ellipses, moment_ellipse
from .ellipse_to_gabor import to_frequency, to_noise
from .energy_weights import initial_weights
from .example_input import load_example
from .histogram_map import histogram_map
from .options import AnalysisOptions
from .power_spectrum import DEFAULT_SMOOTHING
from .spectral_descriptor import spectral_descriptor
from .stages import StageClock
from .weight_relaxation import RelaxationResult, relax_weights

#: Synthesis used by the relaxation and H covers this many examples per side.
TILES = 2
#: The samples of H's synthesis are spread over this many examples per side.
HISTOGRAM_SPAN = 8


@dataclass
class AnalysisResult:
    """The descriptor with the intermediate results and timings of its analysis.

    Attributes
    ----------
    descriptor : Descriptor
    image : ndarray, shape (H, W) or (H, W, 3)
        The example as analysed, [0, 1].
    pca : ColorPCA
    channels : list of ChannelAnalysis
    relaxation : RelaxationResult
    timings : dict of str to float
        Seconds per stage (keys of :data:`STAGES`) and ``"total"``.
    parameters : dict
        The arguments of the analysis.
    source : str
        File name or ``"image array"``.
    """

    descriptor: Descriptor
    image: np.ndarray
    pca: ColorPCA
    channels: list[ChannelAnalysis]
    relaxation: RelaxationResult
    timings: dict[str, float] = field(default_factory=dict)
    parameters: dict[str, Any] = field(default_factory=dict)
    source: str = ""


def analyze(
    image_or_path: np.ndarray | str | os.PathLike,
    options: AnalysisOptions | None = None,
    *,
    name: str | None = None,
    progress: Callable[[str, float], None] | None = None,
    **changes: Any,
) -> Descriptor:
    """Descriptor of an example texture (Gilet & Dischler 2010, section 3).

    Same parameters as :func:`analyze_with_details`, which also returns the intermediate
    results and timings.

    Returns
    -------
    Descriptor
    """
    return analyze_with_details(
        image_or_path, options, name=name, progress=progress, **changes
    ).descriptor


def analyze_with_details(
    image_or_path: np.ndarray | str | os.PathLike,
    options: AnalysisOptions | None = None,
    *,
    name: str | None = None,
    progress: Callable[[str, float], None] | None = None,
    **changes: Any,
) -> AnalysisResult:
    """Analyse an example and keep every intermediate result.

    Parameters
    ----------
    image_or_path : ndarray or path-like
        An image file (PNG, JPEG, TIFF), or an array of shape (H, W) or (H, W, 3) with
        values in [0, 1] (uint8 and uint16 arrays are scaled); at least 16 x 16 pixels.
    options : AnalysisOptions, optional
        The analysis's parameters (default: ``AnalysisOptions()``).
    name : str, optional
        Stored in the descriptor; default the file's stem, or "" for an array.
    progress : callable, optional
        ``progress(stage, fraction)`` with fraction of the whole analysis in [0, 1].
    **changes
        Fields of :class:`AnalysisOptions` to change, e.g. ``iterations=0``.

    Returns
    -------
    AnalysisResult

    Raises
    ------
    MiGaborError
        Unreadable or non-image file, wrong array, too small or constant image, bad
        option.
    """
    opts = (options or AnalysisOptions()).updated(**changes) if changes else (
        options or AnalysisOptions()
    )
    timings: dict[str, float] = {}
    start = time.perf_counter()
    image, source, stem = load_example(image_or_path)
    if name is None:
        name = stem
    # One rule for gray and colour: an image of one colour has no spectrum to fit.
    if float(np.ptp(image.reshape(-1, 1 if image.ndim == 2 else 3), axis=0).max()) == 0.0:
        raise MiGaborError(f"{source}: the image is constant (one colour), it has no "
                           "spectrum to fit.")
    clock = StageClock(timings, progress)

    clock.begin("colour PCA")
    pca = decorrelate(image)
    clock.end(1.0)

    h, w = image.shape[:2]
    n_ch = pca.channels.shape[2]
    chans: list[ChannelAnalysis] = []
    for c in range(n_ch if opts.method != "sampled" else 0):
        chans.append(
            analyze_channel(
                pca.channels[..., c], levels=opts.levels,
                max_ellipses=opts.max_ellipses_per_area, min_gain=opts.min_gain,
                max_noises=opts.max_noises, clock=clock, which=(c, n_ch),
                # The spectral fit refits every noise: the ellipses are only its starts,
                # and their moments are as good a start as the XOR search's result.
                fitter=fit_ellipses if opts.method == "paper" else moment_ellipse,
            )
        )

    clock.begin("ellipse to Gabor")
    noises = []
    for ch in chans:
        noises.append([to_noise(to_frequency(b.sigma, (h, w)), 1.0, opts.impulses_per_cell)
                       for b in ch.blobs])
    initial = [initial_weights(ch.blobs, ch.cleaned, ch.floor) for ch in chans]
    channels0 = tuple(
        Channel(tuple(_with_weight(n, wt) for n, wt in zip(ns, ws)), tuple(ch.cosines),
                HistogramMap.identity())
        for ns, ws, ch in zip(noises, initial, chans)
    )
    example = ExampleInfo(width=w, height=h, channels=1 if image.ndim == 2 else 3, name=name)
    desc = Descriptor(example, pca.transform, channels0, seed=int(opts.seed))
    clock.end(1.0)

    if opts.method == "sampled":  # one sampled-frequency noise per channel, no ellipses
        from .sampled_spectrum import sampled_channels

        chans, parts = sampled_channels(pca.channels, opts, clock)
        desc = desc.replace(channels=tuple(parts))
        relaxation = RelaxationResult([np.zeros(0) for _ in parts], [np.zeros(0) for _ in parts],
                                      [np.zeros(0) for _ in parts], [])
    elif opts.method == "paper":
        clock.begin("weight relaxation")
        masks = [ch.masks for ch in chans]
        relaxation = relax_weights(
            desc, masks, [ch.cleaned for ch in chans], tiles=TILES,
            iterations=opts.iterations, progress=clock.sub,
        )
        desc = desc.replace(
            channels=tuple(
                Channel(tuple(_with_weight(n, wt) for n, wt in zip(c.noises, ws)), c.cosines,
                        c.histogram)
                for c, ws in zip(desc.channels, relaxation.weights)
            )
        )
        clock.end(1.0)
    else:
        clock.begin("spectral fit")
        desc = spectral_descriptor(desc, pca.channels, chans, opts,
                                   progress=lambda f: clock.sub("", f))
        if opts.lines:
            from .lines_fit import fit_lines

            desc = fit_lines(desc, pca.channels)
        relaxation = RelaxationResult(
            [np.array([n.weight for n in c.noises]) for c in desc.channels],
            [np.zeros(0) for _ in desc.channels], [np.zeros(0) for _ in desc.channels], [],
        )
        clock.end(1.0)

    clock.begin("histogram map")
    # H needs the noise sum's stationary distribution, not the values of one small
    # window: a low-frequency noise wanders over a few examples' width. The samples are
    # spread over HISTOGRAM_SPAN x HISTOGRAM_SPAN examples (zoom < 1) at the cost of a
    # TILES x TILES synthesis.
    zoom = TILES / HISTOGRAM_SPAN
    noise = synthesize(desc, TILES * w, TILES * h, stage="noise", zoom=zoom)
    hists = [histogram_map(noise[..., c], pca.channels[..., c]) for c in range(n_ch)]
    desc = desc.replace(channels=tuple(replace(c, histogram=hm)
                                       for c, hm in zip(desc.channels, hists)))
    clock.end(1.0)
    timings["total"] = time.perf_counter() - start

    result = AnalysisResult(
        descriptor=desc,
        image=image,
        pca=pca,
        channels=chans,
        relaxation=relaxation,
        timings=timings,
        parameters={
            **opts.as_dict(),
            "smoothing_bins": DEFAULT_SMOOTHING,
            "tiles": TILES,
            "histogram_span": HISTOGRAM_SPAN,
        },
        source=source,
    )
    return result


def _with_weight(noise, weight: float):
    return replace(noise, weight=float(max(weight, 0.0)))
