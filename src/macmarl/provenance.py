"""What produced a result: the code version and the machine, recorded beside results and zoo entries.

:func:`code_version` is the one description of the code: ``git describe --always`` of the
checkout that ``macmarl`` is imported from, with the one dirty marker :data:`DIRTY` when that
code (``src``, ``conf``, the benchmark scripts, ``pyproject.toml``) has local edits; results
written into a checkout do not count as edits. An installed package (no checkout) is
``macmarl==<version>``. (Zoo entries written before this module record ``git describe --dirty``,
whose marker is ``-dirty``.) :func:`cpu_model` is the one description of the CPU;
:func:`machine_info` adds the rest of the machine. Sweeps (``commands.jsonl``, ``machine.json``),
the zoo builder and the benchmarks all call these.
"""

from __future__ import annotations

import os
import platform
import subprocess
from pathlib import Path

import macmarl

DIRTY = "+dirty"
CODE_PATHS = ("src", "conf", "benchmarks/*.py", "pyproject.toml")  # what a run imports or reads


def package_source() -> Path:
    """The directory that holds the imported ``macmarl`` package (``src`` of a checkout, or site-packages)."""
    return Path(macmarl.__file__).resolve().parents[1]


def checkout_root() -> Path | None:
    """The git checkout whose ``src/`` the imported ``macmarl`` comes from, or ``None`` (an installed package)."""
    source = package_source()
    root = source.parent
    return root if source.name == "src" and (root / ".git").exists() else None


def code_version(root: Path | None = None) -> str:
    """``git describe --always`` of ``root`` (default: :func:`checkout_root`), ``+dirty`` if its code has
    local edits; ``macmarl==<version>`` for an installed package; ``unknown`` if git cannot say."""
    root = checkout_root() if root is None else Path(root)
    if root is None:
        return f"macmarl=={macmarl.__version__}"
    try:
        described = subprocess.run(["git", "describe", "--always"], cwd=root, capture_output=True, text=True,
                                   timeout=10, check=False)
        edits = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", *CODE_PATHS],
                               cwd=root, capture_output=True, text=True, timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    version = described.stdout.strip()
    if not version or described.returncode != 0 or edits.returncode != 0:
        return "unknown"
    return version + (DIRTY if edits.stdout.strip() else "")


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), else what :mod:`platform` knows."""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_info() -> dict[str, object]:
    """The CPU, core count, Python, torch, platform and code version (``machine.json`` of a sweep)."""
    import torch

    return {"cpu": cpu_model(), "cores": os.cpu_count(), "python": platform.python_version(),
            "torch": torch.__version__, "platform": platform.platform(), "code": code_version()}
