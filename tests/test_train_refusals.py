"""Every bad start of ``macmarl-train`` is one line that names the problem and what is valid, exits 1
and creates nothing: a command line whose config does not compose (an unknown env or algo, a
value of the wrong type, ``seed=abc``), checked before Hydra starts (``composition_problem``),
and a start the trainer refuses (a bad value, a finished run asked for more without its checkpoint)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from macmarl.rundir import RunRefused
from macmarl.train import composition_problem
from macmarl.trainer import run_training
from train_config_helpers import TINY, compose_config

ROOT = Path(__file__).resolve().parents[1]


def _cli(cwd: Path, *argv: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), WANDB_MODE="disabled")
    env.pop("HYDRA_FULL_ERROR", None)
    return subprocess.run([sys.executable, "-m", "macmarl.train", *argv], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


def test_an_unknown_env_lists_the_public_envs_only():
    problem = composition_problem(["env=bp7"])
    assert problem.startswith("env=bp7: no such env config; choose one of ")
    choices = problem.split("choose one of ", 1)[1].split(", ")
    assert {"bp6", "bp10", "ovcA7", "ovcCR11_N6", "mpe_spread3"} <= set(choices)
    assert not [c for c in choices if c.startswith("_")]  # _boxpushing, _overcooked7 ...: shared bases


def test_an_unknown_algo_lists_every_public_algo():
    problem = composition_problem(["algo=acca"])
    choices = problem.split("choose one of ", 1)[1].split(", ")
    public = sorted(p.stem for p in (ROOT / "conf" / "algo").glob("*.yaml") if not p.stem.startswith("_"))
    assert problem.startswith("algo=acca: no such algo config") and sorted(choices) == public


@pytest.mark.parametrize("override, message", [
    ("seed=abc", "seed=abc: seed takes an integer, not 'abc'"),
    ("total_timesteps=5e", "total_timesteps=5e: total_timesteps takes an integer, not '5e'"),
    ("algo.clip_ratio=big", "algo.clip_ratio=big: algo.clip_ratio takes a number, not 'big'"),
    ("algo.use_attention=maybe", "algo.use_attention=maybe: algo.use_attention takes true or false, not 'maybe'"),
    ("train.collection=sometimes",
     "train.collection=sometimes: train.collection takes one of faithful, continuous, not 'sometimes'"),
    ("algo.actor_mlp=wide", "algo.actor_mlp=wide: algo.actor_mlp takes a list, like [32,32], not 'wide'"),
    ("algo.clip_ration=0.1", "unknown setting algo.clip_ration (did you mean algo.clip_ratio?): the schema has no "
                             "such key, so the run would ignore it"),
])
def test_a_wrong_value_names_the_key_and_what_it_takes(override, message):
    assert composition_problem([override]) == message


def test_every_value_of_a_sweep_is_checked_and_good_lines_pass():
    assert composition_problem(["-m", "seed=0,1,abc"]) == "seed=abc: seed takes an integer, not 'abc'"
    assert composition_problem(["-m", "env=bp6,bp7"]).startswith("env=bp7: no such env config")
    assert composition_problem(["env=bp8", "algo=mac_niacc", "seed=3"]) is None
    assert composition_problem(["-m", "env=bp6,bp8", "seed=0,1"]) is None
    assert composition_problem(["--help"]) is None  # Hydra answers that itself


@pytest.mark.parametrize("argv", [("env=bp7",), ("seed=abc",), ("algo=acca", "seed=7"),
                                  ("seed=7", "train.precision=fp8"), ("run_dir=a/b/c", "train.precision=fp8")])
def test_a_refused_cli_start_is_one_line_exit_1_and_creates_nothing(tmp_path, argv):
    out = _cli(tmp_path, *argv)
    assert out.returncode == 1, out.stdout[-1000:] + out.stderr[-1000:]
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("macmarl-train: "), out.stderr
    assert not list(tmp_path.iterdir())  # no runs/acac/bp6/seed7, no a/b/c


def test_a_refused_start_keeps_a_directory_that_was_there(tmp_path):
    (tmp_path / "mine").mkdir()
    out = _cli(tmp_path, "run_dir=mine", "train.precision=fp8")
    assert out.returncode == 1 and (tmp_path / "mine").is_dir()


def test_a_finished_run_without_its_checkpoint_asked_for_more_says_what_can_be_done(tmp_path):
    run = tmp_path / "run"
    run_training(compose_config(TINY + ["train.max_iterations=2", "total_timesteps=100"]), run)
    assert json.loads((run / "status.json").read_text())["status"] == "finished"
    (run / "checkpoints" / "last.pt").unlink()
    with pytest.raises(RunRefused) as refused:
        run_training(compose_config(TINY + ["total_timesteps=100000", "resume=true"]), run)
    message = str(refused.value)
    assert "without its checkpoint" in message and "resume=true cannot train it further" in message
    assert "overwrite=true trains it again from step 0" in message and "raise total_timesteps" not in message


def test_a_refusal_names_an_interrupted_run_with_its_article(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "status.json").write_text(json.dumps({"status": "interrupted", "timesteps": 40}))
    with pytest.raises(RunRefused, match="already holds an interrupted run \\(40 timesteps\\): resume=true continues"):
        run_training(compose_config(TINY), run)
