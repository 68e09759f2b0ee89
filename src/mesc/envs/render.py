"""Fast RGB frames of a game state: a pure function of positions, headings and obstacles.

:func:`render_frame` draws one frame with Pillow (no matplotlib): obstacles with their
ranges, robots as discs of their radius with a heading tick, pursuers' sensing circles,
trails, a grid with coordinates, a scale bar, a legend and a clock.  It is drawn at twice
the size and reduced (anti-aliasing); a 400 x 400 frame of the paper's game costs about
2-4 ms.  The environments' ``rgb_array`` render and :func:`mesc.plotting.animate_game` use
it.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

#: Pursuer colours by index (matplotlib's tab10), evader colours by index.
PURSUER_COLORS = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
    "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf",
)  # fmt: skip
EVADER_COLORS = ("#000000", "#00897b", "#c2185b", "#5d4037", "#1a237e", "#827717")
#: Above this many pursuers, pursuers share one colour (or their evader's) in figures.
MANY = 10


def _rgb(hex_colour: str) -> tuple[int, int, int]:
    h = hex_colour.lstrip("#")
    return int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)


def robot_colors(n_pursuers: int, n_evaders: int, group=None) -> list[str]:
    """Colour of every robot (hex): pursuers by index, evaders from their own palette.

    Above :data:`MANY` pursuers, pursuers share a colour: with several evaders and a
    ``group`` (evader chased by each pursuer) the colour of their group, else tab:blue.
    """
    many = n_pursuers > MANY
    grouped = many and n_evaders > 1 and group is not None
    cols = []
    for i in range(n_pursuers):
        if grouped:
            cols.append(PURSUER_COLORS[int(group[i]) % len(PURSUER_COLORS)])
        elif many:
            cols.append(PURSUER_COLORS[0])
        else:
            cols.append(PURSUER_COLORS[i % len(PURSUER_COLORS)])
    if grouped:  # evader e and its group share a hue
        cols += [PURSUER_COLORS[e % len(PURSUER_COLORS)] for e in range(n_evaders)]
    else:
        cols += [EVADER_COLORS[e % len(EVADER_COLORS)] for e in range(n_evaders)]
    return cols


@lru_cache(maxsize=8)
def _font(size: int):
    from PIL import ImageFont

    try:
        import matplotlib.font_manager as fm

        return ImageFont.truetype(fm.findfont("DejaVu Sans"), size)
    except Exception:  # pragma: no cover - matplotlib is a dependency
        return ImageFont.load_default()


def nice_step(span: float, target: int = 5) -> float:
    """A 1-2-5 step that cuts ``span`` into about ``target`` intervals."""
    if not math.isfinite(span) or span <= 0:
        return 1.0
    raw = span / target
    mag = 10 ** math.floor(math.log10(raw))
    for m in (1, 2, 5, 10):
        if raw <= m * mag:
            return m * mag
    return 10 * mag  # pragma: no cover


def auto_window(points, min_half_width: float = 10.0, margin: float = 4.0):
    """Square window ``(cx, cy, half_width)`` (m) containing ``points`` (N, 2) with a margin."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if pts.size == 0:
        return 0.0, 0.0, min_half_width
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c = (lo + hi) / 2
    return float(c[0]), float(c[1]), max(min_half_width, float(np.max(hi - lo)) / 2 + margin)


def render_frame(
    positions,
    headings,
    n_pursuers: int,
    *,
    body_radius=0.3,
    obstacles=None,
    obstacle_radius=None,
    window=None,
    size: tuple[int, int] = (400, 400),
    sensing_range: float | None = None,
    obstacle_ranges: tuple[float | tuple[float, str], ...] = (),
    trails=None,
    colors=None,
    time: float | None = None,
    legend: bool = True,
    supersample: int = 2,
    evader_label: str = "evader",
) -> np.ndarray:
    """Draw one game state as an RGB image.

    Parameters
    ----------
    positions : array_like, shape (R, 2)
        Robot centres (m); pursuers first, then evaders.
    headings : array_like, shape (R,)
        Headings (rad).
    n_pursuers : int
        How many of the robots are pursuers.
    body_radius : float or array_like (R,)
        Robot radii (m); drawn at least 3 px wide so a robot never vanishes.
    obstacles, obstacle_radius : array_like, shape (K, 2) and (K,), optional
        Obstacle centres and radii (m), drawn as grey discs.
    window : (cx, cy, half_width), optional
        Square world window (m), ``half_width`` along the shorter side of the image;
        default :func:`auto_window` of the robots.
    size : (width, height)
        Image size in pixels.
    sensing_range : float, optional
        Pursuers' sensing radius ``d_range`` (m), drawn as a thin circle around each.
    obstacle_ranges : tuple of float or of (float, str)
        Radii drawn dashed around every obstacle (e.g. ``delta_ik`` and ``r_obs``), each
        optionally with its legend label.
    trails : array_like, shape (L, R, 2), optional
        Past positions, oldest first.
    colors : sequence of hex strings, optional
        One per robot; default :func:`robot_colors`.
    time : float, optional
        Simulation time shown as a clock (s).
    legend : bool
        Draw the legend box.
    supersample : int
        Draw at this multiple of ``size`` and reduce (anti-aliasing; 1 is fastest).
    evader_label : str
        Legend name of the evaders (``"robot"`` for an autopilot test).

    Returns
    -------
    ndarray of uint8, shape (height, width, 3)
    """
    from PIL import Image, ImageDraw

    pos = np.asarray(positions, dtype=float).reshape(-1, 2)
    th = np.asarray(headings, dtype=float).reshape(-1)
    n_r = pos.shape[0]
    n_e = n_r - n_pursuers
    rad = np.broadcast_to(np.asarray(body_radius, dtype=float), (n_r,))
    cols = list(colors) if colors is not None else robot_colors(n_pursuers, n_e)
    obs = np.zeros((0, 2)) if obstacles is None else np.asarray(obstacles, float).reshape(-1, 2)
    obs_r = (
        np.ones(len(obs)) if obstacle_radius is None else np.asarray(obstacle_radius, float)
    ).reshape(-1)
    ranges = [
        (float(r[0]), str(r[1])) if isinstance(r, tuple) else (float(r), f"{float(r):g} m")
        for r in obstacle_ranges
    ]
    if window is None:
        window = auto_window(pos)
    cx, cy, hw = (float(v) for v in window)
    s = max(1, int(supersample))
    w_px, h_px = int(size[0]) * s, int(size[1]) * s
    scale = min(w_px, h_px) / (2 * hw)  # px per m

    def px(x, y):
        return w_px / 2 + (x - cx) * scale, h_px / 2 - (y - cy) * scale

    img = Image.new("RGB", (w_px, h_px), (255, 255, 255))
    d = ImageDraw.Draw(img)
    texts = []  # (position at the drawing size, text, colour), drawn after the reduction
    # grid with coordinates
    x0, x1 = cx - w_px / 2 / scale, cx + w_px / 2 / scale
    y0, y1 = cy - h_px / 2 / scale, cy + h_px / 2 / scale
    step = nice_step(min(x1 - x0, y1 - y0))
    grid, label = (232, 232, 232), (150, 150, 150)
    for gx in np.arange(math.ceil(x0 / step) * step, x1, step):
        u, _ = px(gx, 0)
        d.line([(u, 0), (u, h_px)], fill=grid, width=s)
        texts.append(((u + 2 * s, h_px - 13 * s), f"{gx:g}", label))
    for gy in np.arange(math.ceil(y0 / step) * step, y1, step):
        _, v = px(0, gy)
        d.line([(0, v), (w_px, v)], fill=grid, width=s)
        texts.append(((2 * s, v + 1 * s), f"{gy:g}", label))

    def circle(x, y, r, **kw):
        u, v = px(x, y)
        rr = r * scale
        if u + rr < 0 or u - rr > w_px or v + rr < 0 or v - rr > h_px:
            return
        d.ellipse([u - rr, v - rr, u + rr, v + rr], **kw)

    def visible(u, v, rr):
        return u + rr >= 0 and u - rr <= w_px and v + rr >= 0 and v - rr <= h_px

    def dashed(x, y, r, colour, n=36, duty=0.5):
        u, v = px(x, y)
        rr = r * scale
        if rr < 2 or not visible(u, v, rr):
            return
        a0 = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
        a1 = a0 + duty * 2 * np.pi / n
        u0, v0 = (u + rr * np.cos(a0)).tolist(), (v + rr * np.sin(a0)).tolist()
        u1, v1 = (u + rr * np.cos(a1)).tolist(), (v + rr * np.sin(a1)).tolist()
        for k in range(n):
            d.line([(u0[k], v0[k]), (u1[k], v1[k])], fill=colour, width=s)

    # obstacles and their ranges
    for k in range(len(obs)):
        for m, (r, _) in enumerate(ranges):
            if m == 0:  # long dashes: the first range (delta_ik); dots: the others (r_obs)
                dashed(obs[k, 0], obs[k, 1], r, (150, 150, 150), 36, 0.5)
            else:
                dashed(obs[k, 0], obs[k, 1], r, (50, 50, 50), 110, 0.35)
        circle(obs[k, 0], obs[k, 1], obs_r[k], fill=(105, 105, 105))
    rgb = [_rgb(c) for c in cols]
    # trails
    if trails is not None:
        tr = np.asarray(trails, dtype=float)
        for r in range(n_r):
            seg = tr[:, r]
            seg = seg[np.all(np.isfinite(seg), axis=1)]
            if len(seg) > 1:
                u = w_px / 2 + (seg[:, 0] - cx) * scale
                v = h_px / 2 - (seg[:, 1] - cy) * scale
                faded = tuple(int(255 - 0.55 * (255 - c)) for c in rgb[r])
                d.line(list(zip(u.tolist(), v.tolist(), strict=True)), fill=faded, width=s)
    # sensing circles
    if sensing_range is not None and math.isfinite(sensing_range):
        for r in range(min(n_pursuers, n_r)):
            if np.all(np.isfinite(pos[r])):
                faded = tuple(int(255 - 0.45 * (255 - c)) for c in rgb[r])
                circle(pos[r, 0], pos[r, 1], sensing_range, outline=faded, width=s)
    # robots: disc of the body radius (at least 3 px) and a heading tick
    for r in range(n_r):
        if not np.all(np.isfinite(pos[r])):
            continue
        u, v = px(pos[r, 0], pos[r, 1])
        rr = max(rad[r] * scale, 3.0 * s)
        if r >= n_pursuers:  # evaders: a square-ish diamond outline makes them stand out
            d.regular_polygon((u, v, rr * 1.6), 4, rotation=45, fill=rgb[r], outline=(0, 0, 0))
        else:
            d.ellipse([u - rr, v - rr, u + rr, v + rr], fill=rgb[r])
        hx, hy = u + 2.6 * rr * math.cos(th[r]), v - 2.6 * rr * math.sin(th[r])
        d.line([(u, v), (hx, hy)], fill=rgb[r], width=max(s, int(rr / 2)))
    # scale bar, bottom right
    bar = nice_step(2 * hw, 4)
    bl = bar * scale
    bx, by = w_px - 12 * s - bl, h_px - 40 * s
    d.line([(bx, by), (bx + bl, by)], fill=(0, 0, 0), width=2 * s)
    texts.append(((bx, by + 2 * s), f"{bar:g} m", (0, 0, 0)))
    if s > 1:
        img = img.reduce(s)
    # text last, at the final size (FreeType anti-aliases it): grid labels, scale, clock
    d = ImageDraw.Draw(img)
    font1 = _font(10)
    for (u, v), txt, colour in texts:
        d.text((u / s, v / s), txt, fill=colour, font=font1)
    if time is not None:
        txt = f"t = {time:7.1f} s"
        big = _font(13)
        tw = d.textlength(txt, font=big)
        w1 = w_px // s
        d.rectangle([w1 - tw - 12, 4, w1 - 4, 22], fill=(255, 255, 255))
        d.text((w1 - tw - 8, 5), txt, fill=(0, 0, 0), font=big)
    if legend:
        # (swatch kind, one colour or several for "multi", label)
        entries: list[tuple[str, tuple[int, int, int] | tuple[tuple[int, int, int], ...], str]] = []
        if n_pursuers:
            label_p = f"pursuers 0-{n_pursuers - 1}" if n_pursuers > 1 else "pursuer 0"
            shades = tuple(dict.fromkeys(rgb[:n_pursuers]))[:3]
            if len(shades) > 1:  # coloured by index: the swatch shows the first colours
                entries.append(("multi", shades, label_p + " (colour by index)"))
            else:
                entries.append(("disc", rgb[0], label_p))
        for e in range(min(n_e, 3)):
            entries.append(("diamond", rgb[n_pursuers + e], f"{evader_label} {e}"))
        if n_e > 3:
            entries.append(("diamond", rgb[n_pursuers + 3], f"... {n_e} {evader_label}s"))
        if len(obs):
            entries.append(("obstacle", (105, 105, 105), f"obstacle (r = {obs_r[0]:g} m)"))
        for m, (_, text) in enumerate(ranges):
            entries.append(
                ("dash" if m == 0 else "dots", (150, 150, 150) if m == 0 else (50, 50, 50), text)
            )
        if sensing_range is not None and math.isfinite(sensing_range) and n_pursuers:
            entries.append(("ring", (120, 120, 120), f"sensing {sensing_range:g} m"))
        if entries:
            img.paste(_legend(tuple(entries)), (4, 4))
    return np.asarray(img)


@lru_cache(maxsize=32)
def _legend(entries: tuple):
    """The legend box (an image, cached: the same legend is pasted on every frame)."""
    from PIL import Image, ImageDraw

    font = _font(10)
    probe = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    lh = 13
    box_w = int(30 + max(probe.textlength(e[2], font=font) for e in entries))
    img = Image.new("RGB", (box_w + 1, 5 + lh * len(entries)), (255, 255, 255))
    d = ImageDraw.Draw(img)
    d.rectangle([0, 0, box_w, 4 + lh * len(entries)], outline=(200, 200, 200))
    for n, (kind, col, text) in enumerate(entries):
        yy = 2 + n * lh + lh / 2
        xx = 10
        if kind in ("disc", "obstacle"):
            d.ellipse([xx - 4, yy - 4, xx + 4, yy + 4], fill=col)
        elif kind == "multi":
            for m, c in enumerate(col):
                cx_ = xx - 5 + 5 * m
                d.ellipse([cx_ - 2.5, yy - 2.5, cx_ + 2.5, yy + 2.5], fill=c)
        elif kind == "diamond":
            d.regular_polygon((xx, yy, 5), 4, rotation=45, fill=col, outline=(0, 0, 0))
        elif kind == "ring":
            d.ellipse([xx - 5, yy - 5, xx + 5, yy + 5], outline=col, width=1)
        elif kind == "dots":
            for x0 in range(-6, 8, 3):
                d.line([(xx + x0, yy), (xx + x0 + 1, yy)], fill=col, width=1)
        else:
            d.line([(xx - 6, yy), (xx - 1, yy)], fill=col, width=1)
            d.line([(xx + 2, yy), (xx + 7, yy)], fill=col, width=1)
        d.text((xx + 10, yy - 6), text, fill=(0, 0, 0), font=font)
    return img
