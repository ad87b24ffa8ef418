"""Hydra submitit launchers whose requeued jobs resume from their checkpoint.

Hydra's submitit launcher requeues a preempted or timed-out job with exactly the overrides it
was first launched with, so the trainer would start that run from scratch. These launchers
hand the requeued job the same overrides plus ``resume=true``; the trainer then loads the
newest checkpoint of the run directory (the same directory: the sweep dir and subdir are
unchanged). ``conf/hydra/launcher/slurm.yaml`` and ``submitit_local.yaml`` select them.
Hydra accepts launcher classes only from the ``hydra_plugins`` namespace package, hence the
location of this module.
"""

from __future__ import annotations

import os
import shutil
import sys
from typing import Any, Sequence

from hydra_plugins.hydra_submitit_launcher.submitit_launcher import LocalLauncher, SlurmLauncher

SLURM_TOOLS = ("sbatch", "srun")  # submitit submits with sbatch and requires srun

RESUME_KEY = "resume"


def with_resume(overrides: Sequence[str]) -> list[str]:
    """``overrides`` with any ``resume=...`` replaced by ``resume=true`` (at the end)."""
    kept = [item for item in overrides if item.split("=", 1)[0].lstrip("+~") != RESUME_KEY]
    return [*kept, f"{RESUME_KEY}=true"]


class _ResumeOnRequeue:
    """Mixin over a submitit launcher: its ``checkpoint`` adds ``resume=true`` to the job's overrides.

    submitit calls ``checkpoint`` with the job's original call arguments when the job receives
    its preemption / time-out signal, and requeues the call it returns.
    """

    def checkpoint(self, *args: Any, **kwargs: Any) -> Any:
        import submitit

        if args:
            args = (with_resume(args[0]), *args[1:])
        elif "sweep_overrides" in kwargs:
            kwargs["sweep_overrides"] = with_resume(kwargs["sweep_overrides"])
        else:
            raise TypeError("checkpoint() needs the job's sweep overrides as its first argument")
        return submitit.helpers.DelayedSubmission(self, *args, **kwargs)


class SlurmUnavailable(RuntimeError):
    """``hydra/launcher=slurm`` on a machine without Slurm."""


class ResumingSlurmLauncher(_ResumeOnRequeue, SlurmLauncher):
    """Hydra's Slurm launcher; a requeued job runs with ``resume=true``.

    It checks for Slurm before the sweep starts (Hydra's sweeper creates the sweep directory
    after this), so that a machine without it gets one line, exit status 1 and no empty sweep
    directory; ``HYDRA_FULL_ERROR=1`` raises :class:`SlurmUnavailable` instead.
    """

    def setup(self, **kwargs: Any) -> None:
        missing = [tool for tool in SLURM_TOOLS if shutil.which(tool) is None]
        if missing:
            message = (f"hydra/launcher=slurm needs Slurm, but {' and '.join(missing)} "
                       f"{'is' if len(missing) == 1 else 'are'} not on PATH here: run the sweep on a Slurm login "
                       "node, or use hydra/launcher=local (this machine) or submitit_local")
            if os.environ.get("HYDRA_FULL_ERROR") == "1":
                raise SlurmUnavailable(message)
            print(message, file=sys.stderr)
            sys.exit(1)
        super().setup(**kwargs)


class ResumingLocalLauncher(_ResumeOnRequeue, LocalLauncher):
    """Hydra's local submitit launcher (for tests of the Slurm path); requeues resume too."""
