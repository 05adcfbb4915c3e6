"""Fuzzed input files: every mutation of the scenario, parameter, initial-state and model files
is either a one-line error with exit status 2 and no output folder, or a run with finite
outputs (strict-JSON summary, finite time series). A seeded mutator, 320 cases a run.
"""

from __future__ import annotations

import json
import math
import os
import random
import re
import shutil
import signal
from importlib import resources
from pathlib import Path

import pytest

N_CASES = 320
SEED = int(os.environ.get("EXOGAIT_FUZZ_SEED", "8"))
WEIRD_VALUES = ["1e400", "1" + "0" * 400, "-1", "0", "nan", "inf", "-inf", "1e30", '"x"', "true",
                "[]", "1e-300", "3", "-1e9", "0.5", "[1.0, 2.0]", "{}", "1e9", '""', "-0.0"]


def _pkg(sub: str, name: str) -> Path:
    return Path(str(resources.files("exogait") / sub / name))


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> dict[str, str]:
    """Texts of the four input files, the scenario naming the other copies by path."""
    scen = _pkg("scenarios", "flat-1.0.toml").read_text()
    scen = scen.replace('initial_state = "gait10"', 'initial_state = "init.toml"')
    scen = scen.replace('params = "flat-1.0"', 'params = "walk.params"')
    # the shipped file's own [controller] table, with the delays spelled out as a list
    scen = scen[:scen.index("\n[controller]")]
    scen += ('\n[controller]\ndelays = [0.02, 0.01, 0.005]\n'
             'variant = "gh2010_load_balance"\nload_threshold = 0.1\n')
    return {"scenario.toml": scen,
            "walk.params": _pkg("params", "flat-1.0.params").read_text(),
            "init.toml": _pkg("model", "init_gait10.toml").read_text(),
            "model.toml": _pkg("model", "h0914_exo.toml").read_text()}


def _typo(word: str, rng: random.Random) -> str:
    if len(word) < 2:
        return word + "x"
    i = rng.randrange(len(word) - 1)
    op = rng.randrange(3)
    if op == 0:
        return word[:i] + word[i + 1] + word[i] + word[i + 2:]
    if op == 1:
        return word[:i] + word[i + 1:]
    return word[:i] + rng.choice("aeioux_") + word[i:]


def mutate(text: str, rng: random.Random) -> tuple[bytes, str]:
    """One random mutation of a file's text; returns the bytes and what was done."""
    lines = text.splitlines(keepends=True)
    op = rng.randrange(11)
    if op == 0 and lines:
        i = rng.randrange(len(lines))
        return "".join(lines[:i] + lines[i + 1:]).encode(), f"delete line {i + 1}"
    if op == 1:
        i = rng.randrange(len(text) + 1)
        return text[:i].encode(), f"truncate at {i}"
    if op in (2, 3):
        nums = list(re.finditer(r"(?<![\w.])-?\d+(\.\d+)?([eE][-+]?\d+)?(?![\w.])", text))
        if nums:
            m = rng.choice(nums)
            v = rng.choice(WEIRD_VALUES)
            return (text[:m.start()] + v + text[m.end():]).encode(), \
                f"number {m.group()!r} -> {v[:20]!r}"
    if op == 4:
        keys = list(re.finditer(r"^([A-Za-z_][\w]*)\s*=", text, re.M))
        if keys:
            m = rng.choice(keys)
            k = _typo(m.group(1), rng)
            return (text[:m.start(1)] + k + text[m.end(1):]).encode(), \
                f"key {m.group(1)!r} -> {k!r}"
    if op == 5:
        heads = [i for i, ln in enumerate(lines) if ln.startswith("[")] or [0]
        i = rng.choice(heads)
        new = lines[:i + 1] + [f"{rng.choice(['gravty', 'bogus', 'speed', 'mass2'])} = 1.62\n"] \
            + lines[i + 1:]
        return "".join(new).encode(), f"unknown key after line {i + 1}"
    if op == 6:
        i = rng.randrange(len(text) + 1)
        return text[:i].encode() + b"\xff\xfe\x80" + text[i:].encode(), f"bad bytes at {i}"
    if op == 7 and lines:
        i = rng.randrange(len(lines))
        return "".join(lines[:i + 1] + lines[i:]).encode(), f"duplicate line {i + 1}"
    if op == 8:
        n = rng.choice([20, 1000, 100_000])
        return (text + f"\ndeep = {'[' * n}{']' * n}\n").encode(), f"nesting {n}"
    if op == 9:
        n = rng.choice([5000, 100_000])
        key = rng.choice(["initial_state", "name", "params", "controller"])
        return (f'{key} = "{"a" * n}"\n' + text).encode(), f"{key} of {n} characters"
    i = rng.randrange(max(len(text), 1))
    c = rng.choice("=[]{}\"'#\n.-,0x")
    return (text[:i] + c + text[i + 1:]).encode(), f"char {i} -> {c!r}"


def _finite_json(v) -> bool:
    if isinstance(v, float):
        return math.isfinite(v)
    if isinstance(v, dict):
        return all(_finite_json(x) for x in v.values())
    if isinstance(v, list):
        return all(_finite_json(x) for x in v)
    return True


def _reject_constant(c: str):
    raise ValueError(f"non-standard JSON constant {c}")


@pytest.fixture
def restore_signals():
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    from exogait import interrupts

    for s, h in saved.items():
        signal.signal(s, h)
    interrupts._installed = False


def test_fuzzed_input_files(tmp_path, base, capsys, restore_signals):
    from exogait.cli import main

    rng = random.Random(SEED)
    names = list(base)
    outcomes = {"error": 0, "run": 0}
    for case in range(N_CASES):
        d = tmp_path / f"c{case}"
        d.mkdir()
        target = names[case % len(names)]
        for n, text in base.items():
            (d / n).write_text(text)
        data, what = mutate(base[target], rng)
        (d / target).write_bytes(data)
        out = d / "out"
        label = f"case {case} (seed {SEED}): {target}: {what}"
        capsys.readouterr()
        try:
            main(["simulate", "--scenario", str(d / "scenario.toml"), "--model",
                  str(d / "model.toml"), "--duration", "0.2", "--out", str(out), "--quiet"])
            code = 0
        except SystemExit as e:
            code = e.code
        except BaseException as e:  # a traceback is a failure of the test
            pytest.fail(f"{label}: {type(e).__name__}: {e}")
        err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
        if code == 2:
            assert len(err) == 1 and err[0].startswith("exogait: error: "), (label, err)
            assert not out.exists(), label
            outcomes["error"] += 1
        else:
            assert code == 0, (label, code, err)
            summary = json.loads((out / "summary.json").read_text(),
                                 parse_constant=_reject_constant)
            assert _finite_json(summary), label
            rows = (out / "timeseries.csv").read_text().splitlines()[1:]
            assert rows and all(math.isfinite(float(v)) for r in rows for v in r.split(",")), \
                label
            outcomes["run"] += 1
        leftovers = [n for n in os.listdir(d) if n.startswith(".")]
        assert leftovers == [], (label, leftovers)
        shutil.rmtree(d)
    print(outcomes)
    # the mutator must exercise both outcomes
    assert outcomes["error"] > 100 and outcomes["run"] > 10, outcomes
