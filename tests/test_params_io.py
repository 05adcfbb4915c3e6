"""Tests of the reflex parameter file: round trip, shipped initial file and every error case."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from exogait.control.reflex import (
    INITIAL_PARAMS,
    PAPER_PARAM_NAMES,
    PARAM_NAMES,
    PLACEMENT_PARAMETERS,
    PUSHOFF_PARAMETERS,
)
from exogait.errors import ExogaitError
from exogait.io import params as pio

SHIPPED = Path(pio.__file__).resolve().parents[1] / "params" / "initial.params"


def _valid_text(**override: str) -> str:
    lines = []
    for name in PAPER_PARAM_NAMES:
        lines.append(f"{name} = {override.get(name, repr(INITIAL_PARAMS[name]))}")
    return "\n".join(lines) + "\n"


def _one_line_error(exc: pytest.ExceptionInfo[ExogaitError], *parts: str) -> str:
    msg = str(exc.value)
    assert "\n" not in msg
    for p in parts:
        assert p in msg, (p, msg)
    return msg


def test_round_trip_exact(tmp_path: Path) -> None:
    params = {
        name: (i + 1) * 0.1 + 1e-13 * i - (0.5 if i % 3 else 0.0)
        for i, name in enumerate(PARAM_NAMES)
    }
    path = tmp_path / "w.params"
    pio.write_params(path, params, header="optimized\nsecond line")
    back = pio.read_params(path)
    assert back == params and list(back) == list(PARAM_NAMES)
    text = path.read_text()
    assert text.startswith("# optimized\n# second line\n")
    # Only the final file remains (temp file renamed away), readable by others.
    assert [p.name for p in tmp_path.iterdir()] == ["w.params"]
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o644


def test_write_replaces_existing(tmp_path: Path) -> None:
    path = tmp_path / "w.params"
    path.write_text("old")
    os.chmod(path, 0o600)
    pio.write_params(path, INITIAL_PARAMS)
    assert pio.read_params(path) == INITIAL_PARAMS
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600  # keeps the old permissions


def test_read_any_order_comments_blanks(tmp_path: Path) -> None:
    lines = [f"  {n}={INITIAL_PARAMS[n]!r}   # trailing comment" for n in reversed(PARAM_NAMES)]
    path = tmp_path / "x.params"
    path.write_text("# header\n\n" + "\n\n".join(lines) + "\n   # end\n")
    assert pio.read_params(path) == INITIAL_PARAMS


def test_scientific_and_negative_values(tmp_path: Path) -> None:
    path = tmp_path / "x.params"
    path.write_text(_valid_text(C2_FEM="-1.5e-2", K_L2_ILI="4"))
    d = pio.read_params(path)
    assert d["C2_FEM"] == -0.015 and d["K_L2_ILI"] == 4.0


def test_placement_parameters_optional(tmp_path: Path) -> None:
    # a file of the paper's 29 reads with the later tables' initial values; a set where one
    # value of a table differs is written with that whole table and reads back exactly
    path = tmp_path / "p.params"
    path.write_text(_valid_text())
    assert pio.read_params(path) == INITIAL_PARAMS
    pio.write_params(path, INITIAL_PARAMS)
    assert "phi0_SW" not in path.read_text() and "C_LS_SOL" not in path.read_text()
    placement = [r[0] for r in PLACEMENT_PARAMETERS]
    pushoff = [r[0] for r in PUSHOFF_PARAMETERS]
    for key, written, left_out in (("C_v_SW", placement, pushoff),
                                   ("C_LS_GAS", pushoff, placement)):
        changed = {**INITIAL_PARAMS, key: 0.123}
        pio.write_params(path, changed)
        text = path.read_text()
        assert all(f"\n{n} " in text for n in written)
        assert not any(f"\n{n} " in text for n in left_out)
        assert pio.read_params(path) == changed


def test_shipped_initial_file() -> None:
    assert SHIPPED.read_text() == pio.initial_params_text()
    assert pio.read_params(SHIPPED) == INITIAL_PARAMS
    assert pio.initial_params() == INITIAL_PARAMS
    text = SHIPPED.read_text()
    assert "q0_UB" in text and "forward lean" in text and "q_knee_threshold" in text


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.params"
    with pytest.raises(ExogaitError) as e:
        pio.read_params(path)
    _one_line_error(e, "nope.params", "not found")


def test_directory(tmp_path: Path) -> None:
    with pytest.raises(ExogaitError) as e:
        pio.read_params(tmp_path)
    _one_line_error(e, str(tmp_path))


def test_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "bin.params"
    path.write_bytes(b"K_L_TA = 1.1\n\xff\xfe\x00\n")
    with pytest.raises(ExogaitError) as e:
        pio.read_params(path)
    _one_line_error(e, "bin.params")


@pytest.mark.parametrize("bad", ["K_F_GAS 1.1", "K_F_GAS =", "= 1.1", "K_F_GAS: 1.1"])
def test_unreadable_line(tmp_path: Path, bad: str) -> None:
    text = _valid_text().replace(f"K_F_GAS = {INITIAL_PARAMS['K_F_GAS']!r}", bad)
    path = tmp_path / "bad.params"
    path.write_text(text)
    with pytest.raises(ExogaitError) as e:
        pio.read_params(path)
    line = PARAM_NAMES.index("K_F_GAS") + 1
    _one_line_error(e, "bad.params", f":{line}:", bad.strip())


def test_unknown_name(tmp_path: Path) -> None:
    path = tmp_path / "u.params"
    path.write_text(_valid_text() + "K_F_VAS = 1.15\n")
    with pytest.raises(ExogaitError) as e:
        pio.read_params(path)
    _one_line_error(e, "u.params", ":30:", "K_F_VAS", "1.15", "unknown")


def test_duplicate_name(tmp_path: Path) -> None:
    path = tmp_path / "d.params"
    path.write_text(_valid_text() + "C_HAM = 0.07\n")
    with pytest.raises(ExogaitError) as e:
        pio.read_params(path)
    first = PARAM_NAMES.index("C_HAM") + 1
    _one_line_error(e, "d.params", ":30:", "C_HAM", "0.07", "duplicate", f"line {first}")


def test_missing_names(tmp_path: Path) -> None:
    text = "\n".join(
        line for line in _valid_text().splitlines() if not line.startswith(("l0_HAM", "C_GLU "))
    )
    path = tmp_path / "m.params"
    path.write_text(text)
    with pytest.raises(ExogaitError) as e:
        pio.read_params(path)
    _one_line_error(e, "m.params", "missing", "C_GLU", "l0_HAM")


@pytest.mark.parametrize(
    ("value", "what"),
    [
        ("abc", "not a number"),
        ("1.2.3", "not a number"),
        ("nan", "not finite"),
        ("inf", "not finite"),
        ("-Infinity", "not finite"),
    ],
)
def test_bad_value(tmp_path: Path, value: str, what: str) -> None:
    path = tmp_path / "v.params"
    path.write_text(_valid_text(K_dq_GLU=value))
    with pytest.raises(ExogaitError) as e:
        pio.read_params(path)
    line = PARAM_NAMES.index("K_dq_GLU") + 1
    _one_line_error(e, "v.params", f":{line}:", "K_dq_GLU", value, what)


@pytest.mark.parametrize(
    ("change", "parts"),
    [
        ({"K_X": 1.0}, ("K_X", "unknown")),
        ({"q0_UB": float("nan")}, ("q0_UB", "nan", "not finite")),
        ({"q0_UB": "x"}, ("q0_UB", "'x'", "not a number")),
        ({"q0_UB": True}, ("q0_UB", "True", "not a number")),
    ],
)
def test_write_rejects_bad_params(tmp_path: Path, change: dict, parts: tuple[str, ...]) -> None:
    path = tmp_path / "out.params"
    with pytest.raises(ExogaitError) as e:
        pio.write_params(path, {**INITIAL_PARAMS, **change})
    _one_line_error(e, "out.params", *parts)
    assert not path.exists() and list(tmp_path.iterdir()) == []


def test_write_rejects_missing(tmp_path: Path) -> None:
    d = dict(INITIAL_PARAMS)
    del d["K_F_HAM"]
    path = tmp_path / "out.params"
    with pytest.raises(ExogaitError) as e:
        pio.write_params(path, d)
    _one_line_error(e, "out.params", "missing", "K_F_HAM")
    assert not path.exists()


def test_write_into_missing_directory(tmp_path: Path) -> None:
    path = tmp_path / "no" / "out.params"
    with pytest.raises(ExogaitError) as e:
        pio.write_params(path, INITIAL_PARAMS)
    _one_line_error(e, "out.params", "cannot write")
