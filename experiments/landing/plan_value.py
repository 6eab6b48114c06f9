"""A learned value of plans on ``PanelFlutterPullUpLanding-v0``: can a network, not the model,
tell which candidate plan lands?

The policy (:class:`PlanValueController`) samples candidate four-segment plans every tau as the
landing MPC does (level flight, perturbations of the plan being flown, fresh random plans; no
model needed) and flies the one a network rates most likely to land, minus the MPC's penalty on
a turn deficit (exact from the g-onset ramp, no panel model). The network reads the last 30
sensor observations and the plan (scaled to [0, 1]); nothing else. Once the turn is met and
it rates level flight above ``latch`` it flies level for good.

Training (DAgger on the value): the oracle MPC (true state, true lam) scores every candidate of
every replan on its model, and whether a candidate lands there is the label (binary cross-
entropy). Round 0: the oracle flies its own best plans; round r >= 1: the value policy flies,
and the oracle labels its candidates, so the value learns on the states it visits. After each
round the policy flies the validation episodes alone. Every round is saved to ``--out`` (data,
weights, ``state.json``); a rerun resumes; the best round is kept as ``best_value.pt``.

    NUMBA_NUM_THREADS=1 python experiments/landing/plan_value.py --out runs/landing_value
    python experiments/landing/plan_value.py --out runs/landing_value --diagnose
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from dagger_rounds import finish_round, open_run
from guided import LEVEL, PlanFlyer, load_fitted, save_fitted, to_unit

from flutter_gym.controllers.landing_mpc import LandingMPC, MPCSettings, oracle_mpc
from flutter_gym.envs.core import observation_map
from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv
from flutter_gym.evaluation.landing_learned import FrameStack
from flutter_gym.evaluation.landing_references import note_landings
from flutter_gym.kernels.layout import ST_PROGRESS
from flutter_gym.splits import split_of

ENV_ID = "PanelFlutterPullUpLanding-v0"
#: First training seed (in the landing task's train split, 0 .. 49 999; DAgger uses 10 000..,
#: coaching 5 000.., the fine-tuning lanes 30 000.., the grid 20 000..).
TRAIN_SEED = 45_000


@dataclasses.dataclass(frozen=True)
class Config:
    episodes: int = 128
    rounds: int = 6
    candidates: int = 64
    frames: int = 30
    replan_steps: int = 10
    validation: int = 64
    epochs0: int = 8
    epochs: int = 4
    hidden: int = 256
    latch: float = 0.9


def new_net(dim: int, hidden: int) -> Any:
    import torch

    return torch.nn.Sequential(
        torch.nn.Linear(dim + 5, hidden),
        torch.nn.Tanh(),
        torch.nn.Linear(hidden, hidden),
        torch.nn.Tanh(),
        torch.nn.Linear(hidden, hidden),
        torch.nn.Tanh(),
        torch.nn.Linear(hidden, 1),
    )


class PlanValue:
    """``(stacks (A, D), plans (A, P, 5)) -> P(land) (A, P)`` with a fitted network."""

    def __init__(self, net: Any, mu: np.ndarray, sd: np.ndarray, frames: int, hidden: int) -> None:
        self.net, self.frames, self.hidden = net, int(frames), int(hidden)
        self.mu, self.sd = np.asarray(mu, dtype=np.float32), np.asarray(sd, dtype=np.float32)

    def __call__(self, stacks: np.ndarray, plans: np.ndarray) -> np.ndarray:
        import torch

        a, p = plans.shape[:2]
        x = (np.asarray(stacks, dtype=np.float32) - self.mu) / self.sd
        feats = np.concatenate([np.repeat(x[:, None], p, axis=1), to_unit(plans).astype(np.float32)], axis=-1)
        with torch.no_grad():
            logit = self.net(torch.as_tensor(feats.reshape(a * p, -1))).numpy().reshape(a, p)
        return 1.0 / (1.0 + np.exp(-logit.astype(float)))

    def save(self, path: Path) -> None:
        save_fitted(path, self.net, self.mu, self.sd, self.frames, self.hidden)

    @classmethod
    def load(cls, path: Path) -> PlanValue:
        return cls(*load_fitted(path, new_net, "PlanValue"))


class PlanValueController(PlanFlyer):
    """The value policy (module docstring) on a batch of episodes: sensors only."""

    def __init__(self, value: PlanValue, candidates: int = 64, latch: float = 0.9, replan: int = 10) -> None:
        super().__init__(value.frames, replan, "plan_value")
        self.value, self.candidates, self.latch = value, candidates, latch

    def reset(self, venv: Any) -> None:
        super().reset(venv)
        # the MPC's sampler and turn kinematics; its planning model is never flown
        self.sampler = LandingMPC(self.cfg, dataclasses.replace(MPCSettings(), plans=self.candidates), name="sampler")
        self.sampler.reset(venv)
        self.ks = observation_map(self.cfg).shape[0]  # the load factor and the turn progress follow the sensors
        self.last: np.ndarray | None = None  # the candidates of the last replan

    def choose(self, obs: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Candidates (B, P, 5) at step k, their rated landing (B, P) and the chosen index (B,);
        lanes whose turn is met and whose level flight is rated above ``latch`` are done."""
        cfg, s = self.cfg, self.sampler
        b = obs.shape[0]
        active = np.arange(b)
        n, j_now = LandingMPC.load_and_turn(cfg, obs, self.ks)
        cand = s.clamp_plans(s._sample(active, k, n, j_now))
        _, _, deficit = s.commands(cand, active, k, n, j_now)
        rated = self.value(self.stack.buf, cand)
        pick = np.argmax(rated - s.s.turn_weight * deficit.reshape(b, -1), axis=1)
        met = j_now >= cfg.required_turn
        self.done |= met & (rated[:, 0] > self.latch) & (pick == 0)
        return cand, rated, pick

    def decide(self, obs: np.ndarray, k: int) -> np.ndarray:
        cand, _, pick = self.choose(obs, k)
        self.last = cand
        plan = cand[np.arange(obs.shape[0]), pick]
        self.sampler.best[:], self.sampler.best_k[:], self.sampler.have_best[:] = plan, k, True
        return plan

    def act(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        self.last = None
        return super().act(obs, k, tau)


def fly(seeds: list[int], conf: Config, value: PlanValue | None = None, label: bool = True) -> dict[str, Any]:
    """Fly ``seeds`` (the oracle when ``value`` is None, else the value policy); with ``label``
    the oracle scores every candidate of every replan. Stacks (R, D), candidates (R, P, 5),
    labels (R, P), landed and turn met."""
    b = len(seeds)
    venv = PanelFlutterPullUpLandingVectorEnv(b)
    cfg = venv.cfg
    obs, _ = venv.reset(seed=seeds)
    oracle = oracle_mpc(cfg, dataclasses.replace(MPCSettings(), plans=conf.candidates))
    oracle.reset(venv)
    policy = None
    if value is not None:
        policy = PlanValueController(value, conf.candidates, conf.latch, conf.replan_steps)
        policy.reset(venv)
    stacks, cands, labels = [], [], []
    stack = FrameStack(b, obs.shape[1], conf.frames)
    landed = np.zeros(b, dtype=bool)
    alive = np.ones(b, dtype=bool)
    plan = np.tile(LEVEL, (b, 1))
    since = np.zeros(b)
    active = np.arange(b)
    start = conf.frames
    for k in range(cfg.episode_steps):
        stack.push(obs)
        flying = start <= k < cfg.maneuver_steps
        replan = flying and (k - start) % conf.replan_steps == 0
        if policy is not None:
            cmd_act = policy.act(obs, k, k * cfg.control_interval)
        if replan and (label or policy is None):
            x, n, j_now = oracle._current(obs)
            if policy is None:
                cand = oracle.clamp_plans(oracle._sample(active, k, n, j_now))
            else:
                assert policy.last is not None
                cand = policy.last
            score, lands, _, _ = oracle.score(cand, active, k, x, n, j_now)
            if policy is None:
                plan = cand[np.arange(b), score.argmax(axis=1)]
                oracle.best[:], oracle.best_k[:], oracle.have_best[:] = plan, k, True
                since[:] = 0.0
            stacks.append(stack.buf[alive].copy())
            cands.append(cand[alive].astype(np.float32))
            labels.append(lands[alive].mean(axis=-1).astype(np.float32))
        if policy is None:
            cmd = LandingMPC.segments(plan, since[:, None], cfg.control_interval)[:, 0] if flying else np.ones(b)
            since += 1.0
            act = cfg.action_of(cmd).astype(np.float32)
        else:
            act = np.asarray(cmd_act, dtype=np.float32)
        obs, _, term, trunc, info = venv.step(act.reshape(b, 1))
        alive &= ~note_landings(info, alive, term, trunc, landed)
        if not alive.any():
            break
    return {
        "stacks": np.concatenate(stacks) if stacks else None,
        "cands": np.concatenate(cands) if cands else None,
        "labels": np.concatenate(labels) if labels else None,
        "landed": landed,
        "turn_met": venv.core.stats[:, ST_PROGRESS] >= 1.0,
    }


def fit(net: Any, data: dict[str, np.ndarray], norm: tuple[np.ndarray, np.ndarray], epochs: int) -> float:
    """Binary cross-entropy of the landing labels; the last epoch's mean loss."""
    import torch

    opt = torch.optim.Adam(net.parameters(), 1e-3)
    xs = torch.as_tensor((data["stacks"] - norm[0]) / norm[1], dtype=torch.float32)
    plans = torch.as_tensor(to_unit(data["cands"].astype(float)), dtype=torch.float32)  # (R, P, 5)
    y = torch.as_tensor(data["labels"], dtype=torch.float32)  # (R, P)
    r, p = y.shape
    lossf = torch.nn.BCEWithLogitsLoss()
    mean = 0.0
    for _ in range(epochs):
        total = 0.0
        for idx in torch.randperm(r * p).split(1024):
            i, j = idx // p, idx % p
            logit = net(torch.cat([xs[i], plans[i, j]], dim=1))[:, 0]
            loss = lossf(logit, y[i, j])
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(idx)
        mean = total / (r * p)
    return mean


def diagnose(out: Path) -> None:
    """Per round's data and eighth of the maneuver window left: how many replans had a
    candidate that lands on the oracle's model, the fraction of candidates that land, and how
    often level flight lands."""
    state = json.loads((out / "state.json").read_text())
    saved = np.load(out / "data.npz")
    y, tl = saved["labels"], saved["stacks"][:, -2]  # window time left in [0, 1] (newest frame)
    edges = np.linspace(0.0, 1.0, 9)
    start = 0
    for rec in state["rounds"]:
        end = rec["replans"]
        who = "oracle flies" if rec["round"] == 0 else "value policy flies"
        print(f"round {rec['round']} ({who}), replans {start}..{end - 1}:")
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            m = (tl[start:end] >= lo) & (tl[start:end] < hi + (1e-9 if hi == 1.0 else 0.0))
            if m.any():
                yy = y[start:end][m]
                print(
                    f"  window left {lo:.3f}-{hi:.3f}: {int(m.sum()):5d} replans, with a landing candidate "
                    f"{(yy.max(1) > 0).mean():.2f}, candidates landing {yy.mean():.2f}, level lands "
                    f"{(yy[:, 0] > 0).mean():.2f}"
                )
        start = end


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="run directory (resumed when it exists)")
    ap.add_argument("--diagnose", action="store_true", help="print the landing candidates per round and stop")
    ap.add_argument("--episodes", type=int, default=Config.episodes, help="training episodes per round")
    ap.add_argument("--rounds", type=int, default=Config.rounds)
    ap.add_argument("--validation", type=int, default=Config.validation, help="validation episodes")
    args = ap.parse_args()
    if args.diagnose:
        diagnose(args.out)
        return
    import torch

    torch.set_num_threads(1)
    torch.manual_seed(0)
    conf = Config(episodes=args.episodes, rounds=args.rounds, validation=args.validation)
    out: Path = args.out
    state = open_run(out, dataclasses.asdict(conf))
    splits = split_of(ENV_ID)
    val = splits.validation.seeds(conf.validation)
    last = TRAIN_SEED + (conf.rounds + 1) * conf.episodes - 1
    if last >= splits.train.stop:
        raise SystemExit(f"plan_value: training seeds {TRAIN_SEED}..{last} leave the train split {splits.train}")
    t0 = time.perf_counter()
    keys = ("stacks", "cands", "labels")
    if not state["rounds"]:
        got = fly(list(range(TRAIN_SEED, TRAIN_SEED + conf.episodes)), conf)
        data = {k: got[k] for k in keys}
        norm = (data["stacks"].mean(0), data["stacks"].std(0) + 1e-3)
        net = new_net(data["stacks"].shape[1], conf.hidden)
        loss = fit(net, data, norm, conf.epochs0)
        flown = float(got["landed"].mean())
    else:
        saved = np.load(out / "data.npz")
        data = {k: saved[k] for k in keys}
        norm = (saved["mu"], saved["sd"])
        net = new_net(data["stacks"].shape[1], conf.hidden)
        net.load_state_dict(torch.load(out / "last.pt"))
    for r in range(len(state["rounds"]), conf.rounds + 1):
        if r > 0:
            seeds = list(range(TRAIN_SEED + r * conf.episodes, TRAIN_SEED + (r + 1) * conf.episodes))
            got = fly(seeds, conf, PlanValue(net, *norm, conf.frames, conf.hidden))
            data = {k: np.concatenate([data[k], got[k]]) for k in keys}
            flown = float(got["landed"].mean())
            loss = fit(net, data, norm, conf.epochs)
        v = fly(val, conf, PlanValue(net, *norm, conf.frames, conf.hidden), label=False)
        rec = {
            "round": r,
            "replans": int(len(data["stacks"])),
            "labels": int(data["labels"].size),
            "label_landed_fraction": float(data["labels"].mean()),
            "fit_loss": loss,
            "flown_landed": flown,
            "validation_landed": float(v["landed"].mean()),
            "validation_turn_met": float(v["turn_met"].mean()),
            "seconds": time.perf_counter() - t0,
        }
        np.savez(out / "data.npz", **data, mu=norm[0], sd=norm[1])
        torch.save(net.state_dict(), out / "last.pt")

        def save_best() -> None:
            PlanValue(net, *norm, conf.frames, conf.hidden).save(out / "best_value.pt")

        finish_round(out, state, rec, save_best)


if __name__ == "__main__":
    main()
