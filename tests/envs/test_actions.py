"""Actions to PD targets and back, against hand-worked values."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_synagent.envs import actions as am
from sb3_synagent.envs.config import ActionConvention, EnvConfig

LOW, HIGH = np.array([[-1.0, 0.0]]), np.array([[1.0, 2.0]])  # one agent, two hinges
NEXT = np.array([[0.1, 0.2]])


def test_absolute_and_residual_targets_by_hand():
    centre, radians = am.absolute_map(LOW, HIGH, None)
    np.testing.assert_array_equal(centre, [[0.0, 1.0]])
    np.testing.assert_array_equal(radians, [[1.0, 1.0]])
    box = am.action_space(EnvConfig("x"), LOW, HIGH, 2)
    assert (box.low.tolist(), box.high.tolist()) == ([-1.0, -1.0], [1.0, 1.0])
    absolute = ActionConvention("absolute")
    targets = am.pd_targets(np.array([[0.5, -1.0]]), absolute, NEXT, LOW, HIGH, box)
    np.testing.assert_allclose(targets, [[0.5, 0.0]])
    residual = ActionConvention("residual", residual_scale=0.25)
    targets = am.pd_targets(np.array([[1.0, -1.0]]), residual, NEXT, LOW, HIGH, box)
    np.testing.assert_allclose(targets, [[0.35, 0.0]])  # 0.2 - 0.25 clipped to the range
    np.testing.assert_array_equal(am.action_radians(residual, LOW, HIGH), [[0.25, 0.25]])


def test_a_scaled_absolute_action_reaches_the_range_and_inverts():
    config = EnvConfig("x", action_mode="absolute", absolute_scale=0.25)
    box = am.action_space(config, LOW, HIGH, 2)
    assert box.high.tolist() == [4.0, 4.0]  # half of the widest range (1 rad) / 0.25
    conv = ActionConvention.of(config)
    act = np.array([[2.0, -3.0]], np.float32)
    targets = am.pd_targets(act, conv, NEXT, LOW, HIGH, box)
    np.testing.assert_allclose(targets, [[0.5, 0.25]])
    back = am.actions_for_targets(targets, conv, NEXT, LOW, HIGH, box)
    np.testing.assert_allclose(back, act)
    with pytest.raises(ValueError, match="absolute_scale"):
        am.action_space(EnvConfig("x", absolute_scale=-1.0), LOW, HIGH, 2)
