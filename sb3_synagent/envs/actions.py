"""How an action becomes PD targets, and back: pure functions of the hinge ranges.

``residual``: target = the next reference angle + ``residual_scale`` x action; ``absolute``:
target = the centre of each hinge's range + radians x action, the radians half of each range
(actions in [-1, 1] span it) or ``absolute_scale`` (the residual mode's unit; the action's
bounds widen to cover the range). Targets are clipped to the ranges, actions to their bounds.
Arrays are ``(N, A)``: agents x hinges.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from sb3_synagent.envs.config import ActionConvention, EnvConfig


def absolute_map(
    ctrl_low: np.ndarray, ctrl_high: np.ndarray, scale: float | None
) -> tuple[np.ndarray, np.ndarray]:
    """Absolute mode's ``target = centre + radians * action``: ``(centre, radians)``."""
    half = 0.5 * (ctrl_high - ctrl_low)
    return ctrl_low + half, half if scale is None else np.full(half.shape, scale)


def action_space(
    config: EnvConfig, ctrl_low: np.ndarray, ctrl_high: np.ndarray, n_act: int
) -> spaces.Box:
    """One agent's action space: [-1, 1] per hinge, or with ``absolute_scale`` the bounds
    that reach the widest hinge range's ends."""
    if config.action_mode == "residual" or config.absolute_scale is None:
        return spaces.Box(-1.0, 1.0, (n_act,), np.float32)
    if not config.absolute_scale > 0:
        raise ValueError(
            f"absolute_scale must be a positive number of radians, got {config.absolute_scale}"
        )
    half = 0.5 * (ctrl_high - ctrl_low).max(axis=0)
    bound = (half / config.absolute_scale).astype(np.float32)
    return spaces.Box(-bound, bound, (n_act,), np.float32)


def _affine(
    conv: ActionConvention, next_angles: np.ndarray, ctrl_low: np.ndarray, ctrl_high: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Either mode as ``target = offset + radians * action``: ``(offset, radians)``."""
    if conv.mode == "residual":
        return next_angles, np.full(ctrl_low.shape, conv.residual_scale)
    return absolute_map(ctrl_low, ctrl_high, conv.absolute_scale)


def pd_targets(
    actions: np.ndarray,
    conv: ActionConvention,
    next_angles: np.ndarray,
    ctrl_low: np.ndarray,
    ctrl_high: np.ndarray,
    space: spaces.Box,
) -> np.ndarray:
    """Radians the ``actions`` of ``conv`` set (the actions clipped to ``space`` first)."""
    act = np.clip(np.asarray(actions, np.float64), space.low, space.high)
    offset, radians = _affine(conv, next_angles, ctrl_low, ctrl_high)
    return np.clip(offset + radians * act, ctrl_low, ctrl_high)


def actions_for_targets(
    targets: np.ndarray,
    conv: ActionConvention,
    next_angles: np.ndarray,
    ctrl_low: np.ndarray,
    ctrl_high: np.ndarray,
    space: spaces.Box,
) -> np.ndarray:
    """``float32`` actions of ``conv`` whose targets are ``targets`` (the inverse of
    :func:`pd_targets` within the ranges; clipped to ``space``)."""
    offset, radians = _affine(conv, next_angles, ctrl_low, ctrl_high)
    act = (np.asarray(targets, np.float64) - offset) / radians
    return np.clip(act, space.low, space.high).astype(np.float32)


def action_radians(conv: ActionConvention, ctrl_low: np.ndarray, ctrl_high: np.ndarray):
    """Radians of PD target per unit of action, per hinge."""
    return _affine(conv, ctrl_low, ctrl_low, ctrl_high)[1]  # any offset: only radians read
