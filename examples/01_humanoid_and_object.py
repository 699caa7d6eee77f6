"""Layer 1, the scene parts: our humanoid and a catalogue object, stepped in MuJoCo."""

import mujoco
import numpy as np

from sb3_synagent.body import HumanoidConfig, humanoid_model_xml
from sb3_synagent.objects import make_object, object_model_xml

# A hand-less humanoid of a taller-than-template shape: 22 bodies, 63 PD-driven hinges.
model = mujoco.MjModel.from_xml_string(
    humanoid_model_xml(HumanoidConfig(hands="none", shape=(2.0,) + (0.0,) * 9))
)
data = mujoco.MjData(model)

# PD targets of zero hold the T-pose; MuJoCo's position actuators do the PD inside the step.
for _ in range(240):
    mujoco.mj_step(model, data)
print(
    f"humanoid: {model.nu} actuators, {model.body_mass.sum():.1f} kg, "
    f"pelvis at {data.qpos[2]:.2f} m after 2 s"
)

# A catalogue object, built from convex parts, dropped on the floor.
chair = make_object("woodchair")
obj_model = mujoco.MjModel.from_xml_string(object_model_xml(chair))
obj_data = mujoco.MjData(obj_model)
for _ in range(120):
    mujoco.mj_step(obj_model, obj_data)
print(
    f"{chair.name}: {len(chair.parts)} convex parts, {chair.mass} kg, "
    f"resting speed {np.abs(obj_data.qvel).max():.1e} m/s"
)
