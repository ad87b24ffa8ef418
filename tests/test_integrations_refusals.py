"""What the README's "Use with other libraries" promises about its routes, checked without the
libraries: an AEC env handed to a wrapper that needs a ParallelEnv is refused by name, every
install line is one that works from a checkout, and every example sets torch's threads as the
trainer does."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
from pettingzoo.utils import parallel_to_aec

import macmarl_envs
from macmarl_envs.wrappers import MacroActionWrapper, ReadyOnlyParallelEnv, ready_aec

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("make_aec", [lambda: parallel_to_aec(macmarl_envs.make("bp6")),
                                      lambda: ready_aec(macmarl_envs.make("bp6"))], ids=["parallel_to_aec", "ready_aec"])
@pytest.mark.parametrize("wrap", [ReadyOnlyParallelEnv, lambda env: MacroActionWrapper(env, [])],
                         ids=["ReadyOnlyParallelEnv", "MacroActionWrapper"])
def test_an_aec_env_is_refused_by_name(make_aec, wrap):
    with pytest.raises(TypeError, match=r"needs a PettingZoo ParallelEnv; \w+ is an AEC env .*aec_to_parallel"):
        wrap(make_aec())


def test_install_lines_are_the_checkout_form():
    texts = {p: p.read_text(encoding="utf-8") for p in [ROOT / "README.md", *(ROOT / "examples").glob("*.py"),
                                                         *(ROOT / "src").rglob("*.py")]}
    wrong = [str(p.relative_to(ROOT)) for p, t in texts.items() if re.search(r"pip install ['\"]macmarl\[", t)]
    assert not wrong, f"macmarl is on no package index; write pip install -e '.[extra]' in {wrong}"


@pytest.mark.parametrize("example", ["torchrl_masked_ppo", "benchmarl_mappo", "rllib_ppo", "agilerl_ippo"])
def test_examples_set_torch_threads_like_the_trainer(example):
    tree = ast.parse((ROOT / "examples" / f"{example}.py").read_text(encoding="utf-8"))
    (main,) = [node for node in tree.body if isinstance(node, ast.FunctionDef) and node.name == "main"]
    calls = [ast.unparse(node) for node in ast.walk(main) if isinstance(node, ast.Call)]
    assert "torch.set_num_threads(args.threads)" in calls
    assert any("'--threads'" in call and "default=1" in call for call in calls)


def test_the_mpe_example_trains_into_the_run_layout_like_the_cli(tmp_path):
    import os
    import subprocess
    import sys

    pytest.importorskip("mpe2", reason="MPE2 is optional: pip install -e '.[mpe]'")
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), WANDB_MODE="disabled")
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "train_mpe_macro.py"), "--timesteps", "100",
                          "train.max_iterations=1", "train.n_env=2", "train.train_freq=2", "train.eval_freq=2",
                          "train.eval_num_epi=1"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "random macro-actions: mean return" in out.stdout and "finished runs/acac/mpe_spread3/seed0" in out.stdout
    assert (tmp_path / "runs" / "acac" / "mpe_spread3" / "seed0" / "train.log").is_file()
