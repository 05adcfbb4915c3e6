"""Objectives as data: named, weighted measures read from an objective file.

An objective file (TOML; the shipped ones are in ``exogait/objectives/``, ``exogait objectives``
lists them) names the terms of step 2's cost J2 and, optionally, the conditions every candidate
is evaluated in::

    name = "human"
    description = "..."
    combine = "mean"            # conditions combined by their "mean" or the "worst" J2

    [[term]]
    name = "speed"              # a column of history.csv: J_speed
    type = "speed"              # mean (v_COM,x - v_target)^2 over the run, + fall_penalty
    weight = 100.0
    fall_penalty = 1.0

    [[term]]
    name = "trunk"
    type = "range"              # the mean excess of a per-step quantity beyond a free range
    quantity = "trunk_lean"     # core/layout.py QUANTITY_TABLE (units there: degrees, BW, ...)
    range = [-2.0, 8.0]         # deg
    penalty = "squared"         # or "absolute"
    start = 1.0                 # s: ignore the start-up transient
    weight = 0.05

    [[condition]]               # optional; none: the scenario as it is
    name = "uphill"
    slope_offset_percent = 2.0  # added to the scenario's slope
    set = { "controller.delays" = true }   # any dotted scenario key

    [[condition]]
    name = "noise"
    set = { noise = { excitation_sd = 0.01, seed = 1 } }
    reseed = true               # fresh noise each generation: seed + generation number

    [[condition]]
    name = "push_any_time"
    set = { perturbation = [{ time = 5.0, duration = 0.2, force = -50.0 }] }
    push_window = [4.4, 5.6]    # s: the push starts at a new instant in it each generation

Term types: ``speed`` (eq. 36), ``mean_speed`` ((distance / time - v_target)^2), ``effort``
(metabolic energy per kg and metre walked, eq. 39; ``mass = "total"`` as the paper or
``"human"``), ``ankle`` (eq. 37), ``grf`` (eq. 38), ``knee_limit`` (our knee-limit term,
docs/decisions.md D37) -- the paper's terms, computed exactly as :func:`evaluate_summary` -- and
``range``. No term compares with measured or normative trajectories: every one is a property of
the simulated walk alone, so the framework stays predictive.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from exogait.core.layout import QUANTITY_NAMES, QUANTITY_TABLE, Penalty, Quantity
from exogait.errors import ExogaitError
from exogait.optimize.objective import FAIL_PENALTY, PSI_M

TERM_TYPES = ("speed", "mean_speed", "effort", "ankle", "grf", "knee_limit", "range")
_TERM_KEYS = {"name", "type", "weight", "fall_penalty", "mass", "quantity", "range", "penalty",
              "start"}
_TOP_KEYS = {"name", "description", "combine", "term", "condition"}
_CONDITION_KEYS = {"name", "slope_offset_percent", "set", "duration", "reseed", "push_window"}
#: the fraction of a condition's push window at which generation g's push starts is
#: frac(g * PUSH_WINDOW_STEP): the golden-ratio (Weyl) sequence, which spreads the instants
#: evenly over the window whatever the number of generations (docs/decisions.md D72)
PUSH_WINDOW_STEP = (math.sqrt(5.0) - 1.0) / 2.0


@dataclass(frozen=True)
class RangeMeasure:
    """A per-step range term as the compiled step accumulates it (SI units)."""

    quantity: Quantity
    lower: float
    upper: float
    penalty: Penalty
    start: float


@dataclass(frozen=True)
class Term:
    """One weighted term of J2."""

    name: str
    type: str
    weight: float
    fall_penalty: float = 1.0
    mass: str = "total"
    measure: RangeMeasure | None = None


@dataclass(frozen=True)
class Condition:
    """One evaluation condition: scenario overrides applied to each candidate's simulation."""

    name: str
    slope_offset_percent: float = 0.0
    set: dict[str, Any] = field(default_factory=dict)
    duration: float | None = None
    #: draw the motor noise afresh each generation (its seed plus the generation number)
    reseed: bool = False
    #: (earliest, latest) start of the condition's push, s: a new instant each generation
    push_window: tuple[float, float] | None = None

    @property
    def per_generation(self) -> bool:
        """Whether the condition's scenario changes from one generation to the next."""
        return self.reseed or self.push_window is not None


@dataclass(frozen=True)
class Objective:
    """A validated objective file."""

    name: str
    description: str
    terms: tuple[Term, ...]
    conditions: tuple[Condition, ...]
    combine: str
    source: str
    text: str

    @property
    def range_measures(self) -> tuple[RangeMeasure, ...]:
        """The range terms' measures, in term order (what the step accumulates)."""
        return tuple(t.measure for t in self.terms if t.measure is not None)

    @property
    def term_columns(self) -> list[str]:
        """History column of each term."""
        return [f"J_{t.name}" for t in self.terms]


def list_objectives() -> list[str]:
    """Names of the shipped objective files."""
    d = Path(str(resources.files("exogait") / "objectives"))
    return sorted(p.stem for p in d.glob("*.toml"))


def _fail(where: str, key: str, msg: str) -> ExogaitError:
    return ExogaitError(f"{where}: {key}: {msg}")


def _unknown(where: str, prefix: str, keys, known) -> None:
    for k in keys:
        if k not in known:
            close = difflib.get_close_matches(k, sorted(known), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else \
                f" (known: {', '.join(sorted(known))})"
            raise _fail(where, f"{prefix}{k}", f"unknown key{hint}")


def _number(t: dict, key: str, where: str, prefix: str, default: float | None = None, *,
            lo: float = -math.inf, hi: float = math.inf) -> float:
    if key not in t:
        if default is None:
            raise _fail(where, prefix + key, "missing value")
        return default
    v = t[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(float(v)):
        raise _fail(where, prefix + key, f"expected a finite number, got {v!r}")
    v = float(v)
    if not lo <= v <= hi:
        raise _fail(where, prefix + key, f"must be in [{lo:g}, {hi:g}], got {v!r}")
    return v


def objective_path(name_or_path: str | Path) -> Path:
    """The file of a shipped objective name, or the path itself."""
    s = str(name_or_path)
    p = Path(s)
    if not (p.suffix == ".toml" or p.exists()):
        p = Path(str(resources.files("exogait") / "objectives" / f"{s}.toml"))
        if not p.exists():
            raise ExogaitError(f"unknown objective {s!r} (shipped: "
                               f"{', '.join(list_objectives())}; or a path to a .toml file)")
    return p


def with_weights(obj: Objective, weights: dict[str, float]) -> Objective:
    """A copy with some terms' weights replaced (``--weight NAME=VALUE``)."""
    names = [t.name for t in obj.terms]
    for k, v in weights.items():
        if k not in names:
            close = difflib.get_close_matches(k, names, n=1)
            hint = f"did you mean {close[0]!r}?" if close else f"terms: {', '.join(names)}"
            raise ExogaitError(f"--weight {k}={v}: no term {k!r} in objective {obj.name!r} "
                               f"({hint})")
        if not (math.isfinite(v) and v >= 0):
            raise ExogaitError(f"--weight {k}={v}: expected a finite value >= 0")
    terms = tuple(Term(t.name, t.type, float(weights.get(t.name, t.weight)), t.fall_penalty,
                       t.mass, t.measure) for t in obj.terms)
    return Objective(obj.name, obj.description, terms, obj.conditions, obj.combine, obj.source,
                     obj.text)


_PARSED: dict[tuple[str, str], Objective] = {}


def objective_from_text(text: str, source: str) -> Objective:
    """Parse objective-file text (as saved in a run's configuration); cached per text."""
    key = (text, source)
    if key not in _PARSED:
        try:
            d = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise ExogaitError(f"{source}: not a valid TOML file ({e})") from None
        _PARSED[key] = _objective(d, source, text, Path(source).stem)
    return _PARSED[key]


def load_objective(name_or_path: str | Path) -> Objective:
    """Read and validate an objective file (a shipped name or a path)."""
    p = objective_path(name_or_path)
    where = str(p)
    try:
        text = p.read_bytes().decode("utf-8")
        d = tomllib.loads(text)
    except OSError as e:
        raise ExogaitError(f"{where}: cannot read objective file ({e.strerror})") from None
    except UnicodeDecodeError:
        raise ExogaitError(f"{where}: not UTF-8 text") from None
    except tomllib.TOMLDecodeError as e:
        raise ExogaitError(f"{where}: not a valid TOML file ({e})") from None
    return _objective(d, where, text, p.stem)


def _objective(d: dict[str, Any], where: str, text: str, stem: str) -> Objective:
    _unknown(where, "", d, _TOP_KEYS)
    name = d.get("name", stem)
    combine = d.get("combine", "mean")
    if combine not in ("mean", "worst"):
        raise _fail(where, "combine", f"expected 'mean' or 'worst', got {combine!r}")
    raw_terms = d.get("term")
    if not isinstance(raw_terms, list) or not raw_terms:
        raise _fail(where, "term", "expected one or more [[term]] tables")
    terms = []
    seen = set()
    for i, t in enumerate(raw_terms):
        terms.append(_term(t, where, f"term[{i}].", seen))
    conds = []
    for i, c in enumerate(d.get("condition", [])):
        conds.append(_condition(c, where, f"condition[{i}]."))
    return Objective(name=str(name), description=str(d.get("description", "")),
                     terms=tuple(terms), conditions=tuple(conds) or (Condition("nominal"),),
                     combine=combine, source=where, text=text)


def _term(t: Any, where: str, prefix: str, seen: set) -> Term:
    if not isinstance(t, dict):
        raise _fail(where, prefix[:-1], "expected a table")
    _unknown(where, prefix, t, _TERM_KEYS)
    name = t.get("name")
    if not isinstance(name, str) or not name.isidentifier():
        raise _fail(where, prefix + "name", f"expected an identifier, got {name!r}")
    if name in seen:
        raise _fail(where, prefix + "name", f"duplicate term {name!r}")
    seen.add(name)
    typ = t.get("type")
    if typ not in TERM_TYPES:
        close = difflib.get_close_matches(str(typ), TERM_TYPES, n=1)
        hint = f"did you mean {close[0]!r}?" if close else f"known: {', '.join(TERM_TYPES)}"
        raise _fail(where, prefix + "type", f"unknown term type {typ!r} ({hint})")
    weight = _number(t, "weight", where, prefix, lo=0.0, hi=1e9)
    fall = _number(t, "fall_penalty", where, prefix, 1.0, lo=0.0, hi=1e9)
    mass = t.get("mass", "total")
    if mass not in ("total", "human"):
        raise _fail(where, prefix + "mass", f"expected 'total' or 'human', got {mass!r}")
    measure = None
    if typ == "range":
        q = t.get("quantity")
        if q not in QUANTITY_NAMES:
            close = difflib.get_close_matches(str(q), QUANTITY_NAMES, n=1)
            hint = f"did you mean {close[0]!r}?" if close else \
                f"known: {', '.join(QUANTITY_NAMES)}"
            raise _fail(where, prefix + "quantity", f"unknown quantity {q!r} ({hint})")
        _, unit, factor, _, _ = QUANTITY_TABLE[QUANTITY_NAMES.index(q)]
        rng = t.get("range")
        if (not isinstance(rng, list) or len(rng) != 2 or not all(
                isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
                for x in rng) or rng[0] > rng[1]):
            raise _fail(where, prefix + "range", f"expected [lower, upper] in {unit} with "
                                                 f"lower <= upper, got {rng!r}")
        pen = t.get("penalty", "squared")
        if pen not in ("absolute", "squared"):
            raise _fail(where, prefix + "penalty", f"expected 'absolute' or 'squared', "
                                                   f"got {pen!r}")
        measure = RangeMeasure(Quantity[q.upper()], float(rng[0]) * factor,
                               float(rng[1]) * factor, Penalty[pen.upper()],
                               _number(t, "start", where, prefix, 0.0, lo=0.0, hi=1e6))
    return Term(name, typ, weight, fall, mass, measure)


def _condition(c: Any, where: str, prefix: str) -> Condition:
    if not isinstance(c, dict):
        raise _fail(where, prefix[:-1], "expected a table")
    _unknown(where, prefix, c, _CONDITION_KEYS)
    name = c.get("name")
    if not isinstance(name, str) or not name:
        raise _fail(where, prefix + "name", f"expected a name, got {name!r}")
    sets = c.get("set", {})
    if not isinstance(sets, dict):
        raise _fail(where, prefix + "set", "expected a table of dotted scenario keys")
    dur = c.get("duration")
    reseed = c.get("reseed", False)
    if not isinstance(reseed, bool):
        raise _fail(where, prefix + "reseed", f"expected true or false, got {reseed!r}")
    if reseed:
        levels = [_noise_of(sets).get(k, 0) for k in ("excitation_sd", "excitation_cv")]
        if not any(isinstance(v, int | float) and not isinstance(v, bool) and v > 0
                   for v in levels):
            raise _fail(where, prefix + "reseed", "needs motor noise in this condition's set "
                        "(e.g. set = { noise = { excitation_sd = 0.01 } })")
    return Condition(name, _number(c, "slope_offset_percent", where, prefix, 0.0, lo=-50,
                                   hi=50), dict(sets),
                     None if dur is None else _number(c, "duration", where, prefix, lo=0.01,
                                                      hi=1e5), reseed,
                     _push_window(c, sets, where, prefix))


def _push_window(c: dict, sets: dict[str, Any], where: str,
                 prefix: str) -> tuple[float, float] | None:
    """A condition's ``push_window = [earliest, latest]`` (s), if it has one.

    The first listed push is the one placed in the window; the others keep their distance
    from it, so none may then start before 0 s.
    """
    if "push_window" not in c:
        return None
    w = c["push_window"]
    if (not isinstance(w, list) or len(w) != 2
            or any(isinstance(x, bool) or not isinstance(x, int | float)
                   or not 0.0 <= x <= 1e5 for x in w) or not w[0] < w[1]):
        raise _fail(where, prefix + "push_window", f"expected [earliest, latest] in s with "
                                                   f"0 <= earliest < latest, got {w!r}")
    pushes = sets.get("perturbation")
    if not isinstance(pushes, list) or not pushes or not all(
            isinstance(t, dict) and isinstance(t.get("time"), int | float)
            and not isinstance(t.get("time"), bool) for t in pushes):
        raise _fail(where, prefix + "push_window", "needs a push with a time in this "
                    "condition's set (e.g. set = { perturbation = [{ time = 5.0, duration = "
                    f"0.2, force = -50.0 }}] }}), got perturbation = {pushes!r}")
    lead = float(pushes[0]["time"]) - min(float(t["time"]) for t in pushes)
    if w[0] - lead < 0.0:
        raise _fail(where, prefix + "push_window", f"earliest {w[0]!r} s would move a push "
                    f"{lead:g} s before the first listed one to before 0 s")
    return float(w[0]), float(w[1])


def push_window_end(cond: Condition) -> float:
    """The latest instant (s) at which any of a windowed condition's pushes ends."""
    assert cond.push_window is not None
    pushes = cond.set["perturbation"]
    t0 = float(pushes[0]["time"])
    return cond.push_window[1] + max(float(t["time"]) - t0 + float(t.get("duration", 0.0))
                                     for t in pushes)


def check_push_windows(obj: Objective, run_duration_s: float) -> None:
    """Refuse a window whose pushes would end after the condition's run (its own duration, or
    ``run_duration_s``): the generations that drew a late instant would walk unpushed."""
    for i, c in enumerate(obj.conditions):
        if c.push_window is None:
            continue
        dur = c.duration or run_duration_s
        end = push_window_end(c)
        if end > dur + 1e-9:  # rounding of the sum, not a margin
            raise _fail(obj.source, f"condition[{i}].push_window",
                        f"{list(c.push_window)!r}: its pushes may end at {end:g} s, after the "
                        f"condition's {dur:g}-s run")


def push_start(window: tuple[float, float], generation: int) -> float:
    """When generation ``generation``'s push starts in ``window`` (s; D72)."""
    lo, hi = window
    return lo + (generation * PUSH_WINDOW_STEP) % 1.0 * (hi - lo)


def _noise_of(sets: dict[str, Any]) -> dict[str, Any]:
    """A condition's ``[noise]`` keys, written as a table (``noise = {...}``) or dotted."""
    if isinstance(sets.get("noise"), dict):
        return sets["noise"]
    return {k[len("noise."):]: v for k, v in sets.items() if k.startswith("noise.")}


def condition_overrides(cond: Condition, base_slope_percent: float,
                        generation: int | None = None) -> dict[str, Any]:
    """The dotted scenario overrides of a condition.

    A ``reseed`` condition evaluated for generation ``generation`` draws its motor noise with
    its own seed (0 if it names none) plus ``generation`` (docs/decisions.md D55): every
    candidate of a generation meets the same draws, each generation new ones, and a resumed
    run the same ones again. Without a generation (a single evaluation) the seed is its own.
    A condition with a ``push_window`` moves its pushes, together, so that the first starts
    at :func:`push_start` of the generation (D72); without a generation they stay as written.
    """
    out = dict(cond.set)
    if cond.push_window is not None and generation is not None:
        pushes = out["perturbation"]
        start = push_start(cond.push_window, int(generation))
        shift = start - float(pushes[0]["time"])
        out["perturbation"] = [{**pushes[0], "time": start}] + [
            {**t, "time": float(t["time"]) + shift} for t in pushes[1:]]
    if cond.slope_offset_percent:
        out["slope_percent"] = base_slope_percent + cond.slope_offset_percent
    if cond.reseed and generation is not None:
        base = _noise_of(out).get("seed", 0)
        if isinstance(base, int) and not isinstance(base, bool):  # else the scenario says so
            if isinstance(out.get("noise"), dict):
                out["noise"] = {**out["noise"], "seed": base + int(generation)}
            else:
                out["noise.seed"] = base + int(generation)
    return out


def evaluate_terms(objective: Objective, summary: dict[str, Any], sums: dict[str, Any],
                   target_speed: float, total_mass: float,
                   human_mass: float) -> dict[str, float]:
    """J1, J2 and each term (``J_<name>``) of one simulation."""
    failed = str(summary["stop_reason"]).startswith(("non-finite", "singular", "failed"))
    fell = bool(summary["fell"])
    steps = max(int(sums["steps"]), 1)
    dist = float(sums["x_com_end_m"] - sums["x_com_start_m"])
    out: dict[str, float] = {"fell": fell, "failed": failed, "distance_m": dist,
                             "simulated_time_s": float(summary["simulated_time_s"])}
    if failed or not math.isfinite(dist):
        out.update({"J1": FAIL_PENALTY, "J2": FAIL_PENALTY})
        out.update({c: math.nan for c in objective.term_columns})
        return out
    slope = float(summary.get("slope_rad", 0.0))
    out["J1"] = PSI_M - math.sqrt(math.tan(slope) ** 2 + 1.0) * dist
    ranges = list(sums.get("range_means", []))
    j2 = 0.0
    k = 0
    for term in objective.terms:
        if term.type == "speed":
            v = sums["vel_sq_sum"] / steps + (term.fall_penalty if fell else 0.0)
        elif term.type == "mean_speed":
            t_end = max(float(summary["simulated_time_s"]), 1e-9)
            v = (dist / t_end - target_speed) ** 2 + (term.fall_penalty if fell else 0.0)
        elif term.type == "effort":
            mass = total_mass if term.mass == "total" else human_mass
            # walking backwards or not at all has no finite cost of transport: cap it
            v = sums["metabolic_energy_J"] / (mass * max(dist, 0.1))
        elif term.type == "ankle":
            v = sums["ankle_excess_sum_rad"] / steps
        elif term.type == "grf":
            v = sums["grf_excess_sum_bw"] / steps
        elif term.type == "knee_limit":
            v = sums["knee_limit_excess_sum_Nm"] / steps
        else:  # range
            v = float(ranges[k])
            k += 1
        out[f"J_{term.name}"] = v
        j2 += term.weight * v
    out["J2"] = j2
    return out


def combine_conditions(objective: Objective, evals: list[dict[str, float]]) -> dict[str, float]:
    """One candidate's values over its conditions: J1 and J2 by ``combine``, terms averaged."""
    if len(evals) == 1:
        return dict(evals[0])
    pick = max if objective.combine == "worst" else None
    out: dict[str, float] = {}
    for key in ("J1", "J2"):
        vals = [e[key] for e in evals]
        out[key] = pick(vals) if pick else sum(vals) / len(vals)
    for c in objective.term_columns + ["distance_m", "simulated_time_s"]:
        out[c] = sum(e[c] for e in evals) / len(evals)
    out["fell"] = any(e["fell"] for e in evals)
    out["failed"] = any(e["failed"] for e in evals)
    for e, cond in zip(evals, objective.conditions, strict=True):
        out[f"J2_{cond.name}"] = e["J2"]
    return out
