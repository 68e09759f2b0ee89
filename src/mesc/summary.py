"""`mesc summarize`: success rates with confidence intervals, distance quantiles, figures."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

RATES = ("collision_free", "encircled", "success", "diverged")
DISTANCES = (
    "min_pursuer_pursuer_m",
    "min_pursuer_evader_m",
    "min_pursuer_obstacle_m",
    "time_to_encircle_s",
)
QUANTILES = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % by default)."""
    if n == 0:
        return math.nan, math.nan
    p = successes / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def summarize_table(df, group_by: list[str] | None = None) -> list[dict]:
    """One summary per group (all rows when there is no group key).

    Each summary: ``games``, per rate ``{"rate", "ci95": [lo, hi], "count"}``, per distance
    the quantiles ``QUANTILES`` over the games where it is defined, and the group's values.
    """
    groups = [((), df)] if not group_by else list(df.groupby(group_by, sort=True))
    out = []
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        s: dict = {
            "group": dict(
                zip(
                    group_by or [],
                    [k.item() if hasattr(k, "item") else k for k in key],
                    strict=True,
                )
            ),
            "games": int(len(g)),
        }
        for r in RATES:
            if r in g:
                k = int(g[r].sum())
                lo, hi = wilson_interval(k, len(g))
                s[r] = {"rate": k / len(g) if len(g) else math.nan, "ci95": [lo, hi], "count": k}
        for d in DISTANCES:
            if d in g:
                vals = g[d].to_numpy(dtype=float)
                vals = vals[np.isfinite(vals)]
                s[d] = {
                    f"q{int(q * 100):02d}": (float(np.quantile(vals, q)) if vals.size else None)
                    for q in QUANTILES
                }
                s[d]["n"] = int(vals.size)
        out.append(s)
    return out


def format_summary(summaries: list[dict]) -> str:
    """Plain-text tables of :func:`summarize_table` output."""
    lines = []
    for s in summaries:
        head = ", ".join(f"{k} = {v}" for k, v in s["group"].items()) or "all games"
        lines.append(f"## {head}  ({s['games']} games)")
        lines.append("| rate | value | 95 % CI |")
        lines.append("|---|---|---|")
        for r in RATES:
            if r in s:
                lo, hi = s[r]["ci95"]
                lines.append(
                    f"| {r} | {100 * s[r]['rate']:.1f} % ({s[r]['count']}) | {100 * lo:.1f} - {100 * hi:.1f} % |"
                )
        lines.append("")
        lines.append("| quantity | min | 5 % | 25 % | median | 75 % | 95 % | max | n |")
        lines.append("|---|---|---|---|---|---|---|---|---|")
        for d in DISTANCES:
            if d in s:
                q = s[d]
                cells = " | ".join(
                    "–" if q[f"q{int(x * 100):02d}"] is None else f"{q[f'q{int(x * 100):02d}']:.3f}"
                    for x in QUANTILES
                )
                lines.append(f"| {d} | {cells} | {q['n']} |")
        lines.append("")
    return "\n".join(lines)


def summary_figures(
    df, group_by: list[str] | None, folder: Path, note: str | None = None
) -> list[str]:
    """Histogram and ECDF of the minimum distances (one curve per group); PNG names.

    ``note`` (e.g. ``"incomplete: 400 of 1000 games"``) is written as the figures' title.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    names = []
    groups = (
        [("all", df)]
        if not group_by
        else [
            (
                ", ".join(
                    f"{k}={v}"
                    for k, v in zip(
                        group_by, key if isinstance(key, tuple) else (key,), strict=True
                    )
                ),
                g,
            )
            for key, g in df.groupby(group_by, sort=True)
        ]
    )
    for d in DISTANCES[:3]:
        if d not in df or not np.isfinite(df[d].to_numpy(dtype=float)).any():
            continue
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
        for label, g in groups:
            vals = np.sort(g[d].to_numpy(dtype=float))
            vals = vals[np.isfinite(vals)]
            if not vals.size:
                continue
            ax1.hist(vals, bins=40, alpha=0.5, label=label)
            ax2.step(vals, np.arange(1, vals.size + 1) / vals.size, where="post", label=label)
        for ax in (ax1, ax2):
            ax.set_xlabel(d.replace("_m", " (m)").replace("_", " "))
            ax.grid(True, alpha=0.3)
        ax1.set_ylabel("games")
        ax2.set_ylabel("fraction of games")
        ax1.set_title("histogram")
        ax2.set_title("ECDF")
        if len(groups) > 1:
            ax2.legend(fontsize=7)
        if note:
            fig.suptitle(note.split(" (")[0], color="firebrick")
        fig.tight_layout()
        name = f"{d}.png"
        fig.savefig(folder / name, dpi=100)
        plt.close(fig)
        names.append(name)
    return names


def _rate(successes: int, n: int) -> dict:
    """A proportion with its 95 % Wilson score interval (scipy's ``binomtest``)."""
    from scipy.stats import binomtest

    if n == 0:
        return {"rate": math.nan, "ci95": [math.nan, math.nan], "count": 0}
    ci = binomtest(int(successes), int(n)).proportion_ci(confidence_level=0.95, method="wilson")
    return {"rate": successes / n, "ci95": [float(ci.low), float(ci.high)], "count": int(successes)}


def robustness_curves(df, grid: dict, kind: str) -> list[dict]:
    """The robustness curves of a grid sweep: for every numeric grid axis, one series per
    controller kind (``controller.kind`` a grid axis, else ``kind``) and per combination of
    the other axes, each a list of points along the axis: games, the collision-free and
    encirclement rates (95 % Wilson intervals) and the time to encirclement (quartiles over
    the games that encircle)."""
    from .sweep import column_name

    cols = {key: column_name(key) for key in grid}
    kcol = cols.get("controller.kind")
    out = []
    for key, values in grid.items():
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            continue
        col = cols[key]
        others = [c for k, c in cols.items() if k != key and c != kcol]
        by = ([kcol] if kcol else []) + others
        groups = [((), df)] if not by else list(df.groupby(by, sort=True))
        for gkey, g in groups:
            gkey = gkey if isinstance(gkey, tuple) else (gkey,)
            fixed = dict(
                zip(by, [k.item() if hasattr(k, "item") else k for k in gkey], strict=True)
            )
            series = {
                "axis": key,
                "kind": fixed.pop(kcol) if kcol else kind,
                "fixed": fixed,
                "points": [],
            }
            for v in sorted(float(x) for x in values):
                pt = g[g[col].astype(float) == v]
                n = len(pt)
                t = pt["time_to_encircle_s"].to_numpy(dtype=float) if n else np.zeros(0)
                t = t[np.isfinite(t)]
                q = [float(np.quantile(t, x)) if t.size else None for x in (0.25, 0.5, 0.75)]
                series["points"].append(
                    {
                        "value": v,
                        "games": int(n),
                        "collision_free": _rate(int(pt["collision_free"].sum()), n),
                        "encircled": _rate(int(pt["encircled"].sum()), n),
                        "time_to_encircle_s": {"q25": q[0], "q50": q[1], "q75": q[2]},
                    }
                )
            out.append(series)
    return out


def format_robustness(curves: list[dict]) -> str:
    """Plain-text tables of :func:`robustness_curves`."""
    lines = []
    for c in curves:
        fixed = ", ".join(f"{k} = {v}" for k, v in c["fixed"].items())
        lines.append(
            f"## robustness: {c['kind']} against {c['axis']}" + (f" ({fixed})" if fixed else "")
        )
        lines.append(
            "| value | games | collision-free (95 % CI) | encircled (95 % CI) | time to encircle q25 / median / q75 (s) |"
        )
        lines.append("|---|---|---|---|---|")
        for p in c["points"]:
            cells = []
            for r in ("collision_free", "encircled"):
                lo, hi = p[r]["ci95"]
                cells.append(f"{100 * p[r]['rate']:.1f} % ({100 * lo:.1f} - {100 * hi:.1f})")
            t = p["time_to_encircle_s"]
            tt = " / ".join("–" if t[k] is None else f"{t[k]:.1f}" for k in ("q25", "q50", "q75"))
            lines.append(f"| {p['value']:g} | {p['games']} | {cells[0]} | {cells[1]} | {tt} |")
        lines.append("")
    return "\n".join(lines)


def robustness_figures(curves: list[dict], folder: Path, note: str | None = None) -> list[str]:
    """One figure per grid axis: collision-free rate, encirclement rate (Wilson intervals)
    and time to encirclement (median, quartile band) against the axis, a curve per
    controller kind (and combination of the other axes); PNG names."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    names = []
    for axis in dict.fromkeys(c["axis"] for c in curves):
        mine = [c for c in curves if c["axis"] == axis]
        values = sorted({p["value"] for c in mine for p in c["points"]})
        finite = all(math.isfinite(v) for v in values)
        pos = {v: (v if finite else i) for i, v in enumerate(values)}
        fig, axes = plt.subplots(1, 3, figsize=(14, 4))
        for c in mine:
            label = c["kind"] + "".join(f", {k}={v}" for k, v in c["fixed"].items())
            x = np.array([pos[p["value"]] for p in c["points"]], dtype=float)
            for ax, r in zip(axes[:2], ("collision_free", "encircled"), strict=True):
                y = np.array([p[r]["rate"] for p in c["points"]])
                lo = np.array([p[r]["ci95"][0] for p in c["points"]])
                hi = np.array([p[r]["ci95"][1] for p in c["points"]])
                ax.errorbar(x, y, yerr=[y - lo, hi - y], marker="o", capsize=3, label=label)
            t = c["points"]
            med = np.array(
                [
                    np.nan
                    if p["time_to_encircle_s"]["q50"] is None
                    else p["time_to_encircle_s"]["q50"]
                    for p in t
                ]
            )
            q1 = np.array(
                [
                    np.nan
                    if p["time_to_encircle_s"]["q25"] is None
                    else p["time_to_encircle_s"]["q25"]
                    for p in t
                ]
            )
            q3 = np.array(
                [
                    np.nan
                    if p["time_to_encircle_s"]["q75"] is None
                    else p["time_to_encircle_s"]["q75"]
                    for p in t
                ]
            )
            line = axes[2].plot(x, med, marker="o", label=label)[0]
            axes[2].fill_between(x, q1, q3, alpha=0.2, color=line.get_color())
        for ax, title in zip(
            axes,
            (
                "collision-free rate",
                "encirclement rate",
                "time to encirclement (s): median, quartiles",
            ),
            strict=True,
        ):
            ax.set_xlabel(axis)
            ax.set_title(title)
            ax.grid(True, alpha=0.3)
            if not finite:
                ax.set_xticks(range(len(values)), [f"{v:g}" for v in values])
        axes[0].set_ylim(-0.02, 1.02)
        axes[1].set_ylim(-0.02, 1.02)
        axes[0].legend(fontsize=7)
        if note:
            fig.suptitle(note.split(" (")[0], color="firebrick")
        fig.tight_layout()
        from .sweep import column_name

        name = f"robustness_{column_name(axis)}.png"
        fig.savefig(folder / name, dpi=100)
        plt.close(fig)
        names.append(name)
    return names


def summarize(out: str | Path, write: bool = True, force: bool = False) -> tuple[list[dict], str]:
    """Summarize a sweep folder; with ``write``, add ``summary/summary.json``, ``.md``, figures
    (replacing a ``summary`` folder mesc wrote; any other, or one holding other files, only
    with ``force``)."""
    from ._output import json_restored, json_text
    from .errors import MescError
    from .sweep import MANIFEST, SweepSpec, column_name, load_results

    out = Path(out)
    try:
        manifest = json_restored(json.loads((out / MANIFEST).read_text(encoding="utf-8")))
    except FileNotFoundError:
        raise MescError(f"{str(out)!r} is not a sweep folder (no {MANIFEST})") from None
    except (OSError, ValueError) as exc:
        raise MescError(
            f"{str(out / MANIFEST)!r}: cannot read the sweep manifest ({exc})"
        ) from None
    df = load_results(out)
    group_by = [column_name(k) for k in manifest.get("grid", {})] or None
    total = SweepSpec.from_manifest(manifest).total
    summaries = summarize_table(df, group_by)
    spec = SweepSpec.from_manifest(manifest)
    curves = robustness_curves(df, spec.grid, spec.scenario.controller.kind) if spec.grid else []
    note = None
    if len(df) < total:
        note = f"incomplete: {len(df)} of {total} games (`mesc sweep ... --resume` runs the rest)"
        for s in summaries:
            s["incomplete"] = {"games": int(len(df)), "total": int(total)}
    text = format_summary(summaries)
    if curves:
        text += "\n" + format_robustness(curves)
    if note:
        text = f"**{note}**\n\n{text}"
    if write:
        from ._output import atomic_folder, force_replace

        old = out / "summary"
        # a summary written before the marker file existed holds only what summarize writes
        ours = old.is_dir() and all(
            p.name in ("summary.json", "summary.md", "robustness.json") or p.suffix == ".png"
            for p in old.iterdir()
        )
        with force_replace(ours or force), atomic_folder(old) as tmp:
            (tmp / "summary.json").write_text(json_text(summaries) + "\n")
            figs = summary_figures(df, group_by, tmp, note)
            if curves:
                (tmp / "robustness.json").write_text(json_text(curves) + "\n")
                figs += robustness_figures(curves, tmp, note)
            (tmp / "summary.md").write_text(
                text + "\n" + "\n".join(f"![{f}]({f})" for f in figs) + "\n"
            )
    return summaries, text
