"""``macmarl-reproduce`` (``macmarl.reproduction``, ``benchmarks/reproduce.py``): its command line and
one-line refusals, which runs a sweep starts or resumes, the command each gets, the code version it
records (results written during a sweep are not local edits), resume points that carry an
unfinished run to another machine, damaged resume points that skip their run only, the refusals
before a sweep starts (a checkpoint of another Overcooked-Large start, a curve without a
checkpoint), and the run's ``train.log`` (one writer, a crash's traceback in it)."""

from __future__ import annotations

import csv
import gzip
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path, PurePosixPath

import pytest
import torch

import macmarl.zoo.build
from macmarl import provenance
from macmarl.checkpoint import V1, save_checkpoint
from macmarl.reproduction import EXPERIMENTS, Layout, cli, experiments, main, sweep
from macmarl.trainer import run_training
from train_config_helpers import TINY, compose_config
from train_toy_env import ToyMacroCore

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path("benchmarks") / "results"  # the default results directory, under the current directory
LAYOUT = Layout(RESULTS)
REAL_LAUNCH = sweep.launch  # the ``results`` fixture replaces it


@pytest.fixture
def results(tmp_path, monkeypatch):
    """A working directory ``tmp_path`` whose sweeps launch nothing (the launches are recorded)."""
    launched: list[list[str]] = []

    def fake_launch(cmd, path, log, core):
        launched.append(cmd)
        return 0, 0.1

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sweep, "launch", fake_launch)
    monkeypatch.setattr(cli, "report", lambda layout, name, reference: None)
    monkeypatch.setattr(sweep, "machine_info", lambda: {})
    return launched


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    env.update(PYTHONPATH=str(ROOT / "src"), WANDB_MODE="disabled", **extra)
    return env


# --- the command line -----------------------------------------------------------------------------

def test_one_command_from_any_directory(tmp_path):
    """``python -m macmarl.reproduction`` and ``benchmarks/reproduce.py`` are the same command, run from
    a directory that is not the checkout; ``macmarl-reproduce`` is its installed name."""
    module = subprocess.run([sys.executable, "-m", "macmarl.reproduction", "--list"], cwd=tmp_path, env=_env(),
                            capture_output=True, text=True, check=True).stdout
    script = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "reproduce.py"), "--list"], cwd=tmp_path,
                            env=_env(), capture_output=True, text=True, check=True).stdout
    assert module == script
    assert [line.split()[0] for line in module.splitlines()] == list(EXPERIMENTS)
    assert re.search(r'^macmarl-reproduce = "macmarl\.reproduction\.cli:main"$',
                     (ROOT / "pyproject.toml").read_text(), re.MULTILINE)
    installed = Path(sys.executable).parent / "macmarl-reproduce"  # there once pip has installed this version
    if installed.is_file():
        assert subprocess.run([str(installed), "--list"], cwd=tmp_path, env=_env(), capture_output=True, text=True,
                              check=True).stdout == module
    assert not list(tmp_path.iterdir())  # listing writes nothing


def test_help_describes_the_results_layout_and_options(tmp_path):
    done = subprocess.run([sys.executable, "-m", "macmarl.reproduction", "--help"], cwd=tmp_path, env=_env(),
                          capture_output=True, text=True)
    assert done.returncode == 0 and done.stderr == ""
    assert done.stdout.startswith("usage: macmarl-reproduce")
    for text in ("<results>/<experiment>/runs/<algo>/<env>/seed<k>/", "--results", "--save-resume-points",
                 "--restart-lost", "--dry-run", "--report-only", "--jobs", "commands.jsonl"):
        assert text in done.stdout


@pytest.mark.parametrize("argv, message", [
    (["nope"], "no experiment 'nope'; choose one of boxpushing, "),
    (["boxpushing", "--envs", "bp7"], "--envs bp7: not in boxpushing's grid; choose from bp6, bp8, bp10, "),
    (["boxpushing", "--algos", "acac,ppo"], "--algos ppo: not in boxpushing's grid; choose from acac, "),
    (["boxpushing", "--seeds", "0,x"], "--seeds 0,x: give comma-separated integers"),
    (["boxpushing", "--jobs", "0"], "--jobs 0: give at least 1"),
    (["boxpushing", "--jobs", "two"], "argument --jobs: invalid int value: 'two'"),
    (["boxpushing", "--cores", "0,a"], "--cores 0,a: give comma-separated CPU numbers"),
    (["boxpushing", "--bogus"], "unrecognized arguments: --bogus"),
    (["boxpushing", "algo.c_lr=0.003"], "extra overrides change the results: give them a --tag"),
    (["boxpushing", "--tag", "a/b", "algo.c_lr=0.003"], "--tag 'a/b': give a plain name"),
])
def test_a_bad_command_line_is_refused_in_one_line(results, tmp_path, capsys, argv, message):
    assert main(argv) == cli.REFUSED and results == []
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith(f"macmarl-reproduce: {message}")
    assert not list(tmp_path.iterdir())  # a refused command writes nothing


@pytest.mark.parametrize("override, message", [
    ("env.max_len=abc", "env.max_len"),
    ("algo.nonexistent=1", "algo.nonexistent"),
])
def test_a_run_the_trainer_would_refuse_refuses_the_sweep(results, tmp_path, capsys, override, message):
    argv = ["boxpushing", "--envs", "bp6", "--algos", "acac", "--seeds", "0", "--tag", "t", override]
    assert main(argv) == cli.REFUSED and results == []
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("macmarl-reproduce: refused: ") and message in err
    assert not (tmp_path / RESULTS).exists()


def test_command_follows_the_run_state():
    resume = sweep.train_command("bp6", "acac", 3, Path("r"), "resumable", ["algo.c_lr=0.003"])
    fresh = sweep.train_command("bp6", "acac", 3, Path("r"), "fresh", [])
    assert resume[-2:] == ["resume=true", "algo.c_lr=0.003"] and fresh[-1] == "overwrite=true"
    assert "experiment=paper" in fresh and "seed=3" in fresh and "run_dir=r" in fresh
    assert fresh[:3] == ["python", "-m", "macmarl.train"]  # launched as this interpreter's ``-m macmarl.train``


def test_grid_is_seed_major_and_filters():
    runs = EXPERIMENTS["boxpushing"].runs((0, 1), {"bp6"}, {"acac", "mac_niacc"})
    assert runs == [("bp6", "acac", 0), ("bp6", "mac_niacc", 0), ("bp6", "acac", 1), ("bp6", "mac_niacc", 1)]


def _cpu_units(monkeypatch, avx512_bf16: bool, amx: bool) -> None:
    monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda: avx512_bf16)
    monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda: amx)
    monkeypatch.setattr(torch.backends.mkldnn, "is_available", lambda: True)


@pytest.mark.parametrize("avx512_bf16, amx, precision", [
    (True, False, "bf16"), (False, True, "bf16"), (True, True, "bf16"), (False, False, "fp32"),
])
def test_a_campaign_runs_block_by_block_with_its_own_overrides(monkeypatch, avx512_bf16, amx, precision):
    exp = EXPERIMENTS["overcooked_claim"]
    runs = exp.runs(exp.seeds, None, None)
    # Item 1 (both 7x7 Rand maps, three algorithms, three seeds), then the short ovcA7 control on
    # seed 0 only, then the Large block.
    assert runs[:6] == [(env, algo, 0) for env in ("ovcCR7", "ovcAR7") for algo in ("acac", "mac_niacc", "mac_iaicc")]
    assert runs[18:20] == [("ovcA7", "mac_niacc", 0), ("ovcA7", "mac_iaicc", 0)]
    assert runs[20:] == [("ovcA11_N6", "acac", s) for s in (0, 1, 2)]
    assert exp.runs((1,), {"ovcA7"}, None) == []
    # The 7x7 blocks run bf16 where the CPU has bf16 units, fp32 where it has none; Large stays fp32.
    _cpu_units(monkeypatch, avx512_bf16, amx)
    assert experiments.cpu_precision() == precision
    assert exp.overrides_for("ovcCR7", "mac_niacc") == ("total_timesteps=10000000", f"train.precision={precision}")
    assert exp.overrides_for("ovcA7", "mac_iaicc") == ("total_timesteps=10000000", f"train.precision={precision}")
    assert exp.overrides_for("ovcA11_N6", "acac") == ("total_timesteps=10000000",)


def test_the_campaign_command_names_this_cpus_precision(results, monkeypatch, capsys):
    _cpu_units(monkeypatch, False, False)  # this machine's kind: no bf16 units
    assert main(["overcooked_claim", "--envs", "ovcCR7", "--algos", "acac", "--seeds", "0", "--dry-run"]) == 0
    command = capsys.readouterr().out.splitlines()[-1]
    assert command.endswith("total_timesteps=10000000 train.precision=fp32") and results == []


def test_large_experiments_name_their_start(results):
    paper, released = (EXPERIMENTS[n] for n in ("overcooked_large_unchopped", "overcooked_large"))
    assert {env for envs, _ in paper.grid for env in envs} == {f"ovc{m}{r}11_N6" for m in "ABC" for r in ("", "R")}
    assert paper.overrides == () and released.overrides == ("env.kwargs.unchopped_start=false",)
    assert main(["overcooked_large", "--envs", "ovcB11_N6", "--algos", "acac", "--seeds", "0"]) == 0
    assert results[0][-1] == "env.kwargs.unchopped_start=false"
    assert "run_dir=benchmarks/results/overcooked_large/runs/acac/ovcB11_N6/seed0" in results[0]


def test_the_results_directory_is_an_argument(results, tmp_path):
    elsewhere = tmp_path / "scratch" / "results"
    assert main(["boxpushing", "--envs", "bp6", "--algos", "acac", "--seeds", "0", "--results", str(elsewhere)]) == 0
    assert f"run_dir={elsewhere}/boxpushing/runs/acac/bp6/seed0" in results[0]
    assert (elsewhere / "boxpushing" / "machine.json").is_file() and not (tmp_path / RESULTS).exists()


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


# --- provenance -----------------------------------------------------------------------------------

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
    clean = provenance.code_version(repo)
    assert clean and clean != "unknown" and not clean.endswith(provenance.DIRTY)
    (repo / "benchmarks" / "results" / "metrics.csv").write_text("a\n1\n")  # a sweep writing results
    assert provenance.code_version(repo) == clean
    (repo / "src" / "m.py").write_text("x = 2\n")
    assert provenance.code_version(repo) == clean + "+dirty"
    (tmp_path / "plain").mkdir()
    assert provenance.code_version(tmp_path / "plain") == "unknown"
    monkeypatch.setattr(provenance, "checkout_root", lambda: None)  # an installed package, not a checkout
    assert provenance.code_version() == f"macmarl=={macmarl.__version__}"


def test_one_code_version_and_one_cpu_description_for_every_caller():
    assert sweep.code_version is provenance.code_version and macmarl.zoo.build.code_version is provenance.code_version
    assert sweep.machine_info is provenance.machine_info
    info = provenance.machine_info()
    assert info["cpu"] == provenance.cpu_model() and info["code"] == provenance.code_version()
    for script in ("train_throughput.py", "collection_time.py"):
        text = (ROOT / "benchmarks" / script).read_text()
        assert "from macmarl.provenance import cpu_model" in text and "def cpu_model" not in text


# --- running ----------------------------------------------------------------------------------------

def test_an_interrupted_run_stops_the_sweep(results, monkeypatch):
    launched = []

    def fake_launch(cmd, path, log, core):
        launched.append(path)
        return (130 if len(launched) == 1 else 0), 0.1  # the first run is stopped by Ctrl-C

    monkeypatch.setattr(sweep, "launch", fake_launch)
    code = main(["boxpushing", "--envs", "bp6", "--algos", "acac", "--seeds", "0,1,2"])
    assert code == sweep.INTERRUPTED and len(launched) == 1
    assert main(["boxpushing", "--envs", "bp6", "--algos", "acac", "--seeds", "0,1,2"]) == 0
    assert len(launched) == 1 + 3


STOPPABLE_CHILD = """
import signal, sys, time
from pathlib import Path
def stop(signum, frame):
    Path(sys.argv[1]).write_text(signal.Signals(signum).name)
    sys.exit(128 + signum)  # as the trainer exits after its checkpoint
signal.signal(signal.SIGTERM, stop)
Path(sys.argv[2]).write_text("running")
time.sleep(60)
"""


def test_a_sigterm_to_the_sweep_reaches_its_runs_and_starts_nothing_more(results, tmp_path, monkeypatch):
    """``kill SWEEP_PID`` (a background sweep ignores Ctrl-C): every running run gets the SIGTERM once,
    checkpoints and stops; the sweep starts no further run and exits 130, its own handler undone."""
    import signal
    import threading
    import time

    got, running = tmp_path / "got", tmp_path / "running"
    launched = []

    def launch_stoppable_child(cmd, path, log, core):
        launched.append(path)
        return REAL_LAUNCH(["python", "-c", STOPPABLE_CHILD, str(got), str(running)], path, log, core)

    def kill_the_sweep_once_its_run_runs():
        deadline = time.monotonic() + 30
        while not running.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        os.kill(os.getpid(), signal.SIGTERM)

    monkeypatch.setattr(sweep, "launch", launch_stoppable_child)
    before = signal.getsignal(signal.SIGTERM)
    killer = threading.Thread(target=kill_the_sweep_once_its_run_runs)
    killer.start()
    code = main(["boxpushing", "--envs", "bp6", "--algos", "acac", "--seeds", "0,1,2", "--no-report"])
    killer.join()
    assert code == sweep.INTERRUPTED and len(launched) == 1
    assert got.read_text() == "SIGTERM"
    assert signal.getsignal(signal.SIGTERM) == before


def test_the_sweep_writes_no_run_file_itself(tmp_path, monkeypatch, capsys):
    """The child is the one writer of its run directory: the sweep prints its console, prefixed with
    the run, and records the command; it opens no ``train.log`` and makes no directory."""
    monkeypatch.chdir(tmp_path)
    run = RESULTS / "x" / "runs" / "acac" / "bp6" / "seed0"
    log = tmp_path / "commands.jsonl"
    child = "import sys; print('to stdout'); print('to stderr', file=sys.stderr); sys.exit(3)"
    rc, _ = sweep.launch(["python", "-c", child], run, log, None)
    assert rc == 3 and not (tmp_path / RESULTS).exists()
    out = capsys.readouterr().out.splitlines()
    assert sorted(out) == ["[acac/bp6/seed0] to stderr", "[acac/bp6/seed0] to stdout"]
    (record,) = [json.loads(line) for line in log.read_text().splitlines()]
    assert record["rc"] == 3 and record["code"] == provenance.code_version()


CRASHING_ENV = '''
"""bp6 as a PettingZoo env whose 50th step raises: a run that crashes after its first checkpoints."""
import macmarl_envs


def make(**kwargs):
    env = macmarl_envs.make("bp6", **kwargs)
    step, calls = env.step, [0]

    def crashing_step(actions):
        calls[0] += 1
        if calls[0] >= 50:
            raise RuntimeError("the env broke")
        return step(actions)

    env.step = crashing_step
    return env
'''
SMALL = ["train.n_env=2", "train.train_freq=2", "train.eval_freq=4", "train.eval_num_epi=2",
         "train.checkpoint_every=1", "algo.actor_mlp=[8,8]", "algo.actor_rnn=8", "algo.critic_mlp=[8,8]",
         "algo.critic_rnn=8", "env.max_len=20"]


@pytest.mark.slow
def test_a_crash_traceback_ends_up_in_train_log_once(tmp_path, monkeypatch):
    """A real child that crashes, then is resumed and crashes again: each traceback is in its
    ``train.log`` once, and no line is written twice (the sweep does not write the log)."""
    (tmp_path / "crashing_env.py").write_text(CRASHING_ENV)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("PYTHONPATH", str(tmp_path))
    monkeypatch.setenv("WANDB_MODE", "disabled")
    argv = ["boxpushing", "--envs", "bp6", "--algos", "acac", "--seeds", "0", "--tag", "crash", "--no-report",
            *SMALL, "++env.entry_point=crashing_env:make"]
    assert main(argv) == 1
    run = LAYOUT.run_dir("boxpushing_crash", "bp6", "acac", 0)
    first = (run / "train.log").read_text()
    assert first.count("Traceback (most recent call last)") == 1 and first.count("RuntimeError: the env broke") == 1
    assert json.loads((run / "status.json").read_text())["status"] == "failed"
    assert (run / "checkpoints" / "last.pt").is_file()  # it crashed after a checkpoint: the next sweep resumes it

    assert main(argv) == 1
    commands = [json.loads(line)["cmd"] for line in (run.parents[3] / "commands.jsonl").read_text().splitlines()]
    assert [c.split()[10] for c in commands] == ["overwrite=true", "resume=true"]
    log = (run / "train.log").read_text()
    assert log.startswith(first)
    assert log.count("Traceback (most recent call last)") == 2 and log.count("RuntimeError: the env broke") == 2
    assert log.count("resumed ") == 1
    stamped = [line for line in log.splitlines() if line.startswith("[")]
    assert len(stamped) == len(set(stamped)) >= 3  # one writer: no log line twice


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
    run = tmp_path / LAYOUT.run_dir("boxpushing", "bp6", "acac", 0)
    with pytest.raises(Crash):  # the run stops at iteration 3; its checkpoint is from iteration 2
        run_training(compose_config(over), run, make_core=make_toy, after_iteration=crash_after(3))
    args = ["boxpushing", "--envs", "bp6", "--algos", "acac", "--seeds", "0"]
    assert main([*args, "--save-resume-points"]) == 0
    point = tmp_path / "benchmarks/results/boxpushing/resume/acac/bp6/seed0.pt.gz"
    checkpoint = (run / "checkpoints" / "last.pt").read_bytes()
    assert gzip.decompress(point.read_bytes()) == checkpoint
    again = point.read_bytes()
    assert main([*args, "--save-resume-points"]) == 0 and point.read_bytes() == again  # byte-stable

    shutil.rmtree(run / "checkpoints")  # a new machine: the tracked files, no checkpoint
    assert main([*args, "--dry-run"]) == 0 and not (run / "checkpoints").exists()
    assert main(args) == 0
    assert (run / "checkpoints" / "last.pt").read_bytes() == checkpoint and results[-1][-1] == "resume=true"
    resumed = run_training(compose_config(over + ["resume=true"]), run, make_core=make_toy)
    assert resumed.iterations == full.iterations == 4
    assert rows(run / "metrics.csv") == rows(tmp_path / "full" / "metrics.csv")
    assert main([*args, "--save-resume-points"]) == 0 and not point.exists()  # finished: dropped


def test_a_sweep_saves_the_resume_point_of_a_run_that_stopped(results, tmp_path, monkeypatch):
    run = tmp_path / LAYOUT.run_dir("boxpushing", "bp6", "acac", 0)

    def stopped_launch(cmd, path, log, core):  # the run writes a checkpoint and is stopped by Ctrl-C
        save_checkpoint(tmp_path / path / "checkpoints" / "last.pt", {"config": {"env": {"name": "bp6"}}})
        return 130, 0.1

    monkeypatch.setattr(sweep, "launch", stopped_launch)
    assert main(["boxpushing", "--envs", "bp6", "--algos", "acac", "--seeds", "0"]) == 130
    point = tmp_path / "benchmarks/results/boxpushing/resume/acac/bp6/seed0.pt.gz"
    assert gzip.decompress(point.read_bytes()) == (run / "checkpoints" / "last.pt").read_bytes()


# --- damaged resume points and checkpoints ---------------------------------------------------------

def _checkpoint_bytes(tmp_path: Path) -> bytes:
    save_checkpoint(tmp_path / "good.pt", {"config": {"env": {"name": "bp6"}}})
    return (tmp_path / "good.pt").read_bytes()


def _v1_checkpoint_bytes(tmp_path: Path) -> bytes:
    """A checkpoint as format v1 wrote it: a pickled object (an env core then; a path here) beside the tensors."""
    torch.save({"format": V1, "config": {"env": {"name": "bp6"}}, "runner": {"core": PurePosixPath("core")}},
               tmp_path / "v1.pt")
    return (tmp_path / "v1.pt").read_bytes()


DAMAGED_POINTS = {
    "truncated": (lambda tmp: gzip.compress(_checkpoint_bytes(tmp), mtime=0)[:-40], "is damaged (EOFError"),
    "lfs pointer": (lambda tmp: b"version https://git-lfs.github.com/spec/v1\noid sha256:" + b"0" * 64 +
                    b"\nsize 11171582\n", "is a Git LFS pointer, not the file itself: fetch it (git lfs pull)"),
    "not gzip": (lambda tmp: b"\x00" * 100, "is damaged (BadGzipFile"),
    "truncated inside": (lambda tmp: gzip.compress(_checkpoint_bytes(tmp)[:300], mtime=0), "is corrupt"),
    "format v1": (lambda tmp: gzip.compress(_v1_checkpoint_bytes(tmp), mtime=0),
                  f"holds pickled Python objects, which can run code when loaded, as checkpoints of format v1 "
                  f"(before macmarl-checkpoint-v2) do: if it is one and you trust where it came from, convert it "
                  f"with python {sweep.CONVERT_SCRIPT} {LAYOUT.resume_point('boxpushing', 'bp6', 'acac', 0)} "),
}


def _assert_skipped_alone(results, capsys, name: Path, message: str) -> None:
    """Seed 0 (damaged) is skipped with one line naming ``name``, seed 1 runs, the sweep exits 1."""
    assert main(["boxpushing", "--envs", "bp6", "--algos", "acac", "--seeds", "0,1"]) == 1
    assert [next(a for a in cmd if a.startswith("seed=")) for cmd in results] == ["seed=1"]
    err = capsys.readouterr().err.splitlines()
    assert err and all(line.startswith(f"macmarl-reproduce: skipped: {LAYOUT.run_dir('boxpushing', 'bp6', 'acac', 0)}: "
                                       f"{name} ") for line in err)
    assert len(set(err)) == 1 and message in err[0]  # the same line before the runs and at the end


@pytest.mark.parametrize("damage", list(DAMAGED_POINTS))
def test_a_damaged_resume_point_skips_its_run_and_the_others_go_on(results, tmp_path, capsys, damage):
    make, message = DAMAGED_POINTS[damage]
    point = LAYOUT.resume_point("boxpushing", "bp6", "acac", 0)
    point.parent.mkdir(parents=True)
    point.write_bytes(make(tmp_path))
    _assert_skipped_alone(results, capsys, point, message)
    assert not (tmp_path / LAYOUT.run_dir("boxpushing", "bp6", "acac", 0)).exists()  # nothing restored
    assert list(point.parent.iterdir()) == [point]  # the point itself as it was, no temporary file left


def test_a_damaged_checkpoint_in_the_run_directory_skips_its_run(results, tmp_path, capsys):
    run = LAYOUT.run_dir("boxpushing", "bp6", "acac", 0)
    (run / "checkpoints").mkdir(parents=True)
    (run / "checkpoints" / "last.pt").write_bytes(_checkpoint_bytes(tmp_path)[:300])
    _assert_skipped_alone(results, capsys, run / "checkpoints" / "last.pt", "is corrupt")


# --- refusals before a sweep starts -------------------------------------------------------------------

def fake_large_checkpoint(path: Path, unchopped: bool) -> None:
    env = {"name": "ovcA11_N6", "max_len": 400, "gamma": 0.995, "kwargs": {"unchopped_start": unchopped}}
    save_checkpoint(path, {"config": {"env": env}})


@pytest.mark.parametrize("where", ["run directory", "resume point"])
def test_a_checkpoint_of_the_other_large_start_is_refused(results, tmp_path, capsys, where):
    run = tmp_path / LAYOUT.run_dir("overcooked_large", "ovcA11_N6", "acac", 0)
    fake_large_checkpoint(run / "checkpoints" / "last.pt", unchopped=True)
    if where == "resume point":
        assert main(["overcooked_large", "--envs", "ovcA11_N6", "--algos", "acac", "--seeds", "0",
                     "--save-resume-points"]) == 0
        shutil.rmtree(run / "checkpoints")
    args = ["--envs", "ovcA11_N6", "--algos", "acac", "--seeds", "0"]
    assert main(["overcooked_large", *args]) == cli.REFUSED and results == []
    err = capsys.readouterr().err
    assert "trained with unchopped_start=true" in err and "this sweep runs unchopped_start=false" in err
    assert (run / "checkpoints" / "last.pt").exists() == (where == "run directory")  # nothing restored
    # The experiment whose start it was trained with resumes it.
    matching = tmp_path / "benchmarks/results/overcooked_large_unchopped"
    matching.mkdir(parents=True)
    for part in ("runs", "resume"):
        if (tmp_path / "benchmarks/results/overcooked_large" / part).exists():
            (tmp_path / "benchmarks/results/overcooked_large" / part).rename(matching / part)
    assert main(["overcooked_large_unchopped", *args]) == 0 and results[-1][-1] == "resume=true"


@pytest.mark.parametrize("trained, machine", [("fp32", "bf16"), ("bf16", "bf16"), ("bf16", "fp32")])
def test_a_resumed_run_keeps_the_precision_it_was_trained_with(results, tmp_path, capsys, monkeypatch, trained,
                                                               machine):
    """overcooked_claim picks a new 7x7 run's precision by the CPU; a run it resumes keeps its own, and a
    bf16 run on a CPU without bf16 units is skipped (the other runs go on)."""
    import macmarl.algorithms.precision as precision

    run = tmp_path / LAYOUT.run_dir("overcooked_claim", "ovcCR7", "acac", 0)
    save_checkpoint(run / "checkpoints" / "last.pt", {"config": {"env": {"name": "ovcCR7"},
                                                                 "train": {"precision": trained}}})
    monkeypatch.setattr(experiments, "cpu_precision", lambda: machine)
    monkeypatch.setattr(precision, "bf16_support", lambda device: (machine == "bf16", "no bf16 units here"))
    rc = main(["overcooked_claim", "--envs", "ovcCR7", "--algos", "acac", "--seeds", "0,1"])
    fresh = [cmd for cmd in results if "seed=1" in cmd]
    assert len(fresh) == 1 and f"train.precision={machine}" in fresh[0]
    resumed = [cmd for cmd in results if "seed=0" in cmd]
    if trained == "bf16" and machine == "fp32":
        assert rc == 1 and resumed == []
        assert "trained with train.precision=bf16 and no bf16 units here" in capsys.readouterr().err
    else:
        assert rc == 0 and len(resumed) == 1 and "resume=true" in resumed[0]
        assert [a for a in resumed[0] if a.startswith("train.precision=")] == [f"train.precision={trained}"]


def test_a_curve_without_checkpoint_is_not_replaced_unless_asked(results, tmp_path, capsys):
    run = tmp_path / LAYOUT.run_dir("boxpushing", "bp6", "acac", 0)
    run.mkdir(parents=True)
    (run / "metrics.csv").write_text("timesteps,eval/return_mean\n1000,-3.0\n")
    (run / "status.json").write_text(json.dumps({"status": "interrupted", "timesteps": 1000}))
    args = ["boxpushing", "--envs", "bp6", "--algos", "acac", "--seeds", "0"]
    assert main(args) == cli.REFUSED and results == []
    assert "--restart-lost" in capsys.readouterr().err
    assert main([*args, "--restart-lost"]) == 0 and results[-1][-1] == "overwrite=true"
