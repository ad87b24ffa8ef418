"""benchmarks/train_throughput.py: one short run gives every measure, keyed by env, measure, precision."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "train_throughput.py"


def test_train_throughput_json_has_every_measure(capsys):
    spec = importlib.util.spec_from_file_location("train_throughput", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--env", "bp6", "--iterations", "2", "--warmup", "1", "--precision", "fp32", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    r = out["bp6"]
    assert r["cpu"] and r["bf16_support"].startswith(("CPU bf16 units:", "none ("))
    assert r["iterations"] == {"fp32": 2}
    assert isinstance(r["aten_calls_per_update"]["fp32"], int) and r["aten_calls_per_update"]["fp32"] > 100
    for key in ("collect_ms", "update_ms", "micro_steps_per_s"):
        assert r[key]["fp32"] > 0
    # collection and updates are timed inside the same loop, so they fit in its wall time
    assert (r["collect_ms"]["fp32"] + r["update_ms"]["fp32"]) * 2 <= r["wall_s"]["fp32"] * 1e3
