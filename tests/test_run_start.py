"""A start is checked whole before it writes anything: every refused start leaves every file of
the run byte-identical (an existing run without resume=true, a mismatched or corrupt checkpoint,
an inconsistent metrics.csv, a bad value, resuming a finished run); ``run_state`` names a run
directory's state; the app prints a refusal as one line and exits 1 (a missing Slurm too, without
leaving a sweep directory), puts Hydra's files into the run's own directory, and gives smoke runs
a directory of their own."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from macmarl.checkpoint import CheckpointError
from macmarl.rundir import RunRefused, run_state
from macmarl.trainer import run_training
from train_config_helpers import TINY, compose_config
from train_toy_env import ToyMacroCore

ROOT = Path(__file__).resolve().parents[1]
OVER = TINY + ["train.max_iterations=4", "train.checkpoint_every=2"]


def make_toy(num_envs):
    return ToyMacroCore(num_envs=num_envs, max_cycles=20)


def snapshot(run_dir: Path) -> dict[str, bytes]:
    """Every file below ``run_dir`` with its bytes."""
    return {str(p.relative_to(run_dir)): p.read_bytes() for p in sorted(run_dir.rglob("*")) if p.is_file()}


@pytest.fixture
def finished_run(tmp_path):
    run_dir = tmp_path / "run"
    run_training(compose_config(OVER), run_dir, make_core=make_toy)
    (run_dir / ".hydra").mkdir()
    (run_dir / ".hydra" / "config.yaml").write_text("seed: 0\n")
    (run_dir / "train.log").write_text("the run's log\n")
    return run_dir


def _refused(run_dir, overrides, error=RunRefused, match=None):
    before = snapshot(run_dir)
    with pytest.raises(error, match=match) as info:
        run_training(compose_config(OVER + overrides), run_dir, make_core=make_toy)
    assert snapshot(run_dir) == before
    assert "\n" not in str(info.value)
    return info.value


def test_an_existing_run_is_refused_without_resume_or_overwrite(finished_run):
    _refused(finished_run, [], match="already holds a finished run .*overwrite=true replaces it")
    run_training(compose_config(OVER + ["overwrite=true"]), finished_run, make_core=make_toy)
    assert not (finished_run / ".hydra").exists() and not (finished_run / "train.log").exists()  # replaced


def test_a_mismatched_checkpoint_is_refused_naming_each_key(finished_run):
    # Interrupted, so that resume=true would train: only the mismatch stops it.
    (finished_run / "status.json").write_text(json.dumps({"status": "interrupted", "timesteps": 80}))
    exc = _refused(finished_run, ["resume=true", "train.max_iterations=8", "algo.actor_rnn=16", "seed=5"],
                   CheckpointError)
    assert "seed: checkpoint 0, config 5" in str(exc) and "algo.actor_rnn: checkpoint 8, config 16" in str(exc)
    assert len(str(exc)) < 400


def test_a_corrupt_checkpoint_is_refused(finished_run):
    (finished_run / "status.json").write_text(json.dumps({"status": "interrupted", "timesteps": 80}))
    ckpt = finished_run / "checkpoints" / "last.pt"
    ckpt.write_bytes(ckpt.read_bytes()[:100])
    _refused(finished_run, ["resume=true", "train.max_iterations=8"], CheckpointError, match="corrupt")


def test_a_checkpoint_of_another_env_core_is_refused(finished_run):
    (finished_run / "status.json").write_text(json.dumps({"status": "interrupted", "timesteps": 80}))
    before = snapshot(finished_run)
    with pytest.raises(CheckpointError, match="n_agents: checkpoint 2, env core 3"):
        run_training(compose_config(OVER + ["resume=true", "train.max_iterations=8"]), finished_run,
                     make_core=lambda n: ToyMacroCore(num_envs=n, max_cycles=20, n_agents=3))
    assert snapshot(finished_run) == before


def test_a_metrics_file_shorter_than_the_checkpoint_is_refused(finished_run):
    (finished_run / "status.json").write_text(json.dumps({"status": "interrupted", "timesteps": 80}))
    metrics = finished_run / "metrics.csv"
    metrics.write_text(metrics.read_text().splitlines()[0] + "\n")
    _refused(finished_run, ["resume=true", "train.max_iterations=8"], match="has 0 rows but the run's checkpoint")


def test_a_bad_value_is_refused_before_anything_is_written(tmp_path, finished_run):
    with pytest.raises(RunRefused, match="eval_freq") as info:
        run_training(compose_config(TINY + ["train.eval_freq=2"]), tmp_path / "new", make_core=make_toy)
    assert isinstance(info.value.__cause__, ValueError)
    assert not (tmp_path / "new").exists()
    _refused(finished_run, ["overwrite=true", "train.eval_freq=2"], match="eval_freq")  # overwrite waits too


def test_resuming_a_finished_run_changes_nothing(finished_run, caplog):
    before = snapshot(finished_run)
    with caplog.at_level("INFO", logger="macmarl"):
        result = run_training(compose_config(OVER + ["resume=true"]), finished_run, make_core=make_toy)
    assert snapshot(finished_run) == before
    assert result.iterations == 4 and result.timesteps == json.loads(before["status.json"])["timesteps"]
    assert any("already finished" in r.getMessage() for r in caplog.records)
    (finished_run / "checkpoints" / "last.pt").unlink()  # finished without a checkpoint: still nothing to do
    before = snapshot(finished_run)
    assert run_training(compose_config(OVER + ["resume=true"]), finished_run, make_core=make_toy).timesteps > 0
    assert snapshot(finished_run) == before


def test_a_failure_during_training_is_recorded(tmp_path):
    class Broken(ToyMacroCore):
        def step(self, actions):
            if self._t.max() >= 5:
                raise RuntimeError("the env broke")
            return super().step(actions)

    with pytest.raises(RuntimeError, match="the env broke"):
        run_training(compose_config(TINY), tmp_path / "r", make_core=lambda n: Broken(num_envs=n, max_cycles=20))
    status = json.loads((tmp_path / "r" / "status.json").read_text())
    assert status["status"] == "failed" and status["error"] == "RuntimeError: the env broke"


def test_run_state(tmp_path, finished_run):
    assert run_state(tmp_path / "absent") == "fresh"
    assert run_state(finished_run) == "finished"
    (finished_run / "status.json").write_text(json.dumps({"status": "interrupted"}))
    assert run_state(finished_run) == "resumable"
    (finished_run / "checkpoints" / "last.pt").unlink()
    assert run_state(finished_run) == "fresh"  # killed before its first checkpoint: starts again


# --- the app ------------------------------------------------------------------------------------

def _app(cwd, *args, env_extra=None, path=None):
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    env.update(PYTHONPATH=str(ROOT / "src"), WANDB_MODE="disabled", **(env_extra or {}))
    if path is not None:
        env["PATH"] = path
    return subprocess.run([sys.executable, "-m", "macmarl.train", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


@pytest.mark.slow
def test_the_app_writes_hydra_files_into_run_dir_and_prints_a_refusal_as_one_line(tmp_path):
    run_dir = tmp_path / "mine"
    done = _app(tmp_path, "experiment=smoke", "total_timesteps=200", f"run_dir={run_dir}")
    assert done.returncode == 0, done.stderr[-2000:]
    assert {".hydra", "train.log", "metrics.csv", "status.json"} <= {p.name for p in run_dir.iterdir()}
    assert "finished" in (run_dir / "train.log").read_text()
    assert not (tmp_path / "runs").exists()  # nothing went to the default directory
    before = snapshot(run_dir)
    refused = _app(tmp_path, "experiment=smoke", "total_timesteps=200", f"run_dir={run_dir}", "algo.actor_rnn=16")
    assert refused.returncode == 1
    assert refused.stderr.strip().splitlines() == [
        f"macmarl-train: run directory {run_dir} already holds a finished run ({json.loads(before['status.json'])['timesteps']} "
        "timesteps): resume=true with a larger total_timesteps trains it further, overwrite=true replaces it, "
        "or choose another run_dir or seed"]
    mismatch = _app(tmp_path, "experiment=smoke", "total_timesteps=400", f"run_dir={run_dir}", "algo.actor_rnn=16",
                    "resume=true", env_extra={"HYDRA_FULL_ERROR": "1"})  # the whole traceback
    assert mismatch.returncode == 1 and "Traceback" in mismatch.stderr and "CheckpointError" in mismatch.stderr
    assert "algo.actor_rnn: checkpoint 32, config 16" in mismatch.stderr
    assert snapshot(run_dir) == before


@pytest.mark.slow
def test_a_missing_slurm_is_one_line_and_leaves_no_sweep_directory(tmp_path):
    bin_dir = tmp_path / "bin"  # a PATH without sbatch/srun
    bin_dir.mkdir()
    done = _app(tmp_path, "--multirun", "hydra/launcher=slurm", "experiment=smoke", f"hydra.sweep.dir={tmp_path / 'sw'}",
                path=str(bin_dir))
    assert done.returncode == 1
    assert done.stderr.strip().splitlines() == [
        "hydra/launcher=slurm needs Slurm, but sbatch and srun are not on PATH here: run the sweep on a Slurm login "
        "node, or use hydra/launcher=local (this machine) or submitit_local"]
    assert not (tmp_path / "sw").exists()


def _run_dir_setting(*overrides):
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from macmarl.train import CONF_DIR

    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=list(overrides), return_hydra_config=True)
    return OmegaConf.select(cfg, "hydra.run.dir"), cfg.hydra.output_subdir


def test_run_directories_are_algo_env_seed_and_smoke_has_its_own():
    assert _run_dir_setting() == ("runs/acac/bp6/seed0", None)
    assert _run_dir_setting("env=bp10", "algo=mac_niacc", "seed=3")[0] == "runs/mac_niacc/bp10/seed3"
    assert _run_dir_setting("experiment=smoke")[0] == "runs/smoke/acac/bp6/seed0"
    assert _run_dir_setting("experiment=smoke", "run_dir=/x/y")[0] == "/x/y"
    assert _run_dir_setting("run_dir=elsewhere")[0] == "elsewhere"


def test_the_custom_env_preset_explores_over_a_tenth_of_the_run():
    cfg = compose_config(["experiment=custom_env", "env.max_len=100", "total_timesteps=200000"])
    assert cfg.algo.eps_stable_at == 200  # 100-step episodes in 20,000 steps
    assert compose_config(["experiment=custom_env", "total_timesteps=5000000"]).algo.eps_stable_at == 5000
    assert compose_config().algo.eps_stable_at == 30000  # the paper's schedule stays the default


@pytest.mark.parametrize("spec, match", [("no_colon", "must look like"), ("macmarl_envs:no_such_factory", "cannot be loaded"),
                                         ("no_such_module_xyz:make", "cannot be loaded")])
def test_a_bad_env_entry_point_is_refused_with_its_name(tmp_path, spec, match):
    cfg = compose_config(OVER + [f"++env.entry_point={spec}"])
    with pytest.raises((RunRefused, ValueError), match=match):
        run_training(cfg, tmp_path / "run")
    assert not (tmp_path / "run" / "metrics.csv").exists()


def test_a_run_resumes_on_another_device_setting(finished_run):
    # A stopped run may continue on another machine: train.device is not part of what must match.
    res = run_training(compose_config(OVER + ["resume=true", "train.max_iterations=6", "train.device=auto"]),
                       finished_run, make_core=make_toy)
    assert res.iterations == 6


def test_resume_without_a_checkpoint_keeps_a_curve(finished_run):
    # A fresh clone: the curve is committed, the checkpoint is git-ignored.
    import shutil
    shutil.rmtree(finished_run / "checkpoints")
    status = json.loads((finished_run / "status.json").read_text())
    (finished_run / "status.json").write_text(json.dumps({**status, "status": "interrupted"}))
    rows = len((finished_run / "metrics.csv").read_text().splitlines()) - 1
    exc = _refused(finished_run, ["resume=true", "train.max_iterations=8"], match="holds a curve")
    assert f"({rows} evaluations, last at" in str(exc) and "overwrite=true" in str(exc)
    # overwrite=true is the explicit way to start it again.
    run_training(compose_config(OVER + ["resume=true", "overwrite=true"]), finished_run, make_core=make_toy)
    assert run_state(finished_run) == "finished"


def test_resume_without_a_checkpoint_or_a_curve_starts_again(tmp_path):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "metrics.csv").write_text("timesteps,eval/return_mean\n")  # killed before its first evaluation
    run_training(compose_config(OVER + ["resume=true"]), run_dir, make_core=make_toy)
    assert run_state(run_dir) == "finished"


@pytest.mark.slow
def test_resume_true_on_a_committed_results_directory_changes_nothing(tmp_path):
    committed = ROOT / "benchmarks/results/overcooked7/runs/acac/ovcA7/seed0"
    import shutil
    run_dir = tmp_path / "seed0"
    shutil.copytree(committed, run_dir)
    shutil.rmtree(run_dir / "checkpoints", ignore_errors=True)  # as on a fresh clone
    before = snapshot(run_dir)
    done = _app(tmp_path, f"run_dir={run_dir}", "env=ovcA7", "seed=0", "resume=true")
    assert done.returncode == 1
    assert "holds a curve" in done.stderr and "overwrite=true" in done.stderr
    assert snapshot(run_dir) == before
