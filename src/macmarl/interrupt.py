"""Stop a training run cleanly on Ctrl-C or ``kill``: finish the iteration, checkpoint, exit.

:class:`StopOnSignal` turns the first SIGINT or SIGTERM into a request that the training loop
reads at its next iteration boundary, where the learner, runner and metrics agree with each
other, so the checkpoint written there loses nothing that was finished. The first signal is
acknowledged on the log and restores the previous handlers, so a second Ctrl-C (or ``kill``)
stops the process at once (the trainer then records the run as ``interrupted``).
Only signals that still have their default handling are taken over: one that is ignored
(SIGINT in a background job) or already handled by someone else (submitit's SIGTERM handler
in a Slurm job, which must see preemption) is left alone. Handlers can only be installed from
the main thread; elsewhere (a thread-pool launcher) nothing is installed.
"""

from __future__ import annotations

import logging
import signal
import threading
from types import FrameType, TracebackType
from typing import Any

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
ACKNOWLEDGEMENTS = {
    signal.SIGINT: "Ctrl-C: stopping at the end of this iteration, with a checkpoint; press Ctrl-C again to stop now",
    signal.SIGTERM: "SIGTERM: stopping at the end of this iteration, with a checkpoint; a second SIGTERM stops now",
}
log = logging.getLogger("macmarl")


class TrainingInterrupted(Exception):
    """Raised by the trainer after it checkpointed a run that a signal asked to stop."""

    def __init__(self, signum: int, timesteps: int):
        self.signum = signum
        self.timesteps = timesteps
        super().__init__(f"stopped by {signal.Signals(signum).name} at {timesteps} timesteps; "
                         "a checkpoint was written, resume=true continues the run")

    @property
    def exit_code(self) -> int:
        """The shell's convention for a process ended by this signal (130 for SIGINT)."""
        return 128 + self.signum


class StopOnSignal:
    """``.signum`` becomes the first SIGINT/SIGTERM received between ``install()`` and ``restore()``.

    Also a context manager (``with StopOnSignal() as stop: ...``).
    """

    def __init__(self, signals: tuple[int, ...] = STOP_SIGNALS):
        self.signals = signals
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    @property
    def requested(self) -> bool:
        return self.signum is not None

    def install(self) -> StopOnSignal:
        """Take over each signal that still has its default handling (see the module docstring)."""
        if threading.current_thread() is threading.main_thread():
            for sig in self.signals:
                if signal.getsignal(sig) in (signal.SIG_DFL, signal.default_int_handler):
                    self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def restore(self) -> None:
        """Put back the handlers that were there before ``install()``."""
        for sig, handler in self._previous.items():
            signal.signal(sig, signal.SIG_DFL if handler is None else handler)  # None: set outside Python
        self._previous.clear()

    def __enter__(self) -> StopOnSignal:
        return self.install()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.restore()

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.signum = signum
        self.restore()  # a second signal takes its usual, immediate effect
        log.warning(ACKNOWLEDGEMENTS.get(signum, f"{signal.Signals(signum).name}: stopping at the end of this "
                                                 "iteration, with a checkpoint"))
