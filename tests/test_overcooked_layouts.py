"""Overcooked layouts: the paper's maps, the ASCII parser and its errors, the -Rand generator."""

from __future__ import annotations

import numpy as np
import pytest

import macmarl_envs
from macmarl_envs.overcooked.layouts import LARGE, MAPS, SMALL, floor_regions, parse_layout
from macmarl_envs.overcooked.randomize import LegacyDraws, random_layout, ring_candidates

SMALL_A = list(MAPS[("small", "A")])


def test_small_maps_match_the_spec_tables():
    expected = [(0, 5), (1, 6), (2, 6), (6, 5), (5, 6), (1, 0), (2, 0), (3, 0), (1, 2), (5, 2), (1, 4)]
    for map_type in "ABC":
        assert [tuple(p) for p in parse_layout(MAPS[("small", map_type)], SMALL).positions] == expected
    walls = {m: {x for x in range(7) if parse_layout(MAPS[("small", m)], SMALL).static[x, 3]} for m in "ABC"}
    assert walls == {"A": {0, 6}, "B": set(range(7)), "C": {0, 1, 2, 3, 4, 6}}


def test_large_maps_match_the_spec_tables():
    expected = [(1, 10), (0, 9), (2, 10), (0, 8), (3, 10), (0, 7), (8, 10), (9, 10), (10, 8), (10, 9),
                (1, 0), (2, 0), (3, 0), (4, 0), (5, 0), (1, 4), (1, 6), (2, 4), (2, 6), (9, 4), (9, 6)]
    for map_type in "ABC":
        assert [tuple(p) for p in parse_layout(MAPS[("large", map_type)], LARGE).positions] == expected
    regions = {m: len(set(floor_regions(parse_layout(MAPS[("large", m)], LARGE).static).ravel()) - {-1}) for m in "ABC"}
    assert regions == {"A": 1, "B": 2, "C": 1}


def test_spec_rand_examples_number_entities_by_scan_order():
    """Spec A5: small maps number plates/knives column by column, large maps row by row."""
    rand_a = ["##K##P#", "#.....P", "$.....#", "#.....#", "#.1.2.K", "#0....O", "####LT#"]
    assert [tuple(p) for p in parse_layout(rand_a, SMALL).positions] == [
        (6, 5), (6, 4), (5, 6), (0, 5), (1, 6), (0, 2), (4, 6), (2, 0), (5, 1), (4, 2), (4, 4)]
    large = ["#EP###C##K#", "$.........#", "#.........P", "K.........#", "D...0.....B", "K.......1.F",
             "#2.3......A", "#........4#", "P...5.....P", "K.........#", "###########"]
    assert [tuple(p) for p in parse_layout(large, LARGE).positions] == [
        (6, 10), (4, 10), (0, 6), (4, 0), (0, 1), (5, 10), (0, 2), (2, 10), (8, 0), (8, 10),
        (0, 9), (3, 0), (5, 0), (9, 0), (1, 0), (4, 4), (5, 8), (6, 1), (6, 3), (7, 9), (8, 4)]


def test_spec_rand_example_first_observation():
    """Spec A5: agent 0's first macro-observation on the Rand-A seed-0 layout."""
    env = macmarl_envs.make("ovcA7")
    rand_a = ["##K##P#", "#.....P", "$.....#", "#.....#", "#.1.2.K", "#0....O", "####LT#"]
    obs, _ = env.reset(options={"layout": rand_a})
    expected = np.zeros(32, dtype=np.float32)
    expected[19:23] = np.array([5 / 7, 1 / 7, 4 / 7, 2 / 7])
    expected[31] = 1.0
    np.testing.assert_array_equal(obs["agent_0"], expected)


def test_spaced_and_multiline_maps_are_accepted():
    spaced = [" ".join(row) for row in SMALL_A]
    assert parse_layout(spaced, SMALL).rows == tuple(SMALL_A)
    assert parse_layout("\n".join(SMALL_A), SMALL).rows == tuple(SMALL_A)


def _with(rows: list[str], x: int, y: int, ch: str) -> list[str]:
    out = list(rows)
    out[x] = out[x][:y] + ch + out[x][y + 1 :]
    return out


@pytest.mark.parametrize(
    "rows, message",
    [
        (_with(SMALL_A, 3, 3, "X"), r"unknown character 'X' at \(x=3, y=3\)"),
        (_with(SMALL_A, 0, 5, "A"), r"unknown character 'A'"),  # a large-map ingredient on a small map
        (SMALL_A[:3] + [SMALL_A[3] + "#"] + SMALL_A[4:], "ragged"),
        ([row + "#" for row in SMALL_A], "7x8"),
        (_with(SMALL_A, 1, 2, "."), r"agent digit '0' appears 0 times"),
        (_with(SMALL_A, 3, 3, "1"), r"agent digit '1' appears 2 times"),
        (_with(SMALL_A, 3, 3, "7"), r"unknown character '7'"),  # agent index out of range
        (_with(SMALL_A, 1, 1, "#"), r"unreachable knife 1 at \(x=1, y=0\)"),
        (_with(SMALL_A, 6, 5, "#"), r"plate 'P' appears 1 times"),
        (_with(SMALL_A, 0, 5, "#"), r"ingredient 'T' appears 0 times"),
        (_with(SMALL_A, 3, 0, "."), r"walkable cell '\.' at \(x=3, y=0\) on the outer ring"),
        ([], "empty"),
    ],
)
def test_malformed_maps_raise_value_errors(rows, message):
    with pytest.raises(ValueError, match=message):
        parse_layout(rows, SMALL)
    env = macmarl_envs.make("ovcA7")
    with pytest.raises(ValueError, match=message):
        env.reset(options={"layout": rows})


def test_unreachable_delivery_is_named():
    rows = _with(SMALL_A, 3, 1, "#")  # a counter on the delivery's only access cell
    with pytest.raises(ValueError, match=r"unreachable delivery '\$' at \(x=3, y=0\)"):
        parse_layout(rows, SMALL)


def test_custom_layout_starts_the_episode_and_prints_back():
    rows = ["#####T#", "K.2...L", "K.....O", "$.....#", "#.....#", "#0..1.P", "#####P#"]
    env = macmarl_envs.make("ovcA7", render_mode="ansi")
    env.reset(seed=0, options={"layout": rows})
    assert env.render().splitlines() == rows
    env.reset(seed=0)  # without the option: back to the paper's map
    assert env.render().splitlines() == SMALL_A
    persistent = macmarl_envs.make("ovcA7", render_mode="ansi", layout=rows)
    for _ in range(2):
        persistent.reset()
        assert persistent.render().splitlines() == rows


RAND_ENVS = ["ovcAR7", "ovcBR7", "ovcCR7", "ovcAR11_N6", "ovcBR11_N6", "ovcCR11_N6"]


def _check_feasible(rows: tuple[str, ...], family, map_type: str) -> None:
    lay = parse_layout(rows, family)  # validates counts and reachability of every item
    n = family.size
    ring = set(ring_candidates(n, map_type))
    n_items = family.n_entities - family.n_agents
    for x, y in lay.positions[:n_items]:
        assert (x, y) in ring
    agents = lay.positions[n_items:]
    assert all(lay.static[x, y] == 0 for x, y in agents)
    if map_type == "B":
        assert (agents[:, 1] < n // 2).any() and (agents[:, 1] > n // 2).any()
    labels = floor_regions(lay.static)
    agent_regions = {labels[x, y] for x, y in agents}
    for x, y in lay.positions[:n_items]:  # every item touches a floor cell some agent stands in
        near = {labels[x + dx, y + dy] for dx, dy in ((0, 1), (1, 0), (0, -1), (-1, 0))
                if 0 <= x + dx < n and 0 <= y + dy < n}
        assert near & agent_regions


@pytest.mark.parametrize("name", RAND_ENVS)
def test_rand_layouts_are_feasible(name: str):
    core = macmarl_envs.make_vec(name, num_envs=1)
    family, map_type = core.family, core.map_type
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(150):
        rows = random_layout(family, map_type, rng)
        _check_feasible(rows, family, map_type)
        seen.add(rows)
    assert len(seen) == 150


@pytest.mark.parametrize("name", RAND_ENVS)
def test_rand_layouts_follow_the_copy_seed(name: str):
    core = macmarl_envs.make_vec(name, num_envs=3, max_cycles=5)
    core.reset(seed=10)
    first = [core.layout_rows(b) for b in range(3)]
    assert len(set(first)) == 3
    env = macmarl_envs.make(name, render_mode="ansi")
    env.reset(seed=11)
    assert tuple(env.render().splitlines()) == first[1]  # copy b reproduces seed + b
    again = macmarl_envs.make_vec(name, num_envs=3, max_cycles=5)
    again.reset(seed=10)
    assert [again.layout_rows(b) for b in range(3)] == first
    for _ in range(5):  # the auto-reset draws the next layout from the same generator
        core.step(np.zeros((3, core.n_agents), dtype=np.int64))
        again.step(np.zeros((3, core.n_agents), dtype=np.int64))
    second = [core.layout_rows(b) for b in range(3)]
    assert second == [again.layout_rows(b) for b in range(3)]
    assert all(s != f for s, f in zip(second, first))


SPEC_A5 = {  # spec test vector A5: the reference's layouts after np.random.seed(0)
    ("small", "A"): ("##K##P#", "#.....P", "$.....#", "#.....#", "#.1.2.K", "#0....O", "####LT#"),
    ("small", "B"): ("##P####", "T..#..O", "L..#..K", "#..#..#", "#.1#2.#", "P0.#..#", "#K###$#"),
    ("small", "C"): ("##K####", "L..#..#", "P..#..K", "#..#..#", "#.1#2.#", "P0....#", "#$##OT#"),
    ("large", "A"): ("#EP###C##K#", "$.........#", "#.........P", "K.........#", "D...0.....B", "K.......1.F",
                     "#2.3......A", "#........4#", "P...5.....P", "K.........#", "###########"),
}


@pytest.mark.parametrize("family, map_type", sorted(SPEC_A5))
def test_legacy_draws_reproduce_the_reference_rand_layouts(family: str, map_type: str):
    fam = SMALL if family == "small" else LARGE
    assert random_layout(fam, map_type, LegacyDraws(0)) == SPEC_A5[(family, map_type)]


def test_legacy_rand_option_seeds_one_legacy_generator_per_copy():
    state = np.random.get_state()
    env = macmarl_envs.make("ovcAR7", legacy_rand=True, render_mode="ansi")
    env.reset(seed=0)
    assert tuple(env.render().splitlines()) == SPEC_A5[("small", "A")]
    core = macmarl_envs.make_vec("ovcAR11_N6", num_envs=2, legacy_rand=True)
    core.reset(seed=[3, 0])
    assert core.layout_rows(1) == SPEC_A5[("large", "A")]
    after = np.random.get_state()
    assert np.array_equal(after[1], state[1]) and after[2] == state[2]  # the global generator is untouched
