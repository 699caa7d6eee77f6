"""Start one policy from another's weights (Stage I: the solo actor into the two-agent one).

The solo policy (SB3's ``MlpPolicy``) and :class:`~sb3_synagent.policies.CentralValuePolicy`
name their layers alike (``mlp_extractor.policy_net``, ``action_net``, ``log_std``, and the
critic's ``mlp_extractor.value_net``, ``value_net``). A layer whose input is wider in the target
(the one-hot agent id after the observation, or the global state for a ``critic_obs="global"``
critic) takes the source's weights in its leading columns and zeros in the others, so the
target computes exactly what the source did on the shared inputs.
"""

from __future__ import annotations

import torch
from torch import nn

ACTOR = ("mlp_extractor.policy_net.", "action_net.", "log_std")
CRITIC = ("mlp_extractor.value_net.", "value_net.")


def transfer_weights(
    source: dict[str, torch.Tensor], target: nn.Module, prefixes: tuple[str, ...] = ACTOR + CRITIC
) -> list[str]:
    """Copy ``source``'s tensors whose names start with ``prefixes`` into ``target``; returns
    the names copied. A name missing on either side, or a shape that neither matches nor only
    widens the input columns, is an error naming the layer."""
    own = target.state_dict()
    copied = []
    for name, value in source.items():
        if not name.startswith(prefixes):
            continue
        if name not in own:
            raise KeyError(
                f"target policy has no layer '{name}' (source and target must share "
                "their network layout: same net_arch)"
            )
        dest = own[name]
        if dest.shape == value.shape:
            own[name] = value.clone()
        elif (
            dest.ndim == 2
            and value.ndim == 2
            and dest.shape[0] == value.shape[0]
            and dest.shape[1] > value.shape[1]
        ):
            wide = torch.zeros_like(dest)
            wide[:, : value.shape[1]] = value
            own[name] = wide
        else:
            raise ValueError(
                f"layer '{name}': source shape {tuple(value.shape)} does not fit "
                f"target shape {tuple(dest.shape)}"
            )
        copied.append(name)
    missing = [n for n in own if n.startswith(prefixes) and n not in copied]
    if missing:
        raise KeyError(f"source policy has no layer '{missing[0]}'")
    target.load_state_dict(own)
    return copied
