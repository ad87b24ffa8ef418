"""benchmarks/train_throughput.py: one short run gives every measure, keyed by env, measure, precision."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "train_throughput.py"


def test_train_throughput_json_has_every_measure(capsys):
    spec = importlib.util.spec_from_file_location("train_throughput", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--env", "bp6", "--iterations", "2", "--warmup", "1", "--precision", "fp32", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    r = out["bp6"]
    assert r["cpu"] and r["bf16_support"].startswith(("CPU bf16 units:", "none ("))
    # 2 iterations rounded up to bp6's evaluation period (eval_freq 96 / train_freq 16): one evaluation
    assert r["iterations"] == {"fp32": 6} and r["evaluations"] == {"fp32": 1}
    assert r["algo"] == "acac" and r["recommended_precision"] == "fp32"
    # counted as the trainer counts them (completed training episodes; the script checks its count
    # against the trainer's timesteps at the closing evaluation), not only at evaluations
    assert 0 < r["counted_steps"]["fp32"] <= r["env_steps"]["fp32"]
    assert r["counted_steps_per_s"]["fp32"] == pytest.approx(r["counted_steps"]["fp32"] / r["wall_s"]["fp32"])
    assert isinstance(r["aten_calls_per_update"]["fp32"], int) and r["aten_calls_per_update"]["fp32"] > 100
    for key in ("collect_ms", "update_ms", "eval_ms", "micro_steps_per_s", "counted_steps_per_s", "cpu_s"):
        assert r[key]["fp32"] > 0
    # collection and updates are timed inside the same loop, so they fit in its wall time
    assert (r["collect_ms"]["fp32"] + r["update_ms"]["fp32"]) * 2 <= r["wall_s"]["fp32"] * 1e3


def test_train_throughput_algo_option(capsys):
    spec = importlib.util.spec_from_file_location("train_throughput", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--env", "bp6", "--algo", "mac_niacc", "--iterations", "1", "--warmup", "1",
                     "--precision", "fp32", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)["bp6"]
    assert r["algo"] == "mac_niacc" and r["evaluations"] == {"fp32": 1} and r["update_ms"]["fp32"] > 0


def test_train_throughput_device_and_set_options(capsys, monkeypatch):
    import pytest
    import torch

    spec = importlib.util.spec_from_file_location("train_throughput", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    # an evaluation every 2 iterations (eval_freq 32 / train_freq 16): 1 iteration rounds up to 2
    assert mod.main(["--env", "bp6", "--iterations", "1", "--warmup", "1", "--precision", "fp32", "--device", "cpu",
                     "--set", "train.eval_freq=32", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)["bp6"]
    assert r["device"] == "cpu" and r["iterations"] == {"fp32": 2} and r["evaluations"] == {"fp32": 1}
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    with pytest.raises(SystemExit):
        mod.main(["--env", "bp6", "--device", "cuda", "--json"])
    assert "--device cuda: this torch sees no CUDA device" in capsys.readouterr().err


@pytest.mark.parametrize("env,period", [("ovcA7", 25), ("ovcA11_N6", 25), ("bp10", 6)])
def test_timed_runs_cover_whole_evaluation_periods(env, period):
    """Overcooked evaluates every 25 iterations: a 20-iteration run would leave evaluations out."""
    from macmarl.train import compose_config

    spec = importlib.util.spec_from_file_location("train_throughput", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.eval_period(compose_config([f"env={env}"])) == period
