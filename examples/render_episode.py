"""Write a GIF (or a PNG strip) of one Overcooked episode, scripted or random.

    PYTHONPATH=src python examples/render_episode.py                       # scripted ovcA7 -> ovcA7.gif
    PYTHONPATH=src python examples/render_episode.py --env ovcBR7 --policy random --steps 60
    PYTHONPATH=src python examples/render_episode.py --out strip.png --every 4

The scripted policy is the spec's hand-written joint plan on map A (it delivers the salad at
micro-step 28, return 227.2); on other maps agents follow uniformly random macro-actions.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

import macmarl_envs

SCRIPT_A = (
    ("get lettuce", "go to knife 1", "chop", "down", "down", "down", "right"),
    ("get plate 1", "go to knife 2", "go to knife 1", "stay", "stay", "stay", "go to knife 2", "deliver"),
    ("get tomato", "go to knife 2", "chop", "get onion", "go to knife 2", "chop", "down", "down"),
)


def play(name: str, policy: str, steps: int, seed: int) -> tuple[list[np.ndarray], float]:
    """Frames (reset included) and the return of one episode."""
    env = macmarl_envs.make(name, render_mode="rgb_array")
    index = {n: i for i, n in enumerate(env.core.action_names)}
    scripted = policy == "scripted" and env.core.name in ("ovcA7", "ovcB7", "ovcC7")
    queues = [list(q) for q in SCRIPT_A] if scripted else None
    rng = np.random.default_rng(seed)
    _, infos = env.reset(seed=seed)
    frames, total = [env.render()], 0.0
    for t in range(steps):
        if not env.agents:
            break
        actions = {}
        for i, agent in enumerate(env.agents):
            if infos[agent]["macro_ready"]:
                if queues is not None:
                    actions[agent] = index[queues[i].pop(0)] if queues[i] else index["stay"]
                else:
                    actions[agent] = int(rng.integers(env.core.n_actions))
        _, rewards, _, _, infos = env.step(actions)
        total += rewards[env.possible_agents[0]]
        frame = Image.fromarray(env.render())
        ImageDraw.Draw(frame).text((4, 2), f"t={t + 1} R={total:.1f}", fill=(255, 255, 255))
        frames.append(np.asarray(frame))
    return frames, total


def save(frames: list[np.ndarray], out: Path, every: int) -> None:
    images = [Image.fromarray(f) for f in frames[::every]]
    if out.suffix.lower() == ".gif":
        images[0].save(out, save_all=True, append_images=images[1:], duration=250, loop=0)
    else:
        width, height = images[0].size
        strip = Image.new("RGB", (width * len(images), height))
        for k, img in enumerate(images):
            strip.paste(img, (k * width, 0))
        strip.save(out)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="ovcA7")
    parser.add_argument("--policy", choices=("scripted", "random"), default="scripted")
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--every", type=int, default=1, help="keep every k-th frame")
    parser.add_argument("--out", type=Path, default=None, help=".gif or .png (default <env>.gif)")
    args = parser.parse_args(argv)
    frames, total = play(args.env, args.policy, args.steps, args.seed)
    out = args.out or Path(f"{args.env}.gif")
    save(frames, out, max(1, args.every))
    print(f"{out}: {len(frames)} frames, return {total:.1f}")


if __name__ == "__main__":
    main()
