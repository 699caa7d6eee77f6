"""Does a trajectory policy read its condition? From one start state, told each route.

Every clip of the given datasets must begin where ``--start`` (a clip of the first dataset)
begins (the generator's ``--branches`` / ``--branch-speeds`` make such clips: one state, many
routes). The policy acts from ``--start``'s first frame, told each clip's object path in turn;
the figures: the final 2-D distance to that route's end (told it), the distance from where it
ends when told ``--start``'s own route (a policy that ignores its condition ends there whatever
it is told), the zero-action policy's, and how far the object moved, told each route. Teachers
off, z at its posterior mean. Per dataset, the steering gains: how far the object's end moves,
told a route instead of the start's own, as a share of how far that route's end lies from the
start route's end, across (turning) and along (speed) the start route's direction (least
squares over the routes: 1 follows the routes, 0 ignores them).

    python benchmarks/steering.py RUN --start CLIP DATASET [DATASET ...] [--threshold 0.3]
        [--teacher RUN] [--plot PNG]   # PNG: every route's path and where the object ended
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
    ends = teacher_ends(run, dataset, [clip], every=6)
    print(f"{run} on {clip}, step: object moved / reference moved (m): " + ends[clip][1])


def teacher_ends(run: str, dataset: str, clips: list[str], every: int = 0) -> dict:
    """Per clip: the imitation policy ``run`` on it from frame 0 (its own reference), the
    object's final 2-D position and, every ``every`` steps, how far it moved against the
    reference."""
    info = RunInfo.read(run)
    env = make_scene(info.env_id, **eval_kwargs({**info.env_kwargs, "dataset": dataset}))
    actor = actor_from_run(run, env)
    out = {}
    for clip in clips:
        obs, _ = env.reset(options={"clip": clip, "start": 0})
        start, rows = env.reader.read().object_pos[:2].copy(), []
        for t in range(1, env.ref.n_steps):
            obs, _, term, trunc, _ = env.step(actor(env, obs))
            if every and t % every == 0:
                moved = np.linalg.norm(env.reader.read().object_pos[:2] - start)
                ref = np.linalg.norm(env.ref.object_pos[t, :2] - start)
                rows.append(f"{t}: {moved:.2f} / {ref:.2f}")
            if any(term.values()) or any(trunc.values()):
                break
        out[clip] = (env.reader.read().object_pos[:2].copy(), ", ".join(rows))
    return out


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
        "moves the object against its reference, every 6 steps; and its steering gains on "
        "the first dataset's routes, each on its own reference",
    )
    p.add_argument(
        "--plot",
        default=None,
        help="a PNG of the routes seen from above: each path, its end, and where the object "
        "ended told it (lines join the two)",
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
    rows, shifts, drawn = [], [], []
    start_goal = paths[args.start][1][-1, :2]
    along = (start_goal - start_xy) / max(float(np.linalg.norm(start_goal - start_xy)), 1e-9)
    across = np.array([-along[1], along[0]])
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
        shifts.append((d, goal - start_goal, end - own_end))
        drawn.append((d, path[:, :2], end))
        moved = float(np.linalg.norm(end - start_xy))
        route = float(np.linalg.norm(goal - start_xy))
        print(
            f"| {clip} | {d} | {row[1]:.2f} | {steps} | {moved:.2f} (route {route:.2f}) "
            f"| {row[2]:.2f} | {row[3]:.2f} |"
        )
    if args.plot:
        plot_routes(args.plot, drawn, args.datasets, start_xy, f"{args.run} from {args.start}")
    if args.teacher:
        travel(args.teacher, args.datasets[0], args.start)
        first = [c for c, (d, _) in paths.items() if d == args.datasets[0]]
        ends = teacher_ends(args.teacher, args.datasets[0], first)
        pairs = [
            (paths[c][1][-1, :2] - start_goal, ends[c][0] - ends[args.start][0]) for c in first
        ]
        print(
            f"{args.teacher} on its own routes of {args.datasets[0]} (its reference, frame 0): "
            f"steering gain across {gain(pairs, across):.2f}, along {gain(pairs, along):.2f}"
        )
    for d in args.datasets:
        sel = np.array([r[1:] for r in rows if r[0] == d])
        told, base, z = sel.mean(0)
        ok = (sel < args.threshold).mean(0) * 100
        gains = [gain([(a, b) for dd, a, b in shifts if dd == d], axis) for axis in (across, along)]
        print(
            f"{d}: {len(sel)} routes; mean dist told it {told:.3f} ({ok[0]:.0f} % within "
            f"{args.threshold} m), told the start's route {base:.3f} ({ok[1]:.0f} %), "
            f"zero action {z:.3f} ({ok[2]:.0f} %); steering gain across {gains[0]:.2f}, "
            f"along {gains[1]:.2f}"
        )


def plot_routes(out: str, drawn: list, datasets: list[str], start: np.ndarray, title: str):
    """Each route's path (thin), its end (cross) and the object's end told it (dot), trained
    routes in blue, held-out ones in orange, from above, relative to the start."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 6))
    for d, path, end in drawn:
        color = "tab:blue" if d == datasets[0] else "tab:orange"
        rel, got = path - start, end - start
        ax.plot(rel[:, 0], rel[:, 1], color=color, lw=0.8, alpha=0.6)
        ax.plot(*rel[-1], "x", color=color)
        ax.plot(*got, "o", color=color, ms=4)
        ax.plot([rel[-1, 0], got[0]], [rel[-1, 1], got[1]], ":", color=color, lw=0.8)
    ax.plot(0, 0, "ks")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    print(f"routes drawn in {out} (x: a route's end, o: the object's end told it)")


def gain(pairs: list[tuple[np.ndarray, np.ndarray]], axis: np.ndarray) -> float:
    """Least-squares slope through 0 of the response on the shift, both projected on ``axis``
    (nan where no route is shifted along it)."""
    shift = np.array([a @ axis for a, _ in pairs])
    response = np.array([b @ axis for _, b in pairs])
    scale = float(shift @ shift)
    return float(shift @ response) / scale if scale > 1e-8 else float("nan")


if __name__ == "__main__":
    main()
