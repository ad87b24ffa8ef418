"""Write a GIF (or a PNG strip) of one Overcooked episode, scripted or random, with captions.

    python examples/render_episode.py                          # scripted ovcA7 -> runs/render/ovcA7.gif
    python examples/render_episode.py --env ovcB7               # the map B plan (delivers at step 53)
    python examples/render_episode.py --env ovcBR7 --policy random --steps 60
    python examples/render_episode.py --out strip.png --every 4

The scripted policies are the spec's hand-written joint plans on the fixed 7x7 maps
(:mod:`macmarl_envs.overcooked.scripts`): map A delivers the salad at micro-step 28 (return
227.2), maps B and C at steps 53 and 54; on any other env the script is refused and
``--policy random`` plays uniformly random macro-actions. For trained teams use
``macmarl-eval RUN_DIR --gif out.gif``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from PIL import Image

import macmarl_envs
from macmarl.playback import EpisodeTrace, play_episode
from macmarl.policy import RandomPolicy
from macmarl.viz import captioned_frames, save_gif
from macmarl_envs.overcooked.scripts import ScriptedTeam

DEFAULT_DIR = Path("runs") / "render"


def trace(name: str, policy: str, steps: int, seed: int) -> EpisodeTrace:
    """One episode of ``name`` (at most ``steps`` micro-steps) with its rgb_array frames."""
    env = macmarl_envs.make(name)
    if policy == "scripted":
        team = ScriptedTeam(env)
    else:
        core = env.core
        team = RandomPolicy(name, core.n_agents, core.obs_dim, core.n_actions, seed=seed)
    return play_episode(env, team, seed, render=("rgb_array",), max_steps=steps)


def play(name: str, policy: str, steps: int, seed: int) -> tuple[list[np.ndarray], float]:
    """Frames (reset included) and the return of one episode."""
    episode = trace(name, policy, steps, seed)
    return episode.frames["rgb_array"], episode.total_return


def save(episode: EpisodeTrace, out: Path, every: int) -> int:
    """A GIF for a ``.gif`` path, else one PNG strip of the captioned frames; returns the frame count."""
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix.lower() == ".gif":
        return save_gif(episode, str(out), every=every)
    images = captioned_frames(episode, every)
    width, height = images[0].size
    strip = Image.new("RGB", (width * len(images), height))
    for k, img in enumerate(images):
        strip.paste(img, (k * width, 0))
    strip.save(out)
    return len(images)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="ovcA7")
    parser.add_argument("--policy", choices=("scripted", "random"), default="scripted")
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--every", type=int, default=1, help="keep every k-th frame")
    parser.add_argument("--out", type=Path, default=None, help=f".gif or .png (default {DEFAULT_DIR}/<env>.gif)")
    args = parser.parse_args(argv)
    try:
        episode = trace(args.env, args.policy, args.steps, args.seed)
    except ValueError as exc:
        parser.exit(2, f"render_episode.py: error: {exc}\n")
    out = args.out or DEFAULT_DIR / f"{args.env}.gif"
    n = save(episode, out, max(1, args.every))
    print(f"{out}: {n} frames, return {episode.total_return:.1f}")


if __name__ == "__main__":
    main()
