"""Where a sweep's files live: everything under one results directory, given by the user.

``<results>/<experiment>/runs/<algo>/<env>/seed<k>/`` holds each run, ``resume/`` its resume
point, ``report/`` the report, ``commands.jsonl`` every command run and ``machine.json`` the
machine. Nothing here depends on where macmarl is installed: the results directory is an
argument (``--results``; default ``benchmarks/results`` under the current directory, the
checkout's own results when run from a checkout), and paths stay as the user gave them, so a
recorded command (``run_dir=benchmarks/results/...``) can be run again from the same directory.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

DEFAULT_RESULTS = Path("benchmarks") / "results"


@dataclass(frozen=True)
class Layout:
    """The files of the experiments under ``results``."""

    results: Path = DEFAULT_RESULTS

    def experiment(self, name: str) -> Path:
        return Path(self.results) / name

    def run_dir(self, name: str, env: str, algo: str, seed: int) -> Path:
        return self.experiment(name) / "runs" / algo / env / f"seed{seed}"

    def resume_point(self, name: str, env: str, algo: str, seed: int) -> Path:
        """Where the tracked, gzipped copy of an unfinished run's last checkpoint lives."""
        return self.experiment(name) / "resume" / algo / env / f"seed{seed}.pt.gz"
