"""Fit every noise parameter of every channel to the example's whole spectrum.

The paper's analysis (``method="paper"``) finds one ellipse per quantized area of the
spectrum and leaves what lies outside the areas to the blobs' Gaussian tails or to one
isotropic residual floor. Measured on the bundled examples this loses the broadband,
elongated and high-frequency energy that makes lines and sharpness. This module instead
fits the closed-form spectrum of the descriptor (:mod:`.spectral_model`) to the whole
periodogram, all parameters of all noises jointly (weights, centres, radii, angles).

Loss
----
The Whittle negative log-likelihood of the raw periodogram ``P`` (cosine lines removed)
under the model spectrum ``M``:

    L = mean_f [ log(M(f) + eps) + (P(f) + eps) / (M(f) + eps) ],

the exact likelihood of a Gaussian stationary field's periodogram bins, which are
independent exponential variables of mean ``M``. It needs no smoothing of the spectrum
(the smoothing that the paper's quantization needs widens every blob and, being undone
only approximately, blurs the texture), weights every frequency by its relative error
(like the log-spectrum distance the results are judged by) and is minimised by
L-BFGS-B (:mod:`.lbfgsb`, whose iterates are the same on every CPU, as is all the
arithmetic here: :mod:`.reproducible`) with the analytic gradient of
:class:`.spectral_model.SpectralGrid`. ``eps`` is
``1e-3`` of the channel's mean power, the floor of the log-spectrum distance: dips
deeper than that are not chased.

Which noises, how many
----------------------
Noises are added one at a time, greedily, to the channel where the expected gain is
largest (its variance share times its log-spectrum error), each time refitting that
channel's noises jointly. A new noise is the next of the areas' moment ellipses of that
channel (they find the elongated peaks), or, when they are used up or do not help, a
small blob at the largest smoothed log residual (it grows, turns and moves in the fit:
high-frequency and broadband parts get oriented components instead of an isotropic
floor). A channel stops when a noise improves its error by less than ``min_gain``;
everything stops at the budget, which by default is the number of proposals (one per
area that the paper's selection keeps, and its residual floor), so the cost per lookup is
not above the paper method's (which fits up to two ellipses per area). Noises left with
under ``MIN_SHARE`` of their channel's variance are dropped.

Judged by what is measured
--------------------------
With a :class:`.spectral_judge.Judge` (the spectral method always passes one), two steps
look at the distances a synthesis is judged by instead of the Whittle loss: the RGB Welch
spectra's log-spectrum distance and TV, predicted in closed form *after H* (H spreads a
channel's energy to the self-convolutions of its spectrum; ignoring it, a fit closer
before H measured farther after it on half the textures tried).

- **Error-driven budget.** Beyond the base budget, up to ``extra`` more noises, each
  kept only if it also lowers the predicted log distance by ``JUDGE_GAIN`` without
  raising the predicted TV; the first that does not ends the extension.
- **Judged polish.** After the Whittle fit, all noises of all channels are refined
  jointly (``JUDGED_ITERATIONS`` of L-BFGS-B, analytic gradient through H) on the
  predicted log distance plus ``JUDGED_TV_WEIGHT`` times the predicted TV, and kept if the
  log distance drops without the TV rising by more than ``POLISH_TV_SLACK``. It replaces
  the Whittle fit's fine-grid polish and half its final iterations (the analysis's time
  stays within its target).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from . import reproducible as rp
from .lbfgsb import minimize
from .power_spectrum import smooth
from .spectral_judge import Judge
from .spectral_model import HANN_WIDENING, N_PARAMS, SpectralGrid, pool

#: Floor added to the spectra in the loss, relative to the channel's mean power (the
#: log-spectrum distance's floor).
EPS = 1e-3
#: Smallest relative decrease of a channel's log-spectrum error that a new noise must bring.
MIN_GAIN = 0.03
#: A noise beyond the base budget must lower the predicted RGB log-spectrum distance
#: (:mod:`.spectral_judge`) by this fraction, and may raise the predicted TV by at most
#: ``JUDGE_TV_SLACK`` (relative).
JUDGE_GAIN = 0.03
JUDGE_TV_SLACK = 0.0
#: L-BFGS iterations of the final joint polish on the judge's predicted distance, H
#: included (0: none); it is kept if the predicted TV rises by at most POLISH_TV_SLACK.
JUDGED_ITERATIONS = 12
POLISH_TV_SLACK = 0.05
#: Weight of the predicted TV beside the log distance in the polish's loss.
JUDGED_TV_WEIGHT = 1.0
#: Noises holding less than this share of their channel's variance are dropped.
MIN_SHARE = 2e-3
#: L-BFGS iterations for a new noise alone, for the joint refinement after each new
#: noise, and for the final joint fit.
NEW_ITERATIONS = 30
GROW_ITERATIONS = 10
FINAL_ITERATIONS = 100
#: The same when the judged polish follows (which takes the time of the other half).
FINAL_ITERATIONS_JUDGED = 50
#: L-BFGS-B stops when an iteration lowers the loss (a sum over the bins) by less than
#: this fraction: 1e-3 of a unit on a 32 x 32 grid, where one example's periodogram
#: moves it by tens of units (its default, 2e-9, spent half the final fit's
#: iterations below that).
FTOL = 1e-7
#: L-BFGS iterations of the final fit's polish on the fine grid.
FINE_ITERATIONS = 15
#: Smoothing (bins) of the spectra that the greedy steps compare (not the fit itself).
ERROR_SMOOTHING = 1.5
#: Examples at least twice this side are fitted on blocks of bins (2 x 2 for 96-143 px).
POOL_SIDE = 48
#: The greedy steps' grid: blocks for this many per side (4 x 4 bins at 128 px).
COARSE_SIDE = 32
#: Starting one-sigma radius of a residual blob, bins.
NEW_RADIUS_BINS = 1.5
#: A residual blob closer than this many blocks (of the greedy grid) to the zero
#: frequency becomes a centred (low-pass) noise.
CENTRED_RADIUS = 1.5
#: A new noise whose lobes overlap this much at 0 (``exp(-c^T C^-1 c / 2)``) is also
#: tried as a centred one.
CENTRE_OVERLAP = 0.3
#: Smallest one-sigma radius, bins.
MIN_RADIUS_BINS = 0.5


@dataclass
class ChannelFit:
    """The fitted noises of one channel.

    Attributes
    ----------
    thetas : ndarray, shape (K, 6)
        Packed parameters (:mod:`.spectral_model`).
    centred : ndarray of bool, shape (K,)
        Noises whose centre is held at the zero frequency (``f = 0``, low-pass kernels).
    error : float
        Mean squared natural-log ratio of the smoothed spectra, example against model.
    history : list of float
        ``error`` after each accepted noise.
    """

    thetas: np.ndarray
    centred: np.ndarray
    error: float = math.inf
    history: list[float] = field(default_factory=list)


class _Level:
    """The target of one channel on one grid of blocks of bins."""

    def __init__(self, full: np.ndarray, smoothed: np.ndarray, p: int, eps: float,
                 exclude: np.ndarray | None):
        h, w = full.shape
        self.pool = p
        self.grid = SpectralGrid((h, w), pool=p, widening=HANN_WIDENING)
        # The zero frequency is empty (the mean is removed) and the mean is not texture:
        # its bin (its block) does not count.
        weight = np.ones((h, w))
        weight[h // 2, w // 2] = 0.0
        if exclude is not None:
            weight[exclude] = 0.0
        weight = pool(weight, p) == 1.0
        self.bins = float(weight.sum())
        self.kept = weight  # the bins that count, each with the weight 1 / bins
        self.weight = weight / self.bins
        self.target = pool(full, p) + eps
        # Where this channel makes the colour's spectrum (set by fit_channels).
        self.share = self.weight
        self.smoothed_log = rp.log(pool(smoothed, p) + eps)
        self.smoothing = ERROR_SMOOTHING / p


class _Channel:
    """One channel's target and fitting state.

    The greedy steps (many short fits) run on a coarse grid of ``COARSE_SIDE`` blocks
    per side, the final joint fit on the fine one (``POOL_SIDE``)."""

    def __init__(self, power: np.ndarray, proposals: list[tuple[np.ndarray, bool]],
                 exclude: np.ndarray | None = None):
        full = np.asarray(power, dtype=float)
        h, w = full.shape
        self.fine_shape = (h, w)
        self.variance = float(full.mean())
        self.eps = EPS * self.variance + 1e-30
        smoothed = smooth(full, ERROR_SMOOTHING)
        # A large example is fitted on blocks of bins (see SpectralGrid's pool).
        p = max(1, min(h, w) // POOL_SIDE)
        self.fine = _Level(full, smoothed, p, self.eps, exclude)
        pc = max(p, min(h, w) // COARSE_SIDE)
        self.coarse = self.fine if pc == p else _Level(full, smoothed, pc, self.eps, exclude)
        self.proposals = list(proposals)
        self.fit = ChannelFit(np.zeros((0, N_PARAMS)), np.zeros(0, bool))
        self.saturated = False
        lo = math.log(MIN_RADIUS_BINS / max(h, w))
        logv = math.log(max(self.variance, 1e-30))
        self.bounds_one = [(logv - 20.0, logv + 2.0), (-0.5, 0.5), (-0.5, 0.5),
                           (lo, math.log(0.5)), (lo, math.log(0.5)), (None, None)]
        self.scale_one = np.array([1.0, 1.0 / w, 1.0 / h, 1.0, 1.0, 1.0])

    # -------------------------------------------------------------- loss

    def _loss(self, y, free, full, n, base, lv, scale):
        full = full.copy()
        full[free] = y * scale
        thetas = full.reshape(n, N_PARAMS)
        model, cache = lv.grid.spectrum(thetas)
        m = model + base
        ratio = lv.target / m
        loss = float(rp.sum_log(m[lv.kept]) / lv.bins + np.sum(lv.weight * ratio))
        dm = lv.weight * (1.0 - ratio) / m
        grad = lv.grid.gradient(cache, dm).ravel()
        # The sum over the bins, not their mean: the likelihood's own scale, on which
        # L-BFGS-B's tolerances are meaningful.
        return loss * lv.bins, grad[free] * scale * lv.bins

    def optimise(self, thetas: np.ndarray, centred: np.ndarray, iterations: int,
                 fixed: np.ndarray | None = None, lv: _Level | None = None) -> np.ndarray:
        """L-BFGS-B on the Whittle loss (on the coarse grid unless ``lv`` says);
        ``fixed`` noises (packed) add their spectrum but keep their parameters (a cheap
        step: only ``thetas`` are evaluated)."""
        lv = lv or self.coarse
        n = len(thetas)
        free = np.ones((n, N_PARAMS), bool)
        free[centred, 1:3] = False
        free = free.ravel()
        full = np.asarray(thetas, dtype=float).ravel()
        base = np.full(lv.grid.shape, self.eps)
        if fixed is not None and len(fixed):
            base += lv.grid.spectrum(fixed)[0]
        # Centres in bins, not cycles per pixel: all parameters then move the loss on
        # one scale (a step of 1e-3 cycles was a step of 1 in log variance), which
        # L-BFGS-B needs to converge in few iterations.
        scale = np.tile(self.scale_one, n)[free]
        bounds = [(None if lo is None else lo / sc, None if hi is None else hi / sc)
                  for (lo, hi), sc in zip((b for b, f in zip(self.bounds_one * n, free) if f),
                                          scale)]
        res = minimize(lambda y: self._loss(y, free, full, n, base, lv, scale),
                       full[free] / scale, bounds, maxiter=iterations, ftol=FTOL)
        out = full.copy()
        out[free] = res.x * scale
        self.last_loss = float(res.fun) / lv.bins
        return out.reshape(n, N_PARAMS)

    def loss(self, thetas: np.ndarray, lv: _Level) -> float:
        """The Whittle loss of packed noises (per bin, as ``last_loss``)."""
        m = lv.grid.spectrum(thetas)[0] + self.eps
        return float(rp.sum_log(m[lv.kept]) / lv.bins + np.sum(lv.weight * (lv.target / m)))

    def error(self, thetas: np.ndarray, lv: _Level | None = None) -> float:
        lv = lv or self.coarse
        model = lv.grid.spectrum(thetas)[0]
        r = lv.smoothed_log - rp.log(smooth(model, lv.smoothing) + self.eps)
        return float(np.sum(lv.share * r * r))

    # -------------------------------------------------------------- proposals

    def residual_proposal(self) -> tuple[np.ndarray, bool]:
        """A small blob at the largest smoothed log residual of the current fit."""
        h, w = self.fine_shape
        lv = self.coarse
        model = smooth(lv.grid.spectrum(self.fit.thetas)[0], lv.smoothing)
        resid = smooth(lv.smoothed_log - rp.log(model + self.eps), 1.0 / lv.pool)
        resid[lv.weight == 0] = -np.inf
        i, j = np.unravel_index(int(np.argmax(resid)), resid.shape)
        cx, cy = lv.grid.fx[j], lv.grid.fy[i]
        # Next to the zero frequency (within a block and a half): a low-pass kernel.
        centred = math.hypot(cx * w, cy * h) < CENTRED_RADIUS * lv.pool
        if centred:
            cx = cy = 0.0
        s0 = NEW_RADIUS_BINS / max(h, w)
        deficit = max(math.exp(lv.smoothed_log[i, j]) - model[i, j], self.eps)
        v = deficit * 2.0 * math.pi * s0 * s0 * (1.0 if centred else 2.0)
        return np.array([math.log(v), cx, cy, math.log(s0), math.log(s0), 0.0]), centred

    def centre_drifted(self, thetas: np.ndarray, centred: np.ndarray, iterations: int,
                       lv: _Level | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Noises whose two lobes have met at the zero frequency, made centred where
        that fits better.

        Such a noise drifted there to cover a low-pass part of the spectrum, which a
        centred kernel describes (two overlapping lobes are not that shape, and the fit
        cannot pull them apart again): each is refitted jointly as a centred one, and
        the alternative stays if its loss is lower.
        """
        lv = lv or self.coarse
        loss = self.loss(thetas, lv)
        for k in range(len(thetas)):
            if centred[k] or _overlap(thetas[k]) <= CENTRE_OVERLAP:
                continue
            alt, cen = thetas.copy(), centred.copy()
            alt[k, 1:3] = 0.0
            cen[k] = True
            alt = self.optimise(alt, cen, iterations, lv=lv)
            if self.last_loss < loss:
                thetas, centred, loss = alt, cen, self.last_loss
        return thetas, centred

    def try_add(self, proposal: tuple[np.ndarray, bool]) -> tuple[ChannelFit, float]:
        """The fit with one more noise: the new one fitted alone over the others' spectrum,
        then a short joint refinement."""
        theta, centred = proposal
        new = self.optimise(theta[None], np.array([centred]), NEW_ITERATIONS,
                            fixed=self.fit.thetas)
        thetas = np.vstack([self.fit.thetas, new])
        cen = np.append(self.fit.centred, centred)
        thetas = self.optimise(thetas, cen, GROW_ITERATIONS)
        thetas, cen = self.centre_drifted(thetas, cen, GROW_ITERATIONS)
        err = self.error(thetas)
        return ChannelFit(thetas, cen, err, [*self.fit.history, err]), err


def _extend(chans, active, judge, extra, min_gain, max_per_channel, room=None) -> int:
    """Noises beyond the base budget, each kept only if the judged distances improve.

    The channel with the largest error tries its remaining proposals in turn (one fit
    each), then a residual blob;
    the new fit is kept when it passes ``min_gain`` on the channel's own error and the
    judge's predicted RGB log-spectrum distance drops by ``JUDGE_GAIN`` with the TV up
    by at most ``JUDGE_TV_SLACK``. A channel that fails stops growing. Returns the
    number of noises added."""
    spectra = [judge.channel_spectrum_h(c.fit.thetas, k) if c is not None and c in active
               else None for k, c in enumerate(chans)]
    log_d, tv = judge.distances(spectra)
    open_ = [c for c in active if len(c.fit.thetas) < max_per_channel]
    added = 0
    while added < extra and open_:
        c = max(open_, key=lambda ch: ch.fit.error)
        k = chans.index(c)
        accepted = False
        while not accepted:
            prop = c.proposals.pop(0) if c.proposals else None
            fit, err = c.try_add(prop if prop is not None else c.residual_proposal())
            if err < c.fit.error * (1.0 - min_gain):
                trial = list(spectra)
                trial[k] = judge.channel_spectrum_h(fit.thetas, k)
                new_log, new_tv = judge.distances(trial)
                if (new_log < log_d * (1.0 - JUDGE_GAIN)
                        and new_tv <= tv * (1.0 + JUDGE_TV_SLACK)):
                    if room is not None:  # asked once, when it first matters
                        extra, room = min(extra, room()), None
                        if added >= extra:
                            return added
                    c.fit, spectra, log_d, tv = fit, trial, new_log, new_tv
                    accepted = True
            if prop is None:
                break
        if accepted:
            added += 1
            if len(c.fit.thetas) >= max_per_channel:
                open_.remove(c)
        else:
            # One failed try ends the extension: each costs a fit, and the channel with
            # the largest error failing says the others will not gain more.
            break
    return added


def _judged_polish(chans, final, judge, iterations):
    """All channels' noises refined jointly on the judge's predicted log-spectrum
    distance (the RGB Welch spectra the synthesis is measured by), from the Whittle fit.

    Kept only where it lowers that distance; bounds and scales are the fit's."""
    idx = [k for k, f in enumerate(final) if f is not None]
    if not idx:
        return final
    frees, fulls, scales, bounds = [], [], [], []
    for k in idx:
        c, (thetas, centred) = chans[k], final[k]
        n = len(thetas)
        free = np.ones((n, N_PARAMS), bool)
        free[centred, 1:3] = False
        free = free.ravel()
        sc = np.tile(c.scale_one, n)[free]
        frees.append(free)
        fulls.append(np.asarray(thetas, float).ravel())
        scales.append(sc)
        bounds += [(None if lo is None else lo / s, None if hi is None else hi / s)
                   for (lo, hi), s in zip((b for b, f in zip(c.bounds_one * n, free) if f), sc)]
    sizes = np.cumsum([0] + [int(f.sum()) for f in frees])

    def unpack(y):
        thetas = []
        for i in range(len(idx)):
            full = fulls[i].copy()
            full[frees[i]] = y[sizes[i]:sizes[i + 1]] * scales[i]
            thetas.append(full.reshape(-1, N_PARAMS))
        return thetas

    def loss(y):
        th = unpack(y)
        all_th = [np.zeros((0, N_PARAMS))] * len(final)
        for i, k in enumerate(idx):
            all_th[k] = th[i]
        value, grads = judge.loss_h(all_th, JUDGED_TV_WEIGHT)
        g = np.concatenate([grads[k].ravel()[frees[i]] * scales[i] for i, k in enumerate(idx)])
        return value, g

    y0 = np.concatenate([f[fr] / s for f, fr, s in zip(fulls, frees, scales)])
    start = loss(y0)[0]
    res = minimize(loss, y0, bounds, maxiter=iterations)
    if not res.fun < start:
        return final
    before = [np.zeros((0, N_PARAMS))] * len(final)
    after = list(before)
    for k, th in zip(idx, unpack(res.x), strict=True):
        before[k], after[k] = final[k][0], th
    (log_a, tv_a), (log_b, tv_b) = judge.judged(after), judge.judged(before)
    # The loss is the log distance alone: a step that buys it with energy at the wrong
    # frequencies (the TV) is not taken.
    if not (log_a < log_b and tv_a <= tv_b * (1.0 + POLISH_TV_SLACK)):
        return final
    out = list(final)
    for k, th in zip(idx, unpack(res.x), strict=True):
        out[k] = (th, final[k][1])
    return out


def _overlap(theta: np.ndarray) -> float:
    """``exp(-c^T C^-1 c / 2)`` of a packed noise: how much its two lobes overlap at 0."""
    _, cx, cy, ls1, ls2, phi = theta
    c, s = math.cos(phi), math.sin(phi)
    w1, w2 = c * cx + s * cy, -s * cx + c * cy
    return math.exp(-0.5 * ((w1 / math.exp(ls1)) ** 2 + (w2 / math.exp(ls2)) ** 2))


def fit_channels(
    powers: Sequence[np.ndarray | None],
    proposals: Sequence[list[tuple[np.ndarray, bool]]],
    budget: int,
    *,
    mixing: np.ndarray | None = None,
    exclude: Sequence[np.ndarray | None] | None = None,
    max_per_channel: int = 64,
    min_gain: float = MIN_GAIN,
    progress: Callable[[float], None] | None = None,
    judge: Judge | None = None,
    extra: int = 0,
    cap: Callable[[], int] | None = None,
) -> list[ChannelFit | None]:
    """Fit noises to every channel's spectrum, sharing one budget of noises.

    Parameters
    ----------
    powers : sequence of ndarray, shape (H, W), or None
        Per channel, the Hann-windowed periodogram
        (:func:`mi_gabor.measure.hann_periodogram`, shifted grid); None for a channel
        that gets no noises.
    proposals : sequence of list of (theta, centred)
        Per channel, starting noises to try first, strongest first (the paper's
        ellipses); may be empty.
    budget : int
        Most noises over all channels, ``>= 1``.
    mixing : ndarray, shape (3, n_channels), optional
        The colour basis (channels -> RGB). A channel's error counts at each frequency in
        proportion to its share of the RGB channels' power there (the images are judged
        in RGB): a faint chroma channel matters where it dominates, e.g. at high
        frequencies, not elsewhere. Default: each channel alone.
    min_gain : float
        A noise must lower its channel's error by this fraction to be kept.
    exclude : sequence of bool ndarray, shape (H, W), or None, optional
        Per channel, bins left out of the fit (the cosine lines).
    max_per_channel : int
        Most noises of one channel.
    progress : callable, optional
        ``progress(fraction)``.
    judge : Judge, optional
        Predicts the distances the synthesis is judged by (:mod:`.spectral_judge`).
    extra : int
        Noises allowed beyond ``budget``, each only if it lowers the judge's predicted
        log-spectrum distance by ``JUDGE_GAIN`` (relative) without raising its TV by
        more than ``JUDGE_TV_SLACK`` (and passes ``min_gain`` on its channel's error).
    cap : callable, optional
        ``cap()`` is the most noises in all that the extra ones may reach (the paper
        method's count, so that the cost per lookup stays at most its); called once,
        when the first extra noise would be kept (it costs an analysis).

    Returns
    -------
    list of ChannelFit or None
    """
    return _fit_channels(powers, proposals, budget, mixing, exclude, max_per_channel,
                         min_gain, progress, judge, extra, cap)


def _fit_channels(powers, proposals, budget, mixing, exclude, max_per_channel, min_gain,
                  progress, judge=None, extra=0, cap=None):
    if exclude is None:
        exclude = [None] * len(powers)
    chans = [None if p is None else _Channel(p, list(q), x)
             for p, q, x in zip(powers, proposals, exclude)]
    active = [c for c in chans if c is not None and c.variance > 0]
    if mixing is not None and len(active) > 1:
        basis = np.asarray(mixing, dtype=float).reshape(3, -1) ** 2
        for level in ("coarse", "fine"):
            lvs = [getattr(c, level) if c is not None else None for c in chans]
            smoothed = [rp.exp(lv.smoothed_log) if lv is not None else None for lv in lvs]
            rgb = [sum(basis[r, k] * s for k, s in enumerate(smoothed) if s is not None)
                   for r in range(3)]
            for k, c in enumerate(chans):
                if c is not None and c in active:
                    share = np.mean([basis[r, k] * smoothed[k] / np.maximum(rgb[r], 1e-300)
                                     for r in range(3)], axis=0)
                    lvs[k].share = lvs[k].weight * share
    used = 0
    # Every channel first gets one noise (its strongest proposal, or a residual blob).
    for c in active:
        if used >= budget:
            c.saturated = True
            continue
        prop = c.proposals.pop(0) if c.proposals else c.residual_proposal()
        c.fit, _ = c.try_add(prop)
        used += 1
    while used < budget:
        open_ = [c for c in active
                 if not c.saturated and len(c.fit.thetas) < max_per_channel]
        if not open_:
            break
        c = max(open_, key=lambda ch: ch.fit.error)
        accepted = False
        while c.proposals and not accepted:
            fit, err = c.try_add(c.proposals.pop(0))
            accepted = err < c.fit.error * (1.0 - min_gain)
            if accepted:
                c.fit = fit
        if not accepted:
            fit, err = c.try_add(c.residual_proposal())
            accepted = err < c.fit.error * (1.0 - min_gain)
            if accepted:
                c.fit = fit
            else:
                c.saturated = True
        if accepted:
            used += 1
        if progress is not None:
            progress(min(1.0, used / budget))
    if judge is not None and extra > 0:
        used += _extend(chans, active, judge, budget + extra - used, min_gain,
                        max_per_channel, None if cap is None else (lambda: cap() - used))
    final = []
    for c in chans:
        if c is None or not len(c.fit.thetas):
            final.append(None)
            continue
        # Converged on the coarse grid (cheap), polished on the fine one (where a
        # narrow peak's width is resolved).
        thetas = c.optimise(c.fit.thetas, c.fit.centred,
                            FINAL_ITERATIONS if judge is None else FINAL_ITERATIONS_JUDGED)
        thetas, centred = c.centre_drifted(thetas, c.fit.centred, GROW_ITERATIONS)
        # (With a judge, its polish on the metric's own grid replaces the fine one.)
        if c.fine is not c.coarse and judge is None:
            thetas = c.optimise(thetas, centred, FINE_ITERATIONS, lv=c.fine)
        final.append((thetas, centred))
    if judge is not None and JUDGED_ITERATIONS > 0:
        final = _judged_polish(chans, final, judge, JUDGED_ITERATIONS)
    out: list[ChannelFit | None] = []
    for c, fc in zip(chans, final):
        if fc is None:
            out.append(None)
            continue
        thetas, centred = fc
        keep = rp.exp(thetas[:, 0]) >= MIN_SHARE * c.variance
        if not keep.any():
            keep[np.argmax(thetas[:, 0])] = True
        thetas, centred = thetas[keep], centred[keep]
        out.append(ChannelFit(thetas, centred, c.error(thetas, c.fine), c.fit.history))
    return out
