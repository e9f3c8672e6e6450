"""Frames of ``LaneChange-v0``: highway frames with overlay, overview and close-up;
``rgb_array_list`` closed-loop animation; ``lc-planner render``."""

import numpy as np
import pytest

pytest.importorskip("highway_env")
pytest.importorskip("pygame")

import gymnasium as gym  # noqa: E402

from lc_env.rendering import HighwayRenderer  # noqa: E402
from planner.cli import main  # noqa: E402

H, W = HighwayRenderer.SIZE[1], HighwayRenderer.SIZE[0]


def _env(**kw):
    return gym.make("lc_env:LaneChange-v0", traffic="highway", **kw).unwrapped


def _path_pixels(frame: np.ndarray, top: int, bottom: int) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) of the path colour inside frame rows [top, bottom)."""
    band = frame[top:bottom]
    rows, cols = np.nonzero((band == HighwayRenderer.PATH_COLOR).all(axis=2))
    return rows + top, cols


@pytest.mark.parametrize("seed", [2, 11])
def test_highway_frame_size_content_and_path_between_the_lane_centres(seed):
    env = _env(render_mode="rgb_array", safety_check="simulate")
    env.reset(seed=seed)
    before = env.render()
    assert before.shape == (H, W, 3) and before.dtype == np.uint8
    assert before.std() > 10  # not blank: road, markings, vehicles, overlay
    text_band = before[: HighwayRenderer.TEXT_HEIGHT]
    assert (text_band > 200).all(axis=2).sum() > 200  # the overlay's text is drawn
    assert (before == HighwayRenderer.RANGE_COLOR).all(axis=2).sum() > 50  # feasible range
    geo = env._renderer.geometry(env.scenario)
    ov_top, ov_bottom = geo.top, geo.top + geo.height
    assert _path_pixels(before, ov_top, ov_bottom)[0].size == 0  # no path before the decision

    _, _, _, _, info = env.step(np.zeros(1, dtype=np.float32))
    after = env.render()
    assert after.shape == (H, W, 3)
    sc = env.scenario
    x0, y0 = sc.scene.start_position
    y1 = y0 + sc.direction * sc.lane_width
    # Overview: every path pixel lies between the two lane centres (line width 2 px) and spans
    # the decision point to the end of the drawn tail.
    rows, cols = _path_pixels(after, ov_top, ov_bottom)
    assert rows.size > 100
    lo, hi = sorted((geo.row(y0), geo.row(y1)))
    assert rows.min() >= lo - 2 and rows.max() <= hi + 2
    assert abs(cols.min() - geo.column(x0)) <= 2
    assert cols.max() >= geo.column(x0 + info["sx"]) - 2
    # Close-up (true scale, 12 px/m around the ego): the same holds with its own scale.
    top = HighwayRenderer.TEXT_HEIGHT + HighwayRenderer.OVERVIEW_HEIGHT
    rows, _ = _path_pixels(after, top, H)
    assert rows.size > 50
    mid = top + 0.5 * (H - top)
    s = HighwayRenderer.CLOSEUP_SCALING
    lo, hi = sorted((mid + (y0 - geo.y_mid) * s, mid + (y1 - geo.y_mid) * s))
    assert rows.min() >= lo - 3 and rows.max() <= hi + 3
    if info["collision"]:  # the crashed ego is drawn red
        assert (after == HighwayRenderer.CRASH_COLOR).all(axis=2).sum() > 20
    env.close()


def test_rgb_array_list_animates_the_closed_loop():
    env = _env(render_mode="rgb_array_list", safety_check="simulate", profile="mobility")
    env.reset(seed=5)
    _, _, _, _, info = env.step(np.array([-0.5], dtype=np.float32))
    frames = env.render()
    f = env.scenario.scene.frequency
    # The decision, then the closed loop's t = 0 and one frame per step (to T + post-horizon,
    # or to the collision).
    n_steps = int(np.ceil((info["duration"] + env.gap_acceptance.post_horizon) * f))
    assert len(frames) == n_steps + 2 or (info["collision"] and len(frames) < n_steps + 2)
    assert all(fr.shape == (H, W, 3) for fr in frames)
    assert env.render() == []  # frames are returned once
    # The ego moves: consecutive close-up bands differ.
    top = HighwayRenderer.TEXT_HEIGHT + HighwayRenderer.OVERVIEW_HEIGHT
    assert (frames[2][top:] != frames[-1][top:]).any()
    env.close()


def test_rgb_array_list_without_closed_loop_gives_decision_and_outcome():
    for kw in ({"traffic": "synthetic"}, {"traffic": "highway", "safety_check": "predict"}):
        env = gym.make("lc_env:LaneChange-v0", render_mode="rgb_array_list", **kw).unwrapped
        env.reset(seed=0)
        env.step(np.zeros(1, dtype=np.float32))
        frames = env.render()
        assert len(frames) == 2 and (frames[0] != frames[1]).any()
        env.close()


def test_given_scenario_on_a_highway_env_renders_the_plot():
    env = _env(render_mode="rgb_array")
    env.reset(options={"scenario": [25.0, 40.0, 120.0]})
    env.step(np.zeros(1, dtype=np.float32))
    frame = env.render()
    assert frame.ndim == 3 and frame.std() > 10
    env.reset(seed=1)  # back to a highway scene: the highway renderer again
    assert env.render().shape == (H, W, 3)
    env.close()


@pytest.mark.slow
def test_cli_render_writes_a_gif(tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "lc.gif"
    argv = ["render", "--policy", "always-shortest", "--seed", "5", "--out", str(out)]
    assert main(argv) == 0
    assert "frames ->" in capsys.readouterr().out
    with Image.open(out) as im:
        assert im.size == (W, H) and im.n_frames > 3
        first = out.read_bytes()
    assert main(argv) == 0
    assert out.read_bytes() == first  # the same seed gives the same GIF


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--policy", "no-such-policy"], "--policy"),
        (["--seed", "-1"], "--seed"),
        (["--fps", "0"], "--fps"),
        (["--actuator-lag", "0.1"], "--actuator-lag 0.1 needs --tracking"),
        (
            ["--tracking", "st", "--actuator-lag", "2"],
            "--actuator-lag must be a number in [0, 1] s",
        ),
        (["--out-suffix"], "--out must name a .gif"),
    ],
)
def test_cli_render_refuses_bad_input_without_writing(tmp_path, capsys, argv, message):
    out = tmp_path / ("lc.png" if argv == ["--out-suffix"] else "lc.gif")
    args = [a for a in argv if a != "--out-suffix"]
    assert main(["render", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()
