"""Does a trajectory policy read its condition? From one start state, told each route.

Every clip of the given datasets must begin where ``--start`` (a clip of the first dataset)
begins (the generator's ``--branches`` / ``--branch-speeds`` make such clips: one state, many
routes). The policy acts from ``--start``'s first frame, told each clip's object path in turn;
the figures: the final 2-D distance to that route's end (told it), the distance from where it
ends when told ``--start``'s own route (a policy that ignores its condition ends there whatever
it is told), the zero-action policy's, and how far the object moved, told each route. Teachers
off, z at its posterior mean.

    python benchmarks/steering.py RUN --start CLIP DATASET [DATASET ...] [--threshold 0.3]
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from sb3_synagent.envs import make_scene
from sb3_synagent.eval.actors import ZeroAction
from sb3_synagent.eval.control import run_control_episode
from sb3_synagent.eval.imitation import eval_kwargs
from sb3_synagent.training.runs import RunInfo, actor_from_run


def routes(info: RunInfo, datasets: list[str]) -> tuple[list, dict[str, tuple[str, np.ndarray]]]:
    """The scenes of ``datasets`` (every clip) and each clip's object path per control step."""
    envs, out = [], {}
    for d in datasets:
        env = make_scene(
            info.env_id, **eval_kwargs({**info.env_kwargs, "dataset": d, "clips": None})
        )
        for clip in env.clip_names:
            env.reset(options={"clip": clip, "start": 0})
            out[clip] = (d, env.ref.object_pos.copy())
        envs.append(env)
    return envs, out


def final_xy(env, actor, start: str, path: np.ndarray | None) -> tuple[np.ndarray, int]:
    ep = run_control_episode(env, actor, start, path=path)
    return env.reader.read().object_pos[:2].copy(), ep.steps


def travel(run: str, dataset: str, clip: str) -> None:
    """The object's distance from its start, the policy's against the reference's."""
    info = RunInfo.read(run)
    env = make_scene(info.env_id, **eval_kwargs({**info.env_kwargs, "dataset": dataset}))
    actor = actor_from_run(run, env)
    obs, _ = env.reset(options={"clip": clip, "start": 0})
    start, rows = env.reader.read().object_pos[:2].copy(), []
    for t in range(1, env.ref.n_steps):
        obs, _, term, trunc, _ = env.step(actor(env, obs))
        if t % 6 == 0:
            moved = np.linalg.norm(env.reader.read().object_pos[:2] - start)
            rows.append(
                f"{t}: {moved:.2f} / {np.linalg.norm(env.ref.object_pos[t, :2] - start):.2f}"
            )
        if any(term.values()) or any(trunc.values()):
            break
    print(f"{run} on {clip}, step: object moved / reference moved (m): " + ", ".join(rows))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", help="a trajectory-task run folder (or pretrained:<name>)")
    p.add_argument("datasets", nargs="+", help="the first: the run's clips; the rest: held out")
    p.add_argument("--start", required=True, help="the clip of the first dataset to start from")
    p.add_argument("--threshold", type=float, default=0.3, help="metres of success")
    p.add_argument(
        "--teacher",
        default=None,
        help="also an imitation run (the teacher) on --start in its own scene: how far it "
        "moves the object against its reference, every 6 steps",
    )
    args = p.parse_args()
    warnings.simplefilter("ignore")
    info = RunInfo.read(args.run)
    envs, paths = routes(info, args.datasets)
    env = envs[0]
    if args.start not in env.clip_names:
        raise SystemExit(f"--start {args.start!r} is not a clip of {args.datasets[0]}")
    actor = actor_from_run(args.run, env, "student")
    zero = ZeroAction()
    start_xy = paths[args.start][1][0, :2]
    apart = {c: float(np.linalg.norm(q[0, :2] - start_xy)) for c, (_, q) in paths.items()}
    far = {c: d for c, d in apart.items() if d > 0.01}
    if far:
        clip, d = next(iter(far.items()))
        raise SystemExit(f"{clip} starts {d:.3f} m from {args.start}: not one start state")
    own_end, _ = final_xy(env, actor, args.start, None)
    print(f"{args.run}, from the first state of {args.start}; distances in metres")
    print("| route | set | told it: dist | steps | moved | told the start's route: dist | zero |")
    print("|---|---|---|---|---|---|---|")
    rows = []
    for clip, (d, path) in paths.items():
        end, steps = final_xy(env, actor, args.start, path)
        zend, _ = final_xy(env, zero, args.start, path)
        goal = path[-1, :2]
        row = (
            d,
            float(np.linalg.norm(end - goal)),
            float(np.linalg.norm(own_end - goal)),
            float(np.linalg.norm(zend - goal)),
        )
        rows.append(row)
        moved = float(np.linalg.norm(end - start_xy))
        route = float(np.linalg.norm(goal - start_xy))
        print(
            f"| {clip} | {d} | {row[1]:.2f} | {steps} | {moved:.2f} (route {route:.2f}) "
            f"| {row[2]:.2f} | {row[3]:.2f} |"
        )
    if args.teacher:
        travel(args.teacher, args.datasets[0], args.start)
    for d in args.datasets:
        sel = np.array([r[1:] for r in rows if r[0] == d])
        told, base, z = sel.mean(0)
        ok = (sel < args.threshold).mean(0) * 100
        print(
            f"{d}: {len(sel)} routes; mean dist told it {told:.3f} ({ok[0]:.0f} % within "
            f"{args.threshold} m), told the start's route {base:.3f} ({ok[1]:.0f} %), "
            f"zero action {z:.3f} ({ok[2]:.0f} %)"
        )


if __name__ == "__main__":
    main()
