"""Rollout buffers that carry named per-sample extras beside SB3's fields.

DAgger stores, per slot and step, the teacher's mean action and whether the teacher acted; the
cVAE later stores its sampling noise. :class:`ExtrasRolloutBuffer` and
:class:`ExtrasDictRolloutBuffer` are SB3's buffers plus ``extras`` (name -> per-sample shape),
added the way sb3-contrib's maskable buffer adds its masks: ``add(..., extras={...})`` and the
samples' ``extras`` dict, everything else unchanged. Extras are float32.
"""

from __future__ import annotations

from collections.abc import Generator, Mapping
from typing import Any, NamedTuple

import numpy as np
import torch as th
from stable_baselines3.common.buffers import DictRolloutBuffer, RolloutBuffer


class HookedSamples(NamedTuple):
    """SB3's rollout samples (plain or Dict observations) and the named extras."""

    observations: Any
    actions: th.Tensor
    old_values: th.Tensor
    old_log_prob: th.Tensor
    advantages: th.Tensor
    returns: th.Tensor
    extras: dict[str, th.Tensor]


class _Extras:
    """The extras half, mixed in front of an SB3 rollout buffer (``super()`` is that buffer)."""

    extras: dict[str, np.ndarray]
    buffer_size: int
    n_envs: int
    pos: int
    generator_ready: bool

    def __init__(self, *args, extras: Mapping[str, tuple[int, ...]] | None = None, **kwargs):
        self.extra_shapes = {
            name: tuple(int(d) for d in shape) for name, shape in (extras or {}).items()
        }
        super().__init__(*args, **kwargs)  # calls reset()

    def reset(self) -> None:
        super().reset()  # type: ignore[misc]
        self.extras = {
            name: np.zeros((self.buffer_size, self.n_envs, *shape), np.float32)
            for name, shape in self.extra_shapes.items()
        }

    def add(self, *args, extras: Mapping[str, Any] | None = None, **kwargs) -> None:
        """SB3's ``add`` and one value per extra (each ``(n_envs, *shape)``)."""
        given = dict(extras or {})
        if set(given) != set(self.extra_shapes):
            missing = sorted(set(self.extra_shapes) - set(given))
            unknown = sorted(set(given) - set(self.extra_shapes))
            raise KeyError(
                f"rollout extras: missing {missing}, unknown {unknown} "
                f"(this buffer carries {sorted(self.extra_shapes)})"
            )
        for name, value in given.items():
            self.extras[name][self.pos] = np.asarray(value, np.float32).reshape(
                (self.n_envs, *self.extra_shapes[name])
            )
        super().add(*args, **kwargs)  # type: ignore[misc]

    def get(self, batch_size: int | None = None) -> Generator[HookedSamples, None, None]:
        if not self.generator_ready:  # (steps, envs, *shape) -> (envs * steps, *shape)
            for name, shape in self.extra_shapes.items():
                self.extras[name] = self.extras[name].swapaxes(0, 1).reshape(-1, *shape)
        yield from super().get(batch_size)  # type: ignore[misc]

    def _get_samples(self, batch_inds: np.ndarray, env=None) -> HookedSamples:
        base = super()._get_samples(batch_inds, env)  # type: ignore[misc]
        extras = {name: self.to_torch(v[batch_inds]) for name, v in self.extras.items()}  # type: ignore[attr-defined]
        return HookedSamples(*base, extras)  # type: ignore[call-arg]


class ExtrasRolloutBuffer(_Extras, RolloutBuffer):  # type: ignore[misc]
    """SB3's :class:`RolloutBuffer` with named extras (``extras``: name -> per-sample shape)."""


class ExtrasDictRolloutBuffer(_Extras, DictRolloutBuffer):  # type: ignore[misc]
    """SB3's :class:`DictRolloutBuffer` with named extras."""
