"""Hand-made routes to the small cycle, grid-searched on training episodes and flown on the
landing task's test episodes beside the best constant and the DAgger student.

* ``settle_descend`` (open loop): command ``n = 4`` until ``t_settle`` (the panel settles on
  the buckled equilibrium there and forgets its phase), hold ``n_mid`` in the window where the
  small cycle is the attractor at ``lam = 150`` (between its period doubling at n = 2.38 and
  the Hopf point at n = 2.57, docs/continuation.md) for ``t_mid``, then come down to level
  flight at ``rate`` times the g-onset limit. It asks whether the small cycle can be carried
  from there down through the range where it is unstable.
* ``wait_drop`` (sensor feedback): command ``n = 4`` until the turn is delivered (turn
  progress >= 1.05 in the observation), hold ``n_wait``, and once the load factor has been
  there 2 tau, drop to level flight the first time ``max |w/h|`` at mid-panel over the last
  0.7 tau (one period) is below ``threshold``; with ``retry`` go back to ``n_wait`` when the
  amplitude climbs above 0.55 again more than 3 tau after a drop. It asks whether the
  chaotic wandering at moderate n passes close enough to the small cycle for a drop to catch it.
* ``delayed_feedback`` (sensor feedback, time-delayed feedback control after Pyragas 1992):
  settle at ``n = 4``, fly down at the g-onset limit to 2.75, then descend at ``rate`` (load
  factor per tau) while commanding ``gain (w(t) - w(t - T))`` on top, with ``w`` the mid-panel
  deflection, ``T = 0.42`` the small cycle's period (0.41-0.43 over n and the box) and the
  delayed value interpolated (cubic Hermite, with the sensed rate) between the samples. The
  term vanishes on any orbit of period ``T``; it asks whether that feedback holds the small
  cycle through the range where it is unstable. The rule is the package's
  :class:`~flutter_gym.controllers.delayed_feedback.DelayedFeedbackDescent`, which
  ``flutter-gym evaluate --task landing`` flies as a scripted row.
* ``kick_retry`` (sensor feedback, tried again while the window lasts): turn at ``n = 2.5``,
  come down to level flight; while the 1-tau envelope of ``|w/h|`` at ``z/a = 0.75`` is above
  0.5 (the large cycle) and more than 6 tau of the window are left, wait for a peak of ``w``
  and a delay that changes with every attempt (golden-ratio steps over the period), then kick
  up to ``n_kick`` at the g-onset limit, hold ``hold``, come down, and look again; stop trying
  once the envelope has stayed in 0.30-0.45 (the small cycle) for 3 tau. It asks whether a
  failed attempt, which the sensors show, can be made good by another while the window lasts.
* ``hold_in_window`` (a reference: it reads the episode's true ``lam``): hold, for the whole
  window, the load factor a fraction ``frac`` of the way across the window in which the small
  cycle of *that* ``lam`` is stable (upper period doubling to Hopf point, interpolated from
  ``results/descent_floquet.json``), so the panel sits on the small cycle when the coast brings
  it down at the g-onset limit. It asks whether knowing ``lam`` exactly makes that carry work.

The best member of each family is chosen on the 64 grid episodes (seeds ``GRID_SEED_BASE``..,
training split) by landing fraction among the members that meet the turn in 97 % of them,
then flown on the 256 test episodes; the paired differences (95 % BCa bootstrap over episodes) are against the rows of
``results/learned_test.json`` on the same seeds.

    NUMBA_NUM_THREADS=1 python experiments/landing/sensor_rules.py
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from flutter_gym.controllers.delayed_feedback import DelayedFeedbackDescent
from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv
from flutter_gym.evaluation.landing_learned import bin_fractions, paired_difference
from flutter_gym.evaluation.landing_references import fly_landing
from flutter_gym.paths import GRID_SEED_BASE

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results" / "sensor_rules.json"
LEARNED = HERE / "results" / "learned_test.json"
FLOQUET = HERE / "results" / "descent_floquet.json"
TEST_SEED_BASE = 3_000_000
#: Observation columns of the sensor observation: w/h at mid-panel, load factor, turn progress.
MID, LOAD, TURN = 1, 6, 7
#: Rows of learned_test.json the rules are paired with.
OTHERS = ("test:constant(n 2.5)", "test:learned:landing_dagger", "test:adaptive_mpc[plans=8]")


class SettleAndDescend:
    """Open loop: ``n = 4`` until ``t_settle``, ``n_mid`` for ``t_mid``, then level flight at
    ``rate`` times the g-onset limit."""

    kind = "scripted"
    observes = "none"

    def __init__(self, cfg: Any, t_settle: float, n_mid: float, t_mid: float, rate: float) -> None:
        self.cfg, self.t_settle, self.n_mid, self.t_mid = cfg, t_settle, n_mid, t_mid
        self.slope = rate * cfg.rate_per_tau
        self.name = f"settle_descend(t {t_settle:g}, n_mid {n_mid:g}, t_mid {t_mid:g}, rate {rate:g})"
        self.b = 0

    def reset(self, venv: Any) -> None:
        self.b = venv.num_envs

    def act(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        if tau < self.t_settle:
            n = 4.0
        elif tau < self.t_settle + self.t_mid:
            n = self.n_mid
        else:
            n = max(1.0, self.n_mid - self.slope * (tau - self.t_settle - self.t_mid))
        return np.full(self.b, self.cfg.action_of(n))


class WaitAndDrop:
    """Sensor feedback: turn at ``n = 4``, wait at ``n_wait``, drop to level flight when the
    mid-panel amplitude over the last period falls below ``threshold`` (module docstring)."""

    kind = "scripted"
    observes = "sensors"

    def __init__(self, cfg: Any, n_wait: float, threshold: float, retry: bool) -> None:
        self.cfg, self.n_wait, self.threshold, self.retry = cfg, n_wait, threshold, retry
        self.period = 7  # control steps, 0.7 tau
        self.name = f"wait_drop(n_wait {n_wait:g}, threshold {threshold:g}{', retry' if retry else ''})"

    def reset(self, venv: Any) -> None:
        b = venv.num_envs
        self.hist = np.zeros((self.period, b))
        self.turned = np.zeros(b, dtype=bool)
        self.since = np.full(b, -1)  # control steps with the load factor at n_wait
        self.dropped = np.zeros(b, dtype=bool)
        self.drop_step = np.zeros(b, dtype=int)

    def act(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        cfg = self.cfg
        self.hist[k % self.period] = np.abs(obs[:, MID])
        amp = self.hist.max(axis=0)
        n_now = cfg.load_factor_of(obs[:, LOAD].astype(float))
        self.turned |= obs[:, TURN] >= 1.05
        waiting = self.turned & ~self.dropped
        at_wait = waiting & (np.abs(n_now - self.n_wait) < 0.02)
        self.since = np.where(at_wait, np.maximum(self.since, 0) + 1, np.where(waiting, -1, self.since))
        fire = at_wait & (self.since > 20) & (amp < self.threshold)
        self.dropped |= fire
        self.drop_step = np.where(fire, k, self.drop_step)
        if self.retry:
            back = self.dropped & (amp > 0.55) & (k - self.drop_step > 30)
            self.dropped &= ~back
            self.since = np.where(back, -1, self.since)
        n = np.where(~self.turned, 4.0, np.where(self.dropped, 1.0, self.n_wait))
        return cfg.action_of(n)


class KickAndRetry:
    """Sensor feedback, tried again while the window lasts: turn at ``n = 2.5``, come down to
    level flight, and when the panel is back on the large cycle kick it (up to ``n_kick`` at the
    g-onset limit, hold ``hold``, back down) from a phase that changes with every attempt, until
    the small cycle is seen (module docstring)."""

    kind = "scripted"
    observes = "sensors"
    n_turn = 2.5
    period = 0.69  # the large cycle's period in the box, tau
    band = (0.30, 0.45)  # 1-tau envelope of |w/h| at z/a = 0.75 taken for the small cycle
    seen_for = 3.0  # tau in the band before the rule stops trying
    stop_before = 6.0  # no new kick this close to the window's end, tau

    def __init__(self, cfg: Any, n_kick: float, hold: float) -> None:
        self.cfg, self.n_kick, self.hold = cfg, n_kick, hold
        self.kick_time = (n_kick - 1.0) / cfg.rate_per_tau + hold
        self.name = f"kick_retry(n_kick {n_kick:g}, hold {hold:g})"

    def reset(self, venv: Any) -> None:
        b = venv.num_envs
        self.envelope_steps = int(round(1.0 / self.cfg.control_interval))
        self.hist = np.zeros((self.envelope_steps, b))
        self.mode = np.zeros(b, dtype=int)  # 0 turn, 1 level flight, 2 waiting for the phase, 3 kick, 4 done
        self.t_mode = np.zeros(b)
        self.t_kick = np.full(b, np.inf)
        self.attempts = np.zeros(b, dtype=int)
        self.in_band = np.zeros(b)
        self.prev_v = np.zeros(b)

    def act(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        cfg, h = self.cfg, self.cfg.control_interval
        self.hist[k % self.envelope_steps] = np.abs(obs[:, 2])  # w/h at z/a = 0.75
        envelope = self.hist.max(axis=0)
        v = obs[:, MID + 3]
        n_now = cfg.load_factor_of(obs[:, LOAD].astype(float))
        level = n_now < 1.02
        self.in_band = np.where(level & (envelope > self.band[0]) & (envelope < self.band[1]), self.in_band + h, 0.0)
        m = self.mode
        turned = (m == 0) & (obs[:, TURN] >= 1.02)
        m[turned], self.t_mode[turned] = 1, tau
        m[(m == 1) & (self.in_band >= self.seen_for)] = 4
        room = cfg.maneuver_window - tau > self.stop_before
        large = (m == 1) & level & (tau - self.t_mode > 1.0) & (envelope > 0.5) & room
        m[large] = 2
        peak = (m == 2) & (self.prev_v > 0) & (v <= 0) & ~np.isfinite(self.t_kick)
        self.t_kick[peak] = tau + ((self.attempts[peak] * 0.6180339887) % 1.0) * self.period
        go = (m == 2) & (tau >= self.t_kick)
        m[go], self.t_mode[go], self.t_kick[go] = 3, tau, np.inf
        self.attempts[go] += 1
        back = (m == 3) & (tau - self.t_mode >= self.kick_time)
        m[back], self.t_mode[back] = 1, tau
        self.prev_v = v.astype(float)
        n = np.where(m == 0, self.n_turn, np.where(m == 3, self.n_kick, 1.0))
        return cfg.action_of(n)


class HoldInWindow:
    """Reference (true ``lam``): hold the load factor ``frac`` of the way across the small
    cycle's stable window at high ``n`` of each episode's ``lam`` (module docstring)."""

    kind = "reference"
    observes = "true lam"

    def __init__(self, cfg: Any, frac: float) -> None:
        floquet = json.loads(FLOQUET.read_text())["branches"]
        self.lams = np.array([b["lam"] for b in floquet])
        self.lo = np.array([max(v for k, v in b["bifurcations"] if k == "period_doubling") for b in floquet])
        self.hi = np.array([next(v for k, v in b["bifurcations"] if k == "hopf") for b in floquet])
        self.cfg, self.frac = cfg, frac
        self.name = f"hold_in_window(frac {frac:g})"
        self.n = np.zeros(0)

    def reset(self, venv: Any) -> None:
        lam = np.array([venv.lanes.params(i).lam for i in range(venv.num_envs)])
        lo, hi = np.interp(lam, self.lams, self.lo), np.interp(lam, self.lams, self.hi)
        self.n = lo + self.frac * (hi - lo)

    def act(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        return self.cfg.action_of(self.n)


def families(cfg: Any) -> dict[str, list[Any]]:
    settle = [
        SettleAndDescend(cfg, t, n_mid, t_mid, rate)
        for t, n_mid, t_mid, rate in itertools.product(
            (5.0, 10.0), (2.4, 2.45, 2.5), (5.0, 10.0, 15.0), (1.0, 0.25, 0.1, 0.05)
        )
    ]
    wait = [
        WaitAndDrop(cfg, n_wait, thr, retry)
        for n_wait, thr, retry in itertools.product((1.2, 1.25, 1.3, 1.5, 2.0), (0.3, 0.35, 0.4), (False, True))
    ]
    delayed = [
        DelayedFeedbackDescent(cfg, gain, rate)
        for gain, rate in itertools.product((-8.0, -5.0, -3.0, -1.0, 0.0, 1.0, 3.0), (0.06, 0.1, 0.2, 0.3, 0.365))
    ]
    kick = [
        KickAndRetry(cfg, n_kick, hold) for n_kick, hold in itertools.product((1.0, 1.5, 2.0, 3.0, 4.0), (0.0, 1.0))
    ]
    hold = [HoldInWindow(cfg, frac) for frac in (0.1, 0.25, 0.5, 0.75, 0.9)]
    return {
        "settle_descend": settle,
        "wait_drop": wait,
        "delayed_feedback": delayed,
        "kick_retry": kick,
        "hold_in_window": hold,
    }


def rank(row: dict[str, Any]) -> tuple[bool, float, float]:
    """Grid order: meets the turn in 97 % of the episodes, then landing, then return."""
    return row["turn_met_fraction"] >= 0.97, row["landing_fraction"], float(np.mean(row["returns"]))


def save(data: dict[str, Any], path: Path) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid-episodes", type=int, default=64)
    ap.add_argument("--episodes", type=int, default=256)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    data: dict[str, Any] = json.loads(args.out.read_text()) if args.out.exists() else {"grid": {}, "test": {}}
    grid = list(range(GRID_SEED_BASE, GRID_SEED_BASE + args.grid_episodes))
    seeds = list(range(TEST_SEED_BASE, TEST_SEED_BASE + args.episodes))
    gvenv = PanelFlutterPullUpLandingVectorEnv(len(grid))
    venv = PanelFlutterPullUpLandingVectorEnv(len(seeds))
    others = json.loads(LEARNED.read_text())["rows"]
    for fam, members in families(gvenv.cfg).items():
        for ctrl in members:  # resumable: a member already flown on these seeds is kept
            row = data["grid"].get(ctrl.name)
            if row is None or row["seeds"] != grid:
                data["grid"][ctrl.name] = fly_landing(ctrl, grid, venv=gvenv).as_dict() | {"family": fam}
                save(data, args.out)
        rows = {k: r for k, r in data["grid"].items() if r["family"] == fam}
        best = max(rows, key=lambda k: rank(rows[k]))
        print(f"{fam}: best on the grid episodes {best}, landed {rows[best]['landing_fraction']:.3f}")
        ctrl = next(c for c in members if c.name == best)  # both envs fly the default task
        test = data["test"].get(fam)
        if test is None or test["name"] != best or test["seeds"] != seeds:
            test = fly_landing(ctrl, seeds, venv=venv).as_dict()
            if hasattr(ctrl, "attempts"):  # kick_retry: kicks flown per episode
                test["attempts"] = ctrl.attempts.tolist()
            data["test"][fam] = test
        landed = np.asarray(test["landed"], dtype=float)
        bins = bin_fractions(np.asarray(test["lam"]), landed)
        test["worst_bin"] = min(b["landing_fraction"] for b in bins if b["landing_fraction"] is not None)
        test["paired"] = {
            k: paired_difference(landed, np.asarray(others[k]["landed"], dtype=float))
            for k in OTHERS
            if k in others and others[k]["seeds"] == seeds
        }
        save(data, args.out)
        print(
            f"  test: landed {test['landing_fraction']:.3f}, turn {test['turn_met_fraction']:.3f}, "
            f"worst 0.5 % bin {test['worst_bin']:.2f}"
        )
        if "attempts" in test:
            att, hit = np.asarray(test["attempts"]), landed.astype(bool)
            med = {k: float(np.median(att[m])) if m.any() else 0.0 for k, m in (("landed", hit), ("not", ~hit))}
            print(
                f"  kicks per episode: median {np.median(att):g} (landed {med['landed']:g}, not landed "
                f"{med['not']:g}); {int(att.sum())} kicks in all"
            )
        for k, d in test["paired"].items():
            print(f"  minus {k.split(':')[-1]:24s} {d['mean']:+.3f} [{d['low']:+.3f}, {d['high']:+.3f}]")


if __name__ == "__main__":
    main()
