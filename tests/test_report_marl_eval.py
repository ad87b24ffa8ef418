"""``macmarl-report --format marl-eval`` on a tiny fake sweep: the raw-data layout of
instadeepai/marl-eval (environment / task / algorithm / run / step_k + absolute_metrics),
interpolated onto common timesteps, only the runs the report uses."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from macmarl import report
from macmarl.reporting.marl_eval import family
from test_report import write_run


@pytest.fixture
def sweep(tmp_path: Path) -> Path:
    sweep = tmp_path / "sweep"
    # Seeds evaluate at slightly different timesteps, as real runs do.
    write_run(sweep, "acac", "bp6", 0, [0.0, 10.0, 20.0, 30.0], timesteps=[100, 200, 300, 400])
    write_run(sweep, "acac", "bp6", 1, [5.0, 15.0, 25.0, 35.0, 45.0], timesteps=[100, 150, 250, 350, 450])
    write_run(sweep, "mac_niacc", "bp6", 0, [1.0, 2.0, 3.0, 4.0], timesteps=[100, 200, 300, 400])
    write_run(sweep, "acac", "bp6_micro", 0, [7.0, 8.0], timesteps=[100, 400])
    write_run(sweep, "acac", "ovcA7", 0, [-50.0, 100.0], timesteps=[1000, 2000])
    write_run(sweep, "acac", "bp6", 2, [9.0, 9.0], status="failed", error="boom")  # not used
    return sweep


def test_export_in_marl_eval_layout(sweep: Path, tmp_path: Path, capsys):
    assert report.main([str(sweep), "--format", "marl-eval", "--out", str(tmp_path / "out")]) == 0
    assert "Wrote" in capsys.readouterr().out
    data = json.loads((tmp_path / "out" / "marl_eval.json").read_text())
    assert sorted(data) == ["boxpushing", "boxpushing_micro", "overcooked"]
    assert sorted(data["boxpushing"]["bp6"]) == ["acac", "mac_niacc"]
    assert sorted(data["boxpushing"]["bp6"]["acac"]) == ["seed_0", "seed_1"]  # the failed seed 2 left out
    run0 = data["boxpushing"]["bp6"]["acac"]["seed_0"]
    steps = [k for k in run0 if k != "absolute_metrics"]
    assert steps == [f"step_{k}" for k in range(100)] and list(run0)[-1] == "absolute_metrics"
    # Common grid: 100 points over [100, 400], the range every bp6 run covers.
    assert run0["step_0"] == {"step_count": 100, "return": [0.0]}
    assert run0["step_99"] == {"step_count": 400, "return": [30.0]}
    assert run0["step_33"]["step_count"] == 200 and run0["step_33"]["return"] == pytest.approx([10.0])
    run1 = data["boxpushing"]["bp6"]["acac"]["seed_1"]
    assert run1["step_99"] == {"step_count": 400, "return": [pytest.approx(40.0)]}  # between 350 and 450
    assert run1["absolute_metrics"] == {"return": [45.0]}  # the last 5% of 5 evaluations: the last one
    assert data["overcooked"]["ovcA7"]["acac"]["seed_0"]["step_99"] == {"step_count": 2000, "return": [100.0]}
    # Every run of an environment has the same number of logging steps (marl-eval requires it).
    counts = {len(run) for task in data["boxpushing"].values() for algo in task.values() for run in algo.values()}
    assert counts == {101}


def test_family_names():
    assert [family(e) for e in ("bp10", "bp10_micro", "ovcAR11_N6", "toy")] == [
        "boxpushing", "boxpushing_micro", "overcooked", "macmarl"]


def test_bad_sweep_is_refused(tmp_path: Path, capsys):
    assert report.main([str(tmp_path / "nothing"), "--format", "marl-eval"]) == 2
    assert "macmarl-report: error:" in capsys.readouterr().err
