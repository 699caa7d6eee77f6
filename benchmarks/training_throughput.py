"""MAPPO training throughput of this checkout against another commit, in one run.

The same scenes (4 duplicated-agent imitation scenes x 2 agents, no fingers), the same policy
and PPO settings (below), this machine: each measurement is a fresh process timing
``--updates`` PPO updates after a one-rollout warm-up (compiled kernels, first resets), run
alternately for the baseline commit (checked out in a temporary git worktree, the package
imported from there) and for this checkout, ``--runs`` times each. Per measurement it prints
agent-steps/s and where the wall time went:

- physics: seconds inside ``Scene.step`` (``mj_step`` x substeps and the body kinematics),
  summed over the threads that ran it, as a share of wall time (over 100 % only if physics
  ran on several cores at once);
- observation + reward: ``CoopManipulationEnv.evaluate``;
- the rest of the environment step (VecEnv bookkeeping, actions, resets);
- policy inference and the rollout buffer: the rollout outside the environment step;
- the PPO update.

    python benchmarks/training_throughput.py [--baseline a549784] [--runs 3] [--updates 3]
        [--threads N] [--processes P]   # this checkout's physics threads, scene processes
                                        # (default: its own defaults)

With ``--processes P`` this checkout splits its scenes across P processes, the policy acting
in each (``sb3_synagent.algos.sharded_rollout``); the time split then covers this process's
scenes only (the others step in their own processes, at the same time), and its environment
step includes this process's forward pass and its wait for the others.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ENV = "SynAgent/DuoImitation-v0"
SCENES = 4
HP = {
    "n_steps": 256,
    "batch_size": 1024,
    "n_epochs": 5,
    "learning_rate": 1e-4,
    "policy_kwargs": {"net_arch": {"pi": [256, 256], "vf": [256, 256]}, "log_std_init": -1.6},
}
#: ``main`` before issue 12 (1/120 s x 4 substeps, the scenes stepped one after another)
BASELINE = "a549784"


class Timer:
    """Wraps methods to add up the seconds spent in them (thread-safe enough: a float add)."""

    def __init__(self):
        self.total: dict[str, float] = {}
        self._undo = []

    def wrap(self, owner, name: str, label: str) -> None:
        original = getattr(owner, name)
        self.total.setdefault(label, 0.0)

        @functools.wraps(original)
        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                self.total[label] += time.perf_counter() - start

        setattr(owner, name, timed)
        self._undo.append((owner, name, original))

    def undo(self) -> None:
        for owner, name, original in reversed(self._undo):
            setattr(owner, name, original)
        self._undo.clear()


def time_updates(model, vec, updates: int) -> float:
    """Agent-steps/s of ``updates`` rollouts + updates of ``model`` after a one-rollout
    warm-up (compiled kernels, first resets); closes ``vec``."""
    model.learn(model.n_steps * vec.num_envs)
    steps = updates * model.n_steps * vec.num_envs
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    rate = steps / (time.perf_counter() - start)
    vec.close()
    return rate


def measure(root: str, updates: int, threads: int | None, processes: int | None = None) -> dict:
    """One measurement in this process, with whichever ``sb3_synagent`` it imports."""
    import torch

    import sb3_synagent
    from sb3_synagent.algos import MAPPO
    from sb3_synagent.envs import CoopManipulationEnv
    from sb3_synagent.sim.scene import Scene
    from sb3_synagent.wrappers import make_selfplay_env

    kwargs = {"dataset": root, "action_mode": "residual"}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if processes is not None:
            vec = make_selfplay_env(ENV, SCENES, kwargs, 0, threads, processes)
        elif threads is not None:
            vec = make_selfplay_env(ENV, SCENES, kwargs, 0, threads)
        else:
            vec = make_selfplay_env(ENV, SCENES, kwargs, 0)
    model = MAPPO("CentralValuePolicy", vec, seed=0, device="cpu", **HP)
    model.learn(model.n_steps * vec.num_envs)
    timer = Timer()
    timer.wrap(Scene, "step", "physics")
    timer.wrap(CoopManipulationEnv, "evaluate", "observation + reward")
    timer.wrap(vec, "step_wait", "environment step")
    if hasattr(vec, "act_async"):  # the policy acting in the shards: the step of this process
        timer.wrap(vec, "act_async", "environment step")
    timer.wrap(model, "collect_rollouts", "rollout")
    timer.wrap(model, "train", "update")
    steps = updates * model.n_steps * vec.num_envs
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    wall = time.perf_counter() - start
    timer.undo()
    vec.close()
    t = timer.total
    physics_inside = min(t["physics"], t["environment step"])  # threads may overlap others
    import sb3_synagent.wrappers.selfplay as selfplay

    return {
        "modules": [
            sb3_synagent.__file__,
            selfplay.__file__,
            sys.modules[MAPPO.__module__].__file__,
        ],
        "torch_threads": torch.get_num_threads(),
        "agent_steps_per_s": steps / wall,
        "shares": {
            "physics": t["physics"] / wall,
            "observation + reward": t["observation + reward"] / wall,
            "rest of env step": max(
                t["environment step"] - physics_inside - t["observation + reward"], 0.0
            )
            / wall,
            "policy inference + buffer": (t["rollout"] - t["environment step"]) / wall,
            "PPO update": t["update"] / wall,
        },
    }


def _worktree(rev: str, where: Path) -> Path:
    path = where / f"baseline-{rev}"
    subprocess.run(
        ["git", "-C", str(ROOT), "worktree", "add", "--detach", str(path), rev],
        check=True,
        capture_output=True,
    )
    return path


def _overlay(tree: Path, where: Path) -> Path:
    """A folder to put on ``PYTHONPATH`` that imports ``sb3_synagent`` wholly from ``tree``:
    its package with ``wrappers/`` and ``callbacks/`` linked in where ``setup.cfg``'s
    ``package_dir`` puts them (the editable install would map those two to this checkout)."""
    pkg = where / "sb3_synagent"
    pkg.mkdir(parents=True)
    for entry in (tree / "sb3_synagent").iterdir():
        if entry.name != "__pycache__":
            (pkg / entry.name).symlink_to(entry)
    for sub in ("wrappers", "callbacks"):
        (pkg / sub).symlink_to(tree / sub)
    return where


def _measure_in(
    tree: Path, root: str, updates: int, threads: int | None, processes: int | None
) -> dict:
    """A fresh process measuring the package of ``tree``."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--_measure", root]
    cmd += ["--updates", str(updates)]
    if threads is not None:
        cmd += ["--threads", str(threads)]
    if processes is not None:
        cmd += ["--processes", str(processes)]
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "PYTHONPATH": str(_overlay(tree, Path(tmp)))}
        done = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True)
        if done.returncode:
            raise RuntimeError(f"measurement in {tree} failed:\n{done.stderr[-3000:]}")
        result = json.loads(done.stdout.strip().splitlines()[-1])
        for module in result["modules"]:  # resolved through the overlay's links
            if not Path(module).resolve().is_relative_to(tree.resolve()):
                raise RuntimeError(f"measured {module}, not a file of {tree}")
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default=BASELINE, help="the commit to compare against")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--updates", type=int, default=3)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument(
        "--processes",
        type=int,
        default=None,
        help="this checkout's scene processes (with MAPPO the policy acts in each)",
    )
    parser.add_argument("--_measure", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args._measure:
        print(json.dumps(measure(args._measure, args.updates, args.threads, args.processes)))
        return
    from sb3_synagent.motion.synthetic import synthesize

    with tempfile.TemporaryDirectory() as tmp:
        root = f"{tmp}/bench"
        synthesize(root, seed=0, subjects=["agent"], solo_per_subject=2, pairs=0)
        base = _worktree(args.baseline, Path(tmp))
        print(
            f"MAPPO, {SCENES} scenes x 2 agents, {HP['n_steps']} steps per rollout, "
            f"{args.updates} updates; baseline {args.baseline} against this checkout"
        )
        print(
            "| run | code | agent-steps/s | physics | observation + reward | rest of env step "
            "| policy + buffer | PPO update |\n|---|---|---|---|---|---|---|---|"
        )
        rates: dict[str, list[float]] = {"baseline": [], "this checkout": []}
        try:
            for run in range(1, args.runs + 1):
                for name, tree, threads, processes in (
                    ("baseline", base, None, None),
                    ("this checkout", ROOT, args.threads, args.processes),
                ):
                    r = _measure_in(tree, root, args.updates, threads, processes)
                    rates[name].append(r["agent_steps_per_s"])
                    shares = " | ".join(f"{100 * v:.1f} %" for v in r["shares"].values())
                    print(
                        f"| {run} | {name} | {r['agent_steps_per_s']:,.0f} | {shares} |",
                        flush=True,
                    )
        finally:
            subprocess.run(
                ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)],
                capture_output=True,
            )
        old, new = rates["baseline"], rates["this checkout"]
        print(
            f"\nmean agent-steps/s: baseline {sum(old) / len(old):,.0f}, this checkout "
            f"{sum(new) / len(new):,.0f} ({sum(new) / sum(old):.2f}x); slowest new / fastest "
            f"old {min(new) / max(old):.2f}x"
        )


if __name__ == "__main__":
    main()
