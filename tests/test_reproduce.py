"""``benchmarks/reproduce.py``: which runs it starts or resumes, the command each gets, and the
code version it records (results written during a sweep are not local edits)."""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def reproduce():
    spec = importlib.util.spec_from_file_location("reproduce_script", ROOT / "benchmarks" / "reproduce.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    yield module
    del sys.modules[spec.name]


def test_run_state_and_command_follow_the_run_directory(reproduce, tmp_path):
    run = tmp_path / "run"
    assert reproduce.run_state(run) == "fresh"
    (run / "checkpoints").mkdir(parents=True)
    (run / "checkpoints" / "last.pt").write_bytes(b"x")
    (run / "status.json").write_text(json.dumps({"status": "interrupted"}))
    assert reproduce.run_state(run) == "resumable"
    (run / "status.json").write_text(json.dumps({"status": "finished"}))
    assert reproduce.run_state(run) == "finished"

    resume = reproduce.train_command("bp6", "acac", 3, Path("r"), "resumable", ["algo.c_lr=0.003"])
    fresh = reproduce.train_command("bp6", "acac", 3, Path("r"), "fresh", [])
    assert resume[-2:] == ["resume=true", "algo.c_lr=0.003"] and fresh[-1] == "overwrite=true"
    assert "experiment=paper" in fresh and "seed=3" in fresh and "run_dir=r" in fresh


def test_grid_is_seed_major_and_filters(reproduce):
    runs = reproduce.EXPERIMENTS["boxpushing"].runs((0, 1), {"bp6"}, {"acac", "mac_niacc"})
    assert runs == [("bp6", "acac", 0), ("bp6", "mac_niacc", 0), ("bp6", "acac", 1), ("bp6", "mac_niacc", 1)]


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_code_version_ignores_results_but_not_code_edits(reproduce, tmp_path, monkeypatch):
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
    monkeypatch.setattr(reproduce, "ROOT", repo)
    clean = reproduce.code_version()
    assert clean and clean != "unknown" and not clean.endswith("+dirty")
    (repo / "benchmarks" / "results" / "metrics.csv").write_text("a\n1\n")  # a sweep writing results
    assert reproduce.code_version() == clean
    (repo / "src" / "m.py").write_text("x = 2\n")
    assert reproduce.code_version() == clean + "+dirty"
    monkeypatch.setattr(reproduce, "ROOT", tmp_path / "plain")
    (tmp_path / "plain").mkdir()
    assert reproduce.code_version() == "unknown"


def test_an_interrupted_run_stops_the_sweep(reproduce, tmp_path, monkeypatch):
    launched = []

    def fake_launch(cmd, path, log, core):
        launched.append(path)
        return (130 if len(launched) == 1 else 0), 0.1  # the first run is stopped by Ctrl-C

    monkeypatch.setattr(reproduce, "RESULTS", tmp_path / "results")
    monkeypatch.setattr(reproduce, "ROOT", tmp_path)
    monkeypatch.setattr(reproduce, "launch", fake_launch)
    monkeypatch.setattr(reproduce, "report", lambda name: None)
    monkeypatch.setattr(reproduce, "machine_info", lambda: {})
    code = reproduce.main(["boxpushing", "--envs", "bp6", "--algos", "acac", "--seeds", "0,1,2"])
    assert code == reproduce.INTERRUPTED and len(launched) == 1

    launched.clear()
    monkeypatch.setattr(reproduce, "launch", lambda cmd, path, log, core: (launched.append(path), (0, 0.1))[1])
    assert reproduce.main(["boxpushing", "--envs", "bp6", "--algos", "acac", "--seeds", "0,1,2"]) == 0
    assert len(launched) == 3
