"""The lines kind's fit (:mod:`mi_gabor.kinds.lines`): per channel, a spiky profile of
a smooth field taken from the example's low frequencies, kept only where it helps.

After the spectral fit (:mod:`.spectral_descriptor`), a channel's noises have the
example's spectrum. A lines layer ``w (P(g) - E[P])`` takes part of it: its field ``g``
is the channel's model spectrum through a Gaussian low-pass of cut ``fc`` (each noise's
lobe times the low-pass is again a Gaussian lobe, :func:`lowpass_lobes`; the strongest
make the field's one centred noise, :func:`field_noises`), its profile a narrow ridge
``+-exp(-g^2 / 2 eps^2)`` (thin bright or dark lines along the level set ``g = 0``), its
weight a share of the channel's variance. Per proposal (:class:`ChannelLines`):

- in closed form, its spectrum (Mehler's series, :mod:`.lines_model`, tabulated over
  the field's correlation) and the channel's noises' weights refitted to what it
  leaves of the model spectrum (non-negative least squares on the relative spectrum,
  :func:`refit_weights`), and the RGB Welch distances a synthesis will be judged by
  (:class:`.spectral_judge.Judge`);
- on the evaluator's syntheses of the channel at the example's size (seeds ``SEEDS``),
  each mapped onto the example channel's values rank for rank as H will do: the
  structure distance (:func:`mi_gabor.measure.structure_distance`) to the example
  channel, and H's effect on the spectrum (:func:`_synthesis`' gain: H compresses the
  lines' tails, which took 0.171 -> 0.238 of marble's measured log-spectrum distance
  where the judge without it predicted no change), which the judged distances then
  include.

:func:`fit_channel` tries few proposals (each synthesis costs what the closed form of
all of them does) and keeps one only where its structure distance is ``MIN_GAIN``
below the channel's without lines and, its noises refitted with every parameter
(:func:`refit_noises`), its judged distances are within ``SPECTRUM_SLACK`` of the
channel's without lines.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from mi_gabor.descriptor import (
    Channel,
    ColorTransform,
    Descriptor,
    ExampleInfo,
    GaborNoise,
    HistogramMap,
)
from mi_gabor.kinds.lines import (
    PROFILE_BINS,
    LinesParams,
    hermite_series,
    profile_covariance,
)
from mi_gabor.measure import band_statistics, structure_distance, welch_spectrum

from . import lbfgsb
from . import reproducible as rp
from .lines_model import field_thetas
from .spectral_judge import Judge
from .spectral_model import N_PARAMS, SpectralGrid, noise_theta, theta_noise

#: Low-pass cuts of the field, cycles per pixel (standard deviation of the Gaussian).
CUTS = (0.03, 0.06, 0.12)
#: Ridge widths (standard deviations in units of the field's).
WIDTHS = (0.1, 0.25)
#: Shares of the channel's variance the layer takes.
SHARES = (0.25, 0.5)
#: The coarse pass's width and share.
COARSE = (0.25, 0.5)
#: Impulses per cell of the field's noises (the model assumes a Gaussian field: 16 keeps
#: the spectrum within ~10 % of it, 4 within ~20 %).
FIELD_IMPULSES = 16
#: The share of the strongest low-passed lobe's variance another needs to shape the
#: field.
SECOND_LOBE = 0.25
#: A proposal may raise the predicted log-spectrum distance or TV by this fraction.
SPECTRUM_SLACK = 0.05
#: A proposal is kept if it lowers the channel's structure distance by this fraction.
MIN_GAIN = 0.05
#: L-BFGS iterations of the noises' refit under a lines layer, and its grid's blocks
#: per side.
REFIT_ITERATIONS = 25
REFIT_SIDE = 32
#: The ridge width of every proposal (standard deviations of the unit field).
WIDTH = 0.25
#: Proposals whose judged distances are within this (relative) beyond SPECTRUM_SLACK
#: are synthesized (the refit of step 3 recovers part of it).
SCREEN_SLACK = 0.05
#: Proposals refitted at most.
REFITS = 2
#: Nodes of the tabulated profile covariance over each half of [-1, 1].
RHO_NODES = 1025
#: Smallest side of the screening syntheses, pixels.
SCREEN_SIDE = 128
#: Seeds of the screening syntheses.
SEEDS = (0, 1)
#: Smoothing (bins of the judge's crop grid) of the spectra whose ratio is H's gain.
GAIN_SMOOTHING = 1.5


@dataclass(frozen=True)
class Proposal:
    """One candidate layer of a channel, and what it was judged by.

    Attributes
    ----------
    params : LinesParams
        The layer (as stored).
    noises : tuple of GaborNoise
        The channel's noises, made room for it.
    cut, share : float
        The field's low-pass cut and the layer's share of the channel's variance.
    lines_ex, lines_crop : ndarray
        The layer's expected spectrum on the example's grid (shifted) and its Welch
        spectrum on the judge's crop grid (unshifted).
    noise_crop : ndarray
        The noises' Welch spectrum on the crop grid (unshifted).
    structure : float
        Mean structure distance of its syntheses to the example channel.
    gain : ndarray or None
        H's measured effect on the channel's Welch spectrum (:func:`_gain`).
    judged : tuple of float
        Predicted ``(log-spectrum distance, TV)`` of the RGB spectra, H included
        through ``gain``.
    syntheses : tuple
        ``(seed, (statistics, image, mapped image))`` of its syntheses so far.
    """

    params: LinesParams
    noises: tuple[GaborNoise, ...]
    cut: float
    share: float
    lines_ex: np.ndarray
    lines_crop: np.ndarray
    noise_crop: np.ndarray
    structure: float = math.inf
    gain: np.ndarray | None = None
    judged: tuple[float, float] = (math.inf, math.inf)
    syntheses: tuple = ()


def lowpass_lobes(thetas: np.ndarray, fc: float) -> np.ndarray:
    """Each noise's spectral lobe times ``exp(-|f|^2 / 2 fc^2)``, as packed parameters
    (:mod:`.spectral_model`): the product of two Gaussians, of covariance ``(C^-1 +
    I / fc^2)^-1`` and centre ``C' C^-1 c``, with the variance the low-pass keeps
    (``2 pi fc^2 N(c; 0, C + fc^2 I)`` of it; the lobes' cross term is left out)."""
    out = []
    eye = np.eye(2)
    for logv, cx, cy, ls1, ls2, phi in np.asarray(thetas, dtype=float).reshape(-1, N_PARAMS):
        R = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
        C = rp.matmul(R * np.array([math.exp(2 * ls1), math.exp(2 * ls2)]), R.T)
        c = np.array([cx, cy])
        Ci = rp.inv(C)
        C2 = rp.inv(Ci + eye / fc**2)
        c2 = rp.matmul(rp.matmul(C2, Ci), c)
        S = C + fc**2 * eye
        q = float(rp.matmul(c, rp.matmul(rp.inv(S), c)))
        kept = fc**2 * math.exp(-0.5 * q) / math.sqrt(rp.det(S))
        vals, vecs = rp.eigh(C2)
        angle = math.atan2(vecs[1, 1], vecs[0, 1])
        out.append([logv + math.log(max(kept, 1e-300)), c2[0], c2[1],
                    0.5 * math.log(vals[1]), 0.5 * math.log(vals[0]), angle])
    return np.array(out).reshape(-1, N_PARAMS)


def field_noises(thetas: np.ndarray, fc: float) -> tuple[GaborNoise, ...]:
    """The field of cut ``fc``: one centred (zero-frequency) noise whose spectrum has the
    second moment of the low-passed lobes that hold at least ``SECOND_LOBE`` of the
    strongest one's variance (each lobe pair's ``C' + c' c'^T``, weighted by its
    variance). One noise of one kind (:data:`FIELD_IMPULSES` impulses): 100 impulse-point
    pairs per lookup, and one structure, so the evaluator compiles one kernel for all
    the proposals and the channel without lines (a zero weight)."""
    lobes = lowpass_lobes(thetas, fc)
    top = float(np.max(lobes[:, 0]))
    M = np.zeros((2, 2))
    total = 0.0
    for logv, cx, cy, ls1, ls2, phi in lobes:
        v = math.exp(logv - top)
        if v < SECOND_LOBE:
            continue
        R = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
        C = rp.matmul(R * np.array([math.exp(2 * ls1), math.exp(2 * ls2)]), R.T)
        M = M + v * (C + np.array([[cx * cx, cx * cy], [cx * cy, cy * cy]]))
        total += v
    vals, vecs = rp.eigh(M / total)
    angle = math.atan2(vecs[1, 1], vecs[0, 1])
    theta = [0.0, 0.0, 0.0, 0.5 * math.log(vals[1]), 0.5 * math.log(vals[0]), angle]
    return (theta_noise(theta, FIELD_IMPULSES),)


def ridge(eps: float, sign: float) -> tuple[tuple[float, float], tuple[float, ...]]:
    """``(input_range, profile)`` of ``sign exp(-g^2 / 2 eps^2)``, over ``+-8 eps``
    (within [1, 3]): the table's steps resolve the ridge, it is 0 beyond."""
    r = min(max(8.0 * eps, 1.0), 3.0)
    x = np.linspace(-r, r, PROFILE_BINS)
    return (-r, r), tuple((sign * rp.exp_neg(-x * x / (2 * eps * eps))).tolist())


def refit_weights(unit: np.ndarray, target: np.ndarray, fixed: np.ndarray,
                  live: np.ndarray) -> np.ndarray:
    """Squared weights ``u >= 0`` of noises of unit-variance spectra ``unit`` (K, H, W)
    so that ``sum_k u_k unit_k + fixed`` matches ``target`` in relative error over the
    bins ``live`` (weighted by ``1 + target / mean``: where the energy is, for the TV):
    least squares with ``u >= 0`` (:func:`_nnls` on the normal equations, sums by
    ``einsum``: no BLAS, the same bits on every CPU)."""
    t = target[live]
    # relative errors (the log distance), bins of more than the mean power weighted up
    # by their power (the TV: normalised energy)
    w = np.sqrt(1.0 + t / t.mean())
    A = unit[:, live] * (w / t)  # (K, n)
    b = (1.0 - fixed[live] / t) * w
    G = np.einsum("kn,jn->kj", A, A)
    r = np.einsum("kn,n->k", A, b)
    return _nnls(G.tolist(), r.tolist())


def _nnls(G: list[list[float]], r: list[float], sweeps: int = 500,
          tol: float = 1e-13) -> np.ndarray:
    """``argmin_{u >= 0} u^T G u / 2 - r^T u`` for a small symmetric positive
    semi-definite ``G``, by cyclic coordinate descent in Python floats (exact per
    coordinate; the same operations, so the same bits, on every CPU)."""
    n = len(r)
    u = [0.0] * n
    for _ in range(sweeps):
        change = 0.0
        for i in range(n):
            gii = G[i][i]
            if gii <= 0.0:
                continue
            rest = r[i] - sum(G[i][j] * u[j] for j in range(n) if j != i)
            new = max(0.0, rest / gii)
            change = max(change, abs(new - u[i]) * math.sqrt(gii))
            u[i] = new
        if change <= tol * max(1.0, math.sqrt(sum(x * x for x in r))):
            break
    return np.array(u)


def refit_noises(target: np.ndarray, noises: Sequence[GaborNoise], fixed: np.ndarray,
                 live: np.ndarray, iterations: int = REFIT_ITERATIONS) -> tuple[GaborNoise, ...]:
    """The channel's noises refitted (every parameter; a centred noise stays centred)
    so that their spectrum plus ``fixed`` (the lines layer's) is ``target`` (the
    channel's model spectrum without lines) in log scale over the bins ``live``: L-BFGS
    on the mean squared log ratio (weighted as :func:`refit_weights` weights), on blocks
    of :data:`REFIT_SIDE` per side."""
    from .spectral_fit import EPS
    from .spectral_model import pool

    h, w = target.shape
    p = max(1, min(h, w) // REFIT_SIDE)
    grid = SpectralGrid((h, w), pool=p)
    variance = float(target.mean())
    eps = EPS * variance + 1e-30
    pooled = pool(target, p)
    keep = pool(live.astype(float), p) == 1.0
    # as refit_weights: relative errors, bins above the mean power weighted by it
    weight = keep * (1.0 + pooled / pooled[keep].mean())
    weight = weight / weight.sum()
    log_target = rp.log(pooled + eps)
    base = pool(fixed, p) + eps
    thetas = np.array([noise_theta(n) for n in noises]).reshape(-1, N_PARAMS)
    n = len(thetas)
    free = np.ones((n, N_PARAMS), bool)
    free[[x.frequency == 0.0 for x in noises], 1:3] = False
    free = free.ravel()
    full = thetas.ravel().copy()
    lo = math.log(0.5 / max(h, w))
    logv = math.log(max(variance, 1e-30))
    one = [(logv - 20.0, logv + 2.0), (-0.5, 0.5), (-0.5, 0.5), (lo, math.log(0.5)),
           (lo, math.log(0.5)), (None, None)]
    scale = np.tile(np.array([1.0, 1.0 / w, 1.0 / h, 1.0, 1.0, 1.0]), n)[free]
    bounds = [(None if a is None else a / sc, None if b is None else b / sc)
              for (a, b), sc in zip((b for b, f in zip(one * n, free) if f), scale)]

    def loss(y):
        x = full.copy()
        x[free] = y * scale
        model, cache = grid.spectrum(x.reshape(n, N_PARAMS))
        m = model + base
        r = rp.log(m) - log_target
        grad = grid.gradient(cache, 2.0 * weight * r / m).ravel()
        return float(np.sum(weight * r * r)), grad[free] * scale

    res = lbfgsb.minimize(loss, full[free] / scale, bounds, maxiter=iterations)
    full[free] = res.x * scale
    out = full.reshape(n, N_PARAMS)
    return tuple(theta_noise(t, x.impulses_per_cell) for t, x in zip(out, noises))


class ChannelLines:
    """The proposals of one channel and their closed-form judgements.

    Parameters
    ----------
    values : ndarray, shape (H, W)
        The example channel.
    channel : Channel
        Its fitted noises (H not yet fitted).
    k : int
        Its index (for the judge).
    judge : Judge
    spectra : sequence of ndarray or None
        Every channel's predicted Welch spectrum on the judge's grid (the baseline).
    descriptor : Descriptor, optional
        The whole descriptor: the syntheses evaluate all its channels (channel ``k``
        replaced), so that they run the kernel of the analysis's final H synthesis
        (a cold analysis compiles one kernel fewer); default, channel ``k`` alone.
    """

    def __init__(self, values: np.ndarray, channel: Channel, k: int, judge: Judge,
                 spectra: Sequence[np.ndarray | None], descriptor: Descriptor | None = None):
        self.values = np.asarray(values, dtype=float)
        self.descriptor = descriptor
        self.ref = band_statistics(self.values, fast=True)
        self.channel = channel
        self.k = k
        self.judge = judge
        self.spectra = list(spectra)
        h, w = self.values.shape
        self.grid = SpectralGrid((h, w))
        self.thetas = np.array([noise_theta(n) for n in channel.noises]).reshape(-1, N_PARAMS)
        unit = self.thetas.copy()
        unit[:, 0] = 0.0
        self.unit = np.stack([self.grid.spectrum(t[None])[0] for t in unit])
        self.weights2 = rp.exp(self.thetas[:, 0])
        self.model = np.einsum("k,khw->hw", self.weights2, self.unit)
        self.live = self.model > 1e-3 * self.model.mean()
        self.live[h // 2, w // 2] = False
        self.variance = float(self.model.mean())
        self.crop_unit = np.stack([self.judge.channel_spectrum(t[None]) for t in unit])
        self.lag_window = _hann_lags(judge.crop, judge.crop)
        linear = self.spectra.copy()
        linear[k] = np.einsum("k,khw->hw", self.weights2, self.crop_unit)
        self.baseline = judge.distances(linear)
        self._rho: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self._cov: dict[tuple, Any] = {}

    def _correlations(self, params: LinesParams, fc: float) -> tuple[np.ndarray, np.ndarray]:
        """The field's correlation on the example's grid and on the judge's crop grid."""
        if fc not in self._rho:
            out = []
            for grid in (self.grid, SpectralGrid((self.judge.crop,) * 2)):
                spec = np.fft.ifftshift(grid.spectrum(field_thetas(params))[0])
                cov = np.real(np.fft.ifft2(spec))
                out.append(cov / cov[0, 0])
            self._rho[fc] = (out[0], out[1])
        return self._rho[fc]

    def _covariance(self, params: LinesParams) -> Any:
        """``rho -> Cov[P(g(0)), P(g(tau))]`` of the profile (tail at ``rho = 1``),
        tabulated on :data:`RHO_NODES` and read by linear interpolation (the series
        costs one Horner step per term per lag)."""
        key = (params.input_range, params.profile)
        if key not in self._cov:
            series = hermite_series(params.input_range, params.profile)
            t = np.linspace(0.0, 1.0, RHO_NODES)
            rho = np.concatenate([-1.0 + t[:-1] ** 2, 1.0 - (1.0 - t) ** 2])
            cov = profile_covariance(rho, series)
            cov[-1] += series.tail
            self._cov[key] = (rho, cov, series)
        return self._cov[key]

    def propose(self, fc: float, eps: float, sign: float, share: float,
                shape: Any = None) -> Proposal:
        """The proposal of cut ``fc``, ridge width ``eps`` and sign, taking ``share`` of
        the channel's variance; the channel's noises' weights refitted to what it leaves
        of the model spectrum (:func:`refit_weights`). ``shape``: ``(input_range,
        profile)`` instead of the ridge."""
        field = field_noises(self.thetas, fc)
        rng, profile = ridge(eps, sign) if shape is None else shape
        probe = LinesParams(1.0, field, rng, profile).stored()
        nodes, table, series = self._covariance(probe)
        weight = math.sqrt(share * self.variance / series.variance)
        params = replace(probe, weight=weight).stored()
        w2 = params.weight**2
        spectra = []
        for rho, window in zip(self._correlations(probe, fc), (None, self.lag_window)):
            cov = np.interp(rho, nodes, table)
            if window is not None:
                cov = cov * window
            spectra.append(np.maximum(np.real(np.fft.fft2(cov)), 0.0) * w2)
        lines_ex = np.fft.fftshift(spectra[0])
        u = refit_weights(self.unit, self.model, lines_ex, self.live)
        # zero weights kept: the same structure, so the same kernel, for every proposal
        noises = tuple(replace(n, weight=math.sqrt(float(ui)))
                       for n, ui in zip(self.channel.noises, u))
        return Proposal(params, noises, fc, share, lines_ex, spectra[1],
                        np.einsum("k,khw->hw", u, self.crop_unit))

    def judge_h(self, crop_spectrum: np.ndarray, gain: np.ndarray) -> tuple[float, float]:
        """The judged RGB distances with this channel's Welch spectrum ``crop_spectrum``
        (before H) times H's measured ``gain``."""
        spectra = self.spectra.copy()
        spectra[self.k] = crop_spectrum * gain
        return self.judge.distances(spectra)

    def evaluate(self, p: Proposal | None, seeds: Sequence[int],
                 gain: bool = True) -> Proposal | tuple:
        """``p`` with the mean structure distance of its syntheses of ``seeds`` (those
        of earlier evaluations of the same proposal included) and, with ``gain``, H's
        gain and its judged distances (the channel without lines for None: its
        ``(structure, gain, judged, statistics)``)."""
        channel = self.channel if p is None else replace(self.channel, noises=p.noises)
        # the channel without lines as one with a layer of weight 0: the same values,
        # and the kernel of the proposals (compiled once)
        layers = (replace(self.propose(CUTS[0], WIDTH, 1.0, SHARES[0]).params, weight=0.0),
                  ) if p is None else (p.params,)
        done = {} if p is None else dict(p.syntheses)
        for seed in seeds:
            if seed not in done:
                done[seed] = _synthesis(self.values, channel, layers, seed,
                                        self.descriptor, self.k)
        dist = [structure_distance(self.ref, done[s][0]) for s in done]
        if p is None:
            g = _gain([done[s] for s in done], self.judge.crop)
            linear = np.einsum("k,khw->hw", self.weights2, self.crop_unit)
            return float(np.mean(dist)), g, self.judge_h(linear, g), done[seeds[0]][0]
        p = replace(p, structure=float(np.mean(dist)), syntheses=tuple(done.items()))
        if not gain:
            return p
        g = _gain([done[s] for s in done], self.judge.crop)
        return replace(p, gain=g, judged=self.judge_h(p.noise_crop + p.lines_crop, g))

    def refit(self, p: Proposal, plain_gain: np.ndarray) -> Proposal:
        """``p`` with the channel's noises refitted, every parameter
        (:func:`refit_noises`), so that after H the channel's spectrum is the one
        without lines: the noises and the layer times ``p``'s gain match the model
        spectrum times the plain channel's gain."""
        ratio = _to_grid(plain_gain / np.maximum(p.gain, 1e-6), self.values.shape)
        noises = refit_noises(self.model * ratio, self.channel.noises, p.lines_ex, self.live)
        th = np.array([noise_theta(n) for n in noises]).reshape(-1, N_PARAMS)
        crop = self.judge.channel_spectrum(th)
        q = replace(p, noises=noises, noise_crop=crop)
        return replace(q, judged=self.judge_h(crop + p.lines_crop, p.gain))

    def fits(self, judged: tuple[float, float], baseline: tuple[float, float],
             slack: float = 0.0) -> bool:
        """Whether ``judged`` is within ``SPECTRUM_SLACK`` (plus ``slack``) of
        ``baseline`` (both distances)."""
        limit = 1.0 + SPECTRUM_SLACK + slack
        return judged[0] <= limit * baseline[0] and judged[1] <= limit * baseline[1]


def _hann_lags(h: int, w: int) -> np.ndarray:
    """The Hann window's kernel at every lag of an ``h x w`` torus (unshifted): what a
    Hann-windowed periodogram's expectation multiplies the autocovariance by."""
    ly = 2.0 / 3.0 + np.cos(2.0 * np.pi * np.arange(h) / h) / 3.0
    lx = 2.0 / 3.0 + np.cos(2.0 * np.pi * np.arange(w) / w) / 3.0
    return np.outer(ly, lx)


def _to_grid(crop: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """A spectrum on the ``c x c`` crop grid (unshifted) read on a shifted ``(H, W)``
    grid at the nearest crop bin of each frequency."""
    c = crop.shape[0]
    h, w = shape
    fy = np.fft.fftshift(np.fft.fftfreq(h))
    fx = np.fft.fftshift(np.fft.fftfreq(w))
    iy = np.round(fy * c).astype(int) % c
    ix = np.round(fx * c).astype(int) % c
    return crop[np.ix_(iy, ix)]


def _synthesis(values: np.ndarray, channel: Channel, layers: tuple, seed: int,
               descriptor: Descriptor | None = None,
               k: int = 0) -> tuple[Any, np.ndarray, np.ndarray]:
    """The channel synthesized (its noises and ``layers``; at the example's size, at
    least ``SCREEN_SIDE`` per side: a smaller synthesis's statistics are too noisy;
    as channel ``k`` of ``descriptor`` if given) and mapped onto the example channel's
    values rank for rank (what H approximates): ``(band statistics of the mapped image,
    image, mapped image)``."""
    from mi_gabor.texture import synthesize

    h, w = (max(n, SCREEN_SIDE) for n in values.shape)
    ch = replace(channel, layers=layers, histogram=HistogramMap.identity())
    if descriptor is None:
        desc = Descriptor(ExampleInfo(w, h, 1), ColorTransform((0.0,) * 3, ((1.0,),) * 3),
                          (ch,), seed=seed)
        k = 0
    else:
        chans = list(descriptor.channels)
        chans[k] = ch
        desc = descriptor.replace(channels=tuple(chans), seed=seed)
    z = synthesize(desc, w, h, stage="noise")[..., k].astype(np.float64)
    order = np.argsort(z.ravel(), kind="stable")
    target = np.sort(values.ravel())
    mapped = np.empty(z.size)
    mapped[order] = np.interp((np.arange(z.size) + 0.5) * (target.size / z.size) - 0.5,
                              np.arange(target.size), target)
    mapped = mapped.reshape(z.shape)
    return band_statistics(mapped, fast=True), z, mapped


def _gain(syntheses: Sequence[tuple[Any, np.ndarray, np.ndarray]], crop: int) -> np.ndarray:
    """H's gain on the Welch spectrum of crop side ``crop`` (unshifted): the mean over
    the syntheses of the mapped image's spectrum over the unmapped one's (each smoothed
    over ``GAIN_SMOOTHING`` bins; the same realisation, so the ratio keeps little of
    either's estimation noise)."""
    from .power_spectrum import smooth

    out = []
    for _, z, mapped in syntheses:
        before, after = (np.fft.ifftshift(smooth(np.fft.fftshift(
            welch_spectrum(x[..., None], crop)[0]), GAIN_SMOOTHING)) for x in (z, mapped))
        out.append(after / np.maximum(before, 1e-12 * before.max()))
    return np.mean(out, axis=0)


def fit_lines(descriptor: Descriptor, values: np.ndarray,
              channels: Sequence[int] | None = None) -> Descriptor:
    """The descriptor with a lines layer on each channel where one lowers the structure
    distance (see the module notes); its noises refitted there.

    Parameters
    ----------
    descriptor : Descriptor
        After the spectral fit (H not yet fitted).
    values : ndarray, shape (H, W, n)
        The decorrelated channels of the example.
    channels : sequence of int, optional
        Channels to try (default: the one of most variance, the PCA's first: the
        structure is measured on the luminance, and each channel tried costs its own
        kernel in a cold analysis).

    Returns
    -------
    Descriptor
    """
    n = values.shape[2]
    judge = Judge(values, descriptor.color.matrix(), [ch.cosines for ch in descriptor.channels],
                  gray=descriptor.example.channels == 1)
    var = np.array([values[..., c].var() for c in range(n)])
    if channels is None:
        channels = [int(np.argmax(var))]
    base = [judge.channel_spectrum_h(np.array([noise_theta(x) for x in ch.noises]).reshape(
        -1, N_PARAMS), c) if ch.noises else None for c, ch in enumerate(descriptor.channels)]
    out = list(descriptor.channels)
    for c in channels:
        ch = descriptor.channels[c]
        if not ch.noises:
            continue
        best = fit_channel(values[..., c], ch, c, judge, base, descriptor)
        if best is not None:
            out[c] = replace(ch, noises=best.noises, layers=(*ch.layers, best.params))
    return descriptor.replace(channels=tuple(out))


def fit_channel(values: np.ndarray, channel: Channel, k: int, judge: Judge,
                spectra: Sequence[np.ndarray | None],
                descriptor: Descriptor | None = None) -> Proposal | None:
    """The channel's lines layer and refitted noises, or None where none helps.

    1. The channel without lines, synthesized (seeds ``SEEDS``): its structure distance,
       H's gain and judged distances; the sign of the lines, from the example's band
       skewness against it.
    2. Per cut, the proposal of ridge width ``WIDTH`` and the first of ``SHARES``, if its
       judged distances before H are within ``SCREEN_SLACK`` of the spectrum's limit,
       synthesized on the first seed: its structure distance; then, at the best cut,
       the other sign, and the other shares with the better sign.
    3. The ``REFITS`` best in turn, synthesized on every seed (their structure distance,
       H's gain, the judged distances after H): the first at least ``MIN_GAIN``
       below the channel's structure distance without lines and within
       ``SCREEN_SLACK`` after H, its noises refitted (:meth:`ChannelLines.refit`), is
       kept if its judged distances are within ``SPECTRUM_SLACK``.
    """
    fitter = ChannelLines(values, channel, k, judge, spectra, descriptor)
    if not np.all(fitter.ref.energy.sum(axis=1) > 0):
        return None  # a scale without energy (a degenerate example): nothing to compare
    before, plain_gain, plain_judged, plain = fitter.evaluate(None, SEEDS)
    ref = fitter.ref
    skew = float(np.sum(ref.energy * (ref.skewness - plain.skewness)))
    sign = 1.0 if skew >= 0 else -1.0
    linear = fitter.baseline
    tried = []

    def attempt(fc: float, sign: float, share: float) -> None:
        p = fitter.propose(fc, WIDTH, sign, share)
        judged = fitter.judge.distances([*spectra[:k], p.noise_crop + p.lines_crop,
                                         *spectra[k + 1:]])
        if fitter.fits(judged, linear, SCREEN_SLACK):
            tried.append(fitter.evaluate(p, SEEDS[:1], gain=False))

    for fc in CUTS:
        attempt(fc, sign, SHARES[0])
    if not tried:
        return None
    best = min(tried, key=lambda p: p.structure)
    attempt(best.cut, -sign, SHARES[0])
    best = min(tried, key=lambda p: p.structure)
    for share in SHARES[1:]:
        attempt(best.cut, 1.0 if max(best.params.profile) > 0 else -1.0, share)
    # the best few in turn, on every seed, with H's gain
    for p in sorted(tried, key=lambda p: p.structure)[:REFITS]:
        p = fitter.evaluate(p, SEEDS)
        if (p.structure > (1.0 - MIN_GAIN) * before
                or not fitter.fits(p.judged, plain_judged, SCREEN_SLACK)):
            continue
        q = fitter.refit(p, plain_gain)
        if fitter.fits(q.judged, plain_judged):
            return q
    return None
