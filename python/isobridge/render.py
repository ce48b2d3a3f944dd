"""``rgb_array`` frames: a schematic of the bridge beside its time histories.

The top panel draws the shake table, the Teflon-steel bearings' steel plates on it, the deck on its
pads displaced by its relative displacement *to scale* (the stroke limit's marks at the same scale),
the recentering spring (drawn dashed when it is virtual, made by the actuator), the actuator with an
arrow for its force (the full force limit is the arrow's longest), and the record's name, PGA and
the time. Below it, the episode so far: table and deck absolute acceleration (g), the relative
displacement (mm) and the actuator force (kN, its limit dashed), on the episode's whole duration.

Drawn with Pillow (a matplotlib dependency): 3.7-4.2 ms per frame 30 s into a record, 0.5 s for a
200-step rollout that renders every step against 20 s with the former matplotlib figure
(``experiments/benchmarks/bench_tools.py``): fast enough for gymnasium's ``RecordVideo``
(``render_fps`` is the control rate, so a video plays in real time).
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any, Mapping

import numpy as np

from .params import G

WIDTH, HEIGHT = 640, 480
BG = (255, 255, 255)
INK = (40, 40, 40)
GREY = (150, 150, 150)
LIGHT = (215, 215, 215)
DECK = (70, 110, 170)
TABLE = (120, 120, 120)
RED = (200, 40, 40)
ORANGE = (230, 130, 20)
BLUE = (40, 90, 200)
#: Vertical centres and half height of the three time-history strips, px.
A_MID, X_MID, F_MID, HALF = 232, 320, 408, 36


@lru_cache(maxsize=2)
def _font(size: int) -> Any:
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: the bitmap font only
        return ImageFont.load_default()


def _envelope(t: np.ndarray, y: np.ndarray, t_end: float, x0: int, x1: int, y_mid: float, y_half: float, y_max: float) -> list[tuple[float, float]]:
    """A polyline of ``y(t)`` over pixels ``x0..x1`` for ``t`` in ``[0, t_end]``: at most the minimum and
    maximum of each pixel column, so that no peak is lost however long the record."""
    if t.size == 0 or y_max <= 0:
        return []
    cols = np.clip(((t / t_end) * (x1 - x0)).astype(np.int64), 0, x1 - x0)
    v = y_mid - np.clip(y / y_max, -1.0, 1.0) * y_half
    if t.size <= 2 * (x1 - x0):
        return list(zip((x0 + cols).tolist(), v.tolist()))
    starts = np.flatnonzero(np.r_[True, cols[1:] != cols[:-1]])
    lo = np.minimum.reduceat(v, starts)
    hi = np.maximum.reduceat(v, starts)
    xs = (x0 + cols[starts]).tolist()
    pts: list[tuple[float, float]] = []
    for x, a, b in zip(xs, lo.tolist(), hi.tolist()):
        pts += [(x, a), (x, b)]
    return pts


def _zigzag(draw: Any, xa: float, xb: float, y: float, color: tuple[int, int, int]) -> None:
    n = 8
    xs = np.linspace(xa, xb, 2 * n + 1)
    pts = [(float(x), y + (0 if k in (0, 2 * n) else (-8 if k % 2 else 8))) for k, x in enumerate(xs)]
    draw.line(pts, fill=color, width=2)


Y_TABLE, Y_DECK = 150, 92
X0, X1 = 62, WIDTH - 12


@lru_cache(maxsize=8)
def _background(record: str, pga_g: float, stroke: float, flim: float, virtual: bool, t_end: float) -> Any:
    """What does not move within an episode, drawn once per episode."""
    from PIL import Image, ImageDraw

    img = Image.new("RGB", (WIDTH, HEIGHT), BG)
    d = ImageDraw.Draw(img)
    f11, f13 = _font(11), _font(13)
    cx = WIDTH / 2
    d.text((10, 6), f"{record}   PGA {pga_g:.2f} g", fill=INK, font=f13)
    d.rectangle([40, Y_TABLE, WIDTH - 40, Y_TABLE + 14], fill=TABLE)
    d.text((44, Y_TABLE + 16), "shake table", fill=GREY, font=f11)
    for bx in (-80, 80):  # the bearings' steel plates on the table
        d.rectangle([cx + bx - 45, Y_TABLE - 5, cx + bx + 45, Y_TABLE], fill=LIGHT, outline=GREY)
    for sx in (-200.0, 200.0):  # the stroke limit, to scale
        for y0 in range(Y_DECK - 30, Y_TABLE - 5, 8):
            d.line([(cx + sx, y0), (cx + sx, y0 + 4)], fill=RED, width=1)
    d.text((cx + 204, Y_DECK - 32), f"stroke ±{stroke * 1000:.0f} mm", fill=RED, font=f11)
    d.rectangle([8, Y_DECK - 25, 20, Y_TABLE + 14], fill=GREY)  # abutments
    d.rectangle([WIDTH - 20, Y_DECK - 25, WIDTH - 8, Y_TABLE + 14], fill=GREY)
    d.text((24, Y_DECK - 16), "spring" + (" (virtual: by the actuator)" if virtual else ""), fill=GREY, font=f11)
    d.rectangle([WIDTH - 100, Y_DECK + 14, WIDTH - 20, Y_DECK + 30], fill=LIGHT, outline=INK)  # the actuator's cylinder
    d.text((WIDTH - 60, Y_DECK + 34), "actuator", fill=GREY, font=f11, anchor="ma")
    for label, mid in (("accel. (g)", A_MID), ("rel. disp. (mm)", X_MID), ("force (kN)", F_MID)):
        d.rectangle([X0, mid - HALF, X1, mid + HALF], outline=LIGHT)
        d.line([(X0, mid), (X1, mid)], fill=LIGHT)
        d.text((8, mid - HALF), label, fill=INK, font=f11)
    d.text((X1 - 4, A_MID - HALF + 2), "table", fill=GREY, font=f11, anchor="ra")
    d.text((X1 - 40, A_MID - HALF + 2), "deck", fill=BLUE, font=f11, anchor="ra")
    if flim > 0:
        for yl in (F_MID - HALF, F_MID + HALF):  # the force limit
            for xx in range(X0, X1, 8):
                d.line([(xx, yl), (xx + 4, yl)], fill=RED)
        d.text((8, F_MID - 8), f"±{flim / 1000:.1f}", fill=GREY, font=f11)
    d.text((X0, F_MID + HALF + 4), "0 s", fill=GREY, font=f11)
    d.text((X1, F_MID + HALF + 4), f"{t_end:.0f} s", fill=GREY, font=f11, anchor="ra")
    return img


def frame(history: Mapping[str, np.ndarray] | None, params: Mapping[str, float], record: str, pga_g: float, duration_s: float) -> np.ndarray:
    """One ``(HEIGHT, WIDTH, 3)`` uint8 frame of the episode so far (``history``: the env's, SI)."""
    from PIL import ImageDraw

    stroke = float(params["stroke_limit_m"])
    flim = float(params["force_limit_n"])
    virtual = float(params.get("spring_through_actuator", 0.0)) > 0
    h = history if history is not None and len(history.get("time", ())) else None
    t_now = float(h["time"][-1]) if h is not None else 0.0
    t_end = max(float(duration_s), t_now, 1e-9)
    img = _background(record, round(float(pga_g), 4), stroke, flim, virtual, round(t_end, 3)).copy()
    d = ImageDraw.Draw(img)
    f11, f13 = _font(11), _font(13)
    x = float(h["rel_disp"][-1]) if h is not None else 0.0
    force = float(h["control_force"][-1]) if h is not None else 0.0
    acc = float(h["abs_accel"][-1]) / G if h is not None else 0.0
    d.text((WIDTH - 10, 6), f"t = {t_now:6.2f} s", fill=INK, font=f13, anchor="ra")

    # -- the moving parts, horizontally to one scale: the stroke limit 200 px from the centre
    cx, scale = WIDTH / 2, 200.0 / stroke
    dx = float(np.clip(x, -1.5 * stroke, 1.5 * stroke)) * scale
    left, right = cx - 130 + dx, cx + 130 + dx
    for bx in (-80, 80):  # Teflon pads, moving with the deck
        d.rectangle([cx + bx - 14 + dx, Y_DECK + 30, cx + bx + 14 + dx, Y_TABLE - 5], fill=INK)
    d.rectangle([left, Y_DECK, right, Y_DECK + 30], fill=DECK, outline=INK)
    d.text((cx + dx, Y_DECK + 15), f"deck  x = {x * 1000:+.1f} mm   {acc:+.3f} g", fill=BG, font=f11, anchor="mm")
    _zigzag(d, 20, max(left, 30), Y_DECK + 10, GREY if virtual else INK)
    d.line([(max(right, WIDTH - 150), Y_DECK + 22), (WIDTH - 100, Y_DECK + 22)], fill=INK, width=3)  # the rod
    if flim > 0:
        u = float(np.clip(force / flim, -1.0, 1.0))
        tip = cx + dx + 120 * u
        col = RED if abs(u) >= 0.999 else ORANGE
        d.line([(cx + dx, Y_DECK - 10), (tip, Y_DECK - 10)], fill=col, width=3)
        if abs(tip - cx - dx) > 3:
            s = 1 if tip > cx + dx else -1
            d.polygon([(tip, Y_DECK - 10), (tip - 7 * s, Y_DECK - 15), (tip - 7 * s, Y_DECK - 5)], fill=col)
        d.text((cx + dx, Y_DECK - 24), f"force {force / 1000:+.2f} kN ({u:+.0%} of limit)", fill=col, font=f11, anchor="mm")

    # -- the time histories so far
    if h is not None:
        t = h["time"]
        ag, aa = h["ground_accel"] / G, h["abs_accel"] / G
        amax = max(float(np.abs(ag).max()), float(np.abs(aa).max()), 1e-3) * 1.05
        d.line(_envelope(t, ag, t_end, X0, X1, A_MID, HALF, amax), fill=GREY, width=1)
        d.line(_envelope(t, aa, t_end, X0, X1, A_MID, HALF, amax), fill=BLUE, width=1)
        d.text((8, A_MID - 8), f"±{amax:.2f}", fill=GREY, font=f11)
        xmm = h["rel_disp"] * 1000
        xmax = max(float(np.abs(xmm).max()), 1.0) * 1.05
        d.line(_envelope(t, xmm, t_end, X0, X1, X_MID, HALF, xmax), fill=DECK, width=1)
        d.text((8, X_MID - 8), f"±{xmax:.0f}", fill=GREY, font=f11)
        fk = h["control_force"] / 1000
        fmax = flim / 1000 if flim > 0 else max(float(np.abs(fk).max()), 1e-3)
        d.line(_envelope(t, fk, t_end, X0, X1, F_MID, HALF, fmax), fill=ORANGE, width=1)
        xn = X0 + (X1 - X0) * min(t_now / t_end, 1.0)
        d.line([(xn, A_MID - HALF), (xn, F_MID + HALF)], fill=LIGHT)
    return np.asarray(img, dtype=np.uint8)


__all__ = ["HEIGHT", "WIDTH", "frame"]
