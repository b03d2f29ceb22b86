"""The demo video: a light sky, a camera framed on the path, progress bars that end at 100 %."""

import imageio.v3 as iio
import numpy as np
import pytest

import qprr
from qprr.demo import _Bar, demo_path
from qprr.render import RenderError, _renderer, default_camera, render_video


@pytest.fixture(scope="module")
def panda():
    robot = qprr.Robot.load("panda")
    try:
        _renderer(robot.model, 32, 32).close()
    except RenderError as err:
        pytest.skip(f"no working MuJoCo OpenGL backend: {err}")
    return robot


@pytest.mark.parametrize("name", ["panda", "ur5e", "planar3r"])
def test_shipped_models_have_a_skybox(name):
    import mujoco

    model = qprr.Robot.load(name).model
    kinds = [int(model.tex_type[i]) for i in range(model.ntex)]
    assert int(mujoco.mjtTexture.mjTEXTURE_SKYBOX) in kinds


def test_camera_looks_at_the_path_from_the_side():
    robot = qprr.Robot.load("panda")
    path = demo_path(robot)
    pts = np.array([path.pose(t)[:3, 3] for t in np.linspace(0, path.duration, 50)])
    cam = default_camera(robot.model, pts)
    np.testing.assert_allclose(cam.lookat, 0.5 * (pts.min(0) + pts.max(0)), atol=1e-12)
    assert 0.7 <= cam.distance < 1.5  # the path fills about half the frame, not a quarter
    centre = cam.lookat[:2]
    view = np.array([np.cos(np.radians(cam.azimuth)), np.sin(np.radians(cam.azimuth))])
    assert abs(view @ centre) / np.linalg.norm(centre) < 1e-9  # perpendicular to base → path


def test_frames_have_a_light_sky_and_the_path_in_view(panda, tmp_path):
    path = demo_path(panda, 0.1)
    traj = qprr.resolved_rate(panda, path, panda.home, qprr.Damped(rho=0.02), dt=0.02)
    log = qprr.track(panda, traj, desired=path)
    fractions = []
    out = render_video(panda, log, tmp_path / "v.gif", fps=5, width=640, height=480,
                       shadows=False, progress=fractions.append)
    frames = iio.imread(out, index=None)
    assert frames.shape[1:] == (480, 640, 3)
    top = frames[:, :40].reshape(-1, 3).mean(axis=0)
    assert top.min() > 150  # sky or floor, not black
    # the desired path (green) shows: pixels far greener than red and blue
    f = frames[-1].astype(int)
    green = (f[..., 1] > 120) & (f[..., 1] > f[..., 0] + 60) & (f[..., 1] > f[..., 2] + 40)
    assert green.sum() > 100
    assert fractions[-1] == 1.0 and fractions == sorted(fractions)


def test_progress_bar_ends_at_100_percent_without_a_rate(capsys):
    bar = _Bar(True, "planning")
    for k in range(0, 100, 7):
        bar(k / 100)
    bar.close()
    assert bar.last == 100
    if bar.bar is not None:  # tqdm installed: its format shows percent and time, no "%/s"
        assert "rate" not in _Bar.FORMAT and "{percentage" in _Bar.FORMAT
    else:
        assert "planning: 100%" in capsys.readouterr().err
