"""Interactive replay of a game: one self-contained, offline HTML file.

:func:`write_replay` turns a ``trajectory.nc`` (``mesc run``) into ``replay.html``: plain
JavaScript on a canvas, the data embedded as JSON (decimated to at most ``max_frames``
frames), no server and no network.  The page plays, pauses and scrubs the game, shows a
robot's index and distances when the mouse is over it, toggles the pursuers' sensing
circles, the obstacles' safe distance and detection range and the trails, and draws the
distance curves with a cursor synced to the time (click a curve to jump there).

For tests and scripts the page exposes ``window.mescReplay``: ``n`` (frames), ``times``,
``index`` (sample index of each frame in the trajectory file), ``seek(k)``,
``positionsAt(k)`` (data), ``drawn()`` (the positions of the last drawing, in metres and in
canvas pixels), ``play()``, ``pause()``.

    mesc run C1 --out c1 --html      # c1/replay.html
    mesc replay c1                   # the same from an existing run folder
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ._output import REPLAY_TAG, is_replay, write_atomic
from .errors import OutputError

#: Default cap on frames embedded in a page.
MAX_FRAMES = 4000
#: Cap on numbers embedded per coordinate (frames x robots), which bounds the file size.
MAX_VALUES = 500_000


def _params(ds) -> dict:
    """Radii and ranges of the game, from the scenario stored in the trajectory file."""
    out = {
        "body": 0.3,
        "d_range": None,
        "r_obs": None,
        "delta_ik": None,
        "delta_it": None,
        "delta_ij": None,
        "name": "game",
    }
    text = ds.attrs.get("scenario_toml")
    if not text:
        return out
    from .scenario_file import loads

    sc = loads(text)
    esc = sc.controller
    out.update(
        body=float(sc.robot.body_radius),
        # an unbounded range (inf: every robot or obstacle seen) has no circle to draw
        d_range=_finite(esc.d_range) if esc.kind != "standard" else None,
        r_obs=_finite(esc.r_obs),
        delta_ik=float(esc.delta_ik),
        delta_it=float(esc.delta_it),
        delta_ij=float(esc.delta_ij),
        name=sc.name,
        autopilot=sc.kind == "autopilot",
    )
    return out


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _curves(pos: np.ndarray, n_p: int, target, obs, obs_r) -> dict:
    """Distance curves per frame: lines up to 6, else min / median / max over pursuers."""
    from .plotting import HANDFUL, _nearest_fellow

    n_f, n_r = pos.shape[:2]
    n_e = n_r - n_p
    out = {}

    def pack(vals, labels, what):
        if vals.shape[1] <= HANDFUL:
            return {"lines": [_r(vals[:, c]) for c in range(vals.shape[1])], "labels": labels}
        with np.errstate(all="ignore"):
            q = np.nanpercentile(vals, [0, 50, 100], axis=1)
        return {"band": [_r(q[0]), _r(q[1]), _r(q[2])], "what": what}

    if n_p > 1:
        if n_p <= 4:  # all pairs: at most 6
            pairs = [(i, j) for i in range(n_p) for j in range(i + 1, n_p)]
            vals = np.stack([np.linalg.norm(pos[:, i] - pos[:, j], axis=1) for i, j in pairs], 1)
            out["pursuer_pursuer"] = pack(vals, [f"pursuers {i}-{j}" for i, j in pairs], "")
        else:
            out["pursuer_pursuer"] = pack(
                _nearest_fellow(pos[:, :n_p]), [], "each pursuer to its nearest fellow"
            )
    if n_p and n_e:
        pe = np.linalg.norm(pos[:, :n_p, None] - pos[:, None, n_p:], axis=-1)
        if n_e == 1:
            vals = pe[:, :, 0]
        elif target is not None:
            vals = np.take_along_axis(pe, np.clip(target, 0, n_e - 1)[:, :, None], axis=2)[..., 0]
        else:
            vals = pe.min(axis=2)
        out["pursuer_evader"] = pack(
            vals, [f"pursuer {i}" for i in range(n_p)], "each pursuer to its evader"
        )
    if n_p and obs is not None and obs.shape[1]:
        d = np.linalg.norm(pos[:, :n_p, None] - obs[:, None], axis=-1)
        out["nearest_obstacle"] = pack(
            d.min(axis=2),
            [f"pursuer {i}" for i in range(n_p)],
            "each pursuer to its nearest obstacle",
        )
    return out


def _r(a, nd: int = 4) -> list:
    """Rounded list with None for non-finite values (JSON has no NaN)."""
    a = np.round(np.asarray(a, dtype=float), nd)
    return [None if not math.isfinite(v) else v for v in a.tolist()]


def replay_data(ds, max_frames: int = MAX_FRAMES) -> dict:
    """The data a replay page embeds, from a trajectory dataset (see :func:`write_replay`)."""
    from .envs.render import robot_colors
    from .errors import ParameterError
    from .plotting import _windows

    t = np.asarray(ds["time"].values, dtype=float)
    if t.size == 0:
        raise ParameterError("the trajectory has no samples to replay")
    names = [str(n) for n in ds["robot"].values]
    roles = [str(r) for r in ds["role"].values]
    n_p = roles.count("pursuer")
    n_r = len(names)
    cap = max(2, min(int(max_frames), MAX_VALUES // max(1, n_r)))
    step = max(1, math.ceil(t.size / cap))
    index = np.arange(0, t.size, step)
    if index[-1] != t.size - 1:
        index = np.append(index, t.size - 1)
    x = ds["x"].values[index]
    y = ds["y"].values[index]
    th = ds["theta"].values[index]
    pos = np.stack([x, y], axis=-1)
    target = ds["target"].values[index][:, :n_p] if "target" in ds else None
    obs = obs_r = None
    if "obstacle_x" in ds:
        obs = np.stack([ds["obstacle_x"].values[index], ds["obstacle_y"].values[index]], -1)
        obs_r = ds["obstacle_radius"].values
    par = _params(ds)
    # experiment A's robot is no evader: trajectory.nc names it "robot" (Scenario.robot_names);
    # files written before that called it "evader 0"
    if par.get("autopilot") and n_r == 1:
        names, roles = ["robot"], ["robot"]
    n_e = n_r - n_p
    group = target[-1] if (target is not None and n_e > 1) else None
    colors = robot_colors(n_p, n_e, group)
    dt_f = float(t[index[1]] - t[index[0]]) if index.size > 1 else 1.0
    smooth = max(1, int(round(5.0 / dt_f)))
    win = _windows(pos, np.arange(len(index)), smooth, 8.0, 4.0)
    from .envs.render import auto_window

    pts = pos.reshape(-1, 2)
    world = auto_window(pts, 8.0, 6.0)
    data = {
        "title": par["name"],
        "t": _r(t[index], 4),
        "index": index.tolist(),
        "names": names,
        "roles": roles,
        "n_p": n_p,
        "colors": colors,
        "x": [_r(row) for row in x],
        "y": [_r(row) for row in y],
        "theta": [_r(row, 3) for row in th],
        "target": None if target is None else target.astype(int).tolist(),
        "win": [_r(w, 3) for w in win],
        "world": _r(world, 3),
        "params": par,
        "curves": _curves(pos, n_p, target, obs, obs_r),
    }
    if obs is not None:
        moving = bool(np.any(np.abs(obs - obs[:1]) > 1e-9))
        data["obstacles"] = {
            "r": _r(obs_r),
            "moving": moving,
            "x": [_r(row) for row in (obs[..., 0] if moving else obs[:1, :, 0])],
            "y": [_r(row) for row in (obs[..., 1] if moving else obs[:1, :, 1])],
        }
    return data


def write_replay(source, path: str | Path | None = None, *, max_frames: int = MAX_FRAMES) -> Path:
    """Write the interactive replay of a trajectory as one self-contained HTML file.

    Parameters
    ----------
    source : str, Path or xarray.Dataset
        A ``trajectory.nc``, a ``mesc run`` folder holding one, or the dataset itself.
    path : str or Path, optional
        Output file; default ``replay.html`` beside the trajectory file.
    max_frames : int
        At most this many frames are embedded (evenly decimated; the last sample is kept).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from .trajectory import trajectory_source

    ds, out, read = trajectory_source(source, "replay.html", path)
    _check_html_out(out, read)
    data = replay_data(ds, max_frames=max_frames)
    blob = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    html = (
        _PAGE.replace("__TAG__", REPLAY_TAG)
        .replace("__TITLE__", _esc(f"mesc replay: {data['title']}"))
        .replace("__DATA__", blob)
    )
    try:
        write_atomic(out, html.encode("utf-8"))
    except OSError as exc:
        raise OutputError(f"{str(out)!r}: cannot write the replay ({exc.strerror})") from None
    return out


def _check_html_out(path: Path, source: Path | None) -> None:
    """Refuse an output that is a folder, the trajectory read, or an existing file that
    ``mesc replay`` did not write (a user's file is never replaced)."""
    from ._output import check_file_out

    check_file_out(path, "HTML", is_replay, "is not a replay mesc wrote; choose a new file",
                   source, "replayed")  # fmt: skip


def _esc(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


_PAGE = r"""__TAG__
<html lang="en"><head><meta charset="utf-8">
<title>__TITLE__</title>
<style>
body{font-family:system-ui,sans-serif;margin:10px;color:#222;background:#fafafa}
#top{display:flex;gap:14px;align-items:flex-start}
#world{background:#fff;border:1px solid #ccc}
#side{width:460px;font-size:13px}
#side label{display:block;margin:3px 0}
#bar{display:flex;gap:8px;align-items:center;margin:6px 0;font-size:13px}
#scrub{flex:1;min-width:300px}
#tip{position:absolute;pointer-events:none;background:rgba(255,255,255,.95);border:1px solid #999;
padding:4px 6px;font-size:12px;display:none;white-space:pre}
canvas.chart{background:#fff;border:1px solid #ccc;display:block;margin-top:4px;cursor:crosshair}
#legend span{display:inline-block;margin-right:10px}
.sw{display:inline-block;width:10px;height:10px;border-radius:5px;margin-right:3px;vertical-align:middle}
</style></head><body>
<h3 id="title" style="margin:4px 0"></h3>
<div id="bar"><button id="play">play</button><input id="scrub" type="range" min="0" value="0" step="1">
<span id="clock"></span><label>speed <select id="speed"><option>0.5</option><option selected>1</option>
<option>2</option><option>5</option><option>10</option><option>25</option></select> x</label></div>
<div id="top"><canvas id="world" width="600" height="600"></canvas>
<div id="side"><b>show</b>
<label><input type="checkbox" id="sensing" checked> sensing circles (d_range)</label>
<label><input type="checkbox" id="safety" checked> obstacle safe distance / detection range</label>
<label><input type="checkbox" id="trails" checked> trails (20 s)</label>
<label>view <select id="view"><option value="team">team (every robot in view)</option>
<option value="world">whole game</option></select></label>
<div id="legend" style="margin-top:8px"></div>
<p style="color:#666">Hover a robot for its index and distances (centre to centre).
Click or drag a curve to jump to a time; space plays / pauses, arrows step.</p>
<div id="charts"></div></div></div>
<div id="tip"></div>
<script id="mesc-data" type="application/json">__DATA__</script>
<script>
"use strict";
(function(){
const D = JSON.parse(document.getElementById("mesc-data").textContent);
const N = D.t.length, R = D.names.length, NP = D.n_p, P = D.params;
const cv = document.getElementById("world"), ctx = cv.getContext("2d");
const scrub = document.getElementById("scrub"), clock = document.getElementById("clock");
const tip = document.getElementById("tip");
document.getElementById("title").textContent = "mesc replay: " + D.title + "  (" + NP +
  " pursuer(s), " + (R - NP) + " evader(s), " + D.t[N-1] + " s)";
scrub.max = N - 1;
let k = 0, playing = false, last = null, acc = 0, lastDrawn = null;
const dtF = N > 1 ? (D.t[N-1] - D.t[0]) / (N - 1) : 1;
const opt = id => document.getElementById(id);
function obsAt(kk){
  if (!D.obstacles) return [];
  const o = D.obstacles, j = o.moving ? kk : 0, out = [];
  for (let m = 0; m < o.r.length; m++) out.push([o.x[j][m], o.y[j][m], o.r[m]]);
  return out;
}
function positionsAt(kk){
  const out = [];
  for (let r = 0; r < R; r++) out.push([D.x[kk][r], D.y[kk][r]]);
  return out;
}
function view(kk){
  const w = opt("view").value === "world" ? D.world : D.win[kk];
  const s = Math.min(cv.width, cv.height) / (2 * w[2]);
  return {cx: w[0], cy: w[1], s: s,
    u: x => cv.width / 2 + (x - w[0]) * s, v: y => cv.height / 2 - (y - w[1]) * s};
}
function circle(V, x, y, r, stroke, fill, dash){
  ctx.beginPath(); ctx.arc(V.u(x), V.v(y), Math.max(r * V.s, 0.5), 0, 2 * Math.PI);
  if (dash) ctx.setLineDash(dash); else ctx.setLineDash([]);
  if (fill){ ctx.fillStyle = fill; ctx.fill(); }
  if (stroke){ ctx.strokeStyle = stroke; ctx.stroke(); }
  ctx.setLineDash([]);
}
function niceStep(span){
  const raw = span / 5, mag = Math.pow(10, Math.floor(Math.log10(raw)));
  for (const m of [1, 2, 5, 10]) if (raw <= m * mag) return m * mag;
  return 10 * mag;
}
function draw(){
  const V = view(k);
  ctx.clearRect(0, 0, cv.width, cv.height);
  ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, cv.width, cv.height);
  const half = cv.width / 2 / V.s, st = niceStep(2 * half);
  ctx.strokeStyle = "#eee"; ctx.fillStyle = "#999"; ctx.font = "10px sans-serif"; ctx.lineWidth = 1;
  for (let gx = Math.ceil((V.cx - half) / st) * st; gx < V.cx + half; gx += st){
    ctx.beginPath(); ctx.moveTo(V.u(gx), 0); ctx.lineTo(V.u(gx), cv.height); ctx.stroke();
    ctx.fillText(+gx.toFixed(6), V.u(gx) + 2, cv.height - 3);
  }
  for (let gy = Math.ceil((V.cy - half) / st) * st; gy < V.cy + half; gy += st){
    ctx.beginPath(); ctx.moveTo(0, V.v(gy)); ctx.lineTo(cv.width, V.v(gy)); ctx.stroke();
    ctx.fillText(+gy.toFixed(6), 2, V.v(gy) - 2);
  }
  for (const [ox, oy, orad] of obsAt(k)){
    if (opt("safety").checked){
      if (P.delta_ik) circle(V, ox, oy, P.delta_ik, "#999", null, [6, 4]);
      if (P.r_obs) circle(V, ox, oy, P.r_obs, "#333", null, [1, 3]);
    }
    circle(V, ox, oy, orad, null, "#666");
  }
  if (opt("trails").checked){
    const k0 = Math.max(0, k - Math.round(20 / dtF)), stp = Math.max(1, Math.floor((k - k0) / 80));
    for (let r = 0; r < R; r++){
      ctx.beginPath(); ctx.strokeStyle = D.colors[r]; ctx.globalAlpha = 0.45; ctx.lineWidth = 1.2;
      let first = true;
      for (let j = k0; j <= k; j += stp){
        const x = D.x[j][r], y = D.y[j][r];
        if (x === null || y === null) continue;
        if (first){ ctx.moveTo(V.u(x), V.v(y)); first = false; } else ctx.lineTo(V.u(x), V.v(y));
      }
      ctx.lineTo(V.u(D.x[k][r]), V.v(D.y[k][r])); ctx.stroke(); ctx.globalAlpha = 1;
    }
  }
  const world = [], pix = [];
  for (let r = 0; r < R; r++){
    const x = D.x[k][r], y = D.y[k][r], th = D.theta[k][r];
    if (x === null || y === null){ world.push(null); pix.push(null); continue; }
    const u = V.u(x), v = V.v(y), rr = Math.max(P.body * V.s, 4);
    if (r < NP && P.d_range && opt("sensing").checked){
      ctx.globalAlpha = 0.5; circle(V, x, y, P.d_range, D.colors[r], null, null); ctx.globalAlpha = 1;
    }
    ctx.fillStyle = D.colors[r]; ctx.strokeStyle = D.colors[r]; ctx.lineWidth = 2;
    ctx.beginPath();
    if (r < NP) ctx.arc(u, v, rr, 0, 2 * Math.PI);
    else { ctx.moveTo(u, v - 1.6*rr); ctx.lineTo(u + 1.6*rr, v); ctx.lineTo(u, v + 1.6*rr); ctx.lineTo(u - 1.6*rr, v); ctx.closePath(); }
    ctx.fill();
    ctx.beginPath(); ctx.moveTo(u, v); ctx.lineTo(u + 2.6 * rr * Math.cos(th), v - 2.6 * rr * Math.sin(th)); ctx.stroke();
    world.push([x, y]); pix.push([u, v]);
  }
  // scale bar and clock
  const bar = niceStep(2 * half * 0.8), bl = bar * V.s;
  ctx.strokeStyle = "#000"; ctx.lineWidth = 2; ctx.beginPath();
  ctx.moveTo(cv.width - 14 - bl, cv.height - 28); ctx.lineTo(cv.width - 14, cv.height - 28); ctx.stroke();
  ctx.fillStyle = "#000"; ctx.font = "11px sans-serif"; ctx.fillText(bar + " m", cv.width - 14 - bl, cv.height - 16);
  ctx.font = "15px monospace"; ctx.fillText("t = " + D.t[k].toFixed(2) + " s", cv.width - 160, 20);
  lastDrawn = {k: k, t: D.t[k], world: world, pixels: pix, scale: V.s};
  scrub.value = k; clock.textContent = "t = " + D.t[k].toFixed(2) + " s  (frame " + k + "/" + (N - 1) + ")";
  for (const c of charts) c.draw();
}
// ---- distance charts
const charts = [];
const titles = {pursuer_pursuer: "pursuer-pursuer distance (m)", pursuer_evader: "pursuer-evader distance (m)",
  nearest_obstacle: "distance to the nearest obstacle (m)"};
const refs = {pursuer_pursuer: [[P.delta_ij, "#000", "desired"], [2 * P.body, "#d00", "contact"]],
  pursuer_evader: [[P.delta_it, "#000", "desired"], [2 * P.body, "#d00", "contact"]],
  nearest_obstacle: [[P.delta_ik, "#777", "safe"], [P.r_obs, "#333", "detect"], [1 + P.body, "#d00", "contact"]]};
function makeChart(key, c){
  const el = document.createElement("canvas"); el.className = "chart"; el.width = 450; el.height = 150;
  el.id = "chart-" + key; document.getElementById("charts").appendChild(el);
  const g = el.getContext("2d"), series = c.lines || c.band;
  let ymax = 0;
  for (const s of series) for (const v of s) if (v !== null && v > ymax) ymax = v;
  for (const rf of refs[key]) if (rf[0] && rf[0] > ymax) ymax = rf[0];
  ymax = ymax * 1.05 || 1;
  const L = 34, B = 18, W = el.width - L - 6, H = el.height - B - 16;
  const X = j => L + W * (D.t[j] - D.t[0]) / Math.max(D.t[N-1] - D.t[0], 1e-9), Y = v => 16 + H * (1 - v / ymax);
  function path(s, col, w){
    g.beginPath(); g.strokeStyle = col; g.lineWidth = w; let first = true;
    const stp = Math.max(1, Math.floor(N / W));
    for (let j = 0; j < N; j += stp){ if (s[j] === null) continue;
      if (first){ g.moveTo(X(j), Y(s[j])); first = false; } else g.lineTo(X(j), Y(s[j])); }
    g.stroke();
  }
  const ch = {draw(){
    g.clearRect(0, 0, el.width, el.height); g.fillStyle = "#fff"; g.fillRect(0, 0, el.width, el.height);
    g.fillStyle = "#333"; g.font = "11px sans-serif"; g.fillText(titles[key] + (c.what ? " - band over " + c.what : ""), L, 11);
    g.strokeStyle = "#ccc"; g.strokeRect(L, 16, W, H);
    g.fillStyle = "#777"; g.font = "9px sans-serif";
    g.fillText(ymax.toFixed(1), 2, 22); g.fillText("0", 20, 16 + H); g.fillText(D.t[N-1] + " s", L + W - 40, el.height - 4);
    for (const rf of refs[key]) if (rf[0]){ g.setLineDash([4, 3]); g.beginPath(); g.strokeStyle = rf[1]; g.lineWidth = 1;
      g.moveTo(L, Y(rf[0])); g.lineTo(L + W, Y(rf[0])); g.stroke(); g.setLineDash([]); }
    const col = n => key === "pursuer_pursuer" ? ["#1f77b4","#ff7f0e","#2ca02c","#d62728","#9467bd","#8c564b"][n % 6] : D.colors[n];
    if (c.lines){ c.lines.forEach((s, n) => path(s, col(n), 1.2));
      g.font = "9px sans-serif"; let xl = L + 60;
      c.labels.forEach((lab, n) => { g.fillStyle = col(n); g.fillText(lab, xl, el.height - 4); xl += g.measureText(lab).width + 8; }); }
    else { path(c.band[0], "#1f3f8f", 1); path(c.band[1], "#1f77b4", 1.5); path(c.band[2], "#9ec5e8", 1); }
    g.strokeStyle = "#000"; g.lineWidth = 1; g.beginPath(); g.moveTo(X(k), 16); g.lineTo(X(k), 16 + H); g.stroke();
  }};
  let down = false;
  const seekX = ev => { const bx = el.getBoundingClientRect(); const f = (ev.clientX - bx.left - L) / W;
    seek(Math.round(Math.min(1, Math.max(0, f)) * (N - 1))); };
  el.addEventListener("mousedown", ev => { down = true; seekX(ev); });
  el.addEventListener("mousemove", ev => { if (down) seekX(ev); });
  window.addEventListener("mouseup", () => { down = false; });
  charts.push(ch);
}
for (const key of ["pursuer_pursuer", "pursuer_evader", "nearest_obstacle"]) if (D.curves[key]) makeChart(key, D.curves[key]);
// ---- legend
const lg = document.getElementById("legend");
const sw = (c, t) => '<span><i class="sw" style="background:' + c + '"></i>' + t + "</span>";
let html = "";
if (NP > 6) html += sw(D.colors[0], "pursuers 0-" + (NP - 1));
else for (let r = 0; r < NP; r++) html += sw(D.colors[r], D.names[r]);
for (let r = NP; r < Math.min(R, NP + 6); r++) html += sw(D.colors[r], D.names[r] + " (diamond)");
if (R > NP + 6) html += "<span>... " + (R - NP) + " evaders</span>";
if (D.obstacles) html += '<br><span><i class="sw" style="background:#666"></i>obstacle</span>' +
  '<span style="color:#999">- - safe distance ' + P.delta_ik + ' m</span>' +
  (P.r_obs ? '<span style="color:#333">··· detection ' + P.r_obs + " m</span>" : "");
if (P.d_range && NP) html += "<br><span>thin circle: sensing range " + P.d_range + " m</span>";
lg.innerHTML = html;
// ---- hover
function dist(a, b){ return Math.hypot(a[0] - b[0], a[1] - b[1]); }
cv.addEventListener("mousemove", ev => {
  if (!lastDrawn) return;
  const bx = cv.getBoundingClientRect(), mu = (ev.clientX - bx.left) * cv.width / bx.width, mv = (ev.clientY - bx.top) * cv.height / bx.height;
  let best = -1, bd = 12;
  lastDrawn.pixels.forEach((p, r) => { if (p){ const d = Math.hypot(p[0] - mu, p[1] - mv); if (d < bd){ bd = d; best = r; } } });
  if (best < 0){ tip.style.display = "none"; return; }
  const pos = positionsAt(k), me = pos[best];
  let lines = [D.names[best] + " (index " + best + ", " + D.roles[best] + ")", "x = " + me[0].toFixed(2) + " m, y = " + me[1].toFixed(2) + " m"];
  let np = Infinity, who = -1;
  for (let j = 0; j < NP; j++) if (j !== best && pos[j][0] !== null){ const d = dist(me, pos[j]); if (d < np){ np = d; who = j; } }
  if (who >= 0) lines.push("nearest pursuer: " + D.names[who] + " at " + np.toFixed(2) + " m");
  if (best < NP && R > NP){
    const e = D.target ? D.target[k][best] : 0, ev2 = pos[NP + Math.max(0, e)];
    lines.push("to " + D.names[NP + Math.max(0, e)] + ": " + dist(me, ev2).toFixed(2) + " m");
  }
  const ob = obsAt(k);
  if (ob.length){ let m = Infinity; for (const o of ob) m = Math.min(m, dist(me, o)); lines.push("nearest obstacle centre: " + m.toFixed(2) + " m"); }
  tip.textContent = lines.join("\n"); tip.style.display = "block";
  tip.style.left = (ev.pageX + 14) + "px"; tip.style.top = (ev.pageY + 10) + "px";
});
cv.addEventListener("mouseleave", () => { tip.style.display = "none"; });
// ---- playback
function seek(kk){ k = Math.max(0, Math.min(N - 1, kk | 0)); draw(); }
function tick(ts){
  if (!playing){ last = null; return; }
  if (last !== null){ acc += (ts - last) / 1000 * parseFloat(opt("speed").value) / dtF;
    if (acc >= 1){ const n = Math.floor(acc); acc -= n; if (k + n >= N - 1){ seek(N - 1); pause(); return; } seek(k + n); } }
  last = ts; requestAnimationFrame(tick);
}
function play(){ if (k >= N - 1) k = 0; playing = true; opt("play").textContent = "pause"; requestAnimationFrame(tick); }
function pause(){ playing = false; opt("play").textContent = "play"; }
opt("play").addEventListener("click", () => playing ? pause() : play());
scrub.addEventListener("input", () => seek(+scrub.value));
for (const id of ["sensing", "safety", "trails", "view"]) opt(id).addEventListener("change", draw);
document.addEventListener("keydown", ev => {
  if (ev.key === " "){ ev.preventDefault(); playing ? pause() : play(); }
  else if (ev.key === "ArrowRight") seek(k + 1); else if (ev.key === "ArrowLeft") seek(k - 1);
});
window.mescReplay = {n: N, times: D.t, index: D.index, names: D.names, seek: seek, play: play, pause: pause,
  positionsAt: positionsAt, drawn: () => lastDrawn, frame: () => k, playing: () => playing};
draw();
})();
</script></body></html>
"""
