"""Re-express a policy for new observation statistics without changing what it computes.

``VecNormalize`` feeds the policy ``clip((x - m) / s)`` with ``s = sqrt(var + epsilon)``. A policy
trained on one kind of scene and continued on another (the Stage II base model on two-person
scenes) meets inputs whose statistics differ from those it was normalised with; re-fitting
``m, s`` to the new scenes alone would change its inputs and so its actions. Folding the change
into the first layer that reads the observation keeps the function: with
``x_old = (s_new / s_old) x_new + (m_new - m_old) / s_old``, the layer ``W x_old + b`` equals
``(W diag(s_new / s_old)) x_new + (b + W (m_new - m_old) / s_old)`` (exact wherever neither
normalised value is clipped).
"""

from __future__ import annotations

import numpy as np
import torch as th
from torch import nn

from sb3_synagent.policies.central_value import KeysExtractor


def _first_linear(mlp: nn.Module, head: nn.Module) -> nn.Linear:
    for layer in mlp.modules():
        if isinstance(layer, nn.Linear):
            return layer
    if not isinstance(head, nn.Linear):
        raise TypeError(f"no linear layer reads the features ({type(head).__name__} head)")
    return head


def reading_layers(policy: nn.Module, key: str) -> list[tuple[nn.Linear, int]]:
    """The linear layers that read observation ``key``, each with the first column of its
    input where ``key``'s values sit: the actor's and the critic's first layers of a policy whose
    inputs are :class:`~sb3_synagent.policies.central_value.KeysExtractor` concatenations
    (:class:`~sb3_synagent.policies.CentralValuePolicy`)."""
    paths = (
        ("pi_features_extractor", "policy_net", "action_net"),
        ("vf_features_extractor", "value_net", "value_net"),
    )
    found = []
    for extractor_name, mlp_name, head_name in paths:
        extractor = getattr(policy, extractor_name, None)
        if not isinstance(extractor, KeysExtractor):
            raise TypeError(
                f"{type(policy).__name__}: re-normalising needs inputs concatenated by "
                "KeysExtractor (CentralValuePolicy); this policy's are "
                f"{type(extractor).__name__}"
            )
        if key not in extractor.keys:
            continue
        spaces = extractor._observation_space.spaces  # type: ignore[attr-defined]
        start = 0
        for k in extractor.keys[: extractor.keys.index(key)]:
            start += int(np.prod(spaces[k].shape))
        mlp = getattr(policy.mlp_extractor, mlp_name)
        found.append((_first_linear(mlp, getattr(policy, head_name)), start))
    return found


def fold_normalisation(
    policy: nn.Module,
    key: str,
    old: tuple[np.ndarray, np.ndarray],
    new: tuple[np.ndarray, np.ndarray],
    epsilon: float = 1e-8,
) -> int:
    """Change ``policy`` in place so that on observations normalised with ``new = (mean, var)``
    it computes what it did with ``old``; returns the number of layers changed. ``epsilon`` is
    ``VecNormalize``'s."""
    (m_old, v_old), (m_new, v_new) = old, new
    s_old = np.sqrt(np.asarray(v_old, np.float64) + epsilon)
    scale = np.sqrt(np.asarray(v_new, np.float64) + epsilon) / s_old
    shift = (np.asarray(m_new, np.float64) - np.asarray(m_old, np.float64)) / s_old
    layers = reading_layers(policy, key)
    with th.no_grad():
        for layer, start in layers:
            cols = slice(start, start + scale.shape[0])
            w = layer.weight[:, cols].double()
            if layer.bias is None:
                raise ValueError("a layer without bias cannot take the mean's change")
            layer.bias.add_((w @ th.as_tensor(shift)).to(layer.bias.dtype))
            layer.weight[:, cols] = (w * th.as_tensor(scale)).to(layer.weight.dtype)
    return len(layers)
