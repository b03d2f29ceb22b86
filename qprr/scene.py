"""What a video shows besides the robot: a camera framed on the motion, and the desired path
and the end-effector trail drawn as user geoms in MuJoCo's ``mjvScene``."""

from __future__ import annotations

import itertools
from typing import Any

import mujoco
import numpy as np

from qprr.errors import InputError


def _subsample(points: np.ndarray, most: int) -> np.ndarray:
    """At most ``most`` + 1 evenly spaced points, always keeping the last."""
    if len(points) <= most + 1:
        return points
    idx = np.unique(np.linspace(0, len(points) - 1, most + 1).round().astype(int))
    return np.asarray(points[idx])


def add_polyline(scene: mujoco.MjvScene, points: np.ndarray, rgba: np.ndarray,
                 width: float = 3.0, capsule: bool = False) -> None:
    """Append segments joining consecutive points to a scene (until ``maxgeom`` is reached).

    Each segment is set with ``mjv_connector`` after ``mjv_initGeom`` (MuJoCo's documented
    way to add user geoms to an ``mjvScene``).

    Args:
        scene: The scene, after ``mjv_updateScene`` / ``Renderer.update_scene``.
        points: Polyline vertices (M, 3), m.
        rgba: Colour.
        width: Line width in pixels (``mjGEOM_LINE``), or the capsule radius in m.
        capsule: Shaded capsules instead of lines (much slower with software GL).
    """
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) == 1:
        pts = np.vstack([pts, pts])
    rgba = np.asarray(rgba, dtype=np.float32)
    kind = mujoco.mjtGeom.mjGEOM_CAPSULE if capsule else mujoco.mjtGeom.mjGEOM_LINE
    for a, b in itertools.pairwise(pts):
        if scene.ngeom >= scene.maxgeom:
            return
        g = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(g, kind, np.zeros(3), np.zeros(3), np.eye(3).ravel(), rgba)
        mujoco.mjv_connector(g, kind, float(width), a, b)
        scene.ngeom += 1


def add_sphere(scene: mujoco.MjvScene, pos: np.ndarray, rgba: np.ndarray,
               radius: float = 0.012) -> None:
    """Append a sphere marker to a scene (if there is room)."""
    if scene.ngeom >= scene.maxgeom:
        return
    mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE,
                        np.full(3, radius), np.asarray(pos, dtype=np.float64),
                        np.eye(3).ravel(), np.asarray(rgba, dtype=np.float32))
    scene.ngeom += 1


def default_camera(model: mujoco.MjModel, points: np.ndarray | None = None) -> mujoco.MjvCamera:
    """A free camera framed on the motion's workspace.

    With ``points`` (the desired path and the end-effector positions) the camera looks at the
    centre of their bounding box from the side (perpendicular to the base → path direction,
    so the arm does not stand between the camera and the path), 35° from above, at the
    distance where that box fills about half the frame height (at least 0.7 m). Without
    points it shows the whole model (its ``statistic`` centre and extent).
    """
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.elevation = -35.0
    if points is None or not len(points):
        cam.lookat[:] = np.array(model.stat.center, dtype=np.float64)
        cam.distance = float(np.clip(1.4 * model.stat.extent, 1.6, 3.5))
        cam.azimuth = 135.0
        return cam
    pts = np.asarray(points, dtype=np.float64)
    lo, hi = np.min(pts, axis=0), np.max(pts, axis=0)
    centre = 0.5 * (lo + hi)
    cam.lookat[:] = centre
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 0.1)
    half_fov = np.radians(float(model.vis.global_.fovy)) / 2.0
    cam.distance = max(0.7, radius / np.tan(half_fov) / 0.5)
    # Look from beyond the path back towards the base (world origin) in the horizontal plane.
    away = centre[:2] if np.linalg.norm(centre[:2]) > 1e-6 else np.array([1.0, 0.0])
    cam.azimuth = float(np.degrees(np.arctan2(-away[1], -away[0]))) + 90.0
    return cam


def _camera(model: mujoco.MjModel, camera: Any, points: np.ndarray | None) -> Any:
    """Resolve the ``camera`` argument: None → default, dict → default with overrides."""
    if camera is None:
        return default_camera(model, points)
    if isinstance(camera, dict):
        cam = default_camera(model, points)
        for key, value in camera.items():
            if key not in ("lookat", "distance", "azimuth", "elevation"):
                raise InputError("camera", f"unknown free-camera field {key!r}; use lookat, "
                                           "distance, azimuth or elevation.")
            if key == "lookat":
                cam.lookat[:] = np.asarray(value, dtype=np.float64)
            else:
                setattr(cam, key, float(value))
        return cam
    if isinstance(camera, str):
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
            raise InputError("camera", f"the model has no camera named {camera!r}.")
        return camera
    if isinstance(camera, int | np.integer):
        if not -1 <= int(camera) < model.ncam:
            raise InputError("camera", f"camera id {camera} out of range (model has "
                                       f"{model.ncam}).")
        return int(camera)
    if isinstance(camera, mujoco.MjvCamera):
        return camera
    raise InputError("camera", "expected None, a dict of free-camera fields, a camera name/id "
                               "or an mujoco.MjvCamera.")


__all__ = ["add_polyline", "add_sphere", "default_camera"]
