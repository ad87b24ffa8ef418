"""macmarl-eval and the trainer's best.pt / clean metrics rows, on tiny bp6 runs trained here.

The protocol (episode i from env seed S + i, each counted once), the statistics printed, the
pictures asked for, that nothing is written into the run directory unless ``--out``, and one
clear line with exit status 2 for each kind of bad input.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch
from PIL import Image

import macmarl_envs
from macmarl import eval as macmarl_eval
from macmarl import zoo
from macmarl.checkpoint import save_checkpoint
from macmarl.metrics import METRIC_COLUMNS
from macmarl.playback import evaluate_episodes, play_episode
from macmarl.policy import load_policy, read_policy_file
from macmarl.trainer import run_training
from train_config_helpers import compose_config

TINY_BP6 = [
    "env=bp6", "logger=disabled", "logger.progress=none", "train.n_env=4", "train.train_freq=4",
    "train.eval_freq=8", "train.eval_num_epi=3", "train.max_iterations=8", "algo.actor_mlp=[8,8]",
    "algo.actor_rnn=8", "algo.critic_mlp=[8,8]", "algo.critic_rnn=8", "algo.c_target_update_freq=8",
]


def _rows(run: Path) -> list[dict[str, str]]:
    with open(run / "metrics.csv", newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("eval") / "bp6_acac"
    run_training(compose_config(TINY_BP6), run)
    return run


@pytest.fixture(scope="module")
def vanilla_run(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("eval") / "bp6_vanilla"
    run_training(compose_config(TINY_BP6 + ["algo=acac_vanilla", "train.max_iterations=4"]), run)
    return run


def _main(capsys, *argv: str) -> tuple[int, str, str]:
    rc = macmarl_eval.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


# ----------------------------------------------------------------------------- trainer outputs


def test_best_checkpoint_holds_the_actor_of_the_best_evaluation(run_dir: Path):
    rows = _rows(run_dir)
    returns = [float(r["eval/return_mean"]) for r in rows]
    best_row = rows[int(np.argmax(returns))]  # the first evaluation reaching the maximum
    data = read_policy_file(run_dir / "checkpoints" / "best.pt")
    assert data["return_mean"] == pytest.approx(max(returns), abs=1e-9)
    assert data["timesteps"] == int(best_row["timesteps"])
    assert data["episodes"] == int(best_row["eval/episodes"])
    assert data["env"] == "bp6" and data["config"]["env"]["name"] == "bp6" and data["meta"]["algo"] == "acac"
    assert set(data["actor"]) == set(torch.load(run_dir / "checkpoints" / "last.pt", weights_only=True)
                                     ["learner"]["actor"])


def test_metrics_hold_no_nan_and_leave_missing_losses_empty(run_dir: Path, vanilla_run: Path):
    for run, has_ppo in ((run_dir, True), (vanilla_run, False)):
        text = (run / "metrics.csv").read_text()
        assert "nan" not in text.lower()
        assert text.splitlines()[0].split(",") == list(METRIC_COLUMNS)
        for row in _rows(run):
            for key in ("losses/approx_kl", "losses/clipfrac"):
                assert (row[key] != "") is has_ppo
                if has_ppo:
                    assert math.isfinite(float(row[key]))
            assert math.isfinite(float(row["losses/value_loss"]))


# ----------------------------------------------------------------------------- evaluation


def test_eval_json_statistics_of_a_run_dir(run_dir: Path, capsys):
    rc, out, _ = _main(capsys, run_dir, "--episodes", 12, "--seed", 40, "--json")
    assert rc == 0
    res = json.loads(out)
    r = np.array(res["returns"])
    assert res["episodes"] == r.size == 12 and res["env"] == "bp6"
    assert res["mean"] == pytest.approx(r.mean())
    se = r.std(ddof=1) / math.sqrt(12)
    assert res["se"] == pytest.approx(se)
    assert res["ci95"] == pytest.approx([r.mean() - 1.96 * se, r.mean() + 1.96 * se])
    assert (res["min"], res["max"]) == (r.min(), r.max())
    assert res["solved_threshold"] == 299.3 and res["solved"] == int((r >= 299.3 - 1e-9).sum())
    assert "best.pt" in res["policy"]
    rc, again, _ = _main(capsys, run_dir, "--episodes", 12, "--seed", 40, "--json")
    assert json.loads(again)["returns"] == res["returns"]  # seeded: the same episodes


def test_episode_i_starts_from_seed_plus_i(run_dir: Path):
    # Greedy actions are deterministic: the batched episodes equal single PettingZoo episodes.
    policy = load_policy(run_dir / "checkpoints" / "last.pt", greedy=True)
    batched = evaluate_episodes("bp6", policy, 5, 100, max_cycles=100)
    single = [play_episode(macmarl_envs.make("bp6"), policy, 100 + i).total_return for i in range(5)]
    assert batched.tolist() == pytest.approx(single, abs=1e-9)


def test_text_output_names_the_protocol(run_dir: Path, capsys):
    rc, out, _ = _main(capsys, run_dir, "--checkpoint", "last", "--episodes", 4, "--seed", 7)
    assert rc == 0
    lines = out.splitlines()
    assert "last.pt" in lines[0]
    assert lines[1] == "4 episodes on env seeds 7..10, sampled actions, eps = 0"
    assert lines[2].startswith("return  mean ") and "95% CI [" in lines[2]
    assert lines[3].startswith("solved  ") and "/4 episodes (return >= 299.3" in lines[3]


def test_eval_writes_only_what_it_is_asked(run_dir: Path, tmp_path: Path, capsys):
    before = {p: p.stat().st_mtime_ns for p in run_dir.rglob("*")}
    gif, png = tmp_path / "e.gif", tmp_path / "t.png"
    rc, out, _ = _main(capsys, run_dir, "--episodes", 2, "--gif", gif, "--timeline", png)
    assert rc == 0 and f"wrote {gif}, {png}" in out
    assert {p: p.stat().st_mtime_ns for p in run_dir.rglob("*")} == before
    with Image.open(gif) as image:
        shown = int(out.split("shown episode: seed 2000003, ")[1].split(" micro-steps")[0])
        assert image.n_frames == shown + 1  # the reset frame and one per micro-step
        assert image.size[0] >= 288 and image.size[1] > image.size[0]  # bp6 scaled x2, caption band below
    with Image.open(png) as image:
        assert image.format == "PNG"
    rc, out, _ = _main(capsys, run_dir, "--episodes", 2, "--out", run_dir / "evals")
    assert rc == 0 and json.loads((run_dir / "evals" / "eval.json").read_text())["episodes"] == 2


def test_ansi_plays_the_episode_in_the_terminal(run_dir: Path, capsys):
    rc, out, _ = _main(capsys, run_dir, "--episodes", 0, "--ansi")
    assert rc == 0
    assert "step 0/" in out and "agent_0: choosing" in out and "s.BB.s" in out  # bp6's map at reset


def test_random_team_timeline_without_a_checkpoint(tmp_path: Path, capsys):
    png = tmp_path / "t.png"
    rc, out, _ = _main(capsys, "--env", "bp10", "--random", "--episodes", 3, "--timeline", png)
    assert rc == 0 and "random team" in out and "random actions" in out
    with Image.open(png) as image:
        assert image.format == "PNG" and image.size[0] > 800


# ----------------------------------------------------------------------------- bad input


def _refused(capsys, *argv: str) -> str:
    rc, out, err = _main(capsys, *argv)
    assert rc == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("macmarl-eval: error: ")
    return lines[0]


def test_run_dir_without_checkpoint_is_refused(run_dir: Path, tmp_path: Path, capsys):
    empty = tmp_path / "run"
    empty.mkdir()
    (empty / "metrics.csv").write_text("timesteps\n")
    assert "has no checkpoint" in _refused(capsys, empty)
    only_last = tmp_path / "r2" / "checkpoints"
    only_last.mkdir(parents=True)
    (only_last / "last.pt").write_bytes((run_dir / "checkpoints" / "last.pt").read_bytes())
    assert "no checkpoints/best.pt; it has last.pt: --checkpoint last" in _refused(capsys, only_last.parent,
                                                                                   "--checkpoint", "best")
    assert "no such run directory or checkpoint file" in _refused(capsys, tmp_path / "missing")


def test_checkpoint_of_another_env_is_refused(run_dir: Path, capsys):
    message = _refused(capsys, run_dir, "--env", "bp8")
    assert "trained on bp6, not bp8" in message


def test_checkpoint_of_an_incompatible_version_is_refused(run_dir: Path, tmp_path: Path, capsys):
    data = torch.load(run_dir / "checkpoints" / "best.pt", weights_only=True)
    old = tmp_path / "old.pt"
    torch.save({**data, "format": "macmarl-checkpoint-v0"}, old)
    assert "incompatible macmarl version (format 'macmarl-checkpoint-v0'" in _refused(capsys, old)
    reshaped = tmp_path / "reshaped.pt"
    actor = dict(data["actor"])
    actor["out.weight"] = actor["out.weight"][:, :, :3]
    save_checkpoint(reshaped, {k: v for k, v in {**data, "actor": actor}.items() if k != "format"})
    assert "actor weights do not fit" in _refused(capsys, reshaped)
    relabelled = tmp_path / "relabelled.pt"  # a bp6 actor (8 macro-actions) claiming the micro env (4 actions)
    meta = {**data["meta"], "env": "bp6_micro", "env_config": {**data["meta"]["env_config"], "name": "bp6_micro"}}
    save_checkpoint(relabelled, {k: v for k, v in {**data, "meta": meta}.items() if k != "format"})
    assert "(agents, obs size, actions) (2, 5, 8), but this macmarl version's bp6_micro has (2, 5, 4)" in \
        _refused(capsys, relabelled)
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"not a checkpoint")
    assert "corrupt or not a torch checkpoint" in _refused(capsys, garbage)


def test_gif_of_an_env_without_rgb_array_is_refused(run_dir: Path, tmp_path: Path, capsys, monkeypatch):
    core_type = type(macmarl_envs.make_vec("bp6"))

    def text_only(self, index=0, mode="ansi"):
        if mode != "ansi":
            raise NotImplementedError(mode)
        return "map"

    monkeypatch.setattr(core_type, "render_frame", text_only)
    message = _refused(capsys, run_dir, "--episodes", 0, "--gif", tmp_path / "x.gif")
    assert "env bp6 has no rgb_array rendering; --gif needs it" in message
    assert not (tmp_path / "x.gif").exists()


def test_unknown_zoo_name_lists_the_known_ones(capsys):
    message = _refused(capsys, "--zoo", "acac/bp7")
    assert message.endswith(f"no zoo policy acac/bp7; the zoo holds {', '.join(zoo.available())}")
    assert "acac/bp10, acac/bp6, acac/bp8" in message


def test_nothing_to_evaluate_is_refused(capsys):
    assert "nothing to evaluate" in _refused(capsys)
    assert "--random needs --env" in _refused(capsys, "--random")
    assert "unknown env 'bp11'" in _refused(capsys, "--env", "bp11", "--random")


def test_zoo_entry_through_the_command_line(capsys):
    rc, out, _ = _main(capsys, "--zoo", "acac/bp10", "--episodes", 5)
    assert rc == 0 and "zoo acac/bp10 (trained " in out
    assert "solved  5/5 episodes (return >= 298.8, near-optimal on bp10)" in out
