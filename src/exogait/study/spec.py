"""The study file: what ``exogait study STUDY.toml`` runs, validated.

A study file (TOML) names a base scenario and gait, the device settings to vary and the human's
response::

    name = "hip-extension-sweep"
    description = "Peak-force sweep of hip extension assistance"
    scenario = "flat-1.0"        # a shipped scenario or a .toml path (relative to this file)
    params = "flat-1.0"          # the base gait (default: the scenario's parameter set)
    human = "both"               # "fixed", "adapted" or "both"
    duration = 10.0              # s simulated per point (default: the scenario's)
    measure_from = 3.0           # s: metrics over [measure_from, end] (start-up left out)
    mode = "fast"                # integrator: "fast" or "paper"
    generations = 150            # "adapted": CMA-ES generations per point (--generations)
    popsize = 13                 # "adapted": CMA-ES population
    sigma = 0.01                 # "adapted": initial step (normalised units, as optimize)
    seed = 1
    objective = "human"          # "adapted": the objective (name or .toml; speed held)
    warm_start = "nearest"       # "adapted": from the nearest earlier point, or "base"

    adapted_baseline = "base"    # "adapted" changes against the base gait, or "sham": against
                                 # the unassisted gait adapted with the same budget
    [weights]                    # "adapted": term weights replaced (as optimize --weight)
    mean_speed = 2000.0

    [set]                        # dotted scenario keys held at one value for every point
    "exoskeleton.controller" = "hip_extension_profile"

    [grid]                       # dotted keys -> values; every combination is a point
    "exoskeleton.peak_force" = [0, 50, 100]

or, instead of ``[grid]``, a simulated human-in-the-loop optimisation::

    [optimize]
    "exoskeleton.peak_torque" = [0.0, 20.0]   # a dotted key (with a dot) -> [low, high]
    "exoskeleton.peak_time" = [40.0, 60.0]
    generations = 8              # CMA-ES generations over the device parameters
    popsize = 6
    sigma = 0.3                  # initial step, as a fraction of each range
    seed = 1
    generations_per_evaluation = 2   # the human's adaptation inside each evaluation
    window = 2.0                 # s: metabolic power over the last `window` s of a run
    noise_percent = 5.0          # multiplicative Gaussian noise (sd, % of the value)
    noise_W = 0.0                # additive Gaussian noise (sd, W)
    noise_seed = 1
    minutes_per_evaluation = 2.0 # protocol minutes per condition (default: simulated time)
    speed_tolerance_percent = 5.0    # a condition walked off the treadmill's speed scores as a fall

Every key is checked (unknown keys with "did you mean"), every number is finite and in range,
and every point's scenario is loaded once before anything runs, so a bad device key or value is
one line naming the study file, the point and the key (exit status 2).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from exogait.errors import ExogaitError
from exogait.io.validate import number, parse_toml, read_text, reject_unknown

HUMANS = ("fixed", "adapted", "both")
WARM_STARTS = ("nearest", "base")
ADAPTED_BASELINES = ("base", "sham")
MODES = ("fast", "paper")
TOP_KEYS = ("name", "description", "scenario", "params", "model", "human", "duration",
            "measure_from", "mode", "generations", "popsize", "sigma", "seed", "objective",
            "warm_start", "adapted_baseline", "weights", "set", "grid", "optimize")
OPTIMIZE_OPTIONS = ("generations", "popsize", "sigma", "seed", "generations_per_evaluation",
                    "window", "noise_percent", "noise_W", "noise_seed",
                    "minutes_per_evaluation", "speed_tolerance_percent")
#: most grid points a study may have
MAX_POINTS = 10_000


@dataclass(frozen=True)
class HilSpec:
    """The ``[optimize]`` block: CMA-ES over device parameters (simulated human in the loop).

    Attributes
    ----------
    ranges : dict of str -> (float, float)
        Dotted scenario key -> [low, high] searched.
    generations, popsize : int
        CMA-ES generations and population over the device parameters.
    sigma : float
        Initial step as a fraction of each range (the search runs in [0, 1] per parameter).
    seed : int
        CMA-ES seed.
    generations_per_evaluation : int
        Generations of the human's re-optimisation inside each evaluation (0: fixed human).
    window_s : float or None
        Metabolic power over the last ``window_s`` of each evaluation's run (None: from
        ``measure_from`` to the end).
    noise_percent, noise_W : float
        Standard deviations of the multiplicative (% of the value) and additive (W) Gaussian
        noise of the measured metabolic power.
    noise_seed : int
        Seed of the noise (evaluation k draws from ``numpy.random.default_rng([noise_seed, k])``).
    minutes_per_evaluation : float or None
        Protocol minutes one evaluation (condition) costs; None: its simulated walking time.
    speed_tolerance_percent : float or None
        A treadmill protocol walks every condition at one speed: an evaluation whose mean
        speed differs from the unassisted gait's by more than this scores as a fall (its
        lower power would be a slower walk, not a saving). None: not checked.
    """

    ranges: dict[str, tuple[float, float]]
    generations: int = 8
    popsize: int = 6
    sigma: float = 0.3
    seed: int = 1
    generations_per_evaluation: int = 2
    window_s: float | None = None
    noise_percent: float = 0.0
    noise_W: float = 0.0
    noise_seed: int = 1
    minutes_per_evaluation: float | None = None
    speed_tolerance_percent: float | None = None


@dataclass(frozen=True)
class StudySpec:
    """A validated study file (see the module docstring for the keys)."""

    source: str
    text: str
    name: str
    description: str
    scenario: str
    params: str | None
    model: str | None
    human: str
    duration: float | None
    measure_from_s: float
    mode: str
    generations: int
    popsize: int
    sigma: float
    seed: int
    objective: str
    warm_start: str
    adapted_baseline: str = "base"
    weights: dict[str, float] = field(default_factory=dict)
    fixed: dict[str, Any] = field(default_factory=dict)
    grid: dict[str, list[Any]] = field(default_factory=dict)
    optimize: HilSpec | None = None

    @property
    def varied_keys(self) -> list[str]:
        """The dotted keys a point varies (the first columns of ``study.csv``)."""
        return list(self.optimize.ranges) if self.optimize is not None else list(self.grid)

    @property
    def humans(self) -> list[str]:
        """The human modes run at each point, in their row order."""
        return ["fixed", "adapted"] if self.human == "both" else [self.human]

    def grid_points(self) -> list[dict[str, Any]]:
        """Every combination of the grid's values (the last key varies fastest)."""
        keys = list(self.grid)
        return [dict(zip(keys, combo, strict=True))
                for combo in itertools.product(*(self.grid[k] for k in keys))]

    def overrides(self, point: dict[str, Any]) -> dict[str, Any]:
        """The dotted scenario overrides of a point: ``[set]`` then the point's values."""
        return {**self.fixed, **point}


def _pkg_dir() -> Path:
    return Path(str(resources.files("exogait") / "studies"))


def list_studies() -> list[str]:
    """Names of the example studies shipped with the package."""
    return sorted(p.stem for p in _pkg_dir().glob("*.toml"))


def study_path(name_or_path: str | Path) -> Path:
    """A shipped study's file by name, or the path given."""
    s = str(name_or_path)
    p = Path(s)
    if p.suffix == ".toml" or p.exists():
        return p
    q = _pkg_dir() / f"{s}.toml"
    if not q.exists():
        raise ExogaitError(f"unknown study {s!r} (shipped: {', '.join(list_studies())}; or "
                           f"give a path to a .toml file)")
    return q


def _int(d: dict, key: str, where: str, default: int, lo: int, hi: int, prefix: str = "") -> int:
    v = d.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise ExogaitError(f"{where}: {prefix}{key}: expected a whole number in [{lo}, {hi}], "
                           f"got {v!r:.60}")
    return int(v)


def _choice(d: dict, key: str, where: str, default: str, choices: tuple[str, ...]) -> str:
    import difflib

    v = d.get(key, default)
    if v not in choices:
        close = difflib.get_close_matches(str(v), choices, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ExogaitError(f"{where}: {key}: expected one of {', '.join(choices)}, got "
                           f"{v!r:.60}{hint}")
    return str(v)


def _str(d: dict, key: str, where: str, default: str | None) -> str | None:
    v = d.get(key, default)
    if v is not None and (not isinstance(v, str) or not v.strip() or len(v) > 1024):
        raise ExogaitError(f"{where}: {key}: expected a name or path, got {v!r:.60}")
    return v


def _relative(v: str | None, base: Path, suffixes: tuple[str, ...]) -> str | None:
    """A path relative to the study file when it names a file; a shipped name otherwise."""
    if v is None:
        return None
    p = Path(v)
    if p.is_absolute() or not (p.suffix in suffixes or (base / p).exists()):
        return v
    return str((base / p).resolve())


def _scalar(v: Any, where: str, key: str) -> Any:
    if isinstance(v, list) and v and not any(isinstance(x, list | dict) for x in v):
        return [_scalar(x, where, f"{key}[{i}]") for i, x in enumerate(v)]
    if isinstance(v, bool | str):
        return v
    if isinstance(v, int | float):
        if not math.isfinite(float(v)):
            raise ExogaitError(f"{where}: {key}: must be finite, got {v!r}")
        return v
    raise ExogaitError(f"{where}: {key}: expected a number, string, boolean or a list of them, "
                       f"got {v!r:.60}")


def _dotted(key: str, where: str, table: str) -> str:
    parts = key.split(".")
    if not key or not all(p.strip() for p in parts):
        raise ExogaitError(f"{where}: {table}.{key!r}: not a dotted scenario key (e.g. "
                           f"\"exoskeleton.peak_force\")")
    return key


def load_study(name_or_path: str | Path, text: str | None = None) -> StudySpec:
    """Read and validate a study file (a shipped name or a path).

    ``text``: the file's content as given (a resumed study reads its own copy); relative
    paths in it are still taken from the file's folder.

    Raises
    ------
    ExogaitError
        One line naming the file, the key and the value.
    """
    p = study_path(name_or_path)
    if text is None:
        text = read_text(p, "study")
    d = parse_toml(text, str(p))
    where = str(p)
    reject_unknown(d, TOP_KEYS, where)
    base = p.resolve().parent
    name = d.get("name", p.stem)
    desc = d.get("description", "")
    if not isinstance(name, str) or not isinstance(desc, str):
        raise ExogaitError(f"{where}: name / description: expected strings")
    if "scenario" not in d:
        raise ExogaitError(f"{where}: scenario: missing value (required; e.g. scenario = "
                           f"\"flat-1.0\")")
    scenario = _relative(_str(d, "scenario", where, None), base, (".toml",))
    params = _relative(_str(d, "params", where, None), base, (".params",))
    model = _relative(_str(d, "model", where, None), base, (".toml",))
    human = _choice(d, "human", where, "fixed", HUMANS)
    duration = None if "duration" not in d else number(d, "duration", where, unit="s", lo=0.0,
                                                       hi=600.0, lo_open=True)
    measure_from = number(d, "measure_from", where, unit="s", default=0.0, lo=0.0, hi=600.0)
    mode = _choice(d, "mode", where, "fast", MODES)
    generations = _int(d, "generations", where, 150, 1, 10**6)
    popsize = _int(d, "popsize", where, 13, 2, 10000)
    sigma = number(d, "sigma", where, default=0.01, lo=0.0, hi=10.0, lo_open=True)
    seed = _int(d, "seed", where, 1, 0, 2**31 - 1)
    objective = _str(d, "objective", where, "human")
    objective = _relative(objective, base, (".toml",)) or "human"
    warm_start = _choice(d, "warm_start", where, "nearest", WARM_STARTS)
    adapted_baseline = _choice(d, "adapted_baseline", where, "base", ADAPTED_BASELINES)
    weights = _weights(d.get("weights", {}), where, objective)
    fixed_t = d.get("set", {})
    if not isinstance(fixed_t, dict):
        raise ExogaitError(f"{where}: set: expected a table of dotted keys")
    fixed = {_dotted(k, where, "set"): _scalar(v, where, f"set.{k}") for k, v in
             _flat(fixed_t).items()}
    has_grid, has_opt = "grid" in d, "optimize" in d
    if has_grid == has_opt:
        raise ExogaitError(f"{where}: expected exactly one of [grid] (values to sweep) and "
                           f"[optimize] (ranges to search), got "
                           f"{'both' if has_grid else 'neither'}")
    grid: dict[str, list[Any]] = {}
    hil = None
    if has_grid:
        g = d["grid"]
        if not isinstance(g, dict) or not g:
            raise ExogaitError(f"{where}: grid: expected a table of dotted keys -> lists of "
                               f"values")
        n = 1
        for k, vals in _flat(g).items():
            _dotted(k, where, "grid")
            if k in fixed:
                raise ExogaitError(f"{where}: grid.{k}: also in [set]; give it in one of them")
            if not isinstance(vals, list) or not vals:
                raise ExogaitError(f"{where}: grid.{k}: expected a non-empty list of values, "
                                   f"got {vals!r:.60}")
            grid[k] = [_scalar(v, where, f"grid.{k}[{i}]") for i, v in enumerate(vals)]
            if len(set(map(repr, grid[k]))) != len(grid[k]):
                raise ExogaitError(f"{where}: grid.{k}: a value is repeated ({vals!r:.60})")
            n *= len(vals)
        if n > MAX_POINTS:
            raise ExogaitError(f"{where}: grid: {n} points, more than {MAX_POINTS}")
    else:
        if human == "both":
            raise ExogaitError(f"{where}: human: \"both\" is for a [grid]; an [optimize] study "
                               f"runs one human (\"fixed\" or \"adapted\")")
        hil = _hil(d["optimize"], where, fixed, human)
    spec = StudySpec(source=where, text=text, name=name, description=desc,
                     scenario=scenario,  # type: ignore[arg-type]
                     params=params, model=model, human=human, duration=duration,
                     measure_from_s=measure_from, mode=mode, generations=generations,
                     popsize=popsize, sigma=sigma, seed=seed, objective=objective,
                     warm_start=warm_start, adapted_baseline=adapted_baseline,
                     weights=weights, fixed=fixed, grid=grid,
                     optimize=hil)
    check_points(spec)
    return spec


def _flat(t: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"exoskeleton": {"peak_force": [..]}}`` (TOML's own dotted keys) as dotted keys."""
    out: dict[str, Any] = {}
    for k, v in t.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flat(v, f"{key}."))
        else:
            out[key] = v
    return out


def _hil(t: Any, where: str, fixed: dict[str, Any], human: str) -> HilSpec:
    if not isinstance(t, dict):
        raise ExogaitError(f"{where}: optimize: expected a table")
    flat = _flat(t)
    ranges: dict[str, tuple[float, float]] = {}
    opts: dict[str, Any] = {}
    for k, v in flat.items():
        if "." in k:
            if k in fixed:
                raise ExogaitError(f"{where}: optimize.{k}: also in [set]; give it in one of "
                                   f"them")
            ok = (isinstance(v, list) and len(v) == 2 and all(
                isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
                for x in v) and v[0] < v[1])
            if not ok:
                raise ExogaitError(f"{where}: optimize.{k}: expected [low, high] with finite "
                                   f"low < high, got {v!r:.60}")
            ranges[k] = (float(v[0]), float(v[1]))
        else:
            opts[k] = v
    reject_unknown(opts, OPTIMIZE_OPTIONS, where, "optimize.")
    if not ranges:
        raise ExogaitError(f"{where}: optimize: no parameter range (give e.g. "
                           f"\"exoskeleton.peak_torque\" = [0.0, 20.0])")
    w = f"{where}: optimize"
    gpe = _int(opts, "generations_per_evaluation", where, 2 if human == "adapted" else 0, 0,
               10**6, "optimize.")
    if human == "fixed" and gpe:
        raise ExogaitError(f"{where}: optimize.generations_per_evaluation: must be 0 with "
                           f"human = \"fixed\" (got {gpe})")
    if human == "adapted" and not gpe:
        raise ExogaitError(f"{where}: optimize.generations_per_evaluation: must be >= 1 with "
                           f"human = \"adapted\" (or set human = \"fixed\")")
    return HilSpec(
        ranges=ranges,
        generations=_int(opts, "generations", where, 8, 1, 10**5, "optimize."),
        popsize=_int(opts, "popsize", where, 6, 2, 1000, "optimize."),
        sigma=number(opts, "sigma", w, default=0.3, lo=0.0, hi=1.0, lo_open=True),
        seed=_int(opts, "seed", where, 1, 0, 2**31 - 1, "optimize."),
        generations_per_evaluation=gpe,
        window_s=None if "window" not in opts else number(opts, "window", w, unit="s",
                                                          lo=0.0, hi=600.0, lo_open=True),
        noise_percent=number(opts, "noise_percent", w, unit="%", default=0.0, lo=0.0,
                             hi=100.0),
        noise_W=number(opts, "noise_W", w, unit="W", default=0.0, lo=0.0, hi=1e4),
        noise_seed=_int(opts, "noise_seed", where, 1, 0, 2**31 - 1, "optimize."),
        minutes_per_evaluation=None if "minutes_per_evaluation" not in opts else number(
            opts, "minutes_per_evaluation", w, unit="min", lo=0.0, hi=1e4, lo_open=True),
        speed_tolerance_percent=None if "speed_tolerance_percent" not in opts else number(
            opts, "speed_tolerance_percent", w, unit="%", lo=0.0, hi=100.0, lo_open=True),
    )


def check_points(spec: StudySpec) -> None:
    """Load the scenario of every point (the corners of an ``[optimize]`` box) once, so a
    bad key or value fails before anything runs, naming the study file and the point."""
    from exogait.scenario import load_scenario

    if spec.optimize is not None:
        keys = list(spec.optimize.ranges)
        points = [dict(zip(keys, c, strict=True)) for c in
                  itertools.product(*(spec.optimize.ranges[k] for k in keys))]
        if len(points) > 64:
            points = points[:1] + points[-1:]
    else:
        points = spec.grid_points()
    for pt in points:
        try:
            scen = load_scenario(spec.scenario, spec.overrides(pt))
        except ExogaitError as e:
            shown = ", ".join(f"{k} = {v!r}" for k, v in pt.items())
            raise ExogaitError(f"{spec.source}: point {shown}: {e}") from None
    if spec.duration is None:
        end = scen.duration
    else:
        end = spec.duration
    if spec.measure_from_s >= end:
        raise ExogaitError(f"{spec.source}: measure_from: must be below the duration "
                           f"({end:g} s), got {spec.measure_from_s:g} s")
    hil = spec.optimize
    if hil is not None and hil.window_s is not None and hil.window_s > end:
        raise ExogaitError(f"{spec.source}: optimize.window: must be at most the duration "
                           f"({end:g} s), got {hil.window_s:g} s")


def _weights(t: Any, where: str, objective: str) -> dict[str, float]:
    """``[weights]``: term name -> weight >= 0, each a term of the study's objective."""
    from exogait.optimize.objectives import load_objective

    if not isinstance(t, dict):
        raise ExogaitError(f"{where}: weights: expected a table of term names -> weights")
    if not t:
        return {}
    names = [term.name for term in load_objective(objective).terms]
    reject_unknown(t, names, where, "weights.")
    return {k: number(t, k, where, lo=0.0, hi=1e12, prefix="weights.") for k in t}
