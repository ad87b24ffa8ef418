"""The sweep's report: ``macmarl-report`` over an experiment's runs, beside the paper's numbers.

The paper's curves and final returns (``paper_curves.csv``, ``paper_final_returns.csv``) are
read from ``--reference DIR``; by default from the checkout macmarl is imported from
(``benchmarks/reference/``). An installed package carries no reference files: a sweep that is
to report says so before any run starts (``--reference DIR`` or ``--no-report``).
"""

from __future__ import annotations

import os
from pathlib import Path

from macmarl.provenance import package_source
from macmarl.reproduction.layout import Layout

REFERENCE_FILES = ("paper_curves.csv", "paper_final_returns.csv")


def default_reference() -> Path | None:
    """``benchmarks/reference`` of the checkout whose ``src/`` macmarl is imported from, or ``None``."""
    source = package_source()
    reference = source.parent / "benchmarks" / "reference"
    return reference if source.name == "src" and reference.is_dir() else None


def reference_problem(reference: Path | None) -> str | None:
    """Why the report cannot set the paper's numbers beside the runs (one line), or ``None``."""
    if reference is None:
        return ("no paper reference files: macmarl is not imported from a checkout, so pass --reference DIR "
                f"(a checkout's benchmarks/reference, with {' and '.join(REFERENCE_FILES)}), or --no-report")
    missing = [name for name in REFERENCE_FILES if not (Path(reference) / name).is_file()]
    if missing:
        return f"--reference {reference} lacks {', '.join(missing)}: pass a checkout's benchmarks/reference, or --no-report"
    return None


def report(layout: Layout, experiment: str, reference: Path) -> None:
    """(Re)build ``<results>/<experiment>/report/`` from its runs and the paper's files in ``reference``."""
    from macmarl.report import main as report_main

    runs = layout.experiment(experiment) / "runs"
    if not runs.exists():
        print(f"{experiment}: no runs yet under {runs}")
        return
    rel = os.path.relpath  # the written report names paths as the user typed them
    report_main([rel(runs), "--out", rel(layout.experiment(experiment) / "report"),
                 "--paper-curves", rel(Path(reference) / REFERENCE_FILES[0]),
                 "--paper-final", rel(Path(reference) / REFERENCE_FILES[1])])
