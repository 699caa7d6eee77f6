"""DAgger's teacher probability and both loss schedules at hand-picked rounds."""

from __future__ import annotations

import pytest

from sb3_synagent.algos.schedules import (
    DAggerSettings,
    GateState,
    LossWeights,
    loss_weights,
    teacher_probability,
)


@pytest.mark.parametrize(
    ("round_", "beta"),
    [(0, 1.0), (500, 1.0), (1750, 0.75), (3000, 0.5), (5500, 0.0), (9000, 0.0)],
)
def test_teacher_probability_at_intermimics_numbers(round_, beta):
    # beta(l) = clip(1 - (l - 500) / 5000, 0, 1): 1750 -> 1 - 1250/5000 = 0.75
    assert teacher_probability(round_, 500, 5000) == pytest.approx(beta, abs=1e-12)


def test_teacher_probability_needs_a_positive_eps():
    with pytest.raises(ValueError, match="eps"):
        teacher_probability(0, 0, 0)


@pytest.mark.parametrize(("round_", "s"), [(0, 1.0), (1750, 0.75), (3000, 0.5), (6000, 0.0)])
def test_prose_weights(round_, s):
    w = loss_weights(DAggerSettings("prose", 500, 5000, bc_coef=2.0), round_, 0, GateState())
    assert w == LossWeights(pytest.approx(s), pytest.approx(1 - s), 1.0, pytest.approx(2.0 * s))


def test_intermimic_weights_phase_by_phase():
    s = DAggerSettings(
        "intermimic",
        kappa=2,
        eps=4,
        bc_coef=1.0,
        bc_rounds=10,
        critic_rounds=4,
        ev_decay=0.5,
        ev_threshold=0.6,
        actor_steps=100,
        bc_floor=0.1,
    )
    gate = GateState()
    # BC only up to and including round 10: no actor, no critic; beta(3) = 1 - 1/4
    assert loss_weights(s, 3, 0, gate) == LossWeights(0.75, 0.0, 0.0, 1.0)
    assert loss_weights(s, 10, 0, gate) == LossWeights(0.0, 0.0, 0.0, 1.0)
    # critic ramp: round 11 -> 1/4, round 14 -> 1, then stays
    assert loss_weights(s, 11, 0, gate).value == 0.25
    assert loss_weights(s, 20, 0, gate).value == 1.0
    # the gate: EMA 0.5 * 0 + 0.5 * 1 = 0.5 < 0.6 at round 11; 0.75 >= 0.6 at round 12
    gate.update(s, 11, 1.0, grad_steps=40)
    assert gate.ev_ema == 0.5 and gate.opened_at is None
    assert loss_weights(s, 11, 40, gate).policy == 0.0
    gate.update(s, 12, 1.0, grad_steps=50)
    assert gate.ev_ema == 0.75 and gate.opened_at == 50
    # actor ramps over 100 gradient steps from 50; BC from 1 to the floor 0.1
    assert loss_weights(s, 12, 50, gate) == LossWeights(0.0, 0.0, 0.5, 1.0)
    assert loss_weights(s, 13, 75, gate) == LossWeights(0.0, 0.25, 0.75, pytest.approx(0.775))
    assert loss_weights(s, 30, 500, gate) == LossWeights(0.0, 1.0, 1.0, pytest.approx(0.1))
    # once open, it stays open whatever the explained variance does
    gate.update(s, 31, -5.0, grad_steps=600)
    assert gate.opened_at == 50


def test_the_gate_does_not_open_during_the_bc_rounds():
    s = DAggerSettings("intermimic", bc_rounds=10, ev_decay=0.0, ev_threshold=0.5)
    gate = GateState()
    gate.update(s, 10, 1.0, 5)
    assert gate.opened_at is None
    gate.update(s, 11, 1.0, 6)
    assert gate.opened_at == 6


def test_a_threshold_above_one_trains_the_critic_beside_a_bc_only_actor():
    # explained variance is at most 1: the gate never opens, the critic ramps in regardless
    s = DAggerSettings("intermimic", bc_rounds=20, critic_rounds=5, ev_decay=0.0, ev_threshold=2.0)
    gate = GateState()
    got = []
    for round_ in (20, 22, 25, 60):
        gate.update(s, round_, 1.0, round_ * 10)
        got.append(loss_weights(s, round_, round_ * 10, gate))
    assert gate.opened_at is None
    assert [(w.policy, w.value, w.bc) for w in got] == [
        (0.0, 0.0, 1.0),
        (0.0, 0.4, 1.0),
        (0.0, 1.0, 1.0),
        (0.0, 1.0, 1.0),
    ]


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("schedule", "dagger", "schedule must be one of"),
        ("eps", 0, "eps"),
        ("bc_floor", -1, "bc_floor"),
    ],
)
def test_settings_refuse_bad_values(field, value, match):
    with pytest.raises(ValueError, match=match):
        DAggerSettings(**{field: value})
