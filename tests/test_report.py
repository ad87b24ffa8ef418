"""macmarl-report on synthetic sweep directories with known numbers.

Each test builds run directories (metrics.csv / status.json / config.yaml) in ``tmp_path``
the way ``macmarl-train`` writes them, then checks the table values, the listing of failed
and unfinished runs, the written files and the error messages.
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import numpy as np
import pytest

from macmarl import report
from macmarl.reporting import (
    aggregate,
    bootstrap_iqm_ci,
    final_return,
    final_returns,
    iqm,
    load_paper_curves,
    load_paper_finals,
    load_runs,
    mean_curve,
    paper_key,
    plot_curves,
)

DATA = Path(__file__).parent / "data"
PAPER_FINAL = DATA / "paper_final_returns.csv"
PAPER_CURVES = DATA / "paper_curves_bp6.csv"
HEADER = (
    "timesteps,env_steps,episodes,iteration,eval/return_mean,eval/return_std,"
    "eval/disc_return_mean,eval/episodes,losses/value_loss,time/sps,time/wall_s"
)


def write_run(
    sweep: Path,
    algo: str,
    env: str,
    seed: int,
    returns: list[float] | None,
    *,
    status: str | None = "finished",
    error: str | None = None,
    timesteps: list[float] | None = None,
) -> Path:
    """A run directory as the trainer writes it, under ``algo/env/seed<seed>``."""
    run = sweep / algo / env / f"seed{seed}"
    (run / "checkpoints").mkdir(parents=True)
    (run / "config.yaml").write_text(
        f"env:\n  name: {env}\nalgo:\n  name: {algo}\nseed: {seed}\ntotal_timesteps: 1000\n"
    )
    if returns is not None:
        steps = timesteps if timesteps is not None else [100.0 * (i + 1) for i in range(len(returns))]
        lines = [HEADER] + [
            f"{t},{t},{i},{i},{r},1.0,{0.9 * r},10,,1000.0,{i}" for i, (t, r) in enumerate(zip(steps, returns))
        ]
        (run / "metrics.csv").write_text("\n".join(lines) + "\n")
    if status is not None:
        payload = {"status": status, "env": env, "algo": algo, "seed": seed, "timesteps": 1000,
                   "wall_s": 1.0, "error": error}
        (run / "status.json").write_text(json.dumps(payload))
    return run


def curve_ending_in(final: float, n: int = 40) -> list[float]:
    """n evaluations rising from 0 whose last 5% (ceil(0.05 n) points) all equal ``final``."""
    tail = math.ceil(0.05 * n)
    return list(np.linspace(0.0, final / 2, n - tail)) + [final] * tail


BP6_FINALS = [299.4, 299.3, 299.35, 150.0, 299.2]


@pytest.fixture
def bp6_sweep(tmp_path: Path) -> Path:
    sweep = tmp_path / "sweep"
    for seed, final in enumerate(BP6_FINALS):
        write_run(sweep, "acac", "bp6", seed, curve_ending_in(final))
    for seed, final in enumerate([250.0, 260.0, 270.0]):
        write_run(sweep, "mac_niacc", "bp6", seed, curve_ending_in(final))
    return sweep


# ----------------------------------------------------------------------------- final returns


@pytest.mark.parametrize(
    "n_evals, last_frac, expected_count",
    [(40, 0.05, 2), (41, 0.05, 3), (100, 0.05, 5), (10, 0.05, 1), (1, 0.05, 1), (8, 0.25, 2), (8, 1.0, 8)],
)
def test_final_return_is_mean_of_last_fraction(n_evals: int, last_frac: float, expected_count: int) -> None:
    returns = np.arange(n_evals, dtype=float) ** 2
    assert final_return(returns, last_frac) == pytest.approx(returns[-expected_count:].mean())


@pytest.mark.parametrize("bad", [0.0, -0.1, 1.5])
def test_final_return_rejects_bad_fraction(bad: float) -> None:
    with pytest.raises(ValueError, match="last_frac"):
        final_return([1.0, 2.0], bad)


def test_final_returns_read_from_run_dirs(bp6_sweep: Path) -> None:
    finals = final_returns(load_runs(bp6_sweep))
    assert finals[("bp6", "acac")] == pytest.approx(dict(enumerate(BP6_FINALS)))
    assert finals[("bp6", "mac_niacc")] == pytest.approx({0: 250.0, 1: 260.0, 2: 270.0})


# ----------------------------------------------------------------------------- statistics


def test_iqm_drops_a_quarter_at_each_end() -> None:
    assert iqm([5.0, 1.0, 3.0, 100.0, 4.0]) == pytest.approx(4.0)  # middle 3 of 5: 3, 4, 5
    assert iqm([1.0, 2.0, 3.0, 10.0]) == pytest.approx(2.5)  # middle 2 of 4
    assert iqm([7.0, 9.0]) == pytest.approx(8.0)  # fewer than 4: plain mean


def test_bootstrap_ci_is_seeded_and_brackets_the_iqm() -> None:
    values = [1.0, 2.0, 3.0, 4.0, 50.0]
    first = bootstrap_iqm_ci(values, rng=np.random.default_rng(7))
    again = bootstrap_iqm_ci(values, rng=np.random.default_rng(7))
    assert first == again
    low, high = first
    assert min(values) <= low <= iqm(values) <= high <= max(values)
    assert low < high
    assert bootstrap_iqm_ci([3.0]) == (3.0, 3.0)


def test_table_values(bp6_sweep: Path) -> None:
    rows = {row.algo: row for row in aggregate(final_returns(load_runs(bp6_sweep)))}
    acac = rows["acac"]
    values = np.array(BP6_FINALS)
    assert acac.seeds == (0, 1, 2, 3, 4)
    assert acac.mean == pytest.approx(values.mean())
    assert acac.se == pytest.approx(values.std(ddof=1) / math.sqrt(5))
    assert acac.iqm == pytest.approx(np.mean([299.2, 299.3, 299.35]))
    assert acac.iqm_ci_low <= acac.iqm <= acac.iqm_ci_high
    assert acac.seeds_solved == 3  # 299.4, 299.3 and 299.35 reach bp6's 299.3
    assert acac.solved_threshold == 299.3
    assert rows["mac_niacc"].seeds_solved == 0
    assert rows["mac_niacc"].se == pytest.approx(np.std([250, 260, 270], ddof=1) / math.sqrt(3))
    # The CI of a cell does not depend on which other cells the sweep holds.
    alone = aggregate({("bp6", "acac"): final_returns(load_runs(bp6_sweep))[("bp6", "acac")]})[0]
    assert (alone.iqm_ci_low, alone.iqm_ci_high) == (acac.iqm_ci_low, acac.iqm_ci_high)


def test_relative_solved_rule_without_known_optimum() -> None:
    finals = {
        ("ovcA7", "acac"): {0: 220.0, 1: 230.0, 2: 210.0},  # best mean 220: threshold 198
        ("ovcA7", "mac_niacc"): {0: 199.0, 1: 150.0, 2: 197.9},
        ("ovcA7_micro", "mappo"): {0: 205.0, 1: 10.0},  # same task: judged against ovcA7's best
    }
    rows = {(r.env, r.algo): r for r in aggregate(finals)}
    assert rows[("ovcA7", "acac")].solved_threshold == pytest.approx(198.0)
    assert rows[("ovcA7", "acac")].seeds_solved == 3
    assert rows[("ovcA7", "mac_niacc")].seeds_solved == 1
    assert rows[("ovcA7_micro", "mappo")].seeds_solved == 1
    assert "90%" in rows[("ovcA7", "acac")].solved_rule and "acac" in rows[("ovcA7", "acac")].solved_rule
    assert "299.1" in aggregate({("bp8_micro", "acac"): {0: 1.0}})[0].solved_rule


def test_rows_sorted_with_numbers_as_numbers() -> None:
    finals = {("bp10", "acac"): {0: 1.0}, ("bp8", "mac_niacc"): {0: 1.0}, ("bp8", "acac"): {0: 1.0}}
    assert [(r.env, r.algo) for r in aggregate(finals)] == [("bp8", "acac"), ("bp8", "mac_niacc"), ("bp10", "acac")]


# ----------------------------------------------------------------------------- failed / unfinished runs


def test_failed_and_unfinished_runs_are_named_and_counted(bp6_sweep: Path, tmp_path: Path) -> None:
    write_run(bp6_sweep, "mac_niacc", "bp6", 3, [1.0, 2.0], status="failed", error="RuntimeError: NaN in loss")
    stale = write_run(bp6_sweep, "mac_niacc", "bp6", 4, [1.0, 2.0, 3.0], status="running")
    two_hours_ago = time.time() - 7200
    for name in ("metrics.csv", "status.json", "config.yaml"):
        os.utime(stale / name, (two_hours_ago, two_hours_ago))
    write_run(bp6_sweep, "mac_niacc", "bp6", 5, [1.0], status="running")  # fresh: still running
    hydra_only = bp6_sweep / "mac_niacc" / "bp6" / "seed6" / ".hydra"
    hydra_only.mkdir(parents=True)  # the job died before the trainer wrote anything
    (hydra_only / "config.yaml").write_text("env:\n  name: bp6\nalgo:\n  name: mac_niacc\nseed: 6\n")
    broken = write_run(bp6_sweep, "mac_niacc", "bp6", 7, [1.0, 2.0])
    (broken / "status.json").write_text('{"status": "fini')  # cut off mid-write
    write_run(bp6_sweep, "mac_niacc", "bp6", 8, [1.0, 2.0], status="interrupted",
              error="stopped by SIGTERM at 800 timesteps; a checkpoint was written, resume=true continues the run")

    result = report.build_report(bp6_sweep, out_dir=tmp_path / "out")
    by_name = {run.name: run for run in result.runs}
    expected = {
        "mac_niacc/bp6/seed3": "failed",
        "mac_niacc/bp6/seed4": "stale",
        "mac_niacc/bp6/seed5": "running",
        "mac_niacc/bp6/seed6": "no-status",
        "mac_niacc/bp6/seed7": "broken",
        "mac_niacc/bp6/seed8": "interrupted",
    }
    assert {name: by_name[name].status for name in expected} == expected
    assert len(result.unfinished) == 6
    text, markdown = result.text(), (tmp_path / "out" / "final_returns.md").read_text()
    for name in expected:
        assert name in text and name in markdown
    assert "RuntimeError: NaN in loss" in text and "stopped by SIGTERM at 800 timesteps" in text
    assert "6 did not finish" in text
    niacc = next(row for row in result.rows if row["algorithm"] == "mac_niacc")
    assert niacc["seeds"] == 3 and niacc["runs_not_used"] == 6  # only the finished seeds 0-2
    assert niacc["final_mean"] == pytest.approx(260.0)
    runs_csv = (tmp_path / "out" / "runs.csv").read_text()
    assert "mac_niacc/bp6/seed3,bp6,mac_niacc,3,failed,2,2.0,200,1.0,RuntimeError" in runs_csv  # ..., timesteps, wall


def test_include_unfinished_uses_runs_with_evaluations(bp6_sweep: Path, tmp_path: Path) -> None:
    write_run(bp6_sweep, "mac_niacc", "bp6", 3, [0.0] * 19 + [100.0], status="running")
    used = report.build_report(bp6_sweep, out_dir=tmp_path / "a", include_unfinished=True)
    niacc = next(row for row in used.rows if row["algorithm"] == "mac_niacc")
    assert niacc["seeds"] == 4 and niacc["runs_not_used"] == 0
    assert "included" in used.text()


def test_cell_whose_runs_all_failed_still_appears(tmp_path: Path) -> None:
    sweep = tmp_path / "sweep"
    write_run(sweep, "acac", "bp8", 0, curve_ending_in(299.2))
    write_run(sweep, "mac_iaicc", "bp8", 0, None, status="failed", error="OOM")
    result = report.build_report(sweep, out_dir=tmp_path / "out")
    iaicc = next(row for row in result.rows if row["algorithm"] == "mac_iaicc")
    assert iaicc["seeds"] == 0 and iaicc["runs_not_used"] == 1 and math.isnan(iaicc["final_mean"])


def test_duplicate_runs_keep_the_finished_one(tmp_path: Path) -> None:
    sweep = tmp_path / "sweeps"
    write_run(sweep / "first", "acac", "bp6", 0, [1.0, 2.0], status="failed", error="killed")
    write_run(sweep / "rerun", "acac", "bp6", 0, curve_ending_in(299.4))
    runs = {run.name: run for run in load_runs(sweep)}
    assert runs["first/acac/bp6/seed0"].status == "duplicate"
    assert "rerun/acac/bp6/seed0" in runs["first/acac/bp6/seed0"].detail
    assert final_returns(runs.values())[("bp6", "acac")] == {0: pytest.approx(299.4)}
    write_run(sweep / "third", "acac", "bp6", 0, [5.0])
    with pytest.raises(ValueError, match="env=bp6 algo=acac seed=0 finished in more than one"):
        load_runs(sweep)


def test_cut_off_last_line_and_rows_that_go_back(tmp_path: Path) -> None:
    sweep = tmp_path / "sweep"
    run = write_run(sweep, "acac", "bp6", 0, [1, 2, 3], timesteps=[100, 200, 300])
    with (run / "metrics.csv").open("a") as handle:
        handle.write("600,600,7,7,6")  # a row cut off by a hard kill
    (run / "status.json").write_text(json.dumps({"status": "running"}))
    loaded = load_runs(sweep)[0]
    assert list(loaded.timesteps) == [100, 200, 300] and list(loaded.returns) == [1, 2, 3]
    assert any("cut-off" in note for note in loaded.notes)
    # A resumed run keeps one history (the trainer drops the rows logged after its checkpoint),
    # so rows whose timesteps go back are no metrics.csv of macmarl-train.
    write_run(sweep, "acac", "bp6", 1, [1, 2, 3, 4], timesteps=[100, 200, 300, 200])
    with pytest.raises(ValueError, match="timesteps do not increase at data row 4"):
        load_runs(sweep)


# ----------------------------------------------------------------------------- curves and figure


def test_mean_curve_on_common_grid() -> None:
    curve = mean_curve([([0.0, 10.0], [0.0, 10.0]), ([2.0, 12.0], [2.0, 2.0])], grid_points=5)
    assert curve is not None and curve.n_seeds == 2
    assert list(curve.timesteps) == [2.0, 4.0, 6.0, 8.0, 10.0]  # the range both seeds cover
    assert curve.mean == pytest.approx([2.0, 3.0, 4.0, 5.0, 6.0])
    assert curve.se == pytest.approx(np.abs(np.array([0.0, 2.0, 4.0, 6.0, 8.0])) / 2)
    with pytest.raises(ValueError, match="sorted"):
        mean_curve([([2.0, 1.0], [0.0, 0.0])])


def test_png_written_with_and_without_paper_lines(bp6_sweep: Path, tmp_path: Path) -> None:
    runs = load_runs(bp6_sweep)
    ours = plot_curves(runs, tmp_path / "ours.png")
    both = plot_curves(runs, tmp_path / "both.png", paper_curves=load_paper_curves(PAPER_CURVES))
    for path in (ours, both):
        assert path is not None and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert ours.read_bytes() != both.read_bytes()
    assert plot_curves([], tmp_path / "none.png") is None and not (tmp_path / "none.png").exists()


def test_unfinished_run_is_set_beside_the_paper_over_the_same_window(tmp_path: Path) -> None:
    # Paper seeds: 0 rises linearly 0 -> 100 over 0..1000 steps, 1 is flat at 50, 2 ends at 300 steps.
    paper = tmp_path / "paper_curves.csv"
    paper.write_text("env,algorithm,seed,timesteps,eval_return\n"
                     "bp6,acac,0,0,0\nbp6,acac,0,1000,100\nbp6,acac,1,0,50\nbp6,acac,1,1000,50\n"
                     "bp6,acac,2,0,0\nbp6,acac,2,300,10\n")
    sweep = tmp_path / "sweep"
    # 40 evaluations at 10, 20, ... 400 steps; the last 5% are 2 points at 390 and 400 steps.
    write_run(sweep, "acac", "bp6", 0, [float(i) for i in range(40)], status="interrupted",
              error="stopped by SIGTERM", timesteps=[10.0 * (i + 1) for i in range(40)])
    write_run(sweep, "acac", "bp6", 1, [1.0, 2.0], status="failed", error="boom")
    result = report.build_report(sweep, out_dir=tmp_path / "out", paper_curves=paper)
    assert result.rows[0]["seeds"] == 0  # neither run is in the table
    by_run = {c.run.name: c for c in result.partial}
    stopped = by_run["acac/bp6/seed0"]
    assert stopped.window == (390.0, 400.0) and stopped.ours == pytest.approx(38.5)
    assert sorted(stopped.paper) == pytest.approx([39.5, 50.0]) and stopped.paper_seeds_short == 1
    assert stopped.paper_mean == pytest.approx(44.75) and stopped.paper_se == pytest.approx(5.25)
    line = stopped.describe(with_paper=True)
    assert "acac/bp6/seed0 (interrupted, 0.00M of 0.001M timesteps): ours 38.50 vs paper 44.75 ± 5.25" in line
    assert "1 paper seeds end earlier" in line
    assert "Unfinished runs beside the paper" in (tmp_path / "out" / "final_returns.md").read_text()
    # Without finished runs the figure still shows the unfinished curves.
    assert (tmp_path / "out" / "learning_curves.png").read_bytes()[:4] == b"\x89PNG"


# ----------------------------------------------------------------------------- paper columns


def test_paper_names_and_final_column(tmp_path: Path) -> None:
    assert paper_key("bp6", "acac") == ("bp6", "acac")
    assert paper_key("bp6_micro", "mac_niacc") == ("bp6", "niacc_micro")
    assert paper_key("bp6_micro", "acac") == ("bp6", "acac_micro")
    assert paper_key("ovcA7_micro", "mappo") == ("ovcA7", "mappo")

    sweep = tmp_path / "sweep"
    write_run(sweep, "acac", "bp6", 0, curve_ending_in(299.4))
    write_run(sweep, "mac_niacc", "bp6_micro", 0, curve_ending_in(12.0))
    write_run(sweep, "acac_new_idea", "bp6", 0, curve_ending_in(5.0))
    result = report.build_report(sweep, out_dir=tmp_path / "out", paper_final=PAPER_FINAL, paper_curves=PAPER_CURVES)
    rows = {(row["env"], row["algorithm"]): row for row in result.rows}
    assert rows[("bp6", "acac")]["paper_mean"] == 299.34 and rows[("bp6", "acac")]["paper_se"] == 0.02
    assert rows[("bp6_micro", "mac_niacc")]["paper_mean"] == 13.64
    assert math.isnan(rows[("bp6", "acac_new_idea")]["paper_mean"])
    assert "paper mean ± SE" in result.text() and "299.34 ± 0.02" in result.text()
    table_csv = (tmp_path / "out" / "final_returns.csv").read_text().splitlines()
    assert table_csv[0].startswith("env,algorithm,seeds,runs_not_used,final_mean,final_se,final_iqm")
    assert any(line.startswith("bp6,acac,1,0,299.4") and ",299.34,0.02,5" in line for line in table_csv)


def test_paper_curves_loaded_per_seed() -> None:
    curves = load_paper_curves(PAPER_CURVES)
    assert sorted(curves[("bp6", "acac")]) == [0, 1, 2, 3, 4]
    steps, returns = curves[("bp6", "acac")][0]
    assert np.all(np.diff(steps) >= 0) and len(steps) == len(returns) > 100
    # The thinned paper curves reproduce the paper's final return to within its rounding.
    finals = [final_return(y) for _, y in curves[("bp6", "acac")].values()]
    assert np.mean(finals) == pytest.approx(load_paper_finals(PAPER_FINAL)[("bp6", "acac")].mean, abs=0.05)


# ----------------------------------------------------------------------------- bad input


def test_no_runs_found(tmp_path: Path) -> None:
    (tmp_path / "empty" / "sub").mkdir(parents=True)
    with pytest.raises(ValueError, match="no run directories found below"):
        load_runs(tmp_path / "empty")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_runs(tmp_path / "missing")


@pytest.mark.parametrize(
    "content, message",
    [
        ("timesteps,eval/return_std\n1,2\n", r"missing required column\(s\) 'eval/return_mean'"),
        ("timesteps,eval/return_mean\n1,2\nfoo,3\n", r"line 3: column 'timesteps' holds 'foo'"),
        ("timesteps,eval/return_mean\n1,2\n3,4,5\n", r"line 3: expected 2 fields, found 3"),
        ("timesteps,eval/return_mean\n1,nan\n", r"line 2: column 'eval/return_mean' must be a finite number"),
        ("", "empty CSV file"),
    ],
)
def test_malformed_metrics_csv_names_file_and_line(tmp_path: Path, content: str, message: str) -> None:
    run = write_run(tmp_path / "sweep", "acac", "bp6", 0, [1.0])
    (run / "metrics.csv").write_text(content)
    with pytest.raises(ValueError, match=message) as info:
        load_runs(tmp_path / "sweep")
    assert str(run / "metrics.csv") in str(info.value)


def test_malformed_paper_csv(tmp_path: Path, bp6_sweep: Path) -> None:
    bad = tmp_path / "paper.csv"
    bad.write_text("env,algorithm,seed,eval_return\nbp6,acac,0,1.0\n")
    with pytest.raises(ValueError, match=r"paper.csv: missing required column\(s\) 'timesteps'"):
        load_paper_curves(bad)
    bad.write_text("env,algorithm,seeds,final_return_mean,final_return_se\nbp6,acac,5,1,0\nbp6,acac,5,2,0\n")
    with pytest.raises(ValueError, match="more than one row for env=bp6 algorithm=acac"):
        load_paper_finals(bad)
    with pytest.raises(ValueError, match=r"paper.csv: missing required column\(s\) 'seed', 'timesteps'"):
        report.build_report(bp6_sweep, out_dir=tmp_path / "o", paper_curves=bad)
    bad.write_text("env,algorithm,seed,timesteps,eval_return\n")
    with pytest.raises(ValueError, match="the paper's curves CSV has no rows"):
        load_paper_curves(bad)


def test_unidentified_run_is_listed(tmp_path: Path) -> None:
    run = write_run(tmp_path / "sweep", "acac", "bp6", 0, [1.0])
    (run / "config.yaml").write_text("env:\n  name: bp6\n")
    (run / "status.json").write_text(json.dumps({"status": "finished"}))
    loaded = load_runs(tmp_path / "sweep")[0]
    assert loaded.status == "unidentified" and "algo, seed" in loaded.detail


# ----------------------------------------------------------------------------- command line


def test_cli_writes_everything(bp6_sweep: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "report"
    code = report.main([str(bp6_sweep), "--paper-final", str(PAPER_FINAL), "--paper-curves", str(PAPER_CURVES),
                        "--out", str(out), "--last-frac", "0.05"])
    printed = capsys.readouterr().out
    assert code == 0
    assert {p.name for p in out.iterdir()} == {"final_returns.csv", "final_returns.md", "learning_curves.png", "runs.csv"}
    assert "acac" in printed and "299.34 ± 0.02" in printed and "8 runs found (8 finished)" in printed
    markdown = (out / "final_returns.md").read_text()
    assert "| bp6 | acac | 5 | 0 |" in markdown and "learning_curves.png" in markdown


def test_cli_bad_input_exits_2_with_message(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "nothing").mkdir()
    assert report.main([str(tmp_path / "nothing")]) == 2
    assert "macmarl-report: error: no run directories found" in capsys.readouterr().err
    write_run(tmp_path / "sweep", "acac", "bp6", 0, [1.0])
    assert report.main([str(tmp_path / "sweep"), "--last-frac", "2"]) == 2
    assert "last_frac must lie in (0, 1]" in capsys.readouterr().err


def test_table_says_when_our_runs_stop_short_of_the_papers_budget(tmp_path: Path) -> None:
    sweep = tmp_path / "sweep"
    # the paper logged bp6 acac to 501,042 steps (tests/data/paper_final_returns.csv)
    write_run(sweep, "acac", "bp6", 0, [1.0, 2.0], timesteps=[250_000.0, 500_000.0])
    write_run(sweep, "acac", "bp6", 1, [1.0, 2.0], timesteps=[100_000.0, 200_000.0])
    result = report.build_report(sweep, out_dir=tmp_path / "out", paper_final=PAPER_FINAL)
    row = result.rows[0]
    assert row["steps_reached"] == 200_000.0  # the shortest seed speaks for the cell
    assert "200K / 501K (shorter)" in result.text()
    write_run(sweep, "acac", "bp6", 2, [1.0], timesteps=[499_000.0])
    (sweep / "acac" / "bp6" / "seed1" / "metrics.csv").unlink()
    full = report.build_report(sweep, out_dir=tmp_path / "out2", paper_final=PAPER_FINAL)
    assert "499K / 501K |" in full.markdown() and "(shorter)" not in full.markdown()
