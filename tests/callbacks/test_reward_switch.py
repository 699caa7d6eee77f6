"""The reward switch: the imitation reward before round L, the trajectory reward from L on."""

from __future__ import annotations

import functools

import pytest
from stable_baselines3.common.callbacks import BaseCallback

from callbacks.reward_switch import RewardSwitch
from sb3_synagent.algos import MAPPO
from sb3_synagent.envs import CoopManipulationEnv, EnvConfig
from sb3_synagent.wrappers import SelfPlayVecEnv


class Seen(BaseCallback):
    """Per step: the round, every scene's reward task, and which reward the infos carry."""

    def __init__(self):
        super().__init__()
        self.rows: list[tuple[int, set, set]] = []

    def _on_step(self) -> bool:
        m = self.model
        rnd = (m.num_timesteps - m.n_envs) // (m.n_steps * m.n_envs)
        kinds = {
            "trajectory" if "reward/trajectory" in info else "imitation"
            for info in self.locals["infos"]
        }
        self.rows.append((rnd, set(self.training_env.get_attr("reward_task")), kinds))
        return True


@pytest.mark.parametrize("switch", [0, 2])
def test_the_reward_switches_exactly_at_round_l(agent_dataset, switch):
    config = EnvConfig(
        str(agent_dataset.root), n_agents=2, hands="none", duplicate=True, task="trajectory"
    )
    vec = SelfPlayVecEnv([functools.partial(CoopManipulationEnv, config)] * 2, threads=1)
    model = MAPPO("CentralValuePolicy", vec, n_steps=4, batch_size=16, n_epochs=1, seed=0)
    seen = Seen()
    model.learn(4 * model.n_steps * model.n_envs, callback=[RewardSwitch(switch), seen])
    rounds = sorted({r for r, _, _ in seen.rows})
    assert rounds == [0, 1, 2, 3]
    for rnd, tasks, kinds in seen.rows:
        want = "trajectory" if rnd >= switch else "imitation"
        assert tasks == {want} and kinds == {want}, (rnd, tasks, kinds)
    vec.close()


def test_bad_switch_settings_are_refused():
    with pytest.raises(ValueError, match="switch_round"):
        RewardSwitch(-1)
    with pytest.raises(ValueError, match="after"):
        RewardSwitch(3, after="trajectroy")
