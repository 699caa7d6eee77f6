"""Every observation term, the interaction graph, the imitation reward and the termination
rules as batched torch (:mod:`sb3_synagent.envs.terms.batched`) against the numba ones, term by
term, on 20 states of a two-person carry (contacts included), float32 tolerance."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest
import torch as th

from sb3_synagent.envs import make_scene
from sb3_synagent.envs.terms import batched, kernels
from sb3_synagent.envs.terms.observations import OBSERVATION_TERMS, ObsContext, compose

ATOL = 2e-5  # float32 arithmetic on numbers of order 1-10 (m, m/s, rad)


def _states(env, n: int, seed: int, ahead: int = 0):
    """``n`` (state, ctx, contact, forces) of random frames, after ``ahead`` PD steps each
    (so velocities and contacts are the simulator's own, not only the reference's)."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        clip = env.clip_names[k % len(env.clip_names)]
        env.reset(options={"clip": clip, "start": 0})
        env.reset(options={"clip": clip, "start": int(rng.integers(0, env.ref.n_steps - 4))})
        for _ in range(ahead):
            env.step_array(env.reference_action())
        state = env.reader.read()
        _, ctx, contact, forces = env._observe_state(state)
        out.append((state, ctx, contact, forces, env.t))
    return out


def _stack(ctxs: list[ObsContext]) -> dict[str, th.Tensor]:
    out = {}
    for f in fields(ObsContext):
        values = [getattr(c, f.name) for c in ctxs]
        if f.name.startswith("_") or values[0] is None:
            continue
        out[f.name] = th.as_tensor(np.stack(values), dtype=th.float64)
    for name in ("body", "object", "next_body", "next_object"):
        out[f"{name}_mat"] = th.as_tensor(np.stack([c.mat(name) for c in ctxs]))
    return out


@pytest.fixture(scope="module", params=["SynAgent/PairImitation-v0", "SynAgent/PairTrajectory-v0",
                                        "SynAgent/PairGoal-v0"])  # fmt: skip
def scene_states(request, agent_dataset):
    clips = [e.name for e in agent_dataset.clips if e.n_agents == 2]
    env = make_scene(request.param, dataset=str(agent_dataset.root), clips=clips, hands="none")
    states = _states(env, 10, seed=0) + _states(env, 10, seed=1, ahead=3)
    yield env, states
    env.close()


def test_every_observation_term_equals_the_numba_one(scene_states):
    env, states = scene_states
    ctxs = [s[1] for s in states]
    assert sum(float(s[2].sum()) for s in states) > 0, "some states touch the object"
    stacked = {k: v.float() for k, v in _stack(ctxs).items()}
    for name, term in OBSERVATION_TERMS.items():
        if any(not batched_has(stacked, need) for need in term.needs):
            continue
        got = batched.term(stacked, name).double().numpy()
        want = np.stack([compose(c, (name,)) for c in ctxs])
        assert got.shape == want.shape, name
        assert np.allclose(got, want, atol=ATOL), (name, np.abs(got - want).max())
    names = env.obs_names
    got = batched.compose(stacked, names).double().numpy()
    assert np.allclose(got, np.stack([compose(c, names) for c in ctxs]), atol=ATOL)


def batched_has(ctx, need: str) -> bool:
    return need in ctx or need.replace("_quat", "_mat") in ctx


def test_the_interaction_graph_equals_the_surface_index(scene_states):
    env, states = scene_states
    surface = th.as_tensor(env.scene.object.surface_points)
    pos = th.as_tensor(np.stack([s[0].body_pos for s in states]))
    opos = th.as_tensor(np.stack([s[0].object_pos for s in states]))
    omat = th.as_tensor(np.stack([s[0].object_mat for s in states]))
    vec, dist = batched.gaps(pos, opos, omat, surface, chunk=37)
    for k, s in enumerate(states):
        want, want_d = env._surface.gaps(s[0].body_pos, s[0].object_pos, s[0].object_mat)
        assert np.allclose(vec[k].numpy(), want, atol=1e-9)
        assert np.allclose(dist[k].numpy(), want_d, atol=1e-9)


def test_the_imitation_reward_and_terminations_equal_the_numba_ones(scene_states):
    env, states = scene_states
    ref, c = env.ref, env.config
    rows = []
    ctx_b = {k: [] for k in ("cur", "ref")}
    cur_names = ("body_pos", "body_quat", "body_linvel", "body_angvel", "object_pos",
                 "object_quat", "object_linvel", "object_angvel")  # fmt: skip
    weights = {"lam": th.as_tensor(env._lambdas), "near_object": c.reward.near_object,
               "contact": c.reward.contact, "joint_vel": c.reward.joint_vel,
               "force": c.reward.force}  # fmt: skip
    labels, contacts, jv, forces = [], [], [], []
    for state, ctx, contact, force, t in states:
        r = {n: getattr(ref, n)[t] for n in cur_names} | {"ig": ref.ig[t]}
        cur = {n: getattr(state, n) for n in cur_names} | {"ig": ctx.ig}
        args = [x for n in cur_names for x in (cur[n], r[n])][:8]
        table = kernels.imitation_reward(
            *args, ctx.ig, ref.ig[t], *[x for n in cur_names[4:] for x in (cur[n], r[n])],
            ref.contact[t], contact, state.joint_vel, force, env._lambdas, c.reward.near_object,
            c.reward.contact, c.reward.joint_vel, c.reward.force,
        )  # fmt: skip
        rows.append(table)
        ctx_b["cur"].append(cur)
        ctx_b["ref"].append(r)
        labels.append(ref.contact[t])
        contacts.append(contact)
        jv.append(state.joint_vel)
        forces.append(force)
    stack = lambda xs: {k: th.as_tensor(np.stack([x[k] for x in xs])) for k in xs[0]}  # noqa: E731
    cur, rr = stack(ctx_b["cur"]), stack(ctx_b["ref"])
    got = batched.imitation_reward(
        cur, rr, th.as_tensor(np.stack(labels)), th.as_tensor(np.stack(contacts)),
        th.as_tensor(np.stack(jv)), th.as_tensor(np.stack(forces)), weights,
    )  # fmt: skip
    assert np.allclose(got.numpy(), np.stack(rows), rtol=1e-6, atol=1e-9)
    _check_terminations(states, ref, th.as_tensor(np.stack(contacts)))


def _check_terminations(states, ref, contacts):
    """The rules at thresholds chosen so that each fires on some of the states."""
    rng = np.random.default_rng(5)
    ts = [s[4] for s in states]
    root = np.stack([s[0].body_pos[:, 0, 2] for s in states])
    pos = np.stack([s[0].body_pos for s in states])
    opos = np.stack([s[0].object_pos for s in states])
    obj_err = np.linalg.norm(opos - ref.object_pos[ts], axis=-1)
    body_err = np.linalg.norm(pos - ref.body_pos[ts], axis=-1).mean(-1).max(-1)
    labels = np.stack([ref.contact[t] for t in ts])[..., :3]
    hand = contacts.numpy()[..., :3]
    settings = [  # root_min, object_limit, body_limit, hand_limit
        (np.median(root), np.inf, np.inf, 99),
        (0.0, np.median(obj_err), np.inf, 99),
        (0.0, np.inf, np.median(body_err), 99),
        (0.0, np.inf, np.inf, 0),
    ]
    seen = set()
    for root_min, object_limit, body_limit, hand_limit in settings:
        counters = rng.integers(0, 3, (len(states), pos.shape[1]))
        want, want_counters = [], []
        for k, t in enumerate(ts):
            counter = counters[k].copy()
            want.append(kernels.first_termination(
                root[k], root_min, opos[k], ref.object_pos[t], object_limit, pos[k],
                ref.body_pos[t], body_limit, labels[k], hand[k], counter, hand_limit, True,
            ))  # fmt: skip
            want_counters.append(counter)
        code, counter = batched.first_termination(
            th.as_tensor(root), root_min, th.as_tensor(opos),
            th.as_tensor(ref.object_pos[ts]), object_limit, th.as_tensor(pos),
            th.as_tensor(ref.body_pos[ts]), body_limit, th.as_tensor(labels),
            th.as_tensor(hand), th.as_tensor(counters), hand_limit, True,
        )  # fmt: skip
        assert code.tolist() == want
        assert np.array_equal(counter.numpy(), np.stack(want_counters))
        seen |= set(want)
    assert seen >= {0, 1, 2, 3}, seen
