"""Ellipses fitted to binary areas by minimising the XOR count ``|E xor A|`` (section 3).

An area ``A`` (a boolean image) is approximated by one ellipse ``E``, or by two when the
second one pays for itself. The fit starts from the area's moments (a filled ellipse of
semi-axes ``a, b`` has second moments ``a^2 / 4, b^2 / 4``) and then runs Nelder-Mead on
the XOR count. The hard count is piecewise constant in the parameters, so the search
minimises a soft count instead, ``sum |coverage - A|`` with a coverage that ramps from 1
to 0 across one pixel of the boundary (radial distance to the ellipse); the reported
XOR is the hard count of the result.

Coordinates are pixels relative to ``origin``: ``x = col - origin[0]``, ``y = row -
origin[1]``; angles in radians from +x towards +y.

Point symmetry
--------------
With ``symmetric=True`` the area is its own mirror about the origin and so is the model:
each ellipse is drawn together with its mirror ``-E``. One component of such a model is
either an ellipse centred on the origin or a mirrored pair ``E, -E``; both correspond to a
single noise. The first ellipse of a symmetric area is always centred (the area's
centroid is the origin: a noise of frequency 0); a second one may be a centred ellipse
(a cross-shaped area) or a mirrored pair (two lobes joined through the origin).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from mi_gabor.descriptor import rotation_matrix
from mi_gabor.errors import MiGaborError

from . import reproducible as rp

#: A second ellipse must also remove at least this many XOR pixels (tiny areas would
#: otherwise always "improve" by fitting their pixel staircase).
MIN_GAIN_PIXELS = 3
#: Default ``min_gain``: the second ellipse must at least halve the XOR count.
DEFAULT_MIN_GAIN = 2.0
#: Nelder-Mead evaluations per parameter of a fit, and its tolerances: parameters
#: (pixels, log radii, radians) and soft XOR count (pixels).
FIT_BUDGET = 160
XATOL = 1e-2
FATOL = 0.1
#: The search runs on at most about this many pixels; a larger area is fitted on k x k
#: blocks (block means of the area), which keeps its fit fast and costs nothing in
#: accuracy that matters for an ellipse of thousands of pixels.
MAX_SEARCH_PIXELS = 2000


@dataclass(frozen=True)
class Ellipse:
    """``{p : (p - c)^T C^-1 (p - c) <= 1}`` with ``C = R diag(r^2) R^T``.

    Attributes
    ----------
    centre : (x, y)
    radii : (r0, r1)
        Semi-axes along ``angle`` and ``angle + pi/2``, ``r0 >= r1 > 0``.
    angle : float
        Direction of the first semi-axis, radians in ``[-pi/2, pi/2)``.
    """

    centre: tuple[float, float]
    radii: tuple[float, float]
    angle: float

    def covariance(self) -> np.ndarray:
        """``C`` (2, 2): the matrix whose "one-sigma" ellipse this is."""
        return _rotated(self.angle, self.radii[0] ** 2, self.radii[1] ** 2)

    @classmethod
    def from_covariance(cls, centre, cov) -> Ellipse:
        """The ellipse ``(p - c)^T cov^-1 (p - c) <= 1`` in canonical form."""
        cov = 0.5 * (np.asarray(cov, dtype=float) + np.asarray(cov, dtype=float).T)
        vals, vecs = rp.eigh(cov)
        vals = np.clip(vals, 1e-12, None)
        major = vecs[:, 1]
        angle = math.atan2(major[1], major[0])
        angle = (angle + math.pi / 2) % math.pi - math.pi / 2
        c = np.asarray(centre, dtype=float)
        return cls(
            (float(c[0]), float(c[1])),
            (float(math.sqrt(vals[1])), float(math.sqrt(vals[0]))),
            float(angle),
        )

    def transformed(self, matrix) -> Ellipse:
        """Image under the linear map ``p -> matrix @ p`` (an ellipse again)."""
        a = np.asarray(matrix, dtype=float)
        return Ellipse.from_covariance(rp.matmul(a, np.asarray(self.centre, dtype=float)),
                                       rp.matmul(rp.matmul(a, self.covariance()), a.T))

    def scaled(self, factor: float) -> Ellipse:
        """Same centre and angle, radii times ``factor``."""
        return Ellipse(self.centre, (self.radii[0] * factor, self.radii[1] * factor), self.angle)

    def mirrored(self) -> Ellipse:
        """Point reflection about the origin."""
        return Ellipse((-self.centre[0], -self.centre[1]), self.radii, self.angle)

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Boolean array: which points ``(x, y)`` lie inside (boundary included)."""
        return _inside(self._params(), np.asarray(x, float), np.asarray(y, float))

    def _params(self) -> np.ndarray:
        return np.array(
            [self.centre[0], self.centre[1], math.log(self.radii[0]), math.log(self.radii[1]),
             self.angle]
        )


@dataclass(frozen=True)
class EllipseFit:
    """Result of :func:`fit_ellipses`.

    Attributes
    ----------
    ellipses : tuple of Ellipse
        One or two. With ``symmetric``, each also stands for its mirror.
    symmetric : bool
        Whether the model was point-symmetric.
    xor : int
        Hard XOR count of the model against the area, pixels.
    xor_single : int
        Hard XOR count of the best single-ellipse model (equal to ``xor`` when one
        ellipse was kept).
    area : int
        Pixels in the area.
    """

    ellipses: tuple[Ellipse, ...]
    symmetric: bool
    xor: int
    xor_single: int
    area: int


def rasterize(
    ellipses, shape: tuple[int, int], *, origin=(0.0, 0.0), symmetric: bool = False
) -> np.ndarray:
    """Boolean image of the union of ellipses (pixel centres inside).

    Parameters
    ----------
    ellipses : Ellipse or sequence of Ellipse
    shape : (H, W)
    origin : (x0, y0)
        Pixel position of coordinate ``(0, 0)``.
    symmetric : bool
        Also draw each ellipse's mirror about the origin.
    """
    if isinstance(ellipses, Ellipse):
        ellipses = [ellipses]
    y, x = np.mgrid[0 : shape[0], 0 : shape[1]].astype(float)
    x -= origin[0]
    y -= origin[1]
    out = np.zeros(shape, dtype=bool)
    for e in ellipses:
        out |= e.contains(x, y)
        if symmetric:
            out |= e.contains(-x, -y)
    return out


def ellipse_iou(a: Ellipse, b: Ellipse, samples: int = 64) -> float:
    """Intersection over union of two ellipses (0..1), on a ``samples^2`` grid over their
    common bounding box."""
    boxes = []
    for e in (a, b):
        r = max(e.radii)
        boxes.append((e.centre[0] - r, e.centre[0] + r, e.centre[1] - r, e.centre[1] + r))
    x0, x1 = min(bx[0] for bx in boxes), max(bx[1] for bx in boxes)
    y0, y1 = min(bx[2] for bx in boxes), max(bx[3] for bx in boxes)
    x, y = np.meshgrid(np.linspace(x0, x1, samples), np.linspace(y0, y1, samples))
    ia, ib = a.contains(x, y), b.contains(x, y)
    union = (ia | ib).sum()
    return float((ia & ib).sum() / union) if union else 0.0


def fit_ellipses(
    mask: np.ndarray,
    *,
    max_ellipses: int = 2,
    min_gain: float = DEFAULT_MIN_GAIN,
    symmetric: bool = False,
    origin: tuple[float, float] = (0.0, 0.0),
) -> EllipseFit:
    """Fit one or two ellipses to a binary area by minimising the XOR pixel count.

    Parameters
    ----------
    mask : ndarray of bool, shape (H, W)
        The area (non-empty).
    max_ellipses : int
        1 or 2.
    min_gain : float
        ``>= 1``. The two-ellipse model is kept only if its XOR count is at most
        ``1 / min_gain`` of the single ellipse's (and at least ``MIN_GAIN_PIXELS`` lower).
    symmetric : bool
        Fit a point-symmetric model about ``origin`` (see the module notes).
    origin : (x0, y0)
        Pixel position of coordinate ``(0, 0)``.

    Returns
    -------
    EllipseFit
    """
    area = np.asarray(mask, dtype=bool)
    if area.ndim != 2 or not area.any():
        raise MiGaborError("ellipse fit: the area must be a non-empty 2-D boolean image.")
    if max_ellipses not in (1, 2):
        raise MiGaborError(f"max_ellipses_per_area must be 1 or 2, got {max_ellipses!r}.")
    if not (isinstance(min_gain, (int, float)) and math.isfinite(min_gain) and min_gain >= 1):
        raise MiGaborError(f"min_gain must be a number >= 1, got {min_gain!r}.")
    problem = _Problem(area, origin, symmetric)
    if symmetric:
        single = problem.fit([("centred", _centred_start(problem.xs, problem.ys))])
    else:
        single = problem.fit([("free", _moment_start(problem.xs, problem.ys))])
    best = single
    # A second ellipse is tried only where it could pay: an XOR count below a twentieth
    # of the area is the pixel staircase of an elliptical area, not a second lobe.
    if max_ellipses == 2 and single.xor >= max(2 * MIN_GAIN_PIXELS, 0.05 * area.sum()):
        # Several starts get a short search each; the best one is then searched on.
        starts = _second_starts(problem, single.ellipses[0])
        short = FIT_BUDGET // 3 if len(starts) > 1 else FIT_BUDGET
        tries = [problem.fit(s, budget=short) for s in starts]
        if tries:
            double = min(tries, key=lambda t: t.xor)
            if len(starts) > 1:
                polished = problem.fit(double.starts, budget=2 * FIT_BUDGET // 3)
                double = polished if polished.xor <= double.xor else double
            best = double
        if not (best.xor * min_gain <= single.xor and single.xor - best.xor >= MIN_GAIN_PIXELS):
            best = single
    return EllipseFit(tuple(best.ellipses), symmetric, int(best.xor), int(single.xor),
                      int(area.sum()))


def moment_ellipse(
    mask: np.ndarray,
    *,
    max_ellipses: int = 1,
    min_gain: float = DEFAULT_MIN_GAIN,
    symmetric: bool = False,
    origin: tuple[float, float] = (0.0, 0.0),
) -> EllipseFit:
    """One ellipse with the area's second moments, without any search.

    The start of :func:`fit_ellipses`, for callers that only need a proposal (the
    spectral method refits every noise on the whole spectrum anyway): a few
    milliseconds instead of a Nelder-Mead search. Same signature and result type;
    ``max_ellipses`` and ``min_gain`` are accepted and ignored.
    """
    area = np.asarray(mask, dtype=bool)
    if area.ndim != 2 or not area.any():
        raise MiGaborError("ellipse fit: the area must be a non-empty 2-D boolean image.")
    rows, cols = np.nonzero(area)
    xs, ys = cols - float(origin[0]), rows - float(origin[1])
    if symmetric:
        p = np.concatenate([[0.0, 0.0], _centred_start(xs, ys)])
    else:
        p = _moment_start(xs, ys)
    e = _to_ellipse(p)
    xor = int((rasterize(e, area.shape, origin=origin, symmetric=symmetric) ^ area).sum())
    return EllipseFit((e,), symmetric, xor, xor, int(area.sum()))


# ----------------------------------------------------------------------------- internals


@dataclass(frozen=True)
class _Trial:
    """One Nelder-Mead search: its ellipses, their hard XOR count with the area, and the
    refined parameters (``[(kind, params)]``) to start a further search from."""

    ellipses: list[Ellipse]
    xor: int
    starts: list[tuple[str, np.ndarray]]


def _quad(p: np.ndarray, x: np.ndarray, y: np.ndarray):
    """Ellipse-frame coordinates ``(u / r0, v / r1)`` of points, for an ellipse given as
    ``(cx, cy, ln r0, ln r1, angle)``, and the inverse radii."""
    # Python floats keep float32 inputs in float32 (numpy scalars would upcast).
    dx, dy = x - float(p[0]), y - float(p[1])
    c, s = math.cos(p[4]), math.sin(p[4])
    i0, i1 = math.exp(-p[2]), math.exp(-p[3])
    return (dx * c + dy * s) * i0, (dy * c - dx * s) * i1, i0, i1


def _inside(p: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    a, b, _, _ = _quad(p, x, y)
    return a * a + b * b <= 1.0


def _soft(p: np.ndarray, x: np.ndarray, y: np.ndarray, width: float = 1.0) -> np.ndarray:
    """Coverage in [0, 1]: 1/2 plus the signed distance to the boundary (in units of
    ``width`` pixels), clipped.

    The distance is the first-order one of the implicit function ``g = d^2 - 1``:
    ``-g / |grad g|``, with ``|grad g| = 2 sqrt(a^2 / r0^2 + b^2 / r1^2)`` for frame
    coordinates ``a = u / r0, b = v / r1``. It is exact at the boundary in every
    direction, which the radial distance is not for a thin ellipse.
    """
    # Written for few array operations: the search calls this some 10^5 times.
    c, s = math.cos(p[4]), math.sin(p[4])
    i0, i1 = math.exp(-p[2]), math.exp(-p[3])
    cx, cy = float(p[0]), float(p[1])
    a = x * (c * i0) + y * (s * i0) - (cx * c + cy * s) * i0
    b = y * (c * i1) - x * (s * i1) - (cy * c - cx * s) * i1
    aa = a * a
    bb = b * b
    grad = aa * (i0 * i0) + bb * (i1 * i1)
    np.sqrt(grad, out=grad)
    np.maximum(grad, 1e-9, out=grad)
    g = aa + bb
    # 0.5 - g' / (2 |grad| width) with g' = g - 1
    out = (1.0 - g) / grad
    out *= 0.5 / width
    out += 0.5
    return np.clip(out, 0.0, 1.0, out=out)


class _Problem:
    """The area, the pixels the soft XOR is evaluated on, and the XOR of a model."""

    def __init__(self, area: np.ndarray, origin, symmetric: bool):
        self.area = area
        self.origin = (float(origin[0]), float(origin[1]))
        self.symmetric = symmetric
        rows, cols = np.nonzero(area)
        self.xs = cols - self.origin[0]
        self.ys = rows - self.origin[1]
        h, w = area.shape
        # The soft XOR is summed over the area grown by a band as wide as the soft edge;
        # every other pixel has A = 0, so what an ellipse covers there is XOR in full and
        # is counted analytically, as the ellipse's area not covered on these pixels
        # (see cost). This also stops a thin ellipse from running past the grid's edge.
        band = ndimage.binary_dilation(area, structure=np.ones((3, 3), bool), iterations=2)
        k = max(1, math.ceil(math.sqrt(band.sum() / MAX_SEARCH_PIXELS)))
        if k > 1:
            # Too many pixels: k x k blocks (area fraction per block), soft edge k wide.
            # k is odd and the blocks are centred on the origin's multiples of k, so
            # that the block centres are as point-symmetric as the pixels.
            k += 1 - k % 2
            half = (k - 1) // 2
            top = (k - (int(self.origin[1]) - half) % k) % k
            left = (k - (int(self.origin[0]) - half) % k) % k
            hp, wp = k * math.ceil((h + top) / k), k * math.ceil((w + left) / k)
            a = np.zeros((hp, wp))
            a[top : top + h, left : left + w] = area
            b = np.zeros((hp, wp), bool)
            b[top : top + h, left : left + w] = band
            a = a.reshape(hp // k, k, wp // k, k).mean(axis=(1, 3))
            b = b.reshape(hp // k, k, wp // k, k).any(axis=(1, 3))
            by, bx = np.nonzero(b)
            self.wa = a[by, bx]
            self.wx = k * bx + half - left - self.origin[0]
            self.wy = k * by + half - top - self.origin[1]
        else:
            by, bx = np.nonzero(band)
            self.wa = area[by, bx].astype(float)
            self.wx = bx - self.origin[0]
            self.wy = by - self.origin[1]
        # float32 halves the cost of the search's array arithmetic; the soft XOR needs
        # nowhere near its precision (the hard XOR is counted exactly afterwards).
        self.wa = self.wa.astype(np.float32)
        self.wx = self.wx.astype(np.float32)
        self.wy = self.wy.astype(np.float32)
        self.k = k
        self.max_log_r = math.log(2.0 * max(h, w))
        self.mirror = self._mirror_index() if symmetric else None

    def _mirror_index(self):
        """Index of each evaluated pixel's mirror ``(-x, -y)`` in the list, and the
        entries whose mirror is not in it (an even size's Nyquist edge)."""
        key = {(float(x), float(y)): i for i, (x, y) in enumerate(zip(self.wx, self.wy))}
        idx = np.array([key.get((-float(x), -float(y)), -1) for x, y in zip(self.wx, self.wy)],
                       dtype=np.intp)
        missing = np.nonzero(idx < 0)[0]
        idx[missing] = 0
        return idx, missing

    def cost(self, comps) -> float:
        """Soft XOR count (in blocks) on the evaluated pixels, plus the area of every
        ellipse that lies off them."""
        cov = None
        outside = 0.0
        for p in comps:
            ellipse_area = math.pi * math.exp(p[2] + p[3]) / (self.k * self.k)
            c = _soft(p, self.wx, self.wy, self.k)
            parts = [c]
            if self.symmetric and (p[0] != 0 or p[1] != 0):
                # -E covers a pixel where E covers its mirror: a gather.
                idx, missing = self.mirror
                m = c[idx]
                if len(missing):
                    m[missing] = _soft(p, -self.wx[missing], -self.wy[missing], self.k)
                parts.append(m)
            for part in parts:
                outside += max(0.0, ellipse_area - float(part.sum()))
                cov = part if cov is None else np.maximum(cov, part)
        return float(np.abs(cov - self.wa).sum()) + outside

    def _unpack(self, kinds, vec):
        comps, i = [], 0
        for kind in kinds:
            if kind == "centred":
                p = np.array([0.0, 0.0, vec[i], vec[i + 1], vec[i + 2]])
                i += 3
            else:
                p = np.array(vec[i : i + 5], dtype=float)
                i += 5
            p[2:4] = np.clip(p[2:4], math.log(0.3), self.max_log_r)
            comps.append(p)
        return comps

    def fit(self, starts, budget: int | None = None) -> _Trial:
        """Nelder-Mead from ``starts`` [(kind, params)], at most ``budget`` cost
        evaluations per parameter."""
        budget = FIT_BUDGET if budget is None else budget
        kinds = [k for k, _ in starts]
        x0 = np.concatenate([np.asarray(p, dtype=float) for _, p in starts])

        def cost(vec):
            return self.cost(self._unpack(kinds, vec))

        scale = self.k * self.k  # cost in blocks; tolerances below are in pixels

        steps = []
        for kind, p in starts:
            r = math.exp(0.5 * (p[-3] + p[-2]))
            step_c = max(0.5, 0.25 * r)
            steps += ([] if kind == "centred" else [step_c, step_c]) + [0.15, 0.15, 0.25]
        simplex = np.vstack([x0] + [x0 + np.eye(len(x0))[k] * steps[k] for k in range(len(x0))])
        # Here, not at the top: only the paper method's XOR search needs scipy.optimize
        # (0.2-0.3 CPU-s to import), the default analysis never does.
        from scipy import optimize

        res = optimize.minimize(
            cost,
            x0,
            method="Nelder-Mead",
            options={
                "initial_simplex": simplex,
                "xatol": XATOL,
                "fatol": FATOL / scale,
                "maxfev": budget * len(x0),
            },
        )
        best = res.x if res.fun <= cost(x0) else x0
        ellipses = [_to_ellipse(p) for p in self._unpack(kinds, best)]
        xor = int(
            (rasterize(ellipses, self.area.shape, origin=self.origin, symmetric=self.symmetric)
             ^ self.area).sum()
        )
        refined, i = [], 0
        for kind in kinds:
            n = 3 if kind == "centred" else 5
            refined.append((kind, best[i : i + n]))
            i += n
        return _Trial(ellipses, xor, refined)


def _to_ellipse(p: np.ndarray) -> Ellipse:
    r0, r1 = math.exp(p[2]), math.exp(p[3])
    return Ellipse.from_covariance((p[0], p[1]), _rotated(p[4], r0 * r0, r1 * r1))


def _rotated(angle: float, v0: float, v1: float) -> np.ndarray:
    """``R diag(v0, v1) R^T``, ``R = rotation_matrix(angle)``, written out."""
    rot = rotation_matrix(angle)
    return rp.matmul(rot * np.array([v0, v1]), rot.T)


def _moment_params(cx: float, cy: float, second: np.ndarray) -> np.ndarray:
    """Parameters of the filled ellipse with these second moments of its pixels."""
    # Pixel centres under-count a filled shape's spread by a pixel's own 1/12.
    cov = 4.0 * (second + np.eye(2) / 12.0)
    e = Ellipse.from_covariance((cx, cy), cov)
    return e._params()


def _moment_start(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    cx, cy = xs.mean(), ys.mean()
    d = np.stack([xs - cx, ys - cy])
    return _moment_params(cx, cy, _second_moments(d))


def _centred_start(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """``(ln r0, ln r1, angle)`` of the centred ellipse with the pixels' moments about 0."""
    d = np.stack([xs, ys]).astype(float)
    return _moment_params(0.0, 0.0, _second_moments(d))[2:]


def _second_moments(d: np.ndarray) -> np.ndarray:
    """``d d^T / n`` of points ``d`` (2, n), without BLAS."""
    return np.einsum("in,jn->ij", d, d) / d.shape[1]


def _half(xs: np.ndarray, ys: np.ndarray):
    """The pixels on the positive side of the major axis of their moments about 0 (one
    half of a point-symmetric set)."""
    d = np.stack([xs, ys]).astype(float)
    _, vecs = rp.eigh(_second_moments(d))
    side = xs * vecs[0, 1] + ys * vecs[1, 1] > 0
    return xs[side], ys[side]


def _second_starts(problem: _Problem, first: Ellipse):
    """Starting models with two components, built on the first ellipse's residual.

    Non-symmetric areas: the area cut in two across its major axis (two lobes side by
    side), and the first ellipse plus the residual's moments (a cross). Symmetric areas: the centred
    first ellipse plus a mirrored pair on half of the area or of the residual, or a
    second centred ellipse on the residual.
    """
    xs, ys = problem.xs, problem.ys
    missed = ~first.contains(xs, ys)
    rx, ry = xs[missed], ys[missed]
    starts = []
    if problem.symmetric:
        hx, hy = _half(xs, ys)
        if len(hx) >= 2:  # two lobes joined through the origin
            starts.append([("centred", first._params()[2:]), ("free", _moment_start(hx, hy))])
        if len(rx) >= 4:
            hx, hy = _half(rx, ry)
            if len(hx) >= 2:
                starts.append([("centred", first._params()[2:]),
                               ("free", _moment_start(hx, hy))])
            starts.append([("centred", first._params()[2:]),
                           ("centred", _centred_start(rx, ry))])
        return starts
    cx, cy = xs.mean(), ys.mean()
    d = np.stack([xs - cx, ys - cy])
    _, vecs = rp.eigh(_second_moments(d))
    side = d[0] * vecs[0, 1] + d[1] * vecs[1, 1] > 0
    if side.sum() >= 2 and (~side).sum() >= 2:
        starts.append([("free", _moment_start(xs[side], ys[side])),
                       ("free", _moment_start(xs[~side], ys[~side]))])
    if len(rx) >= 2:
        starts.append([("free", first._params()), ("free", _moment_start(rx, ry))])
    return starts
