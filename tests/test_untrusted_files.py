"""No file runs code when loaded (issue 24 item 6).

Every file macmarl writes (last.pt, best.pt, zoo entries) loads with
``torch.load(weights_only=True)``; a file that pickles a side effect is refused by
``macmarl-eval``, the policy loader and a resume, naming ``--trust-file`` / ``trust=True``, and
the side effect does not happen (with trust it does: trust is the only gate). A v1 checkpoint
(pickled env cores, NumPy arrays, the runner's buffer) converted by
``benchmarks/diagnostics/convert_checkpoints.py`` resumes exactly like an uninterrupted run.
"""

from __future__ import annotations

import csv
import gzip
import importlib.util
from pathlib import Path

import pytest
import torch

from macmarl import eval as macmarl_eval
from macmarl.buffer import RolloutBuffer
from macmarl.checkpoint import FORMAT, V1, CheckpointError, from_plain, load_file, read_checkpoint
from macmarl.policy import PolicyError, read_policy_file
from macmarl.trainer import default_core_factory, run_training
from train_config_helpers import TINY, compose_config

ROOT = Path(__file__).resolve().parents[1]
BP6 = [o for o in TINY if not o.startswith("experiment=")] + ["env=bp6", "experiment=smoke"]


def _load_script(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / "diagnostics" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class SideEffect:
    """Unpickling it creates ``marker`` (what a malicious file would do, harmlessly)."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return open, (self.marker, "w")


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path) as f:
        return [{k: v for k, v in row.items() if not k.startswith("time/")} for row in csv.DictReader(f)]


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    run_dir = tmp_path_factory.mktemp("untrusted") / "run"
    run_training(compose_config(BP6 + ["train.max_iterations=4", "train.checkpoint_every=2"]), run_dir)
    return run_dir


def test_every_file_macmarl_writes_loads_with_weights_only(run: Path):
    zoo_files = sorted((ROOT / "src" / "macmarl" / "zoo" / "data").glob("*.pt"))
    assert zoo_files
    for path in [run / "checkpoints" / "last.pt", run / "checkpoints" / "best.pt", *zoo_files]:
        data = torch.load(path, map_location="cpu", weights_only=True)
        assert data["format"] == FORMAT, path


def test_a_file_that_pickles_a_side_effect_is_refused_and_runs_nothing(run: Path, tmp_path: Path, capsys):
    marker = tmp_path / "it-ran"
    evil = tmp_path / "evil.pt"
    torch.save({**torch.load(run / "checkpoints" / "best.pt", weights_only=True), "extra": SideEffect(marker)}, evil)

    assert macmarl_eval.main([str(evil), "--episodes", "1"]) == 2
    message = capsys.readouterr().err.strip()
    assert "holds pickled Python objects" in message and "--trust-file" in message and "\n" not in message
    with pytest.raises(PolicyError, match=r"trust=True"):
        read_policy_file(evil)
    with pytest.raises(CheckpointError, match=r"refused: pass trust=True"):
        read_checkpoint(evil)
    resumed = tmp_path / "resumed"  # a run directory whose checkpoint someone replaced
    (resumed / "checkpoints").mkdir(parents=True)
    evil_ckpt = tmp_path / "evil_ckpt.pt"
    torch.save({**torch.load(run / "checkpoints" / "last.pt", weights_only=True), "extra": SideEffect(marker)},
               evil_ckpt)
    (resumed / "checkpoints" / "last.pt").write_bytes(evil_ckpt.read_bytes())
    with pytest.raises(CheckpointError, match="pickled Python objects"):
        run_training(compose_config(BP6 + ["train.max_iterations=6", "resume=true"]), resumed)
    assert not marker.exists()

    assert macmarl_eval.main([str(evil), "--episodes", "1", "--trust-file"]) == 0  # trust: it loads, and runs
    assert marker.exists()


def _as_v1(path: Path, cfg) -> None:
    """Rewrite the checkpoint at ``path`` as format v1 wrote it: NumPy arrays and env cores pickled as
    objects, and the runners' rollout buffers (a faithful runner's holds only episodes in flight)."""
    data = from_plain(torch.load(path, map_location="cpu", weights_only=True))
    make = default_core_factory(cfg)
    for key in ("runner", "evaluator"):
        core = make(int(cfg.train.n_env))
        core.set_state(data[key]["core"])
        data[key]["core"] = core
        if data[key]["buffer"] is None and key == "runner":
            buffer = RolloutBuffer(core.num_envs, core.n_agents, core.obs_dim, core.max_cycles)
            buffer._t[:] = 3  # an episode in flight, which a faithful collection throws away
            data[key]["buffer"] = buffer.state_dict()
    torch.save({**data, "format": V1}, path)


@pytest.mark.parametrize("collection", ["faithful", "continuous"])
def test_a_converted_v1_checkpoint_resumes_like_an_uninterrupted_run(tmp_path: Path, collection: str):
    convert = _load_script("convert_checkpoints")
    over = BP6 + ["train.max_iterations=8", "train.checkpoint_every=4", f"train.collection={collection}"]
    run_training(compose_config(over), tmp_path / "full")
    run_training(compose_config(over[:-3] + ["train.max_iterations=4", "train.checkpoint_every=4",
                                             f"train.collection={collection}"]), tmp_path / "old")
    last = tmp_path / "old" / "checkpoints" / "last.pt"
    _as_v1(last, compose_config(over))
    with pytest.raises(CheckpointError, match="convert_checkpoints.py converts one you trust"):
        load_file(last)
    point = tmp_path / "seed0.pt.gz"  # the same file as a resume point
    point.write_bytes(gzip.compress(last.read_bytes(), mtime=0))

    assert convert.main([str(last), str(point)]) == 0
    assert convert.main([str(last)]) == 0  # already converted: left as it is
    assert gzip.decompress(point.read_bytes()) == last.read_bytes()
    assert load_file(last)["format"] == FORMAT
    run_training(compose_config(over + ["resume=true"]), tmp_path / "old")
    assert _rows(tmp_path / "old" / "metrics.csv") == _rows(tmp_path / "full" / "metrics.csv")


def _wrapped_bp6(num_envs: int):
    import macmarl_envs
    from macmarl_envs.adapter import ParallelEnvCore

    return ParallelEnvCore([macmarl_envs.make("bp6") for _ in range(num_envs)], max_cycles=20)


def test_a_users_pettingzoo_env_resumes_exactly_between_episodes_and_refuses_otherwise(tmp_path: Path):
    # Its env objects are not in the checkpoint: faithful collection resets every copy from the
    # saved generators, so it resumes exactly; continuous collection would continue mid-episode.
    over = BP6 + ["train.max_iterations=6", "train.checkpoint_every=3"]
    run_training(compose_config(over), tmp_path / "full", make_core=_wrapped_bp6)
    run_training(compose_config(over[:-2] + ["train.max_iterations=3", "train.checkpoint_every=3"]),
                 tmp_path / "cut", make_core=_wrapped_bp6)
    run_training(compose_config(over + ["resume=true"]), tmp_path / "cut", make_core=_wrapped_bp6)
    assert _rows(tmp_path / "cut" / "metrics.csv") == _rows(tmp_path / "full" / "metrics.csv")

    continuous = [*over[:-2], "train.max_iterations=3", "train.checkpoint_every=3", "train.collection=continuous"]
    run_training(compose_config(continuous), tmp_path / "cont", make_core=_wrapped_bp6)
    with pytest.raises(RuntimeError, match="resume such runs with train.collection=faithful"):
        run_training(compose_config(continuous[:-3] + ["train.max_iterations=6", "train.checkpoint_every=3",
                                                       "train.collection=continuous", "resume=true"]),
                     tmp_path / "cont", make_core=_wrapped_bp6)
