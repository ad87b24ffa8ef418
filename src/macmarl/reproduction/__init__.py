"""``macmarl-reproduce``: run the paper's experiments resumably and report them beside the paper's numbers.

Each experiment is a grid of (env, algorithm, seed) runs of ``macmarl-train experiment=paper``
(``--list`` names them). Runs live in ``<results>/<experiment>/runs/<algo>/<env>/seed<k>/``
(``--results DIR``, default ``benchmarks/results`` under the current directory); a finished run
is skipped, an interrupted one resumes from its checkpoint, so the same command can be re-run
to add seeds or to continue after a crash. Ctrl-C (or ``kill PID``, SIGTERM, which a background sweep
passes on to its runs) stops every running run at the end of its iteration with a checkpoint,
saves its resume point and starts no new one. After the runs, ``macmarl-report``
aggregates the directory with the paper's curves and final returns (``--reference DIR``,
default the checkout's ``benchmarks/reference/``) into ``<results>/<experiment>/report/``.
Every command and the machine are recorded beside the results (``commands.jsonl``,
``machine.json``). Runs start from any directory; each is a child process of this Python.

Resume points let a long run continue on another machine: checkpoints are not kept in git
(``.gitignore``), so each unfinished run's ``checkpoints/last.pt`` is also copied, gzipped, to
``<results>/<experiment>/resume/<algo>/<env>/seed<k>.pt.gz`` (tracked) whenever one of its runs
ends unfinished, and by ``--save-resume-points``. A run directory without a checkpoint gets it
back from its resume point before the run starts; a finished run's resume point is dropped.

Before anything starts, each run gets the trainer's checks: its command composes with valid
values, no other process runs its directory, a curve without checkpoint is not replaced unless
``--restart-lost``, a checkpoint (or resume point) was trained with the Overcooked-Large start
the sweep asks for (``env.kwargs.unchopped_start``). A failed check refuses the sweep in one
line per run (exit 2). A damaged checkpoint or resume point (truncated, a Git LFS pointer) skips
its run with a line naming the file, as does one of format v1 (pickled objects: the line names
``benchmarks/diagnostics/convert_checkpoints.py``, which converts it); the other runs go on
(exit 1 at the end). Each run writes its own ``train.log`` (a crash's traceback included); the
sweep prints the runs' consoles, each line prefixed with its run.

    macmarl-reproduce boxpushing --jobs 2
    macmarl-reproduce overcooked7 --seeds 0 --envs ovcA7 --jobs 1
    macmarl-reproduce overcooked_large_unchopped --envs ovcA11_N6 --seeds 0 --cores 1
    macmarl-reproduce overcooked_large_unchopped --save-resume-points
    macmarl-reproduce ablations --report-only
    macmarl-reproduce boxpushing --results /scratch/results --reference ~/macmarl/benchmarks/reference
    macmarl-reproduce --list

(``python -m macmarl.reproduction`` and, in a checkout, ``python benchmarks/reproduce.py`` are the
same command.) Modules: :mod:`~macmarl.reproduction.experiments` (the registry),
:mod:`~macmarl.reproduction.layout` (where files live), :mod:`~macmarl.reproduction.resume_points`,
:mod:`~macmarl.reproduction.sweep` (checks and runs), :mod:`~macmarl.reproduction.report`,
:mod:`~macmarl.reproduction.cli`.
"""

from macmarl.reproduction.cli import main
from macmarl.reproduction.experiments import EXPERIMENTS, Experiment
from macmarl.reproduction.layout import Layout

__all__ = ["EXPERIMENTS", "Experiment", "Layout", "main"]
