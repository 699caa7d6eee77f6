"""DAgger-PPO: a student distilled from frozen teachers, mixed with PPO, on the hook base.

Per slot and step the teacher of the slot's clip (:class:`~sb3_synagent.policies.teachers.
TeacherBank`) acts with probability beta(l) (l: the rollout round,
:mod:`~sb3_synagent.algos.schedules`), its executed action drawn around its mean with
``teacher_std``; otherwise the student's own sample acts. Every sample stores the teacher's
mean (the label) and whether the teacher acted. The BC term, ``sum over action dims of
(student mean - label)^2``, batch mean, is on every sample whoever acted, except a slot that
walks a drawn path (the scene's ``command_paths``): its teacher tracks the clip's own motion,
so there it neither acts nor labels.

PPO on teacher-executed samples: the buffer keeps the student's log-prob of the action actually
executed (not of its own sample, InterMimic's flaw), so the ratio starts at 1 for every sample.
By default (``surrogate="student"``) the PPO surrogate, its advantage normalisation and the
logged KL read only the samples the student executed: a teacher's action is off-policy for
the student, and one deep in the student's tail (a log-prob of -1e4 in absolute targets)
gives ratios whose changes overflow; the critic and BC still read every sample.
``surrogate="all"`` puts every sample in the surrogate (PPO's clipped surrogate on the
executed actions). Rounds are counted from ``num_timesteps``, so a resumed run continues the
schedule; the teacher draws of a round come from a generator seeded by (seed, round).

Hyperparameters: MAPPO's (PPO's names) plus ``teachers``, ``teacher_std`` (InterMimic:
exp(-2.9) = 0.055) and the schedule's (:class:`~sb3_synagent.algos.schedules.DAggerSettings`):
``schedule`` (``"prose"`` | ``"intermimic"``), ``kappa``, ``eps``, ``bc_coef``, ``bc_rounds``,
``critic_rounds``, ``ev_decay``, ``ev_threshold``, ``actor_steps``, ``bc_floor``; and
``surrogate``; ``ppo_learning_rate``: the step size once the PPO actor loss is in (blended
from ``learning_rate`` by the actor's weight): a PPO step on a Gaussian of small std in many
dimensions moves the ratio far more than a BC step of the same size does. The schedule is an
object the algorithm holds
(:class:`~sb3_synagent.algos.schedules.RoundSchedule`; the built-in one from those numbers, or
``round_schedule=`` your own): it sets the round's beta and weights at each rollout's start
(:meth:`DAggerPPO.begin_round`) and again at each update's, and those are the weights used
(``model.weights``; the ``DAggerSchedule`` callback logs the rollout's as ``dagger/*``, the
update logs its own as ``train/w_policy``, ``train/w_value``, ``train/w_bc``). Logs add
``train/bc_mse`` (unweighted) and ``train/bc_loss`` (weighted).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
import torch as th
from annotated_types import Ge, Lt
from stable_baselines3.common.distributions import Distribution
from stable_baselines3.common.utils import explained_variance, update_learning_rate

from sb3_synagent.algos.base import RolloutAction
from sb3_synagent.algos.buffers import HookedSamples
from sb3_synagent.algos.mappo import MAPPO
from sb3_synagent.algos.schedules import (
    DAggerSettings,
    GateState,
    LossWeights,
    RoundSchedule,
    SettingsSchedule,
)
from sb3_synagent.common.schema import (
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
)
from sb3_synagent.policies.teachers import TeacherBank


class DAggerPPO(MAPPO):
    """PPO's (MAPPO's) hyperparameters, with these:

    :param teachers: the frozen teachers (not saved with the model; after ``load`` set
        ``model.teachers``)
    :param teacher_std: std of the Gaussian around a teacher's mean when it acts
    :param schedule: ``"prose"`` (the paper's text) or ``"intermimic"``
        (:mod:`~sb3_synagent.algos.schedules`)
    :param kappa: rounds before the teacher probability starts falling
    :param eps: rounds over which it falls from 1 to 0
    :param bc_coef: weight c_bc of the BC term
    :param bc_rounds: ``intermimic``: rounds of BC only (no critic, no PPO actor loss)
    :param critic_rounds: ``intermimic``: rounds over which the critic's weight ramps to 1
    :param ev_decay: ``intermimic``: decay of the explained variance's moving average
    :param ev_threshold: ``intermimic``: the average at which the PPO actor loss may enter
        (above 1 it never does: a critic learning the return beside an actor trained by BC only)
    :param actor_steps: ``intermimic``: gradient steps over which it ramps in
    :param bc_floor: ``intermimic``: the BC weight's floor, as a fraction of ``bc_coef``
    :param surrogate: only the samples the ``"student"`` executed in the PPO surrogate (its
        advantage normalisation and KL included), or ``"all"`` samples
    :param ppo_learning_rate: the learning rate of an update whose PPO actor weight is 1
        (between: blended linearly by that weight from ``learning_rate``'s); None:
        ``learning_rate`` throughout
    :param round_schedule: the schedule object (default: the built-in one of ``schedule`` and
        its numbers); an object, never read from files (saved with the model as SB3 saves
        its other attributes)
    """

    def __init__(
        self,
        policy,
        env,
        teachers: TeacherBank | None = None,
        teacher_std: NonNegativeFloat = 0.055,
        schedule: Literal["prose", "intermimic"] = "prose",
        kappa: float = 500.0,
        eps: PositiveFloat = 5000.0,
        bc_coef: NonNegativeFloat = 1.0,
        bc_rounds: NonNegativeInt = 5000,
        critic_rounds: NonNegativeInt = 1000,
        ev_decay: Annotated[float, Ge(0.0), Lt(1.0)] = 0.99,
        ev_threshold: float = 0.6,
        actor_steps: NonNegativeInt = 4000,
        bc_floor: NonNegativeFloat = 0.1,
        surrogate: Literal["all", "student"] = "student",
        ppo_learning_rate: PositiveFloat | None = None,
        round_schedule: RoundSchedule | None = None,
        **kwargs: Any,
    ):
        if teacher_std < 0:
            raise ValueError(f"teacher_std must be >= 0, got {teacher_std}")
        if round_schedule is not None and not isinstance(round_schedule, RoundSchedule):
            raise TypeError(
                f"round_schedule must be a RoundSchedule, got {type(round_schedule).__name__}"
            )
        if surrogate not in ("all", "student"):
            raise ValueError(f"surrogate must be 'all' or 'student', got {surrogate!r}")
        if ppo_learning_rate is not None and not ppo_learning_rate > 0:
            raise ValueError(f"ppo_learning_rate must be > 0, got {ppo_learning_rate}")
        self.ppo_learning_rate = ppo_learning_rate
        self.teachers = teachers
        self.teacher_std = teacher_std
        self.surrogate = surrogate
        self.dagger = DAggerSettings(
            schedule,
            kappa,
            eps,
            bc_coef,
            bc_rounds,
            critic_rounds,
            ev_decay,
            ev_threshold,
            actor_steps,
            bc_floor,
        )
        self.round_schedule = round_schedule or SettingsSchedule(self.dagger)
        self.grad_steps = 0
        self._draws_paths = False
        self.round = 0
        self.weights = self.round_schedule.weights(0, 0)
        self._dagger_rng = np.random.default_rng(0)
        super().__init__(policy, env, **kwargs)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "teachers", "_dagger_rng", "_draws_paths"]

    @property
    def gate(self) -> GateState:
        """The built-in ``intermimic`` schedule's gate (a custom schedule has none)."""
        schedule = self.round_schedule
        if not isinstance(schedule, SettingsSchedule):
            raise AttributeError(f"{type(schedule).__name__} has no actor gate")
        return schedule.gate

    # -- the schedule ----------------------------------------------------------------------
    def begin_round(self) -> LossWeights:
        """This rollout's round (rollouts collected so far), its beta and weights, and its
        teacher draws' generator. Idempotent within a round."""
        self.round = self.num_timesteps // (self.n_steps * self.n_envs)
        self.weights = self.round_schedule.weights(self.round, self.grad_steps)
        self._dagger_rng = np.random.default_rng([self.seed or 0, self.round])
        return self.weights

    def _collect(self, env, callback, rollout_buffer, n_rollout_steps) -> bool:
        self.begin_round()
        # whether any scene may walk a drawn path (read once a rollout, not every step)
        self._draws_paths = any(c.command_paths is not None for c in env.get_attr("config"))
        return super()._collect(env, callback, rollout_buffer, n_rollout_steps)

    def begin_update(self) -> None:
        super().begin_update()
        buf = self.rollout_buffer
        ev = explained_variance(buf.values.flatten(), buf.returns.flatten())
        self.round_schedule.observe(self.round, float(ev), self.grad_steps)
        self.weights = self.round_schedule.weights(self.round, self.grad_steps)
        for name, value in self.weights.as_dict().items():  # the weights this update uses
            if name != "beta":
                self.logger.record(f"train/w_{name}", value)
        if self.ppo_learning_rate is not None:  # the step blended by the actor's weight
            base = self.lr_schedule(self._current_progress_remaining)
            lr = base + self.weights.policy * (self.ppo_learning_rate - base)
            update_learning_rate(self.policy.optimizer, lr)
            self.logger.record("train/learning_rate", lr)

    def loss_weights(self) -> tuple[float, float]:
        return self.weights.policy, self.weights.value

    def checkpoint_state(self) -> dict[str, Any]:
        return {"grad_steps": self.grad_steps, **self.round_schedule.state()}

    def restore_checkpoint_state(self, state: dict[str, Any]) -> None:
        self.grad_steps = int(state.get("grad_steps", 0))
        self.round_schedule.restore(state)

    # -- rollout ---------------------------------------------------------------------------
    def rollout_extras(self) -> dict[str, tuple[int, ...]]:
        return {"label": tuple(self.action_space.shape or ()), "teacher_acted": (), "commanded": ()}

    def _raw_observations(self) -> Any:
        """The VecEnv's last observations before any ``VecNormalize`` (teachers normalise
        with their own statistics)."""
        norm = self._vec_normalize_env
        return norm.get_original_obs() if norm is not None else self._last_obs

    def rollout_action(self, obs: Any, distribution: Distribution) -> RolloutAction:
        if self.teachers is None:
            raise RuntimeError(
                "DAggerPPO has no teachers: pass teachers=TeacherBank(...) (after load: "
                "model.teachers = ...)"
            )
        assert self.env is not None
        student = distribution.get_actions(deterministic=False)
        raw = self._raw_observations()
        if isinstance(raw, dict):  # teachers read their own group where the env has one
            own, state = raw.get("teacher", raw["obs"]), raw.get("state")
        else:
            own, state = raw, None
        route = self.teachers.teacher_of(self.env.get_attr("clip_name"))
        labels = self._in_student_actions(
            self.teachers.labels(np.asarray(own), route, state), route
        )
        acted = self._dagger_rng.random(self.n_envs) < self.weights.beta
        # a slot walking a drawn path (command_paths): its teacher tracks the clip's own
        # motion, so it neither acts nor labels there
        commanded = np.zeros(self.n_envs, bool)
        if self._draws_paths:
            commanded = np.array([c is not None for c in self.env.get_attr("command")])
        acted &= ~commanded
        noisy = labels + self.teacher_std * self._dagger_rng.standard_normal(labels.shape)
        executed = th.where(
            th.as_tensor(acted, device=student.device)[:, None],
            th.as_tensor(noisy, dtype=student.dtype, device=student.device),
            student,
        )
        return RolloutAction(
            executed,
            distribution.log_prob(executed),
            {
                "label": labels,
                "teacher_acted": acted.astype(np.float32),
                "commanded": commanded.astype(np.float32),
            },
        )

    def _in_student_actions(self, labels: np.ndarray, route: np.ndarray) -> np.ndarray:
        """Labels of teachers with another action convention (a residual teacher, an absolute
        student) converted by each slot's scene: the same PD targets as the student's
        actions (``CoopManipulationEnv.convert_actions``)."""
        assert self.env is not None and self.teachers is not None
        conventions = [t.convention for t in self.teachers.teachers]
        if all(c is None for c in conventions):
            return labels
        n = len(self.env.get_attr("possible_agents", indices=[0])[0])
        out = labels.copy()
        for first in range(0, self.n_envs, n):  # a scene's slots: first .. first + n - 1
            rows = slice(first, first + n)
            for i in sorted(set(route[rows].tolist())):
                conv = conventions[i]
                if conv is None:
                    continue
                mine = route[rows] == i
                converted = self.env.env_method(
                    "convert_actions", labels[rows], conv, indices=[first]
                )[0]
                out[rows][mine] = converted[mine]
        return out

    # -- losses ----------------------------------------------------------------------------
    def surrogate_mask(self, batch: HookedSamples) -> th.Tensor | None:
        if self.surrogate == "all":
            return None
        return batch.extras["teacher_acted"] < 0.5

    def auxiliary_losses(
        self, batch: HookedSamples, out: dict[str, Any], logs: dict[str, list]
    ) -> dict[str, th.Tensor]:
        mean = out["distribution"].mode()
        labelled = 1.0 - batch.extras["commanded"].flatten()  # no label on a drawn path
        sq = ((mean - batch.extras["label"]) ** 2).sum(dim=1)
        err = (sq * labelled).sum() / labelled.sum().clamp_min(1.0)
        self.grad_steps += 1
        logs.setdefault("bc_mse", []).append(float(err.detach()))
        return {"bc": self.weights.bc * err}
