"""``synagent eval imitation`` (the paper's imitation table for a trained run, with baselines)
and ``synagent eval control`` (its trajectory-control table: final distance and success)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from sb3_synagent.cli.options import (
    add_device,
    add_env_kwargs,
    add_pace_options,
    positive_float,
    positive_int,
)


def register(sub) -> None:
    p = sub.add_parser("eval", help="evaluate trained policies")
    esub = p.add_subparsers(dest="eval_command", required=True)
    i = esub.add_parser("imitation", help="Succ. Rate, Ep. Len., Reward, E_h, E_o per subset")
    i.add_argument(
        "--model",
        required=True,
        type=Path,
        help="run folder (or its final.zip) from 'synagent train' / 'stage1'",
    )
    i.add_argument(
        "--dataset", type=Path, default=None, help="dataset to evaluate on (default: the run's)"
    )
    i.add_argument(
        "--env",
        default=None,
        help="scene id (default: the run's; a solo run on SynAgent/DuoImitation-v0 "
        "acts each agent on its own)",
    )
    i.add_argument("--clips", nargs="+", default=None, help="only these clips")
    i.add_argument(
        "--intermimic",
        type=Path,
        default=None,
        metavar="SOLO_RUN",
        help="also the InterMimic-style baseline: this solo run acting each agent "
        "of the same scene on its own",
    )
    i.add_argument("--no-pd", action="store_true", help="leave out open-loop PD tracking")
    i.add_argument(
        "--out",
        type=Path,
        default=None,
        help="table files prefix, each file PREFIX.csv/.json/.md (default: <run>/eval/imitation; "
        "for a shipped model eval/<name>/imitation here)",
    )
    i.add_argument("--video", default=None, metavar="CLIP", help="render this clip to mp4")
    add_env_kwargs(i)
    add_device(i)
    i.set_defaults(func=cmd_eval_imitation)
    c = esub.add_parser(
        "control",
        help="final object distance and success along the clips' own and commanded paths",
    )
    c.add_argument(
        "--model",
        required=True,
        nargs="+",
        help="trajectory-task run folders (or pretrained:<name>), each a column of the table",
    )
    c.add_argument("--dataset", type=Path, default=None, help="default: the first run's")
    c.add_argument("--clips", nargs="+", default=None, help="only these clips")
    c.add_argument(
        "--paths",
        nargs="*",
        default=[],
        metavar="NAME=SPEC",
        help="commanded paths after each clip's own (line:DX,DY, arc:R,DEG or a .json/.csv "
        "of way-points), from:SPEC instead of it from the object's start, ahead:SPEC the same "
        "along the pair's heading, or turn:DEG",
    )
    c.add_argument(
        "--path-set",
        choices=("heldout",),
        default=None,
        help="also a named set of commanded paths: heldout = lines of 1.0 and 1.5 m at -45, "
        "-20, 0, +20, +45 degrees to the pair's heading and a 2 m line then a 90-degree turn "
        "left and right (ahead: paths; sb3_synagent/eval/steering.py)",
    )
    add_pace_options(c)
    c.add_argument(
        "--threshold",
        type=positive_float,
        default=0.3,
        help="metres of the Markdown's success (any positive number; the CSV has it beside "
        "0.2, 0.3 and 0.5)",
    )
    c.add_argument("--zero", action="store_true", help="also the zero-action policy")
    add_device(c)
    c.add_argument(
        "--out",
        type=Path,
        default=None,
        help="table files prefix, each file PREFIX.csv/.json/.md/.png (default: "
        "<run>/eval/control; for a shipped model eval/<name>/control here)",
    )
    c.set_defaults(func=cmd_eval_control)
    v = esub.add_parser(
        "coverage",
        help="how far a scene's observations lie outside a run's observation statistics",
    )
    v.add_argument("--model", required=True, type=Path, help="a run folder trained normalised")
    v.add_argument("--dataset", type=Path, default=None, help="default: the run's")
    v.add_argument("--env", default=None, help="scene id (default: the run's)")
    v.add_argument("--clips", nargs="+", default=None, help="only these clips")
    v.add_argument("--steps", type=positive_int, default=300, help="control steps of PD tracking")
    v.add_argument("--seed", type=int, default=0)
    v.add_argument(
        "--out",
        type=Path,
        default=None,
        help="report files prefix (default: <run>/eval/coverage; for a shipped model "
        "eval/<name>/coverage here)",
    )
    v.set_defaults(func=cmd_eval_coverage)


def cmd_eval_imitation(args: argparse.Namespace) -> int:
    if args.video:
        os.environ.setdefault("MUJOCO_GL", "egl")
    from sb3_synagent.cli.options import parse_env_kwargs
    from sb3_synagent.envs import make_scene
    from sb3_synagent.envs.render import require_video, write_video
    from sb3_synagent.eval.actors import ReferencePD
    from sb3_synagent.eval.imitation import (
        evaluate,
        format_table,
        imitation_table,
        run_episode,
        write_tables,
    )
    from sb3_synagent.training.runs import RunInfo, actor_from_run

    if args.video:
        require_video()
    info = RunInfo.read(args.model)
    env_id = args.env or info.env_id
    kwargs = _scene_kwargs(
        {**info.env_kwargs, **parse_env_kwargs(args.env_kwargs)}, args, args.model
    )
    env = make_scene(env_id, render_mode="rgb_array" if args.video else None, **kwargs)
    actors = {"policy": actor_from_run(args.model, env, device=args.device)}
    if args.intermimic is not None:
        actors["InterMimic-style"] = actor_from_run(args.intermimic, env, device=args.device)
    if not args.no_pd:
        actors["reference PD"] = ReferencePD()
    episodes = {name: evaluate(env, a, progress=True) for name, a in actors.items()}
    tables = {name: imitation_table(e) for name, e in episodes.items()}
    out = args.out or default_out(info.root, "imitation")
    write_tables(tables, episodes, out)
    print(format_table(tables))
    print(f"tables: {out}.csv / .json / .md")
    if args.video:
        frames = []
        run_episode(
            env, actors["policy"], args.video, frame_hook=lambda e: frames.append(e.render())
        )
        path = Path(f"{out}_{args.video}.mp4")
        write_video(frames, path, env.config.control_hz)  # type: ignore[arg-type]
        print(f"video: {path} ({len(frames)} frames)")
    env.close()
    return 0


def cmd_eval_coverage(args: argparse.Namespace) -> int:
    from sb3_synagent.common.io import atomic_write_json, atomic_write_text
    from sb3_synagent.common.normstats import read_obs_stats
    from sb3_synagent.envs import make_scene
    from sb3_synagent.eval.coverage import coverage, format_coverage
    from sb3_synagent.training.runs import RunInfo

    info = RunInfo.read(args.model)
    stats = info.root / "vecnormalize.npz"
    if not stats.exists():
        raise FileNotFoundError(
            f"{stats}: no observation statistics (a run trained with normalize: false reads "
            "its observations as they are: nothing to compare)"
        )
    mean, var, _ = read_obs_stats(stats, "obs")
    env_id = args.env or info.env_id
    env = make_scene(env_id, **_scene_kwargs(info.env_kwargs, args, args.model, evaluation=False))
    report = coverage(env, mean, var, args.steps, args.seed)
    env.close()
    report.update(model=str(args.model), env_id=env_id, steps=args.steps)
    out = args.out or default_out(info.root, "coverage")
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_json(Path(f"{out}.json"), report)
    text = format_coverage(report)
    atomic_write_text(Path(f"{out}.md"), text + "\n")
    print(text)
    print(f"report: {out}.json / .md")
    return 0


def default_out(run: Path, kind: str) -> Path:
    """Where an evaluation writes without ``--out``: ``<run>/eval/<kind>`` for a run folder
    of the user's, ``eval/<name>/<kind>`` under the current folder for a shipped model (never
    into the installed package)."""
    from sb3_synagent.training.pretrained import ROOT

    if Path(run).resolve().is_relative_to(ROOT.resolve()):
        return Path("eval") / Path(run).name / kind
    return Path(run) / "eval" / kind


def _scene_kwargs(
    env_kwargs: dict, args: argparse.Namespace, model, evaluation: bool = True
) -> dict:
    """A run's scene options, on ``--dataset`` / ``--clips`` where given; for ``evaluation``
    every episode from frame 0 to the clip's end, else the run's own resets."""
    from sb3_synagent.eval.imitation import eval_kwargs

    kwargs = eval_kwargs(env_kwargs) if evaluation else dict(env_kwargs)
    if args.dataset is not None:
        kwargs["dataset"] = str(args.dataset)
        kwargs.pop("clips", None)
    if args.clips:
        kwargs["clips"] = args.clips
    if "dataset" not in kwargs:
        raise ValueError(
            f"{model}: the model records no dataset (a shipped model acts on "
            "your clips): give --dataset FOLDER"
        )
    return kwargs


def _named_paths(items: list[str]) -> dict[str, str]:
    """``NAME=SPEC`` items as a dict, every spec read (an error names it) before any work."""
    from sb3_synagent.motion.paths import check_path

    out = {}
    for item in items:
        name, sep, spec = item.partition("=")
        if not sep or not name or not spec:
            raise ValueError(f"--paths: {item!r} is not NAME=SPEC (e.g. fwd=line:1,0)")
        try:
            check_path(spec)
        except ValueError as exc:
            raise ValueError(f"--paths {name}: {exc}") from None
        out[name] = spec
    return out


def cmd_eval_control(args: argparse.Namespace) -> int:
    from sb3_synagent.envs import make_scene
    from sb3_synagent.eval.actors import ZeroAction
    from sb3_synagent.eval.control import evaluate_control, trained_clips
    from sb3_synagent.eval.imitation import eval_kwargs
    from sb3_synagent.pipeline.steering import write_tables
    from sb3_synagent.training.pretrained import resolve
    from sb3_synagent.training.runs import RunInfo, actor_from_run

    paths = _named_paths(args.paths)
    if args.path_set is not None:
        from sb3_synagent.eval.steering import PATH_SETS

        clash = sorted(set(paths) & set(PATH_SETS[args.path_set]))
        if clash:
            raise ValueError(f"--paths {clash[0]}: a name of --path-set {args.path_set}'s")
        paths.update(PATH_SETS[args.path_set])
    runs = [resolve(m) for m in args.model]
    infos = [RunInfo.read(r) for r in runs]
    first = _scene_kwargs(infos[0].env_kwargs, args, runs[0])
    trained = trained_clips(infos[0].env_kwargs, first["dataset"])
    episodes = {}
    for model, run, info in zip(args.model, runs, infos):
        # each run in a scene of its own task (the student's trajectory observation, the
        # baseline's goal one), all on the first run's clips
        kwargs = {**eval_kwargs(info.env_kwargs), "dataset": first["dataset"]}
        kwargs["clips"] = first.get("clips")
        env = make_scene(info.env_id, **kwargs)
        if env.config.task not in ("trajectory", "goal"):
            raise ValueError(f"{run}: not a trajectory- or goal-task run ({info.env_id})")
        actor = actor_from_run(run, env, str(model), device=args.device)
        episodes[str(model)] = evaluate_control(
            env,
            actor,
            None,
            paths,
            args.speed,
            args.hold,
            args.accel,
            progress=True,
            trained=trained,
        )
        env.close()
    if args.zero:
        env = make_scene(infos[0].env_id, **first)
        episodes["zero action"] = evaluate_control(
            env, ZeroAction(), None, paths, args.speed, args.hold, args.accel, trained=trained
        )
        env.close()
    out = args.out or default_out(runs[0], "control")
    write_tables(episodes, Path(out), args.threshold)
    print(Path(f"{out}.md").read_text(), end="")
    print("\nPer kind of path:\n\n" + Path(f"{out}.kinds.md").read_text(), end="")
    print(f"tables: {out}.csv / .json / .md / .kinds.md / .starts.md, bars: {out}.png")
    return 0
