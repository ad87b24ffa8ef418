"""Pictures of one Overcooked kitchen: the ASCII map (``ansi``) and an RGB image (``rgb_array``).

``ansi`` prints one character per cell in the layout legend (items at their positions,
agents as their index digits), so at an episode start it equals the layout's rows.
``rgb_array`` draws counters, knives (boards), the delivery cell, plates with what lies on
them, ingredients with their chop state (progress ticks; chopped food drawn as a square) and
the agents in distinct colours with what they hold. Both take a :class:`Snapshot` of one env
copy, which the core makes (this module knows nothing of the core).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw

from macmarl_envs.overcooked.layouts import Family

CELL = 40
FLOOR_RGB = (236, 226, 198)
COUNTER_RGB = (150, 111, 70)
KNIFE_RGB = (205, 205, 205)
DELIVERY_RGB = (60, 160, 80)
PLATE_RGB = (250, 250, 250)
AGENT_RGB = ((30, 110, 230), (230, 60, 50), (250, 170, 20), (140, 60, 200), (20, 170, 170), (230, 90, 180))
INGREDIENT_RGB = {
    "T": (220, 30, 30), "L": (70, 190, 50), "O": (170, 100, 190),
    "A": (220, 30, 30), "B": (70, 190, 50), "C": (170, 100, 190),
    "D": (240, 200, 30), "E": (240, 130, 30), "F": (120, 70, 30),
}


@dataclass(frozen=True)
class Snapshot:
    """What a picture needs from one env copy (entity indices in observation order, spec 3.3)."""

    family: Family
    static: np.ndarray  # [N, N] 1 = counter, 0 = floor
    pos: np.ndarray  # [E, 2] entity cells
    holding: np.ndarray  # [n] entity each agent holds, -1 none
    plate_items: np.ndarray  # [P, I] ingredients on each plate
    chop: np.ndarray  # [I] chop progress 0..3
    chopped: np.ndarray  # [I] bool


def ansi(snap: Snapshot) -> str:
    """The kitchen as ASCII rows (one character per cell)."""
    fam = snap.family
    cells = [["." if v == 0 else "#" for v in row] for row in snap.static]
    marks = list(fam.ingredients) + ["P"] * fam.n_plates + ["K"] * fam.n_knives + ["$"]
    marks += [str(i) for i in range(fam.n_agents)]
    for e, ch in enumerate(marks):
        x, y = snap.pos[e]
        cells[x][y] = ch
    return "\n".join("".join(row) for row in cells)


def _box(x: int, y: int, margin: float) -> tuple[float, float, float, float]:
    m = CELL * margin
    return (y * CELL + m, x * CELL + m, (y + 1) * CELL - m, (x + 1) * CELL - m)


def _draw_ingredient(draw: ImageDraw.ImageDraw, box, letter: str, chop: int, chopped: bool) -> None:
    colour = INGREDIENT_RGB[letter]
    if chopped:
        draw.rectangle(box, fill=colour, outline=(0, 0, 0))
    else:
        draw.ellipse(box, fill=colour, outline=(0, 0, 0))
    x0, y0, x1, y1 = box
    for k in range(chop):  # chop progress ticks
        tx = x0 + 2 + k * 5
        draw.line((tx, y1 - 2, tx + 3, y1 - 6), fill=(0, 0, 0), width=2)
    draw.text(((x0 + x1) / 2 - 3, (y0 + y1) / 2 - 6), letter, fill=(255, 255, 255))


def rgb_array(snap: Snapshot) -> np.ndarray:
    """The kitchen as a uint8 image [N*CELL, N*CELL, 3]."""
    fam = snap.family
    n = fam.size
    img = Image.new("RGB", (n * CELL, n * CELL), FLOOR_RGB)
    draw = ImageDraw.Draw(img)
    for x in range(n):
        for y in range(n):
            if snap.static[x, y]:
                draw.rectangle(_box(x, y, 0.0), fill=COUNTER_RGB, outline=(110, 80, 50))
            else:
                draw.rectangle(_box(x, y, 0.0), outline=(215, 205, 180))
    n_ing, p0, k0, d = fam.n_ingredients, fam.plate0, fam.knife0, fam.delivery
    dx, dy = snap.pos[d]
    draw.rectangle(_box(dx, dy, 0.08), fill=DELIVERY_RGB)
    draw.text((dy * CELL + 15, dx * CELL + 14), "$", fill=(255, 255, 255))
    for k in range(fam.n_knives):
        kx, ky = snap.pos[k0 + k]
        draw.rectangle(_box(kx, ky, 0.12), fill=KNIFE_RGB, outline=(90, 90, 90))
        draw.line((ky * CELL + 8, kx * CELL + 30, ky * CELL + 30, kx * CELL + 8), fill=(60, 60, 60), width=3)
    held = {int(h) for h in snap.holding if h >= 0}
    agent_cells = {tuple(snap.pos[fam.agent0 + i]) for i in range(fam.n_agents)}
    for p in range(fam.n_plates):
        e = p0 + p
        px, py = snap.pos[e]
        margin = 0.32 if e in held or (px, py) in agent_cells else 0.15
        box = _box(px, py, margin)
        draw.ellipse(box, fill=PLATE_RGB, outline=(80, 80, 80))
        on_plate = [g for g in range(n_ing) if snap.plate_items[p, g] > 0]
        for j, g in enumerate(on_plate):
            cx = box[0] + 3 + (j % 3) * (box[2] - box[0] - 6) / 3
            cy = box[1] + 3 + (j // 3) * (box[3] - box[1] - 6) / 2
            draw.rectangle((cx, cy, cx + 5, cy + 5), fill=INGREDIENT_RGB[fam.ingredients[g]])
    for g in range(n_ing):
        if any(snap.plate_items[p, g] > 0 for p in range(fam.n_plates)):
            continue
        gx, gy = snap.pos[g]
        margin = 0.34 if g in held else 0.2
        chop, chopped = int(snap.chop[g]), bool(snap.chopped[g])
        _draw_ingredient(draw, _box(gx, gy, margin), fam.ingredients[g], chop, chopped)
    for i in range(fam.n_agents):
        ax, ay = snap.pos[fam.agent0 + i]
        colour = AGENT_RGB[i % len(AGENT_RGB)]
        x0, y0, x1, y1 = _box(ax, ay, 0.05)
        draw.arc((x0, y0, x1, y1), 0, 360, fill=colour, width=5)
        draw.rectangle((x0, y0, x0 + 12, y0 + 12), fill=colour)
        draw.text((x0 + 3, y0), str(i), fill=(255, 255, 255))
    return np.asarray(img, dtype=np.uint8)
