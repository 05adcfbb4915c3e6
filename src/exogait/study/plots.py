"""Figures and the HTML report of a study folder (``exogait plot DIR``, ``exogait report DIR``).

Figures (``DIR/figures/`` by default; each format written atomically):

* ``reduction_<key>``: the metabolic reduction (``-metabolic_change_percent``) against each
  varied key with more than one value, the fixed and the adapted human on one axis (one line
  per combination of the other keys' values);
* ``heatmap``: for a 2-D grid, the reduction over the two keys, one panel per human mode;
* ``pareto``: the reduction against the device's mean positive mechanical power
  (``device_mean_positive_power_W``) of every point that did not fall, the Pareto front
  (most reduction for least power) joined; ``pareto.csv`` lists the front;
* ``curves``: the right leg's assistance torque, the device's hip power and the human's hip
  joint power (net muscle moment x hip angular velocity) over the gait cycle (the mean of the
  complete cycles after ``measure_from``; over time when a run has none) of chosen points
  (default: the least and the most device power and the largest reduction);
* ``hil_convergence`` (an ``[optimize]`` study): the measured and the true metabolic change of
  each evaluation and the best so far against the cumulative trial minutes.
"""

from __future__ import annotations

import base64
import csv
import html
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from exogait.errors import ExogaitError

REDUCTION = "metabolic reduction (%)"
HUMAN_STYLE = {"fixed": ("#1f77b4", "o", "--"), "adapted": ("#d62728", "s", "-")}
#: the most combinations of the other keys a reduction figure draws a line for (each human its
#: own line); beyond it, one marker per point
MAX_COMBINATIONS = 8


def is_study_dir(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a study folder (``exogait study --out``)."""
    from exogait.io.outdir import folder_kind

    p = Path(path)
    return p.is_dir() and folder_kind(p) == "study"


def _num(v: str) -> Any:
    if v == "":
        return None
    if v in ("true", "false"):
        return v == "true"
    try:
        return float(v)
    except ValueError:
        return v


def read_rows(path: str | os.PathLike) -> list[dict[str, Any]]:
    """The rows of ``study.csv`` (numbers as floats, booleans as bool, empty as None)."""
    p = Path(path) / "study.csv"
    try:
        with p.open(newline="") as f:
            return [{k: _num(v) for k, v in r.items()} for r in csv.DictReader(f)]
    except FileNotFoundError:
        raise ExogaitError(f"{path}: no study.csv (not a study folder?)") from None


def _spec(path: Path):
    from exogait.study.spec import load_study

    cfg = json.loads((path / "config.json").read_text())
    return load_study(cfg["study_file"], text=(path / "study.toml").read_text())


def _reduction(r: dict[str, Any]) -> float:
    v = r.get("metabolic_change_percent")
    return 0.0 - float(v) if isinstance(v, float) and not r.get("fell") else math.nan


def pareto_front(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows not dominated in (more reduction, less device positive power), by power."""
    ok = [r for r in rows if math.isfinite(_reduction(r))
          and isinstance(r.get("device_mean_positive_power_W"), float)]
    front = []
    for r in ok:
        c, g = r["device_mean_positive_power_W"], _reduction(r)
        dominated = any(
            (o["device_mean_positive_power_W"] <= c and _reduction(o) >= g)
            and (o["device_mean_positive_power_W"] < c or _reduction(o) > g) for o in ok)
        if not dominated:
            front.append(r)
    return sorted(front, key=lambda r: (r["device_mean_positive_power_W"], -_reduction(r)))


def _fig(w: float = 6.0, h: float = 4.0, ncols: int = 1, nrows: int = 1):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def reduction_figure(rows, keys: list[str], key: str, off_speed: frozenset[int] = frozenset()):
    """The reduction against ``key``, fixed and adapted on one axis: a line per combination of
    the other keys, or one marker per point where there are more than ``MAX_COMBINATIONS`` of
    them (an HIL search, whose every condition is its own combination) or where ``off_speed``
    names points (an HIL protocol's conditions walked off its speed tolerance, scored as falls
    by the search: drawn hollow)."""
    fig, axes = _fig()
    ax = axes[0][0]
    others = [k for k in keys if k != key]
    vals = sorted({r[key] for r in rows}, key=lambda v: (isinstance(v, str), v))
    numeric = all(isinstance(v, float) for v in vals)
    pos = {v: (v if numeric else i) for i, v in enumerate(vals)}
    groups: dict[tuple, list] = {}
    for r in rows:
        groups.setdefault((r["human"], *[repr(r[o]) for o in others]), []).append(r)
    combos = sorted({g[1:] for g in groups})
    title = f"metabolic reduction vs {key}"
    if len(combos) > MAX_COMBINATIONS or off_speed:
        for human in sorted({r["human"] for r in rows}):
            colour, marker, _ = HUMAN_STYLE.get(human, ("k", "^", ":"))
            for off in (False, True):
                rs = [r for r in rows if r["human"] == human
                      and (int(r["point"]) in off_speed) == off]
                if rs:
                    ax.plot([pos[r[key]] for r in rs], [_reduction(r) for r in rs], ls="none",
                            marker=marker, color=colour, alpha=0.7,
                            mfc="none" if off else colour,
                            label=human + (", off speed (scored as fallen)" if off else ""))
        vary = "the other key varies" if len(others) == 1 else "the other keys vary"
        title += f"\n(one marker per point; {vary})" if others else ""
    else:
        for (human, *rest), rs in sorted(groups.items()):
            colour, marker, ls = HUMAN_STYLE.get(human, ("k", "^", ":"))
            if rest:  # one colour per combination of the other keys, the human's line style
                colour = f"C{combos.index(tuple(rest)) % 10}"
            rs = sorted(rs, key=lambda r: pos[r[key]])
            label = human + (" (" + ", ".join(f"{o.split('.')[-1]}={v}" for o, v in
                                              zip(others, rest, strict=True)) + ")"
                             if rest else "")
            ax.plot([pos[r[key]] for r in rs], [_reduction(r) for r in rs], ls=ls,
                    marker=marker, color=colour, alpha=1.0 if not rest else 0.7, label=label)
    if not numeric:
        ax.set_xticks(list(pos.values()), [str(v) for v in vals])
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel(key)
    ax.set_ylabel(REDUCTION)
    ax.legend(fontsize=7)
    ax.set_title(title, fontsize=9)
    return fig


def heatmap_figure(rows, k1: str, k2: str, humans: list[str]):
    """The reduction over a 2-D grid, one panel per human mode."""
    fig, axes = _fig(4.5 * len(humans), 3.8, ncols=len(humans))
    v1 = sorted({r[k1] for r in rows}, key=lambda v: (isinstance(v, str), v))
    v2 = sorted({r[k2] for r in rows}, key=lambda v: (isinstance(v, str), v))
    for ax, human in zip(axes[0], humans, strict=True):
        z = np.full((len(v2), len(v1)), np.nan)
        for r in rows:
            if r["human"] == human:
                z[v2.index(r[k2]), v1.index(r[k1])] = _reduction(r)
        im = ax.imshow(z, origin="lower", cmap="RdBu", aspect="auto",
                       vmin=-np.nanmax(np.abs(z)) if np.isfinite(z).any() else -1,
                       vmax=np.nanmax(np.abs(z)) if np.isfinite(z).any() else 1)
        for i in range(len(v2)):
            for j in range(len(v1)):
                ax.text(j, i, "fell" if not np.isfinite(z[i, j]) else f"{z[i, j]:.1f}",
                        ha="center", va="center", fontsize=7)
        ax.set_xticks(range(len(v1)), [f"{v:g}" if isinstance(v, float) else str(v)
                                        for v in v1])
        ax.set_yticks(range(len(v2)), [f"{v:g}" if isinstance(v, float) else str(v)
                                        for v in v2])
        ax.set_xlabel(k1)
        ax.set_ylabel(k2)
        ax.set_title(f"{human} human: {REDUCTION}", fontsize=9)
        fig.colorbar(im, ax=ax, shrink=0.8)
    return fig


def pareto_figure(rows, front):
    """Reduction against device mean positive power; the Pareto front joined."""
    fig, axes = _fig()
    ax = axes[0][0]
    for human in sorted({r["human"] for r in rows}):
        colour, marker, _ = HUMAN_STYLE.get(human, ("k", "^", ":"))
        rs = [r for r in rows if r["human"] == human and math.isfinite(_reduction(r))]
        ax.scatter([r["device_mean_positive_power_W"] for r in rs],
                   [_reduction(r) for r in rs], color=colour, marker=marker, label=human,
                   alpha=0.8)
    if front:
        ax.step([r["device_mean_positive_power_W"] for r in front],
                [_reduction(r) for r in front], where="post", color="k", lw=1.2,
                label="Pareto front")
    ax.set_xlabel("device mean positive power (W)")
    ax.set_ylabel(REDUCTION)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.legend(fontsize=8)
    ax.set_title("metabolic reduction vs device power", fontsize=9)
    return fig


def _cycle_curves(tab: dict[str, np.ndarray], start_s: float):
    from exogait.analysis.gait import leg_events, normalise_cycle

    t = tab["time_s"]
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.005
    f = tab["r_heel_grf_normal_N"] + tab["r_toe_grf_normal_N"]
    hs = leg_events(f, dt).heel_strikes
    hs = hs[t[hs] >= start_s - 1e-9] if len(hs) else hs
    hip_power = tab["r_hip_torque_Nm"] * np.deg2rad(tab["r_hip_velocity_deg_s"])
    sig = {"torque": tab["r_exo_assist_torque_Nm"], "device": tab["r_device_power_W"],
           "hip": hip_power}
    cyc = list(zip(hs[:-1], hs[1:], strict=True))
    if not cyc:
        return None, sig
    return np.linspace(0, 100, 101), {k: np.mean([normalise_cycle(v, a, b) for a, b in cyc],
                                                axis=0) for k, v in sig.items()}


def curves_figure(path: Path, chosen: list[tuple[int, str]], labels: dict, start_s: float):
    """Assistance torque, device hip power and human hip power of chosen points."""
    from exogait.analysis.gait import read_timeseries

    data = []
    for k, human in chosen:
        f = path / "points" / f"{k:03d}" / f"{human}.csv"
        if f.exists():
            tab = read_timeseries(f)
            data.append((k, human, tab, *_cycle_curves(tab, start_s)))
    by_cycle = bool(data) and all(x is not None for *_, x, _ in data)
    fig, axes = _fig(11.0, 3.6, ncols=3)
    titles = {"torque": "right assist torque (N m, - extension)",
              "device": "device hip power, right (W)", "hip": "human hip power, right (W)"}
    colours = [f"C{i}" for i in range(10)]
    for i, (k, human, tab, x, sig) in enumerate(data):
        if not by_cycle:
            x, sig = tab["time_s"], {"torque": tab["r_exo_assist_torque_Nm"],
                                     "device": tab["r_device_power_W"],
                                     "hip": tab["r_hip_torque_Nm"]
                                     * np.deg2rad(tab["r_hip_velocity_deg_s"])}
        for ax, key in zip(axes[0], ("torque", "device", "hip"), strict=True):
            ax.plot(x, sig[key], color=colours[i % 10], ls=HUMAN_STYLE.get(human, "k--")[2],
                    label=f"{k}: {labels.get(k, '')} ({human})")
    for ax, key in zip(axes[0], ("torque", "device", "hip"), strict=True):
        ax.set_title(titles[key], fontsize=9)
        ax.set_xlabel("gait cycle (%)" if by_cycle else "time (s)")
        ax.axhline(0.0, color="0.6", lw=0.8)
    axes[0][0].legend(fontsize=6)
    return fig


def hil_figure(path: Path):
    """Convergence of a human-in-the-loop search against trial minutes."""
    with (path / "hil.csv").open(newline="") as f:
        rows = [{k: _num(v) for k, v in r.items()} for r in csv.DictReader(f)]
    fig, axes = _fig()
    ax = axes[0][0]
    x = [r["trial_minutes"] for r in rows]
    base = [r["metabolic_power_W"] / (1 + r["metabolic_change_percent"] / 100.0)
            if isinstance(r["metabolic_change_percent"], float) else math.nan for r in rows]
    meas = [100.0 * (r["measured_metabolic_W"] / b - 1.0)
            if isinstance(r["measured_metabolic_W"], float) else math.nan
            for r, b in zip(rows, base, strict=True)]
    ax.scatter(x, [-v for v in meas], s=12, color="0.5", label="measured (noisy)")
    ax.scatter(x, [-(r["metabolic_change_percent"] or math.nan) for r in rows], s=12,
               color="#d62728", marker="x", label="true")
    ax.step(x, [-(r["best_metabolic_change_percent"] or math.nan) for r in rows], where="post",
            color="k", label="best measured so far (true value)")
    ax.set_xlabel("trial minutes")
    ax.set_ylabel(REDUCTION)
    ax.legend(fontsize=8)
    ax.set_title("human-in-the-loop convergence", fontsize=9)
    return fig


def _default_points(rows) -> list[int]:
    ok = [r for r in rows if math.isfinite(_reduction(r))
          and isinstance(r.get("device_mean_positive_power_W"), float)]
    if not ok:
        return sorted({int(r["point"]) for r in rows})[:3]
    pick = [min(ok, key=lambda r: (r["device_mean_positive_power_W"], r["point"])),
            max(ok, key=lambda r: (r["device_mean_positive_power_W"], -r["point"])),
            max(ok, key=lambda r: (_reduction(r), -r["point"]))]
    return sorted({int(r["point"]) for r in pick})


def study_figures(path: str | os.PathLike) -> list[tuple[str, Any]]:
    """(name, figure) of every figure of a study folder (see the module docstring)."""
    return _figures(Path(path), None)


def _figures(path: Path, points: list[int] | None) -> list[tuple[str, Any]]:
    from exogait.analysis.figures import safe_name

    spec = _spec(path)
    rows = read_rows(path)
    if not rows:
        raise ExogaitError(f"{path}: the study has no finished point yet")
    keys = spec.varied_keys
    humans = [h for h in spec.humans if any(r["human"] == h for r in rows)]
    out: list[tuple[str, Any]] = []
    varied = [k for k in keys if len({repr(r[k]) for r in rows}) > 1]
    off_speed = frozenset()
    if spec.optimize is not None and (path / "hil.csv").exists():
        with (path / "hil.csv").open(newline="") as f:
            off_speed = frozenset(int(h["evaluation"]) for h in csv.DictReader(f)
                                  if h.get("off_speed") == "true")
    for k in varied:
        out.append((f"reduction_{safe_name(k)}", reduction_figure(rows, keys, k, off_speed)))
    if spec.optimize is None and len(varied) == 2:
        out.append(("heatmap", heatmap_figure(rows, varied[0], varied[1], humans)))
    out.append(("pareto", pareto_figure(rows, pareto_front(rows))))
    chosen_k = points if points else _default_points(rows)
    known = {int(r["point"]) for r in rows}
    bad = [k for k in chosen_k if k not in known]
    if bad:
        raise ExogaitError(f"--point {bad[0]}: no such finished point in {path} (points "
                           f"{min(known)}-{max(known)})")
    labels = {int(r["point"]): ", ".join(f"{k.split('.')[-1]}={r[k]:.3g}"
                                         if isinstance(r[k], float) else
                                         f"{k.split('.')[-1]}={r[k]}" for k in keys)
              for r in rows}
    chosen = [(k, h) for k in chosen_k for h in humans]
    start = spec.measure_from_s
    out.append(("curves", curves_figure(path, chosen, labels, start)))
    if spec.optimize is not None and (path / "hil.csv").exists():
        out.append(("hil_convergence", hil_figure(path)))
    return out


def plot_study(path: str | os.PathLike, out_dir: str | os.PathLike | None = None,
               formats: str = "png,svg", points: list[int] | None = None,
               dpi: float = 100) -> list[Path]:
    """What ``exogait plot DIR`` does for a study folder; returns the written paths."""
    from exogait.analysis.figures import parse_formats, save_figure, write_atomic

    p = Path(path)
    fmts = parse_formats(formats)
    out = Path(out_dir) if out_dir is not None else p / "figures"
    if out.exists() and not out.is_dir():
        raise ExogaitError(f"{out}: exists and is not a directory")
    written: list[Path] = []
    for name, fig in _figures(p, points):
        written += save_figure(fig, out / name, fmts, dpi)
    front = pareto_front(read_rows(p))
    keys = _spec(p).varied_keys
    cols = ["kind", "point", "human", *keys, "metabolic_change_percent",
            "device_mean_positive_power_W"]
    def cell(c: str, v: Any) -> str:
        return str(int(v)) if c == "point" else ("" if v is None else str(v))

    lines = [",".join(cols)] + [",".join(["pareto_front"] + [cell(c, r[c]) for c in cols[1:]])
                                for r in front]
    data = ("\n".join(lines) + "\n").encode()
    written.append(write_atomic(out / "pareto.csv", lambda f: f.write(data)))
    return written


# -- report -----------------------------------------------------------------------------------
REPORT_COLUMNS = ["metabolic_power_W", "metabolic_change_percent", "cot_human_J_per_kg_m",
                  "cot_change_percent", "mean_speed_m_s", "device_mean_positive_power_W",
                  "peak_assist_torque_Nm_per_kg", "peak_interaction_torque_Nm"]


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}"
    return html.escape(str(v))


def write_study_report(path: str | os.PathLike, out: str | os.PathLike | None = None) -> Path:
    """A self-contained HTML report of a study folder (``exogait report DIR``).

    Default ``out``: ``DIR/report.html``. Contents: the study file, the table of points, the
    Pareto front, the human-in-the-loop result and every figure (PNG, embedded).
    """
    from exogait.analysis.figures import figure_bytes, write_atomic

    p = Path(path)
    target = Path(out) if out is not None else p / "report.html"
    spec = _spec(p)
    rows = read_rows(p)
    keys = spec.varied_keys
    cols = [*keys, "human", "fell", *REPORT_COLUMNS]
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>exogait report: study "
             f"{html.escape(spec.name)}</title><style>body{{font-family:sans-serif;margin:2em}}"
             f"table{{border-collapse:collapse;font-size:12px}}td,th{{border:1px solid #ccc;"
             f"padding:2px 6px}}img{{max-width:100%}}</style></head><body>",
             f"<h1>Study {html.escape(spec.name)}</h1><p>{html.escape(spec.description)}</p>",
             f"<p>{len(rows)} rows; changes against the unassisted gait (the base scenario, "
             f"transparent device). Reduction = -change.</p>",
             "<h2>Points</h2><table><tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in cols)
             + "</tr>"]
    for r in rows:
        parts.append("<tr>" + "".join(f"<td>{_cell(r.get(c))}</td>" for c in cols) + "</tr>")
    parts.append("</table><h2>Pareto front (reduction vs device mean positive power)</h2>"
                 "<table><tr><th>point</th><th>human</th><th>reduction (%)</th>"
                 "<th>device mean positive power (W)</th></tr>")
    for r in pareto_front(rows):
        parts.append(f"<tr><td>{int(r['point'])}</td><td>{r['human']}</td>"
                     f"<td>{_reduction(r):.3g}</td>"
                     f"<td>{r['device_mean_positive_power_W']:.3g}</td></tr>")
    parts.append("</table>")
    if (p / "hil_best.json").exists():
        parts.append("<h2>Human-in-the-loop result</h2><pre>"
                     + html.escape((p / "hil_best.json").read_text()) + "</pre>")
    parts.append("<h2>Figures</h2>")
    if rows:
        for name, fig in _figures(p, None):
            b64 = base64.b64encode(figure_bytes(fig, "png")).decode()
            parts.append(f"<h3>{html.escape(name)}</h3><img alt='{html.escape(name)}' "
                         f"src='data:image/png;base64,{b64}'>")
    parts.append("<h2>Study file</h2><pre>" + html.escape(spec.text) + "</pre></body></html>")
    data = "\n".join(parts).encode()
    return write_atomic(target, lambda f: f.write(data))
