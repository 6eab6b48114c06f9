"""Compiled inner loops of :func:`flutter_gym.analysis.flutter_boundary`.

Plain compiled functions (``cached_njit``) of arrays, generic in the number of modes:

- :func:`stable_equilibria`: the starts of :func:`~flutter_gym.analysis.equilibria`
  (plus given random ones) at several ``lam``, the damped batched Newton, the residual test,
  deduplication and the stability test, in one call;
- :func:`track_branch`: pseudo-arclength tracking of one stable branch in ``lam`` with the
  loss of stability located by Brent's method on the arclength;
- :func:`flat_plate_lam`: the flat plate's linear flutter ``lam`` (grid, then Brent).

Eigenvalues come from LAPACK (``dgeev``; ``dggev`` for the buckling analysis), called
through ``scipy.linalg.cython_lapack`` as named external symbols, so the functions cache.
"""

from __future__ import annotations

import cmath
import math

import llvmlite.binding as _llvm
import numpy as np
from numba import types
from numba.extending import get_cython_function_address

from .cache import cached_njit

for _name in ("dgeev", "dggev"):
    _llvm.add_symbol(f"flutter_gym_{_name}", get_cython_function_address("scipy.linalg.cython_lapack", _name))
_dgeev = types.ExternalFunction("flutter_gym_dgeev", types.void(*([types.voidptr] * 14)))
_dggev = types.ExternalFunction("flutter_gym_dggev", types.void(*([types.voidptr] * 17)))

#: Status of :func:`track_branch`.
TRACK_LOST, TRACK_LOSS, TRACK_LEFT, TRACK_STEPS, TRACK_BRENT_FAILED = 0, 1, 2, 3, 4


# --------------------------------------------------------------------------------------
# Linear algebra
# --------------------------------------------------------------------------------------


@cached_njit
def _eigvals(a, wr, wi):
    """Eigenvalues ``wr + i wi`` of the square ``a`` (not modified); False if LAPACK fails."""
    n = a.shape[0]
    at = a.T.copy()  # C order of a^T = Fortran order of a
    job = np.array([78], np.uint8)  # 'N'
    ni = np.array([n], np.int32)
    one = np.array([1], np.int32)
    lw = np.array([8 * n + 8], np.int32)
    work = np.empty(8 * n + 8)
    dummy = np.empty(1)
    info = np.zeros(1, np.int32)
    # LAPACK through ctypes pointers: numba types this call, mypy cannot
    _dgeev(
        job.ctypes,
        job.ctypes,
        ni.ctypes,
        at.ctypes,
        ni.ctypes,
        wr.ctypes,
        wi.ctypes,  # type: ignore[call-overload]
        dummy.ctypes,
        one.ctypes,
        dummy.ctypes,
        one.ctypes,
        work.ctypes,
        lw.ctypes,
        info.ctypes,
    )
    return info[0] == 0


@cached_njit
def _geneig(a, b, sr, si, v):
    """``a v = s b v`` as ``scipy.linalg.eig(a, b)``: eigenvalues ``sr + i si`` and unit
    eigenvectors ``v`` (complex, columns); False if LAPACK fails."""
    n = a.shape[0]
    at = a.T.copy()
    bt = b.T.copy()
    jn = np.array([78], np.uint8)  # 'N'
    jv = np.array([86], np.uint8)  # 'V'
    ni = np.array([n], np.int32)
    one = np.array([1], np.int32)
    alphar = np.empty(n)
    alphai = np.empty(n)
    beta = np.empty(n)
    dummy = np.empty(1)
    vr = np.empty((n, n))  # Fortran layout: vr[j, i] is component i of vector j
    lw = np.array([16 * n + 16], np.int32)
    work = np.empty(16 * n + 16)
    info = np.zeros(1, np.int32)
    _dggev(
        jn.ctypes,
        jv.ctypes,
        ni.ctypes,
        at.ctypes,
        ni.ctypes,
        bt.ctypes,
        ni.ctypes,
        alphar.ctypes,  # type: ignore[call-overload]
        alphai.ctypes,
        beta.ctypes,
        dummy.ctypes,
        one.ctypes,
        vr.ctypes,
        ni.ctypes,
        work.ctypes,
        lw.ctypes,
        info.ctypes,
    )
    if info[0] != 0:
        return False
    only_real = True
    for j in range(n):
        if beta[j] != 0.0:
            sr[j] = alphar[j] / beta[j]
            si[j] = alphai[j] / beta[j]
        elif alphar[j] != 0.0 or alphai[j] != 0.0:
            sr[j] = np.inf
            si[j] = 0.0
        else:
            sr[j] = np.nan
            si[j] = np.nan if alphai[j] != 0.0 else 0.0
        if si[j] != 0.0:
            only_real = False
    for j in range(n):
        for i in range(n):
            v[i, j] = vr[j, i]
    if not only_real:
        # a complex pair is stored as (real part, imaginary part) in consecutive columns
        for j in range(n - 1):
            if si[j] > 0.0 or si[j + 1] < 0.0:
                for i in range(n):
                    v[i, j] = complex(vr[j, i], vr[j + 1, i])
                    v[i, j + 1] = complex(vr[j, i], -vr[j + 1, i])
    for j in range(n):
        nrm = 0.0
        for i in range(n):
            nrm += v[i, j].real ** 2 + v[i, j].imag ** 2
        nrm = math.sqrt(nrm)
        for i in range(n):
            v[i, j] /= nrm
    return True


@cached_njit
def _solve_pivot(J, rhs, out):
    """``out = J^-1 rhs`` by Gaussian elimination with partial pivoting (``J``, ``rhs``
    overwritten); False if a pivot vanishes."""
    n = rhs.shape[0]
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(J[r, c]) > abs(J[p, c]):
                p = r
        if J[p, c] == 0.0 or not math.isfinite(J[p, c]):
            return False
        if p != c:
            for j in range(n):
                tmp = J[c, j]
                J[c, j] = J[p, j]
                J[p, j] = tmp
            tmp = rhs[c]
            rhs[c] = rhs[p]
            rhs[p] = tmp
        for r in range(c + 1, n):
            m = J[r, c] / J[c, c]
            if m != 0.0:
                for j in range(c, n):
                    J[r, j] -= m * J[c, j]
                rhs[r] -= m * rhs[c]
    for c in range(n - 1, -1, -1):
        acc = rhs[c]
        for j in range(c + 1, n):
            acc -= J[c, j] * out[j]
        out[c] = acc / J[c, c]
    return True


# --------------------------------------------------------------------------------------
# The static problem F(a) = K a + cubic a (s2 . a^2) - b
# --------------------------------------------------------------------------------------


@cached_njit
def _static_resid(k, b, cubic, s2, x, f):
    S = 0.0
    for s in range(x.shape[0]):
        S += s2[s] * x[s] * x[s]
    fm = 0.0
    for r in range(x.shape[0]):
        g = 0.0
        for s in range(x.shape[0]):
            g += k[r, s] * x[s]
        f[r] = g + cubic[r] * x[r] * S - b[r]
        fm = max(fm, abs(f[r]))
    return fm


@cached_njit
def _static_jac(k, cubic, s2, a, jac):
    n = a.shape[0]
    S = 0.0
    for s in range(n):
        S += s2[s] * a[s] * a[s]
    for r in range(n):
        for s in range(n):
            jac[r, s] = k[r, s] + 2.0 * (cubic[r] * a[r]) * (s2[s] * a[s])
        jac[r, r] += cubic[r] * S


@cached_njit
def _max_real(jac, delta):
    """``max Re (-delta + sqrt(delta^2 - 4 k)) / 2`` over the eigenvalues ``k`` of ``jac``."""
    n = jac.shape[0]
    wr = np.empty(n)
    wi = np.empty(n)
    if not _eigvals(jac, wr, wi):
        return np.nan
    best = -np.inf
    for i in range(n):
        z = cmath.sqrt(complex(delta * delta - 4.0 * wr[i], -4.0 * wi[i]))
        best = max(best, (-delta + z.real) / 2.0)
    return best


@cached_njit
def _inf_norms(k, b):
    """``(|K|_inf, |b|_inf)``: the largest absolute row sum of ``k`` and the largest |b_r|."""
    n = b.shape[0]
    kn = 0.0
    bn = 0.0
    for r in range(n):
        row = 0.0
        for s in range(n):
            row += abs(k[r, s])
        kn = max(kn, row)
        bn = max(bn, abs(b[r]))
    return kn, bn


@cached_njit
def _newton(k, bb, cubic, s2, x, max_iter, rtol):
    """Damped Newton on ``F(x) = K x + cubic * x * (s2 . x^2) - b = 0`` in place: steps capped
    at 2 max(1, |x|_inf) and halved (up to 4 times) while |F|_inf does not decrease; stops at
    |F|_inf <= rtol (1 + |K| |x| + |b|) or a step below 1e-15 (1 + |x|). Returns |F|_inf."""
    n = x.shape[0]
    J = np.empty((n, n))
    f = np.empty(n)
    ft = np.empty(n)
    rhs = np.empty(n)
    d = np.empty(n)
    xt = np.empty(n)
    kn, bn = _inf_norms(k, bb)
    fm = _static_resid(k, bb, cubic, s2, x, f)
    for _it in range(max_iter):
        xn = 0.0
        for r in range(n):
            xn = max(xn, abs(x[r]))
        if fm <= rtol * (1.0 + kn * xn + bn) or not math.isfinite(fm):
            break
        S = 0.0
        for s in range(n):
            S += s2[s] * x[s] * x[s]
        for r in range(n):
            for s in range(n):
                J[r, s] = k[r, s] + 2.0 * cubic[r] * x[r] * s2[s] * x[s]
            J[r, r] += cubic[r] * S
            rhs[r] = -f[r]
        if not _solve_pivot(J, rhs, d):
            break
        dn = 0.0
        for r in range(n):
            dn = max(dn, abs(d[r]))
        cap = 2.0 * max(1.0, xn)
        if dn > cap:
            for r in range(n):
                d[r] *= cap / dn
            dn = cap
        fmt = fm
        for half in range(5):
            for r in range(n):
                xt[r] = x[r] + d[r]
            fmt = _static_resid(k, bb, cubic, s2, xt, ft)
            if fmt < fm or half == 4:
                break
            for r in range(n):
                d[r] *= 0.5
            dn *= 0.5
        for r in range(n):
            x[r] = xt[r]
            f[r] = ft[r]
        fm = fmt
        if dn <= 1e-15 * (1.0 + xn):
            break
    return fm


@cached_njit
def _starts(k, b, cubic, s2, rz, ru, rzmax, out):
    """The starts of ``equilibria._starts`` (rows of ``out``, which needs
    ``6 + 4 n + rz.shape[0]`` rows); returns their number. The random ones are
    ``amp_ref * ru[i] * rz[i] / rzmax[i]``."""
    n = b.shape[0]
    cnt = 0
    for i in range(n):
        out[cnt, i] = 0.0
    cnt += 1
    any_b = False
    for i in range(n):
        if b[i] != 0.0:
            any_b = True
    if any_b:
        kk = k.copy()
        rhs = b.copy()
        if _solve_pivot(kk, rhs, out[cnt]):
            cnt += 1
    # buckling analysis: -K v = sigma diag(cubic) v; +-sqrt(max(Re sigma, 1/4) / u^T diag(s2) u) u
    sr = np.empty(n)
    si = np.empty(n)
    v = np.empty((n, n), np.complex128)
    cmat = np.zeros((n, n))
    for i in range(n):
        cmat[i, i] = cubic[i]
    amp_ref = 0.5
    part = np.empty(n)
    if _geneig(-k, cmat, sr, si, v):
        for j in range(n):
            if not sr[j] > 0.0:
                continue
            for which in range(2):
                norm = 0.0
                pmax = 0.0
                for i in range(n):
                    part[i] = v[i, j].real if which == 0 else v[i, j].imag
                    norm += s2[i] * (part[i] * part[i])
                    pmax = max(pmax, abs(part[i]))
                if norm <= 1e-24:
                    continue
                scale = math.sqrt(max(abs(sr[j]), 0.25) / norm)
                amp_ref = max(amp_ref, scale * pmax)
                for i in range(n):
                    out[cnt, i] = scale * part[i]
                    out[cnt + 1, i] = -scale * part[i]
                cnt += 2
    bmax = 0.0
    for i in range(n):
        bmax = max(bmax, abs(b[i]))
    amp_ref = max(amp_ref, np.cbrt(bmax / cubic[0]))
    for r in range(min(n, 2)):
        for sign in (1.0, -1.0):
            for i in range(n):
                out[cnt, i] = 0.0
            out[cnt, r] = sign * amp_ref
            cnt += 1
    for q in range(rz.shape[0]):
        for i in range(n):
            out[cnt, i] = amp_ref * ru[q] * rz[q, i] / rzmax[q]
        cnt += 1
    return cnt


@cached_njit
def stable_equilibria(
    ks,
    bs,
    deltas,
    cubic,
    s2,
    rz,
    ru,
    rzmax,
    max_iter,
    newton_rtol,
    residual_tol,
    dedup_tol,
    stability_tol,
    stop_at_first,
    out,
    counts,
):
    """The stable equilibria at each ``lam`` (``ks (L, n, n)``, ``bs (L, n)``, ``deltas (L,)``):
    every start of :func:`_starts` solved by :func:`_newton`, kept when finite with
    ``|F|_inf <= residual_tol (1 + |K| |a| + |b|)``, deduplicated (a root is new unless within
    ``dedup_tol (1 + |r|_inf)`` of a kept ``r``, in start order) and stable
    (``max Re < -stability_tol``). ``out (L, M, n)`` receives them, ``counts (L,)`` how many;
    with ``stop_at_first`` the ``lam`` after the first one with a stable equilibrium are
    skipped (count 0)."""
    n = bs.shape[1]
    rows = np.empty((6 + 4 * n + rz.shape[0], n))
    roots = np.empty((rows.shape[0], n))
    xs = np.empty((rows.shape[0], n))
    fms = np.empty(rows.shape[0])
    jac = np.empty((n, n))
    counts[:] = 0
    for li in range(ks.shape[0]):
        if stop_at_first and li > 0 and counts[li - 1] > 0:
            break
        k = ks[li]
        b = bs[li]
        cnt = _starts(k, b, cubic, s2, rz, ru, rzmax, rows)
        kn, bn = _inf_norms(k, b)
        # a start equal to an earlier one (a complex pair's two vectors give the same starts)
        # has the same result; with b = 0, F is odd and Newton from -x0 ends at exactly -x
        any_b = False
        for i in range(n):
            if b[i] != 0.0:
                any_b = True
        nroot = 0
        for q in range(cnt):
            src = -1
            sign = 1.0
            for e in range(q):
                same = True
                mirror = not any_b
                for i in range(n):
                    if rows[e, i] != rows[q, i]:
                        same = False
                    if rows[e, i] != -rows[q, i]:
                        mirror = False
                if same or mirror:
                    src = e
                    sign = 1.0 if same else -1.0
                    break
            x = xs[q]
            if src >= 0:
                for i in range(n):
                    x[i] = sign * xs[src, i]
                fm = fms[src]
            else:
                for i in range(n):
                    x[i] = rows[q, i]
                fm = _newton(k, b, cubic, s2, x, max_iter, newton_rtol)
            fms[q] = fm
            finite = True
            xn = 0.0
            for i in range(n):
                if not math.isfinite(x[i]):
                    finite = False
                xn = max(xn, abs(x[i]))
            if not finite or not fm <= residual_tol * (1.0 + kn * xn + bn):
                continue
            new = True
            for p in range(nroot):
                dist = 0.0
                rmax = 0.0
                for i in range(n):
                    dist = max(dist, abs(x[i] - roots[p, i]))
                    rmax = max(rmax, abs(roots[p, i]))
                if not dist > dedup_tol * (1.0 + rmax):
                    new = False
                    break
            if new:
                for i in range(n):
                    roots[nroot, i] = x[i]
                nroot += 1
        for p in range(nroot):
            _static_jac(k, cubic, s2, roots[p], jac)
            if _max_real(jac, deltas[li]) < -stability_tol:
                for i in range(n):
                    out[li, counts[li], i] = roots[p, i]
                counts[li] += 1


# --------------------------------------------------------------------------------------
# Tracking in y = (a, lam / scale)
# --------------------------------------------------------------------------------------


@cached_njit
def _kmat(g0, g1, gamma1, omega, lam, k):
    """``K(lam) = g0 + lam g1 + lam gamma1 omega^2 I`` into ``k``."""
    n = g0.shape[0]
    for r in range(n):
        for s in range(n):
            k[r, s] = g0[r, s] + lam * g1[r, s]
        k[r, r] += lam * gamma1 * omega**2


@cached_njit
def _lam_correct(g0, g1, gdiag1, p, bv1, cubic, s2, scale, y_pred, t, max_iter, y):
    """Newton on ``F(a, lam) = 0, t . (y - y_pred) = 0`` for ``y = (a, lam / scale)``; False if
    a pivot vanishes or ``y`` turns non-finite."""
    n = g0.shape[0]
    m = n + 1
    A = np.empty((m, m))
    rhs = np.empty(m)
    d = np.empty(m)
    for i in range(m):
        y[i] = y_pred[i]
    for _it in range(max_iter):
        lam = y[n] * scale
        S = 0.0
        for s in range(n):
            S += s2[s] * y[s] * y[s]
        arc = 0.0
        for i in range(m):
            arc += t[i] * (y[i] - y_pred[i])
        for r in range(n):
            fr = 0.0
            fl = 0.0
            for s in range(n):
                k = g0[r, s] + lam * g1[r, s]
                fr += k * y[s]
                fl += g1[r, s] * y[s]
                A[r, s] = k + 2.0 * cubic[r] * y[r] * s2[s] * y[s]
            A[r, r] += lam * gdiag1 + cubic[r] * S
            fr += lam * gdiag1 * y[r] + cubic[r] * y[r] * S - p[r] - lam * bv1[r]
            A[r, n] = scale * (fl + gdiag1 * y[r] - bv1[r])
            rhs[r] = -fr
        for i in range(m):
            A[n, i] = t[i]
        rhs[n] = -arc
        if not _solve_pivot(A, rhs, d):
            return False
        dm = 0.0
        ym = 0.0
        for i in range(m):
            y[i] += d[i]
            if not math.isfinite(y[i]):
                return False
            dm = max(dm, abs(d[i]))
            ym = max(ym, abs(y[i]))
        if dm <= 1e-13 * (1.0 + ym):
            return True
    return True


@cached_njit
def _correct(g0, g1, gamma1, omega, p, v1, cubic, s2, scale, max_iter, y_pred, t, y):
    """Corrector plus the residual test ``|F|_inf <= 1e-10 (1 + |K| |a| + |b|)``."""
    n = g0.shape[0]
    gdiag1 = gamma1 * omega**2
    bv1 = omega * v1
    if not _lam_correct(g0, g1, gdiag1, p, bv1, cubic, s2, scale, y_pred, t, max_iter, y):
        return False
    lam = y[n] * scale
    k = np.empty((n, n))
    _kmat(g0, g1, gamma1, omega, lam, k)
    b = p + lam * omega * v1
    f = np.empty(n)
    fm = _static_resid(k, b, cubic, s2, y[:n], f)
    kn, bn = _inf_norms(k, b)
    an = 0.0
    for r in range(n):
        an = max(an, abs(y[r]))
    return not fm > 1e-10 * (1.0 + kn * an + bn)


@cached_njit
def _max_real_y(g0, g1, gamma1, omega, cubic, s2, delta1, scale, y):
    n = g0.shape[0]
    lam = y[n] * scale
    k = np.empty((n, n))
    _kmat(g0, g1, gamma1, omega, lam, k)
    jac = np.empty((n, n))
    _static_jac(k, cubic, s2, y[:n], jac)
    return _max_real(jac, delta1 * math.sqrt(max(lam, 0.0)))


@cached_njit
def _ext_jac(g0, g1, gamma1, omega, v1, cubic, s2, scale, y, out):
    """``[dF/da, scale dF/dlam]`` into the first n rows of ``out`` (n + 1, n + 1)."""
    n = g0.shape[0]
    lam = y[n] * scale
    k = np.empty((n, n))
    _kmat(g0, g1, gamma1, omega, lam, k)
    jac = np.empty((n, n))
    _static_jac(k, cubic, s2, y[:n], jac)
    for r in range(n):
        fl = 0.0
        for s in range(n):
            out[r, s] = jac[r, s]
            fl += g1[r, s] * y[s]
        out[r, n] = scale * (fl + gamma1 * omega**2 * y[r] - omega * v1[r])


@cached_njit
def _tangent(g0, g1, gamma1, omega, v1, cubic, s2, scale, y, t_prev, t):
    """Unit tangent at ``y`` oriented along ``t_prev`` (``t_prev`` if the bordered system is
    singular), into ``t``."""
    m = y.shape[0]
    a = np.empty((m, m))
    _ext_jac(g0, g1, gamma1, omega, v1, cubic, s2, scale, y, a)
    rhs = np.zeros(m)
    for i in range(m):
        a[m - 1, i] = t_prev[i]
    rhs[m - 1] = 1.0
    if not _solve_pivot(a, rhs, t):
        for i in range(m):
            t[i] = t_prev[i]
        return
    nrm = 0.0
    dot = 0.0
    for i in range(m):
        nrm += t[i] * t[i]
    nrm = math.sqrt(nrm)
    for i in range(m):
        t[i] /= nrm
        dot += t[i] * t_prev[i]
    if dot < 0.0:
        for i in range(m):
            t[i] = -t[i]


@cached_njit
def _brent_g(sigma, m0, m_new, y_base, t_base, g0, g1, gamma1, omega, p, v1, cubic, s2, delta1, scale, max_iter, yy):
    """The max real part at arclength ``sigma`` from ``y_base`` (``m_new`` if the corrector fails)."""
    if sigma == 0.0:
        return m0
    if not _correct(g0, g1, gamma1, omega, p, v1, cubic, s2, scale, max_iter, y_base + sigma * t_base, t_base, yy):
        return m_new
    return _max_real_y(g0, g1, gamma1, omega, cubic, s2, delta1, scale, yy)


@cached_njit
def _brent_next(st, xtol, rtol):
    """One iteration of Brent's method (as ``scipy.optimize.brentq``) in reverse
    communication. ``st`` = ``[xpre, xcur, xblk, fpre, fcur, fblk, spre, scur]`` with
    ``fcur = f(xcur)``; returns ``(x, done)``: the root when ``done``, else the next point,
    whose ``f`` the caller stores in ``st[4]``."""
    xpre, xcur, xblk, fpre, fcur, fblk, spre, scur = st[0], st[1], st[2], st[3], st[4], st[5], st[6], st[7]
    if fpre != 0.0 and fcur != 0.0 and (math.copysign(1.0, fpre) != math.copysign(1.0, fcur)):
        xblk, fblk = xpre, fpre
        spre = scur = xcur - xpre
    if abs(fblk) < abs(fcur):
        xpre, xcur, xblk = xcur, xblk, xcur
        fpre, fcur, fblk = fcur, fblk, fcur
    delta = (xtol + rtol * abs(xcur)) / 2.0
    sbis = (xblk - xcur) / 2.0
    if fcur == 0.0 or abs(sbis) < delta:
        return xcur, True
    if abs(spre) > delta and abs(fcur) < abs(fpre):
        if xpre == xblk:
            stry = -fcur * (xcur - xpre) / (fcur - fpre)  # interpolate
        else:
            dpre = (fpre - fcur) / (xpre - xcur)  # extrapolate
            dblk = (fblk - fcur) / (xblk - xcur)
            stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
        if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
            spre = scur
            scur = stry
        else:
            spre = sbis
            scur = sbis
    else:
        spre = sbis
        scur = sbis
    xpre, fpre = xcur, fcur
    if abs(scur) > delta:
        xcur += scur
    else:
        xcur += delta if sbis > 0.0 else -delta
    st[0], st[1], st[2], st[3], st[4], st[5], st[6], st[7] = xpre, xcur, xblk, fpre, fcur, fblk, spre, scur
    return xcur, False


@cached_njit
def _brent_start(xa, xb, fa, fb):
    """Brent's state on ``[xa, xb]`` with ``fa = f(xa)``, ``fb = f(xb)`` (see :func:`_brent_next`)."""
    st = np.zeros(8)
    st[0], st[1], st[3], st[4] = xa, xb, fa, fb
    return st


@cached_njit
def _brent(
    xa,
    xb,
    fa,
    fb,
    xtol,
    rtol,
    maxiter,
    m0,
    m_new,
    y_base,
    t_base,
    g0,
    g1,
    gamma1,
    omega,
    p,
    v1,
    cubic,
    s2,
    delta1,
    scale,
    max_iter,
    yy,
):
    """Brent's method on :func:`_brent_g` over ``[xa, xb]`` with ``fa = g(xa)``, ``fb = g(xb)``
    of opposite signs; ``(root, converged)``."""
    if fa == 0.0:
        return xa, True
    if fb == 0.0:
        return xb, True
    st = _brent_start(xa, xb, fa, fb)
    for _ in range(maxiter):
        x, done = _brent_next(st, xtol, rtol)
        if done:
            return x, True
        st[4] = _brent_g(
            x, m0, m_new, y_base, t_base, g0, g1, gamma1, omega, p, v1, cubic, s2, delta1, scale, max_iter, yy
        )
    return st[1], False


@cached_njit
def track_branch(
    g0,
    g1,
    gamma1,
    omega,
    p,
    v1,
    cubic,
    s2,
    delta1,
    scale,
    max_iter,
    a0,
    lam0,
    lam_stop,
    h0,
    h_max,
    h_min,
    max_steps,
    xtol,
    rtol,
):
    """Follow the branch through the stable ``(a0, lam0)`` towards larger ``lam`` until it
    loses stability (located by Brent on the arclength), leaves ``[lam0 / 2, lam_stop]``,
    stops converging or runs out of steps. Returns ``(status, lam_loss, lam_max_stable)``
    (status one of the ``TRACK_*`` codes; ``lam_loss`` NaN unless ``TRACK_LOSS``)."""
    n = a0.shape[0]
    m_ = n + 1
    y = np.empty(m_)
    for i in range(n):
        y[i] = a0[i]
    y[n] = lam0 / scale
    # initial tangent: da/dtheta = -J^-1 dF/dtheta, towards increasing lam
    ext = np.empty((m_, m_))
    _ext_jac(g0, g1, gamma1, omega, v1, cubic, s2, scale, y, ext)
    jac = ext[:n, :n].copy()
    rhs = np.empty(n)
    for r in range(n):
        rhs[r] = -ext[r, n]
    da = np.empty(n)
    if not _solve_pivot(jac, rhs, da):
        da[:] = 0.0
    t = np.empty(m_)
    t[:n] = da
    t[n] = 1.0
    t /= math.sqrt(np.sum(t * t))
    m = _max_real_y(g0, g1, gamma1, omega, cubic, s2, delta1, scale, y)
    lam_best = lam0
    h = h0
    y_new = np.empty(m_)
    t_new = np.empty(m_)
    yy = np.empty(m_)
    for _ in range(max_steps):
        y_pred = y + h * t
        ok = _correct(g0, g1, gamma1, omega, p, v1, cubic, s2, scale, max_iter, y_pred, t, y_new)
        if ok:
            dist = math.sqrt(np.sum((y_new - y_pred) ** 2))
            ok = not dist > 0.5 * h
        if not ok:
            h *= 0.5
            if h < h_min:
                return TRACK_LOST, np.nan, lam_best
            continue
        m_new = _max_real_y(g0, g1, gamma1, omega, cubic, s2, delta1, scale, y_new)
        if m < 0.0 <= m_new:
            sigma, conv = _brent(
                0.0,
                h,
                m,
                m_new,
                xtol,
                rtol,
                100,
                m,
                m_new,
                y,
                t,
                g0,
                g1,
                gamma1,
                omega,
                p,
                v1,
                cubic,
                s2,
                delta1,
                scale,
                max_iter,
                yy,
            )
            if not conv:
                return TRACK_BRENT_FAILED, np.nan, lam_best
            if _correct(g0, g1, gamma1, omega, p, v1, cubic, s2, scale, max_iter, y + sigma * t, t, yy):
                lam_loss = yy[n] * scale
            else:
                lam_loss = y_new[n] * scale
            return TRACK_LOSS, lam_loss, max(lam_best, lam_loss)
        lam_new = y_new[n] * scale
        if m_new < 0.0:
            lam_best = max(lam_best, lam_new)
        _tangent(g0, g1, gamma1, omega, v1, cubic, s2, scale, y_new, t, t_new)
        y[:] = y_new
        t[:] = t_new
        m = m_new
        if not lam0 / 2.0 <= lam_new <= lam_stop:
            return TRACK_LEFT, np.nan, lam_best
        h = min(1.5 * h, h_max)
    return TRACK_STEPS, np.nan, lam_best


# --------------------------------------------------------------------------------------
# Flat plate
# --------------------------------------------------------------------------------------


@cached_njit
def _flat_m(g0, g1, delta1, lam):
    n = g0.shape[0]
    k = np.empty((n, n))
    for r in range(n):
        for s in range(n):
            k[r, s] = g0[r, s] + lam * g1[r, s]
    return _max_real(k, delta1 * math.sqrt(max(lam, 0.0)))


@cached_njit
def flat_plate_lam(g0, g1, delta1, grid, xtol, rtol):
    """First ``lam`` of ``grid`` order where ``max Re`` of ``[[0, I], [-G(lam), -delta I]]``
    turns from negative to ``>= 0`` (Brent between the grid points); NaN if none.
    Returns ``(lam, converged)``."""
    m_prev = _flat_m(g0, g1, delta1, grid[0])
    for i in range(1, grid.shape[0]):
        m_cur = _flat_m(g0, g1, delta1, grid[i])
        if m_prev < 0.0 <= m_cur:
            if m_cur == 0.0:
                return grid[i], True
            st = _brent_start(grid[i - 1], grid[i], m_prev, m_cur)
            for _ in range(100):
                x, done = _brent_next(st, xtol, rtol)
                if done:
                    return x, True
                st[4] = _flat_m(g0, g1, delta1, x)
            return st[1], False
        m_prev = m_cur
    return np.nan, True
