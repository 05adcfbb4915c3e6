"""Scenarios as data: target speed, slope, duration, initial state, parameters, exoskeleton.

A scenario is a small TOML file (see ``exogait/scenarios/*.toml``)::

    name = "flat-1.0"
    target_speed = 1.0        # m/s
    slope_percent = 0.0       # %, uphill positive
    duration = 10.0           # s
    initial_state = "gait10"  # shipped state name, or a path
    initial_load = 1.0        # height set so the feet carry this x body weight at t = 0
    params = "initial"        # shipped parameter set name, or a path
    search_initial_offsets = false  # true: exogait optimize also searches the initial
                              # posture's offsets (the parameter set's offset_*; D71)
    [exoskeleton]
    controller = "transparent"
    [controller]              # optional
    delays = false            # true: Geyer-Herr delays (20/10/5 ms); or [ankle, knee, hip] in s
    variant = "paper"         # reflex laws: "paper", "gh2010", ... (control/reflex.py VARIANTS)
    stance_trunk_reference = -0.105   # rad, the gh2010 variant's fixed stance reference
    fem_switch = "paper"      # vasti feedback off when the knee is nearly straight and
                              # extending ("paper", eq. 5) or nearly straight ("angle", D65;
                              # "angle_all": their constant C1_FEM off with it)
    load_threshold = 0.1      # leg loaded above this fraction of body weight (decisions.md D19)
    fall_fraction = 0.85      # fall when COM height < this x initial (decisions.md D21)
    max_step_interval = 2.0   # s; a leg with no heel strike for this long: the gait stalled
                              # (standing, or hopping on one leg), counted as a fall
    [[perturbation]]          # optional, repeatable: a push on the pelvis
    time = 5.0                # s, start
    duration = 0.2            # s
    force = 50.0              # N, along the walking direction (the ground's tangent), forward +
    [noise]                   # optional: seeded Gaussian motor noise on the reflex excitations
    excitation_sd = 0.0       # sd of a noise added to each excitation, every 5 ms (0-1)
    excitation_cv = 0.0       # sd as a fraction of the excitation itself (signal-dependent, 0-1)
    seed = 0                  # integer, 0 .. 2**63 - 1: the same seed draws the same noise

Required: ``target_speed`` (0-10 m/s) and ``[exoskeleton] controller``. Ranges: slope_percent
-100..100 %, controller.delays each 0-0.5 s, duration (0, 600] s, initial_load 0-3,
load_threshold 0-2, fall_fraction 0-1, max_step_interval (0, 60] s, noise.excitation_sd and
noise.excitation_cv 0-1, noise.seed an integer 0 .. 2**63 - 1. Unknown keys anywhere are
errors. An initial state gives all nine coordinates in ``[values]`` (angles within +-pi rad,
pelvis_tx +-100 m, pelvis_ty 0.2-2.5 m) and ``[velocities]`` (+-50 rad/s, +-10 m/s).
"""

from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from exogait.control.exo import ExoSpec, resolve
from exogait.control.reflex import (
    DEFAULT_DELAYS_S,
    FEM_SWITCHES,
    GH2010_STANCE_REFERENCE,
    VARIANTS,
)
from exogait.errors import ExogaitError
from exogait.io.validate import number, read_toml, reject_unknown

REFERENCE_COORDS = ("pelvis_tilt", "pelvis_tx", "pelvis_ty", "hip_flexion_r", "knee_angle_r",
                    "ankle_angle_r", "hip_flexion_l", "knee_angle_l", "ankle_angle_l")


@dataclass
class Scenario:
    """A validated scenario."""

    name: str
    description: str
    target_speed: float
    slope: float  # rad
    duration: float
    initial_state: dict[str, dict[str, float]]
    initial_state_name: str
    params_source: str
    exo: ExoSpec
    delays: tuple[float, float, float]
    load_threshold: float
    fall_fraction: float
    initial_load: float
    max_step_interval: float
    source: str
    raw: dict[str, Any] = field(repr=False)
    #: pushes on the pelvis: (start s, duration s, force N along the walking direction)
    perturbations: tuple[tuple[float, float, float], ...] = ()
    #: reflex-law variant: a key of control/reflex.py ``VARIANTS`` ("paper", "gh2010",
    #: "gh2010_swing", "gh2010_placement", "gh2010_plus_placement", "gh2010_pushoff",
    #: "gh2010_sol_length", "gh2010_load_balance", "gh2010_speed_trigger",
    #: "gh2010_vasti_late", "gh2010_speed_lean", "gh2010_speed_lean_vasti"; ``excitations``)
    reflex_variant: str = "paper"
    #: stance trunk reference of the gh2010 variant, rad (pelvis_tilt convention)
    stance_trunk_reference: float = -0.105
    #: the vasti's force-feedback switch: a key of control/reflex.py ``FEM_SWITCHES``
    #: ("paper": eq. 5; "angle": the knee angle alone; "angle_all": and C1_FEM with it; D65)
    fem_switch: str = "paper"
    #: motor noise: (sd added to each excitation, sd per unit of excitation, seed); zeros: none
    noise: tuple[float, float, int] = (0.0, 0.0, 0)
    #: whether ``exogait optimize`` searches the initial posture's offsets too (D71; the
    #: offsets in the parameter set apply in every run; zero but in the flat-0.9, flat-1.1
    #: and uphill-1.0 sets)
    search_initial_offsets: bool = False


def _pkg_file(sub: str, name: str) -> Path:
    return Path(str(resources.files("exogait") / sub / name))


def list_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package."""
    d = Path(str(resources.files("exogait") / "scenarios"))
    return sorted(p.stem for p in d.glob("*.toml"))


def _read_toml(path: Path, what: str) -> dict[str, Any]:
    return read_toml(path, what)


def _num(d: dict, key: str, where: str, default: float | None = None, *, positive: bool = False,
         lo: float | None = None, hi: float | None = None, unit: str = "") -> float:
    return number(d, key, where, unit=unit, default=default, lo=0.0 if positive else lo, hi=hi,
                  lo_open=positive)


#: documented ranges of the scenario's numbers: key -> (unit, low, high, low excluded, default)
#: (default None: required)
SCENARIO_NUMBERS: dict[str, tuple[str, float, float, bool, float | None]] = {
    "target_speed": ("m/s", 0.0, 10.0, True, None),
    "slope_percent": ("%", -100.0, 100.0, False, 0.0),
    "duration": ("s", 0.0, 600.0, True, 10.0),
    "initial_load": ("x body weight", 0.0, 3.0, False, 1.0),
}
CONTROLLER_NUMBERS: dict[str, tuple[str, float, float, bool, float]] = {
    "load_threshold": ("x body weight", 0.0, 2.0, False, 0.1),
    "fall_fraction": ("x initial COM height", 0.0, 1.0, False, 0.85),
    "max_step_interval": ("s", 0.0, 60.0, True, 2.0),
}
MAX_DURATION_S = 600.0
#: longest neural delay accepted, s (the history buffer holds delay / 5 ms rows)
MAX_DELAY_S = 0.5
#: initial-state ranges: generalised coordinates (rad, pelvis_tx/ty in m) and velocities
STATE_VALUE_RANGE = {"pelvis_tx": (-100.0, 100.0, "m"), "pelvis_ty": (0.2, 2.5, "m")}
STATE_VELOCITY_RANGE = {"pelvis_tx": (-10.0, 10.0, "m/s"), "pelvis_ty": (-10.0, 10.0, "m/s")}
ANGLE_RANGE = (-math.pi, math.pi, "rad")
ANGULAR_VELOCITY_RANGE = (-50.0, 50.0, "rad/s")


def _name_or_path(v: Any, where: str, key: str) -> str:
    if not isinstance(v, str) or not v.strip():
        raise ExogaitError(f"{where}: {key}: expected a name or path, got {v!r:.60}")
    if len(v) > 1024:
        raise ExogaitError(f"{where}: {key}: name or path longer than 1024 characters")
    return v


def load_initial_state(name_or_path: str, where: str) -> dict[str, dict[str, float]]:
    """Read an initial state (reference coordinate names; values and velocities)."""
    name_or_path = _name_or_path(name_or_path, where, "initial_state")
    p = Path(name_or_path)
    if not (p.suffix == ".toml" or p.exists()):
        p = _pkg_file("model", f"init_{name_or_path}.toml")
        if not p.exists():
            raise ExogaitError(f"{where}: initial_state: unknown state {name_or_path!r}")
    d = _read_toml(p, "initial state")
    reject_unknown(d, ("values", "velocities"), str(p))
    out: dict[str, dict[str, float]] = {}
    for tab in ("values", "velocities"):
        t = d.get(tab)
        if not isinstance(t, dict):
            raise ExogaitError(f"{p}: {tab}: missing table (required)")
        reject_unknown(t, REFERENCE_COORDS, str(p), f"{tab}.")
        ranges = STATE_VALUE_RANGE if tab == "values" else STATE_VELOCITY_RANGE
        default = ANGLE_RANGE if tab == "values" else ANGULAR_VELOCITY_RANGE
        vals = {}
        for k in REFERENCE_COORDS:
            lo, hi, unit = ranges.get(k, default)
            vals[k] = number(t, k, str(p), unit=unit, lo=lo, hi=hi, prefix=f"{tab}.")
        out[tab] = vals
    return out


_TOP_KEYS = ("name", "description", "target_speed", "slope_percent", "duration",
             "initial_load", "initial_state", "params", "exoskeleton", "controller",
             "perturbation", "noise", "search_initial_offsets")
_CONTROLLER_KEYS = ("delays", "variant", "stance_trunk_reference", "fem_switch",
                    *CONTROLLER_NUMBERS)


def apply_overrides(d: dict[str, Any], overrides: dict[str, Any], where: str) -> dict[str, Any]:
    """A copy of scenario table ``d`` with dotted keys set (``exoskeleton.peak_force``).

    A key whose parent is not a table is an error naming it; unknown keys are caught by the
    scenario's validation like any key in the file.
    """
    out = copy.deepcopy(d)
    for key, value in overrides.items():
        parts = str(key).split(".")
        if not all(parts):
            raise ExogaitError(f"{where}: {key}: not a dotted key (e.g. exoskeleton.peak_force)")
        node = out
        for i, p in enumerate(parts[:-1]):
            nxt = node.setdefault(p, {})
            if not isinstance(nxt, dict):
                raise ExogaitError(f"{where}: {'.'.join(parts[:i + 1])}: is a value, not a "
                                   f"table, so {key} cannot be set")
            node = nxt
        node[parts[-1]] = value
    return out


def parse_set_options(items: tuple[str, ...] | list[str]) -> dict[str, Any]:
    """``--set KEY=VALUE`` options as dotted overrides; VALUE is read as a TOML value.

    ``--set exoskeleton.peak_force=100`` gives a number, ``--set controller.delays=true`` a
    boolean, ``--set exoskeleton.controller=hip_extension_profile`` (not valid TOML) a string.
    """
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ExogaitError(f"--set {item!r}: expected KEY=VALUE (e.g. "
                               f"exoskeleton.peak_force=100)")
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            value = text
        out[key] = value
    return out


def load_scenario(name_or_path: str | Path, overrides: dict[str, Any] | None = None,
                  **dotted: Any) -> Scenario:
    """Load a shipped scenario by name, or a scenario file by path.

    ``overrides`` / ``**dotted``: values replacing the file's, by dotted key
    (``{"exoskeleton.peak_force": 100}``, the keys of ``exogait simulate --set KEY=VALUE``).

    Unknown keys (anywhere) are errors with a "did you mean"; numbers must be finite and in
    :data:`SCENARIO_NUMBERS` / :data:`CONTROLLER_NUMBERS` ranges; ``target_speed`` and the
    ``[exoskeleton]`` table with its ``controller`` are required, so a file truncated before
    its end is an error rather than a run on defaults.
    """
    s = str(name_or_path)
    if not s.strip() or len(s) > 4096 or "\0" in s:
        raise ExogaitError(f"--scenario {s[:60]!r}: not a scenario name or file")
    p = Path(s)
    if not (p.suffix == ".toml" or p.exists()):
        p = _pkg_file("scenarios", f"{s}.toml")
        if not p.exists():
            raise ExogaitError(f"unknown scenario {s!r} (shipped: {', '.join(list_scenarios())};"
                               f" or give a path to a .toml file)")
    d = _read_toml(p, "scenario")
    where = str(p)
    extra = dict(overrides or {})
    extra.update(dotted)
    if extra:
        d = apply_overrides(d, extra, where)
    reject_unknown(d, _TOP_KEYS, where)
    name = d.get("name", p.stem)
    if not isinstance(name, str) or len(name) > 200:
        raise ExogaitError(f"{where}: name: expected a string (up to 200 characters), got "
                           f"{name!r:.60}")
    desc = d.get("description", "")
    if not isinstance(desc, str):
        raise ExogaitError(f"{where}: description: expected a string, got {desc!r:.60}")
    nums = {k: _num(d, k, where, dflt, lo=lo, hi=hi, unit=unit, positive=op)
            if op else _num(d, k, where, dflt, lo=lo, hi=hi, unit=unit)
            for k, (unit, lo, hi, op, dflt) in SCENARIO_NUMBERS.items()}
    init_name = _name_or_path(d.get("initial_state", "gait10"), where, "initial_state")
    if init_name.endswith(".toml") and not Path(init_name).is_absolute():
        init_name = str(p.parent / init_name)
    params = _name_or_path(d.get("params", "initial"), where, "params")
    if params.endswith(".params") and not Path(params).is_absolute():
        params = str(p.parent / params)
    ctl = d.get("controller", {})
    if not isinstance(ctl, dict):
        raise ExogaitError(f"{where}: controller: expected a table")
    reject_unknown(ctl, _CONTROLLER_KEYS, where, "controller.")
    search_offsets = d.get("search_initial_offsets", False)
    if not isinstance(search_offsets, bool):
        raise ExogaitError(f"{where}: search_initial_offsets: expected true or false, got "
                           f"{search_offsets!r:.60}")
    dl = ctl.get("delays", False)
    if dl is True:
        delays = tuple(DEFAULT_DELAYS_S)
    elif dl is False:
        delays = (0.0, 0.0, 0.0)
    elif (isinstance(dl, list) and len(dl) == 3 and all(
            isinstance(x, int | float) and not isinstance(x, bool) for x in dl)):
        delays = tuple(number({f"controller.delays[{i}]": x}, f"controller.delays[{i}]", where,
                              unit="s", lo=0.0, hi=MAX_DELAY_S) for i, x in enumerate(dl))
    else:
        raise ExogaitError(f"{where}: controller.delays: expected true, false or [ankle, knee, "
                           f"hip] in s (each in [0, {MAX_DELAY_S:g}]), got {dl!r:.60}")
    cnum = {k: _num(ctl, k, f"{where}: controller", dflt, lo=lo, hi=hi, unit=unit,
                    positive=op) if op else
            _num(ctl, k, f"{where}: controller", dflt, lo=lo, hi=hi, unit=unit)
            for k, (unit, lo, hi, op, dflt) in CONTROLLER_NUMBERS.items()}
    exo_t = d.get("exoskeleton")
    if exo_t is not None and not isinstance(exo_t, dict):
        raise ExogaitError(f"{where}: exoskeleton: expected a table")
    exo = resolve(exo_t, where, p.parent) if exo_t and "controller" in exo_t else None
    if "target_speed" not in d:
        raise ExogaitError(f"{where}: target_speed: missing value (required, m/s)")
    if exo is None:
        raise ExogaitError(f"{where}: exoskeleton.controller: missing (required; e.g. "
                           f"[exoskeleton] controller = \"transparent\"; is the file "
                           f"truncated?)")
    initial_state = load_initial_state(init_name, where)
    return Scenario(
        name=name, description=desc,
        target_speed=nums["target_speed"],
        slope=math.atan(nums["slope_percent"] / 100.0),
        duration=nums["duration"],
        initial_state=initial_state, initial_state_name=init_name,
        params_source=params, exo=exo, delays=delays,  # type: ignore[arg-type]
        load_threshold=cnum["load_threshold"],
        fall_fraction=cnum["fall_fraction"],
        initial_load=nums["initial_load"],
        max_step_interval=cnum["max_step_interval"],
        source=where, raw=d, perturbations=_perturbations(d.get("perturbation", []), where),
        noise=_noise(d.get("noise", {}), where),
        reflex_variant=_choice(ctl, "variant", VARIANTS, "paper", where),
        stance_trunk_reference=_num(ctl, "stance_trunk_reference", f"{where}: controller",
                                    GH2010_STANCE_REFERENCE, lo=-1.0, hi=1.0, unit="rad"),
        fem_switch=_choice(ctl, "fem_switch", FEM_SWITCHES, "paper", where),
        search_initial_offsets=search_offsets,
    )


def _choice(ctl: dict[str, Any], key: str, choices: dict[str, int], default: str,
            where: str) -> str:
    """``[controller] key``: one of the names of ``choices`` (default ``default``)."""
    v = ctl.get(key, default)
    if not isinstance(v, str) or v not in choices:
        raise ExogaitError(f"{where}: controller.{key}: expected one of "
                           f"{', '.join(choices)}, got {v!r}")
    return v


#: keys of a [[perturbation]] table: (key, unit, lower bound, upper bound)
PERTURBATION_KEYS = (("time", "s", 0.0, 1.0e6), ("duration", "s", 1.0e-9, 1.0e6),
                     ("force", "N", -1.0e4, 1.0e4))


def _perturbations(tables: Any, where: str) -> tuple[tuple[float, float, float], ...]:
    """``[[perturbation]]`` tables: a push on the pelvis along the walking direction."""
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise ExogaitError(f"{where}: perturbation: expected [[perturbation]] tables "
                           f"(time, duration, force)")
    out = []
    for i, t in enumerate(tables):
        key = f"perturbation[{i}]"
        extra = sorted(set(t) - {k for k, _, _, _ in PERTURBATION_KEYS})
        if extra:
            raise ExogaitError(f"{where}: {key}.{extra[0]}: unknown key (known: time, duration, "
                               f"force)")
        vals = []
        for k, unit, lo, hi in PERTURBATION_KEYS:
            if k not in t:
                raise ExogaitError(f"{where}: {key}.{k}: missing value ({unit})")
            vals.append(_num(t, k, f"{where}: {key}", lo=lo, hi=hi))
        out.append((vals[0], vals[1], vals[2]))
    return tuple(out)


#: keys of the [noise] table: (key, unit, upper bound); each defaults to 0, from 0 up
NOISE_KEYS = (("excitation_sd", "1 (excitation)", 1.0), ("excitation_cv", "1", 1.0))


def _noise(table: Any, where: str) -> tuple[float, float, int]:
    """The ``[noise]`` table: motor noise on the reflex excitations (``core/noise.py``)."""
    if not isinstance(table, dict):
        raise ExogaitError(f"{where}: noise: expected a [noise] table (excitation_sd, "
                           f"excitation_cv, seed), got {table!r}")
    reject_unknown(table, (*(k for k, _, _ in NOISE_KEYS), "seed"), where, "noise.")
    sd, cv = (_num(table, k, f"{where}: noise", 0.0, lo=0.0, hi=hi, unit=unit)
              for k, unit, hi in NOISE_KEYS)
    seed = table.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 63:
        raise ExogaitError(f"{where}: noise.seed: expected an integer from 0 to 2**63 - 1, "
                           f"got {seed!r}")
    return (sd, cv, seed)


def resolve_params_path(source: str) -> Path:
    """A shipped parameter set name (``params/<name>.params``) or a path."""
    p = Path(source)
    if p.suffix == ".params" or p.exists():
        return p
    q = _pkg_file("params", f"{source}.params")
    if not q.exists():
        raise ExogaitError(f"unknown parameter set {source!r} (give a path to a .params file)")
    return q
