"""Benchmark: per-step cost of a decaying (stable) run early and late, where its state would
be subnormal without the kernels' flush (``flutter_gym.kernels.FLUSH_TINY``).

Below the flutter boundary (``lam = 300``, level flight, no pressure) the panel's response
decays towards the flat plate. Without a flush the state ends near 1e-320 after a few
thousand tau, where every floating-point operation on it takes a microcode assist. The
bench times 100 tau at the start and 100 tau starting from the state reached at
``T_LATE`` tau, per RK4 step: the single kernel (``simulate`` of one trajectory), the batched
kernel (``simulate`` of 16) and ``lyapunov_exponent`` at ``damping="high_mach"``.

Run ``flutter-gym bench --only subnormal [--quick]`` (about 10 s; ``--quick`` halves the windows).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import flutter_gym as fg
from flutter_gym.analysis import lyapunov_exponent

T_LATE = 3500.0
DT = 1e-3


def _state_at(params: fg.PanelParams, t: float, batch: int) -> np.ndarray:
    """The state after t tau from the paper's initial state (records only at the end)."""
    plist = params if batch == 1 else [params] * batch
    tr = fg.simulate(plist, t_end=t, dt=DT, record_dt=t)
    return np.concatenate((tr.a, tr.adot), axis=-1)[..., -1, :]


def _per_step_ns(params: fg.PanelParams, x0: np.ndarray, t0: float, span: float, batch: int) -> float:
    """Best of 3 wall times of ``span`` tau from x0 at t0, per step and lane (ns)."""
    plist = params if batch == 1 else [params] * batch
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        fg.simulate(plist, t_end=t0 + span, dt=DT, x0=x0, record_dt=span, t_start=t0)
        best = min(best, time.perf_counter() - start)
    return best / (span / DT) / batch * 1e9


def measure(quick: bool = False) -> dict[str, float]:
    """Early and late per-step costs (ns) and their ratios; the Lyapunov exponent's time (s)."""
    span = 50.0 if quick else 100.0
    p = fg.PanelParams(lam=300.0)
    out: dict[str, float] = {}
    for batch, name in ((1, "single"), (16, "batch16")):
        x_start = _state_at(p, DT, batch)  # one step in: compiles and warms the kernel
        early = _per_step_ns(p, x_start, DT, span, batch)
        x_late = _state_at(p, T_LATE, batch)
        late = _per_step_ns(p, x_late, T_LATE, span, batch)
        out[f"{name}_early_ns"] = early
        out[f"{name}_late_ns"] = late
        out[f"{name}_ratio"] = late / early
        out[f"{name}_max_abs_state_late"] = float(np.max(np.abs(x_late)))
    q = fg.PanelParams(lam=300.0, damping="high_mach")
    lyapunov_exponent(q, t_transient=1.0, t_measure=1.0)  # compile
    start = time.perf_counter()
    out["lyapunov_high_mach"] = lyapunov_exponent(q)
    out["lyapunov_high_mach_s"] = time.perf_counter() - start
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="50-tau timing windows instead of 100")
    run(ap.parse_args().quick)


def run(quick: bool = False) -> dict[str, float]:
    """The section ``flutter-gym bench --only subnormal``: measure and print."""
    res = measure(quick)
    for name in ("single", "batch16"):
        print(
            f"{name:8s} early {res[f'{name}_early_ns']:7.1f} ns/step  late (t = {T_LATE:g}) "
            f"{res[f'{name}_late_ns']:7.1f} ns/step  ratio {res[f'{name}_ratio']:.2f}  "
            f"max|x| at t = {T_LATE:g}: {res[f'{name}_max_abs_state_late']:.3g}"
        )
    print(
        f"lyapunov_exponent(lam=300, damping='high_mach') = {res['lyapunov_high_mach']:+.4f} "
        f"in {res['lyapunov_high_mach_s']:.2f} s"
    )
    return res


if __name__ == "__main__":
    main()
