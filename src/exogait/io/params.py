"""Read and write the reflex parameters (the paper's ``w`` and the later variants') as a small
text file.

Format: one ``name = value`` per line, in any order; ``#`` starts a comment (whole line or after
the value); blank lines are ignored. Every one of the paper's 29 names
(:data:`exogait.control.reflex.PAPER_PARAM_NAMES`) must appear exactly once, with a finite
number; the placement variants' 9, the ``gh2010_pushoff`` variant's 2, the
``gh2010_sol_length`` variant's 2, the ``gh2010_speed_trigger`` variant's 4, the
``gh2010_vasti_late`` variant's 1, the ``gh2010_speed_lean`` variant's 2 and the initial
posture's 7 offsets (``offset_*``, decisions.md D71) may appear (at most once each) and take
their initial
values when left out, so the parameter files of the other variants stay as they are.
Angles are in rad in the reference (OpenSim) convention; see :mod:`exogait.control.reflex`.

Errors are :class:`exogait.errors.ExogaitError` with a one-line message naming the file, the line
number and key where there is one, and the offending value.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Mapping
from importlib import resources
from pathlib import Path

from exogait.control.reflex import (
    INITIAL_PARAMS,
    PAPER_PARAM_NAMES,
    PARAM_NAMES,
    PARAM_UNITS,
    PARAMETER_TABLES,
)
from exogait.errors import ExogaitError

#: bounds on a parameter file: its size and the magnitude of a value
MAX_PARAMS_BYTES = 1_000_000
MAX_PARAM_MAGNITUDE = 1000.0

INITIAL_PARAMS_RESOURCE = "params/initial.params"
"""Location of the shipped initial parameter file inside the ``exogait`` package."""

INITIAL_HEADER = """\
exogait reflex parameters: the 29 parameters w of the paper's eqs. (1)-(8).
Initial values: Geyer & Herr (2010) as in SCONE's ControllerGH2010 (decisions.md D17).

Format: one 'name = value' per line; '#' starts a comment. All 29 names are required
(the placement variants' 9, the gh2010_pushoff variant's 2, the gh2010_sol_length
variant's 2, the gh2010_speed_trigger variant's 4, the gh2010_vasti_late variant's 1, the
gh2010_speed_lean variant's 2 and the initial posture's 7 offsets offset_*, rad added to the
initial pelvis tilt and joint angles (decisions.md D71), are optional: initial values when left
out).
Units: SI. Gains K_L*, K_F* and constants C* are dimensionless (normalized lengths
l_M/l_opt and forces F_T/F_opt; excitations in [0, 1]); K_q* in 1/rad; K_dq* in s/rad;
l0_* are normalized fiber lengths l_M/l_opt. All gains are positive (the speed trigger's
K_*_TR and K_V_UB excepted: signed, decisions.md D67, D70); the equations carry signs.

Angle conventions (reference/OpenSim model):
  q0_UB            reference upper-body angle = pelvis_tilt, rad; positive = trunk leaning
                   BACKWARD, so -0.105 is 0.105 rad (6.0 deg) of forward lean. HAM and GLU
                   excite more when the trunk pitches forward of q0_UB, stance ILI when it
                   pitches backward. The swing ILI term also uses q0_UB (decisions.md D11).
  q_knee_threshold knee FLEXION threshold, rad, positive (0.1745 = 10 deg): FEM force feedback
                   is off (xi = 0) while the knee is flexed less than this AND extending."""


def _fmt_value(x: float) -> str:
    """Shortest text that reads back to exactly ``x``."""
    return repr(float(x))


def format_params(params: Mapping[str, float], header: str = "") -> str:
    """Text of a parameter file.

    Parameters
    ----------
    params : Mapping[str, float]
        The paper's 29 parameter names, each with a finite number, and any of the later
        variants' (initial values when left out; a table is written only when one of its
        values differs from its initial value).
    header : str
        Free text written as ``#`` comment lines at the top (may span lines).

    Returns
    -------
    str
        The file text, parameters in :data:`PARAM_NAMES` order, each with its unit as a comment.

    Raises
    ------
    ExogaitError
        On an unknown or missing name or a non-numeric or non-finite value.
    """
    _validate_mapping(params, "parameters")
    lines: list[str] = []
    if header:
        for h in header.splitlines():
            lines.append(f"# {h}".rstrip())
        lines.append("")
    names: list[str] = list(PAPER_PARAM_NAMES)
    for table in PARAMETER_TABLES[1:]:
        # a variant's own table at its initial values is left out: older files read the same
        if any(float(params.get(r[0], r[2])) != r[2] for r in table):
            names += [r[0] for r in table]
    width = max(len(n) for n in names)
    for name in names:
        value = _fmt_value(float(params.get(name, INITIAL_PARAMS[name])))
        lines.append(f"{name:<{width}} = {value:<20}  # {PARAM_UNITS[name]}")
    return "\n".join(lines) + "\n"


def initial_params_text() -> str:
    """Text of the shipped initial parameter file (``params/initial.params``)."""
    return format_params(INITIAL_PARAMS, INITIAL_HEADER)


def initial_params() -> dict[str, float]:
    """Read the initial parameters shipped with the package (``params/initial.params``)."""
    ref = resources.files("exogait").joinpath(INITIAL_PARAMS_RESOURCE)
    with resources.as_file(ref) as path:
        return read_params(path)


def _validate_mapping(params: Mapping[str, float], where: str) -> None:
    """Raise ExogaitError unless ``params`` has the paper's 29 names (and maybe the later
    variants') with finite numbers."""
    for name in params:
        if name not in PARAM_NAMES:
            raise ExogaitError(f"{where}: unknown parameter {name!r} = {params[name]!r}")
    missing = [n for n in PAPER_PARAM_NAMES if n not in params]
    if missing:
        raise ExogaitError(f"{where}: missing parameter(s): {', '.join(missing)}")
    for name in PARAM_NAMES:
        value = params.get(name, INITIAL_PARAMS[name])
        if isinstance(value, bool):
            raise ExogaitError(f"{where}: {name} = {value!r} is not a number")
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise ExogaitError(f"{where}: {name} = {value!r} is not a number") from None
        if not math.isfinite(x):
            raise ExogaitError(f"{where}: {name} = {value!r} is not finite")


def read_params(path: str | os.PathLike[str]) -> dict[str, float]:
    """Read a parameter file.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    dict[str, float]
        Every parameter, in :data:`PARAM_NAMES` order (the later variants' at their initial
        values where the file leaves them out).

    Raises
    ------
    ExogaitError
        Missing or unreadable file; a line that is not ``name = value``; an unknown or duplicate
        name; a non-numeric or non-finite value; missing names (all listed).
    """
    p = Path(path)
    try:
        with p.open("rb") as f:
            blob = f.read(MAX_PARAMS_BYTES + 1)
        if len(blob) > MAX_PARAMS_BYTES:
            raise ExogaitError(f"{p}: parameter file larger than {MAX_PARAMS_BYTES} bytes")
        text = blob.decode("utf-8-sig")
    except FileNotFoundError:
        raise ExogaitError(f"{p}: parameter file not found") from None
    except IsADirectoryError:
        raise ExogaitError(f"{p}: is a directory, not a parameter file") from None
    except UnicodeDecodeError as e:
        raise ExogaitError(
            f"{p}: cannot read parameter file: not UTF-8 text ({e.reason})"
        ) from None
    except OSError as e:
        raise ExogaitError(f"{p}: cannot read parameter file: {e.strerror or e}") from None

    values: dict[str, float] = {}
    first_line: dict[str, int] = {}
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        name, sep, value = line.partition("=")
        name = name.strip()
        value = value.strip()
        if not sep or not name or not value:
            raise ExogaitError(f"{p}:{lineno}: expected 'name = value', got "
                               f"{raw.strip()[:60]!r}")
        if name not in PARAM_NAMES:
            from exogait.io.validate import suggest

            raise ExogaitError(f"{p}:{lineno}: unknown parameter {name[:40]!r} = "
                               f"{value[:40]!r}{suggest(name, PARAM_NAMES)}")
        if name in first_line:
            raise ExogaitError(
                f"{p}:{lineno}: duplicate parameter {name!r} = {value!r}"
                f" (first set on line {first_line[name]})"
            )
        try:
            x = float(value)
        except ValueError:
            raise ExogaitError(f"{p}:{lineno}: {name} = {value[:40]!r} is not a number") \
                from None
        if not math.isfinite(x):
            raise ExogaitError(f"{p}:{lineno}: {name} = {value[:40]!r} is not finite")
        if abs(x) > MAX_PARAM_MAGNITUDE:
            raise ExogaitError(f"{p}:{lineno}: {name} = {value[:40]!r}: must be within "
                               f"+-{MAX_PARAM_MAGNITUDE:g} ({PARAM_UNITS[name]})")
        values[name] = x
        first_line[name] = lineno

    missing = [n for n in PAPER_PARAM_NAMES if n not in values]
    if missing:
        raise ExogaitError(f"{p}: missing parameter(s): {', '.join(missing)}")
    return {n: values.get(n, INITIAL_PARAMS[n]) for n in PARAM_NAMES}


def write_params(
    path: str | os.PathLike[str], params: Mapping[str, float], header: str = ""
) -> None:
    """Write a parameter file atomically (temporary file in the same directory, then replace).

    Parameters
    ----------
    path : str or os.PathLike
        Destination file; its directory must exist.
    params : Mapping[str, float]
        The paper's 29 parameter names, each with a finite number, and any of the later
        variants' (initial values when left out; a table is written only when one of its
        values differs from its initial value).
    header : str
        Free text written as ``#`` comment lines at the top.

    Raises
    ------
    ExogaitError
        On invalid parameters (nothing is written) or when the file cannot be written.
    """
    p = Path(path)
    _validate_mapping(params, str(p))
    text = format_params(params, header)
    directory = p.parent if str(p.parent) else Path(".")
    tmp_name: str | None = None
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=directory)
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        # mkstemp creates the file 0600; give it the usual permissions (or keep the old ones).
        try:
            mode = p.stat().st_mode & 0o777
        except FileNotFoundError:
            mode = 0o644
        os.chmod(tmp_name, mode)
        os.replace(tmp_name, p)
        tmp_name = None
    except OSError as e:
        raise ExogaitError(f"{p}: cannot write parameter file: {e.strerror or e}") from None
    finally:
        if tmp_name is not None:
            try:
                os.unlink(tmp_name)
            except OSError:
                pass
