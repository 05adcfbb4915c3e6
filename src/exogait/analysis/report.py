"""One self-contained HTML report of one or more runs (``exogait report``).

The file embeds everything as ``data:`` URIs (figures as PNG, the first run's animation as
GIF) and has its style inline: it fetches nothing and holds no ``http(s)://`` address.

Contents: the summary of each run (stop reason, simulated time, distance, speed, metabolic
energy, cost of transport); gait metrics over the analysed right-leg cycles (cadence, stride
time and length, stance fraction, peak activations, peak interaction torque); the run against
adult walking (the targets, the joint angles, moments and ground forces against normative
curves, muscle timing against adult EMG windows; ``exogait.analysis.human``); for two or more
runs a comparison table against the first run with the direction of each change; the
animation; the figures (Fig. 6 per run, Figs. 7-8 across runs, and a time history that needs no
complete cycle); the reflex parameters.

Direction of a change: ``same`` when ``|value - first| <= max(rtol * |first|, atol)``, with
``rtol`` = 2 % by default (``--tolerance``) and ``atol`` = 0.005 for activations, 0.5 percentage
points for the stance fraction and 0 otherwise; else ``up`` or ``down``.
"""

from __future__ import annotations

import base64
import html
import math
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from exogait.analysis.figures import (
    MUSCLE_ORDER,
    Run,
    activation_comparison_figure,
    figure_bytes,
    gait_figure,
    load_runs,
    run_flag,
    time_history_figure,
    write_atomic,
)
from exogait.analysis.human import (
    ADULT_MIN_TOE_CLEARANCE_MM,
    CURVE_LABELS,
    EMG_AGREE_SHARE,
    KINETIC_RMS_SHARE,
    MIN_TOE_CLEARANCE_LABEL,
    RMS_TARGET_DEG,
    TARGET_LABELS,
    GaitMeasures,
    curve_text,
    curve_verdicts,
    emg_timing,
    gait_measures,
    on_level_ground,
    target_band,
    target_value_text,
    timing_text,
    verdict_word,
    verdicts,
)
from exogait.errors import ExogaitError
from exogait.model.loader import MUSCLES

#: Default relative tolerance for "same" in the comparison table.
RTOL = 0.02


@dataclass(frozen=True)
class Metric:
    """A compared quantity: ``get(run)`` gives a float, None or NaN (not available)."""

    label: str
    unit: str
    get: Callable[[Run], float | None]
    atol: float = 0.0
    fmt: str = ".3f"


def _s(key: str) -> Callable[[Run], float | None]:
    return lambda r: r.summary.get(key)


def _walked(r: Run) -> bool:
    """Gait metrics of a run that fell or failed are withheld (they describe no gait)."""
    return not run_flag(r.summary)


def _g(attr: str, side: str | None = "r", scale: float = 1.0) -> Callable[[Run], float | None]:
    def get(r: Run):
        if not _walked(r):
            return None
        v = getattr(r.gait, attr)
        v = v.get(side) if side is not None else v
        return None if v is None else float(v) * scale
    return get


def _peak(m: str) -> Callable[[Run], float | None]:
    return lambda r: (r.gait.peak_activation.get(f"r_{m}", (math.nan, math.nan))[0]
                      if _walked(r) else None)


#: The metrics of the comparison table, in order.
METRICS: tuple[Metric, ...] = (
    Metric("simulated time", "s", _s("simulated_time_s"), fmt=".2f"),
    Metric("distance", "m", _s("distance_m")),
    Metric("mean speed", "m/s", _s("mean_speed_m_s")),
    Metric("metabolic energy", "J", _s("metabolic_energy_J"), fmt=".0f"),
    Metric("cost of transport", "J/(kg m)", _s("cost_of_transport_J_per_kg_m")),
    Metric("cadence", "steps/min", _g("cadence_steps_per_min", None), fmt=".1f"),
    Metric("stride time (right)", "s", _g("stride_time_s")),
    Metric("stride length (right)", "m", _g("stride_length_m")),
    Metric("speed over the analysed cycles", "m/s", _g("speed_m_s", None)),
    Metric("stance (right)", "% of cycle", _g("stance_fraction", scale=100.0), atol=0.5,
           fmt=".1f"),
    Metric("peak interaction torque (right)", "N m", _g("peak_interaction_torque_Nm")),
    *(Metric(f"peak activation {m} (right)", "-", _peak(m), atol=0.005) for m in MUSCLE_ORDER),
)

_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,Helvetica,Arial,sans-serif;
margin:1.5em auto;max-width:1400px;padding:0 1em;color:#222;line-height:1.4}
h1{font-size:1.6em;margin-bottom:.2em}h2{font-size:1.25em;margin-top:1.6em;
border-bottom:1px solid #ccc;padding-bottom:.2em}h3{font-size:1.05em}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right;vertical-align:top}
th{background:#f2f2f2}td.l,th.l{text-align:left}
tr:nth-child(even) td{background:#fafafa}
.up{color:#b2182b;font-weight:600}.down{color:#2166ac;font-weight:600}.same{color:#555}
.na{color:#999}.note{color:#555;font-size:.9em}
img{max-width:100%;height:auto;border:1px solid #eee}
figure{margin:1em 0}figcaption{font-size:.9em;color:#444}
code{background:#f4f4f4;padding:0 .2em}
.sw{display:inline-block;width:.9em;height:.9em;margin-right:.35em;vertical-align:-.1em}
"""


def _esc(text: object) -> str:
    """HTML-escaped text in which no ``scheme://`` address can appear."""
    return html.escape(str(text)).replace("://", ":&#47;&#47;")


def _num(v, fmt: str = ".3f") -> str:
    if v is None:
        return '<span class="na">n/a</span>'
    try:
        f = float(v)
    except (TypeError, ValueError):
        return _esc(v)
    if not math.isfinite(f):
        return '<span class="na">n/a</span>'
    return format(f, fmt)


def _value_text(key: str, v) -> str:
    """A target scalar for the adults table (:func:`target_value_text`; n/a when missing)."""
    f = _value(v)
    return _num(v) if f is None else target_value_text(key, f)


def _value(v) -> float | None:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def direction(base, value, rtol: float = RTOL, atol: float = 0.0) -> str:
    """``"up"``, ``"down"``, ``"same"`` or ``"n/a"`` for a change from base to value.

    Parameters
    ----------
    base, value : the first run's value and the compared run's (None or NaN: n/a).
    rtol : relative tolerance, of ``|base|``.
    atol : absolute tolerance; same when ``|value - base| <= max(rtol |base|, atol)``.
    """
    b, v = _value(base), _value(value)
    if b is None or v is None:
        return "n/a"
    d = v - b
    if abs(d) <= max(rtol * abs(b), atol):
        return "same"
    return "up" if d > 0 else "down"


_ARROW = {"up": "&#9650; up", "down": "&#9660; down", "same": "= same", "n/a": "n/a"}


def _img(data: bytes, mime: str, alt: str) -> str:
    b64 = base64.b64encode(data).decode("ascii")
    return f'<img alt="{_esc(alt)}" src="data:{mime};base64,{b64}">'


def _table(head: list[str], rows: list[list[str]], left: int = 1, cls: str = "") -> str:
    th = "".join(f'<th class="l">{h}</th>' if i < left else f"<th>{h}</th>"
                 for i, h in enumerate(head))
    body = "".join("<tr>" + "".join(f'<td class="l">{c}</td>' if i < left else f"<td>{c}</td>"
                                    for i, c in enumerate(r)) + "</tr>" for r in rows)
    c = f' class="{cls}"' if cls else ""
    return f"<table{c}><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>"


def _swatch(colour: str) -> str:
    return f'<span class="sw" style="background:{colour}"></span>'


def _summary_section(runs: list[Run], colours: list[str]) -> str:
    head = ["condition", "run directory", "scenario", "stop reason", "simulated time (s)",
            "distance (m)", "mean speed (m/s)", "target speed (m/s)", "slope (%)",
            "metabolic energy (J)", "CoT (J/(kg m))", "CoT per kg of the human (J/(kg m))",
            "total mass (kg)", "exoskeleton"]
    rows = []
    for r, c in zip(runs, colours, strict=True):
        s = r.summary
        slope = _value(s.get("slope_rad"))
        rows.append([
            _swatch(c) + _esc(r.label), f"<code>{_esc(r.path)}</code>",
            _esc(s.get("scenario", "")),
            (f"<b>{run_flag(s)}</b>: " if run_flag(s) else "") + _esc(s.get("stop_reason", "")),
            _num(s.get("simulated_time_s"), ".3f"), _num(s.get("distance_m")),
            _num(s.get("mean_speed_m_s")), _num(s.get("target_speed_m_s"), ".2f"),
            _num(None if slope is None else 100 * math.tan(slope), ".1f"),
            _num(s.get("metabolic_energy_J"), ".0f"),
            _num(s.get("cost_of_transport_J_per_kg_m")),
            _num(s.get("cost_of_transport_human_J_per_kg_m")),
            _num(s.get("total_mass_kg"), ".2f"),
            _esc(s.get("exoskeleton_controller", ""))])
    return "<h2>Summary</h2>" + _table(head, rows, left=4)


def _gait_section(runs: list[Run], colours: list[str]) -> str:
    head = ["condition", "analysed cycles (right / left)", "cadence (steps/min)",
            "stride time (s)", "stride length (m)", "speed over cycles (m/s)",
            "stance (% of cycle)", "swing (% of cycle)", "peak interaction torque (N m)"]
    rows = []
    for r, c in zip(runs, colours, strict=True):
        g = r.gait
        if not _walked(r):
            rows.append([_swatch(c) + _esc(r.label),
                         f"withheld: the run {run_flag(r.summary).lower()} "
                         f"({_esc(r.summary.get('stop_reason', ''))})"]
                        + [""] * (len(head) - 2))
            continue
        rows.append([
            _swatch(c) + _esc(r.label), f"{g.n_cycles.get('r', 0)} / {g.n_cycles.get('l', 0)}",
            _num(g.cadence_steps_per_min, ".1f"), _num(g.stride_time_s.get("r")),
            _num(g.stride_length_m.get("r")), _num(g.speed_m_s),
            _num(100 * g.stance_fraction.get("r", math.nan), ".1f"),
            _num(100 * g.swing_fraction.get("r", math.nan), ".1f"),
            _num(g.peak_interaction_torque_Nm.get("r"))])
    peaks = []
    for r, c in zip(runs, colours, strict=True):
        row = [_swatch(c) + _esc(r.label)]
        if not _walked(r):
            peaks.append(row + ["withheld"] + [""] * (len(MUSCLE_ORDER) - 1))
            continue
        for m in MUSCLE_ORDER:
            mu, sd = r.gait.peak_activation.get(f"r_{m}", (math.nan, math.nan))
            row.append(f"{_num(mu)} &plusmn; {_num(sd)}" if _value(mu) is not None
                       else _num(None))
        peaks.append(row)
    return ("<h2>Gait metrics</h2><p class='note'>Over the last analysed complete cycles (heel "
            "strike to heel strike, from the ground reaction force); stride values of the "
            "right leg; cadence counts both legs' heel strikes.</p>"
            + _table(head, rows)
            + "<h3>Peak activation, right leg (mean &plusmn; std over cycles, -)</h3>"
            + _table(["condition", *MUSCLE_ORDER], peaks))


def _measures(r: Run) -> tuple[GaitMeasures | None, str]:
    """The run's gait measures against adults (exogait.analysis.human), or None and why not."""
    if not _walked(r):
        return None, f"the run {run_flag(r.summary).lower()}"
    human = _value(r.summary.get("human_mass_kg"))
    try:
        g = gait_measures(r.table, human or r.total_mass, r.body_weight,
                          human_mass=human or r.total_mass)
    except KeyError as e:
        return None, f"timeseries.csv has no column {e}"
    if not g.n_cycles:
        return None, "no complete right-leg cycle after 2 s"
    return g, "" if human else "per kg of the total mass (summary.json has no human mass)"


def _adults_section(runs: list[Run], colours: list[str]) -> str:
    """How each run compares with adult walking: the targets, the curves, muscle timing."""
    got = [_measures(r) for r in runs]
    ms = [g for g, _ in got]
    names = [_swatch(c) + _esc(r.label) for r, c in zip(runs, colours, strict=True)]
    notes = "".join(f"<li>{n}: {_esc(why)}</li>" for n, (_, why) in zip(names, got, strict=True)
                    if why)
    if not any(ms):
        return ("<h2 id='adults'>Against adult walking</h2><p class='note'>Not measured:</p>"
                f"<ul class='note'>{notes}</ul>")
    level = [on_level_ground(_value(r.summary.get("slope_rad"))) for r in runs]
    ver = [verdicts(g) if g else None for g in ms]
    rows = [[_esc(label), _esc(target_band(k))] + [
        f"{_value_text(k, v[k][0])} {verdict_word(v[k][1], lv)}" if v else "-"
        for v, lv in zip(ver, level, strict=True)] for k, label in TARGET_LABELS.items()]
    mtc_mean, mtc_sd = ADULT_MIN_TOE_CLEARANCE_MM
    rows.append([_esc(MIN_TOE_CLEARANCE_LABEL),
                 f"adults {mtc_mean:g} &plusmn; {mtc_sd:g} (Schulz 2011; a reference)"] + [
        f"{g.scalars['min_toe_clearance_mm']:.1f}"
        if g and math.isfinite(g.scalars.get("min_toe_clearance_mm", math.nan)) else "-"
        for g in ms])
    errs = [curve_verdicts(g) if g else None for g in ms]
    curves = [[_esc(f"{label} ({unit})")] + [
        f"{curve_text(*e[k][:2])} {verdict_word(e[k][2], lv)}" if e else "-"
        for e, lv in zip(errs, level, strict=True)] for k, (label, unit) in CURVE_LABELS.items()]
    timing = [emg_timing(g) if g else None for g in ms]
    emg = [[m] + [f"{timing_text(t[m])} {verdict_word(t[m]['agrees'], lv, 'agrees', 'differs')}"
                  if t else "-" for t, lv in zip(timing, level, strict=True)] for m in MUSCLES]
    return ("<h2 id='adults'>Against adult walking</h2><p class='note'>Every complete "
            "right-leg cycle after 2 s (as <code>docs/validation.md</code> measures the "
            "shipped gaits; not only the last analysed cycles); moments and power per kg of "
            "the human. The targets and normative curves are for level walking: off level "
            "ground the verdicts are in parentheses. Curves: R and RMS error against adults "
            "(joint angles: Fukuchi et al. 2018, 1.25 m/s, target RMS "
            f"&le; {RMS_TARGET_DEG:g} deg; moments, ankle power and ground forces: Bovi et al. "
            f"2011, about 1.21 m/s, ok when RMS &le; {KINETIC_RMS_SHARE:g} of the adult "
            "curve's range, a check of shape and offset more than of size). Muscle timing "
            "against Perry (1992)'s EMG windows: covered / inside / quiet, agrees when all "
            f"are &ge; {EMG_AGREE_SHARE:g} (docs/decisions.md D60). Normative data are for "
            "validation only: no objective uses them.</p>"
            + (f"<ul class='note'>{notes}</ul>" if notes else "")
            + _table(["measure", "target", *names], rows, left=2)
            + "<h3>Curves against adults</h3>" + _table(["curve", *names], curves)
            + "<h3>Muscle timing against adult EMG</h3>" + _table(["muscle", *names], emg))


def _comparison_section(runs: list[Run], rtol: float) -> str:
    base = runs[0]
    head = ["quantity", "unit", f"{_esc(base.label)} (reference)"]
    for r in runs[1:]:
        head += [_esc(r.label), "change", "direction"]
    rows = []
    for m in METRICS:
        b = m.get(base)
        row = [_esc(m.label), _esc(m.unit), _num(b, m.fmt)]
        for r in runs[1:]:
            v = m.get(r)
            d = direction(b, v, rtol, m.atol)
            bv, vv = _value(b), _value(v)
            if bv is None or vv is None:
                ch = _num(None)
            else:
                ch = format(vv - bv, "+" + m.fmt)
                if bv != 0:
                    ch += f" ({100 * (vv - bv) / abs(bv):+.1f} %)"
            cls = {"n/a": "na"}.get(d, d)
            row += [_num(v, m.fmt), ch, f'<span class="{cls}">{_ARROW[d]}</span>']
        rows.append(row)
    return ("<h2 id='comparison'>Comparison with the first run</h2>"
            f"<p class='note'>Direction: <b>same</b> when |change| &le; max({100 * rtol:g} % of "
            "the reference value, an absolute tolerance of 0.005 for activations and 0.5 "
            "percentage points for the stance fraction); otherwise <b>up</b> or <b>down</b>. "
            "n/a: not available (e.g. no complete gait cycle).</p>"
            + _table(head, rows, left=2, cls="comparison"))


def _params_section(runs: list[Run]) -> str:
    names = sorted({k for r in runs for k in (r.summary.get("params") or {})})
    if not names:
        return ""
    rows = [[_esc(n), *(_num((r.summary.get("params") or {}).get(n), ".5g") for r in runs)]
            for n in names]
    src = [["source", *(_esc(r.summary.get("params_source", "")) for r in runs)]]
    return ("<h2>Reflex parameters</h2><details><summary>show the parameters</summary>"
            + _table(["parameter", *(_esc(r.label) for r in runs)], src + rows)
            + "</details>")


def build_report(run_dirs, *, labels=None, n_cycles: int | None = 7, animation: bool = True,
                 animation_duration: float | None = None, animation_fps: float = 25.0,
                 animation_width: int = 480, tolerance: float = RTOL, dpi: float = 80,
                 figures: bool = True, progress: Callable[[str], None] | None = None) -> str:
    """The report of one or more runs as an HTML string.

    Parameters
    ----------
    run_dirs : run directories; the first one is the reference of the comparison.
    labels : condition names (default: scenario names, else directory names).
    n_cycles : analyse the last n complete right-leg cycles.
    animation : embed the first run's animation (GIF).
    animation_duration : simulated seconds animated (default: the whole run).
    animation_fps, animation_width : frame rate and width (pixels) of the animation.
    tolerance : relative tolerance for "same" in the comparison table.
    dpi : resolution of the figures.
    figures : include the figures (False: tables, and the animation if asked, only).
    progress : called with a short message before each slow step.

    Returns
    -------
    str, the HTML document.
    """
    from exogait import __version__
    from exogait.analysis.figures import condition_colours

    if not (0.0 <= tolerance < 1.0):
        raise ExogaitError(f"--tolerance: must be in [0, 1), got {tolerance:g}")
    say = progress or (lambda _m: None)
    runs = load_runs(run_dirs, labels, n_cycles)
    colours = condition_colours(len(runs))
    walking = [r for r in runs if r.n_cycles >= 1]
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        "<meta name='viewport' content='width=device-width, initial-scale=1'>",
        f"<title>exogait report: {_esc(', '.join(r.label for r in runs))}</title>",
        f"<style>{_CSS}</style></head><body>",
        f"<h1>exogait report: {_esc(', '.join(r.label for r in runs))}</h1>",
        f"<p class='note'>Generated by exogait {_esc(__version__)}. Curves are over the "
        "right leg's gait cycle (0-100 %, heel strike to heel strike): mean &plusmn; one "
        f"standard deviation over the analysed cycles (the last {n_cycles or 'all'}). Forces "
        "are divided by the body weight of the coupled human-exoskeleton system.</p>",
        _summary_section(runs, colours),
        _gait_section(runs, colours),
        _adults_section(runs, colours),
    ]
    if len(runs) > 1:
        parts.append(_comparison_section(runs, tolerance))
    if animation:
        say(f"animating {runs[0].label}")
        parts.append(_animation_section(runs[0], animation_duration, animation_fps,
                                        animation_width))
    if figures:
        parts += _figures_section(runs, walking, dpi, say)
    parts.append(_params_section(runs))
    parts.append("</body></html>\n")
    return "\n".join(p for p in parts if p)


def _figures_section(runs: list[Run], walking: list[Run], dpi: float, say) -> list[str]:
    parts = ["<h2>Figures</h2>"]
    if len(walking) > 1:
        say("drawing the comparison figures")
        parts.append(_figure(activation_comparison_figure(walking), dpi,
                             "Muscle activation of the right leg per condition (as the paper's "
                             "Figs. 7-8): (A) over the gait cycle, mean &plusmn; std; (B) peak "
                             "activation, mean &plusmn; std over cycles."))
        parts.append(_figure(gait_figure(walking), dpi,
                             "All conditions overlaid (as Fig. 6 B-G); dotted lines: toe-off "
                             "of each condition."))
    for r in runs:
        say(f"drawing the figures of {r.label}")
        parts.append(f"<h3>{_esc(r.label)} <span class='note'>({_esc(r.path)})</span></h3>")
        if r.n_cycles >= 1:
            parts.append(_figure(gait_figure(r), dpi,
                                 "As the paper's Fig. 6 B-G: (B) activation and (C) force / body"
                                 " weight of the right leg's muscles, (D) joint torques, (E) "
                                 "exoskeleton interaction torque, (F) joint angles, (G) ground "
                                 "reaction force / body weight of both legs. Shaded: stance."))
        else:
            parts.append("<p class='note'>No complete gait cycle of the right leg (the run "
                         f"stopped: {_esc(r.summary.get('stop_reason', 'unknown'))}); the "
                         "gait-cycle figures are left out.</p>")
        parts.append(_figure(time_history_figure(r), dpi,
                             "Time history of the whole run (right-leg stance shaded)."))
    return parts


def _figure(fig, dpi: float, caption: str) -> str:
    return (f"<figure>{_img(figure_bytes(fig, 'png', dpi), 'image/png', 'figure')}"
            f"<figcaption>{caption}</figcaption></figure>")


def _animation_section(run: Run, duration, fps, width) -> str:
    from exogait.analysis.animation import animate_run

    fd, tmp = tempfile.mkstemp(suffix=".gif", prefix="exogait-anim-")
    os.close(fd)
    try:
        res = animate_run(run.path, tmp, fps=fps, duration=duration, width=width, mp4=False,
                          run=run)
        data = Path(tmp).read_bytes()
    finally:
        Path(tmp).unlink(missing_ok=True)
    return ("<h2>Animation</h2><figure>" + _img(data, "image/gif", f"animation of {run.label}")
            + f"<figcaption>{_esc(run.label)}: {res.start_s:.2f}-{res.end_s:.2f} s in real time "
            f"({res.fps:g} frames/s). Muscles coloured by activation (grey 0 to dark red 1); "
            "green arrows: ground reaction force of each contact sphere; blue: exoskeleton, "
            "purple: its cable; right leg dark, left leg light.</figcaption></figure>")


def write_report(run_dirs, out: str | os.PathLike, **options) -> Path:
    """Write :func:`build_report` to ``out`` atomically; returns the path.

    Parameters
    ----------
    run_dirs : run directories.
    out : the HTML file.
    **options : as :func:`build_report`.
    """
    out = Path(out)
    if out.is_dir():
        raise ExogaitError(f"{out}: is a directory (give the report's file name)")
    text = build_report(run_dirs, **options)
    return write_atomic(out, lambda f: f.write(text.encode("utf-8")))
