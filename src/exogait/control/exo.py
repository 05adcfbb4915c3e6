"""Exoskeleton controllers: what cable force each motor commands.

Built in (compiled into the simulation loop, no Python per step):

* ``transparent``: zero force (the paper's validation setting);
* ``hip_extension_profile``: a gait-phase-triggered hip-extension assistance. At each heel strike
  of a leg (its phase enters early stance from a swing phase) a gait cycle starts; at cycle
  fraction p (percent, from the last stride's duration, ``stride_time`` before the first one) the
  cable force is ``peak_force * sin^2(pi (p - onset) / duration)`` for onset <= p <= onset +
  duration, else 0.

Your own. Write a class with the small interface of :class:`ExoController` and name it in the
scenario as ``controller = "package.module:ClassName"`` (importable; other keys of the
``[exoskeleton]`` table are passed to its constructor). It is called once per control step
(5 ms) with the time, the gait phase of each leg and a dict of sensor values, and returns the two
cable forces (N, right and left; clipped to [0, max_force] of the model):

.. code-block:: python

    class Constant:
        def __init__(self, force_N: float = 20.0):
            self.force = force_N

        def reset(self) -> None:
            pass

        def __call__(self, t, phases, sensors):
            return self.force, self.force

Python controllers run the compiled loop one control step at a time, so they are slower than the
built-in ones. They see the sensors and gait phases of the previous control step (5 ms earlier;
zeros and the initial phases at t = 0), as a real controller acting on its last measurement.
"""

from __future__ import annotations

import importlib
import inspect
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from exogait.engine import EXO_EXTERNAL, EXO_PROFILE, EXO_TRANSPARENT
from exogait.errors import ExogaitError


@runtime_checkable
class ExoController(Protocol):
    """Interface of a user exoskeleton controller."""

    def reset(self) -> None:
        """Called once before a simulation starts."""

    def __call__(self, t: float, phases: tuple[int, int],
                 sensors: dict[str, float]) -> tuple[float, float]:
        """Cable forces (N) for the right and left motor at time t (s)."""


@dataclass
class ExoSpec:
    """A scenario's exoskeleton controller, resolved."""

    name: str
    config: np.ndarray  # float64[5] for the compiled loop
    python: ExoController | None = None
    options: dict[str, Any] = field(default_factory=dict)


PROFILE_DEFAULTS = {"peak_force": 100.0, "onset": 0.0, "duration": 30.0, "stride_time": 1.1}


def resolve(table: dict[str, Any], where: str) -> ExoSpec:
    """Build an :class:`ExoSpec` from a scenario's ``[exoskeleton]`` table."""
    opts = dict(table)
    name = opts.pop("controller", "transparent")
    if not isinstance(name, str):
        raise ExogaitError(f"{where}: exoskeleton.controller: expected a name, got {name!r}")
    if name == "transparent":
        if opts:
            raise ExogaitError(f"{where}: exoskeleton: unknown keys for 'transparent': "
                               f"{', '.join(sorted(opts))}")
        return ExoSpec(name, np.array([EXO_TRANSPARENT, 0.0, 0.0, 1.0, 1.0]))
    if name == "hip_extension_profile":
        vals = dict(PROFILE_DEFAULTS)
        for k, v in opts.items():
            if k not in PROFILE_DEFAULTS:
                raise ExogaitError(f"{where}: exoskeleton.{k}: unknown key for "
                                   f"'hip_extension_profile' (known: "
                                   f"{', '.join(PROFILE_DEFAULTS)})")
            if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
                raise ExogaitError(f"{where}: exoskeleton.{k}: expected a finite number, "
                                   f"got {v!r}")
            vals[k] = float(v)
        if vals["peak_force"] < 0:
            raise ExogaitError(f"{where}: exoskeleton.peak_force: must be >= 0, "
                               f"got {vals['peak_force']!r}")
        for k in ("duration", "stride_time"):
            if vals[k] <= 0:
                raise ExogaitError(f"{where}: exoskeleton.{k}: must be > 0, got {vals[k]!r}")
        cfg = np.array([EXO_PROFILE, vals["peak_force"], vals["onset"], vals["duration"],
                        vals["stride_time"]])
        return ExoSpec(name, cfg, options=vals)
    if ":" in name:
        mod, _, cls = name.partition(":")
        try:
            obj = getattr(importlib.import_module(mod), cls)
        except (ImportError, AttributeError) as e:
            raise ExogaitError(f"{where}: exoskeleton.controller: cannot import {name!r} "
                               f"({e})") from None
        try:
            ctrl = obj(**opts) if inspect.isclass(obj) else obj
        except TypeError as e:
            raise ExogaitError(f"{where}: exoskeleton: {name}: {e}") from None
        if not callable(ctrl):
            raise ExogaitError(f"{where}: exoskeleton.controller: {name!r} is not callable")
        return ExoSpec(name, np.array([EXO_EXTERNAL, 0.0, 0.0, 1.0, 1.0]), python=ctrl,
                       options=opts)
    raise ExogaitError(f"{where}: exoskeleton.controller: unknown controller {name!r} (built in: "
                       f"transparent, hip_extension_profile; or 'module:Class')")
