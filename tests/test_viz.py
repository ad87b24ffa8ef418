"""The macro-action timeline, the frame captions and the example script, on the spec's scripted
ovcA7 plan (test vector A1), whose macro-action ends are known step by step."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
from matplotlib.figure import Figure

import macmarl_envs
from macmarl.playback import play_episode
from macmarl.viz import ansi_pages, captioned_frames, captions, segments, timeline
from macmarl_envs.overcooked.scripts import ScriptedTeam

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def scripted_a():
    env = macmarl_envs.make("ovcA7")
    return play_episode(env, ScriptedTeam(env), 0, render=("rgb_array", "ansi"))


def test_trace_of_the_scripted_plan(scripted_a):
    assert scripted_a.length == 28 and scripted_a.terminated and round(scripted_a.total_return, 6) == 227.2
    assert scripted_a.ready.shape == (29, 3) and scripted_a.ready[0].all()
    assert len(scripted_a.frames["rgb_array"]) == len(scripted_a.frames["ansi"]) == 29


def test_segments_follow_the_ready_instants(scripted_a):
    named = [[(s, e, scripted_a.action_name(m)) for s, e, m in segments(scripted_a, i)] for i in range(3)]
    # Ends from test vector A1: agent 0 gets the lettuce at 4, reaches knife 1 at 9, chops until 12,
    # then three one-step "down"s and a "right" (16); agent 2 has the tomato at 2.
    assert named[0][:7] == [(0, 4, "get lettuce"), (4, 9, "go to knife 1"), (9, 12, "chop"), (12, 13, "down"),
                            (13, 14, "down"), (14, 15, "down"), (15, 16, "right")]
    assert [n for _, _, n in named[0][7:]] == ["stay"] * 12
    assert named[1][:2] == [(0, 4, "get plate 1"), (4, 13, "go to knife 2")] and named[1][-1] == (26, 28, "deliver")
    assert named[2][:3] == [(0, 2, "get tomato"), (2, 8, "go to knife 2"), (8, 11, "chop")]
    for i in range(3):  # the bars tile the episode
        spans = segments(scripted_a, i)
        assert spans[0][0] == 0 and spans[-1][1] == 28
        assert all(a[1] == b[0] for a, b in zip(spans, spans[1:]))


def test_timeline_draws_one_bar_per_macro_action(scripted_a):
    fig = timeline(scripted_a)
    assert isinstance(fig, Figure)
    bars, rewards = fig.axes[0], fig.axes[1]
    n_segments = sum(len(segments(scripted_a, i)) for i in range(3))
    assert len(bars.patches) == n_segments
    assert [t.get_text() for t in bars.get_yticklabels()] == ["agent_2", "agent_1", "agent_0"]
    assert len(rewards.patches) == 28  # one reward bar per micro-step
    labels = {t.get_text() for t in bars.texts}
    assert {"get lettuce", "go to knife 1", "chop", "go to knife 2"} <= labels
    legend = {t.get_text() for t in fig.legends[0].get_texts()}
    assert legend == {"get lettuce", "get plate 1", "get tomato", "get onion", "go to knife 1", "go to knife 2",
                      "chop", "down", "right", "stay", "deliver", "ready"}
    assert "return 227.2" in bars.get_title()


def test_captions_name_step_reward_and_macro_actions(scripted_a):
    pages = captions(scripted_a)
    assert len(pages) == 29
    assert pages[0] == ["step 0/28  start", "agent_0: choosing", "agent_1: choosing", "agent_2: choosing"]
    assert pages[2][0] == "step 2/28  reward -0.1  return -0.2"
    assert pages[2][3] == "agent_2: get tomato  (done)" and pages[2][1] == "agent_0: get lettuce"
    assert pages[28] == ["step 28/28  reward +199.9  return 227.2", "agent_0: stay  (done)",
                         "agent_1: deliver  (done)", "agent_2: stay  (done)"]
    frames = captioned_frames(scripted_a, every=10)
    assert len(frames) == 4  # frames 0, 10, 20 and the last
    assert frames[0].size == (280, 280 + 6 + 16 * 4)
    assert ansi_pages(scripted_a)[28].splitlines() == scripted_a.frames["ansi"][28].splitlines() + pages[28]


def test_example_plays_the_plans_of_maps_b_and_c(tmp_path: Path):
    spec = importlib.util.spec_from_file_location("render_episode", ROOT / "examples" / "render_episode.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    frames, total = module.play("ovcB7", "scripted", 200, 0)
    assert len(frames) == 54 and total == pytest.approx(230 - 0.1 * 53)
    with pytest.raises(ValueError, match="no scripted plan for 'ovcAR7'"):
        module.play("ovcAR7", "scripted", 10, 0)
    assert module.DEFAULT_DIR == Path("runs") / "render"


def test_the_reward_strip_holds_its_tallest_bar_and_label(scripted_a):
    strip = timeline(scripted_a).axes[1]
    low, high = strip.get_ylim()
    assert high >= 4 * scripted_a.rewards.max() and low <= -4  # the +39.9 delivery bar, with room for its label
