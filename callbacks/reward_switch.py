"""``RewardSwitch``: Stage III's imitation reward for rounds l < L, the task's reward from L on.

Algorithm 1 of the paper trains the trajectory student on the teachers' imitation reward while
DAgger hands it the teachers' states, then on the sparse object-trajectory reward. The round is
counted as DAgger counts it (``num_timesteps // (n_steps * n_envs)``, the rollout about to be
collected), so a resumed run pays the reward its round calls for. Every scene is told through
``env_method("set_reward_task", ...)`` (through any ``VecEnvWrapper``); logs
``reward_switch/trajectory`` (0 before the switch, 1 after). Without a reward switch (the
ablation) a run keeps one reward throughout: leave the callback out.
"""

from __future__ import annotations

from stable_baselines3.common.callbacks import BaseCallback

TASKS = ("imitation", "trajectory")


class RewardSwitch(BaseCallback):
    """:param switch_round: L, the first round paid ``after``'s reward
    :param before: the reward task of rounds ``l < L``; ``after``: from ``L`` on"""

    def __init__(
        self,
        switch_round: int,
        before: str = "imitation",
        after: str = "trajectory",
        verbose: int = 0,
    ):
        super().__init__(verbose)
        if switch_round < 0:
            raise ValueError(f"RewardSwitch needs switch_round >= 0, got {switch_round}")
        for name, task in (("before", before), ("after", after)):
            if task not in TASKS:
                raise ValueError(f"RewardSwitch {name} must be one of {list(TASKS)}, got {task!r}")
        self.switch_round = int(switch_round)
        self.before, self.after = before, after
        self.task: str | None = None

    def round(self) -> int:
        model = self.model
        return int(model.num_timesteps // (model.n_steps * model.n_envs))  # type: ignore[attr-defined]

    def task_of(self, round_: int) -> str:
        return self.after if round_ >= self.switch_round else self.before

    def _on_rollout_start(self) -> None:
        task = self.task_of(self.round())
        if task != self.task:
            self.training_env.env_method("set_reward_task", task)
            if self.verbose and self.task is not None:
                print(f"reward switch: round {self.round()} pays the {task} reward")
            self.task = task

    def _on_rollout_end(self) -> None:
        self.logger.record("reward_switch/trajectory", float(self.task == "trajectory"))

    def _on_step(self) -> bool:
        return True
