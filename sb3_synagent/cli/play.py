"""``synagent play``: replay a clip in the simulator to an mp4 and a PNG contact sheet."""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from pathlib import Path

import numpy as np

from sb3_synagent.cli.options import add_pace_options, positive_int


def register(sub) -> None:
    p = sub.add_parser("play", help="replay a clip in the simulator to a video and a PNG")
    p.add_argument("clip", nargs="?", default=None, help="clip name (or use --pick)")
    p.add_argument("--dataset", required=True, type=Path)
    p.add_argument(
        "--pick",
        choices=("solo", "pair"),
        default=None,
        help="take the dataset's first one- or two-person clip",
    )
    p.add_argument("--out", type=Path, default=Path("play.mp4"), help="video file (.mp4)")
    p.add_argument(
        "--sheet", type=Path, default=None, help="PNG contact sheet (default: next to the video)"
    )
    p.add_argument(
        "--mode",
        choices=("kinematic", "pd"),
        default="kinematic",
        help="kinematic: the reference state every frame; pd: open-loop PD "
        "tracking of the reference joint angles from its first frame",
    )
    p.add_argument("--hands", choices=("none", "full"), default="full")
    p.add_argument(
        "--body",
        choices=("clip", "agent"),
        default="clip",
        help="clip: humanoids with the shapes the clip was made for; agent: the "
        "template humanoid, copying the clip's joint rotations",
    )
    p.add_argument(
        "--model",
        default=None,
        help="a trajectory-task run folder or pretrained:<name>: it carries the object "
        "along --path (default: the clip's own object path) instead of a replay",
    )
    p.add_argument(
        "--path",
        default=None,
        type=path_spec,
        help="with --model: line:DX,DY, arc:R,DEG or a .json/.csv of way-points (metres, "
        "world ground plane, from where the clip leaves the object); from:SPEC walks SPEC "
        "from the object's start instead; ahead:SPEC the same along the pair's heading "
        "(ahead:line:1,0 is 1 m straight on); turn:DEG the clip's own path turned",
    )
    p.add_argument("--object", default=None, help="take the dataset's first clip of this object")
    add_pace_options(p)
    p.add_argument("--every", type=positive_int, default=1, help="render every k-th step")
    p.add_argument(
        "--size", type=frame_size, default=(480, 360), help="frame size WIDTHxHEIGHT (pixels)"
    )
    p.set_defaults(func=cmd_play)


def path_spec(text: str) -> str:
    """A commanded path spec, read now (:func:`~sb3_synagent.motion.paths.check_path`)."""
    from sb3_synagent.motion.paths import check_path

    try:
        check_path(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def frame_size(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` as two pixel counts (16 to 4096 each)."""
    width, sep, height = text.lower().partition("x")
    try:
        size = (int(width), int(height))
    except ValueError:
        size = None
    if not sep or size is None or not all(16 <= v <= 4096 for v in size):
        raise argparse.ArgumentTypeError(
            f"'{text}' is not WIDTHxHEIGHT in pixels, each 16 to 4096 (e.g. 480x360)"
        )
    return size


def _pick(dataset, clip: str | None, pick: str | None, obj: str | None = None) -> str:
    if clip:
        return clip
    if obj is not None:
        for e in dataset.clips:
            if e.object == obj:
                return e.name
        objects = sorted({e.object for e in dataset.clips})
        raise ValueError(f"{dataset.root}: no clip of object '{obj}' (objects: {objects})")
    want = 2 if pick == "pair" else 1
    for e in dataset.clips:
        if e.n_agents == want:
            return e.name
    raise ValueError(f"{dataset.root}: no {pick or 'solo'} clip to play")


def cmd_play(args: argparse.Namespace) -> int:
    if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"  # headless: software EGL (must precede mujoco import)
    from tqdm import tqdm

    from sb3_synagent.envs import CoopManipulationEnv, EnvConfig
    from sb3_synagent.envs.render import contact_sheet, require_video, write_video
    from sb3_synagent.envs.terms.terminations import TerminationThresholds
    from sb3_synagent.motion import Dataset

    require_video()
    ds = Dataset.load(args.dataset)
    name = _pick(ds, args.clip, args.pick or ("pair" if args.model else None), args.object)
    if args.model is not None:
        return _play_model(args, name)
    if args.path is not None:
        raise ValueError("--path needs --model (a trajectory policy to carry the object along it)")
    entry = next((e for e in ds.clips if e.name == name), None)
    if entry is None:
        raise KeyError(f"{args.dataset}: no clip named '{name}'")
    width, height = args.size
    never = TerminationThresholds(
        body_error=1e9, object_error=1e9, root_height=-1e9, hand_mismatch_frames=10**9
    )
    config = EnvConfig(
        str(args.dataset),
        clips=(name,),
        n_agents=entry.n_agents,
        hands=args.hands,
        agent_shape="clip" if args.body == "clip" else None,
        transfer="retargeted" if args.body == "clip" else "direct",
        action_mode="residual",
        random_start=False,
        termination=never if args.mode == "kinematic" else TerminationThresholds(),
        render_size=(width, height),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore" if args.body == "clip" else "default")
        env = CoopManipulationEnv(config, render_mode="rgb_array")
        env.reset(seed=0, options={"clip": name, "start": 0})
    frames, steps = [], env.ref.n_steps
    zero = {a: np.zeros(env.action_space(a).shape, np.float32) for a in env.possible_agents}
    ended = None
    for t in tqdm(range(steps), desc=f"play {name}", unit="step", file=sys.stderr):
        if args.mode == "kinematic":
            env.replay(t)
        elif t > 0:
            _, _, term, trunc, infos = env.step(zero)
            if not env.agents:
                ended = next(iter(infos.values())).get("termination")
        if t % args.every == 0 or ended:
            frames.append(env.render())
        if ended:
            break
    env.close()
    fps = config.control_hz / args.every
    write_video(frames, args.out, fps)  # type: ignore[arg-type]
    sheet = args.sheet or args.out.with_suffix(".png")
    contact_sheet(frames, sheet)  # type: ignore[arg-type]
    note = f" (ended at step {t}: {ended})" if ended and ended != "clip_end" else ""
    print(f"{name}: {len(frames)} frames -> {args.out}, contact sheet {sheet}{note}")
    return 0


def _warn_outside_envelope(args: argparse.Namespace, run: Path, env, clip: str) -> None:
    """A warning naming the envelope where the model's card states one and the commanded path
    leaves it (:mod:`~sb3_synagent.eval.envelope`)."""
    import json

    from sb3_synagent.eval.envelope import Envelope, outside, path_measures
    from sb3_synagent.motion.paths import commanded_path

    card_path = Path(run) / "card.json"
    if not card_path.exists():
        return
    envelope = Envelope.from_card(json.loads(card_path.read_text()), str(card_path))
    if envelope is None:
        return
    own, dt = env.library.refs[clip].object_pos, env.ref.dt
    path = own  # the targets the scene will set, as it sets them (CoopManipulationEnv)
    if args.path is not None:
        path = commanded_path(own, args.path, dt, args.speed, args.hold, args.accel)
    why = outside(envelope, path_measures(path, dt, own), env.object_name)
    if why:
        label = args.path or "the clip's own path"
        print(
            f"warning: {label} is outside {args.model}'s envelope "
            f"({card_path}, 'envelope'): " + "; ".join(why) + ". It was not shown to carry "
            "such paths: expect it to stray or fall",
            file=sys.stderr,
        )


def _play_model(args: argparse.Namespace, clip: str) -> int:
    """A trajectory policy carries the object along ``--path`` from ``clip``'s first frame (a
    goal-task one toward the path's end)."""
    from sb3_synagent.envs import make_scene
    from sb3_synagent.envs.render import contact_sheet, write_video
    from sb3_synagent.eval.control import run_control_episode
    from sb3_synagent.eval.imitation import eval_kwargs
    from sb3_synagent.training.pretrained import resolve
    from sb3_synagent.training.runs import RunInfo, actor_from_run

    run = resolve(args.model)
    info = RunInfo.read(run)
    width, height = args.size
    kwargs = {
        **eval_kwargs(info.env_kwargs),
        "dataset": str(args.dataset),
        "clips": [clip],
        "render_size": (width, height),
    }
    env = make_scene(info.env_id, render_mode="rgb_array", **kwargs)
    if env.config.task not in ("trajectory", "goal"):
        raise ValueError(f"{args.model}: not a trajectory- or goal-task policy ({info.env_id})")
    actor = actor_from_run(run, env)
    _warn_outside_envelope(args, run, env, clip)
    frames: list = []

    def grab(e) -> None:
        if e.steps % args.every == 0 or not e.agents:
            frames.append(e.render())

    ep = run_control_episode(
        env,
        actor,
        clip,
        args.path,
        args.path or "clip",
        frame_hook=grab,
        speed=args.speed,
        hold=args.hold,
        accel=args.accel,
    )
    env.close()
    write_video(frames, args.out, env.config.control_hz / args.every)
    sheet = args.sheet or args.out.with_suffix(".png")
    contact_sheet(frames, sheet)
    print(
        f"{clip} along {args.path or 'its own object path'}: {ep.steps} of {ep.planned} steps "
        f"({ep.termination}); final distance {ep.final_dist_2d:.2f} m on the ground plane, "
        f"{ep.final_dist_3d:.2f} m in 3-D -> {args.out}, contact sheet {sheet}"
    )
    return 0
