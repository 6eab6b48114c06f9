"""Kernel source of the analysis toolkit (reductions, tangent-linear), appended to the
generated kernel module by :mod:`flutter_gym.kernels` and formatted with the same fields as
its core template ({N}, {STEP_LANE}, ...; literal braces doubled). Names available:
N, NX, BLOCK, SENSOR, math, np, njit, prange, maneuver, _acc, _jac_vec, rhs.
"""

TEMPLATE = '''
@njit(cache=True, parallel=True)
def batch_stats(coefs, kinds, tabs, x0s, t0, h, n_transient, n_measure, section, max_points,
                x_final, wmin, wmax, wms, npeaks, peaks, ncross, cross, done):
    """Integrate without storing trajectories; reduce over the last n_measure steps.

    Per lane: min/max/mean-square of the sensor deflection w, local maxima of w (count and
    the first max_points values), upward zero crossings of state component ``section``
    (count and the linearly interpolated w there), the final state; done as in
    integrate_batch.
    """
    nb = x0s.shape[0]
    nblocks = (nb + BLOCK - 1) // BLOCK
    nsteps = n_transient + n_measure
    for blk in prange(nblocks):
        lo = blk * BLOCK
        w = min(BLOCK, nb - lo)
        X = np.empty((NX, BLOCK))
        C = np.empty((coefs.shape[1], BLOCK))
        OM = np.zeros((6, BLOCK))
        WP = np.zeros((3, BLOCK))  # w two steps ago, w one step ago, section value one step ago
        alive = np.ones(BLOCK, dtype=np.bool_)
        for l in range(BLOCK):
            src = lo + (l if l < w else 0)
            for i in range(NX):
                X[i, l] = x0s[src, i]
            for i in range(coefs.shape[1]):
                C[i, l] = coefs[src, i]
            om, omd = maneuver(kinds[src], tabs[src], t0)
            OM[4, l] = om
            OM[5, l] = omd
        for l in range(w):
            done[lo + l] = nsteps
            wmin[lo + l] = np.inf
            wmax[lo + l] = -np.inf
            wms[lo + l] = 0.0
            npeaks[lo + l] = 0
            ncross[lo + l] = 0
        for step in range(nsteps):
            t = t0 + step * h
            for l in range(w):
                OM[0, l] = OM[4, l]
                OM[1, l] = OM[5, l]
                om, omd = maneuver(kinds[lo + l], tabs[lo + l], t + 0.5 * h)
                OM[2, l] = om
                OM[3, l] = omd
                om, omd = maneuver(kinds[lo + l], tabs[lo + l], t0 + (step + 1) * h)
                OM[4, l] = om
                OM[5, l] = omd
            for l in range(BLOCK):
{LOAD_LANE}
{X_FROM_LANE}
                om0 = OM[0, l]
                omd0 = OM[1, l]
                om1 = OM[2, l]
                omd1 = OM[3, l]
                om2 = OM[4, l]
                omd2 = OM[5, l]
{STEP_LANE}
{LANE_FROM_Y}
            for l in range(w):
                if not alive[l]:
                    continue
                b = lo + l
                wn = 0.0
                for r in range(N):
                    wn += C[SENSOR + r, l] * X[r, l]
                sn = X[section, l]
                if not math.isfinite(wn + sn):
                    alive[l] = False
                    done[b] = step + 1
                    continue
                if step >= n_transient:
                    if wn < wmin[b]:
                        wmin[b] = wn
                    if wn > wmax[b]:
                        wmax[b] = wn
                    wms[b] += wn * wn
                    if step >= n_transient + 2 and WP[1, l] > WP[0, l] and WP[1, l] >= wn:
                        k = npeaks[b]
                        if k < max_points:
                            peaks[b, k] = WP[1, l]
                        npeaks[b] = k + 1
                    if step >= n_transient + 1 and WP[2, l] < 0.0 and sn >= 0.0:
                        k = ncross[b]
                        if k < max_points:
                            frac = -WP[2, l] / (sn - WP[2, l])
                            cross[b, k] = WP[1, l] + frac * (wn - WP[1, l])
                        ncross[b] = k + 1
                WP[0, l] = WP[1, l]
                WP[1, l] = wn
                WP[2, l] = sn
        for l in range(w):
            b = lo + l
            for i in range(NX):
                x_final[b, i] = X[i, l]
            if n_measure > 0:
                wms[b] /= n_measure


@njit(cache=True)
def _tangent_step(c, om0, omd0, om1, omd1, om2, omd2, h, x, Y, k, ws, ky):
    """One RK4 step of the state x and of k tangent columns Y (NX, k), the exact
    linearisation of the RK4 map (each stage's tangent uses that stage's state).
    ws (12, NX) and ky (4, NX, k) are work arrays."""
    xs = ws[0]
    acc = ws[1]
    kx = ws[2:6]
    stx = ws[6:10]
    yst = ws[10]
    jy = ws[11]
    for i in range(NX):
        stx[0, i] = x[i]
    oms = (om0, om1, om1, om2)
    omds = (omd0, omd1, omd1, omd2)
    fr = (0.5, 0.5, 1.0, 0.0)
    for st in range(4):
        for i in range(NX):
            xs[i] = stx[st, i]
        _acc(c, oms[st], omds[st], xs, acc)
        for i in range(N):
            kx[st, i] = xs[N + i]
            kx[st, N + i] = acc[i]
        for j in range(k):
            for i in range(NX):
                yst[i] = Y[i, j]
                if st > 0:
                    yst[i] += fr[st - 1] * h * ky[st - 1, i, j]
            _jac_vec(c, oms[st], xs, yst, jy)
            for i in range(N):
                ky[st, i, j] = yst[N + i]
                ky[st, N + i, j] = jy[i]
        if st < 3:
            for i in range(NX):
                stx[st + 1, i] = x[i] + fr[st] * h * kx[st, i]
    for i in range(NX):
        x[i] += h / 6.0 * (kx[0, i] + 2.0 * kx[1, i] + 2.0 * kx[2, i] + kx[3, i])
        for j in range(k):
            Y[i, j] += h / 6.0 * (ky[0, i, j] + 2.0 * ky[1, i, j] + 2.0 * ky[2, i, j] + ky[3, i, j])


@njit(cache=True)
def _mgs(Y, logs):
    """Modified Gram-Schmidt in place on the columns of Y; adds log of the norms to logs."""
    k = Y.shape[1]
    for j in range(k):
        for p in range(j):
            dot = 0.0
            for i in range(NX):
                dot += Y[i, p] * Y[i, j]
            for i in range(NX):
                Y[i, j] -= dot * Y[i, p]
        nrm = 0.0
        for i in range(NX):
            nrm += Y[i, j] * Y[i, j]
        nrm = math.sqrt(nrm)
        logs[j] += math.log(nrm)
        for i in range(NX):
            Y[i, j] /= nrm


@njit(cache=True, parallel=True)
def tangent_batch(coefs, kinds, tabs, x0s, Y0s, t0, h, n_transient, n_measure, renorm_every,
                  x_final, logs, done):
    """Benettin / QR Lyapunov integration per lane: the state and k tangent columns.

    The columns are re-orthonormalised every renorm_every steps throughout; the logs of the
    norms are summed only after n_transient steps. logs (B, k) receives the sums (divide by
    the measured time for the exponents); done as in integrate_batch.
    """
    nb = x0s.shape[0]
    k = Y0s.shape[2]
    nsteps = n_transient + n_measure
    for b in prange(nb):
        c = coefs[b]
        x = x0s[b].copy()
        Y = Y0s[b].copy()
        ws = np.empty((12, NX))
        ky = np.empty((4, NX, k))
        sink = np.zeros(k)
        for j in range(k):
            logs[b, j] = 0.0
        done[b] = nsteps
        om2, omd2 = maneuver(kinds[b], tabs[b], t0)
        for step in range(nsteps):
            t = t0 + step * h
            om0 = om2
            omd0 = omd2
            om1, omd1 = maneuver(kinds[b], tabs[b], t + 0.5 * h)
            om2, omd2 = maneuver(kinds[b], tabs[b], t0 + (step + 1) * h)
            _tangent_step(c, om0, omd0, om1, omd1, om2, omd2, h, x, Y, k, ws, ky)
            if (step + 1) % renorm_every == 0 or step + 1 == nsteps:
                if step + 1 > n_transient:
                    _mgs(Y, logs[b])
                else:
                    _mgs(Y, sink)
                fin = True
                for i in range(NX):
                    if not math.isfinite(x[i]):
                        fin = False
                if not fin or not math.isfinite(logs[b, 0]):
                    done[b] = step + 1
                    break
        for i in range(NX):
            x_final[b, i] = x[i]


'''
