"""A perfect tracker: the simulated state set to the reference at every step."""

import pytest

from sb3_synagent.envs import CoopManipulationEnv, EnvConfig


def _penetrating(env, depth=0.0) -> bool:
    """Some agent geom overlaps the object in the current (reference) state."""
    d, sc = env.scene.data, env.scene
    for k in range(d.ncon):
        c = d.contact[k]
        if (sc.is_object_geom[c.geom1] or sc.is_object_geom[c.geom2]) and c.dist < -depth:
            other = c.geom2 if sc.is_object_geom[c.geom1] else c.geom1
            if sc.geom_agent[other] >= 0:
                return True
    return False


@pytest.mark.parametrize(
    "n,duplicate", [(1, False), (2, False), (2, True)], ids=["solo", "pair", "duplicated"]
)
def test_replay_has_zero_deviation_and_unit_factors(agent_dataset, n, duplicate):
    env = CoopManipulationEnv(EnvConfig(str(agent_dataset.root), n_agents=n, duplicate=duplicate))
    checked = clean = 0
    for clip in env.clip_names:
        env.reset(seed=0, options={"clip": clip, "start": 0})
        for t in range(env.ref.n_steps):
            _, _, factors, reason = env.replay(t)
            assert reason is None, f"{clip} frame {t}: a perfect tracker terminated ({reason})"
            overlap = _penetrating(env)
            for f in factors:
                assert f["dev/body_pos"] < 1e-5 and f["dev/object_pos"] < 1e-10
                assert f["dev/body_rot"] < 1e-3 and f["dev/ig"] < 1e-3
                assert f["dev/object_rot"] < 1e-8 and f["dev/object_vel"] < 1e-8
                assert f["reward/imitation"] > 0.98
                if not overlap:
                    assert f["reward/contact"] > 0.98, (clip, t)
                    assert f["reward/energy"] > 0.98, (clip, t)
            checked += 1
            clean += not overlap
    # the synthetic generator's arms still brush some objects (see the README): measured here
    assert clean / checked > 0.5, f"only {clean} of {checked} reference frames free of overlap"
