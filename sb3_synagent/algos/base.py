"""Our on-policy base: SB3's ``OnPolicyAlgorithm`` with one rollout, one ``train()`` and hooks.

Rollout hooks: ``rollout_action`` chooses the action executed in each slot (default: a sample
of the policy; DAgger executes its teacher's where its draw says so) and returns per-sample
extras, stored in the rollout buffer under the names ``rollout_extras`` declares
(:mod:`~sb3_synagent.algos.buffers`; the samples' ``extras``). So no algorithm copies SB3's
``collect_rollouts``, which this one follows step for step (same actions for the same seed, a
test), with the time-limit bootstraps of a step in one batched value call. With the scenes
split across processes (``ShardedVecEnv``) and the default ``rollout_action``, the policy
acts in every process (:mod:`~sb3_synagent.algos.sharded_rollout`): the same rollout to
the bit, its forward passes on every core.

Loss hooks: every minibatch's loss is ``w_policy * (policy_loss + ent_coef * entropy_loss) +
w_value * vf_coef * value_loss`` plus whatever ``auxiliary_losses`` returns (DAgger's
imitation loss, the cVAE's KL later), the weights from ``loss_weights`` (default 1 and 1),
and each hook gets the minibatch's action distribution in ``out``. The logs keep SB3's PPO
names and meanings, so a PPO run and a MAPPO run read the same:
``train/policy_gradient_loss``, ``train/value_loss`` (before ``vf_coef``),
``train/entropy_loss`` (minus the mean entropy, before ``ent_coef``), ``train/approx_kl``,
``train/clip_fraction``, ``train/loss`` (the total), and each auxiliary term as
``train/<name>_loss``. MAPPO and the distillation algorithms override hooks, never
``train()`` nor the rollout.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import Distribution
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.type_aliases import Schedule
from stable_baselines3.common.utils import explained_variance, obs_as_tensor

from sb3_synagent.algos.buffers import ExtrasDictRolloutBuffer, ExtrasRolloutBuffer, HookedSamples
from sb3_synagent.algos.forward import policy_latents
from sb3_synagent.algos.sharded_rollout import ShardedRollout, why_not_sharded
from sb3_synagent.policies.protocols import NoisePolicy


@dataclass
class RolloutAction:
    """What a rollout step executes: ``actions`` (before clipping to the action space), the
    policy's ``log_prob`` of those very actions (the PPO ratio's denominator), and one array
    per declared extra, each ``(n_envs, *shape)``."""

    actions: th.Tensor
    log_prob: th.Tensor
    extras: dict[str, np.ndarray] = field(default_factory=dict)


def forward_pass(
    policy: ActorCriticPolicy, obs: Any, noise: dict[str, th.Tensor] | None = None
) -> tuple[Distribution, th.Tensor, dict[str, th.Tensor]]:
    """The action distribution, the values and the policy's own loss terms (name -> scalar
    tensor, e.g. the cVAE's ``"kl"``) in one pass. A
    :class:`~sb3_synagent.policies.protocols.NoisePolicy` (its sampling noise kept in the
    rollout and handed back as ``noise``) answers itself; any other SB3 actor-critic as its
    ``forward`` and ``evaluate_actions`` do, with no terms."""
    if isinstance(policy, NoisePolicy):
        return policy.distribution_and_values(obs, noise)
    dist, values = distribution_and_values(policy, obs)
    return dist, values, {}


def distribution_and_values(policy: ActorCriticPolicy, obs: Any) -> tuple[Distribution, th.Tensor]:
    """The action distribution and values of an SB3 actor-critic policy, computed as its own
    ``forward`` and ``evaluate_actions`` do (one pass, the distribution kept; a policy with
    noise at its deterministic point)."""
    if isinstance(policy, NoisePolicy):
        return policy.distribution_and_values(obs, None)[:2]
    latent_pi, latent_vf = policy_latents(policy, obs)
    return policy._get_action_dist_from_latent(latent_pi), policy.value_net(latent_vf)


class HookedOnPolicy(OnPolicyAlgorithm):
    """:param batch_size: minibatch size; ``n_epochs``: passes over each rollout;
    ``normalize_advantage``: per minibatch, over the samples the surrogate reads;
    ``target_kl``: stop an update early past it; ``rollout_threads``: torch threads while
    collecting rollouts (None: as set). Policy inference on a few observations gains nothing
    from more, and torch's idle threads spin on the cores the scenes' physics threads need
    (``docs/results/throughput.md``); the update keeps every thread."""

    def __init__(
        self,
        policy,
        env,
        learning_rate: float | Schedule = 3e-4,
        n_steps: int = 2048,
        batch_size: int = 64,
        n_epochs: int = 10,
        gamma: float = 0.99,
        gae_lambda: float = 0.95,
        ent_coef: float = 0.0,
        vf_coef: float = 0.5,
        max_grad_norm: float = 0.5,
        normalize_advantage: bool = True,
        target_kl: float | None = None,
        rollout_threads: int | None = 1,
        use_sde: bool = False,
        sde_sample_freq: int = -1,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device="auto",
        _init_setup_model: bool = True,
        **kwargs: Any,
    ):
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            n_steps=n_steps,
            gamma=gamma,
            gae_lambda=gae_lambda,
            ent_coef=ent_coef,
            vf_coef=vf_coef,
            max_grad_norm=max_grad_norm,
            use_sde=use_sde,
            sde_sample_freq=sde_sample_freq,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            device=device,
            seed=seed,
            _init_setup_model=False,
            supported_action_spaces=(spaces.Box, spaces.Discrete),
            **kwargs,
        )
        if normalize_advantage and batch_size < 2:
            raise ValueError("batch_size must be at least 2 to normalise advantages")
        self.batch_size = batch_size
        self.n_epochs = n_epochs
        self.normalize_advantage = normalize_advantage
        self.target_kl = target_kl
        if rollout_threads is not None and rollout_threads < 1:
            raise ValueError(f"rollout_threads must be at least 1 or None, got {rollout_threads}")
        self.rollout_threads = rollout_threads
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        extras = self.rollout_extras()
        if self.rollout_buffer_class is None:
            dict_obs = isinstance(self.observation_space, spaces.Dict)
            self.rollout_buffer_class = ExtrasDictRolloutBuffer if dict_obs else ExtrasRolloutBuffer
        if issubclass(self.rollout_buffer_class, (ExtrasRolloutBuffer, ExtrasDictRolloutBuffer)):
            self.rollout_buffer_kwargs = {**self.rollout_buffer_kwargs, "extras": extras}
        elif extras:
            raise TypeError(
                f"{type(self).__name__} stores rollout extras {sorted(extras)}: its "
                f"rollout_buffer_class must be an extras buffer, not "
                f"{self.rollout_buffer_class.__name__}"
            )
        super()._setup_model()
        noise = self.policy_noise_shapes()
        if noise:  # the policy is built after the buffer: rebuild it with the noise extras
            if not issubclass(
                self.rollout_buffer_class, (ExtrasRolloutBuffer, ExtrasDictRolloutBuffer)
            ):
                raise TypeError(
                    f"{type(self.policy).__name__} keeps its sampling noise {sorted(noise)} "
                    "in the rollout buffer: the rollout_buffer_class must be an extras buffer"
                )
            clash = sorted(set(noise) & set(extras))
            if clash:
                raise ValueError(f"rollout extras {clash} named by the policy and the algorithm")
            self.rollout_buffer_kwargs = {
                **self.rollout_buffer_kwargs,
                "extras": {**extras, **noise},
            }
            self.rollout_buffer = self.rollout_buffer_class(
                self.n_steps,
                self.observation_space,  # type: ignore[arg-type]
                self.action_space,
                device=self.device,
                gamma=self.gamma,
                gae_lambda=self.gae_lambda,
                n_envs=self.n_envs,
                **self.rollout_buffer_kwargs,
            )

    def policy_noise_shapes(self) -> dict[str, tuple[int, ...]]:
        """The per-sample sampling noise the policy keeps in the rollout buffer (a
        :class:`~sb3_synagent.policies.protocols.NoisePolicy`'s ``noise_shapes()``; none for
        SB3's policies)."""
        policy = getattr(self, "policy", None)
        return dict(policy.noise_shapes()) if isinstance(policy, NoisePolicy) else {}

    def policy_term_weight(self, name: str) -> float:
        """The weight of the policy's own loss term ``name`` now (its
        ``loss_term_weight(name, timesteps)``: the cVAE's KL schedule; an unknown name is an
        error)."""
        assert isinstance(self.policy, NoisePolicy), "only a NoisePolicy has loss terms"
        return float(self.policy.loss_term_weight(name, self.num_timesteps))

    # -- rollout hooks ---------------------------------------------------------------------
    def rollout_extras(self) -> dict[str, tuple[int, ...]]:
        """Names and per-sample shapes of the extras ``rollout_action`` returns (default:
        none). Called once, when the model is set up."""
        return {}

    def rollout_action(self, obs: Any, distribution: Distribution) -> RolloutAction:
        """The actions to execute for the policy's ``distribution`` on ``obs`` (tensors of the
        whole VecEnv; default: a sample, as SB3's PPO)."""
        actions = distribution.get_actions(deterministic=False)
        return RolloutAction(actions, distribution.log_prob(actions))

    # -- the one rollout -------------------------------------------------------------------
    def collect_rollouts(self, env, callback, rollout_buffer, n_rollout_steps) -> bool:
        if self.rollout_threads is None:
            return self._collect(env, callback, rollout_buffer, n_rollout_steps)
        before = th.get_num_threads()
        th.set_num_threads(min(self.rollout_threads, before))
        try:
            return self._collect(env, callback, rollout_buffer, n_rollout_steps)
        finally:
            th.set_num_threads(before)

    def _collect(self, env, callback, rollout_buffer, n_rollout_steps) -> bool:
        """SB3's ``OnPolicyAlgorithm.collect_rollouts`` with :meth:`rollout_action` choosing
        the executed actions (the callbacks see SB3's local names)."""
        assert self._last_obs is not None, "No previous observation was provided"
        self.policy.set_training_mode(False)
        n_steps = 0
        rollout_buffer.reset()
        if self.use_sde:
            self.policy.reset_noise(env.num_envs)
        callback.on_rollout_start()
        keeps_extras = isinstance(rollout_buffer, (ExtrasRolloutBuffer, ExtrasDictRolloutBuffer))
        sampling_noise = bool(self.policy_noise_shapes())
        sharded = self._sharded_rollout(env)
        while n_steps < n_rollout_steps:
            if self.use_sde and self.sde_sample_freq > 0 and n_steps % self.sde_sample_freq == 0:
                self.policy.reset_noise(env.num_envs)
            extras: dict[str, np.ndarray] = {}
            if sharded is not None:  # the policy acts in every shard (the same sample)
                actions, clipped_actions, values, log_probs, step = sharded.step(self._last_obs)  # type: ignore[arg-type]
                new_obs, rewards, dones, infos = step
            else:
                with th.no_grad():
                    obs_tensor = obs_as_tensor(self._last_obs, self.device)  # type: ignore[arg-type]
                    policy: Any = self.policy
                    noise = policy.sample_noise(env.num_envs) if sampling_noise else None
                    distribution, values, _ = forward_pass(self.policy, obs_tensor, noise)
                    chosen = self.rollout_action(obs_tensor, distribution)
                    if noise is not None:
                        chosen.extras.update({k: v.cpu().numpy() for k, v in noise.items()})
                extras = chosen.extras
                shape = (-1, *(self.action_space.shape or ()))
                actions = chosen.actions.reshape(shape).cpu().numpy()
                log_probs = chosen.log_prob
                clipped_actions = actions
                if isinstance(self.action_space, spaces.Box):
                    if self.policy.squash_output:
                        clipped_actions = self.policy.unscale_action(clipped_actions)
                    else:
                        clipped_actions = np.clip(
                            actions, self.action_space.low, self.action_space.high
                        )
                new_obs, rewards, dones, infos = env.step(clipped_actions)
            self.num_timesteps += env.num_envs
            callback.update_locals(locals())
            if not callback.on_step():
                return False
            self._update_info_buffer(infos, dones)
            n_steps += 1
            if isinstance(self.action_space, spaces.Discrete):
                actions = actions.reshape(-1, 1)
            self._bootstrap_time_limits(rewards, dones, infos)
            extra = {"extras": extras} if keeps_extras else {}
            rollout_buffer.add(
                self._last_obs,  # type: ignore[arg-type]
                actions,
                rewards,
                self._last_episode_starts,  # type: ignore[arg-type]
                values,
                log_probs,
                **extra,
            )
            self._last_obs = new_obs  # type: ignore[assignment]
            self._last_episode_starts = dones
        with th.no_grad():
            values = self.policy.predict_values(obs_as_tensor(new_obs, self.device))  # type: ignore[arg-type]
        rollout_buffer.compute_returns_and_advantage(last_values=values, dones=dones)
        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_sharded"]  # it holds the VecEnv's workers

    def _sharded_rollout(self, env) -> ShardedRollout | None:
        """The policy acting in ``env``'s shards for this rollout where that gives the same
        sample (:mod:`~sb3_synagent.algos.sharded_rollout`), else None (the plain loop)."""
        if why_not_sharded(self, env) is not None:
            return None
        sharded = getattr(self, "_sharded", None)
        if sharded is None or sharded.env is not env:
            sharded = self._sharded = ShardedRollout(self, env)
        sharded.start(self.policy)
        return sharded

    def _bootstrap_time_limits(self, rewards: np.ndarray, dones, infos) -> None:
        """Add ``gamma * V(terminal observation)`` to the reward of every slot cut by a time
        limit (SB3's rule), all such slots of the step in one value call."""
        cut = [
            i
            for i, done in enumerate(dones)
            if done
            and infos[i].get("terminal_observation") is not None
            and infos[i].get("TimeLimit.truncated", False)
        ]
        if not cut:
            return
        terminal = [infos[i]["terminal_observation"] for i in cut]
        if isinstance(terminal[0], dict):
            batch: Any = {k: np.stack([t[k] for t in terminal]) for k in terminal[0]}
        else:
            batch = np.stack(terminal)
        obs_tensor, _ = self.policy.obs_to_tensor(batch)
        with th.no_grad():
            value = self.policy.predict_values(obs_tensor).flatten().cpu().numpy()  # type: ignore[arg-type]
        rewards[cut] += self.gamma * value

    # -- loss hooks ------------------------------------------------------------------------
    def policy_loss(
        self,
        batch: HookedSamples,
        advantages: th.Tensor,
        out: dict[str, Any],
        logs: dict[str, list],
    ) -> th.Tensor:
        """The policy surrogate to minimise (default: the plain policy gradient). ``out``:
        ``values``, ``log_prob``, ``entropy``, ``distribution`` of the minibatch and ``mask``
        (:meth:`surrogate_mask`'s, the samples the surrogate reads; None: all)."""
        mask = out.get("mask")
        if mask is not None:
            return -(advantages[mask] * out["log_prob"][mask]).sum() / max(int(mask.sum()), 1)
        return -(advantages * out["log_prob"]).mean()

    def surrogate_mask(self, batch: HookedSamples) -> th.Tensor | None:
        """The samples the policy surrogate reads (its advantage statistics and the logged KL
        too), as a bool tensor; None: all (default; DAgger leaves out those its teachers
        executed)."""
        return None

    def normalised_advantages(self, advantages: th.Tensor, mask: th.Tensor | None) -> th.Tensor:
        """The minibatch's advantages standardised (with ``normalize_advantage``) by the mean
        and std of the samples that enter the surrogate (``mask``; None: all), so the
        surrogate's samples are centred on themselves, not on a mixture with samples it
        never reads."""
        if not self.normalize_advantage:
            return advantages
        read = advantages if mask is None else advantages[mask]
        if len(read) < 2:
            return advantages
        return (advantages - read.mean()) / (read.std() + 1e-8)

    def value_loss(
        self, batch: HookedSamples, values: th.Tensor, logs: dict[str, list]
    ) -> th.Tensor:
        """The critic's loss (default: mean squared error to the GAE returns)."""
        return th.nn.functional.mse_loss(batch.returns, values)

    def auxiliary_losses(
        self, batch: HookedSamples, out: dict[str, Any], logs: dict[str, list]
    ) -> dict[str, th.Tensor]:
        """Extra weighted terms by name (default: none); ``out`` as for :meth:`policy_loss`."""
        return {}

    def loss_weights(self) -> tuple[float, float]:
        """This update's weights of the PPO actor terms (surrogate and entropy) and of the
        critic's loss (default 1, 1; DAgger's schedules move them)."""
        return 1.0, 1.0

    def begin_update(self) -> None:
        """Called at the start of every ``train()`` (schedules: clip ranges and the like)."""

    def checkpoint_state(self) -> dict[str, Any]:
        """Counters a resumed run needs beyond the weights and steps (JSON values; saved in
        a checkpoint's ``state.json``; default: none)."""
        return {}

    def restore_checkpoint_state(self, state: dict[str, Any]) -> None:
        """Put back what :meth:`checkpoint_state` saved."""

    # -- the one training loop -------------------------------------------------------------
    def train(self) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        self.begin_update()
        w_policy, w_value = self.loss_weights()
        noise = self.policy_noise_shapes()
        logs: dict[str, list] = {}
        continue_training = True
        for _ in range(self.n_epochs):
            kls = []
            for samples in self.rollout_buffer.get(self.batch_size):
                batch = cast(HookedSamples, samples)  # plain buffers: no extras
                actions = batch.actions
                if isinstance(self.action_space, spaces.Discrete):
                    actions = actions.long().flatten()
                distribution, values, terms = forward_pass(
                    self.policy, batch.observations, batch.extras if noise else None
                )
                values = values.flatten()
                log_prob = distribution.log_prob(actions)
                entropy = distribution.entropy()
                mask = self.surrogate_mask(batch)
                advantages = self.normalised_advantages(batch.advantages, mask)
                out = {
                    "values": values,
                    "log_prob": log_prob,
                    "entropy": entropy,
                    "distribution": distribution,
                    "mask": mask,
                }
                ent = -th.mean(-log_prob) if entropy is None else -th.mean(entropy)
                pg = self.policy_loss(batch, advantages, out, logs)
                vl = self.value_loss(batch, values, logs)
                aux = self.auxiliary_losses(batch, out, logs)
                # a term of weight 0 is left out, not multiplied: 0 * inf (a surrogate on
                # samples far off the policy) would make the loss NaN
                loss = th.zeros((), device=values.device)
                if w_policy:
                    loss = loss + w_policy * (pg + self.ent_coef * ent)
                if w_value:
                    loss = loss + w_value * self.vf_coef * vl
                for term in aux.values():
                    loss = loss + term
                for name, term in terms.items():  # the policy's own (the cVAE's KL)
                    weight = self.policy_term_weight(name)
                    loss = loss + weight * term
                    logs.setdefault(name, []).append(float(term.detach()))
                    logs.setdefault(f"{name}_weight", []).append(weight)
                named = {
                    "policy_gradient_loss": pg,
                    "value_loss": vl,
                    "entropy_loss": ent,
                    "loss": loss,
                    **{f"{k}_loss": v for k, v in aux.items()},
                }
                for name, term in named.items():
                    logs.setdefault(name, []).append(float(term.detach()))
                with th.no_grad():
                    log_ratio = log_prob - batch.old_log_prob
                    if mask is not None:  # the KL of the samples the surrogate reads
                        log_ratio = log_ratio[mask] if bool(mask.any()) else log_ratio[:0]
                    kl = (th.exp(log_ratio) - 1) - log_ratio
                    kls.append(float(kl.mean()) if len(kl) else 0.0)
                if self.target_kl is not None and kls[-1] > 1.5 * self.target_kl:
                    continue_training = False
                    break
                if not loss.requires_grad:  # every weight 0 this update: nothing to learn
                    continue
                self.policy.optimizer.zero_grad()
                loss.backward()
                th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                self.policy.optimizer.step()
            logs.setdefault("approx_kl", []).extend(kls)
            self._n_updates += 1
            if not continue_training:
                break
        for name, logged in logs.items():
            if logged:
                self.logger.record(f"train/{name}", float(np.mean(logged)))
        self.logger.record(
            "train/explained_variance",
            float(
                explained_variance(
                    self.rollout_buffer.values.flatten(), self.rollout_buffer.returns.flatten()
                )
            ),
        )
        if hasattr(self.policy, "log_std"):
            self.logger.record("train/std", th.exp(self.policy.log_std).mean().item())
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
