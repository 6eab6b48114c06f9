"""Omega(t) and Omega'(t) of an encoded maneuver ``(kind, table)`` inside the kernels
(:mod:`flutter_gym.maneuvers` encodes them): one-sided at breakpoints, and at the three RK4
stage times of a step."""

from __future__ import annotations

import math

from numba import njit

from .intrinsics import fma

__all__ = ["maneuver", "maneuver_eps", "pulse_stages", "sincos_pulse", "stage_maneuver"]

#: Taylor coefficients (-1)^k / (2k)! of cos and (-1)^k / (2k + 1)! of sin(u)/u, in u^2.
COS_TAYLOR = tuple((-1) ** k / math.factorial(2 * k) for k in range(12))
SIN_TAYLOR = tuple((-1) ** k / math.factorial(2 * k + 1) for k in range(11))


@njit(inline="always")
def maneuver_eps(kind, tab, t, side, eps):
    """Omega(t), Omega'(t) of an encoded maneuver, one-sided at breakpoints.

    Which piece applies is decided at t + side * eps: side > 0 takes the right limit (a
    step's start), side < 0 the left limit (a step's end), and a breakpoint within eps of t
    (rounding of the step grid) counts as lying at t, so breakpoints on the step grid keep
    RK4 fourth order.
    """
    if kind == 0:
        return tab[0], 0.0
    tt = t + side * eps
    if kind == 1:
        t1 = tab[1]
        t2 = tab[2]
        if tt > t1 and tt < t2:
            k = math.pi / (t2 - t1)
            ph = k * (t - t1)
            return tab[0] * math.sin(ph), tab[0] * k * math.cos(ph)
        return 0.0, 0.0
    m = int(tab[0])
    if tt < tab[1]:
        return tab[1 + m], 0.0
    if tt >= tab[m]:
        return tab[2 * m], 0.0
    lo = 0
    hi = m - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if tab[1 + mid] <= tt:
            lo = mid
        else:
            hi = mid
    t0 = tab[1 + lo]
    t1 = tab[2 + lo]
    w0 = tab[1 + m + lo]
    w1 = tab[2 + m + lo]
    slope = (w1 - w0) / (t1 - t0)
    return w0 + slope * (t - t0), slope


@njit(inline="always")
def maneuver(kind, tab, t):
    """Omega(t), Omega'(t), right-continuous at breakpoints."""
    return maneuver_eps(kind, tab, t, 1, 0.0)


@njit(inline="always")
def sincos_pulse(ph):
    """sin(ph), cos(ph) for ph in [-0.1, pi + 0.1] (a half-sine pulse's phase), inline.

    Taylor polynomials about pi/2 (u = ph - pi/2, |u| < 1.68; truncation < 1e-17), in
    FMAs: no libm call, so the step's registers survive and the lanes stay vectorised.
    """
    u = ph - 1.5707963267948966
    u2 = u * u
    c = COS_TAYLOR[11]
    for k in range(10, -1, -1):
        c = fma(c, u2, COS_TAYLOR[k])
    s = SIN_TAYLOR[10]
    for k in range(9, -1, -1):
        s = fma(s, u2, SIN_TAYLOR[k])
    return c, -(u * s)


@njit(inline="always")
def pulse_stages(a, k, t1, t, sh, ch):
    """Omega, Omega' of the pulse a sin(k (tau - t1)) at t, t + h/2, t + h, from one sin/cos
    pair and the half-step's ``sh, ch = sincos_pulse(k h / 2)`` (angle addition)."""
    s0, c0 = sincos_pulse(k * (t - t1))
    s1 = s0 * ch + c0 * sh
    c1 = c0 * ch - s0 * sh
    s2 = s1 * ch + c1 * sh
    c2 = c1 * ch - s1 * sh
    ak = a * k
    return a * s0, ak * c0, a * s1, ak * c1, a * s2, ak * c2


@njit(inline="always")
def stage_maneuver(kind, tab, t, h):
    """Omega, Omega' at the RK4 stage times t (right limit), t + h/2, t + h (left limit).

    Inside a sinusoidal pulse one sin/cos pair serves the whole step (:func:`pulse_stages`,
    from the inline polynomials of :func:`sincos_pulse`).
    Breakpoints within 1e-6 h of a stage time count as lying on it.
    """
    eps = 1e-6 * h
    if kind == 1 and t >= tab[1] - eps and t + h <= tab[2] + eps:
        k = math.pi / (tab[2] - tab[1])
        sh, ch = sincos_pulse(0.5 * k * h)
        return pulse_stages(tab[0], k, tab[1], t, sh, ch)
    om0, omd0 = maneuver_eps(kind, tab, t, 1, eps)
    om1, omd1 = maneuver_eps(kind, tab, t + 0.5 * h, 1, eps)
    om2, omd2 = maneuver_eps(kind, tab, t + h, -1, eps)
    return om0, omd0, om1, omd1, om2, omd2
