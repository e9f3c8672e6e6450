"""Tracking in highway traffic: the driven ego in the closed loop among highway-env's IDM/MOBIL
vehicles (``simulate_lane_change(..., tracking=)``), the driven path in the frames, and
``lc-planner render --tracking``."""

import math

import numpy as np
import pytest

pytest.importorskip("highway_env")
pytest.importorskip("pygame")

import gymnasium as gym  # noqa: E402

from lc_env.gap_acceptance import GapAcceptanceConfig  # noqa: E402
from lc_env.rendering import HighwayRenderer, PlotRenderer, driven_path  # noqa: E402
from lc_env.scenarios.highway import (  # noqa: E402
    HighwayScenarioSampler,
    _DrivenVehicle,
    _PlannedVehicle,
    simulate_lane_change,
)
from lc_env.tracking.scores import DRIVEN_KEYS  # noqa: E402
from lc_env.tracking.simulate import TrackingConfig, track  # noqa: E402
from planner.cli import main  # noqa: E402

# Seeds of the default sampler: 0 changes lanes towards -y (direction -1), 2 towards +y.
SEEDS = {0: -1, 2: 1}


def _scenario(seed: int):
    """A fresh highway scenario of ``seed`` (each call builds its own scene)."""
    return HighwayScenarioSampler().sample(np.random.default_rng(seed))


def _mid(sc) -> float:
    return 0.5 * (sc.sx_min + sc.sx_max)


def _driven_count(frame: np.ndarray) -> int:
    return int((frame == HighwayRenderer.DRIVEN_COLOR).all(axis=2).sum())


# ---------------------------------------------------------------- the closed loop
@pytest.mark.parametrize("seed", sorted(SEEDS))
def test_without_tracking_the_closed_loop_is_unchanged(seed):
    a, b = _scenario(seed), _scenario(seed)
    sx = _mid(a)
    seen_a, seen_b = [], []
    out_a = simulate_lane_change(
        a, sx, on_step=lambda t, c: seen_a.append(a.scene.ego.position.copy())
    )
    out_b = simulate_lane_change(
        b, sx, on_step=lambda t, c: seen_b.append(b.scene.ego.position.copy()), tracking=None
    )
    assert out_a == out_b  # bit for bit (floats compared exactly)
    assert isinstance(b.scene.ego, _PlannedVehicle)
    assert np.array_equal(np.array(seen_a), np.array(seen_b))
    for va, vb in zip(a.scene.road.vehicles, b.scene.road.vehicles):
        assert np.array_equal(va.position, vb.position) and va.heading == vb.heading
        assert va.speed == vb.speed


@pytest.mark.slow
@pytest.mark.parametrize("model", ["st", "ks"])
@pytest.mark.parametrize("seed", sorted(SEEDS))
def test_tracked_ego_drives_the_driven_trajectory_into_the_target_lane(seed, model):
    sc, planned = _scenario(seed), _scenario(seed)
    assert sc.direction == SEEDS[seed]
    sx = _mid(sc)
    positions = []
    out = simulate_lane_change(
        sc, sx, on_step=lambda t, c: positions.append((t, *sc.scene.ego.position)), tracking=model
    )
    ref = simulate_lane_change(planned, sx)
    assert set(out) == set(ref) == {"collision", "min_gap", "min_ttc"}
    assert isinstance(out["collision"], bool) and not math.isnan(out["min_gap"])
    ego = sc.scene.ego
    assert isinstance(ego, _DrivenVehicle) and ego in sc.scene.road.vehicles
    x0, y0 = sc.scene.start_position
    sy = sc.direction * sc.lane_width
    # Ends in the target lane (settled: within 0.1 m and 0.5° of its centre line).
    assert ego.position[1] == pytest.approx(y0 + sy, abs=0.1)
    assert ego.lane_index[2] == round((y0 + sy) / sc.lane_width)
    assert abs(ego.heading) < math.radians(0.5)
    # It moved along the lane change driven on the model, in road coordinates (shifted by the
    # start), whatever the traffic did: the tracking controller follows the plan.
    _, tr = track([sc.speed], [sx], [sy], "cubic", model, trace=True)
    t, px, py = np.array(positions).T
    np.testing.assert_allclose(px - x0, np.interp(t, tr.t, tr.x[:, 0]), atol=1e-9)
    np.testing.assert_allclose(py - y0, np.interp(t, tr.t, tr.y[:, 0]), atol=1e-9)
    # ... which is the plan, to within the tracking error, and at the planned speed.
    assert ego.position[0] == pytest.approx(planned.scene.ego.position[0], abs=0.5)
    assert ego.speed == pytest.approx(sc.speed, rel=1e-3)


@pytest.mark.slow
def test_tracked_ego_goes_straight_on_past_the_driven_trajectory():
    # A post-horizon longer than the settle window: the trajectory is driven long enough.
    sc = _scenario(2)
    sx, post = _mid(sc), 4.0
    cfg = TrackingConfig(settle_window=1.0)
    out = simulate_lane_change(sc, sx, GapAcceptanceConfig(post_horizon=post), tracking=cfg)
    assert set(out) == {"collision", "min_gap", "min_ttc"}
    ego = sc.scene.ego
    n = math.ceil((sx / sc.speed + post) * sc.scene.frequency)
    x0, y0 = sc.scene.start_position
    assert ego.position[0] - x0 == pytest.approx(sc.speed * n / sc.scene.frequency, abs=0.5)
    assert ego.position[1] == pytest.approx(y0 + sc.lane_width, abs=0.1)
    path_x, _ = ego.driven_path
    assert path_x[-1] >= ego.position[0] - x0 - sc.speed * 0.05


def test_bad_tracking_is_refused_before_the_scene_is_used():
    sc = _scenario(2)
    with pytest.raises(ValueError, match="tracking"):
        simulate_lane_change(sc, _mid(sc), tracking="mb")
    assert not sc.scene.simulated  # the scene can still be simulated
    assert set(simulate_lane_change(sc, _mid(sc))) == {"collision", "min_gap", "min_ttc"}


# ---------------------------------------------------------------- the environment
@pytest.mark.slow
def test_env_highway_simulate_with_tracking_steps_and_reports_driven_keys():
    env = gym.make("LaneChange-v0", traffic="highway", safety_check="simulate", tracking="st")
    env.reset(seed=2)
    _, reward, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
    assert terminated is True and truncated is False and type(reward) is float
    assert info["safety_check"] == "simulate" and isinstance(info["collision"], bool)
    for key in (*DRIVEN_KEYS, "driven_meets_limit", "planned_reward"):
        assert key in info, key
    assert info["tracking_ok"] is True and info["max_lateral_tracking_error"] < 0.5
    assert isinstance(env.unwrapped.scenario.scene.ego, _DrivenVehicle)
    env.close()


@pytest.mark.slow
def test_rgb_array_list_with_tracking_draws_the_driven_ego_and_path():
    env = gym.make(
        "LaneChange-v0",
        traffic="highway",
        safety_check="simulate",
        render_mode="rgb_array_list",
        tracking="st",
    ).unwrapped
    env.reset(seed=2)
    env.step(np.zeros(1, dtype=np.float32))
    frames = env.render()
    assert len(frames) > 3
    assert _driven_count(frames[0]) == 0  # the decision: no path yet
    assert all(_driven_count(f) > 100 for f in frames[1:])  # every closed-loop step
    env.close()


# ---------------------------------------------------------------- frames
def _offset_path(sc, sx, offset=0.4):
    """A made-up driven path: the plan shifted by ``offset`` m (lane-change frame)."""
    from lc_env.trajectory import lateral_offset

    x = np.linspace(0.0, sx + 40.0, 500)
    y = sc.direction * lateral_offset(x, sx, sc.lane_width) + offset
    return x, y


def test_highway_frame_draws_a_driven_path_only_when_there_is_one():
    sc = _scenario(2)
    sx = _mid(sc)
    r = HighwayRenderer("rgb_array", 1.18)
    plain = r.frame(sc, {"sx": sx, "collision": False})
    again = r.frame(sc, {"sx": sx, "collision": False})
    assert np.array_equal(plain, again) and _driven_count(plain) == 0
    last = {"sx": sx, "collision": False, "driven_path": _offset_path(sc, sx)}
    drawn = r.frame(sc, last)
    assert drawn.shape == plain.shape and drawn.std() > 10
    assert (drawn != plain).any(axis=2).sum() > 500
    assert _driven_count(drawn) > 300
    # The plan is still drawn (on top), in both bands, and the legend names both lines.
    top = HighwayRenderer.TEXT_HEIGHT
    mask = (drawn == HighwayRenderer.PATH_COLOR).all(axis=2)
    assert mask[top : top + HighwayRenderer.OVERVIEW_HEIGHT].sum() > 100
    assert mask[top + HighwayRenderer.OVERVIEW_HEIGHT :].sum() > 50
    # No driven path before the decision, even if one is passed.
    assert driven_path(sc, None) is None
    r.close()


def test_plot_frame_draws_the_driven_path_beside_the_plan():
    env = gym.make("LaneChange-v0", render_mode="rgb_array").unwrapped
    env.reset(seed=0)
    sc = env.scenario
    sx = _mid(sc)
    r = PlotRenderer("rgb_array", env.a_lim)
    plain = r.render(sc, {"sx": sx})
    drawn = r.render(sc, {"sx": sx, "driven_path": _offset_path(sc, sx, 0.2)})
    assert plain.shape == drawn.shape and drawn.std() > 10
    assert (plain != drawn).any(axis=2).sum() > 300
    r.close()


@pytest.mark.slow
@pytest.mark.parametrize("traffic", ["highway", "synthetic"])
def test_env_frame_with_tracking_differs_from_one_without(traffic):
    frames = {}
    for tracking in (None, "st"):
        env = gym.make(
            "LaneChange-v0",
            traffic=traffic,
            safety_check="simulate",
            render_mode="rgb_array",
            tracking=tracking,
        )
        env.reset(seed=2)
        env.step(np.zeros(1, dtype=np.float32))
        frames[tracking] = env.render()
        env.close()
    plain, drawn = frames[None], frames["st"]
    assert plain.shape == drawn.shape and drawn.std() > 10
    assert (plain != drawn).any(axis=2).sum() > 200
    if traffic == "highway":
        assert _driven_count(plain) == 0 and _driven_count(drawn) > 300


# ---------------------------------------------------------------- lc-planner render
@pytest.mark.slow
def test_cli_render_with_tracking_writes_a_gif(tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "lc.gif"
    argv = ["render", "--policy", "planner-pcomf", "--seed", "2", "--fps", "20",
            "--tracking", "st", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "driven on ST" in text and "frames ->" in text
    with Image.open(out) as im:
        assert im.size == (HighwayRenderer.SIZE[0], HighwayRenderer.SIZE[1])
        assert im.n_frames > 3


@pytest.mark.parametrize("value", ["bogus", "mb"])
def test_cli_render_refuses_an_unknown_tracking(tmp_path, capsys, value):
    out = tmp_path / "lc.gif"
    with pytest.raises(SystemExit) as exc:  # argparse's choices: exit status 2, one line
        main(["render", "--tracking", value, "--out", str(out)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--tracking" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_render_args_validate_tracking():
    from planner.cli.render import Args

    assert Args(out="a.gif").tracking == "none"
    assert Args(out="a.gif", tracking="ks").tracking == "ks"
    with pytest.raises(ValueError, match="--tracking"):
        Args(out="a.gif", tracking="bogus")
