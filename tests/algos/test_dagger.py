"""DAgger-PPO on the self-play env: routing, the teacher's draws, PPO ratios, BC, save/load."""

from __future__ import annotations

import functools

import numpy as np
import pytest
import torch as th

from sb3_synagent.algos import DAggerPPO
from sb3_synagent.algos.base import distribution_and_values
from sb3_synagent.algos.schedules import LossWeights, RoundSchedule
from sb3_synagent.envs import CoopManipulationEnv, EnvConfig
from sb3_synagent.policies.frozen import PolicyActor
from sb3_synagent.policies.teachers import TeacherBank
from sb3_synagent.wrappers import SelfPlayVecEnv
from sb3_synagent.wrappers.selfplay import slot_space

CONST = {"a": 0.3, "b": -0.6}


def _vec(root):
    config = EnvConfig(str(root), n_agents=2, hands="none", duplicate=True, max_episode_steps=6)
    return SelfPlayVecEnv([functools.partial(CoopManipulationEnv, config)] * 3, threads=1)


def _bank(vec) -> TeacherBank:
    """Two teachers of constant, different mean actions; clips split between them."""
    from tests.policies.test_teachers import constant_policy

    scene = vec.scenes[0]
    clips = list(scene.clip_names)
    assert len(clips) >= 2
    space = slot_space(scene)
    teachers = {}
    for g, value in CONST.items():
        teachers[g] = PolicyActor(constant_policy(value, space, vec.action_space), name=g)
    return TeacherBank(teachers, {"a": clips[:1], "b": clips[1:]})


class Recorded(DAggerPPO):
    """Records each step's clips and what it executed; the first minibatch's ratios."""

    def _setup_model(self):
        super()._setup_model()
        self.seen: list = []
        self.ratios: list = []

    def rollout_action(self, obs, distribution):
        clips = list(self.env.get_attr("clip_name"))
        chosen = super().rollout_action(obs, distribution)
        self.seen.append((clips, chosen.extras, chosen.actions.numpy().copy()))
        return chosen

    def policy_loss(self, batch, advantages, out, logs):
        if len(self.ratios) < 1:
            self.ratios.append(
                (
                    th.exp(out["log_prob"] - batch.old_log_prob).detach(),
                    batch.extras["teacher_acted"],
                )
            )
        return super().policy_loss(batch, advantages, out, logs)


@pytest.fixture
def vec(agent_dataset):
    v = _vec(agent_dataset.root)
    yield v
    v.close()


def _model(vec, cls=None, **kw):
    kwargs = dict(
        teachers=kw.pop("teachers", None) or _bank(vec),
        teacher_std=0.0,
        kappa=-50,
        eps=100,  # beta(l) = clip(1 - (l + 50) / 100, 0, 1): 0.5 at round 0, 0.49 at 1
        n_steps=20,
        batch_size=60,
        n_epochs=1,
        seed=0,
        device="cpu",
        policy_kwargs={"net_arch": [16]},
    )
    kwargs.update(kw)
    return (cls or Recorded)("CentralValuePolicy", vec, **kwargs)


def test_every_slot_is_labelled_by_its_clips_teacher_and_executes_it_at_rate_beta(vec):
    model = _model(vec)
    model.learn(model.n_steps * model.n_envs)
    assert model.weights.beta == 0.5
    acted_all = []
    for clips, extras, executed in model.seen:
        want = np.array(
            [CONST["a"] if c == vec.scenes[0].clip_names[0] else CONST["b"] for c in clips]
        )
        np.testing.assert_allclose(
            extras["label"], np.repeat(want[:, None], executed.shape[1], 1), rtol=1e-6
        )
        acted = extras["teacher_acted"].astype(bool)
        # teacher_std 0: exactly the teacher's mean where the draw said so, the student's else
        np.testing.assert_allclose(executed[acted], extras["label"][acted], rtol=1e-6)
        assert not np.isclose(executed[~acted], extras["label"][~acted]).all(axis=1).any()
        acted_all.append(acted)
    rate = np.mean(acted_all)
    n = np.size(acted_all)  # 120 draws: 0.5 +- 3 standard errors
    assert abs(rate - 0.5) < 3 * np.sqrt(0.25 / n), rate
    # both teachers were used (clips of both groups ran)
    labels = np.concatenate([e["label"][:, 0] for _, e, _ in model.seen])
    assert {round(float(x), 4) for x in labels} == {0.3, -0.6}


def test_ppo_ratio_is_one_on_the_first_minibatch_for_teacher_and_student_samples(vec):
    model = _model(vec, teacher_std=0.05)
    model.learn(model.n_steps * model.n_envs)
    ratio, acted = model.ratios[0]
    assert acted.min() == 0 and acted.max() == 1  # both kinds in the minibatch
    np.testing.assert_allclose(ratio.numpy(), 1.0, atol=1e-5)


def test_bc_pulls_the_student_onto_its_teachers(vec):
    model = _model(vec, kappa=1000, eps=100, learning_rate=3e-3, n_epochs=10, batch_size=30)

    def bc_error():
        buf = model.rollout_buffer
        o = {
            k: th.as_tensor(np.asarray(v).reshape(-1, v.shape[-1]))
            for k, v in buf.observations.items()
        }
        labels = th.as_tensor(
            np.asarray(buf.extras["label"]).reshape(-1, vec.action_space.shape[0])
        )
        with th.no_grad():
            dist, _ = distribution_and_values(model.policy, o)
        return float(((dist.mode() - labels) ** 2).sum(1).mean())

    model.learn(model.n_steps * model.n_envs)
    first = bc_error()
    model.learn(4 * model.n_steps * model.n_envs, reset_num_timesteps=False)
    assert bc_error() < first / 10, (first, bc_error())


def test_saved_model_keeps_its_schedule_and_acts_the_same_once_given_its_teachers(vec, tmp_path):
    model = _model(vec)
    model.learn(2 * model.n_steps * model.n_envs)
    model.save(tmp_path / "dagger.zip")
    loaded = DAggerPPO.load(tmp_path / "dagger.zip", env=vec, device="cpu")
    assert loaded.teachers is None and loaded.grad_steps == model.grad_steps
    assert loaded.dagger == model.dagger and loaded.round == model.round
    obs = vec.reset()
    a1, _ = model.predict(obs, deterministic=True)
    a2, _ = loaded.predict(obs, deterministic=True)
    np.testing.assert_array_equal(a1, a2)
    with pytest.raises(RuntimeError, match="no teachers"):
        loaded.learn(model.n_steps * model.n_envs, reset_num_timesteps=False)
    loaded.teachers = model.teachers
    loaded.learn(model.n_steps * model.n_envs, reset_num_timesteps=False)
    assert loaded.round == 2


def test_residual_teachers_hand_an_absolute_student_their_pd_targets(agent_dataset):
    """A teacher acting in residual mode labels an absolute student with the actions whose PD
    targets are the teacher's: reference + residual_scale * its action."""
    from sb3_synagent.envs.config import ActionConvention
    from tests.policies.test_teachers import constant_policy

    config = EnvConfig(
        str(agent_dataset.root), n_agents=2, hands="none", duplicate=True, action_mode="absolute"
    )
    vec = SelfPlayVecEnv([functools.partial(CoopManipulationEnv, config)] * 2, threads=1)
    residual = ActionConvention("residual", 0.25, None)
    space = slot_space(vec.scenes[0])
    teacher = PolicyActor(constant_policy(0.4, space, vec.action_space), convention=residual)
    bank = TeacherBank({"r": teacher}, {"r": list(vec.scenes[0].clip_names)})
    expected = []

    class Checked(DAggerPPO):
        def rollout_action(self, obs, distribution):
            want = []
            for sc in vec.scenes:  # the PD targets of residual 0.4 at this step, as actions
                targets = np.clip(
                    sc._next_angles() + 0.25 * 0.4, sc.scene.ctrl_low, sc.scene.ctrl_high
                )
                want.append(sc.action_for_targets(targets))
            chosen = super().rollout_action(obs, distribution)
            expected.append((np.concatenate(want), chosen.extras["label"]))
            return chosen

    model = Checked(
        "CentralValuePolicy",
        vec,
        teachers=bank,
        kappa=-50,
        eps=100,
        n_steps=8,
        batch_size=16,
        n_epochs=1,
        seed=0,
        device="cpu",
        policy_kwargs={"net_arch": [16]},
    )
    model.learn(8 * 4)
    for want, got in expected:
        np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-6)
    assert not np.allclose(expected[0][1], 0.4)  # converted, not the raw residual action
    vec.close()


def test_teachers_read_their_own_observation_group_beside_a_cvae_student(agent_dataset):
    """Stage III's shape: a cVAE student on the trajectory observation, a teacher trained on
    the imitation one reading the env's ``"teacher"`` group of the same state."""

    config = EnvConfig(
        str(agent_dataset.root), n_agents=2, hands="none", duplicate=True, task="trajectory",
        teacher_obs_terms="imitation", condition_terms=["trajectory"], max_episode_steps=6,
    )  # fmt: skip
    vec = SelfPlayVecEnv([functools.partial(CoopManipulationEnv, config)] * 2, threads=1)
    scene = vec.scenes[0]
    imitation = EnvConfig(str(agent_dataset.root), n_agents=2, hands="none", duplicate=True)
    teacher_space = slot_space(CoopManipulationEnv(imitation))
    assert teacher_space["obs"].shape == vec.observation_space["teacher"].shape
    column = teacher_space["obs"].shape[0] - 3  # an imitation-only column (dev_ig)
    from sb3_synagent.policies import CentralValuePolicy

    policy = CentralValuePolicy(teacher_space, vec.action_space, lambda _: 0.0, net_arch=[])
    with th.no_grad():  # mean action = that column, on every dimension
        policy.action_net.weight.zero_()
        policy.action_net.weight[:, column] = 1.0
        policy.action_net.bias.zero_()
    bank = TeacherBank({"t": PolicyActor(policy)}, {"t": list(scene.clip_names)})
    model = Recorded(
        "CVAEPolicy", vec, teachers=bank, teacher_std=0.0, kappa=100, eps=10, n_steps=6,
        batch_size=24, n_epochs=1, seed=0, device="cpu",
        policy_kwargs={"latent_dim": 4, "net_arch": [16]},
    )  # fmt: skip
    seen_obs = []

    original = model.rollout_action

    def grab(obs, distribution):
        seen_obs.append(model._raw_observations()["teacher"][:, column].copy())
        return original(obs, distribution)

    model.rollout_action = grab  # type: ignore[method-assign]
    model.learn(model.n_steps * model.n_envs)
    assert len(seen_obs) == model.n_steps
    for want, (_, extras, executed) in zip(seen_obs, model.seen):
        np.testing.assert_allclose(extras["label"][:, 0], want, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(executed, extras["label"], rtol=1e-5, atol=1e-6)  # beta 1
    assert set(model.rollout_buffer.extras) == {"label", "teacher_acted", "commanded", "z_noise"}
    vec.close()


class RecordedLoss(Recorded):
    """The first minibatch's surrogate, advantages and who acted."""

    def policy_loss(self, batch, advantages, out, logs):
        loss = super().policy_loss(batch, advantages, out, logs)
        if not hasattr(self, "first"):
            self.first = (loss.detach(), advantages.detach(), batch.extras["teacher_acted"])
        return loss


def test_the_surrogate_can_leave_out_the_teachers_samples(vec):
    model = _model(vec, RecordedLoss, surrogate="student")
    model.learn(model.n_steps * model.n_envs)
    loss, adv, acted = model.first
    student = acted < 0.5
    assert 0 < int(student.sum()) < len(acted)
    # ratio 1 on the first minibatch: the surrogate is minus the student samples' mean advantage
    assert float(loss) == pytest.approx(-float(adv[student].mean()), abs=1e-6)
    with pytest.raises(ValueError, match="surrogate"):
        DAggerPPO("CentralValuePolicy", vec, teachers=_bank(vec), surrogate="teachers")


def test_advantages_are_normalised_over_the_samples_the_surrogate_reads(vec):
    """With teacher and student samples in one minibatch, the student's advantages are
    standardised among themselves (mean 0, std 1), not centred on the mixture."""
    model = _model(vec, RecordedLoss, surrogate="student")
    model.learn(model.n_steps * model.n_envs)
    _, adv, acted = model.first
    student = acted < 0.5
    assert 0 < int(student.sum()) < len(acted)
    assert float(adv[student].mean()) == pytest.approx(0.0, abs=1e-5)
    assert float(adv[student].std()) == pytest.approx(1.0, rel=1e-4)
    everything = _model(vec, RecordedLoss, surrogate="all")
    everything.learn(everything.n_steps * everything.n_envs)
    _, adv_all, _ = everything.first
    assert float(adv_all.mean()) == pytest.approx(0.0, abs=1e-5)


def test_the_student_surrogate_is_the_default():
    import inspect

    assert inspect.signature(DAggerPPO.__init__).parameters["surrogate"].default == "student"


class FixedSchedule(RoundSchedule):
    """A custom schedule: the same beta and weights every round."""

    def weights(self, round_, grad_steps):
        return LossWeights(beta=0.25, policy=0.7, value=0.4, bc=0.3)


class WeightsSeen(DAggerPPO):
    def train(self):
        self.used = self.loss_weights()
        super().train()

    def auxiliary_losses(self, batch, out, logs):
        terms = super().auxiliary_losses(batch, out, logs)
        self.bc_ratio = float(terms["bc"].detach()) / logs["bc_mse"][-1]
        return terms


def test_a_custom_schedule_drives_the_rollout_the_losses_and_the_logs(vec, tmp_path):
    import csv

    from stable_baselines3.common.logger import configure

    from sb3_synagent.callbacks.dagger import DAggerSchedule

    model = _model(vec, WeightsSeen, round_schedule=FixedSchedule())
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(3 * model.n_steps * model.n_envs, callback=DAggerSchedule())
    assert model.used == (0.7, 0.4)  # actor and critic weights of the update
    assert model.bc_ratio == pytest.approx(0.3, rel=1e-5)  # the BC weight of the update
    rows = list(csv.DictReader(open(tmp_path / "progress.csv")))
    assert all(float(r["dagger/beta"]) == 0.25 for r in rows)
    assert all(float(r["dagger/w_policy"]) == 0.7 for r in rows)
    assert all(float(r["dagger/w_bc"]) == 0.3 for r in rows)
    updates = [r for r in rows if r["train/w_policy"]]
    assert updates and all(float(r["train/w_value"]) == 0.4 for r in updates)
    acted = np.mean([float(r["dagger/teacher_fraction"]) for r in rows])  # 360 draws at 0.25
    assert abs(acted - 0.25) < 3 * np.sqrt(0.25 * 0.75 / 360)
    with pytest.raises(TypeError, match="RoundSchedule"):
        _model(vec, round_schedule="prose")


class BCSeen(Recorded):
    """Records the first minibatch's BC term with its means, labels and drawn-path flags."""

    def auxiliary_losses(self, batch, out, logs):
        terms = super().auxiliary_losses(batch, out, logs)
        if not hasattr(self, "bc_seen"):
            mean = out["distribution"].mode().detach()
            self.bc_seen = (terms["bc"].detach(), mean, batch.extras)
        return terms


def test_slots_walking_a_drawn_path_are_neither_acted_nor_labelled_by_teachers(agent_dataset):
    """``command_paths``: a teacher tracks its clip's own motion, so on a drawn path it does
    not act, and its label there is left out of the BC term (the mean over the others)."""
    pair = next(e.name for e in agent_dataset.clips if e.n_agents == 2)
    config = EnvConfig.from_dict(
        {
            "dataset": str(agent_dataset.root),
            "clips": [pair],
            "hands": "none",
            "task": "trajectory",
            "random_start": False,
            "max_episode_steps": 5,
            "command_paths": {"prob": 0.5},
        }
    )
    v = SelfPlayVecEnv([functools.partial(CoopManipulationEnv, config)] * 4, threads=1)
    try:
        from tests.policies.test_teachers import constant_policy

        space = slot_space(v.scenes[0])
        teacher = PolicyActor(constant_policy(0.3, space, v.action_space), name="a")
        model = _model(v, BCSeen, teachers=TeacherBank({"a": teacher}, {"a": [pair]}))
        model.learn(model.n_steps * model.n_envs)
        commanded = np.concatenate([e["commanded"] for _, e, _ in model.seen]).astype(bool)
        acted = np.concatenate([e["teacher_acted"] for _, e, _ in model.seen]).astype(bool)
        assert 0 < commanded.sum() < len(commanded)  # both kinds of episode ran
        assert not (acted & commanded).any() and acted[~commanded].any()
        bc, mean, extras = model.bc_seen
        keep = extras["commanded"].flatten() < 0.5
        assert 0 < int(keep.sum()) < len(keep)
        sq = ((mean - extras["label"]) ** 2).sum(dim=1)
        want = model.weights.bc * float(sq[keep].mean())  # prose: weight beta c_bc = 0.5
        assert model.weights.bc == 0.5 and float(bc) == pytest.approx(want, rel=1e-5)
    finally:
        v.close()


def test_the_ppo_learning_rate_is_blended_in_by_the_actors_weight(vec, tmp_path):
    import csv

    from stable_baselines3.common.logger import configure

    model = _model(vec, round_schedule=FixedSchedule(), learning_rate=1e-3, ppo_learning_rate=1e-4)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(3 * model.n_steps * model.n_envs)  # the updates' logs are written a round on
    want = 1e-3 + 0.7 * (1e-4 - 1e-3)  # the fixed schedule's actor weight: 0.7
    assert model.policy.optimizer.param_groups[0]["lr"] == pytest.approx(want, rel=1e-9)
    rows = list(csv.DictReader(open(tmp_path / "progress.csv")))
    assert float(rows[-1]["train/learning_rate"]) == pytest.approx(want, rel=1e-6)
    plain = _model(vec, round_schedule=FixedSchedule(), learning_rate=1e-3)
    plain.learn(plain.n_steps * plain.n_envs)
    assert plain.policy.optimizer.param_groups[0]["lr"] == pytest.approx(1e-3, rel=1e-9)
    with pytest.raises(ValueError, match="ppo_learning_rate must be > 0"):
        _model(vec, ppo_learning_rate=0.0)
