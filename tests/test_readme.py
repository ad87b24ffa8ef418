"""Every ```python block of README.md runs as written, so the README cannot drift from the code.

Each block runs on its own (a fresh namespace, a temporary working directory), as a reader
would paste it. One documented substitution keeps the suite fast: a block that trains (it calls
``train`` or ``run_training``) gets ``"train.max_iterations=1", "train.n_env=2", "logger=disabled"`` before
each ``"total_timesteps=..."`` override, so it runs one iteration of the same code path without
starting wandb; such a block must spell its budget that way (the test fails otherwise, rather
than train for minutes).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
FENCE = re.compile(r"^```python\n(.*?)^```", re.S | re.M)
HEADING = re.compile(r"^#+ (.+)$", re.M)
BUDGET = '"total_timesteps='
TINY_BUDGET = '"train.max_iterations=1", "train.n_env=2", "logger=disabled", "total_timesteps='


def readme_blocks() -> list[tuple[str, str]]:
    """``(id, code)`` of every python block: the heading above it, numbered within that section."""
    text = README.read_text(encoding="utf-8")
    blocks, seen = [], {}
    for match in FENCE.finditer(text):
        headings = HEADING.findall(text, 0, match.start())
        section = headings[-1] if headings else "top"
        seen[section] = seen.get(section, 0) + 1
        blocks.append((f"{section} #{seen[section]}", match.group(1)))
    return blocks


BLOCKS = readme_blocks()


def test_the_readme_has_python_blocks():
    assert len(BLOCKS) >= 3  # plain PettingZoo, the batched core, your own env


TRAINS = re.compile(r"\b(run_training|train)\(")


def as_tested(code: str) -> str:
    if not TRAINS.search(code):
        return code
    assert BUDGET in code, "a README block that trains must set its budget as a \"total_timesteps=N\" override"
    return code.replace(BUDGET, TINY_BUDGET)


@pytest.mark.parametrize("code", [code for _, code in BLOCKS], ids=[name for name, _ in BLOCKS])
def test_readme_block_runs(code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(as_tested(code), str(README), "exec"), {"__name__": "__readme__"})


# --- The Set-up commands, in the README's order (smoke, the default run, the report) -------------

SETUP = re.compile(r"^## Set-up\n.*?^```bash\n(.*?)^```", re.S | re.M)
MODULES = {"macmarl-train": "macmarl.train", "macmarl-report": "macmarl.report"}
# The default run's budget shrunk to two iterations with one evaluation (the command is the README's).
TINY_RUN = ["train.max_iterations=2", "train.n_env=2", "train.train_freq=4", "train.eval_freq=8",
            "train.eval_num_epi=2", "logger=disabled"]


def setup_commands() -> list[list[str]]:
    """The ``macmarl-*`` command lines of the Set-up block, without their comments."""
    block = SETUP.search(README.read_text(encoding="utf-8")).group(1)
    lines = [line.split("#", 1)[0].split() for line in block.splitlines()]
    return [words for words in lines if words and words[0] in MODULES]


def test_the_setup_commands_run_in_order_and_the_report_skips_the_smoke_run(tmp_path):
    import os
    import subprocess
    import sys

    commands = setup_commands()
    assert [c[0] for c in commands] == ["macmarl-train", "macmarl-train", "macmarl-report"], commands
    env = dict(os.environ, PYTHONPATH=str(README.parent / "src"), WANDB_MODE="disabled")
    for name, *args in commands:
        extra = TINY_RUN if name == "macmarl-train" else []
        out = subprocess.run([sys.executable, "-m", MODULES[name], *args, *extra], cwd=tmp_path, env=env,
                             capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, f"{name} {' '.join(args)}: {out.stderr[-2000:]}"
    assert "1 runs found (1 finished); 0 did not finish; skipped 1 smoke run (not results)" in out.stdout
    assert "smoke/acac/bp6/seed0: smoke" in out.stdout
    assert not (tmp_path / "wandb").exists()


def test_the_own_env_route_prints_progress_and_writes_train_log_like_the_cli(tmp_path):
    import os
    import subprocess
    import sys

    (code,) = [code for name, code in BLOCKS if name.startswith("Your own PettingZoo env")]
    # One iteration that ends with an evaluation, the moment a progress line is printed.
    one_evaluation = code.replace(BUDGET, '"train.max_iterations=1", "train.n_env=2", "train.train_freq=2", '
                                          '"train.eval_freq=2", "train.eval_num_epi=1", "logger=disabled", ' + BUDGET)
    env = dict(os.environ, PYTHONPATH=str(README.parent / "src"), WANDB_MODE="disabled")
    out = subprocess.run([sys.executable, "-c", one_evaluation], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "my_env/acac/seed0 it 1 timesteps" in out.stdout  # the progress line of each evaluation
    assert "finished runs/acac/my_env/seed0: 1 iterations" in out.stdout
    log = (tmp_path / "runs/acac/my_env/seed0/train.log").read_text()
    assert "my_env/acac/seed0 it 1 timesteps" in log and "finished runs/acac/my_env/seed0" in log


def test_the_algo_table_lists_every_public_algo():
    text = README.read_text(encoding="utf-8")
    table = text[text.index("| `algo=` | what |"):]
    table = table[:table.index("\n\n")]
    listed = set(re.findall(r"`([^`]+)`", "\n".join(line.split("|")[1] for line in table.splitlines()[2:])))
    public = {p.stem for p in (README.parent / "conf" / "algo").glob("*.yaml") if not p.stem.startswith("_")}
    assert listed == public


def test_the_config_folder_example_composes_through_hydra_searchpath(tmp_path):
    from macmarl.train import compose_config

    section = README.read_text(encoding="utf-8").split("### Configuration: your own config folder", 1)[1]
    yaml_block = re.search(r"^```yaml\n(.*?)^```", section, re.S | re.M).group(1)
    name = re.search(r"my_conf/experiment/(\w+)\.yaml", section).group(1)
    (tmp_path / "my_conf" / "experiment").mkdir(parents=True)
    (tmp_path / "my_conf" / "experiment" / f"{name}.yaml").write_text(yaml_block)
    cfg = compose_config([f"hydra.searchpath=[file://{tmp_path / 'my_conf'}]", f"experiment={name}"])
    assert cfg.env.name == "bp8" and cfg.total_timesteps == 1000 and cfg.train.n_env == 4  # smoke's
