"""Config composition (compose only, no training): precedence, shared env rows, start-up checks.

Every shipped ``algo=`` x ``env=`` pair is composed once (~0.1 s each): each algorithm's own
values (its file with the files it builds on, then the pair's ``tuning/`` row) reach the
resolved config whatever the env file sets; plain ``acac`` still gets the paper's per-env rows,
value for value as they resolved before the env files shared them
(``tests/data/config/acac_resolved.yaml``); and every pair passes the start-up checks. Keys
appended with Hydra's ``+`` must be ones the schema declares, except under ``env.kwargs``.
"""

from pathlib import Path

import pytest
import yaml
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from train_config_helpers import TINY, compose_config

from macmarl.algorithms.factory import check_algo
from macmarl.config import ConfigError, validate_config
from macmarl.rundir import RunRefused
from macmarl.train import CONF_DIR
from macmarl.trainer import run_training

GOLDEN = Path(__file__).parent / "data" / "config" / "acac_resolved.yaml"


def _choices(group: str) -> list[str]:
    """The selectable files of a group (``_*.yaml`` hold rows other files include)."""
    return sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml") if not p.stem.startswith("_"))


ALGOS, ENVS = _choices("algo"), _choices("env")


def _plain(cfg, resolve=False):
    return OmegaConf.to_container(cfg, resolve=resolve, enum_to_str=True)


def _leaves(tree: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict) and value:
            out.update(_leaves(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


@pytest.fixture(scope="module")
def composed():
    """``{(algo, env): config}`` for every pair, plus each algo file's and tuning file's own values."""
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        pairs = {(a, e): compose("config", overrides=[f"algo={a}", f"env={e}"]) for a in ALGOS for e in ENVS}
        own = {a: _leaves(_plain(compose(f"algo/{a}"))) for a in ALGOS}
        tuning = {p.stem: _leaves(_plain(compose(f"tuning/{p.stem}"))) for p in (CONF_DIR / "tuning").glob("*.yaml")}
    return pairs, own, tuning


def test_every_pair_is_composed():
    assert len(ALGOS) == 18 and len(ENVS) == 25  # the paper's 24 envs and MPE2 spread (mpe_spread3)
    assert "acac_eps0.005" in ALGOS and "ovcA11_N6" in ENVS and "mpe_spread3" in ENVS


def test_each_algorithm_keeps_its_own_values_on_every_env(composed):
    pairs, own, tuning = composed
    for (algo, env), cfg in pairs.items():
        expected = {**own[algo], **tuning.get(f"{algo}_{env}", {})}
        got = _leaves(_plain(cfg))
        wrong = {k: (got.get(k), v) for k, v in expected.items() if got.get(k) != v}
        assert not wrong, f"algo={algo} env={env}: (resolved, algo/tuning file) = {wrong}"


def test_algorithms_pin_what_defines_them(composed):
    pairs, _, _ = composed
    for env in ENVS:
        assert pairs["acac_eps0.005", env].algo.clip_ratio == 0.005
        assert pairs["acac_eps0.015", env].algo.clip_ratio == 0.015
        mappo = _plain(pairs["mappo", env].algo, resolve=True)
        assert (mappo["clip_ratio"], mappo["n_epochs"], mappo["eps_start"], mappo["eps_end"]) == (0.2, 5, 0.0, 0.0)
        assert mappo["c_target_update_freq"] == pairs["mappo", env].train.train_freq
        for algo in ("acac_vanilla", "mac_niacc", "mac_iaicc"):  # the TD learner reads no PPO setting
            assert (pairs[algo, env].algo.n_epochs, pairs[algo, env].algo.clip_ratio) == (2, 0.05)


def test_plain_acac_gets_the_papers_per_env_rows(composed):
    pairs, _, _ = composed
    golden = yaml.safe_load(GOLDEN.read_text())
    assert sorted(golden) == [env for env in ENVS if env != "mpe_spread3"]  # the snapshot predates it
    for env, sections in golden.items():
        got = _leaves(_plain(pairs["acac", env], resolve=True))
        wrong = {k: (got.get(k), v) for k, v in _leaves(sections).items() if got.get(k) != v}
        assert not wrong, f"env={env}: (resolved, before) = {wrong}"


def test_every_shipped_pair_passes_the_start_up_checks(composed):
    pairs, _, _ = composed
    for (algo, env), cfg in pairs.items():
        validate_config(cfg)
        check_algo(cfg.algo)


@pytest.mark.parametrize("override,key,hint", [
    ("+algo.clip_ratoi=0.1", "algo.clip_ratoi", "algo.clip_ratio"),
    ("+env.max_length=50", "env.max_length", "env.max_len"),
    ("+train.n_envs=4", "train.n_envs", "train.n_env"),
    ("+logger.progres=bar", "logger.progres", "logger.progress"),
    ("+sed=3", "sed", "seed"),
])
def test_an_appended_unknown_key_fails_naming_it(override, key, hint):
    cfg = compose_config([override])  # Hydra lets a `+` key through
    with pytest.raises(ConfigError, match=rf"^unknown setting {key} \(did you mean {hint}\?\)"):
        validate_config(cfg)


def test_env_kwargs_stay_free_form():
    cfg = compose_config(["env=ovcA11_N6", "+env.kwargs.unchopped_start=true"])
    validate_config(cfg)
    assert _plain(cfg.env.kwargs) == {"unchopped_start": True}


def test_a_start_with_an_appended_unknown_key_is_refused_before_writing(tmp_path):
    with pytest.raises((ValueError, RunRefused), match="unknown setting algo.clip_ratoi"):
        run_training(compose_config(TINY + ["train.max_iterations=1", "+algo.clip_ratoi=0.1"]), tmp_path / "run")
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("period,kept", [(24, "be synced every 48 episodes"), (8, "be synced every 16 episodes"),
                                         (0, "never be synced")])
def test_target_period_must_be_a_multiple_of_train_freq(period, kept):
    cfg = compose_config(["env=bp6", f"algo.c_target_update_freq={period}"])  # train_freq 16
    with pytest.raises(ConfigError, match=f"^algo.c_target_update_freq={period} must be a positive multiple of "
                                          f"train.train_freq=16: .* so it would {kept}$"):
        validate_config(cfg)
    validate_config(compose_config(["env=bp6", "algo.c_target_update_freq=48"]))
