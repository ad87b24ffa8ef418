"""The Hydra app: typed config (bad keys/types fail naming them), group precedence, presets,
the run directory outputs, and ``python -m macmarl.train`` end to end (also stopped by Ctrl-C)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hydra.errors import ConfigCompositionException, MissingConfigException
from omegaconf.errors import ConfigKeyError, ValidationError

from macmarl.metrics import METRIC_COLUMNS, read_metrics
from macmarl.trainer import run_training
from train_config_helpers import TINY, compose_config

ROOT = Path(__file__).resolve().parents[1]


def _raises_naming(overrides, word):
    with pytest.raises((ConfigCompositionException, MissingConfigException, ConfigKeyError, ValidationError)) as info:
        compose_config(overrides)
    text = str(info.value) + str(info.value.__cause__)
    assert word in text


def test_default_config_is_acac_on_bp6_with_the_paper_row():
    cfg = compose_config()
    assert cfg.env.name == "bp6" and cfg.algo.name == "acac" and cfg.total_timesteps == 500_000
    assert cfg.algo.clip_ratio == 0.05 and cfg.algo.n_epochs == 2 and cfg.train.n_env == 32
    assert cfg.train.train_freq == 16 and cfg.algo.lambda_mode == "macro" and cfg.env.gamma == 0.98


def test_env_rows_and_ablations():
    ovc = compose_config(["env=ovcA11_N6", "algo=acac_no_sa"])
    assert ovc.env.max_len == 400 and ovc.env.gamma == 0.995 and ovc.algo.actor_rnn == 64
    assert ovc.algo.clip_ratio == 0.01 and ovc.algo.n_epochs == 5 and not ovc.algo.use_attention
    assert ovc.algo.name == "acac_no_sa"
    assert compose_config(["algo=acac_micro_gae"]).algo.lambda_mode == "micro"
    assert compose_config(["algo=acac_duplicate"]).algo.duplicate
    no_te = compose_config(["algo=acac_no_te"]).algo
    assert not no_te.time_emb and not no_te.time_emb_actor
    cli = compose_config(["env=bp10", "algo=acac", "seed=3", "total_timesteps=500000", "algo.use_popart=false"])
    assert cli.env.name == "bp10" and cli.seed == 3 and not cli.algo.use_popart


def test_misspelled_keys_and_wrong_types_fail_naming_them():
    _raises_naming(["algo.clip_ration=0.1"], "clip_ration")
    _raises_naming(["trian.n_env=3"], "trian")
    _raises_naming(["algo.clip_ratio=abc"], "clip_ratio")
    _raises_naming(["train.collection=sometimes"], "collection")
    _raises_naming(["algo.use_attention=maybe"], "use_attention")
    _raises_naming(["env=bp7"], "bp7")


def test_booleans_parse_properly():
    # the reference parsed "False" as true (quirk 14)
    assert compose_config(["algo.use_popart=False"]).algo.use_popart is False


def test_run_directory_outputs(tmp_path):
    res = run_training(compose_config(TINY + ["env=bp6", "env.max_len=100", "train.max_iterations=4"]),
                       tmp_path / "run")
    rows = read_metrics(tmp_path / "run" / "metrics.csv")
    assert len(rows) == 2 and set(METRIC_COLUMNS) <= set(rows[0])
    assert int(rows[-1]["timesteps"]) == res.timesteps > 0
    assert int(rows[-1]["env_steps"]) >= int(rows[-1]["timesteps"])
    status = json.loads((tmp_path / "run" / "status.json").read_text())
    assert status["status"] == "finished" and status["env"] == "bp6" and status["algo"] == "acac"
    assert set(status) == {"status", "env", "algo", "seed", "timesteps", "wall_s", "error", "code"}
    from macmarl.provenance import code_version

    assert status["code"] == code_version()  # the code that trained the run (the zoo's provenance reads it)
    assert "clip_ratio" in (tmp_path / "run" / "config.yaml").read_text()
    assert (tmp_path / "run" / "checkpoints" / "last.pt").exists()


def test_module_entry_point_runs_smoke(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), WANDB_MODE="disabled")
    out = subprocess.run(
        [sys.executable, "-m", "macmarl.train", "experiment=smoke", f"run_dir={tmp_path / 'cli'}",
         f"hydra.run.dir={tmp_path / 'hydra'}", "total_timesteps=300"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert json.loads((tmp_path / "cli" / "status.json").read_text())["status"] == "finished"
    assert read_metrics(tmp_path / "cli" / "metrics.csv")


def test_sigint_to_the_cli_checkpoints_exits_130_and_resume_continues(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), WANDB_MODE="disabled")
    run_dir = tmp_path / "cli"
    argv = [sys.executable, "-m", "macmarl.train", "experiment=smoke", f"run_dir={run_dir}",
            f"hydra.run.dir={tmp_path / 'hydra'}", "total_timesteps=100000000", "train.checkpoint_every=100000"]
    # Python ignores SIGINT in a child whose parent ignores it; give the child the usual Ctrl-C.
    proc = subprocess.Popen(argv, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 240
        while not (run_dir / "metrics.csv").exists() or not read_metrics(run_dir / "metrics.csv"):
            assert proc.poll() is None and time.monotonic() < deadline, proc.stdout.read()[-2000:]
            time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, out[-2000:]
    status = json.loads((run_dir / "status.json").read_text())
    assert status["status"] == "interrupted" and status["timesteps"] > 0
    assert "stopping at the end of this iteration, with a checkpoint; press Ctrl-C again to stop now" in out
    assert "stopped by SIGINT" in out
    rows = len(read_metrics(run_dir / "metrics.csv"))
    done = subprocess.run(argv[:-2] + [f"total_timesteps={status['timesteps'] + 400}", "resume=true"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert json.loads((run_dir / "status.json").read_text())["status"] == "finished"
    assert len(read_metrics(run_dir / "metrics.csv")) > rows


def test_progress_measures_the_pace_from_the_first_evaluation(monkeypatch):
    from macmarl import metrics

    now = [100.0]
    monkeypatch.setattr(metrics.time, "monotonic", lambda: now[0])
    progress = metrics.Progress("none", total=10_000, initial=2_000, label="x")  # resumed at 2,000
    now[0] = 700.0  # start-up took 10 minutes: it does not count
    progress.update({"timesteps": 2_500, "eval/return_mean": 0.0})
    assert progress.eta(2_500) == "?"  # no interval measured yet
    now[0] = 760.0
    assert progress.rate(4_500) == 2_000 / 60
    assert progress.eta(4_500) == "3m"  # 5,500 left at 33.3 steps/s: 165 s
    now[0] = 700.0 + 3 * 3600
    assert progress.eta(3_500) == "19h30m"  # 1,000 steps in 3 h; 6,500 left: 1,170 min


def test_progress_bar_shows_one_rate_and_fills_to_a_run_past_its_total(monkeypatch):
    from macmarl import metrics

    now = [0.0]
    monkeypatch.setattr(metrics.time, "monotonic", lambda: now[0])
    progress = metrics.Progress("bar", total=1_000, initial=0, label="bp6/acac/seed0")
    row = {"eval/return_mean": 1.5}
    progress.update({**row, "timesteps": 400})
    now[0] = 10.0
    progress.update({**row, "timesteps": 1_100})  # the last iteration went past the total
    bar = progress._bar
    assert (bar.n, bar.total) == (1_100, 1_100)
    text = str(bar)
    assert "1100/1100" in text and "return 1.50, 70 steps/s, eta 0m" in text
    assert text.count("steps/s") == 1 and "sps" not in text and "it/s" not in text
    progress.close()


def test_the_sampling_seed_offset_changes_the_stream_and_keeps_the_initial_weights(tmp_path, monkeypatch):
    """``train.sampling_seed_offset``: the training runner's generator is seeded with seed + offset
    (0 = the seed itself, as before the option existed); the learner's initial weights do not move."""
    import numpy as np
    import torch

    import macmarl.trainer
    from macmarl.trainer import run_training
    from train_config_helpers import TINY, compose_config

    seen = []
    real_runner = macmarl.trainer.Runner

    def recording_runner(core, actor, rng, *args, **kwargs):
        if len(seen) % 2 == 0:  # the training runner is built first, then the evaluator
            weights = torch.cat([p.detach().flatten() for p in actor.parameters()]).clone()
            seen.append((weights, rng.bit_generator.state))
        else:
            seen.append(None)
        return real_runner(core, actor, rng, *args, **kwargs)

    monkeypatch.setattr(macmarl.trainer, "Runner", recording_runner)
    for k, offset in enumerate((0, 5)):
        cfg = compose_config(TINY + ["seed=3", "train.max_iterations=1", f"train.sampling_seed_offset={offset}"])
        run_training(cfg, tmp_path / f"run{k}")
    (w0, s0), (w5, s5) = seen[0], seen[2]
    assert torch.equal(w0, w5)
    assert s0 == np.random.default_rng(3).bit_generator.state
    assert s5 == np.random.default_rng(8).bit_generator.state != s0
