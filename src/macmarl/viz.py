"""Pictures of played episodes: the macro-action timeline, captioned GIF frames, terminal pages.

:func:`timeline` draws the asynchrony of macro-actions (the paper's figure 10, for any
episode): one row per agent, one bar per macro-action over the micro-steps it lasted,
labelled with its name where it fits (the legend names every colour), a tick at every
instant the agent was ready to choose, and the team reward of each micro-step on a strip
below (symmetric-log scale: step penalties and task rewards differ by orders of magnitude).

:func:`save_gif` writes the env's ``rgb_array`` frames with a caption under each (step, each
agent's current macro-action, the step's reward and the return so far); :func:`ansi_pages`
gives the same captions under the ``ansi`` maps, for playing an episode in a terminal.
"""

from __future__ import annotations

import matplotlib
import numpy as np
from matplotlib.figure import Figure  # built without pyplot: no backend or global figure state touched
from matplotlib.patches import Patch
from matplotlib.ticker import FuncFormatter, NullFormatter
from PIL import Image, ImageDraw, ImageFont

from macmarl.playback import EpisodeTrace

BAR_HEIGHT = 0.62
MIN_GIF_WIDTH = 240  # small maps (bp6: 144 px) are scaled up by a whole factor to leave room for captions
CHAR_WIDTH_STEPS = 0.11  # width of one label character in micro-steps per inch of axis (for "does it fit")


def segments(episode: EpisodeTrace, agent: int) -> list[tuple[int, int, int]]:
    """``(start, end, macro)`` of each macro-action of ``agent``: micro-steps ``start..end-1``.

    A macro-action starts at every step the agent was ready before (``ready[t]``) and lasts
    until it is ready again or the episode ends.
    """
    T = episode.length
    starts = [t for t in range(T) if episode.ready[t, agent]]
    return [(s, e, int(episode.macro[s, agent])) for s, e in zip(starts, starts[1:] + [T])]


def _colours(n: int) -> list:
    """Distinct colours for ``n`` actions: tab10's, then tab20's light shades (neighbours never alike)."""
    if n <= 10:
        return [matplotlib.colormaps["tab10"](i) for i in range(n)]
    tab20 = matplotlib.colormaps["tab20"]
    order = list(range(0, 20, 2)) + list(range(1, 20, 2))
    return [tab20(order[i % 20]) for i in range(n)]


def timeline(episode: EpisodeTrace, title: str | None = None) -> Figure:
    """The macro-action timeline of ``episode`` as a matplotlib Figure (see the module docstring)."""
    T, N = episode.length, len(episode.agents)
    width = float(np.clip(3.0 + 0.11 * T, 8.0, 26.0))
    fig = Figure(figsize=(width, 1.2 + 0.62 * N + 1.5), layout="constrained")
    ax, strip = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [max(N, 1.5), 1.6], "hspace": 0.08})
    colours = _colours(len(episode.action_names))
    steps_per_inch = max(T, 1) / (width * 0.8)
    used: set[int] = set()
    for i in range(N):
        y = N - 1 - i  # agent_0 on top
        for start, end, macro in segments(episode, i):
            used.add(macro)
            colour = colours[macro] if 0 <= macro < len(colours) else "0.6"
            ax.barh(y, end - start, left=start, height=BAR_HEIGHT, color=colour, edgecolor="white", linewidth=1.2)
            name = episode.action_name(macro)
            if len(name) * CHAR_WIDTH_STEPS * steps_per_inch * 0.75 < end - start:
                ax.text((start + end) / 2, y, name, ha="center", va="center", fontsize=8, clip_on=True)
        ready_at = np.flatnonzero(episode.ready[:, i])
        ax.plot(ready_at, np.full(ready_at.size, y + BAR_HEIGHT / 2 + 0.06), marker="v", linestyle="none",
                color="black", markersize=4, label="ready" if i == 0 else None)
    ax.set_yticks(range(N), labels=episode.agents[::-1])
    ax.set_ylim(-0.6, N - 0.25)
    ax.set_xlim(0, max(T, 1))
    ax.grid(axis="x", color="0.9", linewidth=0.6)
    ax.set_axisbelow(True)
    ended = "terminated" if episode.terminated else "truncated"
    ax.set_title(title or f"{episode.env}: {T} micro-steps ({ended}), return {episode.total_return:.1f}", fontsize=10)
    handles = [Patch(color=colours[m], label=episode.action_name(m)) for m in sorted(used) if 0 <= m < len(colours)]
    handles.append(ax.get_legend_handles_labels()[0][0])
    fig.legend(handles=handles, loc="outside right upper", fontsize=8, frameon=False, title="macro-action",
               title_fontsize=8)

    x = np.arange(T) + 0.5
    r = episode.rewards
    strip.bar(x, r, width=0.9, color=np.where(r > 0, "tab:green", np.where(r < 0, "tab:red", "0.6")))
    strip.axhline(0, color="0.4", linewidth=0.6)
    strip.set_yscale("symlog", linthresh=1.0)
    # Autoscaling puts the axis edge at the tallest bar, whose label then runs off the top: a factor
    # of 4 beyond the extreme rewards (0.6 decades on the symmetric-log scale) keeps bars and labels in.
    strip.set_ylim(4 * min(float(r.min(initial=0.0)), -1.0), 4 * max(float(r.max(initial=0.0)), 1.0))
    strip.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    strip.yaxis.set_minor_formatter(NullFormatter())
    strip.set_ylabel("team reward", fontsize=8)
    strip.set_xlabel("micro-step")
    last = -np.inf
    for t in np.flatnonzero(np.abs(r) >= 1.0):
        if x[t] - last >= 0.35 * steps_per_inch:  # labels 0.35 inch apart: none overlap
            strip.annotate(f"{r[t]:+.1f}", (x[t], r[t]), textcoords="offset points",
                           xytext=(0, 2 if r[t] > 0 else -9), ha="center", fontsize=7)
            last = x[t]
    return fig


def save_timeline(episode: EpisodeTrace, path: str, title: str | None = None, dpi: int = 110) -> None:
    """Draw :func:`timeline` into ``path`` (PNG, SVG, PDF by suffix)."""
    timeline(episode, title).savefig(path, dpi=dpi)


def captions(episode: EpisodeTrace) -> list[list[str]]:
    """Caption lines of each of the ``T + 1`` frames: the step, then one line per agent.

    Frame ``k`` shows the state after step ``k``; an agent's line names the macro-action it
    executed during that step, marked ``(done)`` when it ended there.
    """
    pages = [[f"step 0/{episode.length}  start"] + [f"{a}: choosing" for a in episode.agents]]
    total = 0.0
    for k in range(1, episode.length + 1):
        reward = float(episode.rewards[k - 1])
        total += reward
        lines = [f"step {k}/{episode.length}  reward {reward:+.1f}  return {total:.1f}"]
        for i, agent in enumerate(episode.agents):
            done = "  (done)" if episode.ready[k, i] else ""
            lines.append(f"{agent}: {episode.action_name(int(episode.macro[k - 1, i]))}{done}")
        pages.append(lines)
    return pages


def _font(size: int) -> ImageFont.ImageFont:
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: the fixed bitmap font
        return ImageFont.load_default()


def captioned_frames(episode: EpisodeTrace, every: int = 1) -> list[Image.Image]:
    """The episode's ``rgb_array`` frames (every ``every``-th, and the last), each with its caption below."""
    frames = episode.frames.get("rgb_array")
    if not frames:
        raise ValueError("the episode was played without rgb_array frames (play_episode(..., render=['rgb_array']))")
    pages = captions(episode)
    keep = sorted(set(range(0, len(frames), max(1, int(every)))) | {len(frames) - 1})
    height, width = frames[0].shape[:2]
    scale = max(1, -(-MIN_GIF_WIDTH // width))
    font = _font(13)
    line_h = 16
    band = 6 + line_h * len(pages[0])
    images = []
    for k in keep:
        image = Image.new("RGB", (width * scale, height * scale + band), (24, 24, 24))
        image.paste(Image.fromarray(frames[k]).resize((width * scale, height * scale), Image.NEAREST), (0, 0))
        draw = ImageDraw.Draw(image)
        for j, line in enumerate(pages[k]):
            draw.text((6, height * scale + 3 + j * line_h), line, fill=(235, 235, 235) if j else (255, 215, 90),
                      font=font)
        images.append(image)
    return images


def save_gif(episode: EpisodeTrace, path: str, fps: float = 4.0, every: int = 1) -> int:
    """Write the captioned frames as an animated GIF (looping, the last frame held); returns the frame count."""
    images = captioned_frames(episode, every)
    # One palette from the first frame for all (the maps keep their colours): fast, and no flicker.
    first = images[0].quantize(colors=255, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
    frames = [first] + [im.quantize(palette=first, dither=Image.Dither.NONE) for im in images[1:]]
    durations = [int(1000 / fps)] * len(frames)
    durations[-1] = 2000
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=durations, loop=0)
    return len(frames)


def ansi_pages(episode: EpisodeTrace) -> list[str]:
    """The episode's ``ansi`` maps, each followed by its caption: one text page per frame."""
    frames = episode.frames.get("ansi")
    if not frames:
        raise ValueError("the episode was played without ansi frames (play_episode(..., render=['ansi']))")
    return [f"{frame}\n" + "\n".join(lines) for frame, lines in zip(frames, captions(episode))]
