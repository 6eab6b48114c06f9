"""Plan-level DAgger with a coaching teacher on ``PanelFlutterPullUpLanding-v0``: does the
student fail to imitate the MPC because the MPC's labels are many-valued?

The oracle MPC picks the best of many sampled plans, and many plans land about equally well,
so the plan it picks (and its first command) jumps between far-apart equivalents from one
state to the next. A *coaching* teacher (He, Daume & Eisner 2012) labels with the good plan
that is nearest to what the student already does: among the teacher's candidates (its own
samples, and perturbations of the student's plan) whose score lies within ``--eps`` of the
best, the one nearest the student's plan (distance in plan parameters scaled to [0, 1]); the
student's own plan when it is good enough.

The student acts at the plan level: every tau (after 3 tau of level flight that fill its
memory) an MLP of the last 30 sensor observations issues a four-segment plan
``(t1, c2, t2, c3, t3)`` of the MPC's family, whose commands it flies until the next tau.
It sees only the sensors; the teacher is privileged (the oracle MPC: true state, true lam).

Round 0 is behaviour cloning of the teacher's own plans; round r >= 1 flies the student (the
teacher's plan with probability ``0.5 ** r``) and aggregates the coached labels. After each
round the student flies the validation episodes alone. Every round is saved to ``--out``
(data, weights, ``state.json``); a rerun resumes after the last finished round; the best
round's weights are kept as ``best.pt``, and as ``best_proposal.pt`` (a
:class:`guided.PlanProposal`, the proposal of the guided MPC).

With ``--guided K`` the rounds r >= 1 and the validation are flown by the guided MPC
(:class:`guided.GuidedLandingMPC`, ``K`` plans per replan) with
the student as its proposal, so the student learns on the states where it is asked, and the
best round is the best guided MPC.

    NUMBA_NUM_THREADS=1 python experiments/landing/coaching.py --out runs/landing_coaching
    NUMBA_NUM_THREADS=1 python experiments/landing/coaching.py --out runs/landing_guided8 --guided 8
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path
from typing import Any

import numpy as np
from dagger_rounds import finish_round, open_run
from guided import LEVEL, PlanProposal, guided_mpc, new_net, to_unit
from guided import PLAN_HIGH as PLAN_HI
from guided import PLAN_LOW as PLAN_LO

from flutter_gym.controllers.landing_mpc import LandingMPC, MPCSettings, oracle_mpc
from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv
from flutter_gym.evaluation.landing_learned import FrameStack
from flutter_gym.evaluation.landing_references import note_landings
from flutter_gym.kernels.layout import ST_PROGRESS
from flutter_gym.splits import split_of

ENV_ID = "PanelFlutterPullUpLanding-v0"
#: First training seed (the landing task's train split; DAgger uses 10 000.., the grid 20 000..).
TRAIN_SEED = 5_000


@dataclasses.dataclass(frozen=True)
class Config:
    episodes: int = 128
    rounds: int = 8
    eps: float = 0.05
    coach: bool = True
    frames: int = 30
    replan_steps: int = 10
    teacher_plans: int = 64
    student_perturbations: int = 32
    validation: int = 64
    epochs0: int = 30
    epochs: int = 15
    hidden: int = 256
    guided: int = 0


def student_plans(net: Any, stack: np.ndarray, mu: np.ndarray, sd: np.ndarray) -> np.ndarray:
    return PlanProposal(net, mu, sd, Config.frames, Config.hidden)(stack)


def coached_labels(
    teacher: LandingMPC, obs: np.ndarray, k: int, mine: np.ndarray | None, conf: Config, rng: np.random.Generator
) -> np.ndarray:
    """The teacher's label plans (B, 5) at step k: its best plan (``mine`` None or no
    coaching), else the candidate within ``eps`` of the best that is nearest ``mine``."""
    b = obs.shape[0]
    active = np.arange(b)
    x, n, j_now = teacher._current(obs)
    cand = teacher._sample(active, k, n, j_now)
    if mine is not None:
        pert = mine[:, None, :] + rng.standard_normal((b, conf.student_perturbations, 5)) * 0.05 * (PLAN_HI - PLAN_LO)
        pert[:, 0] = mine
        cand = np.concatenate([pert, cand], axis=1)
    teacher.clamp_plans(cand)
    score, _, _, _ = teacher.score(cand, active, k, x, n, j_now)
    if mine is None or not conf.coach:
        idx = score.argmax(axis=1)
    else:
        good = score >= score.max(axis=1, keepdims=True) - conf.eps
        dist = ((to_unit(cand) - to_unit(mine)[:, None]) ** 2).sum(-1)
        idx = np.where(good, dist, np.inf).argmin(axis=1)
    return cand[np.arange(b), idx]


def fly(
    seeds: list[int],
    conf: Config,
    net: Any = None,
    norm: tuple[np.ndarray, np.ndarray] | None = None,
    beta: float = 1.0,
    label: bool = True,
    rng: np.random.Generator | None = None,
) -> dict[str, Any]:
    """Fly ``seeds`` (the student with probability ``1 - beta`` per replan, else the teacher's
    label plan); the stacks and label plans (scaled) of every replan, landed and turn met."""
    rng = rng or np.random.default_rng(0)
    b = len(seeds)
    venv = PanelFlutterPullUpLandingVectorEnv(b)
    cfg = venv.cfg
    obs, _ = venv.reset(seed=seeds)
    teacher = oracle_mpc(cfg, dataclasses.replace(MPCSettings(), plans=conf.teacher_plans))
    teacher.reset(venv)
    stack = FrameStack(b, obs.shape[1], conf.frames)
    xs, ys = [], []
    plan = np.tile(LEVEL, (b, 1))
    since = np.zeros(b)
    landed = np.zeros(b, dtype=bool)
    alive = np.ones(b, dtype=bool)
    start = conf.frames  # the student's memory is full
    flyer = None
    if conf.guided and net is not None:  # the guided MPC flies, its proposal the student
        flyer = guided_mpc(cfg, PlanProposal(net, *norm, conf.frames, conf.hidden), conf.frames, conf.guided)  # type: ignore[misc]
        flyer.reset(venv)
    for k in range(cfg.episode_steps):
        s = stack.push(obs)
        flying = start <= k < cfg.maneuver_steps
        if flying and (k - start) % conf.replan_steps == 0:
            mine = None if net is None else student_plans(net, s, *norm)  # type: ignore[misc]
            if label or mine is None:
                lab = coached_labels(teacher, obs, k, mine, conf, rng)
                teacher.best[:], teacher.best_k[:], teacher.have_best[:] = lab, k, True
                xs.append(s[alive].copy())
                ys.append(to_unit(lab)[alive])
                plan = lab if mine is None else np.where((rng.random(b) < beta)[:, None], lab, mine)
            else:
                plan = mine
            since[:] = 0.0
        cmd = LandingMPC.segments(plan, since[:, None], cfg.control_interval)[:, 0] if flying else np.ones(b)
        since += 1.0
        act = cfg.action_of(cmd).astype(np.float32)
        if flyer is not None:
            act = np.asarray(flyer.act(obs, k, k * cfg.control_interval), dtype=np.float32)
        obs, _, term, trunc, info = venv.step(act.reshape(b, 1))
        alive &= ~note_landings(info, alive, term, trunc, landed)
        if not alive.any():
            break
    return {
        "x": np.concatenate(xs) if xs else None,
        "y": np.concatenate(ys) if ys else None,
        "landed": landed,
        "turn_met": venv.core.stats[:, ST_PROGRESS] >= 1.0,
    }


def fit(net: Any, x: np.ndarray, y: np.ndarray, norm: tuple[np.ndarray, np.ndarray], epochs: int) -> float:
    """Least squares on the scaled plans; the last epoch's mean loss."""
    import torch

    opt = torch.optim.Adam(net.parameters(), 1e-3)
    xt = torch.as_tensor((x - norm[0]) / norm[1], dtype=torch.float32)
    yt = torch.as_tensor(y, dtype=torch.float32)
    loss_sum = 0.0
    for _ in range(epochs):
        loss_sum = 0.0
        for i in torch.randperm(len(xt)).split(256):
            loss = ((net(xt[i]) - yt[i]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            loss_sum += loss.item() * len(i)
    return loss_sum / len(xt)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="run directory (resumed when it exists)")
    ap.add_argument("--episodes", type=int, default=Config.episodes, help="training episodes per round")
    ap.add_argument("--rounds", type=int, default=Config.rounds)
    ap.add_argument("--eps", type=float, default=Config.eps, help="score tolerance of a good plan")
    ap.add_argument("--validation", type=int, default=Config.validation, help="validation episodes")
    ap.add_argument("--no-coach", action="store_true", help="label with the teacher's best plan (plain DAgger)")
    ap.add_argument(
        "--guided",
        type=int,
        default=0,
        help="plans per replan of a guided MPC that flies the rounds >= 1 and the validation, its proposal "
        "the student (0: the student flies alone)",
    )
    args = ap.parse_args()
    import torch

    torch.set_num_threads(1)
    conf = Config(
        episodes=args.episodes,
        rounds=args.rounds,
        eps=args.eps,
        coach=not args.no_coach,
        validation=args.validation,
        guided=args.guided,
    )
    out: Path = args.out
    state = open_run(out, dataclasses.asdict(conf))
    val = split_of(ENV_ID).validation.seeds(conf.validation)
    rng = np.random.default_rng(len(state["rounds"]))
    t0 = time.perf_counter()
    if not state["rounds"]:
        data = fly(list(range(TRAIN_SEED, TRAIN_SEED + conf.episodes)), conf, rng=rng)
        x, y = data["x"], data["y"]
        norm = (x.mean(0), x.std(0) + 1e-3)
        net = new_net(x.shape[1], conf.hidden)
        loss = fit(net, x, y, norm, conf.epochs0)
        teacher_landed = float(data["landed"].mean())
    else:
        saved = np.load(out / "data.npz")
        x, y, norm = saved["x"], saved["y"], (saved["mu"], saved["sd"])
        net = new_net(x.shape[1], conf.hidden)
        net.load_state_dict(torch.load(out / "last.pt"))
    for r in range(len(state["rounds"]), conf.rounds + 1):
        if r > 0:
            seeds = list(range(TRAIN_SEED + r * conf.episodes, TRAIN_SEED + (r + 1) * conf.episodes))
            data = fly(seeds, conf, net, norm, beta=0.5**r, rng=rng)
            x, y = np.concatenate([x, data["x"]]), np.concatenate([y, data["y"]])
            teacher_landed = float(data["landed"].mean())
            loss = fit(net, x, y, norm, conf.epochs)
        v = fly(val, conf, net, norm, label=False)
        rec = {
            "round": r,
            "labels": int(len(x)),
            "fit_loss": loss,
            "mixed_landed": teacher_landed,
            "validation_landed": float(v["landed"].mean()),
            "validation_turn_met": float(v["turn_met"].mean()),
            "seconds": time.perf_counter() - t0,
        }
        np.savez(out / "data.npz", x=x, y=y, mu=norm[0], sd=norm[1])
        torch.save(net.state_dict(), out / "last.pt")

        def save_best() -> None:
            torch.save(net.state_dict(), out / "best.pt")
            PlanProposal(net, *norm, conf.frames, conf.hidden).save(out / "best_proposal.pt")

        finish_round(out, state, rec, save_best)
    if not (out / "best_proposal.pt").exists():  # a run finished before proposals were saved
        best_net = new_net(x.shape[1], conf.hidden)
        best_net.load_state_dict(torch.load(out / "best.pt"))
        PlanProposal(best_net, *norm, conf.frames, conf.hidden).save(out / "best_proposal.pt")


if __name__ == "__main__":
    main()
