"""The cooperative imitation environment: a PettingZoo ``ParallelEnv`` over one MuJoCo scene.

N humanoids and one object; each episode tracks one clip (or, in the trajectory task, moves the
object along the clip's object path). All agents end together: the scene is shared.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from sb3_synagent.body.skeleton import HAND_BODIES
from sb3_synagent.common.rotations import quat_conj, quat_rotate
from sb3_synagent.envs import actions as act_maps
from sb3_synagent.envs.config import ActionConvention, EnvConfig
from sb3_synagent.envs.library import SceneLibrary, check_clip_pool
from sb3_synagent.envs.reference import Reference
from sb3_synagent.envs.sim_state import SimState
from sb3_synagent.envs.terms import goal as goal_terms
from sb3_synagent.envs.terms import kernels
from sb3_synagent.envs.terms import observations as obs_terms
from sb3_synagent.envs.terms import rewards as rw
from sb3_synagent.motion.contacts import CONTACT_NEAR
from sb3_synagent.motion.dataset import Dataset
from sb3_synagent.sim.contacts import object_contact_forces

_RULES = (None, "root_height", "object_error", "body_error", "hand_contact")
_DEFAULT_OBS = {
    "imitation": obs_terms.IMITATION_OBS,
    "trajectory": obs_terms.TRAJECTORY_OBS,
    "goal": obs_terms.GOAL_OBS,
}
_INFO_KEYS = (
    "reward/imitation",
    "reward/contact",
    "reward/energy",
    *(f"dev/{k}" for k in rw.DEVIATION_NAMES),
)


@dataclass
class StepResult:
    """One step of every agent of a scene, in arrays: observations ``(N, D)``, rewards
    ``(N,)``, whether the episode ended by a rule or the clip's end (``terminated``) or by
    the time limit (``truncated``), and one info dict per agent."""

    obs: np.ndarray
    rewards: np.ndarray
    terminated: bool
    truncated: bool
    infos: list[dict[str, Any]]


class CoopManipulationEnv(ParallelEnv):
    """Cooperative humanoid manipulation (see :class:`EnvConfig` for every option).

    Observations are ``float32`` vectors in each agent's heading frame; actions are one value
    per hinge, in ``[-1, 1]`` unless ``absolute_scale`` widens them. ``info`` carries every
    reward factor (``reward/<name>``), every deviation (``dev/<name>``), ``success``,
    ``unstable`` and the termination reason.
    """

    metadata = {"render_modes": ["rgb_array"], "name": "synagent_coop_v0"}
    ref: Reference  #: the current episode's reference (a commanded path replaces its object's)
    command: str | None = None  #: the path drawn for this episode (``command_paths``), or None
    _n_bodies: int

    def __init__(
        self, config: EnvConfig | None = None, render_mode: str | None = None, **kwargs: Any
    ):
        self.config = config or EnvConfig.from_dict(kwargs, "CoopManipulationEnv(...)")
        c = self.config
        self.render_mode = render_mode
        self.dataset = Dataset.load(c.dataset)
        self.library = SceneLibrary(c, self.dataset)  #: the clips' scenes and references
        self.clip_names = list(self.library.clip_names)
        self.possible_agents = [f"agent_{i}" for i in range(c.n_agents)]
        self.agents: list[str] = []
        self._renderer = None
        self._rng = np.random.default_rng()
        self._lambdas = np.array([c.reward.deviation[k] for k in rw.DEVIATION_NAMES])
        names = c.obs_terms or _DEFAULT_OBS[c.task]
        self.condition_names = tuple(c.condition_terms or ())
        stray = [n for n in self.condition_names if n not in names]
        if stray:
            raise ValueError(
                f"condition_terms: '{stray[0]}' is not one of the observation's terms "
                f"({', '.join(names)})"
            )
        self.obs_names = tuple(n for n in names if n not in self.condition_names)
        self._last_condition: np.ndarray | None = None
        teacher = c.teacher_obs_terms
        self.teacher_obs_names: tuple[str, ...] | None = (
            obs_terms.IMITATION_OBS if teacher == "imitation" else teacher  # type: ignore[assignment]
        )
        self.reward_task = c.reward_task or c.task
        self._last_teacher_obs: np.ndarray | None = None
        self._goal = goal_terms.GoalTask(c.goal_reward)
        groups = (*names, *(self.teacher_obs_names or ()))
        self._uses_goal = "goal_points" in groups or "goal" in (c.task, self.reward_task)
        self._load(self.clip_names[0])
        self.t = 0
        self._obs_dim = self._observe_state(self.reader.read())[0].shape[1]
        self.teacher_obs_dim = (
            0 if self._last_teacher_obs is None else self._last_teacher_obs.shape[1]
        )
        self.condition_dim = 0 if self._last_condition is None else self._last_condition.shape[1]
        n_act = 3 * (self._n_bodies - 1)
        self._action_space = act_maps.action_space(
            c, self.scene.ctrl_low, self.scene.ctrl_high, n_act
        )
        self._obs_space = spaces.Box(-np.inf, np.inf, (self._obs_dim,), np.float32)
        self.state_space = spaces.Box(-np.inf, np.inf, (c.n_agents * self._obs_dim,), np.float32)

    # -- PettingZoo API ------------------------------------------------------------------
    @functools.cache  # noqa: B019 - one space object per agent, as required
    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_space

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> spaces.Box:
        return self._action_space

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        options = options or {}
        c = self.config
        name = options.get("clip") or self.clip_names[self._rng.integers(len(self.clip_names))]
        self._load(name)
        picked = "start" in options
        random_frame = not picked and c.random_start and self._rng.random() >= c.start_at_zero_prob
        self.command = None
        if options.get("path") is not None:  # a commanded object path for this episode
            path = self._object_path(
                options["path"],
                options.get("path_speed", 0.5),
                options.get("path_hold", 1.0),
                options.get("path_accel", 0.0),
            )
            self.ref = self.ref.with_object_path(path)
        elif self._draws_commands() and not (picked or random_frame):
            self._draw_command()
        ref = self.ref
        last = max(ref.n_steps - 1 - c.min_remaining_steps, 0)
        if picked:
            start = int(options["start"])
        elif random_frame:
            start = int(self._rng.integers(0, last + 1))
        else:
            start = 0
        self.t = start
        self.steps = 0
        self.agents = list(self.possible_agents)
        self._mismatch = np.zeros(self.config.n_agents, int)
        self.scene.reset()
        self.set_reference_state(start)
        self._goal.reset()  # the agents' faces are chosen again from this state
        obs = self._observe_state(self.reader.read())[0]
        self._last_obs = obs
        infos = {a: {"clip": name, "frame": start} for a in self.agents}
        return {a: obs[i] for i, a in enumerate(self.agents)}, infos

    def step(self, actions: dict[str, np.ndarray]):
        result = self.step_array(self._check_actions(actions))
        agents = self.possible_agents
        return (
            {a: result.obs[i] for i, a in enumerate(agents)},
            {a: float(result.rewards[i]) for i, a in enumerate(agents)},
            {a: result.terminated for a in agents},
            {a: result.truncated for a in agents},
            {a: result.infos[i] for i, a in enumerate(agents)},
        )

    def step_array(self, actions: np.ndarray) -> StepResult:
        """:meth:`step` on an ``(N, A)`` array of checked actions (:meth:`check_action_array`),
        answered in arrays: the three parts below in a row. When the episode ends the agents
        list is emptied, as PettingZoo's ``step`` does."""
        self.apply_actions(actions)
        return self.conclude(self.scene.step(self.config.substeps))

    def apply_actions(self, actions: np.ndarray) -> None:
        """A step's first part: ``actions`` ``(N, A)`` (checked) set as the PD targets. Then
        ``scene.step(config.substeps)`` (which releases the GIL: the physics of several
        scenes may run on threads), then :meth:`conclude` with what it returned."""
        sc = self.scene
        sc.data.ctrl[sc.ctrl_index] = self.pd_targets(actions).reshape(-1)

    def conclude(self, stable: bool) -> StepResult:
        """A step's last part, after the physics: advance the reference, evaluate the new
        state (observation, rewards, terminations) and say whether the episode ended."""
        c, ref = self.config, self.ref
        n = c.n_agents
        self.t, self.steps = min(self.t + 1, ref.n_steps - 1), self.steps + 1
        if not stable:
            return self._finish(
                self._last_obs, np.zeros(n), "unstable", success=False, extra={"unstable": True}
            )
        obs, rewards, factors, reason = self.evaluate()
        success = reason is None and self.t >= ref.n_steps - 1
        truncated = (
            reason is None
            and not success
            and c.max_episode_steps is not None
            and self.steps >= c.max_episode_steps
        )
        if reason is None and not success and not truncated:
            return StepResult(obs, rewards, False, False, factors)  # fresh dicts each step
        label = "clip_end" if success else ("time_limit" if truncated else reason)
        return self._finish(
            obs, rewards, label, success=success, truncated=truncated, factors=factors
        )

    def _check_actions(self, actions: dict[str, np.ndarray]) -> np.ndarray:
        """``(N, A)`` float64 actions from one per agent, or a ValueError naming the agent,
        the expected shape and the first bad index."""
        shape = self._action_space.shape
        rows = []
        for a in self.possible_agents:
            if a not in actions:
                raise ValueError(
                    f"step(): no action for '{a}' (expected one per agent: "
                    f"{', '.join(self.possible_agents)})"
                )
            x = np.asarray(actions[a], np.float64)
            if x.shape != shape:
                raise ValueError(
                    f"step(): the action of '{a}' has shape {x.shape}, expected {shape}"
                )
            rows.append(x)
        return self.check_action_array(np.stack(rows))

    def check_action_array(self, actions: np.ndarray) -> np.ndarray:
        """``actions`` ``(N, A)`` as float64, or a ValueError naming the agent and the first
        index that is not finite (MuJoCo would zero every control for a NaN and go on)."""
        act = np.asarray(actions, np.float64)
        expected = (len(self.possible_agents), *self._action_space.shape)
        if act.shape != expected:
            raise ValueError(f"step(): actions of shape {act.shape}, expected {expected}")
        if not np.isfinite(act).all():
            i, j = np.argwhere(~np.isfinite(act))[0]
            raise ValueError(
                f"step(): the action of '{self.possible_agents[i]}' (shape "
                f"{self._action_space.shape}) is not finite at index {j}: {act[i, j]}"
            )
        return act

    def evaluate(self):
        """Observation ``(N, D)``, rewards ``(N,)``, per-agent factor dicts and the termination
        rule that fired (or None) for the current simulated state at the current step."""
        state = self.reader.read()
        obs, ctx, contact, forces = self._observe_state(state)
        self._last_obs = obs
        rewards, factors = self._rewards(state, ctx, contact, forces)
        return obs, rewards, factors, self._terminated(state, contact)

    def replay(self, t: int):
        """Kinematic replay: put the scene in the reference state of step ``t`` and evaluate
        it (what a perfect tracker would be scored)."""
        self.t = int(t)
        self.set_reference_state(self.t)
        return self.evaluate()

    def set_clips(self, names: list[str]) -> None:
        """Sample later episodes from ``names`` only (a subset of the configured clips; used
        by train-to-filter to drop clips between training rounds)."""
        self.clip_names = check_clip_pool(names, self.library.clip_names)

    def pd_targets(self, actions: np.ndarray, convention: ActionConvention | None = None):
        """``(N, A)`` radians: the PD targets that ``actions`` (``(N, A)``, in this env's
        action mode, or in ``convention``'s: another env's mode and scales on this scene) set
        at the current step, each clipped to its hinge's range. What a teacher hands a
        student, whatever its action mode (the student has no reference to add a residual
        to)."""
        conv = convention or ActionConvention.of(self.config)
        sc = self.scene
        return act_maps.pd_targets(
            actions, conv, self._next_angles(), sc.ctrl_low, sc.ctrl_high, self._action_space
        )

    def convert_actions(self, actions: np.ndarray, convention: ActionConvention) -> np.ndarray:
        """``(N, A)`` actions of ``convention`` (a teacher's action mode and scales) as this
        env's actions with the same PD targets at the current step (within the ranges)."""
        return self.action_for_targets(self.pd_targets(actions, convention))

    def action_for_targets(self, targets: np.ndarray) -> np.ndarray:
        """``(N, A)`` actions of this env's mode whose PD targets at the current step are
        ``targets`` (radians; clipped to the action's bounds): the inverse of
        :meth:`pd_targets` within the ranges."""
        sc, conv = self.scene, ActionConvention.of(self.config)
        return act_maps.actions_for_targets(
            targets, conv, self._next_angles(), sc.ctrl_low, sc.ctrl_high, self._action_space
        )

    def reference_action(self) -> np.ndarray:
        """``(N, A)`` actions whose PD targets are the next reference joint angles (open-loop
        PD tracking of the reference): zeros in residual mode, the angles mapped into the
        action's bounds in absolute mode (clipped where the reference leaves a range)."""
        if self.config.action_mode == "residual":
            return np.zeros(self.ref.joint_angles.shape[1:], np.float32)
        return self.action_for_targets(self._next_angles())

    def _next_angles(self) -> np.ndarray:
        """``(N, A)`` the reference joint angles one step ahead (the clip's last at its end)."""
        ref = self.ref
        return ref.joint_angles[min(self.t + 1, ref.n_steps - 1)]

    def action_convention(self) -> ActionConvention:
        """How this scene's actions map to PD targets (its action mode and scales)."""
        return ActionConvention.of(self.config)

    def action_radians(self) -> np.ndarray:
        """``(N, A)`` radians of PD target per unit of action: ``residual_scale`` in residual
        mode; in absolute mode ``absolute_scale``, or half of each hinge's range without it."""
        conv = ActionConvention.of(self.config)
        return act_maps.action_radians(conv, self.scene.ctrl_low, self.scene.ctrl_high)

    def tracking_errors(self) -> tuple[np.ndarray, float]:
        """Mean body-position error per agent ``(N,)`` and the object-position error, metres,
        of the simulated state against the reference at the current step."""
        state, ref, t = self.reader.read(), self.ref, self.t
        body = np.linalg.norm(state.body_pos - ref.body_pos[t], axis=-1).mean(axis=1)
        return body, float(np.linalg.norm(state.object_pos - ref.object_pos[t]))

    def _draws_commands(self) -> bool:
        """Whether this episode may walk a drawn path (``command_paths``, while the
        trajectory reward is paid)."""
        return self.config.command_paths is not None and self.reward_task == "trajectory"

    def _draw_command(self) -> None:
        """With ``command_paths.prob``, a drawn path replaces the clip's object path
        (``self.command`` names it; None: the clip's own)."""
        from sb3_synagent.motion.paths import ahead_path

        cp = self.config.command_paths
        assert cp is not None
        if self._rng.random() >= cp.prob:
            return
        points, speed, self.command = cp.draw(self._rng)
        path = ahead_path(self.ref.object_pos, points, self.ref.dt, speed, cp.hold, cp.accel)
        self.ref = self.ref.with_object_path(path)

    def _object_path(self, path: Any, speed: float, hold: float, accel: float) -> np.ndarray:
        """``(T, 3)`` targets of ``reset(options={"path": ..., "path_speed": m/s,
        "path_hold": s, "path_accel": m/s^2})``: an array as given, or a shape / way-point file
        (:mod:`~sb3_synagent.motion.paths`) walked after the clip's own object path, or a
        ``turn:DEG`` of that path."""
        from sb3_synagent.motion.paths import commanded_path

        if isinstance(path, (str, bytes)) or hasattr(path, "__fspath__"):
            return commanded_path(self.ref.object_pos, path, self.ref.dt, speed, hold, accel)  # type: ignore[arg-type]
        return np.asarray(path, np.float64)

    def teacher_observation(self) -> np.ndarray | None:
        """``(N, D_t)`` the teacher group's observation of the current state (None without
        ``teacher_obs_terms``)."""
        return self._last_teacher_obs

    def condition_observation(self) -> np.ndarray | None:
        """``(N, D_c)`` the ``"condition"`` group (the ``condition_terms``) of the current
        state (None without them)."""
        return self._last_condition

    def set_reward_task(self, task: str) -> None:
        """Pay ``task``'s reward from the next step on (``"imitation"``: the reference's
        tracking factors, ``"trajectory"``: the object's distance to its path, ``"goal"``:
        CooHOI's carry terms toward the path's end)."""
        if task not in _DEFAULT_OBS:
            raise ValueError(
                f"reward task must be one of {', '.join(map(repr, _DEFAULT_OBS))}, got {task!r}"
            )
        if task == "goal" and not self._uses_goal:
            raise ValueError(
                "reward task 'goal' needs the goal task's points: make the scene with "
                "task='goal' or reward_task='goal'"
            )
        self.reward_task = task  # type: ignore[assignment]

    def obs_layout(self) -> dict[str, tuple[int, int]]:
        """Each observation term's ``[start, stop)`` columns in an agent's observation."""
        return obs_terms.layout(self.obs_names, self._n_bodies, self.config.trajectory_horizon)

    def state(self) -> np.ndarray:
        """Global state: every agent's observation, concatenated (for a centralised critic)."""
        return self._last_obs.reshape(-1).astype(np.float32)

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            warnings.warn("render() needs render_mode='rgb_array'", stacklevel=2)
            return None
        from sb3_synagent.envs.render import render_scene

        self._renderer = render_scene(
            self.scene, self._renderer, self.config.render_size, markers=self.path_markers()
        )  # type: ignore[assignment]
        return self._renderer.frame  # type: ignore[attr-defined]

    def path_markers(self) -> list:
        """What ``render()`` draws over the trajectory task: the object's path (small light
        green spheres every 10 steps), its end (dark green), both also on the floor below
        (where the carried object does not hide them), and the current target (the paper's
        green ball); the goal task's without the current target (it is told only the end);
        nothing in the imitation task."""
        if self.config.task == "imitation":
            return []
        path = self.ref.object_pos
        floor = np.column_stack([path[:, :2], np.full(len(path), 0.02)])
        out: list = [(p, 0.025, (0.55, 0.9, 0.55, 0.6)) for p in path[::10]]
        out += [(p, 0.02, (0.3, 0.75, 0.3, 0.9)) for p in floor[::3]]
        out.append((floor[-1], 0.05, (0.05, 0.45, 0.1, 0.95)))
        out.append((path[-1], 0.06, (0.05, 0.45, 0.1, 0.9)))
        if self.config.task == "trajectory":  # the goal task is told only the end
            out.append((path[min(self.t, len(path) - 1)], 0.09, (0.1, 0.85, 0.2, 0.7)))
        return out

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- episode setup -------------------------------------------------------------------
    def _load(self, name: str) -> None:
        """Make ``name`` the current clip: its scene (one per object) and its reference."""
        ep = self.library.load(name)
        if self._renderer is not None and ep.scene is not getattr(self, "scene", None):
            self._renderer.close()
            self._renderer = None
        self.scene, self.reader, self.ref = ep.scene, ep.reader, ep.ref
        self.clip_name = name  #: the current clip (teachers are routed by it)
        self.object_name = ep.clip.object_name  #: its object
        self._surface = ep.surface
        self._n_bodies = len(self.scene.agents[0].body_ids)
        names = self.scene.agents[0].skeleton.names
        self._hands = np.array([names.index(h) for h in HAND_BODIES])

    def set_reference_state(self, t: int) -> None:
        """Put every agent and the object in the reference state of step ``t``."""
        ref = self.ref
        for i in range(len(self.scene.agents)):
            root_w = ref.body_angvel[t, i, 0]
            local_w = quat_rotate(quat_conj(ref.body_quat[t, i, 0]), root_w)
            self.scene.set_agent_state(
                i,
                ref.body_pos[t, i, 0],
                ref.body_quat[t, i, 0],
                ref.joint_angles[t, i],
                ref.body_linvel[t, i, 0],
                local_w,
                ref.joint_vel[t, i],
            )
        oq = ref.object_quat[t]
        self.scene.set_object_state(
            ref.object_pos[t],
            oq,
            ref.object_linvel[t],
            quat_rotate(quat_conj(oq), ref.object_angvel[t]),
        )
        self.scene.forward()

    # -- terms ---------------------------------------------------------------------------
    def _ig(self, state: SimState) -> tuple[np.ndarray, np.ndarray]:
        """World vectors ``(N, B, 3)`` from each body to the nearest surface point, and their
        lengths ``(N, B)``."""
        return self._surface.gaps(state.body_pos, state.object_pos, state.object_mat)

    def _observe_state(self, state: SimState):
        """Observation, its context, contact indicators ``(N, B)`` and forces ``(N, B)``."""
        ig, ig_dist = self._ig(state)
        forces = object_contact_forces(self.scene)
        touch = forces > self.config.contact_force
        if self.config.contact_mode == "force_or_near":
            touch |= ig_dist < CONTACT_NEAR
        contact = touch.astype(np.float64)
        obs, ctx = self._observe(state, contact, ig)
        return obs, ctx, contact, forces

    def _observe(self, state: SimState, contact: np.ndarray, ig: np.ndarray):
        ref, t = self.ref, self.t
        nxt = min(t + 1, ref.n_steps - 1)
        ahead = np.arange(1, self.config.trajectory_horizon + 1) * self.config.trajectory_stride
        horizon = np.clip(t + ahead, 0, ref.n_steps - 1)
        ctx = obs_terms.ObsContext(
            state.body_pos,
            state.body_quat,
            state.body_linvel,
            state.body_angvel,
            contact,
            state.object_pos,
            state.object_quat,
            state.object_linvel,
            state.object_angvel,
            ig,
            ref.body_pos[t],
            ref.object_pos[t],
            ref.ig[t],
            ref.body_pos[nxt],
            ref.body_quat[nxt],
            ref.object_pos[nxt],
            ref.object_quat[nxt],
            ref.ig[nxt],
            ref.object_pos[horizon],
            self._goal_points(state),
            state.body_mat,
            state.object_mat,
            ref.body_mat[nxt],  # type: ignore[index]
            ref.object_mat[nxt],  # type: ignore[index]
        )
        if self.teacher_obs_names is not None:
            self._last_teacher_obs = obs_terms.compose(ctx, self.teacher_obs_names)
        if self.condition_names:
            self._last_condition = obs_terms.compose(ctx, self.condition_names)
        return obs_terms.compose(ctx, self.obs_names), ctx

    def _goal_points(self, state: SimState) -> np.ndarray | None:
        """The goal task's points of ``state`` (None where nothing reads them)."""
        if not self._uses_goal:
            return None
        surface = self.scene.object.surface_points
        return self._goal.points(surface, state, self.ref.object_pos[-1])

    def _rewards(self, state: SimState, ctx, contact: np.ndarray, forces: np.ndarray):
        c, ref, t = self.config, self.ref, self.t
        n = c.n_agents
        if self.reward_task == "goal":
            return self._goal.rewards(state, self._hands, ref.object_pos[-1])
        if self.reward_task == "trajectory":
            f = rw.trajectory_factor(state.object_pos, ref.object_pos[t], c.reward.trajectory, n)
            dist = float(np.linalg.norm(state.object_pos - ref.object_pos[t]))
            return f, [
                {"reward/trajectory": float(f[i]), "dev/object_dist": dist} for i in range(n)
            ]
        w = c.reward
        table = kernels.imitation_reward(
            state.body_pos,
            ref.body_pos[t],
            state.body_quat,
            ref.body_quat[t],
            state.body_linvel,
            ref.body_linvel[t],
            state.body_angvel,
            ref.body_angvel[t],
            ctx.ig,
            ref.ig[t],
            state.object_pos,
            ref.object_pos[t],
            state.object_quat,
            ref.object_quat[t],
            state.object_linvel,
            ref.object_linvel[t],
            state.object_angvel,
            ref.object_angvel[t],
            ref.contact[t],
            contact,
            state.joint_vel,
            forces,
            self._lambdas,
            w.near_object,
            w.contact,
            w.joint_vel,
            w.force,
        )
        total = table[:, 0] * table[:, 1] * table[:, 2]
        infos = [dict(zip(_INFO_KEYS, row)) for row in table.tolist()]
        return total, infos

    def _terminated(self, state: SimState, contact: np.ndarray) -> str | None:
        """The first termination rule that fires (see :mod:`~sb3_synagent.envs.terms.
        terminations` for each rule on its own), or None."""
        c, ref, t = self.config, self.ref, self.t
        th = c.termination
        code = kernels.first_termination(
            state.body_pos[:, 0, 2],
            th.root_height,
            state.object_pos,
            ref.object_pos[t],
            np.inf if c.task == "goal" else th.object_error,  # the goal task sets no pace
            state.body_pos,
            ref.body_pos[t],
            th.body_error,
            ref.contact[t][:, self._hands],
            contact[:, self._hands],
            self._mismatch,
            th.hand_mismatch_frames,
            c.task == "imitation",
        )
        return _RULES[code]

    def _finish(
        self,
        obs,
        rewards,
        reason: str,
        success: bool,
        truncated: bool = False,
        factors=None,
        extra=None,
    ) -> StepResult:
        self.agents = []
        infos = []
        for i in range(self.config.n_agents):
            info = factors[i] if factors else {}  # fresh dicts each step: no copy
            info.update(
                {
                    "success": bool(success),
                    "termination": reason,
                    "clip": self.ref.clip_name,
                    "frame": self.t,
                    "unstable": False,
                    **(extra or {}),
                }
            )
            infos.append(info)
        return StepResult(
            obs, np.asarray(rewards, np.float64), not truncated, bool(truncated), infos
        )
