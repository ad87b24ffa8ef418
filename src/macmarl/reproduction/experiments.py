"""The registry of the sweep's experiments: each a named grid of (env, algorithm, seed) runs.

Each run is one ``macmarl-train experiment=paper`` with the experiment's overrides, then those of
its block (:meth:`Experiment.overrides_for`). :meth:`Experiment.runs` orders a grid seed-major
(an interrupted sweep has covered every cell with its first seeds) or block by block (a
campaign's priority order). An override may be a function, called when the run's command is
built (:func:`cpu_precision_override`: the precision this machine's CPU runs best).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

BP = ("bp6", "bp8", "bp10")
BP_MICRO = ("bp6_micro", "bp8_micro", "bp10_micro")
OVC7 = ("ovcA7", "ovcB7", "ovcC7", "ovcAR7", "ovcBR7", "ovcCR7")
OVC11 = ("ovcA11_N6", "ovcB11_N6", "ovcC11_N6")
OVC11_RAND = ("ovcAR11_N6", "ovcBR11_N6", "ovcCR11_N6")
PADDED = ("acac", "mac_niacc", "mac_iaicc")

Override = str | Callable[[], str]  # a macmarl-train override, or a function that gives it


def cpu_precision() -> str:
    """``bf16`` where this CPU has bf16 units (AVX512-BF16 or AMX: the trainer's own check), else ``fp32``
    (bf16 is emulated there, and slower than fp32)."""
    import torch

    from macmarl.algorithms.precision import bf16_support

    return "bf16" if bf16_support(torch.device("cpu"))[0] else "fp32"


def cpu_precision_override() -> str:
    """``train.precision=`` :func:`cpu_precision`."""
    return f"train.precision={cpu_precision()}"


@dataclass(frozen=True)
class Experiment:
    """A named grid of runs; ``grid`` is a tuple of (envs, algorithms) blocks; ``overrides`` go to every run."""

    name: str
    description: str
    grid: tuple[tuple[tuple[str, ...], tuple[str, ...]], ...]
    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    overrides: tuple[str, ...] = ()
    # Per-block overrides (same length as ``grid``, after ``overrides``) and per-block seeds.
    block_overrides: tuple[tuple[Override, ...], ...] = ()
    block_seeds: tuple[tuple[int, ...] | None, ...] = ()
    # "seed": seed-major over the whole grid (an interrupted sweep has covered every cell with its
    # first seeds); "block": block by block, seed-major inside each (a campaign's priority order).
    order: str = "seed"

    def runs(self, seeds: tuple[int, ...], envs: set[str] | None, algos: set[str] | None) -> list[tuple[str, str, int]]:
        """The (env, algo, seed) cells of ``seeds`` (and of ``envs`` / ``algos`` when given), in the sweep's order."""
        def keep(env: str, algo: str) -> bool:
            return not (envs and env not in envs) and not (algos and algo not in algos)

        def block_seeds(b: int) -> tuple[int, ...]:
            own = self.block_seeds[b] if b < len(self.block_seeds) else None
            return tuple(s for s in seeds if own is None or s in own)

        blocks = list(enumerate(self.grid))
        if self.order == "block":
            return [(env, algo, seed) for b, (env_names, algo_names) in blocks for seed in block_seeds(b)
                    for env in env_names for algo in algo_names if keep(env, algo)]
        return [(env, algo, seed) for seed in seeds for b, (env_names, algo_names) in blocks
                if seed in block_seeds(b) for env in env_names for algo in algo_names if keep(env, algo)]

    def overrides_for(self, env: str, algo: str) -> tuple[str, ...]:
        """The experiment's overrides, then those of the first block that holds (env, algo)."""
        for b, (env_names, algo_names) in enumerate(self.grid):
            if env in env_names and algo in algo_names:
                extra = self.block_overrides[b] if b < len(self.block_overrides) else ()
                return (*self.overrides, *(o() if callable(o) else o for o in extra))
        return self.overrides


EXPERIMENTS = {
    e.name: e
    for e in (
        Experiment(
            "boxpushing",
            "Figure 7 (top): BoxPushing 6/8/10, ACAC vs Vanilla vs padding baselines, and the micro baselines",
            ((BP, ("acac", "acac_vanilla", "mac_niacc", "mac_iaicc")),
             (BP_MICRO, ("acac", "acac_vanilla", "mac_niacc", "mac_iaicc", "mappo"))),
        ),
        Experiment(
            "ablations",
            "Figure 9: ACAC-Duplicate and ACAC with micro-level GAE (BoxPushing; Overcooked 7x7 with --envs)",
            ((BP, ("acac_duplicate", "acac_micro_gae")),
             (OVC7, ("acac_duplicate", "acac_micro_gae", "acac_no_te", "acac_no_sa"))),
        ),
        Experiment(
            "overcooked7",
            "Figure 7 (middle, bottom): Overcooked 7x7 A/B/C and -Rand, ACAC vs padding baselines",
            ((OVC7, PADDED),),
        ),
        Experiment(
            "overcooked_large_unchopped",
            "Figure 8: Overcooked-Large (11x11, 6 agents) and -Rand as the paper ran it (ingredients start unchopped)",
            ((OVC11 + OVC11_RAND, PADDED),),
        ),
        Experiment(
            "escape",
            "Beyond the paper: acac_advnorm_ent (standardised advantages + entropy 0.01) on BoxPushing, 10 seeds",
            ((BP, ("acac_advnorm_ent",)),),
            seeds=tuple(range(10)),
        ),
        Experiment(
            "escape_rates",
            "Issue 26: escape rates on BoxPushing, 20 seeds at the released code's 200K steps, ACAC with the "
            "fixed and with the released code's last-segment target",
            ((BP, ("acac", "acac_faithful_target")),),
            seeds=tuple(range(20)),
            overrides=("total_timesteps=200000",),
        ),
        Experiment(
            "escape_variant",
            "Issue 26 item 3, beyond the paper: acac_softmax_ent (entropy bonus on the actor's own softmax), "
            "acac_uniform_init (actors start uniform), acac_novelty (count bonus over the global state), "
            "acac_eps_floor (epsilon held at 0.6) and acac_floor_ent (both the floor and the softmax entropy) on "
            "BoxPushing, 20 seeds at 200K steps (screen: --envs bp10)",
            ((BP, ("acac_softmax_ent", "acac_uniform_init", "acac_novelty", "acac_eps_floor", "acac_floor_ent")),),
            seeds=tuple(range(20)),
            overrides=("total_timesteps=200000",),
        ),
        Experiment(
            "escape_variant_ovcA7",
            "Issue 26 item 3: the BoxPushing escape variant acac_floor_ent on ovcA7, seed 0, to 7M steps (its "
            "first evaluation above 200 should fall inside the paper's 4.3-6.3M)",
            ((("ovcA7",), ("acac_floor_ent",)),),
            seeds=(0,),
            overrides=("total_timesteps=7000000",),
        ),
        Experiment(
            "overcooked_claim",
            "Issue 22: the paper's Overcooked claim at 10M steps: ACAC vs Mac-NIACC vs Mac-IAICC on ovcCR7/ovcAR7, "
            "the ovcA7 control, ACAC on ovcA11_N6 (unchopped)",
            # The ovcA7 control (~30 min of compute) runs before the Large seeds (~2.5 h each on one core,
            # so they span sessions on resume points anyway): the short block is then finished first.
            ((("ovcCR7", "ovcAR7"), PADDED),
             (("ovcA7",), ("mac_niacc", "mac_iaicc")),
             (("ovcA11_N6",), ("acac",))),
            seeds=(0, 1, 2),
            overrides=("total_timesteps=10000000",),
            # The 7x7 blocks run bf16 where the CPU has bf16 units (the benchmark's recommendation), fp32
            # elsewhere; the Large block stays fp32, the precision its committed seed-0 resume point has.
            block_overrides=((cpu_precision_override,), (cpu_precision_override,), ()),
            block_seeds=(None, (0,), None),
            order="block",
        ),
        Experiment(
            "overcooked_large",
            "Overcooked-Large with the released code's start (quirk Q1: ingredients start flagged chopped)",
            ((OVC11, PADDED),),
            overrides=("env.kwargs.unchopped_start=false",),
        ),
    )
}


def grid_names(exp: Experiment) -> tuple[list[str], list[str]]:
    """The envs and the algorithms of ``exp``'s grid, each in first-seen order (what ``--envs`` / ``--algos`` may keep)."""
    envs = list(dict.fromkeys(env for env_names, _ in exp.grid for env in env_names))
    algos = list(dict.fromkeys(algo for _, algo_names in exp.grid for algo in algo_names))
    return envs, algos
