"""Video files of rendered gaits: GIF and animated WebP (Pillow), MP4 (H.264 via ffmpeg).

The format follows the extension. An existing file is never overwritten unless asked
(:func:`check_output`); files are written to a temporary name and renamed, so a failed encode
leaves nothing half-written.
"""

from __future__ import annotations

import math
import os
import pathlib
import shutil
import subprocess
from collections.abc import Sequence

import numpy as np
from PIL import Image, features

from mjx_gait.app.render import FrameRenderer, ReplayError, render_frames
from mjx_gait.app.trajectory import Trajectory
from mjx_gait.sim import checks

VIDEO_SUFFIXES = (".gif", ".mp4", ".webp")
"""Video formats by extension: GIF and animated WebP (Pillow), MP4 (H.264 through ffmpeg)."""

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
        raise ReplayError(checks.missing(f"{path}: MP4", "ffmpeg")
                          + "; or write a GIF (--out NAME.gif)")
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
            # Lossy animated WebP: about 1/3 of the GIF's size, full colour; method 2 encodes
            # in half the time of 4 for files ~6 % larger.
            images[0].save(tmp, format="WEBP", save_all=True, append_images=images[1:], loop=0,
                           duration=_frame_durations(len(images), fps, 1), quality=65,
                           method=2)
    else:
        exe = ffmpeg_exe()
        if exe is None:
            raise ReplayError(checks.missing(f"{path}: MP4", "ffmpeg"))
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


def objectives_text(values, names=None, fx: float | None = None) -> str:
    """:func:`objectives_line` of the objectives `names` (None or the paper's three: that
    line), else ``"vibration 0.520 g  cost_of_transport 0.938 ..."`` (each objective's
    registry unit, none for a dimensionless one, and digits)."""
    from mjx_gait.sim import objectives as objectives_lib

    values = [float(v) for v in values]
    if names is None or tuple(names) == objectives_lib.OBJECTIVES:
        return objectives_line(*values, fx)
    text = "  ".join(f"{o.name} {v:.{min(o.digits, 3)}f}" + ("" if o.unit == "1" else f" {o.unit}")
                     for o, v in zip(objectives_lib.specs(names), values))
    return text if fx is None else f"{text}  f(x) {fx:.4g}"


def render_clip(traj: Trajectory, path, renderer: FrameRenderer, fps: float = 30.0,
                start_s: float = 0.0, seconds: float | None = None,
                header: Sequence[str] = (), lines_at=None) -> pathlib.Path:
    """Renders ``traj`` (see :func:`render_frames`, also for ``lines_at``) into the video file
    ``path``."""
    frames = render_frames(traj, renderer, fps, start_s, seconds, header, lines_at)
    return write_video(frames, path, fps)


def clip_header(name: str, weights=None, objs=None, fx=None, names=None) -> list[str]:
    """Text lines for a clip: name and weights, then the objectives (`names`: theirs, default
    the paper's three)."""
    first = name if weights is None else (
        f"{name}  w = ({', '.join(f'{w:.3g}' for w in weights)})")
    lines = [first]
    if objs is not None:
        lines.append(objectives_text(objs, names, fx))
    return lines


def default_name(name: str, velocity: float, suffix: str) -> str:
    """``T2_v138mm-s.mp4``: name and forward velocity (mm/s, rounded)."""
    v = f"{velocity:.0f}" if math.isfinite(velocity) else "nan"
    return f"{name}_v{v}mm-s{suffix}"
