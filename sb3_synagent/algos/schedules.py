"""DAgger's schedules: the teacher probability and the loss weights per rollout round.

``l`` is the rollout round (0 for the first rollout). The paper's Algorithm 1 (and InterMimic's
released student distillation, symbol for symbol) executes the teacher with probability

    beta(l) = clip(1 - (l - kappa) / eps, 0, 1).

Two loss schedules (``../shared/design/SYNAGENT.md``, "Algorithm 1"):

- ``prose``, the paper's text: loss = (1 - s) L_ppo + s c_bc J with s = beta(l), the critic
  trained throughout (weights: actor 1 - s, critic 1, BC s c_bc);
- ``intermimic``, InterMimic's: BC only (actor and critic weights 0) for rounds
  ``l <= bc_rounds``; then the critic's weight ramps from 0 to 1 over ``critic_rounds``; the
  PPO actor loss enters once the exponential moving average of the critic's explained variance
  (decay ``ev_decay``, updated every round) first reaches ``ev_threshold`` (the gate stays
  open from then on), its weight ramping 0 -> 1 over ``actor_steps`` gradient steps while the
  BC weight falls from c_bc to ``bc_floor`` c_bc (never 0).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass
from typing import Literal

import numpy as np

SCHEDULES = ("prose", "intermimic")


def teacher_probability(round_: int, kappa: float, eps: float) -> float:
    """beta(l) = clip(1 - (l - kappa) / eps, 0, 1)."""
    if eps <= 0:
        raise ValueError(f"eps must be > 0 rounds, got {eps}")
    return float(np.clip(1.0 - (round_ - kappa) / eps, 0.0, 1.0))


@dataclass(frozen=True)
class LossWeights:
    """One round's teacher probability and weights of the PPO actor terms, of the critic's
    loss and of the BC term."""

    beta: float
    policy: float
    value: float
    bc: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass
class DAggerSettings:
    """Every number of both schedules (InterMimic's GPU-scale values are 500 / 5000 rounds,
    5000 BC rounds, 1000 critic rounds, EMA 0.99, threshold 0.6, 4000 steps, floor 0.1)."""

    schedule: Literal["prose", "intermimic"] = "prose"
    kappa: float = 500.0
    eps: float = 5000.0
    bc_coef: float = 1.0
    bc_rounds: int = 5000
    critic_rounds: int = 1000
    ev_decay: float = 0.99
    ev_threshold: float = 0.6
    actor_steps: int = 4000
    bc_floor: float = 0.1

    def __post_init__(self):
        if self.schedule not in SCHEDULES:
            raise ValueError(f"schedule must be one of {list(SCHEDULES)}, got {self.schedule!r}")
        teacher_probability(0, self.kappa, self.eps)  # checks eps
        for name in ("bc_coef", "bc_rounds", "critic_rounds", "actor_steps", "bc_floor"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not 0.0 <= self.ev_decay < 1.0:
            raise ValueError(f"ev_decay must be in [0, 1), got {self.ev_decay}")


@dataclass
class GateState:
    """What the ``intermimic`` schedule remembers: the explained-variance EMA and the gradient
    step at which the actor's gate opened (None: still closed)."""

    ev_ema: float = 0.0
    opened_at: int | None = None

    def update(self, s: DAggerSettings, round_: int, explained_variance: float, grad_steps: int):
        """Fold one round's explained variance in; open the gate when due (after BC rounds)."""
        ev = float(explained_variance) if np.isfinite(explained_variance) else 0.0
        self.ev_ema = s.ev_decay * self.ev_ema + (1.0 - s.ev_decay) * ev
        if self.opened_at is None and round_ > s.bc_rounds and self.ev_ema >= s.ev_threshold:
            self.opened_at = int(grad_steps)


def loss_weights(s: DAggerSettings, round_: int, grad_steps: int, gate: GateState) -> LossWeights:
    """Round ``round_``'s weights (``grad_steps``: gradient steps taken so far)."""
    beta = teacher_probability(round_, s.kappa, s.eps)
    if s.schedule == "prose":
        return LossWeights(beta, 1.0 - beta, 1.0, beta * s.bc_coef)
    if round_ <= s.bc_rounds:
        return LossWeights(beta, 0.0, 0.0, s.bc_coef)
    value = min((round_ - s.bc_rounds) / s.critic_rounds, 1.0) if s.critic_rounds else 1.0
    if gate.opened_at is None:
        return LossWeights(beta, 0.0, value, s.bc_coef)
    ramp = (grad_steps - gate.opened_at) / s.actor_steps if s.actor_steps else 1.0
    p = float(np.clip(ramp, 0.0, 1.0))
    return LossWeights(beta, p, value, s.bc_coef * (1.0 - p * (1.0 - s.bc_floor)))


class RoundSchedule(ABC):
    """A DAgger schedule as an object the algorithm holds: each round's teacher probability
    and loss weights. :class:`~sb3_synagent.algos.dagger.DAggerPPO` asks it at the start of
    every rollout (``weights(round_, grad_steps)``) and again at the start of every update,
    after :meth:`observe` (the rollout's critic explained variance); what it answers is what
    the rollout, the losses and the logs use. Subclass it and override :meth:`weights` (and
    :meth:`observe`, :meth:`state`, :meth:`restore` for a schedule with memory), then pass it
    as ``DAggerPPO(..., round_schedule=...)``."""

    @abstractmethod
    def weights(self, round_: int, grad_steps: int) -> LossWeights:
        """Round ``round_``'s beta and weights (``grad_steps``: gradient steps so far)."""

    def observe(self, round_: int, explained_variance: float, grad_steps: int) -> None:
        """Fold in one rollout's explained variance (default: nothing to remember)."""
        return None

    def state(self) -> dict[str, float | int | None]:
        """What a resumed run needs (JSON values; default: nothing)."""
        return {}

    def restore(self, state: dict) -> None:
        """Put back what :meth:`state` saved (default: nothing)."""
        return None

    def log_values(self) -> dict[str, float]:
        """Extra figures logged as ``dagger/<name>`` each round (default: none)."""
        return {}


class SettingsSchedule(RoundSchedule):
    """The built-in schedules (``prose``, ``intermimic``) of a :class:`DAggerSettings`."""

    def __init__(self, settings: DAggerSettings):
        self.settings = settings
        self.gate = GateState()

    def weights(self, round_: int, grad_steps: int) -> LossWeights:
        return loss_weights(self.settings, round_, grad_steps, self.gate)

    def observe(self, round_: int, explained_variance: float, grad_steps: int) -> None:
        self.gate.update(self.settings, round_, explained_variance, grad_steps)

    def state(self) -> dict[str, float | int | None]:
        return {"ev_ema": self.gate.ev_ema, "gate_opened_at": self.gate.opened_at}

    def restore(self, state: dict) -> None:
        self.gate = GateState(float(state.get("ev_ema", 0.0)), state.get("gate_opened_at"))

    def log_values(self) -> dict[str, float]:
        return {"ev_ema": self.gate.ev_ema, "actor_gate": float(self.gate.opened_at is not None)}
