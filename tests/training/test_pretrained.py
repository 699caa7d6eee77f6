"""The shipped models, used by name, do on their clips what their cards say."""

from __future__ import annotations

import re

import numpy as np
import pytest

from sb3_synagent.training import pretrained


@pytest.mark.slow
def test_stage1_tiny_completes_the_carries_its_card_claims(tmp_path):
    from sb3_synagent.eval.imitation import evaluate
    from sb3_synagent.motion.excerpt import excerpt_dataset
    from sb3_synagent.motion.synthetic import synthesize

    card = pretrained.card("stage1-tiny")
    full = synthesize(
        tmp_path / "full",
        seed=0,
        subjects=["agent"],
        solo_objects=["woodchair", "suitcase", "monitor"],
        solo_per_subject=3,
        pairs=0,
    )
    carry, _ = excerpt_dataset(full.root, tmp_path / "carry", 2.0, lead=-1.5)
    assert sorted(carry.names()) == sorted(card["clips"])
    done = sorted(e.clip for e in evaluate(*_shipped_on("stage1-tiny", carry)) if e.success)
    assert done == sorted(card["completes"])


@pytest.mark.slow
def test_stage1_carry_holds_its_cards_carries_about_twice_as_long_as_stage1_tiny(tmp_path):
    from sb3_synagent.eval.imitation import evaluate
    from sb3_synagent.motion.excerpt import excerpt_dataset
    from sb3_synagent.motion.merge import merge_datasets
    from sb3_synagent.motion.synthetic import synthesize

    card = pretrained.card("stage1-carry")
    parts = []
    for backward in (False, True):
        full = synthesize(
            tmp_path / f"full{int(backward)}",
            seed=21,
            subjects=["agent"],
            solo_per_subject=10,
            pairs=0,
            solo_backward=backward,
        )
        part, _ = excerpt_dataset(full.root, tmp_path / f"carry{int(backward)}", 8.0, lead=-1.8)
        parts.append(part.root)
    carry = merge_datasets(parts, tmp_path / "carry")
    assert sorted(carry.names()) == card["clips"]
    lengths = {
        name: {e.clip: e.length for e in evaluate(*_shipped_on(name, carry))}
        for name in ("stage1-carry", "stage1-tiny")
    }
    assert lengths["stage1-carry"] == card["episode_lengths"]
    assert lengths["stage1-tiny"] == card["stage1_tiny_episode_lengths"]
    mean = {k: np.mean(list(v.values())) for k, v in lengths.items()}
    assert mean["stage1-carry"] > 1.8 * mean["stage1-tiny"]
    backward = [c for c in card["clips"] if "_back_" in c]
    assert min(lengths["stage1-carry"][c] - lengths["stage1-tiny"][c] for c in backward) > 0


def test_unknown_names_list_what_is_shipped():
    with pytest.raises(KeyError, match="shipped: stage1-carry, stage1-tiny"):
        pretrained.resolve("pretrained:stage9")


def test_a_shipped_model_without_dataset_says_what_to_give(capsys):
    from sb3_synagent.cli.main import main

    assert main(["eval", "imitation", "--model", "pretrained:stage1-tiny"]) == 2
    assert "give --dataset FOLDER" in capsys.readouterr().err


def test_an_exported_model_keeps_its_physics_and_acts_like_its_run(agent_dataset, tmp_path):
    import numpy as np

    from sb3_synagent.envs import make_scene
    from sb3_synagent.training import run as run_module
    from sb3_synagent.training.runs import RunInfo, actor_from_run

    from .test_train import _conf

    duo = "SynAgent/DuoImitation-v0"
    conf = _conf(tmp_path, agent_dataset.root)
    run = run_module.train("mappo", duo, conf, log_folder=tmp_path / "logs", progress=False)
    out = pretrained.export(run, tmp_path / "shipped", {"name": "test"})
    shipped = RunInfo.read(out)
    assert shipped.env_kwargs.get("dataset") is None
    env = make_scene(duo, **RunInfo.read(run).env_kwargs)
    obs, _ = env.reset(seed=0)
    a = actor_from_run(run, env)(env, obs)
    b = actor_from_run(out, env)(env, obs)
    for agent in a:
        np.testing.assert_allclose(a[agent], b[agent], atol=1e-6)


def _pair_excerpts(tmp_path, clips, seconds, lead, subsets=None, **synth):
    """Two-person clips made again as a shipped card's recipe says: synthesised (seed 2, six
    pairs, ``synth`` added), ``clips`` retarget onto the agent, excerpted."""
    from sb3_synagent.motion.excerpt import excerpt_dataset
    from sb3_synagent.motion.synthetic import synthesize
    from sb3_synagent.retarget.batch import retarget_dataset
    from sb3_synagent.retarget.pipeline import RetargetConfig

    people = synthesize(tmp_path / "people", seed=2, solo_per_subject=0, pairs=6, **synth)
    retarget_dataset(
        people.root,
        tmp_path / "agent",
        config=RetargetConfig(hands="none"),
        pair=True,
        clips=clips,
        progress=False,
    )
    out, _ = excerpt_dataset(tmp_path / "agent", tmp_path / "pairs", seconds, lead, subsets=subsets)
    return out


def _shipped_on(name: str, dataset):
    """The scene of shipped model ``name`` on ``dataset``, and the model acting in it."""
    from sb3_synagent.envs import make_scene
    from sb3_synagent.eval.imitation import eval_kwargs
    from sb3_synagent.training.runs import RunInfo, actor_from_run

    info = RunInfo.read(pretrained.PREFIX + name)
    env = make_scene(info.env_id, **eval_kwargs({**info.env_kwargs, "dataset": str(dataset.root)}))
    return env, actor_from_run(pretrained.PREFIX + name, env)


@pytest.mark.slow
def test_stage3_tiny_ends_the_box_where_its_card_says(tmp_path):
    """The recipe's two box excerpts made again; the shipped student along each clip's own
    object path ends as far from its end as the card says (to the centimetre)."""
    from sb3_synagent.eval.control import run_control_episode

    card = pretrained.card("stage3-tiny")
    pairs = _pair_excerpts(tmp_path, card["clips"], 2.0, -1.5, subsets=["pair_box"])
    assert sorted(pairs.names()) == card["clips"]
    env, actor = _shipped_on("stage3-tiny", pairs)
    for clip, want in card["final_distance_2d_own_path_m"].items():
        got = run_control_episode(env, actor, clip).final_dist_2d
        assert got == pytest.approx(want, abs=0.006), clip


@pytest.mark.slow
def test_stage3_tiny_steering_carries_along_its_cards_commanded_path(tmp_path):
    """The branch start made again as the card's recipe says; told the card's commanded
    path (walked from rest), the shipped steering student carries the box to the path's end
    without a termination and ends as far from it as the card says (to the centimetre)."""
    from sb3_synagent.eval.control import run_control_episode

    card = pretrained.card("stage3-tiny-steering")
    start, command = card["start_clip"], card["demo_path"]
    starts = _pair_excerpts(tmp_path, [start], 2.5, -1.8, branches=[0], branch_speeds=[0.6])
    assert starts.names() == [start]
    env, actor = _shipped_on("stage3-tiny-steering", starts)
    ep = run_control_episode(
        env,
        actor,
        start,
        command["path"],
        speed=command["speed"],
        hold=command["hold"],
        accel=command["accel"],
    )
    assert (ep.steps, ep.termination) == (ep.planned, "clip_end")  # carried to the path's end
    assert ep.final_dist_2d == pytest.approx(command["final_distance_2d_m"], abs=0.006)


@pytest.mark.slow
def test_play_warns_when_a_path_leaves_the_cards_envelope(tmp_path, capsys):
    """The steering student's card states its envelope: a 2 m line is outside it (warned,
    naming the envelope and the measure), the card's own demo path inside (no warning)."""
    from types import SimpleNamespace

    from sb3_synagent.cli.play import _warn_outside_envelope

    card = pretrained.card("stage3-tiny-steering")
    start, command = card["start_clip"], card["demo_path"]
    starts = _pair_excerpts(tmp_path, [start], 2.5, -1.8, branches=[0], branch_speeds=[0.6])
    env, _ = _shipped_on("stage3-tiny-steering", starts)
    run = pretrained.resolve("pretrained:stage3-tiny-steering")
    pace = {"speed": command["speed"], "hold": command["hold"], "accel": command["accel"]}
    model = "pretrained:stage3-tiny-steering"
    _warn_outside_envelope(
        SimpleNamespace(path="ahead:line:2,0", model=model, **pace), run, env, start
    )
    err = capsys.readouterr().err
    assert f"outside {model}'s envelope" in err and "2.00 m long (at most 0.85 m)" in err
    _warn_outside_envelope(
        SimpleNamespace(path=command["path"], model=model, **pace), run, env, start
    )
    assert capsys.readouterr().err == ""


@pytest.mark.slow
def test_stage3_steering_does_on_its_demo_start_what_its_card_says(tmp_path):
    """The demo's start (a seed never trained on) made again as the card says (retargeted as
    the student's data were); told the demo's path (outside its envelope: a turn), the shipped
    student strays as the card says: the same step and final distance (to the centimetre)."""
    from sb3_synagent.eval.control import run_control_episode
    from sb3_synagent.motion.excerpt import excerpt_dataset
    from sb3_synagent.motion.synthetic import synthesize
    from sb3_synagent.retarget.batch import retarget_dataset
    from sb3_synagent.retarget.pipeline import RetargetConfig

    demo = pretrained.card("stage3-steering")["demo"]
    route = {"pair_objects": ["box_long"], "routes": ["3,0,1,0,1"], "branch_speeds": [0.6]}
    people = synthesize(tmp_path / "people", seed=4242, solo_per_subject=0, pairs=1, **route)
    depth = float(re.search(r"--grip-depth (\S+)", " ".join(demo["start_recipe"])).group(1))
    config = RetargetConfig(hands="none", grip_depth=depth, sole_floor=True, scale_heights=True)
    retarget_dataset(people.root, tmp_path / "agent", config=config, pair=True, progress=False)
    starts, _ = excerpt_dataset(tmp_path / "agent", tmp_path / "start", 2.5, -1.8)
    assert starts.names() == [demo["start_clip"]]
    env, actor = _shipped_on("stage3-steering", starts)
    pace = {k: demo[k] for k in ("speed", "hold", "accel")}
    ep = run_control_episode(env, actor, demo["start_clip"], demo["path"], **pace)
    assert ep.steps == demo["steps"] and ep.termination == "object_error"
    assert ep.final_dist_2d == pytest.approx(demo["final_distance_2d_m"], abs=0.006)
