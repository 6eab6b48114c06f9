"""A learned plan proposal and the landing MPC guided by it (the guided-MPC study).

:class:`PlanProposal` is an MLP from a stack of sensor frames to a four-segment load-factor
plan ``(t1, c2, t2, c3, t3)`` of :class:`~flutter_gym.controllers.landing_mpc.LandingMPC`'s
family, saved as one torch file; ``coaching.py`` fits it by plan-level DAgger.
:class:`ProposalController` flies it alone, plan by plan. :class:`GuidedLandingMPC` is the
adaptive MPC (lam fitted from the sensors over the first ``identify`` tau, the state estimated
from the sensors) whose samples centre on the proposal: at every replan the proposal's plan
and perturbations of it (standard deviation ``spread`` per parameter) fill the last ``share``
of the sample budget, where the MPC puts its fresh random plans (at 8 plans also the last of
its perturbations of the plan being flown); all are scored on the model and the best is
flown. ``learned.py --guided`` flies it beside the adaptive MPC with the same number of
plans sampled at random, which tells what the proposal adds at the same cost.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from flutter_gym.controllers.landing_mpc import LandingMPC, MPCSettings
from flutter_gym.evaluation.landing_learned import FrameStack
from flutter_gym.validation import InputError, integer

#: Range of a proposal's plan parameters ``(t1, c2, t2, c3, t3)`` (tau, load factor).
PLAN_LOW = np.array([0.0, 1.0, 0.0, 1.0, 0.0])
PLAN_HIGH = np.array([3.0, 4.0, 10.0, 1.6, 4.0])
#: Default standard deviation of the perturbations of a proposal: 5 % of each range.
SPREAD = tuple(0.05 * (PLAN_HIGH - PLAN_LOW))

Proposal = Callable[[np.ndarray], np.ndarray]


class GuidedLandingMPC(LandingMPC):
    """The adaptive landing MPC whose samples centre on a learned proposal (module docstring).

    ``propose(stack)`` takes the frame stacks ``(A, frames * obs_dim)`` of the lanes still
    flying (newest observation last, zeros before the first) and returns their plans ``(A, 5)``.
    """

    kind = "learned"

    def __init__(
        self,
        cfg: Any,
        propose: Proposal,
        frames: int,
        settings: MPCSettings | None = None,
        share: float = 0.5,
        spread: tuple[float, ...] = SPREAD,
        identify: float = 3.0,
        name: str | None = None,
    ) -> None:
        s = settings or dataclasses.replace(MPCSettings(), plans=16, ensemble=(1.0, 0.999, 1.001))
        if not 0.0 < share < 1.0:
            raise InputError(f"GuidedLandingMPC: share must be in (0, 1), got {share!r}")
        if len(spread) != 5 or any(not float(v) >= 0.0 for v in spread):
            raise InputError(f"GuidedLandingMPC: spread must be 5 standard deviations >= 0, got {spread!r}")
        super().__init__(
            cfg, s, model="nominal", state="sensors", identify=identify, name=name or f"guided_mpc[plans={s.plans}]"
        )
        self.propose = propose
        self.frames = integer("GuidedLandingMPC: frames", frames, minimum=1)
        self.share = float(share)
        self.spread = np.asarray(spread, dtype=float)
        self._stack = FrameStack(0, 1, self.frames)

    def reset(self, venv: Any) -> None:
        super().reset(venv)
        self._stack = FrameStack(venv.num_envs, venv.single_observation_space.shape[0], self.frames)

    def act(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        self._stack.push(obs)
        return super().act(obs, k, tau)

    def _sample(self, active: np.ndarray, k: int, n: np.ndarray, j_now: np.ndarray) -> np.ndarray:
        plans = super()._sample(active, k, n, j_now)
        p = plans.shape[1]
        m = max(1, int(round(self.share * p)))
        mine = np.asarray(self.propose(self._stack.buf[active]), dtype=float).reshape(active.size, 5)
        around = mine[:, None, :] + self.rng.standard_normal((active.size, m, 5)) * self.spread
        around[:, 0] = mine
        plans[:, p - m :] = self.clamp_plans(around)  # the last share of the budget
        return plans


def guided_mpc(cfg: Any, propose: Proposal, frames: int, plans: int = 16) -> GuidedLandingMPC:
    """The guided MPC with ``plans`` per replan, half of them around the proposal."""
    s = dataclasses.replace(MPCSettings(), plans=plans, ensemble=(1.0, 0.999, 1.001))
    return GuidedLandingMPC(cfg, propose, frames, s)


#: Level flight from now, as a plan.
LEVEL = np.array([0.0, 1.0, 0.0, 1.0, 0.0])


def to_unit(plan: np.ndarray) -> np.ndarray:
    """Plans (..., 5) scaled to [0, 1] (clipped)."""
    return np.clip((plan - PLAN_LOW) / (PLAN_HIGH - PLAN_LOW), 0.0, 1.0)


def from_unit(u: np.ndarray) -> np.ndarray:
    """Plans (..., 5) from their [0, 1] scaling."""
    return PLAN_LOW + u * (PLAN_HIGH - PLAN_LOW)


def new_net(dim: int, hidden: int) -> Any:
    """A two-hidden-layer tanh MLP, ``dim`` inputs, five sigmoid outputs."""
    import torch

    return torch.nn.Sequential(
        torch.nn.Linear(dim, hidden),
        torch.nn.Tanh(),
        torch.nn.Linear(hidden, hidden),
        torch.nn.Tanh(),
        torch.nn.Linear(hidden, 5),
        torch.nn.Sigmoid(),
    )


class PlanProposal:
    """``stack (B, frames * obs_dim) -> plans (B, 5)`` with a fitted network."""

    def __init__(self, net: Any, mu: np.ndarray, sd: np.ndarray, frames: int, hidden: int) -> None:
        self.net, self.frames, self.hidden = net, int(frames), int(hidden)
        self.mu, self.sd = np.asarray(mu, dtype=np.float32), np.asarray(sd, dtype=np.float32)
        if self.mu.shape != self.sd.shape or self.mu.ndim != 1 or self.mu.size % self.frames:
            raise InputError(
                f"PlanProposal: mu and sd must be equal 1-D arrays of frames x obs_dim, got {self.mu.shape}, "
                f"{self.sd.shape} for frames={frames}"
            )

    def __call__(self, stack: np.ndarray) -> np.ndarray:
        import torch

        x = (np.asarray(stack, dtype=np.float32) - self.mu) / self.sd
        with torch.no_grad():
            u = self.net(torch.as_tensor(x)).numpy().astype(float)
        return from_unit(u)

    def save(self, path: str | Path) -> None:
        save_fitted(path, self.net, self.mu, self.sd, self.frames, self.hidden)

    @classmethod
    def load(cls, path: str | Path) -> PlanProposal:
        return cls(*load_fitted(path, new_net, "PlanProposal"))


def save_fitted(path: str | Path, net: Any, mu: np.ndarray, sd: np.ndarray, frames: int, hidden: int) -> None:
    """A fitted network with its input statistics, frame count and width, as one torch file."""
    import torch

    blob = {"state_dict": net.state_dict(), "mu": torch.as_tensor(mu), "sd": torch.as_tensor(sd)}
    torch.save({**blob, "frames": int(frames), "hidden": int(hidden)}, Path(path))


def load_fitted(
    path: str | Path, make_net: Callable[[int, int], Any], owner: str
) -> tuple[Any, np.ndarray, np.ndarray, int, int]:
    """``(net, mu, sd, frames, hidden)`` of a file of :func:`save_fitted`, the network built by
    ``make_net(inputs, hidden)``."""
    import torch

    p = Path(path)
    if not p.is_file():
        raise InputError(f"{owner}: {str(p)!r} does not exist")
    blob = torch.load(p, weights_only=True)
    mu, sd = blob["mu"].numpy(), blob["sd"].numpy()
    net = make_net(mu.size, int(blob["hidden"]))
    net.load_state_dict(blob["state_dict"])
    net.eval()
    return net, mu, sd, int(blob["frames"]), int(blob["hidden"])


class PlanFlyer:
    """Flies a plan chosen from the sensors: from step ``frames`` (a full frame stack) it
    decides a plan every ``replan`` steps (:meth:`decide`) and flies that plan's commands
    until the next; level flight outside the window and for the lanes marked ``done``."""

    kind = "learned"
    observes = "sensors"

    def __init__(self, frames: int, replan: int, name: str) -> None:
        self.frames, self.replan, self.name = int(frames), int(replan), name

    def reset(self, venv: Any) -> None:
        self.cfg = venv.cfg
        b = venv.num_envs
        self.stack = FrameStack(b, venv.single_observation_space.shape[0], self.frames)
        self.plan = np.tile(LEVEL, (b, 1))
        self.since = np.zeros(b)
        self.done = np.zeros(b, dtype=bool)

    def decide(self, obs: np.ndarray, k: int) -> np.ndarray:
        """Plans (B, 5) at replan step k (the stack holds obs already)."""
        raise NotImplementedError

    def act(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        cfg = self.cfg
        self.stack.push(obs)
        flying = self.frames <= k < cfg.maneuver_steps
        if flying and (k - self.frames) % self.replan == 0:
            self.plan, self.since[:] = self.decide(obs, k), 0.0
        cmd = LandingMPC.segments(self.plan, self.since[:, None], cfg.control_interval)[:, 0]
        cmd = np.where(flying & ~self.done, cmd, 1.0)
        self.since += 1.0
        return cfg.action_of(cmd)


class ProposalController(PlanFlyer):
    """A proposal flown alone, without the model check (:class:`PlanFlyer`)."""

    def __init__(self, propose: PlanProposal, replan: int = 10, name: str = "proposal_alone") -> None:
        super().__init__(propose.frames, replan, name)
        self.propose = propose

    def decide(self, obs: np.ndarray, k: int) -> np.ndarray:
        return self.propose(self.stack.buf)
