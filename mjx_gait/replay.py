"""Replay a gait: re-simulate one genome with MuJoCo C and render it to a video.

Oliveira, Santos, Costa, Rocha, Ferreira, "Multiobjective Optimization of a Quadruped Robot
Locomotion using a Genetic Algorithm": the paper judges its gaits by three numbers; this module
lets one *see* them. A replay runs exactly the evaluation of :mod:`mjx_gait.physics` (same
model and timestep, the same stand-to-gait ramp and hold, the same CPG targets from
:func:`mjx_gait.physics.controls`, the same initial state as the MuJoCo C backend), keeps every
physics state, and renders frames offscreen with :class:`mujoco.Renderer` from a camera that
tracks the torso over the checker floor (0.1 m squares). The objectives are written on the
frames.

Command line::

    python -m mjx_gait.replay RUN_DIR --name T2 [--out T2.mp4] [--seconds 12] [--fps 30]
                              [--width 640 --height 480] [--fast] [--no-settle] [--force]
                              [--viewer]
    python -m mjx_gait.replay --genome A_FL,A_HL,K_FL,K_HL,O_FL,O_HL,w_sw [--out gait.gif]

The output format follows the extension: ``.gif`` or ``.webp`` (animated, lossy, a third of
the GIF's size; both through Pillow, which comes with matplotlib) or ``.mp4`` (H.264 through an
``ffmpeg`` executable: on the PATH or from the optional ``imageio-ffmpeg`` package). Without
``--out`` the file is ``<name>_v<velocity>mm-s.mp4`` in the current directory, ``.gif`` when
no ffmpeg is found. An existing file is never overwritten without
``--force``. Errors a user can fix (bad run directory, unknown name, bad genome, no offscreen
OpenGL) are one line on stderr and exit status 2.

Offscreen OpenGL: if ``MUJOCO_GL`` is unset, :func:`select_gl` tries EGL, then OSMesa, each
in a subprocess (a failed GL platform cannot be unloaded from a process), and uses the first
that renders. On Debian, EGL needs ``libegl1 libegl-mesa0 libgl1-mesa-dri``, OSMesa
``libosmesa6``.

Units: time s, lengths m in states and mm in the statistics, angles degrees, forces N.
"""

from __future__ import annotations

import argparse
import copy
import csv
import dataclasses
import importlib
import math
import os
import pathlib
import shutil
import subprocess
import sys
import time
import weakref
from collections.abc import Iterator, Sequence

import mujoco
import mujoco.rollout
import numpy as np
from PIL import Image, ImageDraw, ImageFont, features

from mjx_gait import config as config_lib
from mjx_gait import genome as genome_lib
from mjx_gait import model, objectives, physics
from mjx_gait.evaluate import make_timing

GL_BACKENDS = ("egl", "osmesa")
"""Offscreen OpenGL platforms tried, in this order, when ``MUJOCO_GL`` is unset."""

GL_PACKAGES = {"egl": "libegl1 libegl-mesa0 libgl1-mesa-dri", "osmesa": "libosmesa6"}
"""Debian packages each platform needs (``apt-get install -y --no-install-recommends ...``)."""

VIDEO_SUFFIXES = (".gif", ".mp4", ".webp")
"""Video formats by extension: GIF and animated WebP (Pillow), MP4 (H.264 through ffmpeg)."""

#: Tracking camera: distance (m) from the torso's centre of mass, azimuth and elevation (deg).
#: MuJoCo's view direction is (cos az, sin az) in the floor plane: azimuth 120 looks at the
#: robot's right side and a little of its front (the robot walks to the right of the frame,
#: slightly towards the camera); elevation -20 shows the floor grid around the paws.
CAMERA_DISTANCE_M = 0.75
CAMERA_AZIMUTH_DEG = 120.0
CAMERA_ELEVATION_DEG = -20.0

_FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS
_PROBE = (
    "import mujoco\n"
    "m = mujoco.MjModel.from_xml_string("
    "'<mujoco><worldbody><light pos=\"0 0 1\"/><geom type=\"sphere\" size=\".1\"/>"
    "</worldbody></mujoco>')\n"
    "d = mujoco.MjData(m); mujoco.mj_forward(m, d)\n"
    "r = mujoco.Renderer(m, 16, 16); r.update_scene(d)\n"
    "assert r.render().std() > 0, 'blank frame'\n"
)
_gl_selected: str | None = None


class ReplayError(ValueError):
    """A problem the user can fix; ``str(e)`` is one line."""


# ---------------------------------------------------------------------------------------------
# Offscreen OpenGL


def _probe_gl(backend: str) -> str | None:
    """Renders a 16x16 frame with ``MUJOCO_GL=backend`` in a subprocess.

    Returns:
      None if it worked, else the last line of the error.
    """
    env = dict(os.environ, MUJOCO_GL=backend)
    env.pop("PYOPENGL_PLATFORM", None)  # mujoco.egl / mujoco.osmesa set it themselves
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                              text=True, timeout=120, check=False)
    except subprocess.TimeoutExpired:
        return "timed out"
    if proc.returncode == 0:
        return None
    lines = [ln.strip() for ln in proc.stderr.splitlines() if ln.strip()]
    return lines[-1] if lines else f"exit status {proc.returncode}"


def _gl_context_module():
    try:
        return importlib.import_module("mujoco.rendering.classic.gl_context")
    except ImportError:  # older layouts
        return importlib.import_module("mujoco.gl_context")


def select_gl() -> str:
    """Chooses the offscreen OpenGL platform for :class:`mujoco.Renderer`, once per process.

    A ``MUJOCO_GL`` set by the user is kept. Otherwise EGL, then OSMesa, are each tried in a
    subprocess; the first that renders is written to ``os.environ["MUJOCO_GL"]`` and, since
    MuJoCo picks its GL context class when it is imported (this module imports it), also
    installed as the context class the renderer uses.

    Returns:
      The platform name, e.g. ``"egl"``.

    Raises:
      ReplayError: neither platform works; the message names the Debian packages to install.
    """
    global _gl_selected
    if _gl_selected is not None:
        return _gl_selected
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if not chosen:
        reasons = []
        for backend in GL_BACKENDS:
            why = _probe_gl(backend)
            if why is None:
                chosen = backend
                break
            reasons.append(f"{backend}: {why}")
        else:
            raise ReplayError(
                "no offscreen OpenGL for rendering (" + "; ".join(reasons) + "); install "
                f"EGL (Debian: apt-get install {GL_PACKAGES['egl']}) or OSMesa (Debian: "
                f"apt-get install {GL_PACKAGES['osmesa']}), or set MUJOCO_GL")
        os.environ["MUJOCO_GL"] = chosen
        gl_context = _gl_context_module()
        if getattr(gl_context, "_MUJOCO_GL", None) != chosen:
            # mujoco was imported before MUJOCO_GL was set: hand the renderer the right class.
            try:
                gl_context.GLContext = importlib.import_module(f"mujoco.{chosen}").GLContext
            except ImportError as e:
                raise ReplayError(f"MUJOCO_GL={chosen}: {e}") from None
    _gl_selected = chosen
    return chosen


# ---------------------------------------------------------------------------------------------
# Simulation


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """Every physics state of one evaluation, as the MuJoCo C backend runs it.

    Attributes:
      m: the model it ran on (the run's timestep).
      timing: its step counts; the gait starts after ``timing.num_pre`` steps.
      states: (num_steps + 1, nstate) float64 ``mjSTATE_FULLPHYSICS`` states; row i is the
        state at time i * timestep_s (row 0 the initial stand).
      sensordata: (num_steps + 1, nsensordata) sensor data of the same rows (row 0: at the
        initial state).
      objectives: the objectives of this replay, as :func:`mjx_gait.objectives.compute` gives
        them on its 30 ms samples (scalars: vibration g, velocity mm/s, wsm mm, ...).
    """

    m: mujoco.MjModel
    timing: physics.Timing
    states: np.ndarray
    sensordata: np.ndarray
    objectives: objectives.Objectives

    @property
    def dt(self) -> float:
        """Physics timestep (s)."""
        return self.timing.timestep_s

    @property
    def gait_start_s(self) -> float:
        """Time (s) at which the CPG gait starts (after the ramp and hold)."""
        return self.timing.num_pre * self.timing.timestep_s

    @property
    def duration_s(self) -> float:
        """Simulated time (s): settle plus gait."""
        return self.timing.num_steps * self.timing.timestep_s

    def fields(self) -> dict:
        """Sensor data split into the fields of :data:`mjx_gait.model.FIELD_SHAPES`, per row."""
        return model.split_sensordata(self.sensordata, model.sensor_slices(self.m))


def run_config(timestep_ms: float | None = None,
               cfg: config_lib.Config | None = None) -> config_lib.Config:
    """The config a replay simulates with: a run's (its robot variant, knee rule, objective
    definitions, timestep), else the defaults with an optional timestep in ms."""
    if cfg is not None:
        return cfg
    return config_lib.apply_overrides({}, [] if timestep_ms is None
                                      else [f"physics.timestep_ms={timestep_ms:g}"])


def simulate(genome, seconds: float = 12.0, timestep_ms: float | None = None,
             cfg: config_lib.Config | None = None) -> Trajectory:
    """Re-simulates one genome's evaluation with MuJoCo C, keeping every state.

    Args:
      genome: (7,) feasible genome (degrees x6, rad/s), order of :data:`mjx_gait.genome.GENES`.
      seconds: gait duration (s) after the 0.75 s settle (ramp + hold).
      timestep_ms: physics step (ms) when no `cfg` is given; None keeps the model's (2 ms).
      cfg: the run's config (robot variant, knee rule, objective definitions, timestep).

    Returns:
      The :class:`Trajectory`.
    """
    cfg = run_config(timestep_ms, cfg)
    options, eval_options = cfg.physics_options(), cfg.eval_options()
    x = np.asarray(genome, np.float32).reshape(1, genome_lib.NUM_GENES)
    timing = make_timing(float(seconds), options)
    # The same model, initial state and targets as the MuJoCo C backend of the run.
    sim = physics.MujocoSim(timing, options, nthread=1)
    ctrl = np.asarray(physics.controls(x, timing, eval_options.knee_swing_deg,
                                       eval_options.knee_lift, options.servo), np.float64)
    data = mujoco.MjData(sim.m)
    states, sensordata = mujoco.rollout.rollout(sim.m, data, sim.state0[None], ctrl)
    mujoco.mj_setState(sim.m, data, sim.state0, _FULL)
    mujoco.mj_forward(sim.m, data)
    states = np.concatenate([sim.state0[None], states[0]], axis=0)
    sensordata = np.concatenate([data.sensordata[None].astype(np.float64), sensordata[0]], 0)
    # float32 samples, as the MuJoCo C backend hands them to the objectives.
    samples = model.split_sensordata(
        sensordata[sim.sample_index + 1].astype(np.float32), sim.slices)
    obj = objectives.compute(samples, timing.sample_period_s, eval_options.measure)
    obj = objectives.Objectives(*(np.asarray(v) for v in obj))
    return Trajectory(m=sim.m, timing=timing, states=states, sensordata=sensordata,
                      objectives=obj)


def _rotate_to_world(quat: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotates a body-frame vector v (3,) by unit quaternions (..., 4) (w, x, y, z)."""
    w, xyz = quat[..., :1], quat[..., 1:]
    t = 2.0 * np.cross(xyz, v)
    return v + w * t + np.cross(xyz, t)


def gait_stats(traj: Trajectory) -> dict:
    """What one sees in a replay, as numbers, over the gait (settle excluded), per physics step.

    Returns:
      A dict:
        ``paws_down_share``: (5,) share of the gait's steps with 0..4 paws in contact (normal
          force above :data:`mjx_gait.objectives.CONTACT_FORCE_N`);
        ``contact_share``: (4,) share of steps each paw (LF, RF, LH, RH) is in contact;
        ``stance_speed_median_mm_s``, ``stance_speed_mean_mm_s``, ``stance_speed_p90_mm_s``:
          horizontal paw speed (mm/s) over the steps a paw stays in contact (slip; 0 = no slip);
        ``slip_share``: share of those paw-steps with a speed above 20 mm/s;
        ``sway_mm``: peak-to-peak lateral COM excursion (mm) about its straight-line drift;
        ``roll_deg``, ``pitch_deg``: peak-to-peak torso roll and pitch (degrees);
        ``lateral_drift_mm``: sideways COM displacement over the gait (mm, left positive).
    """
    f = traj.fields()
    g = slice(traj.timing.num_pre, None)
    touch, paws, com, quat = f["touch"][g], f["paw_pos"][g], f["com"][g], f["torso_quat"][g]
    contact = touch > objectives.CONTACT_FORCE_N  # (T, 4)
    down = contact.sum(-1)
    share = np.bincount(down, minlength=5)[:5] / len(down)
    both = contact[1:] & contact[:-1]
    speed = 1e3 * np.linalg.norm(np.diff(paws[..., :2], axis=0), axis=-1) / traj.dt  # (T-1, 4)
    stance = speed[both]
    heading = _rotate_to_world(quat[0], np.array([1.0, 0.0, 0.0]))[:2]
    heading /= max(np.linalg.norm(heading), 1e-9)
    left = np.array([-heading[1], heading[0]])
    lateral = 1e3 * (com[:, :2] - com[0, :2]) @ left  # (T,) mm
    t = np.arange(len(lateral), dtype=np.float64)
    detrended = lateral - np.polyval(np.polyfit(t, lateral, 1), t)
    w, x, y, z = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    roll = np.degrees(np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)))
    pitch = np.degrees(np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0)))
    return {
        "paws_down_share": share,
        "contact_share": contact.mean(0),
        "stance_speed_median_mm_s": float(np.median(stance)) if stance.size else float("nan"),
        "stance_speed_mean_mm_s": float(stance.mean()) if stance.size else float("nan"),
        "stance_speed_p90_mm_s": float(np.percentile(stance, 90)) if stance.size else float("nan"),
        "slip_share": float(np.mean(stance > 20.0)) if stance.size else float("nan"),
        "sway_mm": float(np.ptp(detrended)),
        "roll_deg": float(np.ptp(roll)),
        "pitch_deg": float(np.ptp(pitch)),
        "lateral_drift_mm": float(lateral[-1]),
    }


def format_stats(stats: dict) -> str:
    """:func:`gait_stats` as three short lines of text."""
    s = stats["paws_down_share"]
    return (
        f"paws down (share of gait time): 4: {s[4]:.0%}  3: {s[3]:.0%}  2: {s[2]:.0%}  "
        f"<=1: {s[0] + s[1]:.0%}\n"
        f"paw speed in contact: median {stats['stance_speed_median_mm_s']:.1f} mm/s, mean "
        f"{stats['stance_speed_mean_mm_s']:.1f}, p90 {stats['stance_speed_p90_mm_s']:.1f}; "
        f"{stats['slip_share']:.0%} of contact time above 20 mm/s\n"
        f"body: lateral sway {stats['sway_mm']:.1f} mm p-p, roll {stats['roll_deg']:.1f} deg "
        f"p-p, pitch {stats['pitch_deg']:.1f} deg p-p, drift {stats['lateral_drift_mm']:.0f} mm"
    )


# ---------------------------------------------------------------------------------------------
# Rendering


def _torso_body_id(m: mujoco.MjModel) -> int:
    """The torso body, found through the model's torso-position sensor (model owns the names)."""
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, model.SENSOR_FIELDS["torso_pos"][0])
    return int(m.sensor_objid[sid])


def tracking_camera(m: mujoco.MjModel) -> mujoco.MjvCamera:
    """A camera that follows the torso's centre of mass (see CAMERA_* for where it looks from)."""
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    cam.trackbodyid = _torso_body_id(m)
    cam.distance = CAMERA_DISTANCE_M
    cam.azimuth = CAMERA_AZIMUTH_DEG
    cam.elevation = CAMERA_ELEVATION_DEG
    return cam


class FrameRenderer:
    """An offscreen renderer of ERS-7 states; make one and reuse it for many clips.

    Args:
      width: frame width (px).
      height: frame height (px).
      fast: trade quality for speed (about 3x faster with Mesa's software rasteriser): a
        1024 px shadow map instead of the model's 4096 and no multisampling.

    Raises:
      ReplayError: no offscreen OpenGL (see :func:`select_gl`).
    """

    def __init__(self, width: int = 640, height: int = 480, fast: bool = False):
        if width < 16 or height < 16:
            raise ReplayError(f"frame size must be at least 16x16 px, got {width}x{height}")
        backend = select_gl()
        m = copy.deepcopy(model.load())  # the cached model is shared: never mutate it
        m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), width)
        m.vis.global_.offheight = max(int(m.vis.global_.offheight), height)
        if fast:
            m.vis.quality.shadowsize = min(int(m.vis.quality.shadowsize), 1024)
            m.vis.quality.offsamples = 0
        # A light fixed in the world casts shadows only in a model-sized box around its
        # position, so a gait that walks a metre loses its shadow (which shows the paws'
        # contacts). Here such lights follow the robot's centre of mass instead.
        for i in range(m.nlight):
            if m.light_bodyid[i] == 0 and m.light_mode[i] == mujoco.mjtCamLight.mjCAMLIGHT_FIXED:
                m.light_mode[i] = mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM
        self._m = m
        try:
            self.renderer = mujoco.Renderer(m, height, width)
        except Exception as e:  # noqa: BLE001 - GL errors come in many types
            pkg = GL_PACKAGES.get(backend, "an OpenGL driver")
            raise ReplayError(f"MUJOCO_GL={backend}: cannot create a renderer "
                              f"({str(e).splitlines()[0] if str(e) else type(e).__name__}); "
                              f"Debian: apt-get install {pkg}") from None
        # Free the GL context with this object, and at exit before module teardown (the
        # Renderer's own __del__ fails then).
        self._finalizer = weakref.finalize(self, self.renderer.close)
        self.width, self.height = width, height
        self._font = _font(max(10, height // 26))

    def close(self) -> None:
        """Frees the GL context."""
        self._finalizer()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def render(self, d: mujoco.MjData, cam: mujoco.MjvCamera,
               lines: Sequence[str] = ()) -> np.ndarray:
        """One frame of ``d`` (forward kinematics done), ``lines`` of text at the top left.

        Returns:
          (height, width, 3) uint8 RGB.
        """
        mujoco.mj_camlight(self._m, d)  # the lights of this renderer's model (see __init__)
        self.renderer.update_scene(d, cam)
        rgb = self.renderer.render()
        if not lines:
            return rgb
        img = Image.fromarray(rgb)
        draw = ImageDraw.Draw(img)
        size = self._font.size if hasattr(self._font, "size") else 11
        for i, text in enumerate(lines):
            xy = (6, 4 + i * int(size * 1.25))
            try:
                draw.text(xy, text, font=self._font, fill=(255, 255, 255), stroke_width=2,
                          stroke_fill=(0, 0, 0))
            except (TypeError, ValueError):  # a bitmap font cannot stroke
                draw.text(xy, text, font=self._font, fill=(255, 255, 255))
        return np.asarray(img)


def _font(size: int):
    try:
        return ImageFont.load_default(size=size)  # FreeType build of Pillow >= 10.1
    except (TypeError, OSError, ImportError):
        return ImageFont.load_default()


def render_frames(traj: Trajectory, renderer: FrameRenderer, fps: float = 30.0,
                  start_s: float = 0.0, seconds: float | None = None,
                  header: Sequence[str] = ()) -> Iterator[np.ndarray]:
    """Frames of a trajectory at ``fps``, from ``start_s`` for ``seconds`` of simulated time.

    Each frame shows the state nearest its time (states are ``traj.dt`` apart) and, under the
    ``header`` lines, the time since the gait start and how many paws touch the floor.

    Args:
      traj: the :class:`Trajectory`.
      renderer: a :class:`FrameRenderer`.
      fps: frames per second of simulated time.
      start_s: first frame's time (s) from the start of the simulation (0: the initial stand;
        ``traj.gait_start_s``: the gait's first target).
      seconds: duration (s); None: to the end.

    Yields:
      (height, width, 3) uint8 RGB frames.
    """
    if not fps > 0:
        raise ReplayError(f"fps must be > 0, got {fps}")
    end_s = traj.duration_s if seconds is None else min(traj.duration_s, start_s + seconds)
    num = max(1, math.floor((end_s - start_s) * fps + 1e-9))
    m = traj.m
    d = mujoco.MjData(m)
    cam = tracking_camera(m)
    touch = traj.fields()["touch"]
    for k in range(num):
        t = start_s + k / fps
        i = min(len(traj.states) - 1, max(0, round(t / traj.dt)))
        mujoco.mj_setState(m, d, traj.states[i], _FULL)
        mujoco.mj_forward(m, d)
        t_gait = i * traj.dt - traj.gait_start_s
        down = int(np.sum(touch[i] > objectives.CONTACT_FORCE_N))
        phase = f"gait t {t_gait:5.2f} s" if t_gait >= 0 else f"settle {-t_gait:4.2f} s"
        yield renderer.render(d, cam, [*header, f"{phase}   paws down {down}"])


# ---------------------------------------------------------------------------------------------
# Video files


def ffmpeg_exe() -> str | None:
    """An ffmpeg executable: on the PATH, else from the optional imageio-ffmpeg package."""
    exe = shutil.which("ffmpeg")
    if exe:
        return exe
    try:
        import imageio_ffmpeg  # optional, not a dependency
    except ImportError:
        return None
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:
        return None


def webp_available() -> bool:
    """Whether Pillow can write (animated) WebP."""
    return bool(features.check("webp"))


def default_suffix() -> str:
    """``.mp4`` when an ffmpeg is available, else ``.gif``."""
    return ".mp4" if ffmpeg_exe() else ".gif"


def check_output(path, force: bool = False) -> pathlib.Path:
    """Validates a video path before any work: suffix, encoder, overwrite, parent folder.

    Raises:
      ReplayError: unknown suffix, an MP4 without ffmpeg, or an existing file without force.
    """
    path = pathlib.Path(path)
    suffix = path.suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise ReplayError(f"{path}: the video format follows the extension, one of "
                          f"{', '.join(VIDEO_SUFFIXES)}")
    if suffix == ".webp" and not webp_available():
        raise ReplayError(f"{path}: this Pillow has no WebP support; write a GIF or an MP4")
    if suffix == ".mp4" and ffmpeg_exe() is None:
        raise ReplayError(f"{path}: MP4 needs ffmpeg (Debian: apt-get install ffmpeg, or pip "
                          "install imageio-ffmpeg); or write a GIF (--out NAME.gif)")
    if path.exists() and not force:
        raise ReplayError(f"{path}: exists; pass --force to overwrite it")
    if not path.parent.is_dir():
        raise ReplayError(f"{path.parent}: no such directory")
    return path


def _frame_durations(num: int, fps: float, step_ms: int = 10) -> list[int]:
    """Frame durations (ms, multiples of ``step_ms``: GIF stores 10 ms units) whose running
    sum stays within ``step_ms / 2`` of real time at ``fps``."""
    ends = [round(1000.0 * (k + 1) / fps / step_ms) * step_ms for k in range(num)]
    starts = [0, *ends[:-1]]
    return [max(step_ms, b - a) for a, b in zip(starts, ends)]


def write_video(frames, path, fps: float) -> pathlib.Path:
    """Encodes RGB frames into ``path``: GIF or animated WebP (Pillow), MP4 (H.264 via ffmpeg).

    Args:
      frames: iterable of (H, W, 3) uint8 frames, all the same size.
      path: output file; its extension picks the format.
      fps: frames per second of playback (real time when it equals the render fps).

    Returns:
      The path written.
    """
    path = pathlib.Path(path)
    tmp = path.with_name(path.name + ".part" + path.suffix)
    suffix = path.suffix.lower()
    if suffix in (".gif", ".webp"):
        images = [Image.fromarray(f) for f in frames]
        if not images:
            raise ReplayError("no frames to write")
        if suffix == ".gif":
            # One palette from the first frame for all: no colour flicker, smaller files.
            palette = images[0].quantize(colors=128, method=Image.Quantize.MEDIANCUT)
            pal = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
            pal[0].save(tmp, format="GIF", save_all=True, append_images=pal[1:], loop=0,
                        duration=_frame_durations(len(pal), fps), optimize=False)
        else:
            # Lossy animated WebP: about 1/3 of the GIF's size, full colour.
            images[0].save(tmp, format="WEBP", save_all=True, append_images=images[1:], loop=0,
                           duration=_frame_durations(len(images), fps, 1), quality=65,
                           method=4)
    else:
        exe = ffmpeg_exe()
        if exe is None:
            raise ReplayError(f"{path}: MP4 needs ffmpeg")
        proc = None
        try:
            for f in frames:
                if proc is None:
                    h, w = f.shape[:2]
                    proc = subprocess.Popen(
                        [exe, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
                         "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-", "-an",
                         "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264",
                         "-pix_fmt", "yuv420p", "-crf", "23", "-movflags", "+faststart",
                         "-f", "mp4", str(tmp)],
                        stdin=subprocess.PIPE, stderr=subprocess.PIPE)
                proc.stdin.write(np.ascontiguousarray(f).tobytes())
        finally:
            if proc is not None:
                _, err = proc.communicate()
                if proc.returncode != 0:
                    tmp.unlink(missing_ok=True)
                    raise ReplayError(f"{path}: ffmpeg failed: "
                                      f"{err.decode(errors='replace').strip()[-300:]}")
        if proc is None:
            raise ReplayError("no frames to write")
    os.replace(tmp, path)
    return path


def objectives_line(vibration: float, velocity: float, wsm: float,
                    fx: float | None = None) -> str:
    """``"vib 0.52 g  v 138.5 mm/s  WSM 21.0 mm  f 0.12"``, for frames and captions."""
    text = f"vib {vibration:.3f} g  v {velocity:.1f} mm/s  WSM {wsm:.1f} mm"
    return text if fx is None else f"{text}  f(x) {fx:.4g}"


def render_clip(traj: Trajectory, path, renderer: FrameRenderer, fps: float = 30.0,
                start_s: float = 0.0, seconds: float | None = None,
                header: Sequence[str] = ()) -> pathlib.Path:
    """Renders ``traj`` (see :func:`render_frames`) into the video file ``path``."""
    frames = render_frames(traj, renderer, fps, start_s, seconds, header)
    return write_video(frames, path, fps)


# ---------------------------------------------------------------------------------------------
# Run directories


@dataclasses.dataclass(frozen=True)
class RunResult:
    """One row of a run's ``results.csv`` with the run's physics settings.

    Attributes:
      name: weight-vector name, e.g. "T2".
      weights: (3,) (w_a, w_v, w_wsm).
      objectives: (3,) vibration (g), velocity (mm/s), wsm (mm) found by the run.
      fx: the row's Tchebycheff value f(x).
      genome: (7,) float32, degrees x6 and rad/s.
      seconds: the run's ``eval.seconds`` (s).
      timestep_ms: the run's ``physics.timestep_ms`` (None: the model's).
      config: the run's config (None: a run directory without config.yaml: the defaults).
    """

    name: str
    weights: np.ndarray
    objectives: np.ndarray
    fx: float
    genome: np.ndarray
    seconds: float
    timestep_ms: float | None
    config: config_lib.Config | None = None


def load_results(run_dir) -> list[RunResult]:
    """All rows of ``run_dir/results.csv``, with ``run_dir/config.yaml``'s physics settings.

    A run directory without ``config.yaml`` gets the defaults (12 s, the model's timestep).

    Raises:
      ReplayError: not a run directory, or a malformed results.csv or config.yaml.
    """
    run_dir = pathlib.Path(run_dir)
    csv_path = run_dir / "results.csv"
    if not run_dir.is_dir():
        raise ReplayError(f"{run_dir}: not a directory")
    if not csv_path.is_file():
        raise ReplayError(f"{run_dir}: not a finished run directory (no results.csv)")
    seconds, timestep_ms, cfg = 12.0, None, None
    if (run_dir / "config.yaml").is_file():
        try:
            cfg = config_lib.load(run_dir / "config.yaml")
        except (ValueError, OSError) as e:
            raise ReplayError(f"{run_dir / 'config.yaml'}: {e}") from None
        seconds, timestep_ms = float(cfg.eval.seconds), cfg.physics.timestep_ms
    rows = []
    with open(csv_path, newline="") as fh:
        for rec in csv.DictReader(fh):
            try:
                rows.append(RunResult(
                    name=rec["name"],
                    weights=np.array([float(rec[k]) for k in ("w_a", "w_v", "w_wsm")]),
                    objectives=np.array([float(rec[k]) for k in objectives.OBJECTIVES]),
                    fx=float(rec["fx"]),
                    genome=np.array([float(rec[g]) for g in genome_lib.GENES], np.float32),
                    seconds=seconds, timestep_ms=timestep_ms, config=cfg))
            except (KeyError, TypeError, ValueError) as e:
                raise ReplayError(f"{csv_path}: malformed row {rec.get('name')!r} ({e})") from None
    return rows


def load_result(run_dir, name: str) -> RunResult:
    """The row ``name`` of a run's results (see :func:`load_results`).

    Raises:
      ReplayError: bad run directory or unknown name (the message lists the known ones).
    """
    rows = load_results(run_dir)
    for row in rows:
        if row.name == name:
            return row
    raise ReplayError(f"{run_dir}: no result named {name!r} (known: "
                      f"{', '.join(r.name for r in rows) or 'none'})")


def clip_header(name: str, weights=None, objs=None, fx=None) -> list[str]:
    """Text lines for a clip: name and weights, then the objectives."""
    first = name if weights is None else (
        f"{name}  w = ({', '.join(f'{w:.3g}' for w in weights)})")
    lines = [first]
    if objs is not None:
        lines.append(objectives_line(*objs, fx))
    return lines


def default_name(name: str, velocity: float, suffix: str) -> str:
    """``T2_v138mm-s.mp4``: name and forward velocity (mm/s, rounded)."""
    v = f"{velocity:.0f}" if math.isfinite(velocity) else "nan"
    return f"{name}_v{v}mm-s{suffix}"


# ---------------------------------------------------------------------------------------------
# Viewer


def check_display() -> None:
    """Raises ReplayError on Linux without an X11 or Wayland display."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        raise ReplayError("--viewer needs a display (DISPLAY is not set); write a video "
                          "instead (--out NAME.mp4 or NAME.gif)")


def view(traj: Trajectory, loop: bool = True) -> None:
    """Plays a replay in MuJoCo's interactive viewer in real time (needs a display).

    The viewer's camera tracks the torso. Closing the window ends it.

    Raises:
      ReplayError: no display, or the viewer cannot start.
    """
    check_display()
    import mujoco.viewer  # needs GLFW and a display

    m = traj.m
    d = mujoco.MjData(m)
    try:
        handle = mujoco.viewer.launch_passive(m, d)
    except Exception as e:  # noqa: BLE001 - GLFW/GL failures come in many types
        raise ReplayError(f"--viewer: cannot open the viewer ({e})") from None
    with handle as v:
        cam = tracking_camera(m)
        v.cam.type, v.cam.trackbodyid = cam.type, cam.trackbodyid
        v.cam.distance, v.cam.azimuth, v.cam.elevation = cam.distance, cam.azimuth, cam.elevation
        frame_s = 1.0 / 60.0
        stride = max(1, round(frame_s / traj.dt))
        while v.is_running():
            t0 = time.perf_counter()
            for i in range(0, len(traj.states), stride):
                if not v.is_running():
                    return
                with v.lock():
                    mujoco.mj_setState(m, d, traj.states[i], _FULL)
                    mujoco.mj_forward(m, d)
                v.sync()
                lag = t0 + i * traj.dt - time.perf_counter()
                if lag > 0:
                    time.sleep(lag)
            if not loop:
                return


# ---------------------------------------------------------------------------------------------
# Command line


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return v


def _size(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if not 16 <= v <= 4096:
        raise argparse.ArgumentTypeError(f"must be 16..4096 px, got {v}")
    return v


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m mjx_gait.replay",
        description="Re-simulate a gait with MuJoCo C and write a video (GIF or MP4 by the "
                    "extension) from a camera tracking the robot, objectives on the frames.")
    p.add_argument("run_dir", nargs="?", metavar="RUN_DIR", help="a finished run directory")
    p.add_argument("--name", help="the result to replay, e.g. T2 (with RUN_DIR)")
    p.add_argument("--genome", help="or any genome: A_FL,A_HL,K_FL,K_HL,O_FL,O_HL,w_sw "
                                    "(degrees x6, rad/s)")
    p.add_argument("--out", help="video file, .mp4, .gif or .webp (default: "
                                 "<name>_v<v>mm-s.mp4 in the current directory; .gif when no "
                                 "ffmpeg is found)")
    p.add_argument("--seconds", type=_positive,
                   help="gait seconds after the 0.75 s settle (default: the run's eval.seconds;"
                        " 12 with --genome)")
    p.add_argument("--timestep-ms", type=_positive,
                   help="physics step (ms) for --genome (default: the model's)")
    p.add_argument("--fps", type=_positive, default=30.0, help="frames per second (default 30)")
    p.add_argument("--width", type=_size, default=640, help="frame width px (default 640)")
    p.add_argument("--height", type=_size, default=480, help="frame height px (default 480)")
    p.add_argument("--fast", action="store_true",
                   help="render about 3x faster: smaller shadow map, no antialiasing")
    p.add_argument("--no-settle", action="store_true",
                   help="start the video at the gait start, not at the initial stand")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    p.add_argument("--viewer", action="store_true",
                   help="play it in MuJoCo's interactive viewer instead (needs a display)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """The command line; returns the exit status (2 for a user error)."""
    args = _parser().parse_args(argv)
    try:
        return _main(args)
    except ReplayError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


def _main(args) -> int:
    if (args.run_dir is None) == (args.genome is None):
        raise ReplayError("give either RUN_DIR --name NAME or --genome A_FL,...,w_sw")
    if args.run_dir is not None:
        if not args.name:
            raise ReplayError("RUN_DIR needs --name (e.g. --name T2)")
        if args.timestep_ms is not None:
            raise ReplayError("--timestep-ms is for --genome; a run replays at its own timestep")
        row = load_result(args.run_dir, args.name)
        genome, name, timestep_ms, cfg = row.genome, row.name, row.timestep_ms, row.config
        seconds = args.seconds or row.seconds
        header = clip_header(name, row.weights, row.objectives, row.fx)
        header[1] = "run: " + header[1]
        velocity = float(row.objectives[1])
    else:
        if args.name:
            raise ReplayError("--name needs RUN_DIR")
        try:
            genome = genome_lib.parse_genome(args.genome)
        except ValueError as e:
            raise ReplayError(str(e)) from None
        name, timestep_ms, seconds = "gait", args.timestep_ms, args.seconds or 12.0
        cfg = None
        header, velocity = None, None
    if timestep_ms is not None and abs(timestep_ms - round(timestep_ms)) > 1e-9:
        raise ReplayError(f"timestep {timestep_ms} ms: must be a whole number of ms")

    out = None
    if args.viewer:
        check_display()
    else:
        if args.out:
            out = check_output(args.out, args.force)
        elif velocity is not None:
            out = check_output(default_name(name, velocity, default_suffix()), args.force)
        renderer = FrameRenderer(args.width, args.height, args.fast)  # GL before physics

    traj = simulate(genome, seconds, timestep_ms, cfg)
    o = traj.objectives
    replayed = objectives_line(float(o.vibration), float(o.velocity), float(o.wsm))
    if header is None:
        header = [f"{name}  " + ",".join(f"{v:g}" for v in genome), replayed]
    print(f"replayed {seconds:g} s: {replayed}{'  (fallen)' if bool(o.fallen) else ''}")
    print(format_stats(gait_stats(traj)))
    if args.viewer:
        view(traj)
        return 0
    if out is None:
        out = check_output(default_name(name, float(o.velocity), default_suffix()), args.force)
    t0 = time.perf_counter()
    start = traj.gait_start_s if args.no_settle else 0.0
    render_clip(traj, out, renderer, args.fps, start_s=start, header=header)
    renderer.close()
    print(f"wrote {out} ({time.perf_counter() - t0:.1f} s to render)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
