"""Compiled RK4 kernels for Eq. 20 (the only module that compiles anything).

For each number of modes ``N`` a small module is generated from the templates below: the
RK4 step is written out as straight-line scalar code (loops over modes unrolled, only the
structurally non-zero entries of ``G`` kept: ``g_rs`` vanishes for even ``r + s``), so a
single trajectory lives in registers, and the batched kernel runs the *same* text in a loop
over a block of lanes that LLVM vectorises (AVX2/AVX-512). For even ``N`` the single kernel
runs the same operations two modes at a time (2-lane vectors through the ``pfma`` family of
intrinsics: its chain of dependent multiply-adds, not the ports, bounds a single trajectory)
-- batch and single results agree bit for bit. The generated source is written to a cache directory (``FLUTTER_GYM_CACHE``,
default ``~/.cache/flutter_gym``) and compiled with ``numba`` ``cache=True``, so only the
first use of an ``N`` on a machine pays the compile time. Code is imported only from a
directory owned by the current user and not writable by group or others (the fallback when
the home cache cannot be written is a per-user directory, mode 0700, under the temporary
directory); a damaged numba cache entry is removed and recompiled (``CacheWarning``); a
cache that cannot be written (read-only, full disk) means compiling in memory, with one
``CacheWarning``.

Subnormals: every 64 RK4 steps (after steps 64, 128, ...; in every driver at the same steps,
so the kernels stay bit-identical to one another) a state whose every component has
``|x| < FLUSH_TINY = 1e-100`` is set to zero (the flat plate). A decaying response would
otherwise settle near 1e-320, where each operation on it takes a microcode assist (tens of
times slower); until a whole state first falls below the threshold nothing changes, bit
for bit. (Zeroing components one by one instead would hold a decaying response near the
threshold: the projection feeds the other modes.)

State layout: ``x = (a_1..a_N, a_1'..a_N')``. Packed coefficients (see :func:`pack`):
``G (N*N, row-major), p, d, v, cubic, s2, sensor (N each), delta, gamma, lam, kappa``.
The generated step uses ``G = lam A + diag`` with the constant pattern ``A`` of
:func:`flutter_gym.params.aero_pattern` and ``cubic = kappa r^2`` written as literals, so
only the diagonal of ``G``, ``lam`` and ``kappa`` occupy registers.
Maneuvers: ``(kind, table)`` from :mod:`flutter_gym.maneuvers`.
"""

from __future__ import annotations

import contextlib
import getpass
import hashlib
import importlib.machinery
import importlib.util
import linecache
import math
import os
import stat
import sys
import tempfile
import warnings
from functools import lru_cache
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from . import _kernel_src_analysis, _kernel_src_env
from .params import Coefficients, aero_pattern

__all__ = ["BLOCK", "coef_size", "kernels_for", "pack", "rk4_stability_limit"]

#: Lanes integrated together by the batched kernels (one SIMD-friendly block).
BLOCK = 8

#: A state whose components are all below this magnitude is set to zero every 64 RK4 steps.
FLUSH_TINY = 1e-100

#: Integer codes returned by the kernels in ``status``.
STATUS_OK = 0
STATUS_DIVERGED = 1


def coef_size(n: int) -> int:
    """Length of the packed coefficient vector for ``n`` modes (G, then p, d, v, cubic, s2,
    sensor, then four scalars)."""
    return n * n + 6 * n + 4


def pack(c: Coefficients) -> np.ndarray:
    """Pack :class:`~flutter_gym.params.Coefficients` into the kernels' flat layout.

    The generated step relies on the structure of Eq. 20-21 (``G = lam A + diag``, ``p_r`` and
    ``v_r`` zero for even r); coefficients without it raise ``ValueError``."""
    n = c.n_modes
    off = c.G - c.lam * aero_pattern(n)
    if np.any(off[~np.eye(n, dtype=bool)] != 0.0) or np.any(c.p[1::2] != 0.0) or np.any(c.v[1::2] != 0.0):
        raise ValueError("pack: coefficients must have G = lam A + diag and p_r = v_r = 0 for even r "
                         "(the structure of Eq. 20-21 that the kernels are generated for)")
    return np.concatenate(
        (c.G.ravel(), c.p, c.d, c.v, c.cubic, c.s2, c.sensor, [c.delta, c.gamma, c.lam, c.kappa])
    ).astype(np.float64)


def rk4_stability_limit(eigenvalues: np.ndarray) -> float:
    """Largest ``dt`` with ``|R(z dt)| <= 1`` for the given eigenvalue(s) of largest modulus.

    ``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24`` is RK4's amplification factor. Eigenvalues
    with a positive real part (growing modes) are taken on the imaginary axis, whose limit
    is ``2 sqrt 2/|z|``.
    """
    lam = np.asarray(eigenvalues, dtype=complex).ravel()
    z = lam[np.argmax(np.abs(lam))]
    if abs(z) == 0.0:
        return np.inf
    if z.real > 0.0:
        z = 1j * abs(z)

    def amp(h: float) -> float:
        w = z * h
        return abs(1 + w + w**2 / 2 + w**3 / 6 + w**4 / 24)

    lo, hi = 0.0, 3.0 / abs(z)
    if amp(hi) <= 1.0 + 1e-12:
        return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if amp(mid) <= 1.0 + 1e-12 else (lo, mid)
    return lo


# ----------------------------------------------------------------------------------------
# Source generation
# ----------------------------------------------------------------------------------------

def _load_coef_lines(n: int, src: str, indent: str) -> list[str]:
    """Read the packed coefficients ``src`` (a 1-D view) into the scalar locals of the step:
    the diagonal of G (gd{r}), p, d, v (N each), dl, gm, la (lambda), ka (kappa)."""
    lines = [f"gd{r} = {src}[{r * n + r}]" for r in range(n)]
    off = n * n
    for name in ("p", "d", "v"):
        for r in range(n):
            lines.append(f"{name}{r} = {src}[{off + r}]")
        off += n
    off += 3 * n  # cubic, s2, sensor: not needed by the step
    for k, name in enumerate(("dl", "gm", "la", "ka")):
        lines.append(f"{name} = {src}[{off + k}]")
    return [indent + line for line in lines]


def _fma_chain(terms: list[tuple[str, str]], init: str) -> str:
    """``init + sum(a * b)`` as nested explicit fused multiply-adds."""
    expr = init
    for a, b in terms:
        expr = f"fma({a}, {b}, {expr})"
    return expr


def _forcing_lines(n: int) -> list[str]:
    """State-independent part of a'' at the three stage times: F{j}_r = p_r + Omega' d_r +
    Omega v_r and W{j} = gamma Omega^2, from ``om{j}, omd{j}`` (j = 0: t, 1: t + h/2, 2: t + h);
    the pressure and Omega terms vanish for even mode numbers (``1 - (-1)^r``)."""
    lines = []
    for j in range(3):
        for r in range(n):
            if r % 2 == 0:
                lines.append(f"F{j}_{r} = fma(om{j}, v{r}, fma(omd{j}, d{r}, p{r}))")
            else:  # p_r = v_r = 0 for even mode numbers (checked by pack)
                lines.append(f"F{j}_{r} = omd{j} * d{r}")
        lines.append(f"W{j} = gm * (om{j} * om{j})")
    return lines


def _derived_coef_lines(n: int) -> list[str]:
    """Per-run locals derived from the coefficient locals: ``ndl = -delta``,
    ``kr{r} = -kappa r^2``, ``ngd{r} = -G_rr`` and ``L{r}_{s} = lam A_rs`` (r < s, the non-zero entries; ``A`` is
    antisymmetric, so row s uses ``-L{r}_{s}``)."""
    pattern = aero_pattern(n)
    lines = ["ndl = -dl"] + [f"kr{r} = -{float((r + 1) ** 2)!r} * ka" for r in range(n)]
    lines += [f"ngd{r} = -gd{r}" for r in range(n)]
    lines += [f"L{r}_{s} = la * {float(pattern[r, s])!r}"
              for r in range(n) for s in range(r + 1, n) if pattern[r, s] != 0.0]
    return lines


def _diag_lines(n: int) -> list[str]:
    """``ngw{j}_{r} = -(G_rr + gamma Omega^2)`` at the three stage times (from the forcing),
    as ``(-G_rr) - W``: the same rounding, one operation."""
    return [f"ngw{j}_{r} = ngd{r} - W{j}" for j in range(3) for r in range(n)]


def _offdiag_terms(n: int, r: int, a: list[str]) -> list[tuple[str, str]]:
    """``(coefficient, variable)`` pairs of ``-lam sum_s A_rs a_s`` for row r (s != r)."""
    pattern = aero_pattern(n)
    terms = []
    for s_ in range(n):
        if pattern[r, s_] != 0.0:
            terms.append((f"-L{r}_{s_}" if r < s_ else f"L{s_}_{r}", a[s_]))
    return terms


def _weighted_square_sum(n: int, a: list[str]) -> list[str]:
    """Lines setting ``sS = sum_s s^2 a_s^2`` as (odd s) + (even s), each a multiply-add chain:
    the order in which the pair kernel sums it (mode pairs (1, 2), (3, 4), ...)."""
    lines = [f"sq{s_} = {a[s_]} * {a[s_]}" for s_ in range(n)]
    chains = []
    for first in (0, 1):
        idx = list(range(first, n, 2))
        if not idx:
            continue
        expr = "sq0" if first == 0 else f"{float((first + 1) ** 2)!r} * sq{first}"
        chains.append(_fma_chain([(repr(float((s_ + 1) ** 2)), f"sq{s_}") for s_ in idx[1:]], expr))
    lines.append(f"sS = {' + '.join(chains)}")
    return lines


def _acc_lines(n: int, a: list[str], base: str, vk: tuple[str, str] | None, out: str) -> list[str]:
    """Lines computing ``out{r}`` = a_r'' at stage positions ``a``:
    ``base_r - lam (A a)_r [+ c k_r] + nd_r a_r`` with ``nd_r = -(G_rr + W + kappa r^2 S)``,
    ``S = sum s^2 a_s^2``. ``base{r}`` holds ``F_r - delta v_r`` at the step's start state and
    ``vk = (c, k)`` adds the stage's velocity increment ``-delta (v_i - v) = c k_{i-1}``
    (None at the first stage). Explicit FMAs, ordered for a short dependency chain: the
    previous stage's acceleration enters last but one, the cubic factor last."""
    lines = _weighted_square_sum(n, a)
    j = base[-1]
    for r in range(n):
        t = _fma_chain(_offdiag_terms(n, r, a), f"{base}_{r}")
        if vk is not None:
            t = f"fma({vk[0]}, {vk[1]}{r}, {t})"
        lines.append(f"nd{r} = fma(kr{r}, sS, ngw{j}_{r})")
        lines.append(f"{out}{r} = fma(nd{r}, {a[r]}, {t})")
    return lines


def _pair_setup_lines(n: int) -> list[str]:
    """Per-run mode-pair locals of the pair kernel (even N), from the scalar coefficient
    locals: the coefficients of :func:`_acc_lines` and the step constants as pairs."""
    pattern = aero_pattern(n)
    L = [f"P{nm.upper()} = ({nm}, {nm})" for nm in ("h", "hh", "h6", "hq", "hhh", "h26", "cdh", "cd1", "ndl")]
    for k in range(n // 2):
        r0, r1 = 2 * k, 2 * k + 1
        for nm in ("ngd", "p", "d", "v"):
            L.append(f"P{nm.upper()}{k} = ({nm}{r0}, {nm}{r1})")
        L.append(f"PKR{k} = (kr{r0}, kr{r1})")
        L.append(f"PWT{k} = ({float((r0 + 1) ** 2)!r}, {float((r1 + 1) ** 2)!r})")
        for m in range(n // 2):
            # row r0 (even) meets the odd mode 2m + 1, row r1 the even mode 2m: the swapped pair m
            c0, c1 = (f"-L{r}_{q}" if r < q else f"L{q}_{r}" for r, q in ((r0, 2 * m + 1), (r1, 2 * m)))
            assert pattern[r0, 2 * m + 1] != 0.0 and pattern[r1, 2 * m] != 0.0
            L.append(f"PC{k}_{m} = ({c0}, {c1})")
    return L


def _pair_forcing_lines(n: int, js: tuple[int, ...]) -> list[str]:
    """Pair forcing of stage times ``js`` from ``om{j}, omd{j}`` (as :func:`_forcing_lines`
    and :func:`_diag_lines`, lane by lane; the even mode of a pair, lane 1, only
    ``Omega' d``): ``PF{j}_{k}``, ``PNGW{j}_{k}``."""
    L = []
    for j in js:
        L.append(f"W{j} = gm * (om{j} * om{j})")
        L.append(f"POM{j} = (om{j}, om{j})")
        L.append(f"POMD{j} = (omd{j}, omd{j})")
        L.append(f"PW{j} = (W{j}, W{j})")
        for k in range(n // 2):
            L.append(f"PF{j}_{k} = plo_hi(pfma(POM{j}, PV{k}, pfma(POMD{j}, PD{k}, PP{k})), pmul(POMD{j}, PD{k}))")
            L.append(f"PNGW{j}_{k} = psub(PNGD{k}, PW{j})")
    return L


def _pair_acc_lines(n: int, a: list[str], base: str, vk: tuple[str, str] | None, out: str) -> list[str]:
    """:func:`_acc_lines` two modes at a time (the same operations on each lane, in the same
    order; ``sS`` as the sum of the lanes of the weighted-square chain)."""
    m2 = n // 2
    L = [f"PSQ{m} = pmul({a[m]}, {a[m]})" for m in range(m2)]
    L += [f"PSW{m} = pswap({a[m]})" for m in range(m2)]
    e = "pmul(PWT0, PSQ0)"
    for m in range(1, m2):
        e = f"pfma(PWT{m}, PSQ{m}, {e})"
    L.append(f"PSE = {e}")
    L.append("PSS = padd(PSE, pswap(PSE))")
    j = base[-1]
    for k in range(m2):
        t = f"{base}_{k}"
        for m in range(m2):
            t = f"pfma(PC{k}_{m}, PSW{m}, {t})"
        if vk is not None:
            t = f"pfma({vk[0]}, {vk[1]}{k}, {t})"
        L.append(f"PND{k} = pfma(PKR{k}, PSS, PNGW{j}_{k})")
        L.append(f"{out}{k} = pfma(PND{k}, {a[k]}, {t})")
    return L


def _pair_step_lines(n: int, stage_times: tuple[int, int, int, int]) -> list[str]:
    """:func:`_step_lines` on mode pairs: state ``PA{k}, PX{k}`` (positions, velocities of
    modes 2k, 2k + 1) updated in place."""
    m2 = n // 2
    A, V = [f"PA{k}" for k in range(m2)], [f"PX{k}" for k in range(m2)]
    L = []
    for j in sorted(set(stage_times)):
        L += [f"PB{j}_{k} = pfma(PNDL, {V[k]}, PF{j}_{k})" for k in range(m2)]
    L += _pair_acc_lines(n, A, f"PB{stage_times[0]}", None, "PK1_")
    for (k, c, prev), j in zip(_STAGES, stage_times[1:]):
        for q in range(m2):
            if k == 2:
                L.append(f"PS2_{q} = pfma(PHH, {V[q]}, {A[q]})")
            elif k == 3:
                L.append(f"PS3_{q} = pfma(PHQ, PK1_{q}, PS2_{q})")
            else:
                L.append(f"PAHV{q} = pfma(PH, {V[q]}, {A[q]})")
                L.append(f"PS4_{q} = pfma(PHHH, PK2_{q}, PAHV{q})")
        L += _pair_acc_lines(n, [f"PS{k}_{q}" for q in range(m2)], f"PB{j}", (f"P{c.upper()}", f"PK{prev}_"),
                             f"PK{k}_")
    for q in range(m2):
        L.append(f"PW23_{q} = padd(PK2_{q}, PK3_{q})")
        L.append(f"{A[q]} = pfma(PH26, padd(padd(PK1_{q}, PK2_{q}), PK3_{q}), PAHV{q})")
        L.append(f"{V[q]} = pfma(PH6, padd(padd(PK1_{q}, PK4_{q}), padd(PW23_{q}, PW23_{q})), {V[q]})")
    return L


def _flush_lines(names: list[str], pairs: bool) -> list[str]:
    """Every 64 steps (after steps 64, 128, ...: those of ``wk_flush`` in the batched
    drivers) set the state to zero when all its components have ``|x| < TINY``; ``names``
    are scalars, or mode pairs (2-tuples) when ``pairs``."""
    comps = [f"{p}[{i}]" for p in names for i in (0, 1)] if pairs else names
    zero = "(0.0, 0.0)" if pairs else "0.0"
    return (["if (step & 63) == 63:", "    if " + " and ".join(f"abs({c}) < TINY" for c in comps) + ":"]
            + [f"        {v} = {zero}" for v in names])


def _record_tail(comps: list[str]) -> list[str]:
    """End of a step of ``integrate_single`` with the state's components ``comps``: store
    every ``rec_every`` steps (stop at a non-finite row), else check finiteness every 64."""
    L = ["until_rec -= 1", "until_check -= 1", "if until_rec == 0:", "    until_rec = rec_every",
         "    until_check = 64"]
    L += [f"    out[row, {i}] = {c}" for i, c in enumerate(comps)]
    L += ["    ok = True", "    for i in range(NX):", "        if not math.isfinite(out[row, i]):",
          "            ok = False", "    row += 1", "    if not ok:", "        return step + 1",
          "elif until_check == 0:", "    until_check = 64",
          "    if not math.isfinite(" + " + ".join(comps) + "):", "        return step + 1"]
    return L


def _varying_loop_head() -> list[str]:
    """Start of the time-varying branch of ``integrate_single``: Omega, Omega' at the stage
    times of each step, inside a sinusoidal pulse from the half-step's sin/cos computed once
    (:func:`pulse_stages`, the arithmetic of ``stage_maneuver``)."""
    return ["else:", "    pk = math.pi / (tab[2] - tab[1]) if kind == 1 else 0.0",
            "    psh, pch = sincos_pulse(0.5 * pk * h)", "    pe = 1e-6 * h",
            "    for step in range(nsteps):", "        t = t0 + step * h",
            "        if kind == 1 and t >= tab[1] - pe and t + h <= tab[2] + pe:  # stage_maneuver, hoisted",
            "            om0, omd0, om1, omd1, om2, omd2 = pulse_stages(tab[0], pk, tab[1], t, psh, pch)",
            "        else:",
            "            om0, omd0, om1, omd1, om2, omd2 = stage_maneuver(kind, tab, t, h)"]


def _pair_single_loops(n: int) -> list[str]:
    """The step loops of ``integrate_single`` for even N on mode pairs (same numbers as the
    scalar text of the batched kernels, bit for bit)."""
    m2 = n // 2
    comps = [f"PA{k}[{i}]" for k in range(m2) for i in (0, 1)] + [f"PX{k}[{i}]" for k in range(m2) for i in (0, 1)]
    tail = _flush_lines([f"PA{k}" for k in range(m2)] + [f"PX{k}" for k in range(m2)], True)
    tail += _record_tail(comps)
    head = list(_STEP_CONSTS) + _pair_setup_lines(n)
    head += [f"PA{k} = (x{2 * k}, x{2 * k + 1})" for k in range(m2)]
    head += [f"PX{k} = (x{n + 2 * k}, x{n + 2 * k + 1})" for k in range(m2)]
    const = ["if kind == 0:"] + ["    " + line for line in _pair_forcing_lines(n, (0,))]
    const += ["    for step in range(nsteps):"]
    const += ["        " + line for line in _pair_step_lines(n, (0, 0, 0, 0)) + tail]
    vary = _varying_loop_head()
    vary += ["        " + line for line in _pair_forcing_lines(n, (0, 1, 2)) + _pair_step_lines(n, (0, 1, 1, 2)) + tail]
    return ["    " + line for line in head + const + vary]


def _single_loops(n: int) -> list[str]:
    """The step loops of ``integrate_single`` in scalars (odd N): one for a constant
    maneuver (the forcing of t0 at every stage, computed before the loop) and one that
    evaluates the maneuver at the stage times."""
    nx = 2 * n
    forcing = _forcing_lines(n) + _diag_lines(n)
    body_end = [f"x{i} = y{i}" for i in range(nx)] + _flush_lines([f"x{i}" for i in range(nx)], False)
    body_end += _record_tail([f"x{i}" for i in range(nx)])
    const = ["if kind == 0:"] + ["    " + line for line in forcing] + ["    for step in range(nsteps):"]
    const += ["        " + line for line in _step_lines(n, "", (0, 0, 0, 0)) + body_end]
    vary = _varying_loop_head()
    vary += ["        " + line for line in forcing + _step_lines(n, "") + body_end]
    return ["    " + line for line in const + vary]


def _taylor_horner(var: str, out: str, odd: bool, terms: int) -> list[str]:
    """``out = sum_k (-1)^k var^k / (2k + odd)!`` for k < terms, Horner in FMAs (the even
    series of cos, or the series of sin(u)/u, in ``var = u^2``)."""
    coef = [(-1) ** k / math.factorial(2 * k + odd) for k in range(terms)]
    lines = [f"    {out} = {coef[-1]!r}"]
    for c in reversed(coef[:-1]):
        lines.append(f"    {out} = fma({out}, {var}, {c!r})")
    return lines


_STEP_CONSTS = ["hh = 0.5 * h", "h6 = h / 6.0", "hq = hh * hh", "hhh = h * hh", "h26 = h * h6",
                "cdh = ndl * hh", "cd1 = ndl * h"]
#: (stage, coefficient of the previous stage's acceleration in the stage velocity's damping
#: term, that stage) for stages 2..4 of classical RK4.
_STAGES = ((2, "cdh", 1), (3, "cdh", 2), (4, "cd1", 3))


def _stage_position_lines(n: int, k: int, a: list[str], v: list[str], kv: str, sa: str, ahv: str
                          ) -> list[str]:
    """Stage k (2..4) positions of classical RK4 for x = (a, v), x' = (v, kv):
    ``s2a = a + h/2 v``, ``s3a = a + h/2 s2v = s2a + h^2/4 k1``,
    ``s4a = a + h s3v = (a + h v) + h^2/2 k2`` (the stage velocities themselves enter only
    through the damping term, see :func:`_acc_lines`). Names ``{sa}{k}_{i}``, ``{ahv}{i}``."""
    L = []
    for i in range(n):
        if k == 2:
            L.append(f"{sa}{k}_{i} = fma(hh, {v[i]}, {a[i]})")
        elif k == 3:
            L.append(f"{sa}{k}_{i} = fma(hq, {kv}1v{i}, {sa}2_{i})")
        else:
            L.append(f"{ahv}{i} = fma(h, {v[i]}, {a[i]})")
            L.append(f"{sa}{k}_{i} = fma(hhh, {kv}2v{i}, {ahv}{i})")
    return L


def _final_lines(n: int, v: list[str], kv: str, ahv: str, ya: list[str], yv: list[str]) -> list[str]:
    """``ya = a + h/6 (v + 2 s2v + 2 s3v + s4v) = (a + h v) + h^2/6 (k1 + k2 + k3)`` and
    ``yv = v + h/6 (k1 + 2 k2 + 2 k3 + k4)`` (the doubling as an add: the multiply-add
    ports bound the batched kernels)."""
    L = []
    for i in range(n):
        L.append(f"{ya[i]} = fma(h26, ({kv}1v{i} + {kv}2v{i}) + {kv}3v{i}, {ahv}{i})")
        L.append(f"w23_{i} = {kv}2v{i} + {kv}3v{i}")  # u + (w + w) rounds as fma(2, w, u)
        L.append(f"{yv[i]} = fma(h6, ({kv}1v{i} + {kv}4v{i}) + (w23_{i} + w23_{i}), {v[i]})")
    return L


def _step_lines(n: int, indent: str, stage_times: tuple[int, int, int, int] = (0, 1, 1, 2)) -> list[str]:
    """One classical RK4 step from locals x0..x{2n-1} to y0..y{2n-1}.

    Expects ``h``, the coefficient locals (with :func:`_derived_coef_lines`) and the forcing
    locals of :func:`_forcing_lines` and :func:`_diag_lines`; ``stage_times`` picks the
    forcing set (0: t, 1: t + h/2, 2: t + h) of each stage, all 0 for a constant maneuver
    (the same values, fewer live registers).
    """
    x = [f"x{i}" for i in range(2 * n)]
    a, v = x[:n], x[n:]
    L: list[str] = list(_STEP_CONSTS)
    for j in sorted(set(stage_times)):
        L += [f"b{j}_{r} = fma(ndl, {v[r]}, F{j}_{r})" for r in range(n)]
    L += _acc_lines(n, a, f"b{stage_times[0]}", None, "k1v")
    for (k, c, prev), j in zip(_STAGES, stage_times[1:]):
        L += _stage_position_lines(n, k, a, v, "k", "sa", "ahv")
        L += _acc_lines(n, [f"sa{k}_{i}" for i in range(n)], f"b{j}", (c, f"k{prev}v"), f"k{k}v")
    y = [f"y{i}" for i in range(2 * n)]
    L += _final_lines(n, v, "k", "ahv", y[:n], y[n:])
    return [indent + line for line in L]


_TEMPLATE = '''\
# Generated by flutter_gym.kernels for N = {N}. Do not edit: regenerated when stale.
import math
import numpy as np
from llvmlite import ir
from numba import njit, prange, types
from numba.core import cgutils
from numba.extending import intrinsic

N = {N}
NX = {NX}
BLOCK = {BLOCK}
SENSOR = {SENSOR}
NC = {NC}
OMR = NX + NC
ROWS = OMR + 3 * N + 3   # the forcing rows F0_r, F1_r, F2_r, then W0, W1, W2
TINY = 1e-100  # kernels.FLUSH_TINY: a state with all |x| below it is zeroed every 64 steps


@intrinsic
def fma(typingctx, a, b, c):
    """a * b + c with one rounding (llvm.fma): the same result in scalar and SIMD code."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        return builder.fma(*args)

    return sig, codegen


# Pairs of modes as 2-lane vectors (UniTuple(float64, 2) <-> <2 x double>): the single
# kernel for even N runs the scalar step's arithmetic two modes at a time.
_V2 = ir.VectorType(ir.DoubleType(), 2)
_P2 = types.UniTuple(types.float64, 2)


def _vec(builder, t):
    v = ir.Constant(_V2, ir.Undefined)
    for i in range(2):
        v = builder.insert_element(v, builder.extract_value(t, i), ir.Constant(ir.IntType(32), i))
    return v


def _tup(context, builder, v):
    out = context.get_constant_undef(_P2)
    for i in range(2):
        out = builder.insert_value(out, builder.extract_element(v, ir.Constant(ir.IntType(32), i)), i)
    return out


@intrinsic
def pfma(typingctx, a, b, c):
    """Lane-wise fma of two mode pairs (llvm.fma.v2f64: the scalar fma's rounding)."""
    def codegen(context, builder, signature, args):
        f = cgutils.get_or_insert_function(builder.module, ir.FunctionType(_V2, [_V2] * 3), "llvm.fma.v2f64")
        return _tup(context, builder, builder.call(f, [_vec(builder, x) for x in args]))
    return _P2(_P2, _P2, _P2), codegen


def _pair_binop(op, doc):
    """A lane-wise binary operation of two mode pairs (``op``: an llvmlite builder method)."""
    @intrinsic
    def binop(typingctx, a, b):
        def codegen(context, builder, signature, args):
            return _tup(context, builder, getattr(builder, op)(_vec(builder, args[0]), _vec(builder, args[1])))
        return _P2(_P2, _P2), codegen
    binop.__doc__ = doc
    return binop


padd = _pair_binop("fadd", "Lane-wise a + b.")
psub = _pair_binop("fsub", "Lane-wise a - b.")
pmul = _pair_binop("fmul", "Lane-wise a * b.")


@intrinsic
def plo_hi(typingctx, a, b):
    """(a0, b1)."""
    def codegen(context, builder, signature, args):
        v = builder.shuffle_vector(_vec(builder, args[0]), _vec(builder, args[1]),
                                   ir.Constant(ir.VectorType(ir.IntType(32), 2), [0, 3]))
        return _tup(context, builder, v)
    return _P2(_P2, _P2), codegen


@intrinsic
def pswap(typingctx, a):
    """(a1, a0)."""
    def codegen(context, builder, signature, args):
        v = _vec(builder, args[0])
        return _tup(context, builder, builder.shuffle_vector(v, v, ir.Constant(ir.VectorType(ir.IntType(32), 2), [1, 0])))
    return _P2(_P2), codegen


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def maneuver(kind, tab, t):
    """Omega(t), Omega'(t), right-continuous at breakpoints."""
    return maneuver_eps(kind, tab, t, 1, 0.0)


@njit(cache=True, inline="always")
def sincos_pulse(ph):
    """sin(ph), cos(ph) for ph in [-0.1, pi + 0.1] (a half-sine pulse's phase), inline.

    Taylor polynomials about pi/2 (u = ph - pi/2, |u| < 1.68; truncation < 1e-17), in
    FMAs: no libm call, so the step's registers survive and the lanes stay vectorised.
    """
    u = ph - 1.5707963267948966
    u2 = u * u
{COS_POLY}
{SIN_POLY}
    return c, -(u * s)


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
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


@njit(cache=True)
def integrate_single(coef, kind, tab, xinit, t0, h, nsteps, rec_every, out):
    """RK4 from xinit at t0; writes the state every rec_every steps into out (T, NX), row 0 = xinit.

    Returns the number of completed steps (== nsteps unless the state turned non-finite).
"""
{LOAD_SINGLE}
{X_FROM_X0}
    for i in range(NX):
        out[0, i] = xinit[i]
    om0, omd0 = maneuver(kind, tab, t0)
    om1, omd1 = om0, omd0
    om2, omd2 = om0, omd0
    row = 1
    until_rec = rec_every
    until_check = 64
{SINGLE_LOOPS}
    return nsteps


@njit(cache=True)
def wk_forcing(WK, l, om0, omd0, om1, omd1, om2, omd2):
    """Lane l's forcing rows of WK from Omega, Omega' at the three stage times."""
{WK_FORCING}


@njit(cache=True)
def load_wk(coefs, kinds, tabs, x0s, lo, w, t0, WK):
    """Fill a block's flat work array WK (ROWS * BLOCK; row r of lane l at r * BLOCK + l):
    rows 0..NX-1 the state, then the packed coefficients, then the forcing F0_r, F1_r, F2_r,
    W0, W1, W2 of the three stage times. Returns whether any lane's maneuver varies in time
    (else the forcing rows hold for the whole run)."""
    varying = False
    for l in range(w):
        src = lo + l
        for i in range(NX):
            WK[i * BLOCK + l] = x0s[src, i]
        for i in range(NC):
            WK[(NX + i) * BLOCK + l] = coefs[src, i]
        om, omd = maneuver(kinds[src], tabs[src], t0)
        wk_forcing(WK, l, om, omd, om, omd, om, omd)
        if kinds[src] != 0:
            varying = True
    return varying


@njit(cache=True)
def wk_maneuver(kinds, tabs, lo, w, t, h, WK):
    """Forcing rows of the block's lanes at the RK4 stage times of the step [t, t + h]."""
    for l in range(w):
        k = kinds[lo + l]
        if k != 0:
            om0, omd0, om1, omd1, om2, omd2 = stage_maneuver(k, tabs[lo + l], t, h)
            wk_forcing(WK, l, om0, omd0, om1, omd1, om2, omd2)


@njit(cache=True)
def wk_step(WK, w, h):
    """One RK4 step of the block's w lanes in place. The lane loop has a runtime trip count
    and constant row strides, so LLVM vectorises it without alias checks."""
    for l in range(w):
{LOAD_WK}
{STEP_WK}
{WK_FROM_Y}


@njit(cache=True)
def wk_flush(WK, w):
    """Zero the state of each of the block's w lanes whose components all have |x| < TINY
    (no subnormals; called after steps 64, 128, ..., as integrate_single flushes)."""
    for l in range(w):
        tiny = True
        for i in range(NX):
            if not abs(WK[i * BLOCK + l]) < TINY:
                tiny = False
        if tiny:
            for i in range(NX):
                WK[i * BLOCK + l] = 0.0


@njit(cache=True)
def wk_finite(WK, l):
    """Whether lane l's state in WK is finite."""
    for i in range(NX):
        if not math.isfinite(WK[i * BLOCK + l]):
            return False
    return True


@njit(cache=True, parallel=True)
def integrate_batch(coefs, kinds, tabs, x0s, t0, h, nsteps, rec_every, out, done):
    """B independent trajectories, lanes in blocks of BLOCK, blocks in parallel.

    out (B, T, NX); done (B,) receives the completed steps per lane (< nsteps: diverged,
    records from then on NaN). The arithmetic is the text of integrate_single: results
    agree bit for bit.
    """
    nb = x0s.shape[0]
    nblocks = (nb + BLOCK - 1) // BLOCK
    for blk in prange(nblocks):
        lo = blk * BLOCK
        w = min(BLOCK, nb - lo)
        WK = np.empty(ROWS * BLOCK)
        alive = np.ones(BLOCK, dtype=np.bool_)
        varying = load_wk(coefs, kinds, tabs, x0s, lo, w, t0, WK)
        for l in range(w):
            done[lo + l] = nsteps
            for i in range(NX):
                out[lo + l, 0, i] = x0s[lo + l, i]
        row = 1
        for step in range(nsteps):
            if varying:
                wk_maneuver(kinds, tabs, lo, w, t0 + step * h, h, WK)
            wk_step(WK, w, h)
            if (step + 1) % 64 == 0:
                wk_flush(WK, w)
            record = (step + 1) % rec_every == 0
            if record or (step + 1) % 64 == 0:
                for l in range(w):
                    if alive[l] and not wk_finite(WK, l):
                        alive[l] = False
                        done[lo + l] = step + 1
                    if record:
                        for i in range(NX):
                            out[lo + l, row, i] = WK[i * BLOCK + l] if alive[l] else np.nan
                if record:
                    row += 1


@njit(cache=True)
def wk_tangent_step(WK, w, h):
    """One RK4 step of the block's lanes and of one tangent vector each (rows ROWS..ROWS+NX-1
    of WK): the state arithmetic is wk_step's, the tangent the exact linearisation."""
    for l in range(w):
{LOAD_WKT}
{TSTEP_WK}
{WKT_FROM_Y}


@njit(cache=True, parallel=True)
def tangent1_batch(coefs, kinds, tabs, x0s, y0s, t0, h, n_transient, n_measure, renorm_every,
                   x_final, logs, done):
    """Largest-exponent Benettin integration, lanes vectorised in blocks (blocks in parallel).

    y0s (B, NX) initial tangent vectors, normalised every renorm_every steps and at the end;
    logs (B,) the sums of the logs of the norms after n_transient steps (divide by
    n_measure * h); x_final (B, NX); done (B,) completed steps (< total: non-finite).
    """
    nb = x0s.shape[0]
    nblocks = (nb + BLOCK - 1) // BLOCK
    nsteps = n_transient + n_measure
    for blk in prange(nblocks):
        lo = blk * BLOCK
        w = min(BLOCK, nb - lo)
        WK = np.empty((ROWS + NX) * BLOCK)
        alive = np.ones(BLOCK, dtype=np.bool_)
        varying = load_wk(coefs, kinds, tabs, x0s, lo, w, t0, WK)
        for l in range(w):
            for i in range(NX):
                WK[(ROWS + i) * BLOCK + l] = y0s[lo + l, i]
            logs[lo + l] = 0.0
            done[lo + l] = nsteps
        until = renorm_every
        for step in range(nsteps):
            if varying:
                wk_maneuver(kinds, tabs, lo, w, t0 + step * h, h, WK)
            wk_tangent_step(WK, w, h)
            if (step + 1) % 64 == 0:
                wk_flush(WK, w)
            until -= 1
            if until == 0 or step + 1 == nsteps:
                until = renorm_every
                for l in range(w):
                    if not alive[l]:
                        continue
                    nrm = 0.0
                    fin = True
                    for i in range(NX):
                        zi = WK[(ROWS + i) * BLOCK + l]
                        nrm += zi * zi
                        fin = fin and math.isfinite(WK[i * BLOCK + l])
                    nrm = math.sqrt(nrm)
                    if not (fin and math.isfinite(nrm) and nrm > 0.0):
                        alive[l] = False
                        done[lo + l] = step + 1
                        continue
                    if step + 1 > n_transient:
                        logs[lo + l] += math.log(nrm)
                    for i in range(NX):
                        WK[(ROWS + i) * BLOCK + l] /= nrm
        for l in range(w):
            for i in range(NX):
                x_final[lo + l, i] = WK[i * BLOCK + l]


@njit(cache=True, inline="always")
def _acc(c, om, omd, xs, out):
    """a'' into out (N,) for the state xs (NX,) -- the loop form used by the tangent kernel."""
    S = 0.0
    for s in range(N):
        S += c[N * N + 4 * N + s] * xs[s] * xs[s]
    W = c[N * N + 6 * N + 1] * om * om
    for r in range(N):
        g = 0.0
        for s in range(N):
            g += c[r * N + s] * xs[s]
        out[r] = (c[N * N + r] + omd * c[N * N + N + r] + om * c[N * N + 2 * N + r]
                  - c[N * N + 6 * N] * xs[N + r] - g - c[N * N + 3 * N + r] * xs[r] * S - W * xs[r])


@njit(cache=True, inline="always")
def _jac_vec(c, om, xs, y, out):
    """(d a''/d x) y into out (N,) for tangent vector y (NX,) at state xs."""
    S = 0.0
    Sy = 0.0
    for s in range(N):
        q = c[N * N + 4 * N + s]
        S += q * xs[s] * xs[s]
        Sy += q * xs[s] * y[s]
    W = c[N * N + 6 * N + 1] * om * om
    for r in range(N):
        g = 0.0
        for s in range(N):
            g += c[r * N + s] * y[s]
        cr = c[N * N + 3 * N + r]
        out[r] = (-c[N * N + 6 * N] * y[N + r] - g - cr * (S * y[r] + 2.0 * xs[r] * Sy) - W * y[r])


@njit(cache=True)
def rhs(c, om, omd, x, out):
    """x' of Eq. 20 into out (NX,) (loop form; for tests, scipy and equilibria)."""
    acc = np.empty(N)
    _acc(c, om, omd, x, acc)
    for i in range(N):
        out[i] = x[N + i]
        out[N + i] = acc[i]
'''


def _indent_block(lines: list[str]) -> str:
    return "\n".join(lines)


def _tangent_lines(n: int, a: list[str], za: list[str], vk: tuple[str, str] | None, out: str
                   ) -> list[str]:
    """Lines computing ``out{r}``: the derivative of a_r'' (as :func:`_acc_lines` computes it,
    whose ``nd{r}`` must be current) along the tangent at stage positions ``a``, the tangent's
    stage positions ``za``; ``tb{r} = -delta zv_r`` and ``vk`` as in :func:`_acc_lines`."""
    dS = _fma_chain([(f"{float((s_ + 1) ** 2)!r} * {a[s_]}", za[s_]) for s_ in range(n)], "0.0")
    lines = [f"dS2 = 2.0 * {dS}"]
    for r in range(n):
        t = _fma_chain(_offdiag_terms(n, r, za), f"tb{r}")
        if vk is not None:
            t = f"fma({vk[0]}, {vk[1]}{r}, {t})"
        lines.append(f"{out}{r} = fma(nd{r}, {za[r]}, fma(kr{r} * {a[r]}, dS2, {t}))")
    return lines


def _tangent_step_lines(n: int, indent: str) -> list[str]:
    """One RK4 step of the state x (as :func:`_step_lines`, same text) and of one tangent
    vector z, the exact linearisation of that step, into y{i} and yz{i}."""
    x = [f"x{i}" for i in range(2 * n)]
    z = [f"z{i}" for i in range(2 * n)]
    a, v, za, zv = x[:n], x[n:], z[:n], z[n:]
    stage_times = (0, 1, 1, 2)
    L: list[str] = list(_STEP_CONSTS)
    for j in sorted(set(stage_times)):
        L += [f"b{j}_{r} = fma(ndl, {v[r]}, F{j}_{r})" for r in range(n)]
    L += [f"tb{r} = ndl * {zv[r]}" for r in range(n)]
    L += _acc_lines(n, a, "b0", None, "k1v")
    L += _tangent_lines(n, a, za, None, "dk1v")
    for (k, c, prev), j in zip(_STAGES, stage_times[1:]):
        L += _stage_position_lines(n, k, a, v, "k", "sa", "ahv")
        L += _stage_position_lines(n, k, za, zv, "dk", "ta", "tahv")
        sa = [f"sa{k}_{i}" for i in range(n)]
        L += _acc_lines(n, sa, f"b{j}", (c, f"k{prev}v"), f"k{k}v")
        L += _tangent_lines(n, sa, [f"ta{k}_{i}" for i in range(n)], (c, f"dk{prev}v"), f"dk{k}v")
    y = [f"y{i}" for i in range(2 * n)]
    yz = [f"yz{i}" for i in range(2 * n)]
    L += _final_lines(n, v, "k", "ahv", y[:n], y[n:])
    L += _final_lines(n, zv, "dk", "tahv", yz[:n], yz[n:])
    return [indent + line for line in L]


def _source(n: int) -> str:
    nx = 2 * n
    sensor_offset = n * n + 5 * n
    wk_load = [f"        x{i} = WK[{i * BLOCK} + l]" for i in range(nx)]
    wk_load += _load_coef_lines_wk(n, "        ")
    omr = nx + coef_size(n)
    forcing_names = [f"F{j}_{r}" for j in range(3) for r in range(n)] + ["W0", "W1", "W2"]
    wk_load += [f"        {name} = WK[{(omr + k) * BLOCK} + l]" for k, name in enumerate(forcing_names)]
    wk_load += ["        " + line for line in _derived_coef_lines(n) + _diag_lines(n)]
    wk_forcing = _load_coef_lines_wk(n, "    ", names=("p", "d", "v"))
    wk_forcing += ["    " + line for line in _forcing_lines(n)]
    wk_forcing += [f"    WK[{(omr + k) * BLOCK} + l] = {name}" for k, name in enumerate(forcing_names)]
    wk_store = [f"        WK[{i * BLOCK} + l] = y{i}" for i in range(nx)]
    fields = dict(
        N=n,
        NX=nx,
        BLOCK=BLOCK,
        SENSOR=sensor_offset,
        WK_FORCING=_indent_block(wk_forcing),
        LOAD_SINGLE=_indent_block(_load_coef_lines(n, "coef", "    ")
                                  + ["    " + line for line in _derived_coef_lines(n)]),
        X_FROM_X0=_indent_block([f"    x{i} = xinit[{i}]" for i in range(nx)]),
        SINGLE_LOOPS=_indent_block(_pair_single_loops(n) if n % 2 == 0 else _single_loops(n)),
        LOAD_WKT=_indent_block(wk_load + [f"        z{i} = WK[{(omr + 3 * n + 3 + i) * BLOCK} + l]" for i in range(nx)]),
        TSTEP_WK=_indent_block(_tangent_step_lines(n, "        ")),
        WKT_FROM_Y=_indent_block(wk_store + [f"        WK[{(omr + 3 * n + 3 + i) * BLOCK} + l] = yz{i}" for i in range(nx)]),
        STEP_LANE=_indent_block(["                " + line for line in _forcing_lines(n) + _diag_lines(n)]
                                + _step_lines(n, "                ")),
        X_FROM_E=_indent_block([f"                x{i} = E[{i} * ES + l]" for i in range(nx)]),
        E_FROM_Y=_indent_block([f"                E[{i} * ES + l] = y{i}" for i in range(nx)]),
        NC=coef_size(n),
        COS_POLY=_indent_block(_taylor_horner("u2", "c", odd=False, terms=12)),
        SIN_POLY=_indent_block(_taylor_horner("u2", "s", odd=True, terms=11)),
        LOAD_WK=_indent_block(wk_load),
        STEP_WK=_indent_block(_step_lines(n, "        ")),
        WK_FROM_Y=_indent_block(wk_store),
    )
    parts = [_TEMPLATE.format(**fields), _kernel_src_analysis.TEMPLATE.format(**fields),
             _kernel_src_env.HEADER.format(**fields)]
    blocks = _env_block_fields(n)
    for env_fields in blocks:
        parts.append(_kernel_src_env.BLOCK.format(**fields, **env_fields))
    for env_fields, step in zip(blocks, _kernel_src_env.STEP_DOCS):
        parts.append(_kernel_src_env.WRAPPERS.format(**fields, BLOCK_NAME=env_fields["BLOCK_NAME"], STEP_NAME=step,
                                                      STEP_DOC=_kernel_src_env.STEP_DOCS[step]))
    src = "\n\n".join(parts)
    return src + _serial_twin(src, "integrate_batch")


def _env_block_fields(n: int) -> tuple[dict[str, str], dict[str, str]]:
    """Fields of the env block template: shared coefficients (``_env_block``) and one
    coefficient row per panel (``_env_block_lanes``). Lanes may differ only in what a flight
    condition changes: ``lam`` (``L_rs = lam A_rs``, ``delta``, ``gamma``, ``d``, ``v``), the
    diagonal of ``G`` (in-plane load) and ``p`` (static pressure); those locals are copied
    into the work array E once per block and loaded per lane, the rest (``kappa``, the
    sensor) are read from the block's first row (``BatchCore`` checks that the rows agree
    there)."""
    shared_load = _load_coef_lines(n, "coef", "    ") + ["    " + line for line in _derived_coef_lines(n)]
    shared = dict(
        BLOCK_NAME="_env_block", LOAD_SHARED=_indent_block(shared_load),
        E_ROWS="NX + 9", STORE_LANE_COEF="", LOAD_LANE_COEF="",
        CS_LANE="coef[SENSOR + r]", CS_J="coef[SENSOR + r]",
    )
    lane_names = [line.split(" = ")[0] for line in _derived_coef_lines(n) if line.startswith(("L", "ngd", "ndl"))]
    lane_names += [f"{c}{r}" for c in "pv" for r in range(0, n, 2)] + [f"d{r}" for r in range(n)] + ["gm"]
    first = 2 * n + 9  # first coefficient row of E (after state, ramp, reductions, w)
    es = 2 * _kernel_src_env.ENV_BLOCK
    row_load = [line.replace("coef[", "coef[lo0, ") for line in shared_load]
    own = _load_coef_lines(n, "coef", "                ") + [
        "                " + line for line in _derived_coef_lines(n)]
    own = [line.replace("coef[", "coef[b, ") for line in own]
    store = own + [f"                E[{(first + k) * es} + q] = {name}" for k, name in enumerate(lane_names)]
    lanes = dict(
        BLOCK_NAME="_env_block_lanes", LOAD_SHARED=_indent_block(row_load),
        E_ROWS=f"NX + 9 + {len(lane_names)}",
        STORE_LANE_COEF=_indent_block(store),
        LOAD_LANE_COEF=_indent_block([f"                {name} = E[{(first + k) * es} + l]"
                                      for k, name in enumerate(lane_names)]),
        CS_LANE="coef[lo0, SENSOR + r]", CS_J="coef[lo0, SENSOR + r]",
    )
    return shared, lanes


def _serial_twin(src: str, name: str) -> str:
    """A copy of the parallel kernel ``name`` compiled without threads (``name_serial``):
    one block gains nothing from threads, and OpenMP start-up dominates small calls."""
    head = f"@njit(cache=True, parallel=True)\ndef {name}("
    start = src.index(head)
    end = src.index("\n\n\n@", start)
    body = src[start:end].replace(head, f"@njit(cache=True)\ndef {name}_serial(", 1)
    return "\n\n\n" + body + "\n"


def _load_coef_lines_wk(n: int, indent: str, names: tuple[str, ...] | None = None) -> list[str]:
    """As :func:`_load_coef_lines`, reading lane ``l`` of a block's flat work array WK
    (only the locals whose name starts with one of ``names``, plus ``gm``, when given)."""
    out = []
    for line in _load_coef_lines(n, "C", indent):
        var = line.strip().split(" ")[0]
        if names is not None and not (var == "gm" or (var[0] in names and var[1:].isdigit())):
            continue
        head, idx = line.rsplit("[", 1)
        out.append(f"{head.replace('C', 'WK')}[{(2 * n + int(idx[:-1])) * BLOCK} + l]")
    return out


class CacheWarning(UserWarning):
    """The kernel cache could not be used as it is (damaged entry, unwritable directory)."""


class _Unwritable(Exception):
    """A cache directory that cannot be created or written (not a security problem)."""


_WARNED: set[str] = set()


def _warn_once(message: str) -> None:
    if message not in _WARNED:
        _WARNED.add(message)
        warnings.warn(message, CacheWarning, stacklevel=3)


def _private_dir_problem(path: Path, allow_symlink: bool) -> str | None:
    """What makes the existing ``path`` unsafe for code we import (None: a directory owned
    by the current user, not writable by group or others)."""
    st = os.stat(path) if allow_symlink else os.lstat(path)
    if stat.S_ISLNK(st.st_mode):
        return "is a symbolic link"
    if not stat.S_ISDIR(st.st_mode):
        return "is not a directory"
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        return f"is owned by uid {st.st_uid}, not by the current user (uid {os.getuid()})"
    if st.st_mode & 0o022:
        return f"is writable by group or others (mode {stat.S_IMODE(st.st_mode):04o})"
    return None


def _private_dir(path: Path, allow_symlink: bool = True) -> Path:
    """``path`` as a private cache directory: created with mode 0700 when missing, checked
    (owner, mode) and probed for writing. Raises ``PermissionError`` (unsafe: names the
    path and the problem) or ``_Unwritable``."""
    try:
        path.mkdir(mode=0o700, parents=True)
    except FileExistsError:
        pass
    except OSError as exc:
        raise _Unwritable(f"cannot create {path}: {exc}") from None
    problem = _private_dir_problem(path, allow_symlink)
    if problem is not None:
        raise PermissionError(f"flutter_gym kernel cache {path} {problem}: refusing to import code from it "
                              "(it must be owned by you and not group/world-writable, e.g. mode 0700)")
    try:
        fd, probe = tempfile.mkstemp(dir=path, prefix=".write_test")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise _Unwritable(f"cannot write to {path}: {exc}") from None
    return path


def _fallback_dir() -> Path:
    """The per-user fallback under the temporary directory."""
    user = str(os.getuid()) if hasattr(os, "getuid") else getpass.getuser()
    return Path(tempfile.gettempdir()) / f"flutter_gym_kernels-{user}"


def _cache_dir() -> Path | None:
    """The kernel cache directory, or None: compile in memory (with one ``CacheWarning``).

    ``FLUTTER_GYM_CACHE`` when set (``ValueError`` when it is not a private directory), else
    ``~/.cache/flutter_gym``, else a per-user directory under the temporary directory (never
    a symbolic link). A directory is used only when it is owned by the current user and not
    writable by group or others; a new one is created with mode 0700."""
    root = os.environ.get("FLUTTER_GYM_CACHE")
    if root:
        try:
            return _private_dir(Path(root))
        except PermissionError as exc:
            raise ValueError(f"FLUTTER_GYM_CACHE={root!r}: {exc}") from None
        except _Unwritable as exc:
            _warn_once(f"flutter_gym: kernel cache unusable ({exc}); compiling in memory (not cached)")
            return None
    problems = []
    for path, allow_symlink in ((Path.home() / ".cache" / "flutter_gym", True), (_fallback_dir(), False)):
        try:
            return _private_dir(path, allow_symlink)
        except (PermissionError, _Unwritable) as exc:
            problems.append(str(exc))
    _warn_once(f"flutter_gym: no usable kernel cache ({'; '.join(problems)}); compiling in memory (not cached)")
    return None


class _GuardedCache:
    """A numba function cache that never fails the run: an entry that cannot be loaded is
    removed (warning naming its files) and recompiled; a failed save (full disk, read-only)
    warns once and keeps the compiled code in memory."""

    def __init__(self, inner: Any) -> None:
        self._inner = inner

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    def _entry_files(self) -> list[Path]:
        cf = getattr(self._inner, "_cache_file", None)
        if cf is None:
            return []
        folder = Path(cf._cache_path)
        return [folder / cf._index_name] + sorted(folder.glob(cf._data_name_pattern.replace("{number:d}", "*")))

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        try:
            return self._inner.load_overload(sig, target_context)
        except Exception as exc:  # damaged entry: EOFError, UnpicklingError, ...
            files = [f for f in self._entry_files() if f.exists()]
            for f in files:
                try:
                    f.unlink()
                except OSError:
                    pass
            warnings.warn(f"flutter_gym: damaged numba cache entry {', '.join(map(str, files)) or '?'} "
                          f"({type(exc).__name__}: {exc}); removed it and recompiling", CacheWarning, stacklevel=2)
            return None

    def save_overload(self, sig: Any, data: Any) -> None:
        try:
            self._inner.save_overload(sig, data)
        except OSError as exc:  # ENOSPC, EROFS, EACCES: the compiled code is used from memory
            _warn_once(f"flutter_gym: cannot save to the kernel cache {getattr(self._inner, 'cache_path', '?')} "
                       f"({exc}); this run keeps the compiled kernels in memory")


def _exec_module(name: str, src: str, filename: str) -> ModuleType:
    spec = importlib.machinery.ModuleSpec(name, None, origin=filename)
    spec.has_location = True  # the module's file attribute names the source (or "<...>")
    module = importlib.util.module_from_spec(spec)
    linecache.cache[filename] = (len(src), None, src.splitlines(True), filename)
    sys.modules[name] = module
    try:
        exec(compile(src, filename, "exec"), module.__dict__)
    except BaseException:
        sys.modules.pop(name, None)
        raise
    return module


def _guard_caches(module: ModuleType) -> None:
    from numba.core.dispatcher import Dispatcher

    for obj in list(vars(module).values()):
        if isinstance(obj, Dispatcher) and hasattr(obj, "_cache") and hasattr(obj._cache, "_cache_file"):
            obj._cache = _GuardedCache(obj._cache)


def _write_source(folder: Path, name: str, src: str) -> Path:
    """The module's source file in ``folder`` (rewritten atomically when stale)."""
    path = folder / f"{name}.py"
    try:
        current = path.read_text()
    except (OSError, UnicodeDecodeError):
        current = None
    if current != src:
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        try:
            with os.fdopen(fd, "w") as fh:
                fh.write(src)
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
    return path


def _load_module(n: int) -> ModuleType:
    """Generate, write (when a cache directory is usable) and import the module for n modes;
    without a usable cache, the same source compiled in memory (numba ``cache=False``)."""
    src = _source(n)
    digest = hashlib.sha256(src.encode()).hexdigest()[:12]
    name = f"flutter_gym_kernels_n{n}_{digest}"
    folder = _cache_dir()
    if folder is not None:
        try:
            path = _write_source(folder, name, src)
            module = _exec_module(name, src, str(path))
        except (OSError, RuntimeError) as exc:  # full disk; numba: "cannot cache function"
            _warn_once(f"flutter_gym: kernel cache {folder} unusable ({exc}); compiling in memory (not cached)")
        else:
            _guard_caches(module)
            return module
    return _exec_module(name, src.replace("@njit(cache=True", "@njit(cache=False"), f"<flutter_gym kernels n={n}>")


@lru_cache(maxsize=None)
def kernels_for(n: int) -> ModuleType:
    """The compiled kernel module for ``n`` modes (generated, cached on disk)."""
    if not isinstance(n, (int, np.integer)) or not 1 <= int(n) <= 32:
        raise ValueError(f"kernels_for: n must be an int in 1..32, got {n!r}")
    return _load_module(int(n))
