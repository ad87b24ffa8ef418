"""One run per directory: a second start while a run holds the directory is refused naming
the holder (PID, host) and changes no file; a lock left by a process that died is taken over;
the lock is held from the start's checks to the end of the run and is gone afterwards."""

import json
import os
import socket
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from macmarl.rundir import LOCK_FILE, RunLock, RunRefused, lock_holder
from macmarl.trainer import run_training
from train_config_helpers import TINY, compose_config
from train_toy_env import ToyMacroCore

OVER = TINY + ["train.max_iterations=4", "train.checkpoint_every=2"]
SRC = Path(__file__).resolve().parents[1] / "src"

HOLD = textwrap.dedent("""
    import sys
    from macmarl.rundir import RunLock
    lock = RunLock(sys.argv[1])
    lock.acquire()
    print("locked", flush=True)
    sys.stdin.read()  # hold the lock until the test closes stdin or kills this process
""")


def make_toy(num_envs):
    return ToyMacroCore(num_envs=num_envs, max_cycles=20)


def snapshot(run_dir: Path) -> dict[str, bytes]:
    return {str(p.relative_to(run_dir)): p.read_bytes() for p in sorted(run_dir.rglob("*")) if p.is_file()}


def _holder_process(run_dir: Path) -> subprocess.Popen:
    """Another process that holds ``run_dir``'s lock (as a second terminal's run would)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(run_dir)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True, env=env)
    assert proc.stdout.readline().strip() == "locked"
    return proc


def test_a_second_start_is_refused_naming_the_holder_and_a_dead_holders_lock_is_taken_over(tmp_path, caplog):
    run_dir = tmp_path / "run"
    run_training(compose_config(OVER), run_dir, make_core=make_toy)
    assert not (run_dir / LOCK_FILE).exists()  # released at the end of the run
    holder = _holder_process(run_dir)
    try:
        before = snapshot(run_dir)
        with pytest.raises(RunRefused) as refused:
            run_training(compose_config(OVER + ["overwrite=true"]), run_dir, make_core=make_toy)
        message = str(refused.value)
        assert f"pid {holder.pid} on {socket.gethostname()}" in message and "one run per directory" in message
        assert "\n" not in message and snapshot(run_dir) == before  # nothing written, nothing deleted
        assert lock_holder(run_dir).startswith(f"pid {holder.pid} ")
    finally:
        holder.kill()  # dies holding the lock: its lock file stays behind, unlocked
        holder.wait()
    assert json.loads((run_dir / LOCK_FILE).read_text())["pid"] == holder.pid and lock_holder(run_dir) is None
    run_training(compose_config(OVER + ["overwrite=true"]), run_dir, make_core=make_toy)
    assert f"took over the lock of pid {holder.pid}" in caplog.text
    assert not (run_dir / LOCK_FILE).exists()


def test_the_lock_is_held_for_the_whole_run(tmp_path):
    run_dir = tmp_path / "run"
    seen = []

    def second_start(counters):
        seen.append(lock_holder(run_dir))
        with pytest.raises(RunRefused, match=f"is being run by pid {os.getpid()} "):
            run_training(compose_config(OVER + ["overwrite=true"]), run_dir, make_core=make_toy)

    run_training(compose_config(OVER), run_dir, make_core=make_toy, after_iteration=second_start)
    assert len(seen) == 4 and all(s.startswith(f"pid {os.getpid()} on ") for s in seen)
    assert lock_holder(run_dir) is None and not (run_dir / LOCK_FILE).exists()


def test_a_refused_start_creates_no_directory(tmp_path):
    run_dir = tmp_path / "a" / "b" / "run"
    with pytest.raises(RunRefused):
        with RunLock(tmp_path / "a" / "b" / "run"):
            with RunLock(run_dir):  # the second start, refused while the first holds it
                pass
    assert not (tmp_path / "a").exists()
