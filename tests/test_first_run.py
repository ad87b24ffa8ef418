"""The first hour's small promises: the first run after an install says that numba is compiling
(about a minute of silence otherwise), and only then; wandb starts without a deprecation warning;
what macmarl-eval writes into the checkout (--gif team.gif) is ignored by git."""

from __future__ import annotations

import logging
import shutil
import subprocess
from pathlib import Path

import pytest

from macmarl import train


def test_an_empty_kernel_cache_is_announced_once_before_the_first_core(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert not train.kernels_compiled()
    made = []
    make = train._announcing_compilation(None, lambda n: made.append(n) or n)
    with caplog.at_level(logging.INFO, logger="macmarl"):
        assert make(4) == 4 and make(4) == 4
    assert made == [4, 4]
    assert [r.getMessage() for r in caplog.records].count(train.COMPILING) == 1
    assert "first run after an install only" in train.COMPILING


def test_a_filled_kernel_cache_is_not_announced(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    (tmp_path / "macmarl_envs" / "boxpushing").mkdir(parents=True)
    (tmp_path / "macmarl_envs" / "boxpushing" / "rules.step-10.py311.nbi").write_bytes(b"")
    assert train.kernels_compiled()
    with caplog.at_level(logging.INFO, logger="macmarl"):
        train._announcing_compilation(None, lambda n: n)(2)
    assert train.COMPILING not in [r.getMessage() for r in caplog.records]


def test_wandb_gets_the_reinit_value_its_version_takes():
    from macmarl.metrics import _reinit

    assert _reinit("0.31.0") == "finish_previous" and _reinit("0.19.10") == "finish_previous"
    assert _reinit("0.19.9") is True and _reinit("0.16.6") is True  # before the string form existed


def test_what_macmarl_eval_writes_into_the_checkout_is_ignored_by_git():
    root = Path(__file__).resolve().parents[1]
    if shutil.which("git") is None or not (root / ".git").exists():
        pytest.skip("not a git checkout")
    for name in ("team.gif", "team.png"):
        assert subprocess.run(["git", "check-ignore", "-q", name], cwd=root).returncode == 0, name
    assert subprocess.run(["git", "check-ignore", "-q", "docs/img/new.png"], cwd=root).returncode == 1
