"""``macmarl.reproduction`` (``benchmarks/reproduce.py``): which runs a sweep starts or resumes, the
command each gets, the code version it records (results written during a sweep are not local
edits), resume points that carry an unfinished run to another machine, and the refusals before a
sweep starts (a checkpoint of another Overcooked-Large start, a curve without a checkpoint)."""

from __future__ import annotations

import csv
import gzip
import json
import shutil
import subprocess
from pathlib import Path

import pytest

from macmarl import reproduction
from macmarl.checkpoint import save_checkpoint
from macmarl.trainer import run_training
from train_config_helpers import TINY, compose_config
from train_toy_env import ToyMacroCore

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def results(tmp_path, monkeypatch):
    """A repository root in ``tmp_path`` whose sweeps launch nothing (the launches are recorded)."""
    launched: list[list[str]] = []

    def fake_launch(cmd, path, log, core):
        launched.append(cmd)
        return 0, 0.1

    monkeypatch.setattr(reproduction, "ROOT", tmp_path)
    monkeypatch.setattr(reproduction, "RESULTS", tmp_path / "benchmarks" / "results")
    monkeypatch.setattr(reproduction, "launch", fake_launch)
    monkeypatch.setattr(reproduction, "report", lambda name: None)
    monkeypatch.setattr(reproduction, "machine_info", lambda: {})
    return launched


def test_the_script_is_the_modules_command_line():
    out = subprocess.run(["python", str(ROOT / "benchmarks" / "reproduce.py"), "--list"], capture_output=True,
                         text=True, check=True).stdout
    assert [line.split()[0] for line in out.splitlines()] == list(reproduction.EXPERIMENTS)


def test_command_follows_the_run_state():
    resume = reproduction.train_command("bp6", "acac", 3, Path("r"), "resumable", ["algo.c_lr=0.003"])
    fresh = reproduction.train_command("bp6", "acac", 3, Path("r"), "fresh", [])
    assert resume[-2:] == ["resume=true", "algo.c_lr=0.003"] and fresh[-1] == "overwrite=true"
    assert "experiment=paper" in fresh and "seed=3" in fresh and "run_dir=r" in fresh


def test_grid_is_seed_major_and_filters():
    runs = reproduction.EXPERIMENTS["boxpushing"].runs((0, 1), {"bp6"}, {"acac", "mac_niacc"})
    assert runs == [("bp6", "acac", 0), ("bp6", "mac_niacc", 0), ("bp6", "acac", 1), ("bp6", "mac_niacc", 1)]


def test_a_campaign_runs_block_by_block_with_its_own_overrides():
    exp = reproduction.EXPERIMENTS["overcooked_claim"]
    runs = exp.runs(exp.seeds, None, None)
    # Item 1 (both 7x7 Rand maps, three algorithms, three seeds) before the Large block, the
    # ovcA7 control last and on seed 0 only.
    assert runs[:6] == [(env, algo, 0) for env in ("ovcCR7", "ovcAR7") for algo in ("acac", "mac_niacc", "mac_iaicc")]
    assert runs[18:21] == [("ovcA11_N6", "acac", s) for s in (0, 1, 2)]
    assert runs[21:] == [("ovcA7", "mac_niacc", 0), ("ovcA7", "mac_iaicc", 0)]
    assert exp.overrides_for("ovcCR7", "mac_niacc") == ("total_timesteps=10000000", "train.precision=bf16")
    assert exp.overrides_for("ovcA11_N6", "acac") == ("total_timesteps=10000000",)
    assert exp.runs((1,), {"ovcA7"}, None) == []


def test_large_experiments_name_their_start(results):
    paper, released = (reproduction.EXPERIMENTS[n] for n in ("overcooked_large_unchopped", "overcooked_large"))
    assert {env for envs, _ in paper.grid for env in envs} == {f"ovc{m}{r}11_N6" for m in "ABC" for r in ("", "R")}
    assert paper.overrides == () and released.overrides == ("env.kwargs.unchopped_start=false",)
    assert reproduction.main(["overcooked_large", "--envs", "ovcB11_N6", "--algos", "acac", "--seeds", "0"]) == 0
    assert results[0][-1] == "env.kwargs.unchopped_start=false"
    assert "run_dir=benchmarks/results/overcooked_large/runs/acac/ovcB11_N6/seed0" in results[0]


@pytest.mark.parametrize("env, preset, unchopped", [
    ("ovcA11_N6", "paper", True), ("ovcCR11_N6", "paper", True), ("ovcA11_N6", "default", None),
    ("ovcA7", "paper", None), ("ovcBR7", "paper", None), ("bp6", "paper", None),
])
def test_the_paper_preset_starts_the_large_maps_unchopped(env, preset, unchopped):
    cfg = compose_config([f"env={env}", f"experiment={preset}"])
    assert dict(cfg.env.kwargs) == ({} if unchopped is None else {"unchopped_start": unchopped})
    # The preset's key takes a plain override; elsewhere it is added with ``+``.
    key = "env.kwargs.unchopped_start=false" if unchopped else "+env.kwargs.unchopped_start=false"
    released = compose_config([f"env={env}", f"experiment={preset}", key])
    assert dict(released.env.kwargs) == {"unchopped_start": False}


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_code_version_ignores_results_but_not_code_edits(tmp_path, monkeypatch):
    repo = tmp_path / "repo"

    def git(*args):
        subprocess.run(["git", *args], cwd=repo, check=True, capture_output=True)

    (repo / "src").mkdir(parents=True)
    (repo / "src" / "m.py").write_text("x = 1\n")
    (repo / "benchmarks" / "results").mkdir(parents=True)
    (repo / "benchmarks" / "results" / "metrics.csv").write_text("a\n")
    git("init", "-q")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "init")
    monkeypatch.setattr(reproduction, "ROOT", repo)
    clean = reproduction.code_version()
    assert clean and clean != "unknown" and not clean.endswith("+dirty")
    (repo / "benchmarks" / "results" / "metrics.csv").write_text("a\n1\n")  # a sweep writing results
    assert reproduction.code_version() == clean
    (repo / "src" / "m.py").write_text("x = 2\n")
    assert reproduction.code_version() == clean + "+dirty"
    monkeypatch.setattr(reproduction, "ROOT", tmp_path / "plain")
    (tmp_path / "plain").mkdir()
    assert reproduction.code_version() == "unknown"


def test_an_interrupted_run_stops_the_sweep(results, monkeypatch):
    launched = []

    def fake_launch(cmd, path, log, core):
        launched.append(path)
        return (130 if len(launched) == 1 else 0), 0.1  # the first run is stopped by Ctrl-C

    monkeypatch.setattr(reproduction, "launch", fake_launch)
    code = reproduction.main(["boxpushing", "--envs", "bp6", "--algos", "acac", "--seeds", "0,1,2"])
    assert code == reproduction.INTERRUPTED and len(launched) == 1
    assert reproduction.main(["boxpushing", "--envs", "bp6", "--algos", "acac", "--seeds", "0,1,2"]) == 0
    assert len(launched) == 1 + 3


def make_toy(num_envs):
    return ToyMacroCore(num_envs=num_envs, max_cycles=20)


class Crash(Exception):
    pass


def crash_after(iteration):
    def hook(counters):
        if counters["iteration"] >= iteration:
            raise Crash

    return hook


def rows(path: Path) -> list[dict]:
    with open(path) as f:
        return [{k: v for k, v in row.items() if not k.startswith("time/")} for row in csv.DictReader(f)]


def test_a_resume_point_carries_an_unfinished_run_to_another_machine(results, tmp_path):
    over = TINY + ["train.max_iterations=4", "train.checkpoint_every=2"]
    full = run_training(compose_config(over), tmp_path / "full", make_core=make_toy)
    run = tmp_path / reproduction.run_dir("boxpushing", "bp6", "acac", 0)
    with pytest.raises(Crash):  # the run stops at iteration 3; its checkpoint is from iteration 2
        run_training(compose_config(over), run, make_core=make_toy, after_iteration=crash_after(3))
    args = ["boxpushing", "--envs", "bp6", "--algos", "acac", "--seeds", "0"]
    assert reproduction.main([*args, "--save-resume-points"]) == 0
    point = tmp_path / "benchmarks/results/boxpushing/resume/acac/bp6/seed0.pt.gz"
    checkpoint = (run / "checkpoints" / "last.pt").read_bytes()
    assert gzip.decompress(point.read_bytes()) == checkpoint
    again = point.read_bytes()
    assert reproduction.main([*args, "--save-resume-points"]) == 0 and point.read_bytes() == again  # byte-stable

    shutil.rmtree(run / "checkpoints")  # a new machine: the tracked files, no checkpoint
    assert reproduction.main([*args, "--dry-run"]) == 0 and not (run / "checkpoints").exists()
    assert reproduction.main(args) == 0
    assert (run / "checkpoints" / "last.pt").read_bytes() == checkpoint and results[-1][-1] == "resume=true"
    resumed = run_training(compose_config(over + ["resume=true"]), run, make_core=make_toy)
    assert resumed.iterations == full.iterations == 4
    assert rows(run / "metrics.csv") == rows(tmp_path / "full" / "metrics.csv")
    assert reproduction.main([*args, "--save-resume-points"]) == 0 and not point.exists()  # finished: dropped


def test_a_sweep_saves_the_resume_point_of_a_run_that_stopped(results, tmp_path, monkeypatch):
    run = tmp_path / reproduction.run_dir("boxpushing", "bp6", "acac", 0)

    def stopped_launch(cmd, path, log, core):  # the run writes a checkpoint and is stopped by Ctrl-C
        save_checkpoint(tmp_path / path / "checkpoints" / "last.pt", {"config": {"env": {"name": "bp6"}}})
        return 130, 0.1

    monkeypatch.setattr(reproduction, "launch", stopped_launch)
    assert reproduction.main(["boxpushing", "--envs", "bp6", "--algos", "acac", "--seeds", "0"]) == 130
    point = tmp_path / "benchmarks/results/boxpushing/resume/acac/bp6/seed0.pt.gz"
    assert gzip.decompress(point.read_bytes()) == (run / "checkpoints" / "last.pt").read_bytes()


def fake_large_checkpoint(path: Path, unchopped: bool) -> None:
    env = {"name": "ovcA11_N6", "max_len": 400, "gamma": 0.995, "kwargs": {"unchopped_start": unchopped}}
    save_checkpoint(path, {"config": {"env": env}})


@pytest.mark.parametrize("where", ["run directory", "resume point"])
def test_a_checkpoint_of_the_other_large_start_is_refused(results, tmp_path, capsys, where):
    run = tmp_path / reproduction.run_dir("overcooked_large", "ovcA11_N6", "acac", 0)
    fake_large_checkpoint(run / "checkpoints" / "last.pt", unchopped=True)
    if where == "resume point":
        assert reproduction.main(["overcooked_large", "--envs", "ovcA11_N6", "--algos", "acac", "--seeds", "0",
                                  "--save-resume-points"]) == 0
        shutil.rmtree(run / "checkpoints")
    args = ["--envs", "ovcA11_N6", "--algos", "acac", "--seeds", "0"]
    assert reproduction.main(["overcooked_large", *args]) == reproduction.REFUSED and results == []
    err = capsys.readouterr().err
    assert "trained with unchopped_start=true" in err and "this sweep runs unchopped_start=false" in err
    assert (run / "checkpoints" / "last.pt").exists() == (where == "run directory")  # nothing restored
    # The experiment whose start it was trained with resumes it.
    matching = tmp_path / "benchmarks/results/overcooked_large_unchopped"
    matching.mkdir(parents=True)
    for part in ("runs", "resume"):
        if (tmp_path / "benchmarks/results/overcooked_large" / part).exists():
            (tmp_path / "benchmarks/results/overcooked_large" / part).rename(matching / part)
    assert reproduction.main(["overcooked_large_unchopped", *args]) == 0 and results[-1][-1] == "resume=true"


def test_a_curve_without_checkpoint_is_not_replaced_unless_asked(results, tmp_path, capsys):
    run = tmp_path / reproduction.run_dir("boxpushing", "bp6", "acac", 0)
    run.mkdir(parents=True)
    (run / "metrics.csv").write_text("timesteps,eval/return_mean\n1000,-3.0\n")
    (run / "status.json").write_text(json.dumps({"status": "interrupted", "timesteps": 1000}))
    args = ["boxpushing", "--envs", "bp6", "--algos", "acac", "--seeds", "0"]
    assert reproduction.main(args) == reproduction.REFUSED and results == []
    assert "--restart-lost" in capsys.readouterr().err
    assert reproduction.main([*args, "--restart-lost"]) == 0 and results[-1][-1] == "overwrite=true"
