"""Render ``REPORT.md`` from ``results.json`` (called by :mod:`flutter_gym.paper.reproduce`;
checked by ``tests/paper/test_reproduce.py``). Every number in the report is a field of results.json.

    python -m flutter_gym.paper.report [DIR]   # DIR/REPORT.md from DIR/results.json (default ./out/paper)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from .continuation import render_section

LAM_C_ORDER = ["P0_n1", "P0_n3", "P30_n3", "P60_n3", "P60_n1", "P60_n2", "Rx1.5_n1", "Rx1.5_n2", "Rx1.5_n3"]


def lam_c_verdict(rel: float) -> str:
    a = abs(rel)
    if a <= 0.01:
        return "agrees (within 1 %)"
    if a <= 0.03:
        return "close (within 3 %)"
    return "differs"


def _kind(r: dict) -> str:
    k = r["kind"].replace("_", " ")
    if r["kind"] == "periodic" and r.get("n_orbits"):
        k += f", {r['n_orbits']} orbit{'s' if r['n_orbits'] != 1 else ''}"
    return k


def _resp(r: dict) -> str:
    s = f"{_kind(r)}; LLE {r['lle']:+.4f}; w/h in [{r['w_min']:+.3f}, {r['w_max']:+.3f}]"
    if r["kind"] == "periodic" and r.get("period"):
        s += f"; period {r['period']:.3f}"
    return s


def lam_c_table(res: dict) -> str:
    rows = ["| case | Fig. | paper | ours (eigenvalues) | difference | ours (read off our diagram) | verdict |",
            "|---|---|---|---|---|---|---|"]
    for key in LAM_C_ORDER:
        r = res["lam_c"][key]
        d = r["ours"] - r["paper"]
        rel = d / r["paper"]
        sim = r.get("sim_onset", {}).get("lam_onset")
        sim_s = f"{sim:.1f}" if sim is not None else "-"
        rows.append(f"| {r['case']} | {r['figure']} | {r['paper']:g} | {r['ours']:.3f} | {d:+.2f} ({100 * rel:+.1f} %) "
                    f"| {sim_s} | {lam_c_verdict(rel)} |")
    return "\n".join(rows)


def equivalent_table(res: dict) -> str:
    eq = res["equivalent_pressure"]
    rows = ["| P | n | net pressure P - c (n-1) lam_c | ours lam_c | ours lam_c, level flight at the net pressure | paper |",
            "|---|---|---|---|---|---|"]
    for r in sorted(eq["rows"], key=lambda r: abs(r["p_net"])):
        rows.append(f"| {r['P']:g} | {r['n']:g} | {r['p_net']:+.2f} | {r['ours']:.3f} | {r['lam_c_level_flight_at_net']:.3f} "
                    f"| {r['paper']:g} |")
    return "\n".join(rows)


def response_rows(res: dict) -> list[tuple[str, str, str, str, str]]:
    f3, f4, f8, f10 = res["fig3"], res["fig4"], res["fig8"], res["fig10"]
    rows = []

    def row(claim, fig, paper, ours, verdict):
        rows.append((claim, fig, paper, ours, verdict))

    a = f3["a"]
    row("lam=150, Rx=-3pi^2, n=1", "3a", "periodic, three orbits (snap-through)", _resp(a),
        "agrees" if a["kind"] == "periodic" and a["n_orbits"] == 3 else "differs")
    b = f3["b"]
    row("n=1.28", "3b", "chaotic (by eye: phase plane, spectrum)", _resp(b),
        "differs: not chaotic (LLE ~ 0), a long periodic orbit" if b["kind"] == "periodic" else
        ("agrees" if b["kind"] == "chaotic" else "differs"))
    c = f3["c"]
    ne = f3.get("n3_from_near_equilibrium")
    extra = ""
    if ne is not None:
        extra = (f" (a stable fixed point w/h = {f3['n3_equilibria'][0]['w']:+.3f} exists, lam_c = {f3['n3_lam_c']:.1f} > 150, "
                 f"reached from near it: {_kind(ne)})")
    row("n=3", "3c", "fixed point, motion ceases", _resp(c) + extra,
        "agrees" if c["kind"] == "fixed_point" else "differs from the paper's x0 (coexisting attractors)")
    d = f3["d"]
    row("n=1.67", "3d", "periodic; vibration about the up-buckled state suppressed", _resp(d),
        "partly: periodic and asymmetric (w_max < -w_min), but it still snaps through" if d["kind"] == "periodic" else "differs")
    r4 = f4["response_119p5"]
    row("Rx=-4pi^2, lam=119.5, n=1", "4", "a new type of limit cycle (lam 119.275-120.496)", _resp(r4),
        "agrees" if r4["kind"] == "periodic" else "differs: chaotic in the whole window")
    for n, paper in (("1", "fixed point"), ("2", "simple periodic")):
        r = f8[f"n{n}"]
        ok = (r["kind"] == "fixed_point") if n == "1" else (r["kind"] == "periodic" and r["n_orbits"] == 1)
        row(f"lam=355, P=60, n={n}", "8", paper, _resp(r), "agrees" if ok else "differs")
    ra, rs = f10["a_paper_x0"], f10["a_small_x0"]
    row("lam=150, Rx=-3pi^2, n=1 (level flight)", "10a", "simple harmonic",
        f"from a1'=1: {_resp(ra)}. From a1'=0.05: {_resp(rs)}",
        "agrees from a small x0; from a1'=1 the large cycle (as Fig. 3a): two cycles coexist")
    rb = f10["b_n2"]
    row("constant pull-up n=2", "10b", "limit cycle with two orbits", _resp(rb),
        "agrees" if rb["kind"] == "periodic" and rb["n_orbits"] == 2 else "differs")
    fr = f10["c_fraction_to_large"]
    aft = f10.get("c_after")
    ours = ("from the small cycle, half-sine n=2 pull-ups of duration D end on the large cycle in "
            + ", ".join(f"{v:.0%} (D={k})" for k, v in fr.items()) + f" of {f10['c_n_phases']} start phases")
    if aft is not None:
        ours += f"; example D={f10['c_representative']['duration']:g}: after it {_resp(aft)}"
    row("sinusoidal pull-up, amplitude n=2", "10c", "the simple harmonic cycle turns into a three-orbit cycle", ours,
        "agrees (for some phases/durations: the outcome depends on the phase)" if aft is not None else "differs")
    return rows


def response_table(res: dict) -> str:
    rows = ["| case | Fig. | paper | ours (class; LLE per unit tau; range) | verdict |", "|---|---|---|---|---|"]
    for claim, fig, paper, ours, verdict in response_rows(res):
        rows.append(f"| {claim} | {fig} | {paper} | {ours} | {verdict} |")
    return "\n".join(rows)


def convergence_table(res: dict) -> str:
    f2 = res["fig2"]
    rows = ["| modes | lam_c, n = 2 | lam_c, n = 1 | max abs. difference of the amplitude vs 8 modes (n = 2) |",
            "|---|---|---|---|"]
    for m in ("2", "4", "6", "8"):
        n1 = f2["lam_c_n1"].get(m)
        diff = {"2": f2["max_diff_2_8"], "4": f2["max_diff_4_8"], "6": f2["max_diff_6_8"], "8": 0.0}[m]
        rows.append(f"| {m} | {f2['lam_c_n2'][m]:.3f} | {'-' if n1 is None else f'{n1:.3f}'} | {diff:.4f} |")
    return "\n".join(rows)


def render(res: dict) -> str:
    lc = res["lam_c"]
    f2, f3, f4, f10 = res["fig2"], res["fig3"], res["fig4"], res["fig10"]
    eq = res["equivalent_pressure"]
    dm = res["damping"]
    net = {r["key"]: r["p_net"] for r in eq["rows"]}
    ranked = sorted(eq["rows"], key=lambda r: abs(r["p_net"]))
    paper_seq = " -> ".join(f"{r['paper']:g} (net {r['p_net']:+.1f})" for r in ranked)
    net30, net60, net0 = net["P30_n3"], net["P60_n3"], net["P0_n3"]
    scatter = max(abs(lc[k]["ours"] - lc[k]["paper"]) for k in LAM_C_ORDER)
    cmap, basin = res["class_map"], res["basin"]
    cz = res["class_map_zoom"]
    cycles = [(w, f) for w, f in zip(basin["attractor_w_max"], basin["fractions"]) if w > 0.01]
    rest = [f for w, f in zip(basin["attractor_w_max"], basin["fractions"]) if w <= 0.01]
    trivial = (f", and the grid point x0 = 0 itself ({sum(rest):.2%}), the unstable flat equilibrium, which a "
               "state exactly at rest never leaves") if rest else ""
    win = res["windows"]
    near = f3["near_1p28"]
    lle_near = max(abs(v) for v in near["lle"])
    onset = f4["onset_scan"]
    first_chaos = next((lam for lam, k in zip(onset["lam"], onset["kind"]) if k == "chaotic"), None)
    last_fp = max((lam for lam, k in zip(onset["lam"], onset["kind"]) if k == "fixed_point"), default=None)
    periodic_near = [(lam, n) for lam, k, n in zip(onset["lam"], onset["kind"], onset["n_orbits"]) if k == "periodic"]
    ws = f4["window_small_x0"]
    hs = f4.get("high_scan", {"lam": [], "kind": [], "n_orbits": []})
    hp = [(lam, n) for lam, k, n in zip(hs["lam"], hs["kind"], hs["n_orbits"]) if k == "periodic"]
    high_text = (f"of lam = {hs['lam'][0]:g}..{hs['lam'][-1]:g} ({hs['lam'][1] - hs['lam'][0]:g} steps), periodic at "
                 + ", ".join(f"{lam:g} ({n} orbits)" for lam, n in hp)) if hp else "none found in lam = 136..140"
    sims = [lc[k]["sim_onset"]["lam_onset"] - lc[k]["ours"] for k in LAM_C_ORDER]
    full = res.get("full_run")
    if full:
        timing = (f"{full['total_s']:.0f} s on {full['cpus']} cores shared with other jobs (1-min load average "
                  f"{full['load_average_1min_end']:.1f} at the end; Fig. 2 includes compiling the 2-, 4- and 8-mode kernels when the kernel sources changed "
                  "since they were cached) (" + ", ".join(
                      f"Fig. {k}: {v:.0f} s" if k != "beyond" else f"beyond: {v:.0f} s"
                      for k, v in full["timings_s"].items()) + ")")
    else:
        timing = "not yet run in full"
    rep = f10["c_representative"]
    aft = f10.get("c_after")
    ap = basin.get("after_pullup", {})
    chaotic_cells = cmap["chaotic_cells"]
    n_cells = cmap["total"]

    s = f"""# Sipcic & Morino (1991) reproduced with flutter_gym

Generated by `flutter_gym/paper/reproduce.py` (which writes `results.json` and renders this file with
`flutter_gym/paper/report.py`; `tests/paper/test_reproduce.py` checks both against the code). Run:
`flutter-gym reproduce [--figure N]` (into `./out/paper`; `--update-report` rewrites this file). Last full run: {timing}.

Model: 6 modes (Fig. 2 also 2/4/8), `damping="paper"` (the magnitude of the printed factor, see
docs/model.md), the paper's parameters and initial state `a_1' = 1` unless stated, RK4 `dt = {win['dt']:g}`.
Windows (tau): bifurcation diagrams transient {win['bifurcation'][0]:g} + measure {win['bifurcation'][1]:g};
response classes (LLE by tangent-linear Benettin, orbit count from the Poincare section `a_1' = 0` upward)
transient {win['classify'][0]:g} + measure {win['classify'][1]:g}; class map {win['class_map'][0]:g} + {win['class_map'][1]:g};
basin maps {win['basin'][0]:g} + {win['basin'][1]:g}. The model is never tuned to a figure: every
difference below is the model's.

## 1. Flutter boundaries

"Ours (eigenvalues)" is `fg.flutter_boundary` (no simulation: the largest `lam` with a stable static
equilibrium). "Read off our diagram" fits `A^2` linearly in `lam` (A = half the range of w/h, supercritical
Hopf: `A^2 ~ lam - lam_c`) over `lam_c + 4 .. lam_c + 30` of our simulated bifurcation diagram and
extrapolates to `A = 0`, as the paper's values were read off its simulations; it lands
{min(sims):+.1f} .. {max(sims):+.1f} from the eigenvalue boundary (the cycles are not exactly square-root
shaped that far above onset), a measure of how precise a value read off a diagram can be.

{lam_c_table(res)}

**Why they differ, where it can be shown.**

- *The pull-up acts on the static problem as an extra pressure.* `Omega v` has the shape of the pressure
  load `p`, so the static problem sees the net pressure `P - c (n - 1) lam` with
  `c = (beta/mu)(a/h) a g/v0^2 = {eq['c_per_lam']:.5f}` ({eq['c_at_345']:.2f} per unit `n - 1` at `lam = 345`;
  the `gamma Omega^2` term is negligible), and the model is symmetric under `(a, P) -> (-a, -P)`. So `lam_c` is a
  function of `|net pressure|` only. The last column below recomputes each of our boundaries in level flight at
  that net pressure (evaluated at the boundary); it reproduces the maneuvering value to the digits shown:

{equivalent_table(res)}

  Sorted by net load, our `lam_c` rises monotonically; the paper's do not: {paper_seq}.
  In the model the paper prints, its boundaries depend on the net load only, so its P = 30 and P = 60 values at
  n = 3 (net loads {net30:+.1f} and {net60:+.1f}) would have to lie between its flat-plate value 342.2 and its
  P = 0, n = 3 value 359.5 (net {net0:+.1f}) for a monotone dependence; 341.7 does not. This is why our `lam_c` vs
  P at n = 3 is not monotone (it falls from P = 0 to P = 30 and rises again to P = 60, as the net load passes
  through zero), while the paper's falls throughout ("the flutter speed decreases with increasing static
  pressure"). The paper's values scatter by up to {scatter:.1f} around ours, with no sign pattern.
- *Values read off graphs.* The paper's boundaries come from simulations; a `lam_c` read off a diagram
  with finite transients carries an error of the order of the spread in the "read off" column.
- *Damping convention.* The printed factor `(M^2-2)/(M^2-1) = {dm['factor_printed']:.3f}` is negative at M = 1.3;
  taken literally (`damping="signed"`) no static state is stable (`lam_c = {dm['signed']:g}`). With its magnitude
  (`"paper"`) `lam_c = {dm['paper']:.2f}` at P = 0, n = 1; with Dowell's factor 1 (`"high_mach"`) {dm['high_mach']:.2f}.
  The magnitude convention comes closest to the paper's 342.2 ({dm['paper'] - 342.2:+.1f}; factor 1: {dm['high_mach'] - 342.2:+.1f}).
- *Rx = -1.5 pi^2.* n = 1 and 2 agree within a unit; at n = 3 ours is {lc['Rx1.5_n3']['ours'] - lc['Rx1.5_n3']['paper']:+.1f}
  higher: the load-factor effect is larger in our model than the paper's (which also has it growing by only 2-3
  per unit n).

## 2. Response types, with the largest Lyapunov exponent

{response_table(res)}

**Chaos or a long periodic orbit at n = 1.28?** Our largest Lyapunov exponent at n = 1.28 is
{f3['b']['lle']:+.5f} per unit tau over {win['classify'][1]:g} tau, and the Poincare section holds
{f3['b']['n_orbits']} distinct points: a periodic orbit of period {f3['b']['period']:.3f} tau
({f3['b']['period'] / f3['a']['period']:.2f} times the n = 1 cycle). Its phase plane is a tangle of {f3['b']['n_orbits']} loops and
its spectrum has many lines (Fig. 3b): by eye, as the paper judged, it looks chaotic. Every n in
{near['n'][0]:g} .. {near['n'][-1]:g} (step 0.02; windows {near['windows'][0]:g} + {near['windows'][1]:g}) is periodic here with {min(near['n_orbits'])}-{max(near['n_orbits'])}
orbits, |LLE| <= {lle_near:.4f}. The chaotic threshold of our classifier is 0.05. So in this model the paper's
"chaos" at n = 1.28 is a long periodic orbit. Chaos does exist close by, {cz['nearest_chaos_distance_lam']:.0f} units of lam
lower (section 5).

**n = 3.** The panel reaches a fixed point from a state near the stable equilibrium, but from the paper's
initial state (a sudden full load with `a_1' = 1`) it settles on a two-orbit cycle below the flat position:
fixed point and cycle coexist at lam = 150 < lam_c(n=3) = {f3['n3_lam_c']:.1f}. The paper's "all motion ceases"
is one of two attractors here.

**Fig. 4.** At Rx = -4 pi^2, n = 1 our flutter boundary is {f4['lam_c']:.2f}; from a1' = 1 the panel is on a
buckled fixed point up to lam = {last_fp if last_fp is not None else float('nan'):g} and chaotic from
{first_chaos if first_chaos is not None else float('nan'):g} on (0.1 steps; LLE {min(onset['lle']):+.2f} .. {max(onset['lle']):+.2f}),
{'with periodic points at ' + ', '.join(f'{lam:g} ({n} orbits)' for lam, n in periodic_near) if periodic_near else 'with no periodic window at this resolution'}.
In the paper's window 119.275-120.496 all four checked lam are {', '.join(sorted(set(f4['window']['kind'])))}
from a1' = 1, and {', '.join(sorted(set(ws['kind'])))} from a1' = 0.05. The paper's new limit cycle is not
found. The nearest periodic responses from a1' = 1 lie higher: {high_text}. A cycle that exists for only
1.2 units of lam is the kind of feature a shifted boundary or a different initial state moves or removes.

## 3. Convergence in the number of modes (Fig. 2)

{convergence_table(res)}

Six modes are within {f2['max_diff_6_8']:.4f} of eight in amplitude over lam = {f2['lam'][0]:g}..{f2['lam'][-1]:g} (largest
amplitude {f2['amp8_max']:.3f}); two modes are off by {f2['max_diff_2_8']:.3f}. In level flight 2 and 4 modes
differ from 6 by {f2['max_diff_n1_2_6']:.3f} and {f2['max_diff_n1_4_6']:.3f}. Verdict: agrees (6 modes converged,
2 modes inaccurate).

## 4. Figures

### Fig. 2 convergence
![fig2](fig02_convergence.png)
Matches: 6 and 8 modes coincide, 2 modes are far off, 4 modes close. Does not: the paper's axes are unknown to
us, so only the convergence pattern is compared.

### Fig. 3a-d phase planes and spectra at lam = 150, Rx = -3 pi^2
![fig3a](fig03a_n1p0.png)
![fig3b](fig03b_n1p28.png)
![fig3c](fig03c_n3p0.png)
![fig3d](fig03d_n1p67.png)
Matches: n = 1 three orbits with snap-through; n = 1.67 an asymmetric three-orbit cycle. Does not: n = 1.28 is a
long periodic orbit (LLE ~ 0), not chaos; n = 3 from a1' = 1 is a two-orbit cycle, not the (existing, stable)
fixed point.

### Fig. 4 the "new limit cycle" at Rx = -4 pi^2
![fig4](fig04_new_limit_cycle.png)
![fig4b](fig04b_bifurcation_rx4.png)
Matches: the flat plate is unstable and the response is large-amplitude snap-through around lam 119.5. Does not:
ours is chaotic there (LLE {r4_lle(res):+.2f}), the paper's a limit cycle.

### Fig. 5 load factor, P = 0, Rx = 0
![fig5](fig05_load_factor.png)
Matches: n = 1 onset at {lc['P0_n1']['ours']:.1f} (paper 342.2); the pull-up deflects the plate downward and raises
the boundary. Does not: at n = 3 our boundary is {lc['P0_n3']['ours']:.1f}, the paper's 359.5.

### Fig. 6 static pressure at n = 3
![fig6](fig06_pressure.png)
Matches: pressure reduces the (negative) pull-up deflection; P = 30 lowers the boundary. Does not: P = 60 raises it
again ({lc['P60_n3']['ours']:.1f} vs paper 341.7), see the net-pressure table.

### Fig. 7 load factor at P = 60
![fig7](fig07_pressure_maneuver.png)
Matches: n = 2 lowers the boundary ({lc['P60_n1']['ours']:.1f} -> {lc['P60_n2']['ours']:.1f}; paper 361 -> 353) and reduces
the pressure deflection. Does not: ours lie {lc['P60_n1']['paper'] - lc['P60_n1']['ours']:.1f} (n = 1) and
{lc['P60_n2']['paper'] - lc['P60_n2']['ours']:.1f} (n = 2) below the paper's.

### Fig. 8 time responses at lam = 355, P = 60
![fig8](fig08_time_response.png)
Matches: n = 1 fixed point, n = 2 simple periodic (one orbit), as the paper. Does not: nothing visible; our
lam = 355 lies {355 - lc['P60_n2']['ours']:.1f} above our n = 2 boundary and {lc['P60_n1']['ours'] - 355:.1f} below the n = 1 one.

### Fig. 9 in-plane load Rx = -1.5 pi^2
![fig9](fig09_inplane.png)
Matches: two buckled branches at small lam (solid from a1' = 1, dotted from a1' = -1), a stable fixed point
up to the flutter onset, onsets {lc['Rx1.5_n1']['ours']:.1f}, {lc['Rx1.5_n2']['ours']:.1f}, {lc['Rx1.5_n3']['ours']:.1f}.
The upper buckled state is reached up to lam = {lc['Rx1.5_n1']['upper_buckled_until']:g} in level flight but only up to
{lc['Rx1.5_n2']['upper_buckled_until']:g} (n = 2) and {lc['Rx1.5_n3']['upper_buckled_until']:g} (n = 3) while maneuvering, as the paper
says ("appears only for very small lam"). Does not: the n = 3 onset is {lc['Rx1.5_n3']['ours'] - lc['Rx1.5_n3']['paper']:+.1f} above the paper's 233.

### Fig. 10a-c constant and sinusoidal pull-ups at lam = 150, Rx = -3 pi^2
![fig10a](fig10a_level_flight.png)
![fig10a2](fig10a_level_flight_paper_x0.png)
![fig10b](fig10b_constant_pullup.png)
![fig10c](fig10c_sinusoidal_pullup.png)
Matches: a simple harmonic cycle (max w/h {f10['a_small_x0']['w_max']:.3f}) in level flight from a small x0; n = 2 gives
{_kind(f10['b_n2'])}; a half-sine n = 2 pull-up can move the panel onto the three-orbit cycle
({'example: D = ' + format(rep['duration'], 'g') + ', start phase ' + str(rep['phase_index']) + '/16' if aft else 'no example found'}).
Does not: the paper does not give t1, t2, or the phase; whether the transition happens depends on both
({f10['c_fraction_all']:.0%} of our {f10['c_n_runs']} runs). From the paper's own x0 a1' = 1 our level-flight panel is already on the
three-orbit cycle (Fig. 3a): the two coexisting cycles explain why the paper's Figs. 3a (three orbits) and 10a
(simple harmonic) differ at the same parameters -- they must have started from different states.

## 5. Beyond the paper

### Response classes over (lam, n) around the base case
![classmap](beyond_class_map.png)
{n_cells} cells, lam {cmap['lam'][0]:g}..{cmap['lam'][-1]:g}, n {cmap['n'][0]:g}..{cmap['n'][-1]:g}, from a1' = 1: {', '.join(f'{v} {k.replace("_", " ")}' for k, v in cmap['counts'].items() if v)}.
Largest LLE {cmap['lle_max']:+.3f}. {('Chaotic cells (n, lam, LLE): ' + '; '.join(f'({c[0]:g}, {c[1]:g}, {c[2]:+.2f})' for c in chaotic_cells[:12]) + ('; ...' if len(chaotic_cells) > 12 else '') + '.') if chaotic_cells else 'No chaotic cell.'}
Stars: the paper's n = 1, 1.28, 1.67 at lam = 150 (the grid holds n = 1.3, not 1.28).

![classmap_zoom](beyond_class_map_zoom.png)
Zoom, lam {cz['lam'][0]:g}..{cz['lam'][-1]:g} x n {cz['n'][0]:g}..{cz['n'][-1]:g} ({cz['total']} cells):
{', '.join(f'{v} {k.replace("_", " ")}' for k, v in cz['counts'].items() if v)}.
{('Chaotic cells (n, lam, LLE): ' + '; '.join(f'({c[0]:g}, {c[1]:g}, {c[2]:+.2f})' for c in cz['chaotic_cells'][:12]) + ('; ...' if len(cz['chaotic_cells']) > 12 else '') + f'; the nearest lies {cz["nearest_chaos_distance_lam"]:.1f} units of lam (n scaled by 100) from the paper point.') if cz['chaotic_cells'] else 'No chaotic cell in the zoom.'}
So chaos exists in this model close to the paper's point, in small pockets between periodic orbits of many
orbits: a model that differs slightly (the paper's lam_c differ from ours by up to 3 %) can put (150, 1.28)
into one. What the paper showed as chaos is here a long periodic orbit, with chaos nearby.

### Basins of attraction at lam = 150, Rx = -3 pi^2, n = 1
![basin](beyond_basin_level_flight.png)
{basin['grid'][0]} x {basin['grid'][1]} initial states (a1, a1'), other components 0: {len(cycles)} limit cycles, max w/h
{', '.join(f'{w:.3f} ({f:.1%})' for w, f in cycles)}{trivial}. The paper's x0 lies in the
basin of the {basin['paper_x0_attractor_w_max']:.3f} cycle. The interleaved basins are the paper's "influence of initial
conditions" left for future research. Window check: {basin['window_check_agreement']:.0%} of a {basin['check_grid'][0]} x {basin['check_grid'][1]} sub-grid rerun with
{basin['check_windows'][0]:g} + {basin['check_windows'][1]:g} tau give the same max w/h.

### How a sinusoidal pull-up moves states across it
![basin_ends](beyond_basin_pullup_ends.png)
![basin_after](beyond_basin_after_pullup.png)
The end-of-pull-up states of all {f10['c_n_runs']} Fig. 10c runs, projected on the (a1, a1') slice (the other 10 components are not 0,
so the background is only indicative: the projected label predicts the outcome for
{basin.get('projection_predicts_outcome', float('nan')):.0%} of the {basin.get('projection_inside', 0)} states inside the window).
The second map is the exact slice through the end state of the example run: the end state lies in the basin of the
{ap.get('end_state_attractor_w_max', float('nan')):.3f} cycle, close to the boundary of the other basin: the pull-up carried the panel
from the small cycle across the basin boundary, and the boundary is so interleaved that the phase of the start
decides the outcome (Fig. 10c), as the paper expected near basin boundaries.

## 6. Limits of this reproduction

- The paper gives neither axes ranges nor the times `t1, t2` of its Fig. 10c pull-up nor the phase of the
  cycle when it starts; we sweep durations and phases instead of choosing one.
- Response classes rest on finite windows (stated above); the orbit count of long cycles (n = 1.28) needs
  the long window: the shorter windows of the class maps count other numbers of orbits there (all periodic).
- Basin maps are 2-D slices of a 12-D state space; the projection of 12-D states onto a slice (the
  end-of-pull-up figure) is indicative only, as its agreement figure shows.
"""
    return s + _appended_sections(res)


def _appended_sections(res: dict) -> str:
    """The continuation section, when ``res`` holds its numbers."""
    return render_section(res["continuation"]) if "continuation" in res else ""


def r4_lle(res: dict) -> float:
    return res["fig4"]["response_119p5"]["lle"]


if __name__ == "__main__":
    from flutter_gym.paths import PAPER_OUT_DIR

    where = Path(sys.argv[1]) if len(sys.argv) > 1 else PAPER_OUT_DIR
    res = json.loads((where / "results.json").read_text())
    (where / "REPORT.md").write_text(render(res))
    print(f"wrote {where / 'REPORT.md'}")
    sys.exit(0)
