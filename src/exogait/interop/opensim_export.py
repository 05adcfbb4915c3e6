"""Export an exogait run to OpenSim: a coordinate motion (.mot) and muscle states (.sto).

The files follow the names, units and sign conventions of the reference model
``H0914M_osim4.osim`` (the model exogait's human part is built from), so the motion plays on it
in OpenSim's GUI (File > Load Motion) and its rows can be set as coordinate values with the
``opensim`` package.

Coordinate map (exogait ``timeseries.csv`` column -> OpenSim coordinate):

=======================  ===================  ===========================================
exogait column           OpenSim coordinate   relation
=======================  ===================  ===========================================
``upper_body_lean_deg``  ``pelvis_tilt``      ``pelvis_tilt = -lean`` (tilt + = backward)
``upper_body_x_m``       ``pelvis_tx``        equal, m
``upper_body_y_m``       ``pelvis_ty``        equal, m
``<s>_hip_angle_deg``    ``hip_flexion_<s>``  equal (flexion +)
``<s>_knee_angle_deg``   ``knee_angle_<s>``   ``knee_angle = -knee flexion``
``<s>_ankle_angle_deg``  ``ankle_angle_<s>``  equal (dorsiflexion +)
=======================  ===================  ===========================================

Rotations are written in degrees with ``inDegrees=yes`` in the header, translations in m.

The muscle file (``inDegrees=no``) has three columns per muscle, named by the muscle's path in
the model and the quantity, as OpenSim 4 names state variables (``/forceset/soleus_r/activation``):
``/forceset/<muscle>/excitation``, ``/forceset/<muscle>/activation`` (dimensionless) and
``/forceset/<muscle>/tendon_force`` (N). Muscle names: TA = tib_ant, SOL = soleus,
GAS = gastroc, FEM = vasti, HAM = hamstrings, GLU = glut_max, ILI = iliopsoas; ``_r``/``_l``.
Both files are tab-separated OpenSim storage files (header ``version=1``, ``nRows``,
``nColumns``, ``inDegrees``, ``endheader``, then a ``time`` column) that ``opensim.Storage``
and ``opensim.TimeSeriesTable`` read.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from exogait import __version__
from exogait.errors import ExogaitError
from exogait.interop._io import atomic_write_text, read_run_table, require_columns
from exogait.model.loader import MUSCLES, SIDES, load_model

#: OpenSim coordinate -> (exogait column, sign, is_rotation), in the .mot column order
COORDINATE_MAP: dict[str, tuple[str, float, bool]] = {
    "pelvis_tilt": ("upper_body_lean_deg", -1.0, True),
    "pelvis_tx": ("upper_body_x_m", 1.0, False),
    "pelvis_ty": ("upper_body_y_m", 1.0, False),
}
for _s in SIDES:
    COORDINATE_MAP[f"hip_flexion_{_s}"] = (f"{_s}_hip_angle_deg", 1.0, True)
    COORDINATE_MAP[f"knee_angle_{_s}"] = (f"{_s}_knee_angle_deg", -1.0, True)
    COORDINATE_MAP[f"ankle_angle_{_s}"] = (f"{_s}_ankle_angle_deg", 1.0, True)

#: exogait muscle quantity suffix -> OpenSim column suffix
MUSCLE_QUANTITIES = {"excitation": "excitation", "activation": "activation",
                     "force_N": "tendon_force"}


def muscle_columns(reference_names: tuple[str, ...]) -> list[tuple[str, str]]:
    """(exogait column, OpenSim column) pairs of the muscle file, in file order.

    ``reference_names``: the model's OpenSim base name of each muscle (``Model.reference_names``,
    MUSCLES order; the side suffix ``_r``/``_l`` is added).
    """
    ref = dict(zip(MUSCLES, reference_names, strict=True))
    out = []
    for s in SIDES:
        for m in MUSCLES:
            path = f"/forceset/{ref[m]}_{s}"
            for q, oq in MUSCLE_QUANTITIES.items():
                out.append((f"{s}_{m}_{q}", f"{path}/{oq}"))
    return out


def coordinates_table(table: dict[str, np.ndarray]) -> tuple[list[str], np.ndarray]:
    """OpenSim coordinate columns (degrees for rotations, m for translations) from a run table.

    Parameters
    ----------
    table : dict of str to ndarray
        exogait time-series columns (as ``timeseries.csv``).

    Returns
    -------
    (list of str, ndarray)
        Column labels (``time`` first) and the data, one row per sample.
    """
    cols = [table["time_s"]]
    for exo_col, sign, _rot in COORDINATE_MAP.values():
        cols.append(sign * np.asarray(table[exo_col], dtype=float))
    return ["time", *COORDINATE_MAP], np.column_stack(cols)


def muscles_table(table: dict[str, np.ndarray],
                  reference_names: tuple[str, ...]) -> tuple[list[str], np.ndarray]:
    """OpenSim muscle columns (excitation, activation, tendon force) from a run table."""
    pairs = muscle_columns(reference_names)
    data = np.column_stack([table["time_s"]] + [np.asarray(table[c], dtype=float)
                                                for c, _ in pairs])
    return ["time"] + [o for _, o in pairs], data


def storage_text(name: str, labels: list[str], data: np.ndarray, in_degrees: bool,
                 comment: str = "") -> str:
    """An OpenSim storage file (.mot/.sto) as text.

    Parameters
    ----------
    name : str
        First header line (the motion's name).
    labels : list of str
        Column labels, ``time`` first.
    data : ndarray
        Rows x len(labels).
    in_degrees : bool
        Value of the ``inDegrees`` header key.
    comment : str
        Free text lines added to the header (before ``endheader``).
    """
    lines = [name, "version=1", f"nRows={data.shape[0]}", f"nColumns={data.shape[1]}",
             f"inDegrees={'yes' if in_degrees else 'no'}"]
    lines += [c for c in comment.splitlines() if c.strip() and "=" not in c]
    lines += ["endheader", "\t".join(labels)]
    lines += ["\t".join(f"{v:.12g}" for v in row) for row in data]
    return "\n".join(lines) + "\n"


@dataclass
class ExportResult:
    """Paths and sizes of an OpenSim export."""

    motion: Path
    muscles: Path
    n_rows: int


def export_opensim(run_dir: str | Path, out_dir: str | Path,
                   name: str | None = None) -> ExportResult:
    """Write ``<out_dir>/<name>.mot`` (coordinates) and ``<name>.sto`` (muscles) for a run.

    Parameters
    ----------
    run_dir : str or Path
        An ``exogait simulate`` results directory (with ``timeseries.csv``).
    out_dir : str or Path
        Output folder (created if missing); each file is written atomically.
    name : str, optional
        File stem; default the run directory's name.

    Returns
    -------
    ExportResult
    """
    csv_path, table = read_run_table(run_dir)
    model_file = Path(run_dir) / "model.toml"
    names = load_model(model_file if model_file.exists() else None).reference_names
    require_columns(table, [c for c, _, _ in COORDINATE_MAP.values()], csv_path)
    require_columns(table, [c for c, _ in muscle_columns(names)], csv_path)
    stem = name if name is not None else Path(run_dir).resolve().name
    if not stem or "/" in stem or "\\" in stem or stem in (".", ".."):
        raise ExogaitError(f"--name: not a usable file name: {stem!r}")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ExogaitError(f"{out}: exists and is not a directory")
    src = f"exported by exogait {__version__} from {csv_path}"
    labels, data = coordinates_table(table)
    mot = atomic_write_text(out / f"{stem}.mot",
                            storage_text(stem, labels, data, True,
                                         src + "\nmodel: H0914M_osim4.osim coordinates"))
    labels, data = muscles_table(table, names)
    sto = atomic_write_text(out / f"{stem}.sto",
                            storage_text(f"{stem}_muscles", labels, data, False, src))
    return ExportResult(mot, sto, data.shape[0])
