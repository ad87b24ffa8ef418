"""``macmarl-train`` / ``python -m macmarl.train``: the Hydra app over the configs ``pkg://macmarl.conf``.

The configs are ``conf/`` at the top of the repository, which is also the package
``macmarl.conf`` (``src/macmarl/conf`` links to it; a wheel carries the files), so the app runs
the same from a checkout, an editable install or a wheel, from any directory. Your own config
folder joins the search path with ``hydra.searchpath=[file:///path/to/my_conf]`` (README,
"Configuration").

Examples::

    macmarl-train                                   # ACAC on bp6, paper settings
    macmarl-train env=bp10 algo=acac seed=3 total_timesteps=500000
    macmarl-train experiment=smoke                  # seconds; writes runs/smoke/acac/bp6/seed0
    macmarl-train env=bp10 seed=3 resume=true       # continue a killed run in its directory
    macmarl-train -m env=bp6,bp8,bp10 seed=0,1,2,3,4

A run writes everything into its own directory, ``runs/<algo>/<env>/seed<k>`` or ``run_dir=...``
(a sweep's job: ``multirun/<date>/<algo>/<env>/seed<k>``), and only once the trainer has
accepted the start: Hydra's ``.hydra/`` files and ``train.log`` included (the run's log lines, and the
traceback of a crash). A refused start
(a run already there, a corrupt or mismatched checkpoint, a bad value) prints one line and
exits 1, leaving every file as it was (in a sweep, Hydra names the job first); so does a
command line whose config does not compose (an unknown env or algo, a value of the wrong type),
checked before Hydra starts (:func:`composition_problem`). ``HYDRA_FULL_ERROR=1`` shows the
whole traceback instead.
Ctrl-C (or SIGTERM) stops a run at the end of its current iteration with a checkpoint, so
``resume=true`` continues with nothing lost; a second Ctrl-C stops it at once.
"""

from __future__ import annotations

import logging
import logging.handlers
import os
import sys
from pathlib import Path
from typing import Any, Callable, Sequence

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from hydra.errors import CompactHydraException, MissingConfigException
from omegaconf import DictConfig, OmegaConf

import macmarl.conf
from macmarl.atomic import atomic_write
from macmarl.config import expected_value, register_configs, unknown_setting

CONF_PACKAGE = "macmarl.conf"  # Hydra's pkg://macmarl.conf: conf/ at the repo root, carried by the wheel
CONF_DIR = Path(macmarl.conf.__file__).parent
LOG_FORMAT = "[%(asctime)s][%(name)s][%(levelname)s] - %(message)s"  # Hydra's own


def _either(value: Any, fallback: Any) -> Any:
    return value if value not in (None, "") else fallback


def _episodes_in(total_timesteps: int, max_len: int, fraction: float) -> int:
    return max(1, int(float(fraction) * int(total_timesteps) / int(max_len)))


def register_resolvers() -> None:
    """The config's resolvers (idempotent).

    ``${macmarl.either:a,b}``: ``a`` unless it is empty, else ``b`` (the run directory);
    ``${macmarl.episodes_in:total_timesteps,max_len,fraction}``: how many episodes of
    ``max_len`` micro-steps ``fraction`` of the budget holds (a schedule that spans a fraction
    of the run, whatever its length).
    """
    for name, resolver in (("macmarl.either", _either), ("macmarl.episodes_in", _episodes_in)):
        if not OmegaConf.has_resolver(name):
            OmegaConf.register_new_resolver(name, resolver)


register_configs()
register_resolvers()


class StartRefused(CompactHydraException):
    """A sweep job's refused start, which Hydra prints as its message alone, without a traceback."""


def compose_config(overrides: list[str] | tuple[str, ...] = (), *, with_hydra: bool = False) -> DictConfig:
    """The config ``macmarl-train <overrides>`` would run, for programmatic use (``with_hydra``: with
    its ``hydra:`` node, as the app sees it). ``hydra.searchpath=[file:///abs/my_conf]`` adds a config
    folder of yours.

    >>> cfg = compose_config(["env=bp10", "seed=3"])   # then train(cfg, run_dir), below
    """
    from hydra import compose, initialize_config_module

    register_configs()
    register_resolvers()
    with initialize_config_module(CONF_PACKAGE, version_base="1.3"):
        return compose("config", overrides=list(overrides), return_hydra_config=with_hydra)


def _one_line(exc: BaseException) -> str:
    """A composition error in one line: the unknown group option with the valid (public) ones, or
    Hydra's message with its cause (OmegaConf's, naming the key and the expected type or choices)."""
    from omegaconf.errors import ConfigAttributeError, ConfigKeyError, ValidationError

    if isinstance(exc, MissingConfigException) and exc.missing_cfg_file and exc.options is not None:
        group, _, name = str(exc.missing_cfg_file).rpartition("/")
        choices = ", ".join(sorted(o for o in exc.options if not o.startswith("_")))  # _*: shared bases
        return f"{group}={name}: no such {group} config; choose one of {choices}"
    cause = exc.__cause__
    if isinstance(cause, (ConfigAttributeError, ConfigKeyError)) and getattr(cause, "full_key", None):
        return unknown_setting(str(cause.full_key))
    if isinstance(cause, ValidationError) and getattr(cause, "full_key", None):
        key, expected = str(cause.full_key), expected_value(str(cause.full_key))
        if expected is not None:
            return f"{key}={cause.value}: {key} takes {expected}, not {cause.value!r}"
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    text = " ".join(lines).replace("Error merging override ", "", 1)
    if cause is not None and str(cause).strip():
        text += ": " + str(cause).strip().splitlines()[0]
    return text


def _sweep_variants(overrides: Sequence[str]) -> list[list[str]]:
    """Override lists covering every value of a sweep: the first value of each sweep, then each other
    value of one sweep at a time (each bad value of ``seed=0,1,abc`` shows up without the product)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    choices = []
    for override in OverridesParser.create().parse_overrides(list(overrides)):
        if override.is_sweep_override():
            choices.append([f"{override.get_key_element()}={v}" for v in override.sweep_string_iterator()])
        else:
            choices.append([override.input_line])
    first = [values[0] for values in choices]
    variants = [first]
    for i, values in enumerate(choices):
        variants += [first[:i] + [value] + first[i + 1:] for value in values[1:]]
    return variants


def _hydra_answers(args: Any) -> bool:
    """Whether Hydra's parsed command line asks Hydra itself (help, info, another config ...), not a run."""
    return bool(args.help or args.hydra_help or args.shell_completion or args.info or args.experimental_rerun
                or args.config_path or args.config_name or args.config_dir)


def composition_problem(argv: Sequence[str]) -> str | None:
    """Why the config of ``macmarl-train <argv>`` (every job of a ``-m`` sweep) does not compose, in
    one line; ``None`` when it does, or when Hydra itself is to answer (``--help``, ``--config-dir`` ...)."""
    from hydra._internal.utils import get_args_parser  # the parser hydra.main itself uses
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    try:
        args = get_args_parser().parse_args(list(argv))
    except SystemExit:
        return None  # Hydra's own usage message
    if _hydra_answers(args):
        return None
    try:
        for overrides in _sweep_variants(args.overrides) if args.multirun else [args.overrides]:
            compose_config(overrides)
    except (HydraException, OmegaConfBaseException, ValueError) as exc:
        return _one_line(exc)
    return None


def _new_directories(path: Path) -> list[Path]:
    """``path`` and those of its parents that do not exist yet, deepest first."""
    return [d for d in (path, *path.parents) if not d.exists()]


def _remove_if_empty(directories: Sequence[Path]) -> None:
    """Remove ``directories`` (deepest first) while they are empty: what Hydra made for a refused start."""
    for directory in directories:
        try:
            directory.rmdir()
        except OSError:
            break


# The directories Hydra is about to create for a single run (its run directory and the parents it
# lacks), seen before Hydra starts: a refused start removes them again (a refused start creates nothing).
_MADE_FOR_THE_RUN: list[Path] = []


def _directories_hydra_will_make(argv: Sequence[str]) -> list[Path]:
    """The directories missing below ``hydra.run.dir`` of ``macmarl-train <argv>`` (none for a sweep,
    whose job directories are handled by the job itself, or for Hydra's own flags)."""
    from hydra._internal.utils import get_args_parser

    try:
        args = get_args_parser().parse_args(list(argv))
    except SystemExit:
        return []  # Hydra prints its usage message
    if args.multirun or args.cfg or _hydra_answers(args):
        return []
    cfg = compose_config(args.overrides, with_hydra=True)
    return _new_directories(Path(str(OmegaConf.select(cfg, "hydra.run.dir"))))


def _undo_directories(run_dir: Path) -> None:
    """After a refused start: remove the empty directories Hydra made for it. A single run: those
    seen missing before Hydra started; a sweep's job: its job directory and the empty parents
    below the sweep directory (another job of the sweep may still need them: rmdir then fails)."""
    if HydraConfig.get().mode == RunMode.RUN:
        _remove_if_empty(_MADE_FOR_THE_RUN)
        return
    sweep_dir = Path(HydraConfig.get().sweep.dir).absolute()
    _remove_if_empty([d for d in (run_dir.absolute(), *run_dir.absolute().parents) if sweep_dir in d.parents])


def run_dir_of(cfg: DictConfig) -> Path:
    """``cfg.run_dir`` when given, else the directory Hydra made for this job."""
    if cfg.run_dir:
        return Path(cfg.run_dir)
    return Path(HydraConfig.get().runtime.output_dir)


COMPILING = ("numba is compiling the kernels of the env and the learner: about a minute, on the first run "
             "after an install only (numba caches them)")


def kernels_compiled() -> bool:
    """Whether numba's cache holds compiled kernels of macmarl (an index file ``*.nbi``), so a run
    starts in seconds; ``False`` on the first run after an install."""
    import macmarl_envs

    roots = [Path(os.environ["NUMBA_CACHE_DIR"])] if os.environ.get("NUMBA_CACHE_DIR") else [
        Path(macmarl.conf.__file__).parents[1], Path(macmarl_envs.__file__).parent]
    return any(next(root.rglob("*.nbi"), None) is not None for root in roots if root.is_dir())


def _announcing_compilation(cfg: DictConfig, make_core: Callable[[int], Any] | None) -> Callable[[int], Any]:
    """``make_core`` (default: the cores ``cfg`` names), saying on the console before its first call,
    when numba's cache is empty, that the kernels are compiling (the start is accepted by then, and
    the env's first steps compile). Built at that call, inside the trainer's checks: a bad
    ``env.entry_point`` is a refused start."""
    from macmarl.trainer import default_core_factory

    state: dict[str, Any] = {"make": make_core, "announce": not kernels_compiled()}

    def make(num_envs: int) -> Any:
        if state["announce"]:
            state["announce"] = False
            logging.getLogger("macmarl").info(COMPILING)
        if state["make"] is None:
            state["make"] = default_core_factory(cfg)
        return state["make"](num_envs)

    return make


class RunLog:
    """``train.log`` in a run directory: the ``macmarl`` log lines of the run, opened once the trainer
    has accepted the start (the ``on_start`` of :func:`~macmarl.trainer.run_training`). The file is
    opened again when it is replaced or removed under the run (``git stash`` of a tracked results
    directory), so later lines land in the file at that path, not in an unlinked one."""

    def __init__(self) -> None:
        self.handler: logging.Handler | None = None

    def __call__(self, run_dir: Path) -> None:
        self.handler = logging.handlers.WatchedFileHandler(run_dir / "train.log")
        self.handler.setFormatter(logging.Formatter(LOG_FORMAT))
        logging.getLogger().addHandler(self.handler)

    def record_crash(self) -> None:
        """Write the exception being handled, with its traceback, to ``train.log`` alone (the console
        shows it anyway): a crashed run's log says why it ended."""
        if self.handler is not None:
            self.handler.handle(logging.getLogger("macmarl").makeRecord(
                "macmarl", logging.ERROR, __file__, 0, "the run crashed:", (), sys.exc_info()))

    def close(self) -> None:
        if self.handler is not None:
            logging.getLogger().removeHandler(self.handler)
            self.handler.close()
            self.handler = None


class HydraRunFiles(RunLog):
    """Writes what Hydra would have written into a run directory: ``.hydra/`` and ``train.log``.

    ``conf/config.yaml`` turns Hydra's own writing off (``hydra.output_subdir: null``, a console-only
    job logging), because Hydra writes before the task starts, into directories that may hold
    another run; the trainer calls this once it has accepted the start.
    """

    def __init__(self, cfg: DictConfig):
        super().__init__()
        self.cfg = cfg

    def __call__(self, run_dir: Path) -> None:
        hydra_dir = run_dir / ".hydra"
        hydra_dir.mkdir(parents=True, exist_ok=True)
        hydra_cfg = HydraConfig.instance().cfg
        atomic_write(hydra_dir / "config.yaml", OmegaConf.to_yaml(self.cfg))
        atomic_write(hydra_dir / "hydra.yaml", OmegaConf.to_yaml(hydra_cfg))
        atomic_write(hydra_dir / "overrides.yaml", OmegaConf.to_yaml(hydra_cfg.hydra.overrides.task))
        super().__call__(run_dir)


def _logged_run(cfg: DictConfig, run_dir: str | Path, make_core: Callable[[int], Any] | None,
                files: RunLog) -> Any:
    """One run as ``macmarl-train`` makes it: the compiling note, ``train.log``, the closing line."""
    from macmarl.interrupt import TrainingInterrupted
    from macmarl.rundir import RunRefused
    from macmarl.trainer import run_training

    log = logging.getLogger("macmarl")
    log.setLevel(logging.INFO)
    make = _announcing_compilation(cfg, make_core)
    try:
        result = run_training(cfg, run_dir, make, on_start=files)
        log.info("finished %s: %d iterations, %d timesteps, %.1f s, final eval return %.3f",
                 result.run_dir, result.iterations, result.timesteps, result.wall_s, result.final_return)
        return result
    except TrainingInterrupted as stop:
        log.warning("%s: %s", run_dir, stop)
        raise
    except KeyboardInterrupt:
        log.warning("%s: stopped at once by a second Ctrl-C; resume=true continues from the last checkpoint", run_dir)
        raise
    except RunRefused:
        raise
    except Exception:
        files.record_crash()
        raise
    finally:
        files.close()


def train(cfg: DictConfig, run_dir: str | Path, make_core: Callable[[int], Any] | None = None) -> Any:
    """:func:`macmarl.trainer.run_training` as ``macmarl-train`` runs it, from Python: progress on the
    console (a bar on a terminal, log lines otherwise; ``logger.progress``), ``train.log`` in the run
    directory and a closing line. Returns the :class:`~macmarl.trainer.TrainResult`; a refused start
    raises :class:`~macmarl.rundir.RunRefused` (one line) and writes nothing.

    >>> train(compose_config(["env=bp8"]), "runs/acac/bp8/seed0")   # or make_core=... for your own env
    """
    root = logging.getLogger()
    console = None
    if not root.handlers:  # logging is not set up (a script, a notebook): print as the app does
        console = logging.StreamHandler(sys.stdout)
        console.setFormatter(logging.Formatter(LOG_FORMAT))
        root.addHandler(console)
    try:
        return _logged_run(cfg, run_dir, make_core, RunLog())
    finally:
        if console is not None:
            root.removeHandler(console)


@hydra.main(config_path=f"pkg://{CONF_PACKAGE}", config_name="config", version_base="1.3")
def app(cfg: DictConfig) -> float:
    """The Hydra task: one run of the composed config."""
    from macmarl.interrupt import TrainingInterrupted
    from macmarl.rundir import RunRefused

    run_dir = run_dir_of(cfg)
    try:
        return _logged_run(cfg, run_dir, None, HydraRunFiles(cfg)).final_return
    except RunRefused as refused:
        _undo_directories(Path(HydraConfig.get().runtime.output_dir))
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        if HydraConfig.get().mode == RunMode.RUN:
            print(f"macmarl-train: {refused}", file=sys.stderr)
            sys.exit(1)
        raise StartRefused(f"macmarl-train: {refused}") from None  # a sweep's job: Hydra names it, then this line
    except TrainingInterrupted as stop:  # said on the console and in train.log by _logged_run
        sys.exit(stop.exit_code)
    except KeyboardInterrupt:
        sys.exit(130)


def main() -> None:
    """Entry point of ``macmarl-train``: a command line whose config does not compose is refused in one
    line (exit 1) before Hydra starts; otherwise the Hydra app runs (``HYDRA_FULL_ERROR=1``: Hydra alone)."""
    if os.environ.get("HYDRA_FULL_ERROR") != "1":
        problem = composition_problem(sys.argv[1:])
        if problem is not None:
            print(f"macmarl-train: {problem}", file=sys.stderr)
            sys.exit(1)
        _MADE_FOR_THE_RUN[:] = _directories_hydra_will_make(sys.argv[1:])
    app()


if __name__ == "__main__":
    main()
