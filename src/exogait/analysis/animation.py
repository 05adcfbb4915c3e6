"""Stick-figure animation of a simulated walk: GIF (Pillow) and, where ffmpeg exists, MP4.

The figure is rebuilt from ``timeseries.csv`` and the run's model (``model.toml`` in the run
directory, else the shipped model): segment ``k`` has its origin at its proximal joint and
``joint_offset[k]`` is that joint in the parent's frame; absolute segment angles (CCW positive)
are

* upper body: ``-upper_body_lean_deg``, origin ``(upper_body_x_m, upper_body_y_m)``;
* thigh: upper body + hip angle; shank: thigh - knee angle (knee flexion is positive in the
  clinical convention); foot: shank + ankle angle;
* exoskeleton thigh: upper body + ``<s>_exo_angle_deg``.

A frame-local vector ``v`` maps to the world as ``origin + R(theta) v``. (This reproduces
``com_x_m``/``com_y_m`` from the segment masses to 1e-8 m.)

Drawn: the (sloped) ground with a mark every metre, the trunk and head, both legs (right dark,
left light), the exoskeleton (waist strut, thigh strut, motor and cable), the 14 muscles along
their model paths coloured by activation, and the ground reaction force of each contact
sphere as an arrow (normal + friction; 1 body weight = ``GRF_M_PER_BW`` m). Playback is in real
time: rows are 5 ms apart and every ``step``-th row becomes a frame, with ``step`` chosen so
that a frame lasts a whole number of 10 ms (GIF timing), e.g. 25 fps -> every 8th row.
"""

from __future__ import annotations

import math
import shutil
import subprocess
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from exogait.analysis.figures import Run, load_run, write_atomic
from exogait.errors import ExogaitError
from exogait.model.loader import MUSCLES, SIDES

#: Length of a GRF arrow per body weight, m.
GRF_M_PER_BW = 0.6
#: Colours of muscle activation 0, 1/3, 2/3, 1 (inactive muscles fade to grey).
ACTIVATION_COLOURS = ("#c8c8c8", "#fdae61", "#e31a1c", "#67000d")
_VIEW_H = 2.2  # m of world shown vertically


@dataclass
class AnimationResult:
    """What :func:`animate_run` wrote.

    Attributes
    ----------
    gif : the GIF path.
    mp4 : the MP4 path, or None.
    frames : number of frames.
    fps : frames per second (real time).
    start_s, end_s : simulated time span shown.
    warning : a note (e.g. why no MP4 was written), or None.
    """

    gif: Path
    mp4: Path | None
    frames: int
    fps: float
    start_s: float
    end_s: float
    warning: str | None = None


def _rot(theta: np.ndarray, v) -> np.ndarray:
    """Rotate frame-local vector(s) ``v`` (2,) by angles theta (n,): array (n, 2)."""
    c, s = np.cos(theta), np.sin(theta)
    v = np.asarray(v, dtype=float)
    return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]], axis=-1)


def segment_poses(table: dict[str, np.ndarray], model, rows=None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """World origins and absolute angles of the nine segments.

    Parameters
    ----------
    table : the time series (column -> array).
    model : :class:`exogait.model.loader.Model` (``joint_offset``).
    rows : sample indices (default: all).

    Returns
    -------
    origins : array (n, 9, 2), m.
    angles : array (n, 9), rad, CCW positive; segment order as
        :data:`exogait.model.loader.SEGMENTS`.
    """
    idx = slice(None) if rows is None else np.asarray(rows)

    def col(name):
        return np.asarray(table[name], dtype=float)[idx]

    ub = -np.deg2rad(col("upper_body_lean_deg"))
    o = np.stack([col("upper_body_x_m"), col("upper_body_y_m")], axis=-1)
    n = len(ub)
    origins = np.zeros((n, 9, 2))
    angles = np.zeros((n, 9))
    origins[:, 0], angles[:, 0] = o, ub
    off = model.joint_offset
    for si, s in enumerate(SIDES):
        k = 1 + 4 * si
        thigh = ub + np.deg2rad(col(f"{s}_hip_angle_deg"))
        shank = thigh - np.deg2rad(col(f"{s}_knee_angle_deg"))
        foot = shank + np.deg2rad(col(f"{s}_ankle_angle_deg"))
        exo = ub + np.deg2rad(col(f"{s}_exo_angle_deg"))
        hip = o + _rot(ub, off[k])
        knee = hip + _rot(thigh, off[k + 1])
        ankle = knee + _rot(shank, off[k + 2])
        origins[:, k], origins[:, k + 1], origins[:, k + 2] = hip, knee, ankle
        origins[:, k + 3] = o + _rot(ub, off[k + 3])
        angles[:, k], angles[:, k + 1], angles[:, k + 2], angles[:, k + 3] = (
            thigh, shank, foot, exo)
    return origins, angles


def _world(origins, angles, seg: int, v) -> np.ndarray:
    return origins[:, seg] + _rot(angles[:, seg], v)


def frame_step(dt: float, fps: float) -> int:
    """Rows per frame for real-time playback at about ``fps``, a frame lasting whole 10 ms."""
    step = max(1, round(1.0 / (fps * dt)))
    q = 0.01 / dt
    if abs(q - round(q)) < 1e-6 and round(q) >= 1:
        qi = int(round(q))
        step = max(qi, int(round(step / qi)) * qi)
    return step


def _ffmpeg() -> str | None:
    return shutil.which(str(mpl.rcParams.get("animation.ffmpeg_path", "ffmpeg"))) \
        or shutil.which("ffmpeg")


class _Scene:
    """The figure and its artists; ``update(i)`` poses frame i."""

    def __init__(self, run: Run, model, rows: np.ndarray, width_px: int):
        self.run = run
        tab = run.table
        self.t = np.asarray(tab["time_s"])[rows]
        self.slope = float(run.summary.get("slope_rad", 0.0) or 0.0)
        o, a = segment_poses(tab, model, rows)
        self.o, self.a = o, a
        dpi = 100
        w = max(240, int(width_px)) // 2 * 2
        h = int(round(w * 0.72)) // 2 * 2
        self.fig = Figure(figsize=(w / dpi, h / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        ax_rect = (0.01, 0.01, 0.85, 0.92)
        self.ax = ax = self.fig.add_axes(ax_rect)
        ax.set_axis_off()
        self.view_w = _VIEW_H * (ax_rect[2] * w) / (ax_rect[3] * h)
        cax = self.fig.add_axes((0.89, 0.12, 0.025, 0.7))
        self.cmap = mpl.colors.LinearSegmentedColormap.from_list("activation",
                                                                 ACTIVATION_COLOURS)
        sm = mpl.cm.ScalarMappable(norm=mpl.colors.Normalize(0, 1), cmap=self.cmap)
        cb = self.fig.colorbar(sm, cax=cax)
        cb.set_label("muscle activation (-)", fontsize=7)
        cb.ax.tick_params(labelsize=6)

        # geometry (world points per frame)
        hipj = model.joint_offset[1]
        neck_l = hipj + 2.0 * (model.com[0] - hipj)
        self.trunk = np.stack([_world(o, a, 0, hipj), _world(o, a, 0, neck_l)], axis=1)
        u = self.trunk[:, 1] - self.trunk[:, 0]
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        self.head = self.trunk[:, 1] + 0.11 * u
        self.legs, self.feet, self.exo, self.cable = [], [], [], []
        nx, ny = -math.sin(self.slope), math.cos(self.slope)
        tx, ty = math.cos(self.slope), math.sin(self.slope)
        pts, vec = [], []
        bw = run.body_weight
        for si, s in enumerate(SIDES):
            k = 1 + 4 * si
            self.legs.append(np.stack([o[:, k], o[:, k + 1], o[:, k + 2]], axis=1))
            heel = _world(o, a, k + 2, model.sphere_center[2 * si])
            toe = _world(o, a, k + 2, model.sphere_center[2 * si + 1])
            self.feet.append(np.stack([o[:, k + 2], heel, toe, o[:, k + 2]], axis=1))
            anchor = _world(o, a, k + 3, model.cable[2])
            knee_side = _world(o, a, k + 3, (0.0, model.cable[2][1] - 0.04))
            attach = _world(o, a, 0, model.cable[1])
            motor = _world(o, a, 0, model.cable[0])
            self.exo.append(np.stack([attach, o[:, k + 3], knee_side, anchor], axis=1))
            self.cable.append(np.stack([motor, attach, anchor], axis=1))
            for j, (c, r) in enumerate(zip((heel, toe), model.sphere_radius[2 * si:2 * si + 2],
                                           strict=True)):
                nm = ("heel", "toe")[j]
                fn = np.asarray(tab[f"{s}_{nm}_grf_normal_N"])[rows] / bw * GRF_M_PER_BW
                ff = np.asarray(tab.get(f"{s}_{nm}_grf_friction_N", np.zeros(len(tab["time_s"]))
                                        ))[rows] / bw * GRF_M_PER_BW
                pts.append(c - r * np.array([nx, ny]))
                vec.append(np.stack([fn * nx + ff * tx, fn * ny + ff * ty], axis=1))
        self.grf_pts = np.stack(pts, axis=1)  # (n, 4, 2)
        self.grf_vec = np.stack(vec, axis=1)
        self.muscles = []  # (side, name, points (n, k, 2), activation (n,))
        for gi in range(len(model.path_start) - 1):
            si, mi = divmod(gi, len(MUSCLES))
            lo, hi = model.path_start[gi], model.path_start[gi + 1]
            p = np.stack([_world(o, a, int(model.path_seg[q]), model.path_xy[q])
                          for q in range(lo, hi)], axis=1)
            col = f"{SIDES[si]}_{MUSCLES[mi]}_activation"
            act = np.asarray(tab[col])[rows] if col in tab else np.zeros(len(rows))
            self.muscles.append((si, p, np.clip(act, 0.0, 1.0)))

        # static: ground with a mark every metre
        x0 = float(min(o[:, 0, 0].min(), 0.0)) - 5.0
        x1 = float(o[:, 0, 0].max()) + 5.0
        g = math.tan(self.slope)
        ax.add_patch(Polygon([(x0, g * x0), (x1, g * x1), (x1, g * x1 - 3), (x0, g * x0 - 3)],
                             closed=True, color="#e6dccb", lw=0, zorder=0))
        ax.plot([x0, x1], [g * x0, g * x1], color="#6b5a3e", lw=1.5, zorder=1)
        for m in range(math.floor(x0), math.ceil(x1) + 1):
            xm, ym = m * tx, m * ty
            ax.plot([xm, xm - 0.06 * nx], [ym, ym - 0.06 * ny], color="#6b5a3e", lw=1,
                    zorder=1)
            ax.text(xm, ym - 0.12, f"{m} m", fontsize=6, ha="center", va="top",
                    color="#6b5a3e", clip_on=True)
        # dynamic artists; left side first (behind)
        self.a_legs, self.a_feet, self.a_exo, self.a_cable, self.a_mus = [], [], [], [], []
        leg_c = ("#222222", "#a0a0a0")
        exo_c = ("#1f5fa8", "#9dbbe0")
        for si in (1, 0):
            z = 3 if si == 0 else 2
            self.a_legs.append((si, ax.plot([], [], color=leg_c[si], lw=3.5,
                                            solid_capstyle="round", zorder=z)[0]))
            self.a_feet.append((si, ax.plot([], [], color=leg_c[si], lw=2.5, zorder=z)[0]))
            self.a_exo.append((si, ax.plot([], [], color=exo_c[si], lw=4, alpha=0.9,
                                           zorder=z + 0.2)[0]))
            self.a_cable.append((si, ax.plot([], [], color="#6a3d9a", lw=1, zorder=z + 0.3)[0]))
        for k, (si, _p, _act) in enumerate(self.muscles):
            z = 3.5 if si == 0 else 2.5
            ln = ax.plot([], [], lw=2.2 if si == 0 else 1.6, alpha=1.0 if si == 0 else 0.55,
                         solid_capstyle="round", zorder=z)[0]
            self.a_mus.append((k, ln))
        self.a_trunk = ax.plot([], [], color="#222222", lw=5, solid_capstyle="round",
                               zorder=4)[0]
        self.a_head = Circle((0, 0), 0.1, color="#222222", zorder=4)
        ax.add_patch(self.a_head)
        self.a_motor = ax.plot([], [], "s", color="#1f5fa8", ms=6, zorder=4.5)[0]
        self.a_grf = ax.quiver(np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(4),
                               angles="xy", scale_units="xy", scale=1.0, width=0.006,
                               minlength=0, color=["#1b7837", "#1b7837", "#5aae61", "#5aae61"],
                               zorder=5)
        self.a_text = ax.text(0.01, 0.99, "", transform=ax.transAxes, fontsize=8, va="top",
                              family="monospace")
        self.fig.text(0.01, 0.965, f"{run.label}", fontsize=9, fontweight="bold")
        self.fig.text(0.99, 0.965, f"GRF arrows: 1 body weight = {GRF_M_PER_BW:g} m",
                      fontsize=7, ha="right", color="#1b7837")
        self.speed = np.asarray(tab["com_vx_m_s"])[rows] if "com_vx_m_s" in tab else None

    def update(self, i: int) -> None:
        for si, ln in self.a_legs:
            ln.set_data(self.legs[si][i, :, 0], self.legs[si][i, :, 1])
        for si, ln in self.a_feet:
            ln.set_data(self.feet[si][i, :, 0], self.feet[si][i, :, 1])
        for si, ln in self.a_exo:
            ln.set_data(self.exo[si][i, :, 0], self.exo[si][i, :, 1])
        for si, ln in self.a_cable:
            ln.set_data(self.cable[si][i, :, 0], self.cable[si][i, :, 1])
        for k, ln in self.a_mus:
            _si, p, act = self.muscles[k]
            ln.set_data(p[i, :, 0], p[i, :, 1])
            ln.set_color(self.cmap(act[i]))
        self.a_trunk.set_data(self.trunk[i, :, 0], self.trunk[i, :, 1])
        self.a_head.center = tuple(self.head[i])
        self.a_motor.set_data([self.cable[0][i, 0, 0]], [self.cable[0][i, 0, 1]])
        self.a_grf.set_offsets(self.grf_pts[i])
        self.a_grf.set_UVC(self.grf_vec[i, :, 0], self.grf_vec[i, :, 1])
        x = float(self.o[i, 0, 0])
        yg = x * math.tan(self.slope)
        self.ax.set_xlim(x - 0.5 * self.view_w, x + 0.5 * self.view_w)
        self.ax.set_ylim(yg - 0.25, yg - 0.25 + _VIEW_H)
        txt = f"t = {self.t[i]:5.2f} s"
        if self.speed is not None:
            txt += f"   v = {self.speed[i]:4.2f} m/s"
        self.a_text.set_text(txt)

    def render(self, i: int) -> np.ndarray:
        self.update(i)
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())


def animate_run(run_dir, out=None, *, fps: float = 25.0, start: float = 0.0,
                duration: float | None = None, width: int = 640, mp4: bool | None = None,
                run: Run | None = None) -> AnimationResult:
    """Write a real-time stick-figure animation of a run.

    Parameters
    ----------
    run_dir : the run directory (``timeseries.csv``, ``summary.json``).
    out : GIF path (default ``<run_dir>/animation.gif``); the MP4 goes beside it
        (same name, ``.mp4``).
    fps : frames per second, 1-50 (rounded so a frame lasts whole 10 ms).
    start : first simulated second shown.
    duration : simulated seconds shown (default: to the end of the run).
    width : image width in pixels (height = 0.72 x width).
    mp4 : True: also MP4 (error if ffmpeg is missing); False: GIF only; None: MP4 where
        ffmpeg is on PATH.
    run : an already loaded run (then ``run_dir`` is only used for the default path).

    Returns
    -------
    AnimationResult

    Raises
    ------
    ExogaitError
        Missing run directory or file, bad option values, no frames in the range.
    """
    from PIL import Image

    if not (1.0 <= fps <= 50.0):
        raise ExogaitError(f"--fps: must be between 1 and 50, got {fps:g}")
    if duration is not None and not duration > 0:
        raise ExogaitError(f"--duration: must be a positive number of seconds, got {duration}")
    if not start >= 0:
        raise ExogaitError(f"--start: must be >= 0 s, got {start}")
    if not 240 <= width <= 4000:
        raise ExogaitError(f"--width: must be between 240 and 4000 pixels, got {width}")
    run = run or load_run(run_dir)
    from exogait.model.loader import load_model

    mfile = run.path / "model.toml"
    model = load_model(mfile if mfile.exists() else None)
    t = np.asarray(run.table["time_s"])
    dt = round(run.dt, 9)
    step = frame_step(dt, fps)
    real_fps = 1.0 / (step * dt)
    end = t[-1] if duration is None else min(t[-1], start + duration)
    i0 = int(np.searchsorted(t, start - 1e-9))
    if i0 >= len(t) or start > t[-1]:
        raise ExogaitError(f"--start: {start:g} s is past the end of the run "
                           f"({run.timeseries_path}: {t[-1]:.3f} s)")
    i1 = int(np.searchsorted(t, end + 1e-9))
    rows = np.arange(i0, max(i1, i0 + 1), step)
    gif = Path(out) if out is not None else run.path / "animation.gif"
    if gif.suffix.lower() != ".gif":
        raise ExogaitError(f"{gif}: the animation file name must end in .gif")
    ff = _ffmpeg()
    if mp4 and ff is None:
        raise ExogaitError("--mp4: ffmpeg not found on PATH")
    want_mp4 = ff is not None if mp4 is None else bool(mp4)
    scene = _Scene(run, model, rows, width)
    first = scene.render(0)
    h, w = first.shape[:2]
    mp4_path = gif.with_suffix(".mp4") if want_mp4 else None
    ffm = _FFmpeg(ff, mp4_path, w, h, real_fps) if want_mp4 else None
    frames: list = []
    palette = None
    try:
        for i in range(len(rows)):
            buf = first if i == 0 else scene.render(i)
            if ffm is not None:
                ffm.write(buf)
            im = Image.fromarray(buf[:, :, :3].copy(), "RGB")
            if palette is None:
                palette = im.quantize(colors=255, method=Image.Quantize.MEDIANCUT)
            frames.append(im.quantize(palette=palette, dither=Image.Dither.NONE))
        ms = int(round(step * dt * 1000.0))
        write_atomic(gif, lambda f: frames[0].save(f, format="GIF", save_all=True,
                                                   append_images=frames[1:], duration=ms,
                                                   loop=0, optimize=False, disposal=1))
    except BaseException:
        if ffm is not None:
            ffm.abort()
        raise
    warning = None
    if ffm is not None:
        warning = ffm.finish()
        if warning is not None:
            mp4_path = None
    return AnimationResult(gif, mp4_path, len(rows), real_fps, float(t[rows[0]]),
                           float(t[rows[-1]]), warning)


class _FFmpeg:
    """Raw RGBA frames piped to ffmpeg, written to a temporary file, renamed on success."""

    def __init__(self, exe: str, target: Path, w: int, h: int, fps: float):
        import os
        import tempfile

        self.target = target
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
        os.close(fd)
        self.tmp = Path(tmp)
        rate = Fraction(fps).limit_denominator(1000)
        cmd = [exe, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgba",
               "-s", f"{w}x{h}", "-r", f"{rate.numerator}/{rate.denominator}", "-i", "-",
               "-an", "-pix_fmt", "yuv420p", "-movflags", "+faststart", "-f", "mp4",
               str(self.tmp)]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE)
        self.broken = False

    def write(self, rgba: np.ndarray) -> None:
        if self.broken:
            return
        try:
            self.proc.stdin.write(rgba.tobytes())
        except (BrokenPipeError, OSError):
            self.broken = True

    def abort(self) -> None:
        self.proc.kill()
        self.proc.wait()
        self.tmp.unlink(missing_ok=True)

    def finish(self) -> str | None:
        """Close the pipe and wait; None on success, else why no MP4 was written."""
        try:
            self.proc.stdin.close()
        except OSError:
            self.broken = True
        err = self.proc.stderr.read().decode(errors="replace")
        rc = self.proc.wait()
        ok = rc == 0 and not self.broken and self.tmp.stat().st_size > 0
        if not ok:
            self.tmp.unlink(missing_ok=True)
            lines = [ln for ln in err.splitlines() if ln.strip()]
            why = lines[-1] if lines else f"exit status {rc}"
            return f"ffmpeg failed ({why}); no MP4 written"
        self.tmp.chmod(0o644)
        self.tmp.replace(self.target)
        return None
