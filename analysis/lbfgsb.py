"""L-BFGS-B (bound-constrained limited-memory BFGS) that gives the same iterates on every CPU.

scipy's ``minimize(method="L-BFGS-B")`` calls OpenBLAS (``ddot``, ``dpotrf``,
``dtrtrs``), whose kernels depend on the CPU: from one start, an AVX-512 machine and an
AVX2 one step to different points in the last bits, and a fit whose later choices turn
on its results (which noise to keep, which alternative is lower) ends in different
descriptors. This is the same algorithm in numpy and Python floats: vectors of the
problem's size through elementwise operations, ``np.sum`` and ``np.einsum`` (fixed
orders, no BLAS), the small matrices of the memory in Python floats.

The algorithm is Byrd, Lu, Nocedal & Zhu (1995), as scipy runs it (L-BFGS-B 3.0,
Morales & Nocedal 2011): each iteration finds the generalized Cauchy point along the
projected steepest-descent path of the quadratic model, minimises the model over the
variables that are free there (projecting onto the box, with the backtracked step when
the projection is not a descent direction), and searches along the resulting direction
with the Moré-Thuente line search (``ftol = 1e-3``, ``gtol = 0.9``, ``xtol = 0.1``); the
stopping tests (projected gradient, relative reduction of ``f``), the first step
(``min(1, 1 / |d|)``), the skipped updates and the restart after a failed search are
scipy's, so that it converges like scipy's on the analysis's fits. When every variable is
free at the Cauchy point, the subspace step is the full quasi-Newton step, computed by
the two-loop recursion (the same matrix as the compact form). The iterates are not
scipy's to the last bit, and need not be.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

_EPS = float(np.finfo(float).eps)
#: Moré-Thuente line-search constants of L-BFGS-B.
_LS_FTOL, _LS_GTOL, _LS_XTOL = 1e-3, 0.9, 0.1
#: Largest step when nothing bounds it.
_BIG = 1e10


@dataclass
class Result:
    """What :func:`minimize` returns (the fields of scipy's ``OptimizeResult`` it uses).

    Attributes
    ----------
    x : ndarray, shape (n,)
    fun : float
    jac : ndarray, shape (n,)
    nit : int
        Iterations (accepted line searches).
    nfev : int
        Function evaluations.
    message : str
    """

    x: np.ndarray
    fun: float
    jac: np.ndarray
    nit: int
    nfev: int
    message: str


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.add.reduce(a * b))


def minimize(
    fun: Callable[[np.ndarray], tuple[float, np.ndarray]],
    x0: np.ndarray,
    bounds: Sequence[tuple[float | None, float | None]] | None = None,
    *,
    maxiter: int = 15000,
    ftol: float = 2.2204460492503131e-09,
    gtol: float = 1e-5,
    maxcor: int = 10,
    maxls: int = 20,
    maxfun: int = 15000,
) -> Result:
    """Minimise ``fun`` over a box, as ``scipy.optimize.minimize(..., jac=True,
    method="L-BFGS-B")`` with the same options.

    Parameters
    ----------
    fun : callable
        ``fun(x) -> (f, gradient)``.
    x0 : ndarray, shape (n,)
        Start (projected onto the box).
    bounds : sequence of (lo, hi), optional
        Per variable; None for no bound.
    maxiter, ftol, gtol, maxcor, maxls, maxfun
        scipy's options: most iterations; stop when ``(f_old - f) / max(|f_old|, |f|, 1)
        <= ftol`` or the projected gradient's largest component is ``<= gtol``; pairs
        kept in the memory; most evaluations per line search; most evaluations.

    Returns
    -------
    Result
    """
    x = np.array(x0, dtype=float).ravel()
    n = x.size
    lo = np.full(n, -np.inf)
    hi = np.full(n, np.inf)
    if bounds is not None:
        if len(bounds) != n:
            raise ValueError(f"lbfgsb: {len(bounds)} bounds for {n} variables")
        for i, (a, b) in enumerate(bounds):
            if a is not None:
                lo[i] = float(a)
            if b is not None:
                hi[i] = float(b)
    if np.any(lo > hi):
        raise ValueError("lbfgsb: a lower bound is above its upper bound")
    box = _Box(lo, hi)
    x = np.minimum(np.maximum(x, lo), hi)
    f, g = _evaluate(fun, x)
    nfev, nit = 1, 0
    mem = _Memory(maxcor, n)
    if box.projected_gradient_norm(x, g) <= gtol:
        return Result(x, f, g, 0, nfev, "CONVERGENCE: NORM_OF_PROJECTED_GRADIENT_<=_PGTOL")
    message = ""
    while True:
        xc, c, free = _cauchy(x, g, box, mem)
        if mem.col == 0 or not free.any():
            xbar = xc
        else:
            xbar = _subspace(x, g, xc, c, free, box, mem)
        d = xbar - x
        # ---- line search along d (lnsrlb)
        dnorm = math.sqrt(_dot(d, d))
        if nit == 0 and box.constrained:
            stpmax = 1.0
        else:
            stpmax = box.max_step(x, d) if box.constrained else _BIG
        stp = min(1.0 / dnorm, stpmax) if (nit == 0 and not box.boxed) else 1.0
        gd0 = gd = _dot(g, d)
        failed = not (gd0 < 0.0) or dnorm == 0.0
        fold, xold, gold = f, x, g
        evals = 0
        if not failed:
            search = _LineSearch(stpmax)
            stp, task = search.start(f, gd0, stp)
            while task == "FG":
                if evals >= maxls:
                    break
                # (clipped: rounding must not step outside the box)
                xt = xbar.copy() if stp == 1.0 else np.minimum(np.maximum(stp * d + xold,
                                                                          box.lo), box.hi)
                x, f, g = xt, *_evaluate(fun, xt)
                nfev += 1
                evals += 1
                gd = _dot(g, d)
                stp, task = search.step(stp, f, gd)
            failed = task != "CONVERGENCE" and task != "WARNING"
        if failed:
            x, f, g = xold, fold, gold
            if mem.col == 0:
                message = "ABNORMAL_TERMINATION_IN_LNSRCH"
                break
            mem.reset()  # refresh the memory and start again from the steepest descent
            continue
        nit += 1
        if nit >= maxiter:
            message = "STOP: TOTAL NO. OF ITERATIONS REACHED LIMIT"
            break
        if nfev > maxfun:
            message = "STOP: TOTAL NO. OF F,G EVALUATIONS EXCEEDS LIMIT"
            break
        if box.projected_gradient_norm(x, g) <= gtol:
            message = "CONVERGENCE: NORM_OF_PROJECTED_GRADIENT_<=_PGTOL"
            break
        if fold - f <= ftol * max(abs(fold), abs(f), 1.0):
            message = "CONVERGENCE: REL_REDUCTION_OF_F_<=_FACTR*EPSMCH"
            break
        # s = stp d, y = the change of gradient; s . y from the slopes along d, as
        # L-BFGS-B does. The update is skipped where the curvature is too small.
        y = g - gold
        sy = (gd - gd0) * stp
        if sy > _EPS * (-gd0 * stp):
            mem.add(stp * d, y, sy, _dot(y, y), stp * stp * dnorm * dnorm)
    return Result(x, float(f), g, nit, nfev, message)


def _evaluate(fun, x):
    f, g = fun(x)
    return float(f), np.array(g, dtype=float).ravel()


class _Box:
    """The bounds, and what L-BFGS-B asks of them."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray):
        self.lo, self.hi = lo, hi
        self.has_lo, self.has_hi = np.isfinite(lo), np.isfinite(hi)
        self.bounded = self.has_lo | self.has_hi
        self.fixed = self.has_lo & self.has_hi & (lo == hi)
        self.constrained = bool(self.bounded.any())
        self.boxed = bool((self.has_lo & self.has_hi).all())

    def projected_gradient_norm(self, x, g) -> float:
        pg = np.where(g < 0.0, np.where(self.has_hi, np.maximum(x - self.hi, g), g),
                      np.where(self.has_lo, np.minimum(x - self.lo, g), g))
        return float(np.max(np.abs(pg))) if pg.size else 0.0

    def max_step(self, x, d) -> float:
        """Largest step along ``d`` from ``x`` inside the box (the line search's bound):
        0 if ``d`` leaves the box at once."""
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(d < 0.0, (self.lo - x) / d, np.where(d > 0.0, (self.hi - x) / d, np.inf))
        m = float(r.min()) if r.size else np.inf  # an infinite bound gives inf
        return 0.0 if m <= 0.0 else min(m, _BIG)


class _Memory:
    """The limited-memory matrix ``B = theta I - W M W^T``, ``W = [Y^T, theta S^T]``,
    and its inverse ``H``.

    ``M = [-D, L^T; L, theta S^T S]^-1`` (``D = diag(s_i . y_i)``, ``L`` the strictly
    lower triangle of ``S^T Y``) is kept explicitly (at most 2m x 2m), through the block
    inverse with ``T = theta S^T S + L D^-1 L^T``; ``H`` in the compact form of Byrd,
    Nocedal & Schnabel (1994), ``H = g I + [S, g Y] [R^-T (D + g Y^T Y) R^-1, -R^-T;
    -R^-1, 0] [S^T; g Y^T]`` with ``g = 1 / theta`` and ``R`` the upper triangle of
    ``S^T Y``. Products with either are a few ``einsum`` calls."""

    def __init__(self, m: int, n: int):
        self.m, self.n = m, n
        self.reset()

    def reset(self) -> None:
        self.S = np.zeros((0, self.n))  # rows s_i, oldest first
        self.Y = np.zeros((0, self.n))
        self.SY = np.zeros((0, 0))  # SY[i, k] = s_i . y_k
        self.SS = np.zeros((0, 0))
        self.YY = np.zeros((0, 0))
        self.theta = 1.0
        self.M = np.zeros((0, 0))
        self.Rinv = self.A11 = np.zeros((0, 0))

    @property
    def col(self) -> int:
        return len(self.S)

    def add(self, s: np.ndarray, y: np.ndarray, sy: float, yy: float, ss: float) -> None:
        """A new pair, with ``s . y``, ``y . y`` and ``s . s``."""
        S, Y, SY, SS, YY, Rinv = self.S, self.Y, self.SY, self.SS, self.YY, self.Rinv
        if len(S) == self.m:
            S, Y, SY, SS, YY = S[1:], Y[1:], SY[1:, 1:], SS[1:, 1:], YY[1:, 1:]
            Rinv = Rinv[1:, 1:]  # the trailing block of a triangular inverse
        k = len(S)
        both = np.concatenate([S, Y])
        ds = np.einsum("kn,n->k", both, s)  # (s_i . s, y_i . s)
        dy = np.einsum("kn,n->k", both, y)  # (s_i . y, y_i . y)
        self.SY = _bordered(SY, ds[k:], dy[:k], sy)  # row: s_new . y_j; column: s_i . y_new
        self.SS = _bordered(SS, ds[:k], ds[:k], ss)
        self.YY = _bordered(YY, dy[k:], dy[k:], yy)
        self.S, self.Y = np.vstack([S, s]), np.vstack([Y, y])
        self.theta = yy / sy
        # R^-1 bordered: [R, r; 0, sy]^-1 = [R^-1, -R^-1 r / sy; 0, 1 / sy].
        self.Rinv = _bordered(Rinv, np.zeros(k), -np.einsum("ij,j->i", Rinv, dy[:k]) / sy,
                              1.0 / sy)
        if not self._factor():
            self.reset()  # not positive definite (rounding): start the memory again

    def _factor(self) -> bool:
        col, th = self.col, self.theta
        d = self.SY.diagonal()
        dinv = 1.0 / d
        L = self.SY * _strict_lower(col)
        LD = L * dinv  # L D^-1
        Tinv = _spd_solve(th * self.SS + _mm(LD, L.T), np.eye(col))
        Rinv = self.Rinv  # (finite: s . y > 0 for every pair kept)
        if Tinv is None:
            return False
        TLD = _mm(Tinv, LD)  # T^-1 L D^-1
        top = _mm(LD.T, TLD) - np.diag(dinv)
        self.M = np.concatenate([np.concatenate([top, TLD.T], 1),
                                 np.concatenate([TLD, Tinv], 1)], 0)
        mid = self.YY / th + np.diag(d)
        self.A11 = _mm(Rinv.T, _mm(mid, Rinv))
        return True

    def wt(self, v: np.ndarray) -> np.ndarray:
        """``W^T v``: ``(Y v, theta S v)``."""
        return np.concatenate([np.einsum("kn,n->k", self.Y, v),
                               self.theta * np.einsum("kn,n->k", self.S, v)])

    def w_row(self, i: int) -> np.ndarray:
        """Row ``i`` of ``W``."""
        return np.concatenate([self.Y[:, i], self.theta * self.S[:, i]])

    def w_times(self, v: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """``W v`` on ``rows``."""
        col = self.col
        return (np.einsum("k,kn->n", v[:col], self.Y[:, rows])
                + np.einsum("k,kn->n", self.theta * v[col:], self.S[:, rows]))

    def mv(self, v: np.ndarray) -> np.ndarray:
        """``M v``."""
        return np.add.reduce(self.M * v, 1)

    def middle_inverse(self) -> np.ndarray:
        """``M^-1 = [-D, L^T; L, theta S^T S]``."""
        col = self.col
        L = self.SY * _strict_lower(col)
        K = np.empty((2 * col, 2 * col))
        K[:col, :col] = -np.diag(np.diag(self.SY))
        K[:col, col:] = L.T
        K[col:, :col] = L
        K[col:, col:] = self.theta * self.SS
        return K

    def inverse_times(self, v: np.ndarray) -> np.ndarray:
        """``H v = B^-1 v`` (compact form); ``v`` of shape (n,) or (n, k)."""
        gam = 1.0 / self.theta
        if v.ndim == 1:
            a = np.add.reduce(self.S * v, 1)
            b = gam * np.add.reduce(self.Y * v, 1)
            u1 = np.add.reduce(self.A11 * a, 1) - np.add.reduce(self.Rinv.T * b, 1)
            u2 = -np.add.reduce(self.Rinv * a, 1)
            return (gam * v + np.add.reduce(u1[:, None] * self.S, 0)
                    + gam * np.add.reduce(u2[:, None] * self.Y, 0))
        a = _mm(self.S, v)
        b = gam * _mm(self.Y, v)
        u1 = _mm(self.A11, a) - _mm(self.Rinv.T, b)
        u2 = -_mm(self.Rinv, a)
        return gam * v + _mm(self.S.T, u1) + gam * _mm(self.Y.T, u2)

    def inverse_columns(self, idx: np.ndarray) -> np.ndarray:
        """Columns ``idx`` of ``H``, shape (n, len(idx))."""
        gam = 1.0 / self.theta
        a = self.S[:, idx]
        u1 = _mm(self.A11, a) - gam * _mm(self.Rinv.T, self.Y[:, idx])
        u2 = -_mm(self.Rinv, a)
        out = _mm(self.S.T, u1) + gam * _mm(self.Y.T, u2)
        out[idx, np.arange(len(idx))] += gam
        return out


def _mm(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` of small matrices as a broadcast product summed in order (no BLAS;
    faster than einsum at these sizes)."""
    return np.add.reduce(a[:, :, None] * b[None, :, :], 1)


_LOWER: dict[int, np.ndarray] = {}


def _strict_lower(n: int) -> np.ndarray:
    """The strictly lower triangle's mask (as 0 / 1), n x n."""
    if n not in _LOWER:
        _LOWER[n] = np.tri(n, n, -1)
    return _LOWER[n]


def _bordered(a: np.ndarray, row: np.ndarray, col: np.ndarray, corner: float) -> np.ndarray:
    """``[[a, col], [row, corner]]`` (a new last row and column)."""
    k = len(a)
    out = np.empty((k + 1, k + 1))
    out[:k, :k] = a
    out[k, :k] = row
    out[:k, k] = col
    out[k, k] = corner
    return out


def _spd_solve(a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """``a^-1 b`` for a small symmetric positive-definite ``a`` (``b`` a vector or a
    matrix) by Gauss-Jordan without pivoting, numpy rows (no LAPACK); None if a pivot
    is not positive."""
    n = len(a)
    if n == 1:
        return b / a[0, 0] if a[0, 0] > 0.0 else None
    A = np.concatenate([a, b.reshape(n, -1)], axis=1)
    for k in range(n):
        piv = A[k, k]
        if not piv > 0.0:
            return None
        row = A[k] / piv
        A -= np.multiply.outer(A[:, k], row)
        A[k] = row
    return A[:, n:].reshape(b.shape)


def _cauchy(x, g, box: _Box, mem: _Memory):
    """The generalized Cauchy point ``xc``, ``c = W^T (xc - x)`` and which variables are
    free there (cauchy)."""
    n = x.size
    neg = -g
    gap_lo, gap_hi = x - box.lo, box.hi - x  # inf where there is no bound
    # At a bound the gradient pushes against: held there (lo == hi: always); the rest
    # is free, but a bounded variable with a zero gradient does not move along the path.
    active = box.fixed | ((gap_lo <= 0.0) & (neg <= 0.0)) | ((gap_hi <= 0.0) & (neg >= 0.0))
    held = active | (box.bounded & (neg == 0.0))
    d = np.where(held, 0.0, neg)
    # Breakpoints: where a moving variable meets its bound along d (inf: never).
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(neg < 0.0, gap_lo / -neg, np.where(neg > 0.0, gap_hi / neg, np.inf))
    t[held] = np.inf
    breaks = np.flatnonzero(t < np.inf)
    bnded = not bool(np.any((t == np.inf) & (d != 0.0)))
    free = ~active
    xc = x.copy()
    col = mem.col
    if held.all():
        return xc, np.zeros(2 * col), free
    theta = mem.theta
    f1 = -_dot(d, d)
    f2 = -theta * f1
    f2_org = f2
    c = np.zeros(2 * col)
    if col:
        p = mem.wt(d)
        f2 -= _dot(mem.mv(p), p)
    dtm = -f1 / f2
    tsum = 0.0
    all_fixed = False
    if len(breaks) and dtm >= float(t[breaks].min()):  # (else it stops before the first)
        order = breaks[np.argsort(t[breaks], kind="stable")]
        nleft = len(order)
        tj = 0.0
        for ibp in order.tolist():
            tj0, tj = tj, float(t[ibp])
            dt = tj - tj0
            if dtm < dt:
                break
            tsum += dt
            nleft -= 1
            dibp = float(d[ibp])
            d[ibp] = 0.0
            if dibp > 0.0:
                zibp = float(box.hi[ibp] - x[ibp])
                xc[ibp] = box.hi[ibp]
            else:
                zibp = float(box.lo[ibp] - x[ibp])
                xc[ibp] = box.lo[ibp]
            free[ibp] = False
            if nleft == 0 and len(breaks) == n:
                dtm = dt
                all_fixed = True
                break
            dibp2 = dibp * dibp
            f1 = f1 + dt * f2 + dibp2 - theta * dibp * zibp
            f2 = f2 - theta * dibp2
            if col:
                c += dt * p
                wbp = mem.w_row(ibp)
                v = mem.mv(wbp)
                wmc, wmp, wmw = _dot(c, v), _dot(p, v), _dot(wbp, v)
                p -= dibp * wbp
                f1 += dibp * wmc
                f2 += 2.0 * dibp * wmp - dibp2 * wmw
            f2 = max(_EPS * f2_org, f2)
            if nleft > 0:
                dtm = -f1 / f2
            elif bnded:
                f1 = f2 = dtm = 0.0
            else:
                dtm = -f1 / f2
    if not all_fixed:
        dtm = max(dtm, 0.0)
        tsum += dtm
        xc += tsum * d
    if col:
        c += dtm * p
    return xc, c, free


def _subspace(x, g, xc, c, free: np.ndarray, box: _Box, mem: _Memory) -> np.ndarray:
    """The minimiser of the quadratic model over the free variables, from ``xc``
    (cmprlb + subsm), projected onto the box as L-BFGS-B 3.0 does."""
    theta = mem.theta
    if free.all():
        # Z = I: the model's unconstrained minimiser x - B^-1 g, whatever xc is.
        du = (x - mem.inverse_times(g)) - xc
    else:
        idx = np.flatnonzero(free)
        held = np.flatnonzero(~free)
        # r = -Z^T (g + B (xc - x)), B = theta I - W M W^T, c = W^T (xc - x).
        r = -g[idx] - theta * (xc[idx] - x[idx]) + mem.w_times(mem.mv(c), idx)
        du = np.zeros_like(x)
        if len(held) <= 2 * mem.col:
            # (B_FF)^-1 r = (H q)_F - H_FA (H_AA)^-1 (H q)_A, q = r on F and 0 on A
            # (the block inverse: few held variables, few small products).
            q = np.zeros_like(x)
            q[idx] = r
            hq = mem.inverse_times(q)
            ha = mem.inverse_columns(held)  # columns H e_a
            lam = _spd_solve(ha[held], hq[held])  # (H_AA: a principal block of H > 0)
            du[idx] = hq[idx] if lam is None else hq[idx] - np.einsum("fa,a->f", ha[idx], lam)
        else:
            # (Z^T B Z)^-1 r = r / theta + U (M^-1 - U^T U / theta)^-1 U^T r / theta^2,
            # U = Z^T W (Sherman-Morrison-Woodbury on the free rows).
            U = np.concatenate([mem.Y[:, idx], theta * mem.S[:, idx]])  # (2 col, nf)
            A = mem.middle_inverse() - np.einsum("an,bn->ab", U, U) / theta
            w = _solve(A, np.einsum("an,n->a", U, r))
            du[idx] = r / theta if w is None else r / theta + np.einsum(
                "a,an->n", w, U) / (theta * theta)
    # Projection onto the box; the backtracked step if that is not a descent direction.
    step = xc + du
    proj = np.minimum(np.maximum(step, box.lo), box.hi)
    hit = free & box.bounded & ((proj == box.lo) | (proj == box.hi))
    if not hit.any() or _dot(proj - x, g) <= 0.0:
        return np.where(free, proj, xc)
    alpha, block = 1.0, -1
    for i in np.flatnonzero(free & box.bounded & (du != 0.0)).tolist():
        dk = float(du[i])
        if dk < 0.0 and box.has_lo[i]:
            gap = float(box.lo[i] - xc[i])
            t = 0.0 if gap >= 0.0 else (gap / dk if dk * alpha < gap else alpha)
        elif dk > 0.0 and box.has_hi[i]:
            gap = float(box.hi[i] - xc[i])
            t = 0.0 if gap <= 0.0 else (gap / dk if dk * alpha > gap else alpha)
        else:
            continue
        if t < alpha:
            alpha, block = t, i
    out = xc.copy()
    if alpha < 1.0 and block >= 0:
        out[block] = box.hi[block] if du[block] > 0.0 else box.lo[block]
        du = du.copy()
        du[block] = 0.0
    return np.where(free, out + alpha * du, xc)


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """``A^-1 b`` by Gaussian elimination with partial pivoting, rows as numpy vectors
    (no LAPACK); None if singular."""
    n = len(b)
    M = np.concatenate([np.array(A, dtype=float), np.asarray(b, dtype=float)[:, None]], 1)
    for k in range(n):
        piv = k + int(np.argmax(np.abs(M[k:, k])))
        if M[piv, k] == 0.0:
            return None
        if piv != k:
            M[[k, piv]] = M[[piv, k]]
        if k + 1 < n:
            f = M[k + 1:, k] / M[k, k]
            M[k + 1:, k:] -= f[:, None] * M[k, k:]
    out = np.zeros(n)
    for i in range(n - 1, -1, -1):
        out[i] = (M[i, n] - float(np.sum(M[i, i + 1:n] * out[i + 1:]))) / M[i, i]
    return out


class _LineSearch:
    """Moré & Thuente's line search (MINPACK-2 dcsrch / dcstep), ``stpmin = 0``."""

    def __init__(self, stpmax: float):
        self.stpmax = stpmax

    def start(self, f: float, g: float, stp: float) -> tuple[float, str]:
        if stp > self.stpmax or g >= 0.0:
            return stp, "ERROR"
        self.brackt = False
        self.stage = 1
        self.finit, self.ginit = f, g
        self.gtest = _LS_FTOL * g
        self.width = self.stpmax
        self.width1 = 2.0 * self.width
        self.stx, self.fx, self.gx = 0.0, f, g
        self.sty, self.fy, self.gy = 0.0, f, g
        self.stmin, self.stmax = 0.0, stp + 4.0 * stp
        return stp, "FG"

    def step(self, stp: float, f: float, g: float) -> tuple[float, str]:
        """The next trial step after ``f``, ``g`` (value and slope at ``stp``), and
        ``"FG"`` (evaluate there), ``"CONVERGENCE"`` or ``"WARNING"`` (stop at ``stp``)."""
        ftest = self.finit + stp * self.gtest
        if self.stage == 1 and f <= ftest and g >= 0.0:
            self.stage = 2
        task = "FG"
        if self.brackt and (stp <= self.stmin or stp >= self.stmax):
            task = "WARNING"  # rounding errors prevent progress
        if self.brackt and self.stmax - self.stmin <= _LS_XTOL * self.stmax:
            task = "WARNING"
        if stp == self.stpmax and f <= ftest and g <= self.gtest:
            task = "WARNING"
        if stp == 0.0 and (f > ftest or g >= self.gtest):
            task = "WARNING"
        if f <= ftest and abs(g) <= _LS_GTOL * -self.ginit:
            task = "CONVERGENCE"
        if task != "FG":
            return stp, task
        if self.stage == 1 and f <= self.fx and f > ftest:
            gt = self.gtest
            stx, fxm, gxm, sty, fym, gym, stp, self.brackt = _dcstep(
                self.stx, self.fx - self.stx * gt, self.gx - gt,
                self.sty, self.fy - self.sty * gt, self.gy - gt,
                stp, f - stp * gt, g - gt, self.brackt, self.stmin, self.stmax)
            self.stx, self.sty = stx, sty
            self.fx, self.fy = fxm + stx * gt, fym + sty * gt
            self.gx, self.gy = gxm + gt, gym + gt
        else:
            (self.stx, self.fx, self.gx, self.sty, self.fy, self.gy, stp,
             self.brackt) = _dcstep(self.stx, self.fx, self.gx, self.sty, self.fy, self.gy,
                                    stp, f, g, self.brackt, self.stmin, self.stmax)
        if self.brackt:
            if abs(self.sty - self.stx) >= 0.66 * self.width1:
                stp = self.stx + 0.5 * (self.sty - self.stx)
            self.width1 = self.width
            self.width = abs(self.sty - self.stx)
            self.stmin, self.stmax = _fmin(self.stx, self.sty), _fmax(self.stx, self.sty)
        else:
            self.stmin = stp + 1.1 * (stp - self.stx)
            self.stmax = stp + 4.0 * (stp - self.stx)
        stp = _fmin(_fmax(stp, 0.0), self.stpmax)
        if self.brackt and (stp <= self.stmin or stp >= self.stmax
                            or self.stmax - self.stmin <= _LS_XTOL * self.stmax):
            stp = self.stx
        return stp, "FG"


def _cubic(fa: float, da: float, ta: float, fb: float, db: float, tb: float,
           clamp: bool = False) -> tuple[float, float]:
    """``theta`` and ``|gamma|`` of the cubic through values ``fa``, ``fb`` and slopes
    ``da``, ``db`` at steps ``ta``, ``tb`` (dcstep's scaled form). A negative
    discriminant gives NaN (as C's sqrt: the step that follows is then fmax'ed away),
    or 0 with ``clamp``."""
    theta = 3.0 * (fa - fb) / (tb - ta) + da + db
    s = max(abs(theta), abs(da), abs(db))
    disc = (theta / s) ** 2 - (da / s) * (db / s)
    if clamp:
        disc = max(0.0, disc)
    return theta, s * math.sqrt(disc) if disc >= 0.0 else math.nan


def _fmax(a: float, b: float) -> float:
    """C's fmax: a NaN argument is ignored."""
    return b if a != a else (a if b != b else max(a, b))


def _fmin(a: float, b: float) -> float:
    return b if a != a else (a if b != b else min(a, b))


def _dcstep(stx, fx, dx, sty, fy, dy, stp, fp, dp, brackt, stpmin, stpmax):
    """One safeguarded step of the Moré-Thuente search: the new trial step and the
    interval of uncertainty (MINPACK-2 dcstep)."""
    sgnd = dp * math.copysign(1.0, dx)
    if fp > fx:  # higher value: the minimum is bracketed
        theta, gamma = _cubic(fx, dx, stx, fp, dp, stp)
        if stp < stx:
            gamma = -gamma
        p = (gamma - dx) + theta
        q = ((gamma - dx) + gamma) + dp
        stpc = stx + (p / q) * (stp - stx)
        stpq = stx + ((dx / ((fx - fp) / (stp - stx) + dx)) / 2.0) * (stp - stx)
        stpf = stpc if abs(stpc - stx) < abs(stpq - stx) else stpc + (stpq - stpc) / 2.0
        brackt = True
    elif sgnd < 0.0:  # lower value, slopes of opposite signs: bracketed
        theta, gamma = _cubic(fx, dx, stx, fp, dp, stp)
        if stp > stx:
            gamma = -gamma
        p = (gamma - dp) + theta
        q = ((gamma - dp) + gamma) + dx
        stpc = stp + (p / q) * (stx - stp)
        stpq = stp + (dp / (dp - dx)) * (stx - stp)
        stpf = stpc if abs(stpc - stp) > abs(stpq - stp) else stpq
        brackt = True
    elif abs(dp) < abs(dx):  # lower value, same signs, the slope's size decreases
        # (gamma = 0 only where the cubic does not tend to infinity along the step)
        theta, gamma = _cubic(fx, dx, stx, fp, dp, stp, clamp=True)
        if stp > stx:
            gamma = -gamma
        p = (gamma - dp) + theta
        q = (gamma + (dx - dp)) + gamma
        r = p / q
        if r < 0.0 and gamma != 0.0:
            stpc = stp + r * (stx - stp)
        elif stp > stx:
            stpc = stpmax
        else:
            stpc = stpmin
        stpq = stp + (dp / (dp - dx)) * (stx - stp)
        if brackt:
            stpf = stpc if abs(stpc - stp) < abs(stpq - stp) else stpq
            if stp > stx:
                stpf = _fmin(stp + 0.66 * (sty - stp), stpf)
            else:
                stpf = _fmax(stp + 0.66 * (sty - stp), stpf)
        else:
            stpf = stpc if abs(stpc - stp) > abs(stpq - stp) else stpq
            stpf = _fmax(stpmin, _fmin(stpmax, stpf))
    else:  # lower value, same signs, the slope does not decrease
        if brackt:
            theta, gamma = _cubic(fp, dp, stp, fy, dy, sty)
            if stp > sty:
                gamma = -gamma
            p = (gamma - dp) + theta
            q = ((gamma - dp) + gamma) + dy
            stpf = stp + (p / q) * (sty - stp)
        elif stp > stx:
            stpf = stpmax
        else:
            stpf = stpmin
    if fp > fx:
        sty, fy, dy = stp, fp, dp
    else:
        if sgnd < 0.0:
            sty, fy, dy = stx, fx, dx
        stx, fx, dx = stp, fp, dp
    return stx, fx, dx, sty, fy, dy, stpf, brackt
