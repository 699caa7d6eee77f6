"""How far MuJoCo Warp's physics is from C MuJoCo's, on reference states of a dataset's clips.

Each of K states (a clip's reference at a random frame, rounded to float32, the precision of
MuJoCo Warp) is stepped under open-loop PD tracking of the reference (the controls C MuJoCo
was given, replayed in every world) by C MuJoCo and by MuJoCo Warp; printed: body-position
differences after 10, 30 and 90 control steps (root, object, every body: median, 95th
percentile, max), beside C MuJoCo against itself started 1e-7 m / rad away (the floor:
how far a float32 rounding alone carries these contact-rich states).

    python benchmarks/warp_physics.py --dataset DATA [--env ID] [--clips C ...] [--worlds 8]
        [--device cpu]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from sb3_synagent.envs import make_scene
from sb3_synagent.sim.warp_batch import WarpWorlds

STEPS = (10, 30, 90)


def reference_rollout(env, clip: str, start: int, steps: int, jitter: float = 0.0, seed: int = 0):
    """C MuJoCo from the clip's reference state at ``start`` (float32-rounded, then moved by
    ``jitter`` where > 0) under PD tracking of the reference: the start state, the controls
    and the body positions after every control step."""
    env.reset(options={"clip": clip, "start": start})
    sc = env.scene
    d = sc.data
    d.qpos[:] = d.qpos.astype(np.float32)
    d.qvel[:] = d.qvel.astype(np.float32)
    if jitter > 0:
        d.qpos[:] += jitter * np.random.default_rng(seed).standard_normal(d.qpos.shape)
    sc.forward()
    q0, v0 = d.qpos.copy(), d.qvel.copy()
    ctrls, xpos = [], []
    for _ in range(steps):
        env.apply_actions(env.reference_action())
        d.ctrl[:] = d.ctrl.astype(np.float32)
        ctrls.append(d.ctrl.copy())
        env.conclude(sc.step(env.config.substeps))
        xpos.append(d.xpos.copy())
    return q0, v0, np.array(ctrls), np.array(xpos)


def starts(env, n: int, seed: int) -> list[tuple[str, int]]:
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        clip = env.clip_names[k % len(env.clip_names)]
        env.reset(options={"clip": clip, "start": 0})
        out.append((clip, int(rng.integers(0, max(env.ref.n_steps - 2, 1)))))
    return out


def compare(env, picks, steps: int, device: str = "cpu"):
    """``(warp - C, C' - C)`` body-position differences ``(K, steps, nbody)`` in metres."""
    runs = [reference_rollout(env, c, s, steps) for c, s in picks]
    jittered = [reference_rollout(env, c, s, steps, 1e-7, k) for k, (c, s) in enumerate(picks)]
    worlds = WarpWorlds(env.scene, len(picks), device)
    worlds.set_state(np.arange(len(picks)), [r[0] for r in runs], [r[1] for r in runs])
    out = np.zeros((len(picks), steps, env.scene.model.nbody, 3))
    for j in range(steps):
        worlds.set_ctrl(np.stack([r[2][j] for r in runs]))
        worlds.step(env.config.substeps)
        out[:, j] = worlds.numpy("xpos")
    ref = np.stack([r[3] for r in runs])
    floor = np.stack([r[3] for r in jittered])
    return np.linalg.norm(out - ref, axis=-1), np.linalg.norm(floor - ref, axis=-1)


def summary(err: np.ndarray, roots: list[int], obj: int) -> str:
    e = err[:, :, 1:]
    return (
        f"root {err[:, :, roots].max() * 1e3:8.2f}  object {err[:, :, obj].max() * 1e3:8.2f}  "
        f"bodies median {np.median(e) * 1e3:7.2f}  p95 {np.percentile(e, 95) * 1e3:8.2f}  "
        f"max {e.max() * 1e3:8.2f} mm"
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--dataset", required=True)
    p.add_argument("--env", default="SynAgent/PairImitation-v0")
    p.add_argument("--clips", nargs="+", default=None, help="clips of one object (default all)")
    p.add_argument("--worlds", type=int, default=8)
    p.add_argument("--device", default="cpu")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    extra = {"clips": args.clips} if args.clips else {}
    env = make_scene(args.env, dataset=args.dataset, hands="none", **extra)
    picks = starts(env, args.worlds, args.seed)
    t0 = time.perf_counter()
    warp, floor = compare(env, picks, max(STEPS), args.device)
    sc = env.scene
    roots = [a.body_ids[0] for a in sc.agents]
    print(f"{args.worlds} reference states of {args.dataset} ({time.perf_counter() - t0:.0f} s)")
    for n in STEPS:
        at, ob = slice(n - 1, n), sc.object_body
        print(f"after {n:3d} control steps, warp vs C: {summary(warp[:, at], roots, ob)}")
        print(f"                 C 1e-7 away vs C: {summary(floor[:, at], roots, ob)}")


if __name__ == "__main__":
    main()
