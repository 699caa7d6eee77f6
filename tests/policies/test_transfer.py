"""The solo policy's weights start the two-agent policy: same actions, same values."""

import numpy as np
import pytest
import torch
from gymnasium import spaces
from stable_baselines3.common.policies import ActorCriticPolicy

from sb3_synagent.policies import CentralValuePolicy
from sb3_synagent.policies.transfer import transfer_weights

D, N, A = 7, 2, 3


def _spaces():
    own = spaces.Box(-np.inf, np.inf, (D,), np.float32)
    duo = spaces.Dict(
        {
            "obs": spaces.Box(-np.inf, np.inf, (D + N,), np.float32),
            "state": spaces.Box(-np.inf, np.inf, (N * D,), np.float32),
        }
    )
    return own, duo, spaces.Box(-1, 1, (A,), np.float32)


@pytest.mark.parametrize("critic_obs", ["local", "global"])
def test_duo_policy_acts_and_values_as_the_solo_one(critic_obs):
    own, duo, act = _spaces()
    torch.manual_seed(0)
    kw = {"net_arch": {"pi": [16, 8], "vf": [12]}, "log_std_init": -1.3}
    solo = ActorCriticPolicy(own, act, lambda _: 1e-3, **kw)
    for p in solo.parameters():
        torch.nn.init.normal_(p, std=0.3)
    target = CentralValuePolicy(duo, act, lambda _: 1e-3, critic_obs=critic_obs, **kw)
    copied = transfer_weights(solo.state_dict(), target)
    assert "log_std" in copied and any(n.startswith("mlp_extractor.value_net") for n in copied)
    x = torch.randn(5, D)
    onehot = torch.eye(N)[torch.tensor([0, 1, 0, 1, 1])]
    dict_obs = {"obs": torch.cat([x, onehot], 1), "state": torch.randn(5, N * D)}
    with torch.no_grad():
        torch.testing.assert_close(
            target.get_distribution(dict_obs).distribution.mean,
            solo.get_distribution(x).distribution.mean,
        )
        torch.testing.assert_close(target.predict_values(dict_obs), solo.predict_values(x))
    torch.testing.assert_close(target.log_std, solo.log_std)


def test_other_layouts_are_refused():
    own, duo, act = _spaces()
    solo = ActorCriticPolicy(own, act, lambda _: 1e-3, net_arch=[16])
    target = CentralValuePolicy(duo, act, lambda _: 1e-3, net_arch=[32])
    with pytest.raises(ValueError, match="does not fit"):
        transfer_weights(solo.state_dict(), target)
