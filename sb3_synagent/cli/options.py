"""Options shared by several sub-commands."""

from __future__ import annotations

import argparse
import math
from pathlib import Path


def parse_env_kwargs(items: list[str]) -> dict:
    """``key:value`` pairs, each value read as YAML (never evaluated as Python)."""
    import yaml

    out = {}
    for item in items:
        key, sep, value = item.partition(":")
        if not sep or not key:
            raise ValueError(f"--env-kwargs: '{item}' is not KEY:VALUE")
        out[key] = yaml.safe_load(value)
    return out


def add_env_kwargs(parser, help_text: str | None = None) -> None:
    """``--env-kwargs KEY:VALUE ...``, read by :func:`parse_env_kwargs`."""
    parser.add_argument("--env-kwargs", nargs="*", default=[], metavar="KEY:VALUE", help=help_text)


def _number(kind: type, low: float, strict: bool, what: str):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not {what}") from None
        if not math.isfinite(value) or value < low or (strict and value == low):
            raise argparse.ArgumentTypeError(f"'{text}' is not {what}")
        return value

    parse.__name__ = what  # argparse names the type in its message
    return parse


#: argparse types that refuse 0 and negative values (instead of silently ignoring them)
positive_int = _number(int, 0, True, "a positive integer")
nonnegative_int = _number(int, 0, False, "an integer >= 0")
positive_float = _number(float, 0.0, True, "a positive number")
nonnegative_float = _number(float, 0.0, False, "a number >= 0")


def pace(name: str):
    """The argparse type of pace option ``name``: a number within its range
    (:data:`~sb3_synagent.motion.paths.PACE`), else an error naming the range."""

    def parse(text: str) -> float:
        from sb3_synagent.motion.paths import pace_error

        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
        why = pace_error(name, value)
        if why:
            raise argparse.ArgumentTypeError(why.replace(f"{name} = {value}", f"'{text}'"))
        return value

    parse.__name__ = f"{name} value"
    return parse


def add_pace_options(parser) -> None:
    """How a commanded path is walked (:func:`~sb3_synagent.motion.paths.sample_path`):
    ``--speed``, ``--accel`` and ``--hold``, each within its range."""
    parser.add_argument(
        "--speed", type=pace("speed"), default=0.5, help="m/s along a commanded path"
    )
    parser.add_argument(
        "--accel",
        type=pace("accel"),
        default=0.0,
        help="m/s^2: a commanded path starts from rest and speeds up at this rate to --speed "
        "(what a carried object can follow; a synthetic route with ACCEL starts so); 0: at "
        "--speed from the first step",
    )
    parser.add_argument(
        "--hold", type=pace("hold"), default=1.0, help="seconds a commanded path's end is held"
    )


def add_stage_options(parser, stage: str, config_help: str) -> None:
    """What every ``synagent stageN`` takes: ``--config``, ``--out``, ``--seed`` and
    ``--overwrite`` (``stage``: its name in the help, e.g. ``Stage II``)."""
    parser.add_argument("--config", required=True, type=Path, help=config_help)
    parser.add_argument(
        "--out", required=True, type=Path, help="output folder (an existing one is resumed)"
    )
    parser.add_argument("--seed", type=int, default=0)
    add_device(parser)
    parser.add_argument(
        "--dry-run",
        action="store_true",
        help="resolve and check everything (configs, teachers, datasets, paths, device), "
        "print the plan and exit: nothing is trained or written",
    )
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help="start again in an --out made with other settings (removes only the "
        f"folder's own {stage} files)",
    )


def add_teachers(parser, help_text: str) -> None:
    """``--teachers RUN...`` of the distillation stages."""
    parser.add_argument("--teachers", required=True, nargs="+", type=Path, help=help_text)


def add_torch_threads(parser) -> None:
    parser.add_argument(
        "--torch-threads",
        type=positive_int,
        default=None,
        metavar="N",
        help="threads torch may use (default: torch's choice; on 2 cores, 1 "
        "was faster: the environment then keeps a core)",
    )
    parser.add_argument(
        "--physics-threads",
        type=positive_int,
        default=None,
        metavar="N",
        help="threads stepping the multi-agent scenes' physics (default 2 where 2 "
        "cores are free to this process, else 1; give 1 to each of two trainings run at once)",
    )
    parser.add_argument(
        "--scene-processes",
        type=positive_int,
        default=None,
        metavar="N",
        help="processes the multi-agent scenes are split across (default 1: all in this "
        "one; the same results with any number; with MAPPO the policy acts in each, so a "
        "rollout uses as many cores)",
    )


def apply_torch_threads(args) -> None:
    if getattr(args, "torch_threads", None) is not None:
        import torch

        torch.set_num_threads(args.torch_threads)
    if getattr(args, "physics_threads", None) is not None:
        from sb3_synagent.wrappers.selfplay import set_physics_threads

        set_physics_threads(args.physics_threads)
    if getattr(args, "scene_processes", None) is not None:
        from sb3_synagent.wrappers.factory import set_scene_processes

        set_scene_processes(args.scene_processes)


def interrupted(exc: KeyboardInterrupt, command: str) -> KeyboardInterrupt:
    """A killed stage's message: where its checkpoint is, and that ``synagent <command>``
    run again continues it."""
    where = getattr(exc, "checkpoint", None)
    saved = f"checkpoint saved in {where}; " if where else ""
    return KeyboardInterrupt(
        f"interrupted: {saved}run the same 'synagent {command}' command again to continue"
    )


def add_device(parser) -> None:
    """``--device auto|cpu|cuda[:N]``, resolved when parsed
    (:func:`~sb3_synagent.training.devices.resolve_device`)."""
    from sb3_synagent.training.devices import device_option

    parser.add_argument(
        "--device",
        type=device_option,
        default="auto",
        help="where policies, teachers and updates run: auto (the GPU where torch sees one, "
        "else the CPU), cpu, cuda or cuda:N (the scenes' physics run on the CPU)",
    )


def run_stage_command(args, command: str, plan, execute) -> Path | None:
    """What every ``synagent stageN`` does with its resolved ``plan``: with ``--dry-run``
    print it and return None; else claim the folder and ``execute`` it (a Ctrl-C says how to
    continue) and return the folder."""
    from sb3_synagent.pipeline.plan import run_plan

    if args.dry_run:
        print(plan.describe(), end="")
        print(f"dry run: nothing trained or written ({command} would write {plan.out})")
        return None
    try:
        return run_plan(plan, execute, args.overwrite, progress=True)
    except KeyboardInterrupt as exc:
        raise interrupted(exc, command) from None
