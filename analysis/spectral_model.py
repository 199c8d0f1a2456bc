"""The closed-form power spectrum of a channel's Gabor noises, with its gradient.

A noise of :class:`~mi_gabor.descriptor.GaborNoise` with unit variance times ``weight``
has, in texture space, the power spectrum (cycles per pixel, energy density: its
integral over the plane is ``weight^2``)

    S(f) = v / (2 + 2 e) [N(f; c, C) + N(f; -c, C) + 2 e N(f; 0, C)],

with ``v = weight^2``, ``N`` the normal density, ``c`` and ``C`` the centre and
covariance of the noise's spectral ellipse (:meth:`GaborNoise.spectral_ellipse`: the
one-sigma ellipse, semi-axes ``s1, s2`` along ``phi`` and ``phi + pi/2``) and
``e = exp(-c^T C^-1 c / 2)``. The squared kernel spectrum is
``|(G(u - F) + G(u + F)) / 2|^2``; its cross term is the centred blob ``2 e N(f; 0, C)``,
and the normalisation of :func:`mi_gabor.noise.unit_variance_scale` divides by
``1 + e``, exactly as here. Sampling the noise at one point per pixel folds the plane
onto the ``[-1/2, 1/2)^2`` grid, so the spectrum a synthesis shows on its periodogram is
the sum of ``S`` over the aliases ``f + (i, j)``, ``i, j in {-1, 0, 1}``; that is what
:func:`channel_spectrum` returns. Kernel truncation (at 1 % of the envelope) is neglected.

The one noise implementation stays :mod:`mi_gabor.noise`; this is its spectrum, which
lets the analysis fit all parameters of all noises at once (:mod:`.spectral_fit`).

Parameters of one noise are packed as ``theta = (log v, cx, cy, log s1, log s2, phi)``
(:func:`noise_theta`, :func:`theta_noise`). Grids are the shifted grids of
:mod:`mi_gabor.measure` (``(H, W)``, zero frequency at ``(H // 2, W // 2)``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from mi_gabor.descriptor import GaborNoise
from mi_gabor.measure import frequency_grid

from . import reproducible as rp

#: Variance (bins^2, per axis) of the kernel that a Hann window puts on an expected
#: periodogram: its DFT is (-1/4, 1/2, -1/4), so E|X_w(k)|^2 / sum(w^2) is the spectrum
#: smoothed by (1/6, 2/3, 1/6), of variance 1/3.
HANN_WIDENING = 1.0 / 3.0
#: Parameters per noise in a packed vector.
N_PARAMS = 6
#: A term is evaluated within this many (marginal) standard deviations of its centre
#: when that window is under half the grid: exp(-4.5^2 / 2) = 4e-5 of its peak is left
#: out, below the fit's floor (1e-3 of the channel's mean power) for any term.
WINDOW_REACH = 4.5
#: Along an axis where a term's marginal standard deviation is below this (cycles per
#: pixel) it is evaluated at its nearest periodic image only: the next is at least 1/2
#: away, WINDOW_REACH deviations (below: what the windows leave out too). (It was 0.07,
#: exp(-25) down, for all axes at once when the wider one exceeded it: 1.7x the images
#: on carpet.)
NARROW = 0.5 / WINDOW_REACH
#: Offsets (x, y) of the periodic images evaluated, by how many per axis (1 or 3).
_IMAGES = {(nx, ny): np.array([[i, j] for i in ((-1.0, 0.0, 1.0) if nx == 3 else (0.0,))
                               for j in ((-1.0, 0.0, 1.0) if ny == 3 else (0.0,))])
           for nx in (1, 3) for ny in (1, 3)}


def noise_theta(noise: GaborNoise) -> np.ndarray:
    """``(log v, cx, cy, log s1, log s2, phi)`` of a noise (shape (6,))."""
    centre, radii, angle = noise.spectral_ellipse()
    v = max(noise.weight, 1e-150) ** 2
    return np.array([math.log(v), centre[0], centre[1], math.log(radii[0]),
                     math.log(radii[1]), angle])


def theta_noise(theta: Sequence[float], impulses_per_cell: int = 8) -> GaborNoise:
    """The noise of a packed parameter vector (inverse of :func:`noise_theta`)."""
    logv, cx, cy, ls1, ls2, phi = (float(t) for t in theta)
    return GaborNoise.from_spectral_ellipse(
        (cx, cy), (math.exp(ls1), math.exp(ls2)), phi, math.exp(0.5 * logv),
        impulses_per_cell,
    )


def channel_spectrum(noises: Sequence[GaborNoise], shape: tuple[int, int]) -> np.ndarray:
    """Power spectrum of a sum of independent noises sampled once per pixel.

    Parameters
    ----------
    noises : sequence of GaborNoise
    shape : (H, W)
        The grid: that of a periodogram of an ``H x W`` image.

    Returns
    -------
    ndarray, shape (H, W)
        Shifted, in the periodogram's units (its mean over the grid is the variance).
    """
    grid = SpectralGrid(shape)
    thetas = np.array([noise_theta(n) for n in noises]).reshape(-1, N_PARAMS)
    return grid.spectrum(thetas)[0]


def pool(power: np.ndarray, factor: int) -> np.ndarray:
    """Means of ``factor x factor`` blocks of a shifted grid (the last rows and columns
    that do not fill a block are dropped); :class:`SpectralGrid` with ``pool=factor``
    evaluates spectra on the same blocks."""
    h, w = power.shape
    hp, wp = h // factor, w // factor
    p = np.asarray(power, dtype=float)[: hp * factor, : wp * factor]
    return p.reshape(hp, factor, wp, factor).mean(axis=(1, 3))


class SpectralGrid:
    """A shifted ``(H, W)`` frequency grid on which spectra of packed noises are evaluated.

    :meth:`spectrum` returns the spectrum and a cache that :meth:`gradient` uses to
    give the partial derivatives of ``sum(R * spectrum)`` for any weights ``R``: the
    chain rule of any loss of the spectrum.

    Every Gaussian term of every noise is evaluated at once on the whole grid (one
    array of shape ``(terms, H, W)``: the fit's loss is called hundreds of times, and
    numpy's per-call overhead, not arithmetic, was its cost). The aliases are the
    periodic images: along an axis where a term's marginal standard deviation is at
    most ``NARROW`` cycles per pixel it is evaluated at its nearest image only (the next
    is at least 1/2 away, ``WINDOW_REACH`` deviations), along a wider one at the images
    one period to either side too (3 or 3 x 3 images). The Gaussians go through
    :func:`.reproducible.exp_neg`, which gives the same bits on every CPU.

    Parameters
    ----------
    shape : (H, W)
    pool : int
        With ``pool = p > 1`` the spectrum is the mean over the blocks of
        :func:`pool`: each Gaussian is evaluated at the block centres with its
        covariance widened by the block's own variance ``(p^2 - 1) / 12`` bins^2 (a
        Gaussian averaged over a box is very nearly that Gaussian), p^2 times fewer
        values for a fit on a large example.
    widening : float
        Variance (bins^2) of a smoothing kernel that the spectra to compare with have
        been through, e.g. ``HANN_WIDENING`` for a Hann-windowed periodogram; added to
        every Gaussian's covariance in the same way.
    """

    def __init__(self, shape: tuple[int, int], pool: int = 1, widening: float = 0.0):
        h, w = int(shape[0]), int(shape[1])
        self.pool = int(pool)
        fx, fy = frequency_grid((h, w))
        p = self.pool
        self.fx = fx[: (w // p) * p].reshape(-1, p).mean(axis=1)
        self.fy = fy[: (h // p) * p].reshape(-1, p).mean(axis=1)
        self.shape = (len(self.fy), len(self.fx))
        self._x0, self._dx = float(self.fx[0]), p / w
        self._y0, self._dy = float(self.fy[0]), p / h
        # cycles^2 per pixel^2: the blocks' own variance and the estimator's kernel.
        self.widening = ((p * p - 1) / 12.0 + float(widening)) / (h * w)

    def spectrum(self, thetas: np.ndarray):
        """Sum of the noises' aliased spectra.

        Parameters
        ----------
        thetas : ndarray, shape (K, 6)

        Returns
        -------
        spectrum : ndarray, shape (H, W)
        cache : tuple
            For :meth:`gradient`.
        """
        th = np.asarray(thetas, dtype=float).reshape(-1, N_PARAMS)
        k = len(th)
        if k == 0:
            return np.zeros(self.shape), None
        v = rp.exp(th[:, 0])
        cx, cy = th[:, 1], th[:, 2]
        s1, s2 = rp.exp(th[:, 3]), rp.exp(th[:, 4])
        c, s = np.cos(th[:, 5]), np.sin(th[:, 5])
        w1, w2 = c * cx + s * cy, -s * cx + c * cy
        e = rp.exp(-0.5 * ((w1 / s1) ** 2 + (w2 / s2) ** 2))
        z = 2.0 + 2.0 * e
        # The shape that the grid sees (widened by pooling); e is the noise's own.
        t1 = np.sqrt(s1 * s1 + self.widening)
        t2 = np.sqrt(s2 * s2 + self.widening)
        # Terms: +c and -c (coefficient 1) and the cross term at 0 (2 e); a noise
        # centred at 0 has all three at 0: one term of coefficient 2 + 2 e.
        centred = (cx == 0.0) & (cy == 0.0)
        owner, sign, coef = [], [], []
        for i in range(k):
            if centred[i]:
                owner.append(i), sign.append(0.0), coef.append(z[i])
                continue
            owner += [i, i]
            sign += [1.0, -1.0]
            coef += [1.0, 1.0]
            if e[i] > 1e-12:
                owner.append(i), sign.append(0.0), coef.append(2.0 * e[i])
        owner = np.array(owner)
        sign = np.array(sign)
        coef = np.array(coef)
        # Periodic images: a wide term also gets the images one period away along each
        # axis where its marginal standard deviation exceeds NARROW (an image one period
        # away is at least 1/2 from every bin, more than 7 such deviations otherwise).
        sdx = np.sqrt(c * c * t1 * t1 + s * s * t2 * t2)[owner]
        sdy = np.sqrt(s * s * t1 * t1 + c * c * t2 * t2)[owner]
        ax = np.where(sdx > NARROW, 3, 1)
        ay = np.where(sdy > NARROW, 3, 1)
        ox = np.zeros(len(owner))
        oy = np.zeros(len(owner))
        if np.any(ax * ay > 1):
            owner, sign, coef = (np.repeat(a, ax * ay) for a in (owner, sign, coef))
            offs = np.concatenate([_IMAGES[nx, ny] for nx, ny in zip(ax, ay)])
            ox, oy = offs[:, 0], offs[:, 1]
        mx, my = sign * cx[owner], sign * cy[owner]
        # q = u1^2 / t1^2 + u2^2 / t2^2 = A dx^2 + 2 B dx dy + C dy^2: the terms in dx
        # alone and dy alone are rows and columns, only the product needs the grid.
        ct, st = c[owner], s[owner]
        it1, it2 = 1.0 / t1[owner] ** 2, 1.0 / t2[owner] ** 2
        qa = ct * ct * it1 + st * st * it2
        qc = st * st * it1 + ct * ct * it2
        qb = ct * st * (it1 - it2)
        norm = (1.0 / (2.0 * math.pi * t1 * t2))[owner]
        amp = (v / z)[owner] * coef
        h, w = self.shape
        # A narrow term is evaluated on a window of WINDOW_REACH marginal standard
        # deviations around its centre (all such terms share the largest window); the
        # others on the whole grid.
        tt1, tt2 = (t1 * t1)[owner], (t2 * t2)[owner]
        hx = np.ceil(WINDOW_REACH * np.sqrt(ct * ct * tt1 + st * st * tt2) / self._dx)
        hy = np.ceil(WINDOW_REACH * np.sqrt(st * st * tt1 + ct * ct * tt2) / self._dy)
        small = (2 * hx + 1 < w / 2) & (2 * hy + 1 < h / 2) & (ox == 0) & (oy == 0)
        out = np.zeros(h * w)
        groups = []
        for sel in (np.flatnonzero(small), np.flatnonzero(~small)):
            if not len(sel):
                continue
            if small[sel[0]]:  # the windowed group (the first of the two)
                lx, ly = int(hx[sel].max()), int(hy[sel].max())
                jc = np.round((mx[sel] - self._x0) / self._dx).astype(int)
                ic = np.round((my[sel] - self._y0) / self._dy).astype(int)
                cols = (jc[:, None] - lx + np.arange(2 * lx + 1)) % w
                rows = (ic[:, None] - ly + np.arange(2 * ly + 1)) % h
                fx, fy = self.fx[cols], self.fy[rows]
            else:
                cols = rows = None
                fx, fy = self.fx[None, :], self.fy[None, :]
            dx = fx - mx[sel, None]
            dx = dx - np.round(dx) + ox[sel, None]
            dy = fy - my[sel, None]
            dy = dy - np.round(dy) + oy[sel, None]
            # g = e^(-q/2) <= 1, from its half exponent -q/4 (exp_neg's form); the
            # normalisation stays outside (in the amplitudes and the gradient's sums).
            ex = (-0.25 * qa[sel])[:, None] * dx * dx
            ey = (-0.25 * qc[sel])[:, None] * dy * dy
            g = np.multiply((-0.5 * qb[sel])[:, None, None] * dy[:, :, None], dx[:, None, :])
            g += ex[:, None, :]
            g += ey[:, :, None]
            g = rp.exp_neg(g, half=True)
            an = amp[sel] * norm[sel]
            if cols is None:
                out += np.einsum("k,kij->ij", an, g).ravel()
                flat = None
            else:
                flat = (rows[:, :, None] * w + cols[:, None, :]).ravel()
                out += np.bincount(flat, weights=(an[:, None, None] * g).ravel(),
                                   minlength=h * w)
            groups.append((sel, flat, g, dx, dy))
        cache = (k, owner, sign, coef, groups, v, s1, s2, t1, t2, c, s, w1, w2, e, z, norm)
        return out.reshape(h, w), cache

    def gradient(self, cache, weights: np.ndarray) -> np.ndarray:
        """Partials of ``sum(weights * spectrum)`` with respect to every packed parameter.

        Parameters
        ----------
        cache : tuple
            From :meth:`spectrum`.
        weights : ndarray, shape (H, W)

        Returns
        -------
        ndarray, shape (K, 6)
        """
        if cache is None:
            return np.zeros((0, N_PARAMS))
        k, owner, sign, coef, groups, v, s1, s2, t1, t2, c, s, w1, w2, e, z, norm = cache
        n = len(owner)
        R = np.asarray(weights, dtype=float)
        srg, x1, x2, y1, y2, xy = (np.zeros(n) for _ in range(6))
        for sel, flat, g, dx, dy in groups:
            if flat is None:
                rg = g * R[None]
            else:
                rg = g * R.ravel()[flat].reshape(g.shape)
            # Moments of R g in dx and dy (u1, u2 are their rotations): row and column
            # sums for the separable ones, one batched product for dx dy.
            col = rg.sum(axis=1)  # (n, W)
            row = rg.sum(axis=2)  # (n, H)
            srg[sel] = row.sum(axis=1)
            x1[sel], x2[sel] = (col * dx).sum(axis=1), (col * dx * dx).sum(axis=1)
            y1[sel], y2[sel] = (row * dy).sum(axis=1), (row * dy * dy).sum(axis=1)
            xy[sel] = (np.einsum("kij,kj->ki", rg, dx) * dy).sum(axis=1)
        # g was without its normalisation (spectrum)
        for m in (srg, x1, x2, y1, y2, xy):
            m *= norm
        ct, st = c[owner], s[owner]
        r_u1 = ct * x1 + st * y1
        r_u2 = ct * y1 - st * x1
        r_u11 = ct * ct * x2 + 2 * ct * st * xy + st * st * y2
        r_u22 = st * st * x2 - 2 * ct * st * xy + ct * ct * y2
        r_u12 = ct * st * (y2 - x2) + (ct * ct - st * st) * xy
        i1v, i2v = 1.0 / s1**2, 1.0 / s2**2
        j1v, j2v = 1.0 / t1**2, 1.0 / t2**2
        # d log t / d log s: the widening is a constant.
        r1, r2 = (s1 / t1) ** 2, (s2 / t2) ** 2
        # e's partials (it is one number per noise): m = c^T C^-1 c.
        dm = np.stack([np.zeros(k), 2 * (w1 * i1v * c - w2 * i2v * s),
                       2 * (w1 * i1v * s + w2 * i2v * c), -2 * w1 * w1 * i1v,
                       -2 * w2 * w2 * i2v, 2 * w1 * w2 * (i1v - i2v)], axis=1)
        de = -0.5 * e[:, None] * dm
        o = owner
        a1 = r_u1 * j1v[o]  # sum R g u1 / t1^2
        a2 = r_u2 * j2v[o]
        per = np.zeros((n, N_PARAMS))
        cs = coef * sign
        per[:, 1] = cs * (a1 * c[o] - a2 * s[o])
        per[:, 2] = cs * (a1 * s[o] + a2 * c[o])
        per[:, 3] = coef * r1[o] * (r_u11 * j1v[o] - srg)
        per[:, 4] = coef * r2[o] * (r_u22 * j2v[o] - srg)
        per[:, 5] = -coef * r_u12 * (j1v[o] - j2v[o])
        rdb = np.zeros((k, N_PARAMS))
        np.add.at(rdb, o, per)
        rb = np.bincount(o, weights=coef * srg, minlength=k)
        # The cross term's coefficient 2 e moves with e (a centred noise's term holds
        # 2 + 2 e, whose partials vanish with those of e at c = 0).
        cross = np.bincount(o, weights=np.where(sign == 0.0, srg, 0.0), minlength=k)
        rdb += 2.0 * de * cross[:, None]
        grads = (v / z)[:, None] * (rdb - (2.0 * rb / z)[:, None] * de)
        grads[:, 0] = (v / z) * rb
        return grads
