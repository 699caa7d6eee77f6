"""Layer 4, Stage III's pieces: a trajectory scene with its observation groups, a cVAE student
trained a few PPO steps on it, then told to carry the object along a commanded arc."""

import tempfile
import warnings
from pathlib import Path

from sb3_synagent.algos import MAPPO
from sb3_synagent.envs import make_scene
from sb3_synagent.eval import PolicyActor, ZeroAction
from sb3_synagent.eval.control import run_control_episode
from sb3_synagent.motion.synthetic import synthesize
from sb3_synagent.wrappers import make_selfplay_env

root = Path(tempfile.mkdtemp()) / "pairs"
synthesize(root, seed=1, subjects=["agent"], solo_per_subject=0, pairs=1)
scene_kwargs = {
    "dataset": str(root),
    "hands": "none",
    "action_mode": "absolute",  # a residual action would add to the reference it must not see
    "absolute_scale": 0.25,
    "teacher_obs_terms": "imitation",  # what DAgger's teachers read, on the same state
    "condition_terms": ["trajectory"],  # the next 10 object positions, the cVAE's condition
}
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    vec = make_selfplay_env("SynAgent/PairTrajectory-v0", 2, scene_kwargs, seed=0)
for key, space in vec.observation_space.spaces.items():
    print(f"slot group {key!r}: {space.shape[0]} values")

student = MAPPO(
    "CVAEPolicy",
    vec,
    n_steps=32,
    batch_size=64,
    n_epochs=1,
    seed=0,
    policy_kwargs={
        "latent_dim": 8,
        "encoder_arch": [64],
        "net_arch": [64],
        "kl_coef": [0.01, 0.01],
    },
)
student.learn(2 * 32 * vec.num_envs)
print(f"KL to the prior {student.logger.name_to_value['train/kl']:.3f}, "
      f"its weight {student.policy_term_weight('kl')}")  # fmt: skip

scene = make_scene("SynAgent/PairTrajectory-v0", **scene_kwargs, random_start=False)
clip = scene.clip_names[0]
for actor in (ZeroAction(), PolicyActor(student.policy, name="student (barely trained)")):
    ep = run_control_episode(scene, actor, clip, "arc:1,45", "arc")
    print(f"{actor.name}: {ep.steps} of {ep.planned} steps ({ep.termination}), the object "
          f"{ep.final_dist_2d:.2f} m from the arc's end")  # fmt: skip
