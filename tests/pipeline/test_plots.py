"""Learning curves: the steps each run's points are drawn at, and a picture written."""

from __future__ import annotations

from sb3_synagent.pipeline.plots import plot_curves, read_evaluations, steps_of

CSV = """timesteps,actor,succ_rate,ep_len,reward,e_h_cm,e_o_cm
0,reference_pd,0.0,21.0,5.5,inf,inf
50000,policy,0.0,22.0,6.0,inf,inf
100000,policy,0.5,30.0,9.0,12.0,8.0
"""


def test_a_centralised_run_is_drawn_at_the_agent_steps_it_acted(tmp_path):
    path = tmp_path / "evaluations.csv"
    path.write_text(CSV)
    rows, pd_row = read_evaluations(path)
    assert pd_row is not None and float(pd_row["ep_len"]) == 21.0
    assert steps_of(rows) == [50_000, 100_000]
    assert steps_of(rows, scale=2) == [100_000, 200_000]  # both agents a step
    assert steps_of(rows, shift=7, scale=2) == [100_007, 200_007]
    out = plot_curves(
        {"all scratch": path, "all centralised": path, "missing": tmp_path / "none.csv"},
        tmp_path / "curves.png",
        scales={"all centralised": 2},
    )
    assert out == tmp_path / "curves.png" and out.stat().st_size > 1000
    assert plot_curves({"missing": tmp_path / "none.csv"}, tmp_path / "x.png") is None
