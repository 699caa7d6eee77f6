"""K cooperative scenes batched on MuJoCo Warp: ``backend: "warp"``'s episodes, on the device.

:class:`WarpScenes` runs the episodes of K copies of one
:class:`~sb3_synagent.envs.coop_env.CoopManipulationEnv` (its configuration, clips and
reference library: the *template*) in one :class:`~sb3_synagent.sim.warp_batch.WarpWorlds`:

- a reference bank on the device: every clip's reference arrays padded to the longest and
  stacked ``(C, T, ...)``, with the simulator state (``qpos``, ``qvel``) of every reference
  frame, made by the template's own ``set_reference_state`` (so a reset here puts a world in
  the state the CPU scene resets to);
- per-world clip and frame indices, step counts and hand-mismatch counters; worlds reset by
  mask (a clip drawn from the pool, a start drawn as the CPU scene draws it);
- each step: the actions' PD targets, the physics, then the state read, contact forces from
  MuJoCo Warp's contact list, the interaction graph, the observation groups, rewards and
  terminations as batched torch (:mod:`~sb3_synagent.envs.terms.batched`).

One object asset per batch: the template's clips must share one scene (one object, one set of
agent shapes); clips of another are refused, naming them (several objects need one batch
each, not yet made). The goal task (the CooHOI-style baseline) is not batched yet.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch as th

from sb3_synagent.envs.coop_env import _INFO_KEYS, _RULES, CoopManipulationEnv
from sb3_synagent.envs.library import check_clip_pool
from sb3_synagent.envs.terms import batched
from sb3_synagent.motion.contacts import CONTACT_NEAR
from sb3_synagent.sim.scene import Scene
from sb3_synagent.sim.warp_batch import WarpWorlds
from sb3_synagent.sim.warp_state import BatchedStateReader

REF_FIELDS = (
    "body_pos",
    "body_quat",
    "body_linvel",
    "body_angvel",
    "joint_angles",
    "contact",
    "object_pos",
    "object_quat",
    "object_linvel",
    "object_angvel",
    "ig",
    "body_mat",
    "object_mat",
)


@dataclass
class BatchStep:
    """One step of K scenes (torch, on the device): observations ``(K, N, D)``, the teacher
    and condition groups (or None), rewards ``(K, N)``, the termination code ``(K,)`` (the
    index into ``_RULES``, 5: unstable), success and truncation ``(K,)`` and the reward
    factors ``(K, N, F)`` named by ``factor_names``."""

    obs: th.Tensor
    teacher: th.Tensor | None
    condition: th.Tensor | None
    rewards: th.Tensor
    code: th.Tensor
    success: th.Tensor
    truncated: th.Tensor
    factors: th.Tensor
    factor_names: tuple[str, ...]

    @property
    def done(self) -> th.Tensor:
        return (self.code != 0) | self.success | self.truncated


class ReferenceBank:
    """Every clip's reference, padded to the longest and stacked on ``device``."""

    def __init__(self, env: CoopManipulationEnv, clips: list[str], device: str):
        refs, qpos, qvel = [], [], []
        scene: Scene | None = None
        for name in clips:
            env._load(name)
            if scene is None:
                scene = env.scene
            elif env.scene is not scene:
                raise ValueError(
                    f"clip '{name}' needs another scene (object '{env.object_name}' or other "
                    "agent shapes) than the first clip's: one object asset per warp batch; "
                    "give clips of one object"
                )
            ref = env.ref
            q, v = [], []
            for t in range(ref.n_steps):
                env.scene.reset()
                env.set_reference_state(t)
                q.append(env.scene.data.qpos.copy())
                v.append(env.scene.data.qvel.copy())
            refs.append(ref)
            qpos.append(np.array(q))
            qvel.append(np.array(v))
        if scene is None:
            raise ValueError("a warp batch needs at least one clip")
        self.scene: Scene = scene
        self.clips = list(clips)
        self.lengths = th.as_tensor([r.n_steps for r in refs], device=device)
        longest = max(r.n_steps for r in refs)

        def pad(arrays: list[np.ndarray]) -> th.Tensor:
            rows = [np.concatenate([a, np.repeat(a[-1:], longest - len(a), 0)]) for a in arrays]
            out = np.stack(rows)
            dtype = th.float32 if out.dtype.kind == "f" else th.long
            return th.as_tensor(out, dtype=dtype, device=device)

        self.arrays = {f: pad([getattr(r, f) for r in refs]) for f in REF_FIELDS}
        self.qpos, self.qvel = pad(qpos), pad(qvel)

    def at(self, clip: th.Tensor, t: th.Tensor) -> dict[str, th.Tensor]:
        """Every field at frame ``t`` of ``clip`` (both ``(K,)``): ``(K, ...)``."""
        return {f: a[clip, t] for f, a in self.arrays.items()}


class WarpScenes:
    """:param template: the CPU scene whose configuration and clips are batched
    :param n_worlds: K
    :param device: ``cpu``, ``cuda`` or ``cuda:N``
    :param seed: the seed of the clip and start draws"""

    def __init__(
        self, template: CoopManipulationEnv, n_worlds: int, device: str = "cpu", seed: int = 0
    ):
        c = template.config
        if c.task == "goal" or template.reward_task == "goal" or template._uses_goal:
            raise ValueError("the goal task is not batched on warp yet: use backend 'mujoco'")
        if c.command_paths is not None:
            raise ValueError("command_paths are not batched on warp yet: use backend 'mujoco'")
        self.env, self.config, self.n_worlds = template, c, n_worlds
        self.bank = ReferenceBank(template, list(template.library.clip_names), device)
        self.pool = th.arange(len(self.bank.clips), device=device)
        template._load(self.bank.clips[0])
        self.worlds = WarpWorlds(self.bank.scene, n_worlds, device)
        self.reader = BatchedStateReader(self.worlds)
        self.device = self.worlds.tensor("qpos").device
        dev = self.device
        scene = self.bank.scene
        self.ctrl_index = th.as_tensor(scene.ctrl_index, device=dev)
        self.ctrl_low = th.as_tensor(scene.ctrl_low, dtype=th.float32, device=dev)
        self.ctrl_high = th.as_tensor(scene.ctrl_high, dtype=th.float32, device=dev)
        space = template._action_space
        self.act_low = th.as_tensor(space.low, dtype=th.float32, device=dev)
        self.act_high = th.as_tensor(space.high, dtype=th.float32, device=dev)
        self.hands = th.as_tensor(template._hands, device=dev)
        self.surface = th.as_tensor(scene.object.surface_points, dtype=th.float32, device=dev)
        self.lambdas = th.as_tensor(template._lambdas, dtype=th.float32, device=dev)
        self._contact_tables(scene)
        self.n_agents = c.n_agents
        self.n_bodies = len(scene.agents[0].body_ids)
        self.reward_task = template.reward_task
        self.generator = th.Generator(device="cpu").manual_seed(seed)
        k, n = n_worlds, c.n_agents
        self.clip = th.zeros(k, dtype=th.long, device=dev)
        self.t = th.zeros(k, dtype=th.long, device=dev)
        self.steps = th.zeros(k, dtype=th.long, device=dev)
        self.mismatch = th.zeros((k, n), dtype=th.long, device=dev)
        self.last_obs: th.Tensor | None = None
        self._now: dict[str, th.Tensor] = {}

    def _contact_tables(self, scene) -> None:
        dev = self.device
        self.is_object_geom = th.as_tensor(scene.is_object_geom, device=dev)
        self.geom_agent = th.as_tensor(scene.geom_agent, device=dev)
        self.geom_agent_body = th.as_tensor(scene.geom_agent_body, device=dev)
        import mujoco

        self.pyramidal = scene.model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL

    # -- clips and resets ------------------------------------------------------------------
    def set_clips(self, names: list[str]) -> None:
        """Later resets draw from ``names`` only (a subset of the template's clips)."""
        names = check_clip_pool(names, self.bank.clips, "this batch")
        self.pool = th.as_tensor([self.bank.clips.index(n) for n in names], device=self.device)

    def draw(self, n: int) -> tuple[th.Tensor, th.Tensor]:
        """``n`` clips from the pool and start frames as the CPU scene draws them: frame 0
        with ``start_at_zero_prob`` (or without ``random_start``), else uniform over the
        frames that leave ``min_remaining_steps``."""
        g, c = self.generator, self.config
        clip = self.pool[th.randint(len(self.pool), (n,), generator=g).to(self.device)]
        last = (self.bank.lengths[clip] - 1 - c.min_remaining_steps).clamp_min(0)
        start = (th.rand(n, generator=g).to(self.device) * (last + 1).float()).long()
        start = th.minimum(start, last)
        if c.random_start:
            zero = th.rand(n, generator=g).to(self.device) < c.start_at_zero_prob
            start = th.where(zero, th.zeros_like(start), start)
        else:
            start = th.zeros_like(start)
        return clip, start

    def reset(self, mask: th.Tensor | None = None, clip=None, start=None) -> None:
        """Reset the worlds of ``mask`` (all where None) to a reference state (drawn, or the
        given ``clip`` / ``start`` indices for them); :meth:`observe` then reads them."""
        mask = th.ones(self.n_worlds, dtype=th.bool, device=self.device) if mask is None else mask
        idx = th.nonzero(mask).flatten()
        if idx.numel():
            drawn = self.draw(idx.numel())
            clip = drawn[0] if clip is None else th.as_tensor(clip, device=self.device)
            start = drawn[1] if start is None else th.as_tensor(start, device=self.device)
            self.clip[idx], self.t[idx] = clip, start
            self.steps[idx] = 0
            self.mismatch[idx] = 0
            self.worlds.set_state(
                idx.cpu(), self.bank.qpos[clip, start], self.bank.qvel[clip, start]
            )

    # -- the terms -------------------------------------------------------------------------
    def contact_forces(self) -> th.Tensor:
        """``(K, N, B)`` normal force the object exerts on each agent body (from MuJoCo
        Warp's contact list and constraint forces)."""
        w = self.worlds
        k, n, b = self.n_worlds, self.n_agents, self.n_bodies
        geom = self.wp_contact("geom").long()
        world = self.wp_contact("worldid").long()
        adr = self.wp_contact("efc_address").long()
        dim = self.wp_contact("dim").long()
        valid = th.arange(geom.shape[0], device=self.device) < w.wp.to_torch(w.data.nacon)[0]
        g1, g2 = geom[:, 0], geom[:, 1]
        obj1, obj2 = self.is_object_geom[g1], self.is_object_geom[g2]
        other = th.where(obj1, g2, g1)
        agent, body = self.geom_agent[other], self.geom_agent_body[other]
        hit = valid & (obj1 | obj2) & (agent >= 0) & (adr[:, 0] >= 0)
        force = w.wp.to_torch(w.data.efc.force)  # (K, njmax)
        wsafe = world.clamp(0, k - 1)
        if self.pyramidal:
            rows = th.arange(adr.shape[1], device=self.device)
            edges = rows[None] < (2 * (dim - 1))[:, None]
            f = (force[wsafe[:, None], adr.clamp_min(0)] * edges).sum(-1)
        else:
            f = force[wsafe, adr[:, 0].clamp_min(0)]
        out = th.zeros(k * n * b, dtype=force.dtype, device=self.device)
        flat = (wsafe * n + agent.clamp_min(0)) * b + body.clamp_min(0)
        out.index_add_(0, flat[hit], f[hit].abs())
        return out.reshape(k, n, b)

    def wp_contact(self, name: str) -> th.Tensor:
        w = self.worlds
        return w.wp.to_torch(getattr(w.data.contact, name))

    def context(self, state) -> tuple[dict[str, th.Tensor], th.Tensor, th.Tensor]:
        """The observation context of the current state (reference at ``t``, ``t + 1`` and the
        trajectory ahead), contact indicators ``(K, N, B)`` and forces ``(K, N, B)``."""
        c, bank = self.config, self.bank
        ig, ig_dist = batched.gaps(state.body_pos, state.object_pos, state.object_mat, self.surface)
        forces = self.contact_forces()
        touch = forces > c.contact_force
        if c.contact_mode == "force_or_near":
            touch = touch | (ig_dist < CONTACT_NEAR)
        contact = touch.to(th.float32)
        last = bank.lengths[self.clip] - 1
        nxt = th.minimum(self.t + 1, last)
        now, ahead = bank.at(self.clip, self.t), bank.at(self.clip, nxt)
        self._now = now  # the reference at t: rewards and terminations of this state read it
        steps = th.arange(1, c.trajectory_horizon + 1, device=self.device) * c.trajectory_stride
        horizon = th.minimum(self.t[:, None] + steps[None], last[:, None])
        ctx = {
            "body_pos": state.body_pos,
            "body_quat": state.body_quat,
            "body_linvel": state.body_linvel,
            "body_angvel": state.body_angvel,
            "contact": contact,
            "object_pos": state.object_pos,
            "object_quat": state.object_quat,
            "object_linvel": state.object_linvel,
            "object_angvel": state.object_angvel,
            "ig": ig,
            "ref_body_pos": now["body_pos"],
            "ref_object_pos": now["object_pos"],
            "ref_ig": now["ig"],
            "next_body_pos": ahead["body_pos"],
            "next_body_quat": ahead["body_quat"],
            "next_object_pos": ahead["object_pos"],
            "next_object_quat": ahead["object_quat"],
            "next_ig": ahead["ig"],
            "traj": bank.arrays["object_pos"][self.clip[:, None], horizon],
            "body_mat": state.body_mat,
            "object_mat": state.object_mat,
            "next_body_mat": ahead["body_mat"],
            "next_object_mat": ahead["object_mat"],
        }
        return ctx, contact, forces

    def observe(self):
        """Observation groups of the current state: ``(obs, teacher, condition, ctx, contact,
        forces, state)``."""
        env = self.env
        state = self.reader.read()
        ctx, contact, forces = self.context(state)
        obs = batched.compose(ctx, env.obs_names)
        teacher = batched.compose(ctx, env.teacher_obs_names) if env.teacher_obs_names else None
        condition = batched.compose(ctx, env.condition_names) if env.condition_names else None
        self.last_obs = obs
        return obs, teacher, condition, ctx, contact, forces, state

    def rewards(self, ctx, contact, forces, state) -> tuple[th.Tensor, th.Tensor, tuple]:
        """Rewards ``(K, N)`` of the reward task and its factors ``(K, N, F)`` with names, of
        the state :meth:`observe` read last (its reference at ``t``)."""
        c, n = self.config, self.n_agents
        now = self._now
        if self.reward_task == "trajectory":
            dist = th.linalg.vector_norm(state.object_pos - now["object_pos"], dim=-1)
            f = th.exp(-c.reward.trajectory * dist)[:, None].expand(-1, n)
            factors = th.stack((f, dist[:, None].expand(-1, n)), -1)
            return f, factors, ("reward/trajectory", "dev/object_dist")
        w = c.reward
        weights = {
            "lam": self.lambdas,
            "near_object": w.near_object,
            "contact": w.contact,
            "joint_vel": w.joint_vel,
            "force": w.force,
        }
        table = batched.imitation_reward(
            ctx, now, now["contact"], contact, state.joint_vel, forces, weights
        )
        return table[..., 0] * table[..., 1] * table[..., 2], table, _INFO_KEYS

    def terminations(self, ctx, contact, state) -> th.Tensor:
        c = self.config
        rule = c.termination
        now = self._now
        code, self.mismatch = batched.first_termination(
            state.body_pos[..., 0, 2],
            rule.root_height,
            state.object_pos,
            now["object_pos"],
            rule.object_error,
            state.body_pos,
            now["body_pos"],
            rule.body_error,
            now["contact"][:, :, self.hands],
            contact[:, :, self.hands],
            self.mismatch,
            rule.hand_mismatch_frames,
            c.task == "imitation",
        )
        return code

    # -- stepping --------------------------------------------------------------------------
    def pd_targets(self, actions: th.Tensor) -> th.Tensor:
        """``(K, N, J)`` radians of ``actions`` ``(K, N, A)`` (clipped to the action space)."""
        c = self.config
        act = th.clamp(actions.to(self.device, th.float32), self.act_low, self.act_high)
        if c.action_mode == "residual":
            nxt = th.minimum(self.t + 1, self.bank.lengths[self.clip] - 1)
            offset = self.bank.arrays["joint_angles"][self.clip, nxt]
            radians = th.full_like(self.ctrl_low, c.residual_scale)
        else:
            half = 0.5 * (self.ctrl_high - self.ctrl_low)
            offset = (self.ctrl_low + half).expand_as(act)
            radians = half if c.absolute_scale is None else th.full_like(half, c.absolute_scale)
        return th.clamp(offset + radians * act, self.ctrl_low, self.ctrl_high)

    def step(self, actions: th.Tensor) -> BatchStep:
        """Every world one control step; the worlds that end are not reset here."""
        c = self.config
        ctrl = self.worlds.tensor("ctrl")
        ctrl[:, self.ctrl_index] = self.pd_targets(actions).reshape(self.n_worlds, -1)
        self.worlds.step(c.substeps)
        unstable = self.worlds.unstable()
        self.t = th.minimum(self.t + 1, self.bank.lengths[self.clip] - 1)
        self.steps = self.steps + 1
        obs, teacher, condition, ctx, contact, forces, state = self.observe()
        rewards, factors, names = self.rewards(ctx, contact, forces, state)
        code = self.terminations(ctx, contact, state)
        code = th.where(unstable, len(_RULES), code)
        rewards = th.where(unstable[:, None], th.zeros_like(rewards), rewards)
        ok = code == 0
        success = ok & (self.t >= self.bank.lengths[self.clip] - 1)
        limit = c.max_episode_steps
        truncated = ok & ~success & (self.steps >= limit if limit else th.zeros_like(ok))
        return BatchStep(obs, teacher, condition, rewards, code, success, truncated, factors, names)

    def labels(self, step: BatchStep) -> list[str | None]:
        """The termination label of every world (as the CPU scene's ``termination`` info)."""
        out: list[str | None] = []
        for code, ok, trunc in zip(
            step.code.tolist(), step.success.tolist(), step.truncated.tolist()
        ):
            if code == len(_RULES):
                out.append("unstable")
            elif code:
                out.append(_RULES[code])
            else:
                out.append("clip_end" if ok else "time_limit" if trunc else None)
        return out

    def clip_names(self) -> list[str]:
        return [self.bank.clips[i] for i in self.clip.tolist()]
