"""Source of the straight-line RK4 steps for N modes (the only generated code).

For each number of modes the step of Eq. 20 is written out as scalar code: loops over
modes unrolled, only the structurally non-zero entries of ``G = lam A + diag`` kept
(``A_rs`` vanishes for even ``r + s``), ``kappa r^2`` and the pattern of ``A`` as literals,
every multiply-add an explicit :func:`~flutter_gym.kernels.intrinsics.fma`. The state
lives in registers; the batched drivers run the same function in a loop over lanes that
LLVM vectorises. For even N a second form runs the same operations two modes at a time
(2-lane vectors, ``pfma``): the chain of dependent multiply-adds, not the ports, bounds a
single trajectory; both forms agree bit for bit.

Generated functions (all ``@njit(inline="always")``; tuples in, tuples out):

- ``consts(coef, h) -> C``: the step's constants from the packed coefficients (``CONST_NAMES``);
- ``forcing(C, om0, omd0, om1, omd1, om2, omd2) -> F``: state-independent forcing at the
  stage times t, t + h/2, t + h (``forcing_const(C, om, omd)``: one set, a constant maneuver);
- ``step(x, C, F) -> y`` / ``step_const(x, C, F0)``: one RK4 step of the state tuple;
- ``tangent_step(x, z, C, F) -> (y, yz)``: the step and its exact linearisation along z;
- even N: ``pair_consts``, ``pair_forcing(_const)``, ``pair_step(_const)``, ``to_pairs``,
  ``from_pairs`` (the mode-pair form);
- ``load_x / store_x``, ``load_c / store_c``, ``load_f / store_f``: a tuple from / into
  rows of a lane-strided work array (``A[(row0 + i) * stride + l]``).
"""

from __future__ import annotations

from ..params import aero_pattern

__all__ = ["const_names", "forcing_names", "step_source"]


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


def _forcing_lines(n: int, js: tuple[int, ...] = (0, 1, 2)) -> list[str]:
    """State-independent part of a'' at the three stage times: F{j}_r = p_r + Omega' d_r +
    Omega v_r and W{j} = gamma Omega^2, from ``om{j}, omd{j}`` (j = 0: t, 1: t + h/2, 2: t + h);
    the pressure and Omega terms vanish for even mode numbers (``1 - (-1)^r``)."""
    lines = []
    for j in js:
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
    lines += [
        f"L{r}_{s} = la * {float(pattern[r, s])!r}" for r in range(n) for s in range(r + 1, n) if pattern[r, s] != 0.0
    ]
    return lines


def _diag_lines(n: int, js: tuple[int, ...] = (0, 1, 2)) -> list[str]:
    """``ngw{j}_{r} = -(G_rr + gamma Omega^2)`` at the three stage times (from the forcing),
    as ``(-G_rr) - W``: the same rounding, one operation."""
    return [f"ngw{j}_{r} = ngd{r} - W{j}" for j in js for r in range(n)]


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
    for (k, c, prev), j in zip(_STAGES, stage_times[1:], strict=True):
        for q in range(m2):
            if k == 2:
                L.append(f"PS2_{q} = pfma(PHH, {V[q]}, {A[q]})")
            elif k == 3:
                L.append(f"PS3_{q} = pfma(PHQ, PK1_{q}, PS2_{q})")
            else:
                L.append(f"PAHV{q} = pfma(PH, {V[q]}, {A[q]})")
                L.append(f"PS4_{q} = pfma(PHHH, PK2_{q}, PAHV{q})")
        L += _pair_acc_lines(n, [f"PS{k}_{q}" for q in range(m2)], f"PB{j}", (f"P{c.upper()}", f"PK{prev}_"), f"PK{k}_")
    for q in range(m2):
        L.append(f"PW23_{q} = padd(PK2_{q}, PK3_{q})")
        L.append(f"{A[q]} = pfma(PH26, padd(padd(PK1_{q}, PK2_{q}), PK3_{q}), PAHV{q})")
        L.append(f"{V[q]} = pfma(PH6, padd(padd(PK1_{q}, PK4_{q}), padd(PW23_{q}, PW23_{q})), {V[q]})")
    return L


_STEP_CONSTS = [
    "hh = 0.5 * h",
    "h6 = h / 6.0",
    "hq = hh * hh",
    "hhh = h * hh",
    "h26 = h * h6",
    "cdh = ndl * hh",
    "cd1 = ndl * h",
]
#: (stage, coefficient of the previous stage's acceleration in the stage velocity's damping
#: term, that stage) for stages 2..4 of classical RK4.
_STAGES = ((2, "cdh", 1), (3, "cdh", 2), (4, "cd1", 3))


def _stage_position_lines(n: int, k: int, a: list[str], v: list[str], kv: str, sa: str, ahv: str) -> list[str]:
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
    L: list[str] = []
    for j in sorted(set(stage_times)):
        L += [f"b{j}_{r} = fma(ndl, {v[r]}, F{j}_{r})" for r in range(n)]
    L += _acc_lines(n, a, f"b{stage_times[0]}", None, "k1v")
    for (k, c, prev), j in zip(_STAGES, stage_times[1:], strict=True):
        L += _stage_position_lines(n, k, a, v, "k", "sa", "ahv")
        L += _acc_lines(n, [f"sa{k}_{i}" for i in range(n)], f"b{j}", (c, f"k{prev}v"), f"k{k}v")
    y = [f"y{i}" for i in range(2 * n)]
    L += _final_lines(n, v, "k", "ahv", y[:n], y[n:])
    return [indent + line for line in L]


def _tangent_lines(n: int, a: list[str], za: list[str], vk: tuple[str, str] | None, out: str) -> list[str]:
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
    L: list[str] = []
    for j in sorted(set(stage_times)):
        L += [f"b{j}_{r} = fma(ndl, {v[r]}, F{j}_{r})" for r in range(n)]
    L += [f"tb{r} = ndl * {zv[r]}" for r in range(n)]
    L += _acc_lines(n, a, "b0", None, "k1v")
    L += _tangent_lines(n, a, za, None, "dk1v")
    for (k, c, prev), j in zip(_STAGES, stage_times[1:], strict=True):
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


def const_names(n: int) -> list[str]:
    """Names of the entries of the constants tuple ``C`` of ``consts`` (in order)."""
    names = [line.split(" = ")[0].strip() for line in _load_coef_lines(n, "coef", "")]
    names += [line.split(" = ")[0] for line in _derived_coef_lines(n)]
    return names + ["h"] + [line.split(" = ")[0] for line in _STEP_CONSTS]


def forcing_names(n: int, js: tuple[int, ...] = (0, 1, 2)) -> list[str]:
    """Names of the entries of the forcing tuple ``F`` of stage-time sets ``js``."""
    return (
        [f"F{j}_{r}" for j in js for r in range(n)]
        + [f"W{j}" for j in js]
        + [f"ngw{j}_{r}" for j in js for r in range(n)]
    )


def _pair_names(n: int, lines: list[str]) -> list[str]:
    return [line.split(" = ")[0] for line in lines]


def _tuple(names: list[str]) -> str:
    """A tuple expression over ``names``, wrapped at about 100 characters."""
    rows, row = [], []
    for nm in names:
        row.append(nm)
        if sum(len(x) + 2 for x in row) > 96:
            rows.append(", ".join(row))
            row = []
    if row:
        rows.append(", ".join(row))
    body = ",\n            ".join(rows)
    return f"({body},)" if len(names) == 1 else f"({body})"


def _unpack(var: str, names: list[str]) -> list[str]:
    return [f"{nm} = {var}[{k}]" for k, nm in enumerate(names)]


def _function(head: str, doc: str, body: list[str], ret: str) -> list[str]:
    return (
        ["", "", '@njit(inline="always")', f"def {head}:", f'    """{doc}"""']
        + ["    " + line for line in body]
        + [f"    return {ret}"]
    )


def _loader(name: str, k: int) -> list[str]:
    get = [f"A[(row0 + {i}) * stride + l]" for i in range(k)]
    load = _function(
        f"load_{name}(A, row0, stride, l)", f"Rows row0..row0+{k - 1} of lane l as a tuple.", [], _tuple(get)
    )
    store = _function(
        f"store_{name}(A, row0, stride, l, t)",
        f"The {k}-tuple t into rows row0.. of lane l.",
        [f"A[(row0 + {i}) * stride + l] = t[{i}]" for i in range(k)],
        "None",
    )
    return load + store


def step_source(n: int) -> str:
    """The generated module for ``n`` modes (straight-line steps and tuple loaders)."""
    nx = 2 * n
    cn = const_names(n)
    fn, f0 = forcing_names(n), forcing_names(n, (0,))
    xs = [f"x{i}" for i in range(nx)]
    ys = [f"y{i}" for i in range(nx)]
    zs = [f"z{i}" for i in range(nx)]
    L = [
        f"# Generated by flutter_gym.kernels.codegen for N = {n}: the straight-line RK4 steps only.",
        "from numba import njit",
        "",
        "from flutter_gym.kernels.intrinsics import fma, padd, pfma, plo_hi, pmul, psub, pswap  # noqa: F401",
        "",
        f"N = {n}",
        f"NX = {nx}",
        f"NCONST = {len(cn)}",
        f"NFORCING = {len(fn)}",
    ]
    consts_body = _load_coef_lines(n, "coef", "") + _derived_coef_lines(n) + list(_STEP_CONSTS)
    L += _function(
        "consts(coef, h)", "The step's constants (CONST_NAMES) from the packed coefficients.", consts_body, _tuple(cn)
    )
    cf = ["p", "d", "v", "gm", "ngd"]
    need = [nm for nm in cn if nm == "gm" or (nm.rstrip("0123456789") in cf and nm[-1].isdigit())]
    L += _function(
        "forcing(C, om0, omd0, om1, omd1, om2, omd2)",
        "Forcing at the stage times t, t + h/2, t + h from Omega, Omega' there.",
        [f"{nm} = C[{cn.index(nm)}]" for nm in need] + _forcing_lines(n) + _diag_lines(n),
        _tuple(fn),
    )
    L += _function(
        "forcing_const(C, om0, omd0)",
        "Forcing of a constant maneuver (one set for all stages).",
        [f"{nm} = C[{cn.index(nm)}]" for nm in need] + _forcing_lines(n, (0,)) + _diag_lines(n, (0,)),
        _tuple(f0),
    )
    L += _function(
        "step(x, C, F)",
        "One classical RK4 step of the state x (stage forcing F).",
        _unpack("x", xs) + _unpack("C", cn) + _unpack("F", fn) + _step_lines(n, ""),
        _tuple(ys),
    )
    L += _function(
        "step_const(x, C, F0)",
        "step with one forcing set for every stage (a constant maneuver).",
        _unpack("x", xs) + _unpack("C", cn) + _unpack("F0", f0) + _step_lines(n, "", (0, 0, 0, 0)),
        _tuple(ys),
    )
    L += _function(
        "tangent_step(x, z, C, F)",
        "step of x and its exact linearisation along the tangent z.",
        _unpack("x", xs) + _unpack("z", zs) + _unpack("C", cn) + _unpack("F", fn) + _tangent_step_lines(n, ""),
        f"{_tuple(ys)}, {_tuple([f'yz{i}' for i in range(nx)])}",
    )
    if n % 2 == 0:
        m2 = n // 2
        setup = _pair_setup_lines(n)
        pn = _pair_names(n, setup)
        pf_lines = _pair_forcing_lines(n, (0, 1, 2))
        pf0_lines = _pair_forcing_lines(n, (0,))
        pfn = [f"PF{j}_{k}" for j in range(3) for k in range(m2)] + [
            f"PNGW{j}_{k}" for j in range(3) for k in range(m2)
        ]
        pf0 = [f"PF0_{k}" for k in range(m2)] + [f"PNGW0_{k}" for k in range(m2)]
        sn = [f"PA{k}" for k in range(m2)] + [f"PX{k}" for k in range(m2)]
        L += _function("pair_consts(C)", "The step's constants as mode pairs.", _unpack("C", cn) + setup, _tuple(pn))
        pneed = (
            [f"PV{k}" for k in range(m2)]
            + [f"PD{k}" for k in range(m2)]
            + [f"PP{k}" for k in range(m2)]
            + [f"PNGD{k}" for k in range(m2)]
        )
        gm = f"gm = C[{cn.index('gm')}]"
        L += _function(
            "pair_forcing(C, P, om0, omd0, om1, omd1, om2, omd2)",
            "forcing as mode pairs.",
            [gm] + [f"{nm} = P[{pn.index(nm)}]" for nm in pneed] + pf_lines,
            _tuple(pfn),
        )
        L += _function(
            "pair_forcing_const(C, P, om0, omd0)",
            "forcing_const as mode pairs.",
            [gm] + [f"{nm} = P[{pn.index(nm)}]" for nm in pneed] + pf0_lines,
            _tuple(pf0),
        )
        L += _function(
            "pair_step(s, P, PF)",
            "step on mode pairs s = (PA0.., PX0..): positions, velocities.",
            _unpack("s", sn) + _unpack("P", pn) + _unpack("PF", pfn) + _pair_step_lines(n, (0, 1, 1, 2)),
            _tuple(sn),
        )
        L += _function(
            "pair_step_const(s, P, PF0)",
            "pair_step with one forcing set for every stage.",
            _unpack("s", sn) + _unpack("P", pn) + _unpack("PF0", pf0) + _pair_step_lines(n, (0, 0, 0, 0)),
            _tuple(sn),
        )
        to = [f"(x[{2 * k}], x[{2 * k + 1}])" for k in range(m2)] + [
            f"(x[{n + 2 * k}], x[{n + 2 * k + 1}])" for k in range(m2)
        ]
        L += _function("to_pairs(x)", "The state tuple as mode pairs.", [], _tuple(to))
        back = [f"s[{k}][{i}]" for k in range(m2) for i in (0, 1)] + [
            f"s[{m2 + k}][{i}]" for k in range(m2) for i in (0, 1)
        ]
        L += _function("from_pairs(s)", "Mode pairs back to the state tuple.", [], _tuple(back))
    L += _loader("x", nx) + _loader("c", len(cn)) + _loader("f", len(fn))
    return "\n".join(L) + "\n"
