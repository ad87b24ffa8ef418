"""Milestone comparison: interpolation at a timestep, seeds that fall short, the claim sentence."""

import numpy as np

from macmarl.reporting.milestones import (
    at_milestone,
    claim_lines,
    milestone_rows,
    plot_milestone_env,
    render_markdown,
)


def _curves(*finals, end=10e6):
    steps = np.array([0.0, end / 2, end])
    return {seed: (steps, np.array([0.0, final / 2, final])) for seed, final in enumerate(finals)}


def test_interpolation_and_short_seeds():
    curves = {0: (np.array([0.0, 4e6]), np.array([0.0, 40.0])), 1: (np.array([0.0, 1e6]), np.array([0.0, 5.0]))}
    at = at_milestone(curves, 2e6)
    assert at.values == (20.0,) and at.seeds == (0,) and at.short == 1
    assert at.text() == "20.0 (n=1, 1 short)"
    both = at_milestone(curves, 0.5e6)
    assert both.values == (5.0, 2.5) and abs(both.se() - 1.25) < 1e-12


def test_claim_holds_only_when_acacs_worst_seed_beats_each_baselines_best():
    ours = {("ovcCR7", "acac"): _curves(180, 150), ("ovcCR7", "mac_niacc"): _curves(160, 10),
            ("ovcCR7", "mac_iaicc"): _curves(20, 15)}
    paper = {("ovcCR7", "acac"): _curves(200, 130), ("ovcCR7", "mac_niacc"): _curves(30, 9),
             ("ovcCR7", "mac_iaicc"): _curves(24, 9)}
    (line,) = claim_lines(ours, paper, [2e6, 10e6])
    assert line.startswith("ovcCR7 at 10M")
    paper_part, ours_part = line.split(" | ")
    assert "above Mac-NIACC" in paper_part and "not above" not in paper_part
    assert "not above Mac-NIACC (165 vs 85" in ours_part and "; above Mac-IAICC" in ours_part


def test_an_env_without_acac_gets_each_algorithm_beside_the_paper():
    ours = {("ovcA7", "mac_niacc"): _curves(226), ("ovcA7", "mac_iaicc"): _curves(224),
            ("ovcCR7", "acac"): _curves(180)}  # ACAC alone: no claim to state
    paper = {("ovcA7", "mac_niacc"): _curves(225, 227)}
    (line,) = claim_lines(ours, paper, [2e6, 10e6])
    assert line == ("ovcA7 at 10M (no ACAC run here): Mac-NIACC ours 226.0 (n=1), paper 226.0 ± 1.0 [225, 227] "
                    "(n=2); Mac-IAICC ours 224.0 (n=1), paper -")


def test_table_and_figure(tmp_path):
    ours = {("ovcAR7", "acac"): _curves(180), ("ovcAR7", "mac_iaicc"): _curves(20, end=4e6)}
    rows = milestone_rows(ours, {("ovcAR7", "acac"): _curves(150, 170)}, [2e6, 10e6])
    text = render_markdown(rows)
    assert "| ovcAR7 | ACAC | 10M | 180.0 (n=1) | 160.0 ± 10.0 [150, 170] (n=2) |" in text
    assert "| ovcAR7 | Mac-IAICC | 10M | - (1 short) | - |" in text
    assert plot_milestone_env("ovcAR7", ours, None, tmp_path / "f.png").stat().st_size > 1000
