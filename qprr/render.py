"""Headless videos of joint motions with MuJoCo's offscreen renderer, and a live viewer.

:func:`render_video` replays a :class:`~qprr.track.TrackingLog`, a
:class:`~qprr.trajectory.JointTrajectory` or an array of configurations with
``mujoco.Renderer`` and writes an MP4 (H.264 through imageio-ffmpeg) or a GIF, chosen by the
file suffix. The desired end-effector path is drawn as a green line and the actual end-effector
trail as an orange one.

OpenGL backend: MuJoCo picks its GL platform from ``MUJOCO_GL`` (``egl``, ``osmesa``, ``glfw``)
when its rendering module is imported. When ``MUJOCO_GL`` is unset and there is no display
(Linux without ``DISPLAY``/``WAYLAND_DISPLAY``), this module sets ``MUJOCO_GL=egl`` before the
first renderer is created; since ``mujoco`` is usually imported already (qprr imports it), the
GL-context module is then reloaded so it reads the new value. To choose a backend yourself,
export ``MUJOCO_GL`` before starting Python (e.g. ``MUJOCO_GL=osmesa`` for software rendering
when no EGL driver is installed). Headless EGL needs ``libegl1`` and a Mesa or GPU EGL driver
(Debian/Ubuntu: ``libegl1 libegl-mesa0``); OSMesa needs ``libosmesa6``.
"""

from __future__ import annotations

import copy
import importlib
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from qprr.errors import InputError, QprrError
from qprr.lie import check_positive
from qprr.robot import Robot
from qprr.scene import _camera, _subsample, add_polyline, add_sphere, default_camera
from qprr.track import TrackingLog
from qprr.trajectory import JointTrajectory

#: RGBA of the desired end-effector path and of the actual end-effector trail.
DESIRED_RGBA = np.array([0.10, 0.75, 0.25, 0.9], dtype=np.float32)
ACTUAL_RGBA = np.array([1.00, 0.45, 0.05, 1.0], dtype=np.float32)
#: Most segments drawn per polyline (longer ones are subsampled).
MAX_SEGMENTS = 400

_VIDEO_SUFFIXES = (".mp4", ".gif")


class RenderError(QprrError):
    """Rendering is impossible here: no display for the viewer, or no working OpenGL backend."""


def has_display() -> bool:
    """True when a window can be opened (always on macOS/Windows; DISPLAY/WAYLAND on Linux)."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _prepare_gl() -> None:
    """Default MUJOCO_GL to ``egl`` when headless, and make MuJoCo's GL module honour it."""
    if "MUJOCO_GL" in os.environ or has_display():
        return
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        from mujoco.rendering.classic import gl_context as glc  # MuJoCo ≥ 3.4
    except ImportError:  # pragma: no cover - older MuJoCo
        from mujoco import gl_context as glc  # type: ignore[no-redef,unused-ignore]
    if getattr(glc, "_MUJOCO_GL", None) != "egl":
        importlib.reload(glc)  # it read MUJOCO_GL (unset) when mujoco was first imported


def _renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    """An offscreen renderer, enlarging the model's framebuffer (on a copy) when needed."""
    _prepare_gl()
    if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
        model = copy.copy(model)
        model.vis.global_.offwidth = max(width, model.vis.global_.offwidth)
        model.vis.global_.offheight = max(height, model.vis.global_.offheight)
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as err:  # GL failures surface as ImportError/RuntimeError/FatalError
        backend = os.environ.get("MUJOCO_GL", "(unset: glfw)")
        raise RenderError(
            f"MuJoCo could not create an offscreen OpenGL context with MUJOCO_GL={backend}: "
            f"{err}. Headless rendering needs EGL (apt-get install libegl1 libegl-mesa0, "
            "MUJOCO_GL=egl) or OSMesa (apt-get install libosmesa6, MUJOCO_GL=osmesa); set "
            "MUJOCO_GL before starting Python."
        ) from err


# -- frames -----------------------------------------------------------------------------------


def _motion(robot: Robot, log_or_qs: Any, times: ArrayLike | None
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(t (N,), q (N, n), desired EE positions (M, 3) or None) of what to replay."""
    desired = None
    t: np.ndarray | None
    if isinstance(log_or_qs, TrackingLog):
        t, q = log_or_qs.t, log_or_qs.q
        if log_or_qs.pose_desired is not None:
            desired = log_or_qs.pose_desired[:, :3, 3]
        else:
            desired = log_or_qs.pose_planned[:, :3, 3]
    elif isinstance(log_or_qs, JointTrajectory):
        t, q = log_or_qs.t, log_or_qs.q
        if log_or_qs.pose_desired is not None:
            desired = log_or_qs.pose_desired[:, :3, 3]
    else:
        q = np.asarray(log_or_qs, dtype=np.float64)
        if q.ndim == 1:
            q = q[None, :]
        t = None if times is None else np.asarray(times, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != robot.n or q.shape[0] == 0:
        raise InputError("log_or_qs", f"expected a TrackingLog, JointTrajectory or an (N, "
                                      f"{robot.n}) array of configurations, got shape "
                                      f"{q.shape}.")
    if not np.all(np.isfinite(q)):
        raise InputError("log_or_qs", "configurations contain NaN or inf.")
    if times is not None and isinstance(log_or_qs, TrackingLog | JointTrajectory):
        raise InputError("times", "only for an array of configurations; a log or trajectory "
                                  "carries its own times.")
    if t is not None and (t.shape != (q.shape[0],) or np.any(np.diff(t) < 0)):
        raise InputError("times", f"expected {q.shape[0]} non-decreasing times, got shape "
                                  f"{t.shape}.")
    return (np.array([]) if t is None else t), q, desired


def _frame_configurations(t: np.ndarray, q: np.ndarray, fps: float) -> np.ndarray:
    """Configurations at frame times t_0 + f/fps, linearly interpolated (every row if no t)."""
    if t.size == 0 or t.size == 1:
        return q
    tf = t[0] + np.arange(int(np.floor((t[-1] - t[0]) * fps + 1e-9)) + 1) / fps
    # θ(t_f) by linear interpolation between samples (per joint).
    return np.stack([np.interp(tf, t, q[:, i]) for i in range(q.shape[1])], axis=1)


def _check_trace(trace: Any) -> np.ndarray | None:
    if trace is None:
        return None
    a = np.asarray(trace, dtype=np.float64)
    if a.size == 0:
        return np.zeros((0, 3))
    if a.ndim != 2 or a.shape[1] != 3 or not np.all(np.isfinite(a)):
        raise InputError("trace", f"expected a finite (M, 3) array of positions, got shape "
                                  f"{a.shape}.")
    return a


# -- public API -------------------------------------------------------------------------------


def render_video(
    robot: Robot,
    log_or_qs: TrackingLog | JointTrajectory | ArrayLike,
    path: str | os.PathLike[str],
    *,
    fps: float = 30,
    width: int = 640,
    height: int = 480,
    trace: ArrayLike | None = None,
    camera: Any = None,
    times: ArrayLike | None = None,
    trail: bool = True,
    shadows: bool = True,
    progress: Callable[[float], Any] | None = None,
) -> Path:
    """Render a joint motion offscreen and write it as an MP4 or GIF (by ``path`` suffix).

    Frames are taken at t_0 + f/fps, f = 0..⌊(t_N − t_0)·fps⌋, with θ linearly interpolated
    between samples; an array of configurations without ``times`` gives one frame per row.

    Args:
        robot: The robot whose model is drawn (its data is not touched).
        log_or_qs: A :class:`TrackingLog` (its measured θ), a :class:`JointTrajectory`
            (its planned θ_k) or an (N, n) array of configurations.
        path: Output file, ``.mp4`` (H.264, even width and height) or ``.gif``.
        fps: Frames per second.
        width: Image width in pixels (the model's offscreen buffer is enlarged on a copy of
            the model when smaller).
        height: Image height in pixels.
        trace: Desired end-effector positions (M, 3) drawn as a green line. None → the log's
            ``pose_desired`` (else its planned FK), or the trajectory's ``pose_desired``; an
            empty array draws none.
        camera: None (a free camera framed on the path, see :func:`default_camera`), a dict
            overriding
            ``lookat``/``distance``/``azimuth``/``elevation`` of that camera, a model camera
            name or id, or an ``mujoco.MjvCamera``.
        times: Sample times (N,) for an array of configurations.
        trail: Draw the actual end-effector trail (orange) up to the current frame.
        shadows: Render shadows (the costliest pass with software OpenGL such as llvmpipe).
        progress: Optional callable(fraction) after each frame.

    Returns:
        The path written.

    Raises:
        InputError: Bad motion, size, fps, suffix, trace or camera.
        RenderError: No working OpenGL backend (see the module docstring).
    """
    import imageio.v2 as imageio

    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in _VIDEO_SUFFIXES:
        raise InputError("path", f"unsupported video format {out.suffix!r}; use .mp4 or .gif.")
    rate = check_positive(fps, "fps", "frames/s")
    for name, v in (("width", width), ("height", height)):
        if not isinstance(v, int | np.integer) or v < 8:
            raise InputError(name, f"must be an integer ≥ 8 pixels, got {v!r}.")
        if suffix == ".mp4" and v % 2:
            raise InputError(name, f"H.264 needs an even {name}, got {v}.")
    t, q, desired = _motion(robot, log_or_qs, times)
    trace_pts = _check_trace(trace)
    if trace_pts is None:
        trace_pts = desired if desired is not None else np.zeros((0, 3))
    trace_pts = _subsample(trace_pts, MAX_SEGMENTS)
    frames_q = _frame_configurations(t, q, rate)

    model = robot.model
    data = mujoco.MjData(model)
    _, ee_pos = robot.frame_views(data)  # the end-effector site or body
    # End-effector positions at every frame, for the trail and the camera.
    ee = np.empty((len(frames_q), 3))
    for f, qf in enumerate(frames_q):
        data.qpos[:] = robot.full_qpos(qf)  # other joints (a gripper) at robot.qpos_ref
        mujoco.mj_kinematics(model, data)
        ee[f] = ee_pos
    cam = _camera(model, camera, np.vstack([ee, trace_pts]))

    shown = mujoco.MjvOption()
    if model.ngeom and np.all(model.geom_group >= 3):  # e.g. a Menagerie arm without meshes
        shown.geomgroup[:] = 1  # draw its collision geoms rather than nothing
    line_px = max(2.0, round(min(width, height) / 100.0))  # ≈ 5 px at 640×480
    out.parent.mkdir(parents=True, exist_ok=True)
    renderer = _renderer(model, int(width), int(height))
    try:
        if suffix == ".mp4":
            writer = imageio.get_writer(out, fps=rate, codec="libx264", quality=7,
                                        macro_block_size=2)
        else:  # GIF frame duration in ms
            writer = imageio.get_writer(out, mode="I", duration=1000.0 / rate, loop=0)
    except Exception:
        renderer.close()
        raise
    try:
        for f, qf in enumerate(frames_q):
            data.qpos[:] = robot.full_qpos(qf)
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=cam, scene_option=shown)
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = bool(shadows)
            if len(trace_pts):
                add_polyline(renderer.scene, trace_pts, DESIRED_RGBA, line_px)
            if trail and f > 0:
                add_polyline(renderer.scene, _subsample(ee[: f + 1], MAX_SEGMENTS), ACTUAL_RGBA,
                             line_px)
            writer.append_data(renderer.render())
            if progress is not None:
                progress((f + 1) / len(frames_q))
    finally:
        writer.close()
        renderer.close()
    return out


def view(
    robot: Robot,
    log_or_qs: TrackingLog | JointTrajectory | np.ndarray,
    *,
    times: np.ndarray | None = None,
    trace: np.ndarray | None = None,
    speed: float = 1.0,
    loop: bool = False,
) -> None:
    """Replay a motion in MuJoCo's interactive viewer (``mujoco.viewer.launch_passive``).

    Returns when the motion ends (or, with ``loop``, when the window is closed).

    Args:
        robot: The robot to show.
        log_or_qs: A :class:`TrackingLog`, a :class:`JointTrajectory` or (N, n) configurations.
        times: Sample times for an array of configurations (default 30 per second).
        trace: Desired end-effector positions (M, 3) to draw; default as in
            :func:`render_video`.
        speed: Playback speed factor (1 = real time).
        loop: Repeat until the viewer window is closed.

    Raises:
        RenderError: There is no display; use :func:`render_video` to write a video instead.
    """
    if not has_display():
        raise RenderError(
            "no display: qprr.view needs a window (DISPLAY or WAYLAND_DISPLAY is unset). "
            "Use qprr.render.render_video(robot, log, 'motion.mp4') to write a video instead."
        )
    rate = check_positive(speed, "speed")
    import mujoco.viewer

    t, q, desired = _motion(robot, log_or_qs, times)
    if t.size == 0:
        t = np.arange(len(q)) / 30.0
    elif t.size > 1:  # replay at 60 frames per second, not at every simulation step
        q = _frame_configurations(t, q, 60.0)
        t = t[0] + np.arange(len(q)) / 60.0
    trace_pts = _check_trace(trace)
    if trace_pts is None:
        trace_pts = desired if desired is not None else np.zeros((0, 3))
    trace_pts = _subsample(trace_pts, MAX_SEGMENTS)
    model = robot.model
    data = mujoco.MjData(model)
    with mujoco.viewer.launch_passive(model, data) as v:
        with v.lock():
            v.user_scn.ngeom = 0
            if len(trace_pts):
                add_polyline(v.user_scn, trace_pts, DESIRED_RGBA)
        while v.is_running():
            start = time.perf_counter()
            for k in range(len(q)):
                if not v.is_running():
                    return
                with v.lock():
                    data.qpos[:] = robot.full_qpos(q[k])
                    mujoco.mj_forward(model, data)
                v.sync()
                wait = (t[k] - t[0]) / rate - (time.perf_counter() - start)
                if wait > 0:
                    time.sleep(wait)
            if not loop:
                return


__all__ = [
    "ACTUAL_RGBA",
    "DESIRED_RGBA",
    "RenderError",
    "add_polyline",
    "add_sphere",
    "default_camera",
    "has_display",
    "render_video",
    "view",
]
