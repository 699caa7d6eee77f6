"""The environment's typed configuration (YAML and keyword arguments only hold its values)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from sb3_synagent.body.skeleton import HandsMode
from sb3_synagent.common.schema import (
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    PositiveInt,
    Probability,
    build_dataclass,
    check_fields,
    field_types,
)
from sb3_synagent.envs.terms.goal import GoalReward
from sb3_synagent.envs.terms.rewards import RewardWeights
from sb3_synagent.envs.terms.terminations import TerminationThresholds
from sb3_synagent.motion.commands import CommandPaths
from sb3_synagent.sim.scene import physics_record

Task = Literal["imitation", "trajectory", "goal"]
ActionMode = Literal["absolute", "residual"]


@dataclass(frozen=True)
class EnvConfig:
    """Everything a :class:`~sb3_synagent.envs.CoopManipulationEnv` needs.

    :param dataset: folder of a native dataset (``synagent data synth`` / ``import``)
    :param clips: clip names to use (default: all, or those of ``subset``)
    :param subset: use only this subset's clips
    :param n_agents: humanoids in the scene (1, 2, or more)
    :param duplicate: one-person clips are duplicated into every agent (Stage I augmentation)
    :param duplicate_offset: the duplicates stand up to this far (m) from the original
    :param hands: ``"none"`` (22 bodies) or ``"full"`` (52 bodies)
    :param agent_shape: the agents' shape vector (None = template), or ``"clip"``: each episode's
        agents take the shapes its clip was made for (replaying synthetic clips on their bodies)
    :param transfer: ``"retargeted"`` (clips must match the agent's body) or ``"direct"`` (copy
        joint rotations of clips made for another body, with a warning)
    :param task: ``"imitation"`` (track the clip), ``"trajectory"`` (move the object along the
        clip's object path, no agent reference in the observation) or ``"goal"`` (the
        CooHOI-style baseline: carry the object to its path's last point, seen only as that
        target, paid CooHOI's carry rewards: :mod:`~sb3_synagent.envs.terms.goal`)
    :param clip_agents: which of a clip's people the agents play, in order (None: all of
        them; ``[0]`` lets one agent start from a two-person clip's first person)
    :param trajectory_horizon: T future object positions in the trajectory observation
    :param trajectory_stride: control steps between those positions (1: the next T steps' targets;
        k: the targets k, 2k, ..., Tk steps ahead, seeing T k / control_hz seconds of the path)
    :param control_hz: policy rate; the physics step is ``1 / (control_hz * substeps)``
    :param substeps: physics steps per control step
    :param agent_collisions: agents collide with each other (off only for Stage I)
    :param action_mode: ``"absolute"`` PD targets (the paper's form, actions in [-1, 1] map to
        each hinge's range) or ``"residual"`` (target = next reference angle + scale * action)
    :param residual_scale: radians per unit action in residual mode
    :param absolute_scale: radians per unit action in absolute mode: None (the default) maps
        [-1, 1] onto each hinge's range; a number ``s`` makes the target ``centre + s *
        action`` with the action's bounds at +-half the hinge's range / ``s`` (absolute
        targets with the residual mode's unit, so its learning rate and noise carry over)
    :param random_start: reference state initialisation at a random frame
    :param start_at_zero_prob: with random starts, the probability of starting at frame 0
    :param min_remaining_steps: a random start leaves at least this many steps of clip
    :param max_episode_steps: truncation limit (None = the clip's end)
    :param obs_terms: observation term names (None = the task's default)
    :param teacher_obs_terms: a second observation group computed on the same state each step,
        the one the teachers were trained on (Stage III: the imitation observation beside the
        trajectory one; ``"imitation"`` = its default terms); None: no such group
    :param condition_terms: terms moved out of each agent's observation into a separate
        ``"condition"`` group (Stage III: ``["trajectory"]``, what the cVAE's encoder reads and
        its decoder does not); None: none
    :param goal_reward: the goal task's reward weights and distances
    :param reward_task: the task whose reward is paid (None = ``task``'s); switched during
        training by ``set_reward_task`` (Stage III's reward switch)
    :param contact_force: newtons above which a body touches the object
    :param contact_mode: ``"force_or_near"`` (a body touches when pressed or its joint is within
        the +1 label distance of the surface, so a kinematic replay matches its labels) or
        ``"force"``
    :param render_size: (width, height) of ``render()`` frames
    :param command_paths: trajectory task only: a share of the frame-0 episodes walks a path
        drawn at random (:class:`~sb3_synagent.motion.commands.CommandPaths`) instead of the
        clip's own object path, while the trajectory reward is paid (after Stage III's
        reward switch; the imitation reward scores the clip's own motion); None: never
    """

    dataset: str
    clips: tuple[str, ...] | None = None
    subset: str | None = None
    n_agents: PositiveInt = 2
    duplicate: bool = False
    duplicate_offset: NonNegativeFloat = 0.0
    hands: HandsMode = "none"
    agent_shape: tuple[float, ...] | Literal["clip"] | None = None
    transfer: Literal["retargeted", "direct"] = "retargeted"
    task: Task = "imitation"
    clip_agents: tuple[NonNegativeInt, ...] | None = None
    trajectory_horizon: PositiveInt = 10
    trajectory_stride: PositiveInt = 1
    control_hz: PositiveFloat = 30.0
    substeps: PositiveInt = 3
    agent_collisions: bool = False
    action_mode: ActionMode = "absolute"
    residual_scale: PositiveFloat = 0.25
    absolute_scale: PositiveFloat | None = None
    random_start: bool = True
    start_at_zero_prob: Probability = 0.1
    min_remaining_steps: NonNegativeInt = 10
    max_episode_steps: PositiveInt | None = None
    obs_terms: tuple[str, ...] | None = None
    teacher_obs_terms: tuple[str, ...] | Literal["imitation"] | None = None
    condition_terms: tuple[str, ...] | None = None
    reward_task: Task | None = None
    contact_force: NonNegativeFloat = 0.1
    contact_mode: Literal["force_or_near", "force"] = "force_or_near"
    reward: RewardWeights = field(default_factory=RewardWeights)
    goal_reward: GoalReward = field(default_factory=GoalReward)
    termination: TerminationThresholds = field(default_factory=TerminationThresholds)
    render_size: tuple[PositiveInt, PositiveInt] = (480, 360)
    command_paths: CommandPaths | None = None

    def __post_init__(self):
        if self.command_paths is not None and self.task != "trajectory":
            raise ValueError(
                f"command_paths: only for task 'trajectory' (this config's task is "
                f"{self.task!r}); the imitation and goal tasks follow the clip's own path"
            )

    @classmethod
    def from_dict(cls, values: dict[str, Any], source: str = "<config>") -> EnvConfig:
        """Build from plain values (YAML, keyword arguments), each checked against its field's
        type and choices (:mod:`~sb3_synagent.common.schema`); an unknown key or a bad value is
        an error naming the source, the field, the value and what is allowed."""
        return build_dataclass(cls, values, source)

    def physics(self) -> dict[str, Any]:
        """What this config simulates (:func:`~sb3_synagent.sim.scene.physics_record`): saved
        with a run, and a policy is only run where it matches."""
        return physics_record(self.control_hz, self.substeps)

    @classmethod
    def check_values(cls, values: dict[str, Any], source: str, prefix: str = "") -> dict:
        """Some of the fields (a zoo file's ``env_kwargs``, without ``dataset`` perhaps),
        checked and converted, before anything is built."""
        return check_fields(field_types(cls), values, source, prefix)


@dataclass(frozen=True)
class ActionConvention:
    """How an action maps to PD targets: an env's action mode and its scales (a teacher's,
    handed to a student acting in another mode)."""

    mode: ActionMode = "absolute"
    residual_scale: float = 0.25
    absolute_scale: float | None = None

    @classmethod
    def of(cls, config: EnvConfig) -> ActionConvention:
        return cls(config.action_mode, config.residual_scale, config.absolute_scale)
