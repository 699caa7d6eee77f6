import mujoco
import numpy as np

from sb3_synagent.objects import make_object
from sb3_synagent.sim import Scene, SceneConfig
from sb3_synagent.sim.contacts import object_contact_forces


def test_scene_slots_and_collision_bits():
    scene = Scene(SceneConfig(n_agents=3, hands="none"), make_object("box_small"))
    m = scene.model
    assert m.nu == 3 * 63 and len(scene.agents) == 3
    for i, a in enumerate(scene.agents):
        assert a.qpos.stop - a.qpos.start == 7 + 63
        names = {m.body(int(b)).name for b in a.body_ids}
        assert all(n.startswith(f"a{i}/") for n in names)


def test_object_forces_match_mujocos_own_contact_force():
    scene = Scene(SceneConfig(n_agents=2, hands="none"), make_object("box_small"))
    m, d = scene.model, scene.data
    # sink the box into agent 1's pelvis so the solver pushes them apart
    scene.forward()
    pelvis = d.xpos[scene.agents[1].body_ids[0]].copy()
    scene.set_object_state(pelvis + np.array([0.0, 0.0, 0.15]), np.array([1.0, 0, 0, 0]))
    scene.forward()
    want = np.zeros((2, len(scene.agents[0].body_ids)))
    f6 = np.zeros(6)
    for k in range(d.ncon):
        c = d.contact[k]
        if scene.is_object_geom[c.geom1] or scene.is_object_geom[c.geom2]:
            other = c.geom2 if scene.is_object_geom[c.geom1] else c.geom1
            if scene.geom_agent[other] >= 0:
                mujoco.mj_contactForce(m, d, k, f6)
                want[scene.geom_agent[other], scene.geom_agent_body[other]] += abs(f6[0])
    got = object_contact_forces(scene)
    assert want[1].max() > 1.0 and want[0].max() == 0.0
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
