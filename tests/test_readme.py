"""Every ```python block of README.md runs as written, so the README cannot drift from the code.

Each block runs on its own (a fresh namespace, a temporary working directory), as a reader
would paste it. One documented substitution keeps the suite fast: a block that trains (it calls
``run_training``) gets ``"train.max_iterations=1", "train.n_env=2", "logger=disabled"`` before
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


def as_tested(code: str) -> str:
    if "run_training(" not in code:
        return code
    assert BUDGET in code, "a README block that trains must set its budget as a \"total_timesteps=N\" override"
    return code.replace(BUDGET, TINY_BUDGET)


@pytest.mark.parametrize("code", [code for _, code in BLOCKS], ids=[name for name, _ in BLOCKS])
def test_readme_block_runs(code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(as_tested(code), str(README), "exec"), {"__name__": "__readme__"})
