"""The analysis's parameters, in one validated dataclass."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np

from mi_gabor.errors import MiGaborError

from .ellipse_fit import DEFAULT_MIN_GAIN

#: Analysis methods: the default first.
METHODS = ("spectral", "paper", "sampled")


@dataclass(frozen=True)
class AnalysisOptions:
    """Parameters of :func:`mi_gabor.analysis.analyze`.

    Attributes
    ----------
    levels : int
        Quantization levels q of the spectrum, 1..8.
    max_ellipses_per_area : int
        1 or 2.
    min_gain : float
        ``>= 1``: a second ellipse is kept only if it divides the area's XOR count by this.
    iterations : int
        Most weight-relaxation syntheses, 0..100 (0: keep the energy-based weights).
    seed : int
        The descriptor's seed, also used for the syntheses of the analysis, [0, 2^32).
    impulses_per_cell : int
        Impulse density of every noise, 1..64. 4 (default) costs about half the
        lookup time of 8 at the same spectrum and variance; measured on the bundled
        examples (3 seeds each), the synthesized textures' log-spectrum distance, W1
        and spectrum TV stay within a few percent of 8's, and the noise sum's excess
        kurtosis before H (which H corrects) reaches 0.42 in size where 8 gives 0.21
        (random-sign weights: the kernel before issue 9 had 0.3 at 8 with its
        uniform weights).
    max_noises : int
        Most noises per channel (the strongest are kept), 1..64.
    method : {"spectral", "paper", "sampled"}
        ``"paper"``: the paper's noises (one per quantized area, a residual floor) with
        weights relaxed through the evaluator. ``"spectral"`` (default): the paper's
        ellipses are only proposals; all parameters of all noises are fitted to the whole
        spectrum (:mod:`mi_gabor.analysis.spectral_fit`), starting from one moment
        ellipse per area that the paper's selection keeps (no XOR search).
        ``"sampled"``: one noise per channel whose impulses draw their frequencies from a
        table fitted to the spectrum (:mod:`mi_gabor.analysis.sampled_spectrum`), plus
        the paper's cosines (its density is its own, measured:
        ``sampled_spectrum.IMPULSES``).
    noise_budget : int
        ``"spectral"`` only: most noises over all channels, 0..192; 0 (default) means the
        count of those areas (one noise each, the residual floor included), which the
        paper method's count, up to two ellipses per area, does not go below, plus up to
        as many again that each lower the predicted measured distance, never more in
        all than the paper method's count for the example
        (:func:`mi_gabor.analysis.spectral_fit.fit_channels`' ``extra``); a value > 0
        is a hard cap, with no extra noises.
    lines : bool
        ``"spectral"`` only: add a lines layer (:mod:`mi_gabor.kinds.lines`) to each
        channel where one lowers the structure distance without raising the predicted
        spectrum distances by more than 5 % (:mod:`mi_gabor.analysis.lines_fit`);
        default True.
    """

    levels: int = 3
    max_ellipses_per_area: int = 2
    min_gain: float = DEFAULT_MIN_GAIN
    iterations: int = 6
    seed: int = 0
    impulses_per_cell: int = 4
    max_noises: int = 9
    method: str = "spectral"
    noise_budget: int = 0
    lines: bool = True

    def __post_init__(self) -> None:
        def integer(name: str, lo: int, hi: int) -> None:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
                raise MiGaborError(f"{name} must be an integer in [{lo}, {hi}], got {v!r}.")

        integer("levels", 1, 8)
        integer("max_ellipses_per_area", 1, 2)
        integer("iterations", 0, 100)
        integer("seed", 0, 2**32 - 1)
        integer("impulses_per_cell", 1, 64)
        integer("max_noises", 1, 64)
        integer("noise_budget", 0, 192)
        if self.method not in METHODS:
            raise MiGaborError(
                f"method must be one of {', '.join(METHODS)}, got {self.method!r}."
            )
        if not isinstance(self.lines, bool):
            raise MiGaborError(f"lines must be true or false, got {self.lines!r}.")
        g = self.min_gain
        if isinstance(g, bool) or not isinstance(g, (int, float)) or not (
            math.isfinite(g) and g >= 1.0
        ):
            raise MiGaborError(f"min_gain must be a number >= 1, got {g!r}.")

    def updated(self, **changes: Any) -> AnalysisOptions:
        """A copy with some fields changed (validated); unknown names are an error."""
        known = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise MiGaborError(
                f"unknown analysis option {', '.join(unknown)}; the options are "
                f"{', '.join(sorted(known))}."
            )
        return replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """The fields as a plain dict (for reports)."""
        return asdict(self)
