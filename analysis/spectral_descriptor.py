"""The ``"spectral"`` method's noises: the paper's ellipses refined on the whole spectrum.

Glue between the per-channel analysis (:mod:`.channel_analysis`, whose ellipses become
proposals) and :func:`.spectral_fit.fit_channels`; see that module for the method.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from scipy import ndimage

from mi_gabor.descriptor import Channel, Descriptor
from mi_gabor.measure import hann_periodogram, symmetrize

from .channel_analysis import ChannelAnalysis
from .options import AnalysisOptions
from .spectral_fit import fit_channels
from .spectral_judge import Judge
from .spectral_model import noise_theta, theta_noise

#: Noises allowed beyond the base budget (one per proposal), as a fraction of it; each
#: must improve the judged distances (:func:`.spectral_fit.fit_channels`' ``extra``).
EXTRA_FRACTION = 1.0


def spectral_descriptor(
    descriptor: Descriptor,
    values: np.ndarray,
    channels: Sequence[ChannelAnalysis],
    options: AnalysisOptions,
    progress: Callable[[float], None] | None = None,
) -> Descriptor:
    """The descriptor with every channel's noises fitted to its whole spectrum.

    Parameters
    ----------
    descriptor : Descriptor
        The paper's noises with their energy-based weights (before any relaxation);
        they are the proposals, strongest first. Cosines, H and colour are kept.
    values : ndarray, shape (H, W, n_channels)
        The decorrelated channels: their Hann-windowed periodograms are the targets. (The
        periodic component's periodogram that the paper's quantization uses puts the
        border jumps' energy on the lowest frequencies, which no texture noise should
        reproduce; a window keeps it out, and the fit models the window's kernel.)
    channels : sequence of ChannelAnalysis
        The per-channel analysis: which channels are skipped, and the cosines' bins,
        left out of the fit.
    options : AnalysisOptions
        ``noise_budget`` (0: the descriptor's own noise count), ``max_noises`` (per
        channel) and ``impulses_per_cell``.

    Returns
    -------
    Descriptor
    """
    powers = [None if ch.skipped else symmetrize(hann_periodogram(values[..., c])[0])
              for c, ch in enumerate(channels)]
    # A cosine's line spreads over the window's 3 x 3 kernel around its bins.
    exclude = [ndimage.binary_dilation(ch.line_mask, np.ones((3, 3), bool))
               if ch.line_mask.any() else None for ch in channels]
    proposals = []
    for ch in descriptor.channels:
        ranked = sorted(ch.noises, key=lambda n: -n.weight)
        proposals.append([(noise_theta(n), n.frequency == 0.0) for n in ranked])
    budget = options.noise_budget or max(1, descriptor.n_noises())
    mixing = descriptor.color.matrix()
    judge = Judge(values, mixing, [ch.cosines for ch in descriptor.channels],
                  gray=descriptor.example.channels == 1)
    extra = round(EXTRA_FRACTION * budget) if not options.noise_budget else 0
    fits = fit_channels(powers, proposals, budget, mixing=mixing,
                        exclude=exclude, max_per_channel=options.max_noises,
                        progress=progress, judge=judge, extra=extra,
                        cap=lambda: _paper_count(values, channels, options))
    return descriptor.replace(channels=tuple(
        Channel(
            () if fit is None else tuple(
                theta_noise(t, options.impulses_per_cell) for t in fit.thetas
            ),
            ch.cosines,
            ch.histogram,
        )
        for ch, fit in zip(descriptor.channels, fits)
    ))


def _paper_count(values: np.ndarray, channels: Sequence[ChannelAnalysis],
                 options: AnalysisOptions) -> int:
    """How many noises the paper method (``method="paper"``: the XOR search, up to
    ``max_ellipses_per_area`` ellipses per area) gives this example: the cost per
    lookup that the extra noises may not exceed."""
    from .channel_analysis import analyze_channel
    from .ellipse_fit import fit_ellipses
    from .stages import StageClock

    clock = StageClock({}, None)
    n = values.shape[2]
    return sum(
        0 if ch.skipped else len(analyze_channel(
            values[..., c], levels=options.levels,
            max_ellipses=options.max_ellipses_per_area, min_gain=options.min_gain,
            max_noises=options.max_noises, clock=clock, which=(c, n),
            fitter=fit_ellipses).blobs)
        for c, ch in enumerate(channels))
