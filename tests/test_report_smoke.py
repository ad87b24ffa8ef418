"""Smoke runs (``experiment=smoke``) are checks of an install, not results: ``macmarl-report``
skips them wherever they sit (``runs/smoke/...`` beside the real run of the same seed, or in a
sweep) and names them as skipped; ``--include-smoke`` takes them in."""

from __future__ import annotations

from pathlib import Path

from macmarl import report
from macmarl.reporting import load_runs
from test_report import write_run


def _smoke(run: Path) -> Path:
    config = run / "config.yaml"
    config.write_text(config.read_text() + "experiment: smoke\n")
    return run


def test_a_smoke_run_beside_the_real_run_of_its_seed_is_skipped_and_named(tmp_path, capsys):
    runs = tmp_path / "runs"
    write_run(runs, "acac", "bp6", 0, [1.0, 2.0, 3.0])
    _smoke(write_run(runs / "smoke", "acac", "bp6", 0, [5.0, 6.0]))
    assert report.main([str(runs), "--out", str(tmp_path / "out")]) == 0  # no "finished in more than one"
    out = capsys.readouterr().out
    assert "1 runs found (1 finished); 0 did not finish; skipped 1 smoke run (not results)" in out
    assert "Skipped: smoke runs (1):\n  smoke/acac/bp6/seed0: smoke (experiment=smoke checks an install" in out
    assert "Runs that did not finish" not in out
    rows = (tmp_path / "out" / "final_returns.csv").read_text().splitlines()
    assert len(rows) == 2 and ",1," in rows[1]  # one seed: the real run's


def test_include_smoke_takes_smoke_runs_in(tmp_path):
    sweep = tmp_path / "multirun"
    for seed in (0, 1):
        _smoke(write_run(sweep, "acac", "bp6", seed, [1.0, 2.0]))
    assert [run.status for run in load_runs(sweep)] == ["smoke", "smoke"]
    assert [run.status for run in load_runs(sweep, include_smoke=True)] == ["finished", "finished"]
    built = report.build_report(sweep, out_dir=tmp_path / "out", include_smoke=True)
    assert [(row["env"], row["seeds"]) for row in built.rows] == [("bp6", 2)]
    assert not report.build_report(sweep, out_dir=tmp_path / "out2").rows
