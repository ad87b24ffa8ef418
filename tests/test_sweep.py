"""Hydra multiruns of ``macmarl-train`` end to end: launcher configs, run directories, report.

* the joblib launcher (``hydra/launcher=local``) runs a tiny sweep in parallel processes;
* the submitit launcher with its local executor (``hydra/launcher=submitit_local``, the Slurm
  code path) runs a job that is preempted after its first checkpoint; the requeued job must
  get ``resume=true`` and continue from that checkpoint in the same run directory;
* the Slurm launcher (``hydra/launcher=slurm``) is run against a stand-in ``sbatch`` that
  records the batch script: the config's partition, time, CPUs, memory and array parallelism
  must reach it, and each pickled job must requeue itself with ``resume=true``;
* ``macmarl-report`` then aggregates each sweep.

The sweeps use the trainer's ``experiment=smoke`` preset (a few seconds per run), so the report
is asked to include smoke runs (it skips them otherwise).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

import macmarl.train  # noqa: F401  (the Hydra app these tests launch: a broken app fails here, loudly)
from hydra_plugins.macmarl_launchers.resuming_submitit import ResumingLocalLauncher, with_resume
from macmarl.report import build_report

REPO = Path(__file__).resolve().parents[1]
SMOKE = ["experiment=smoke", "logger=disabled", "env=bp6", "algo=acac"]
RUN_FILES = ("metrics.csv", "config.yaml", "status.json", "checkpoints", "train.log", ".hydra")


def train_command(sweep_dir: Path, *overrides: str) -> list[str]:
    return [sys.executable, "-m", "macmarl.train", "--multirun", *SMOKE, *overrides, f"hydra.sweep.dir={sweep_dir}"]


def subprocess_env() -> dict[str, str]:
    env = dict(os.environ, WANDB_MODE="disabled")
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO / "src"), env.get("PYTHONPATH")]))
    return env


def assert_finished_run(run_dir: Path, seed: int) -> dict[str, object]:
    for name in RUN_FILES:
        assert (run_dir / name).exists(), f"{run_dir} lacks {name}"
    status = json.loads((run_dir / "status.json").read_text())
    assert status["status"] == "finished", status
    assert (status["env"], status["algo"], status["seed"]) == ("bp6", "acac", seed)
    return status


def test_with_resume_replaces_any_resume_override() -> None:
    assert with_resume(["env=bp6", "seed=1"]) == ["env=bp6", "seed=1", "resume=true"]
    assert with_resume(["resume=false", "seed=1"]) == ["seed=1", "resume=true"]
    assert with_resume(["+resume=true"]) == ["resume=true"]
    assert with_resume(["resume_from=x"]) == ["resume_from=x", "resume=true"]


def test_checkpoint_requeues_the_same_job_with_resume() -> None:
    launcher = ResumingLocalLauncher(submitit_folder="/tmp/unused")
    delayed = launcher.checkpoint(["env=bp6", "seed=3"], "hydra.sweep.dir", 7, "job_id_for_7", {})
    assert delayed.function is launcher
    assert delayed.args == (["env=bp6", "seed=3", "resume=true"], "hydra.sweep.dir", 7, "job_id_for_7", {})


@pytest.mark.slow
def test_local_joblib_multirun_writes_run_dirs_and_report(tmp_path: Path) -> None:
    sweep = tmp_path / "multirun"
    done = subprocess.run(
        train_command(sweep, "seed=0,1", "total_timesteps=800", "hydra/launcher=local", "hydra.launcher.n_jobs=2"),
        cwd=REPO, env=subprocess_env(), capture_output=True, text=True, timeout=300,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "Joblib.Parallel(n_jobs=2" in done.stdout + done.stderr
    for seed in (0, 1):
        assert_finished_run(sweep / "acac" / "bp6" / f"seed{seed}", seed)

    result = build_report(sweep, out_dir=tmp_path / "report", include_smoke=True)  # smoke runs are skipped otherwise
    assert [(row["env"], row["algorithm"], row["seeds"]) for row in result.rows] == [("bp6", "acac", 2)]
    assert not result.unfinished
    assert (tmp_path / "report" / "learning_curves.png").stat().st_size > 0


def _job_processes(sweep: Path) -> list[int]:
    """Pids of the submitit job processes (ours: started by this test) working for ``sweep``."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"submitit.core._submit" in argv and any(str(sweep).encode() in arg for arg in argv):
            pids.append(int(entry.name))
    return pids


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="finding the job process needs /proc")
def test_submitit_local_requeued_job_resumes_from_checkpoint(tmp_path: Path) -> None:
    import submitit

    sweep = tmp_path / "multirun"
    run_dir = sweep / "acac" / "bp6" / "seed0"
    command = train_command(sweep, "seed=0", "hydra/launcher=submitit_local",
                            "total_timesteps=1500", "train.checkpoint_every=2")
    with subprocess.Popen(command, cwd=REPO, env=subprocess_env(), stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True) as sweep_process:
        try:
            checkpoint = run_dir / "checkpoints" / "last.pt"
            deadline = time.monotonic() + 240
            while not checkpoint.exists() and sweep_process.poll() is None and time.monotonic() < deadline:
                time.sleep(0.02)
            assert checkpoint.exists(), "the job wrote no checkpoint"
            jobs = _job_processes(sweep)
            assert len(jobs) == 1, jobs
            os.kill(jobs[0], submitit.JobEnvironment._usr_sig())  # what Slurm does before preempting
            output, _ = sweep_process.communicate(timeout=300)
        finally:
            if sweep_process.poll() is None:
                sweep_process.kill()
    assert sweep_process.returncode == 0, output[-4000:]

    assert_finished_run(run_dir, 0)
    logs = "".join(path.read_text() for path in (sweep / ".submitit").rglob("*_log.*"))
    assert "this job is preempted" in logs and "Requeued job" in logs
    assert "resumed " in logs  # the trainer's message when it loads the checkpoint
    assert "resume: true" in (run_dir / "config.yaml").read_text()

    result = build_report(sweep, out_dir=tmp_path / "report", include_smoke=True)  # smoke runs are skipped otherwise
    assert [(row["env"], row["algorithm"], row["seeds"]) for row in result.rows] == [("bp6", "acac", 1)]
    assert [run.name for run in result.runs] == ["acac/bp6/seed0"]  # .submitit/ is not a run
    iterations = result.runs[0].metrics["iteration"]
    assert list(iterations) == sorted(set(iterations)), "resumed run logged an iteration twice"


FAKE_SBATCH = """#!/bin/sh
cp "$1" "$SBATCH_CAPTURE"
echo "Submitted batch job 4242"
"""


@pytest.mark.slow
def test_slurm_launcher_writes_the_configured_batch_script(tmp_path: Path) -> None:
    from submitit.core.utils import DelayedSubmission

    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "sbatch").write_text(FAKE_SBATCH)
    (bin_dir / "srun").write_text("#!/bin/sh\nexit 0\n")  # submitit only checks that srun exists
    for tool in bin_dir.iterdir():
        tool.chmod(0o755)
    sweep, script = tmp_path / "multirun", tmp_path / "sbatch_script.sh"
    env = subprocess_env()
    env.update(PATH=f"{bin_dir}{os.pathsep}{env['PATH']}", SBATCH_CAPTURE=str(script))
    command = train_command(sweep, "seed=0,1,2", "hydra/launcher=slurm", "hydra.launcher.partition=short",
                            "hydra.launcher.timeout_min=90", "hydra.launcher.cpus_per_task=3",
                            "hydra.launcher.mem_gb=5", "hydra.launcher.array_parallelism=2")
    last_pickle = sweep / ".submitit" / "4242_2" / "4242_2_submitted.pkl"
    # Nothing ever runs the jobs, so the sweep process waits for them forever: stop it ourselves.
    with subprocess.Popen(command, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) as process:
        try:
            deadline = time.monotonic() + 120
            while not last_pickle.exists() and process.poll() is None and time.monotonic() < deadline:
                time.sleep(0.05)
        finally:
            process.kill()
    assert script.exists() and last_pickle.exists(), "the Slurm launcher submitted nothing"

    flags = {line.split()[1] for line in script.read_text().splitlines() if line.startswith("#SBATCH")}
    expected = {"--partition=short", "--time=90", "--cpus-per-task=3", "--mem=5GB", "--array=0-2%2",
                "--signal=USR2@120"}
    assert expected <= flags, sorted(flags)

    job = DelayedSubmission.load(last_pickle)
    assert type(job.function).__name__ == "ResumingSlurmLauncher"
    assert "seed=2" in job.args[0] and "resume=true" not in job.args[0]
    requeued = job.function.checkpoint(*job.args)
    assert requeued.args[0][-1] == "resume=true" and "seed=2" in requeued.args[0]
