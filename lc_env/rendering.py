"""Rendering of ``LaneChange-v0``.

- Highway scenarios (:class:`HighwayRenderer`): a 960×360 frame in three bands, drawn with
  pygame off-screen (no display needed for ``rgb_array``; ``human`` opens a window):

  1. a text overlay: V_s, the feasible range, the chosen S_x and its duration, peak |a_y|
     against the profile's limit (met or not), collision, and the time since the decision;
  2. an overview of the whole manoeuvre, 25 m behind to 275 m ahead of the decision point, with
     the lateral axis stretched (a 300 m × 7 m scene does not fit a frame at one scale): lanes,
     vehicles, the planned path and the feasible range of end points [S_x,min, S_x,max] shaded on
     the target lane, with distance ticks from the decision point;
  3. a true-scale close-up around the ego drawn with highway-env's own ``RoadGraphics`` /
     ``VehicleGraphics``, with the same path.

  Everything is in road coordinates: the path is the cubic from the ego's lane centre at the
  decision, as executed in the closed loop. With tracking (``LaneChange-v0``'s ``tracking=``)
  the driven path of the tracked point is drawn beside the plan (amber, under the red plan,
  with a "planned" / "driven" legend in the overview): from ``last["driven_path"]``, or during
  a closed loop from the driven ego itself (:func:`driven_path`). (We draw with highway-env's graphics classes
  directly rather than its ``EnvViewer``, which is tied to its own envs.)
- Synthetic (and given) scenarios (:class:`PlotRenderer`): a matplotlib figure of y(x) and
  a_y(x), drawn with the Agg canvas (``rgb_array``) or in a pyplot window (``human``); with a
  driven path, it is drawn beside the planned one in both panels (its a_y is V_s² κ of the
  driven path: the tracked speed is held at V_s).

Renderers keep no pygame objects between calls (fonts are cached per process), except the
window of ``render_mode="human"``; the environment drops its renderer when it is copied or
pickled, so an environment that has rendered can still be deep-copied and pickled.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from lc_env.constants import mps_to_kmh
from lc_env.extras import requires
from lc_env.families import CUBIC, Family
from lc_env.optimum import within_limit
from lc_env.scenarios.base import Scenario
from lc_env.trajectory import lane_change_figures_one, lateral_accel, lateral_offset

if TYPE_CHECKING:  # optional (figures, highway): imported where they are used
    import pygame
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

__all__ = [
    "make_renderer",
    "HighwayRenderer",
    "PlotRenderer",
    "OverviewGeometry",
    "driven_path",
]


def make_renderer(env: Any, scenario: Any, current: Any = None) -> PlotRenderer | HighwayRenderer:
    """The renderer for ``scenario`` in ``env``'s render mode: highway frames for a scenario with
    a highway-env scene, the plot otherwise (synthetic, or a given scenario on a highway env).
    ``current`` is reused when it is already the right kind."""
    mode = "human" if env.render_mode == "human" else "rgb_array"
    cls = HighwayRenderer if getattr(scenario, "scene", None) is not None else PlotRenderer
    family = getattr(env, "family", CUBIC)
    if isinstance(current, cls) and current.family is family:
        return current
    if current is not None:
        current.close()
    return cls(mode, env.a_lim, family=family)


def driven_path(scenario: Any, last: dict | None) -> tuple[np.ndarray, np.ndarray] | None:
    """The driven path to draw beside the plan, (x, y) arrays in the lane-change frame (x from
    the lane change's start along the road, y from the old lane's centre, signed like S_y; m),
    or None: ``last["driven_path"]`` (what the environment records with tracking), else, in a
    highway closed loop with tracking, the path the ego is driving. None before the decision."""
    if last is None:
        return None
    path = last.get("driven_path")
    if path is None:
        scene = getattr(scenario, "scene", None)
        path = getattr(getattr(scene, "ego", None), "driven_path", None)
    if path is None:
        return None
    x, y = (np.asarray(a, dtype=np.float64).reshape(-1) for a in path)
    return x, y


def _driven_lateral_accel(x: np.ndarray, y: np.ndarray, speed: float) -> np.ndarray:
    """V² κ along the driven path y(x) (m/s²): its lateral acceleration at the held speed."""
    keep = np.concatenate([[True], np.diff(x) > 1e-9])  # strictly increasing x (a frozen end)
    x, y = x[keep], y[keep]
    if x.size < 3:
        return np.zeros_like(x)
    dy = np.gradient(y, x)
    return speed * speed * np.gradient(dy, x) / (1.0 + dy * dy) ** 1.5


class PlotRenderer:
    """y(x) and a_y(x) of the planned lane change; the feasible range is shaded."""

    def __init__(
        self,
        mode: str,
        a_lim: float,
        size_px: tuple[int, int] = (640, 420),
        family: Family = CUBIC,
    ) -> None:
        with requires("figures", "plotting a synthetic scenario"):
            import matplotlib

        del matplotlib  # imported to fail early if missing
        self.mode = mode
        self.a_lim = a_lim
        self.size_px = size_px
        self.family = family
        self._fig: Figure | None = None

    def _figure(self) -> Figure:
        dpi = 80
        size = (self.size_px[0] / dpi, self.size_px[1] / dpi)
        if self.mode == "human":
            import matplotlib.pyplot as plt

            if self._fig is None or not plt.fignum_exists(self._fig.number):
                self._fig = plt.figure(figsize=size, dpi=dpi)
            self._fig.clf()
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self._fig = Figure(figsize=size, dpi=dpi)
            FigureCanvasAgg(self._fig)
        return self._fig

    def render(self, scenario: Scenario, last: dict | None) -> np.ndarray | None:
        fig = self._figure()
        ax_y, ax_a = fig.subplots(2, 1, sharex=True)
        v, lo, hi, sy = scenario.speed, scenario.sx_min, scenario.sx_max, scenario.lane_width
        for ax in (ax_y, ax_a):
            ax.axvspan(lo, hi, color="tab:green", alpha=0.12, label="feasible range")
        title = f"V_s = {mps_to_kmh(v):.1f} km/h, S_x in [{lo:.1f}, {hi:.1f}] m"
        if last is not None:
            sx = last["sx"]
            x = np.linspace(0.0, max(hi, sx) * 1.05, 300)
            fam = self.family
            driven = driven_path(scenario, last)
            prefix = "" if driven is None else "planned, "
            ax_y.plot(x, lateral_offset(x, sx, sy, family=fam), color="tab:blue",
                      label=f"{prefix}S_x = {sx:.1f} m ({fam.name})")  # fmt: skip
            ax_a.plot(x, lateral_accel(x, sx, v, sy, family=fam), color="tab:blue",
                      label=None if driven is None else "planned")  # fmt: skip
            if driven is not None:
                self._plot_driven(ax_y, ax_a, driven, v, scenario.direction)
            title += f"; chose S_x = {sx:.1f} m"
        ax_a.axhline(self.a_lim, color="tab:red", ls="--", lw=1, label="limit")
        ax_a.axhline(-self.a_lim, color="tab:red", ls="--", lw=1)
        ax_y.set(ylabel="y (m)", title=title, xlim=(0, 260))
        ax_a.set(xlabel="x (m)", ylabel="a_y (m/s²)")
        ax_y.legend(loc="lower right", fontsize=8)
        ax_a.legend(loc="lower right", fontsize=8)
        fig.tight_layout()
        if self.mode == "human":
            import matplotlib.pyplot as plt

            plt.pause(0.001)
            return None
        canvas = cast("FigureCanvasAgg", fig.canvas)  # _figure() gave the figure an Agg canvas
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    @staticmethod
    def _plot_driven(
        ax_y: Any, ax_a: Any, path: tuple[np.ndarray, np.ndarray], speed: float, direction: int
    ) -> None:
        """The driven path beside the plan: y(x) and its V_s² κ. The plot shows y from 0 to
        S_y > 0, so a lane change in the road's −y direction is mirrored onto it."""
        x, y = path
        y = -y if direction < 0 else y
        style = {"color": "tab:orange", "ls": "--", "lw": 1.5}
        ax_y.plot(x, y, label="driven", **style)
        keep = np.concatenate([[True], np.diff(x) > 1e-9])
        ax_a.plot(x[keep], _driven_lateral_accel(x, y, speed), label="driven", **style)

    def close(self) -> None:
        if self.mode == "human" and self._fig is not None:
            import matplotlib.pyplot as plt

            plt.close(self._fig)
        self._fig = None


@functools.lru_cache(maxsize=8)
def _font(size: int) -> pygame.font.Font:
    """pygame's default font at ``size`` px, made once per process (a Font cannot be pickled,
    so no renderer holds one)."""
    import pygame

    pygame.font.init()
    return pygame.font.Font(None, size)


@dataclass(frozen=True)
class OverviewGeometry:
    """How the overview band maps road coordinates (m) to frame pixels (column, row).

    Attributes:
        x_start: road x at the band's left edge, m.
        x_scale: pixels per metre along the road.
        y_mid: road y at the band's vertical centre, m (midway between the ego's lane and the
            target lane).
        y_scale: pixels per metre across the road (stretched: ``y_scale / x_scale`` times).
        top: first frame row of the band.
        height: rows of the band.
    """

    x_start: float
    x_scale: float
    y_mid: float
    y_scale: float
    top: int
    height: int

    def column(self, x: float) -> float:
        """Frame column of road x (m)."""
        return (x - self.x_start) * self.x_scale

    def row(self, y: float) -> float:
        """Frame row of road y (m); y grows downwards, as in highway-env."""
        return self.top + 0.5 * self.height + (y - self.y_mid) * self.y_scale

    def pixel(self, x: float, y: float) -> tuple[float, float]:
        """(column, row) of the road point (x, y), m."""
        return self.column(x), self.row(y)


class HighwayRenderer:
    """Frames of a highway scenario: text overlay, stretched overview, true-scale close-up.

    Drawn at the decision (before a step: no path yet) or after it: with
    ``safety_check="simulate"`` the vehicles stand where the closed loop left them (where a
    collision happened, if any), otherwise at the decision. :meth:`frame` also draws any moment
    of a running closed loop (``t``, s since the decision): the environment's
    ``render_mode="rgb_array_list"`` collects one such frame per simulation step.

    Colours: ego green (red once crashed), other vehicles blue, planned path red, driven path
    (with tracking) amber, feasible range of end points green.
    """

    SIZE = (960, 360)
    TEXT_HEIGHT = 64
    OVERVIEW_HEIGHT = 150
    BEHIND_M = 25.0
    AHEAD_M = 275.0
    CLOSEUP_SCALING = 12.0
    """Pixels per metre of the close-up (an 80 m window)."""
    PATH_COLOR = (220, 40, 40)
    DRIVEN_COLOR = (255, 190, 0)
    DRIVEN_WIDTH = 6
    """Pixels of the driven path's line, drawn under the plan's (2 px): where the two coincide,
    the driven path shows as an amber band around the red plan."""
    RANGE_COLOR = (40, 170, 60)
    ASPHALT = (100, 100, 100)
    VERGE = (200, 205, 190)
    TEXT_BG = (28, 30, 34)
    EGO_COLOR = (50, 200, 0)
    OTHER_COLOR = (100, 200, 255)
    CRASH_COLOR = (255, 100, 100)

    def __init__(self, mode: str, a_lim: float, family: Family = CUBIC) -> None:
        with requires("highway", "drawing highway frames"):
            import pygame

        self.mode = mode
        self.a_lim = float(a_lim)
        self.family = family
        self.size_px = self.SIZE
        self._screen: pygame.Surface | None = None
        del pygame  # imported to fail early if missing; not kept (a module cannot be pickled)

    # ----------------------------------------------------------------- geometry
    def geometry(self, scenario: Scenario) -> OverviewGeometry:
        """The overview band's mapping for ``scenario`` (fixed for the whole episode)."""
        x0, y0 = scenario.scene.start_position
        w = self.SIZE[0]
        x_scale = w / (self.BEHIND_M + self.AHEAD_M)
        sy = scenario.lane_width
        # Two lanes plus a metre of verge on each side fill the band.
        y_scale = self.OVERVIEW_HEIGHT / (2.0 * sy + 2.0)
        return OverviewGeometry(
            x_start=float(x0) - self.BEHIND_M,
            x_scale=x_scale,
            y_mid=float(y0) + 0.5 * scenario.direction * sy,
            y_scale=y_scale,
            top=self.TEXT_HEIGHT,
            height=self.OVERVIEW_HEIGHT,
        )

    @staticmethod
    def path_points(
        scenario: Scenario,
        sx: float,
        n: int = 80,
        tail_m: float = 30.0,
        family: Family = CUBIC,
    ) -> np.ndarray:
        """The planned path in road coordinates, shape (n + 1, 2) [x m, y m]: the cubic (or
        ``family``'s curve) from the ego's lane centre at the decision to the target lane's,
        then ``tail_m`` straight on."""
        x0, y0 = scenario.scene.start_position
        x = np.linspace(0.0, sx, n)
        y = scenario.direction * lateral_offset(x, sx, scenario.lane_width, family=family)
        pts = np.column_stack([x0 + x, y0 + y])
        return np.vstack([pts, [x0 + sx + tail_m, y0 + y[-1]]])

    @staticmethod
    def driven_points(scenario: Scenario, last: dict | None, n_max: int = 400) -> np.ndarray | None:
        """The driven path (:func:`driven_path`) in road coordinates, shape (m, 2) [x m, y m]
        with m ≤ ``n_max`` + 1 (evenly thinned, its last point kept), or None without one."""
        path = driven_path(scenario, last)
        if path is None or path[0].size < 2:
            return None
        x0, y0 = scenario.scene.start_position
        pts = np.column_stack([x0 + path[0], y0 + path[1]])
        step = max(1, math.ceil(len(pts) / n_max))
        return pts if step == 1 else np.vstack([pts[::step], pts[-1:]])

    # ------------------------------------------------------------------ drawing
    def render(
        self, scenario: Scenario, last: dict | None, t: float | None = None
    ) -> np.ndarray | None:
        """The frame (H, W, 3) uint8 for ``rgb_array``; shows it and returns None for ``human``."""
        frame = self.frame(scenario, last, t)
        if self.mode != "human":
            return frame
        import pygame

        if self._screen is None:
            pygame.display.init()
            pygame.display.set_caption("LaneChange-v0")
            self._screen = pygame.display.set_mode(self.SIZE)
        for event in pygame.event.get():
            if event.type == pygame.QUIT:
                self.close()
                return None
        self._screen.blit(pygame.surfarray.make_surface(np.moveaxis(frame, 0, 1)), (0, 0))
        pygame.display.flip()
        return None

    def frame(self, scenario: Scenario, last: dict | None, t: float | None = None) -> np.ndarray:
        """Draw one frame, shape (360, 960, 3) uint8.

        Args:
            scenario: a highway :class:`~lc_env.scenarios.base.Scenario` (with its scene).
            last: None before the decision, else at least ``{"sx": m, "collision": bool}``,
                and with tracking ``"driven_path"`` (:func:`driven_path`; drawn beside the
                plan, as is the path of an ego driving a tracked lane change).
            t: time since the decision, s, shown in the overlay (None: not shown).
        """
        import pygame

        surface = pygame.Surface(self.SIZE)
        w, h = self.SIZE
        sx = None if last is None else float(last["sx"])
        crashed = bool(last is not None and last.get("collision"))
        driven = None if sx is None else self.driven_points(scenario, last)
        self._draw_text(surface.subsurface((0, 0, w, self.TEXT_HEIGHT)), scenario, sx, crashed, t)
        geo = self.geometry(scenario)
        self._draw_overview(surface, geo, scenario, sx, crashed, driven)
        top = self.TEXT_HEIGHT + self.OVERVIEW_HEIGHT
        closeup = surface.subsurface((0, top, w, h - top))
        self._draw_closeup(closeup, geo, scenario, sx, crashed, driven)
        pygame.draw.line(surface, (255, 255, 255), (0, top), (w, top), 2)
        return np.moveaxis(pygame.surfarray.array3d(surface), 0, 1).copy()

    def _draw_text(
        self,
        surf: pygame.Surface,
        scenario: Scenario,
        sx: float | None,
        crashed: bool,
        t: float | None,
    ) -> None:
        from lc_env.constants import G

        surf.fill(self.TEXT_BG)
        font = _font(22)
        white, warn, bad = (235, 235, 235), (255, 190, 60), (255, 90, 90)
        line1 = (
            f"V_s {mps_to_kmh(scenario.speed):.1f} km/h    feasible S_x "
            f"{scenario.sx_min:.1f}-{scenario.sx_max:.1f} m    "
            f"limit {self.a_lim:.2f} m/s² ({self.a_lim / G:.2f} g)"
        )
        surf.blit(font.render(line1, True, white), (10, 8))
        x = 10
        if sx is None:
            parts = [("decision: choose S_x in the feasible range", white)]
        else:
            duration, peak, _ = lane_change_figures_one(
                sx, scenario.speed, scenario.lane_width, self.family
            )
            met = bool(within_limit(peak, self.a_lim))
            parts = [
                (f"S_x {sx:.1f} m   T {duration:.2f} s   ", white),
                (f"peak |a_y| {peak:.2f} m/s² ", white),
                ("(limit met)   " if met else "(limit EXCEEDED)   ", white if met else warn),
                ("collision: YES" if crashed else "collision: no", bad if crashed else white),
            ]
            if t is not None:
                parts.append((f"   t = {t:.1f} s", white))
        for text, color in parts:
            img = font.render(text, True, color)
            surf.blit(img, (x, 36))
            x += img.get_width()

    def _vehicle_color(self, vehicle: Any, ego: Any, crashed: bool) -> tuple[int, int, int]:
        if vehicle is ego:
            return self.CRASH_COLOR if crashed or vehicle.crashed else self.EGO_COLOR
        return self.CRASH_COLOR if vehicle.crashed else self.OTHER_COLOR

    def _draw_overview(
        self,
        surface: pygame.Surface,
        geo: OverviewGeometry,
        scenario: Scenario,
        sx: float | None,
        crashed: bool,
        driven: np.ndarray | None = None,
    ) -> None:
        import pygame

        w = self.SIZE[0]
        band = pygame.Rect(0, geo.top, w, geo.height)
        surface.fill(self.VERGE, band)
        surface.set_clip(band)  # lanes beyond the two shown are cut at the band's edges
        scene = scenario.scene
        x_end = geo.x_start + w / geo.x_scale
        borders: list[float] = []
        for lane in scene.road.network.lanes_list():
            yc, half = float(lane.start[1]), 0.5 * float(lane.width_at(0.0))
            top, bottom = geo.row(yc - half), geo.row(yc + half)
            if bottom < geo.top or top > geo.top + geo.height:
                continue
            surface.fill(self.ASPHALT, pygame.Rect(0, round(top), w, round(bottom - top)))
            borders += [yc - half, yc + half]
        edges = (min(borders), max(borders)) if borders else ()
        for yb in sorted(set(round(b, 6) for b in borders)):
            r = round(geo.row(yb))
            if yb in edges:
                pygame.draw.line(surface, (255, 255, 255), (0, r), (w, r), 2)
            else:  # dashes 3 m long every 9 m, fixed to the road so they do not move with the view
                start = math.floor(geo.x_start / 9.0) * 9.0
                for xd in np.arange(start, x_end, 9.0):
                    c0, c1 = geo.column(xd), geo.column(xd + 3.0)
                    pygame.draw.line(surface, (255, 255, 255), (c0, r), (c1, r), 2)
        x0, y0 = scene.start_position
        y_target = float(y0) + scenario.direction * scenario.lane_width
        half = 0.5 * scenario.lane_width
        # Feasible range of end points on the target lane: shaded, with its two ends marked.
        c_lo, c_hi = geo.column(x0 + scenario.sx_min), geo.column(x0 + scenario.sx_max)
        r_top, r_bot = geo.row(y_target - half), geo.row(y_target + half)
        shade = pygame.Surface((max(1, round(c_hi - c_lo)), round(r_bot - r_top)), pygame.SRCALPHA)
        shade.fill((*self.RANGE_COLOR, 70))
        surface.blit(shade, (round(c_lo), round(r_top)))
        for c in (c_lo, c_hi):
            pygame.draw.line(surface, self.RANGE_COLOR, (c, r_top), (c, r_bot), 3)
        if driven is not None:
            pts = [geo.pixel(px, py) for px, py in driven]
            pygame.draw.lines(surface, self.DRIVEN_COLOR, False, pts, self.DRIVEN_WIDTH)
        if sx is not None:
            pts = [
                geo.pixel(px, py) for px, py in self.path_points(scenario, sx, family=self.family)
            ]
            pygame.draw.lines(surface, self.PATH_COLOR, False, pts, 2)
        for v in scene.road.vehicles:
            corners = _rectangle(v.position, v.heading, v.LENGTH, v.WIDTH)
            poly = [geo.pixel(cx, cy) for cx, cy in corners]
            pygame.draw.polygon(surface, self._vehicle_color(v, scene.ego, crashed), poly)
            pygame.draw.polygon(surface, (30, 30, 30), poly, 1)
        surface.set_clip(None)
        small = _font(18)
        for d in range(0, int(self.AHEAD_M) + 1, 50):
            c = geo.column(x0 + d)
            bottom = geo.top + geo.height
            pygame.draw.line(surface, (40, 40, 40), (c, bottom - 8), (c, bottom - 1), 1)
            surface.blit(small.render(f"{d} m", True, (40, 40, 40)), (c + 3, bottom - 16))
        ratio = geo.y_scale / geo.x_scale
        label = small.render(f"overview, lateral scale x{ratio:.0f}", True, (40, 40, 40))
        surface.blit(label, (w - label.get_width() - 6, geo.top + 3))
        if driven is not None:
            self._draw_legend(surface, geo.top + 3)

    def _draw_legend(self, surface: pygame.Surface, row: int) -> None:
        """The legend: "planned" and "driven", each after a stroke of its line."""
        import pygame

        small, x = _font(18), 6
        for text, color, width in (
            ("planned", self.PATH_COLOR, 2),
            ("driven", self.DRIVEN_COLOR, self.DRIVEN_WIDTH),
        ):
            y = row + 6
            pygame.draw.line(surface, color, (x, y), (x + 18, y), width)
            img = small.render(text, True, (40, 40, 40))
            surface.blit(img, (x + 22, row))
            x += 22 + img.get_width() + 12

    def _draw_closeup(
        self,
        surf: pygame.Surface,
        geo: OverviewGeometry,
        scenario: Scenario,
        sx: float | None,
        crashed: bool,
        driven: np.ndarray | None = None,
    ) -> None:
        import pygame
        from highway_env.road.graphics import RoadGraphics, WorldSurface

        scene = scenario.scene
        size = surf.get_size()
        world = WorldSurface(size, 0, pygame.Surface(size))
        world.scaling = self.CLOSEUP_SCALING
        world.centering_position = [0.3, 0.5]
        world.move_display_window_to(np.array([scene.ego.position[0], geo.y_mid]))
        RoadGraphics.display(scene.road, world)
        x0, y0 = scene.start_position
        y_target = float(y0) + scenario.direction * scenario.lane_width
        half = 0.5 * scenario.lane_width
        for end in (scenario.sx_min, scenario.sx_max):
            a = world.pos2pix(x0 + end, y_target - half)
            b = world.pos2pix(x0 + end, y_target + half)
            pygame.draw.line(world, self.RANGE_COLOR, a, b, 3)
        if driven is not None:
            pts = [world.pos2pix(px, py) for px, py in driven]
            pygame.draw.lines(world, self.DRIVEN_COLOR, False, pts, self.DRIVEN_WIDTH)
        if sx is not None:
            path = self.path_points(scenario, sx, family=self.family)
            pts = [world.pos2pix(px, py) for px, py in path]
            pygame.draw.lines(world, self.PATH_COLOR, False, pts, 2)
        ego = scene.ego
        # highway-env colours a vehicle by its ``color`` first; show the ego's crash in red.
        color = getattr(ego, "color", None)
        ego.color = self._vehicle_color(ego, ego, crashed)
        try:
            RoadGraphics.display_traffic(scene.road, world, offscreen=True)
        finally:
            ego.color = color
        surf.blit(world, (0, 0))
        label = _font(18).render("close-up, true scale", True, (235, 235, 235))
        surf.blit(label, (size[0] - label.get_width() - 6, 4))

    def close(self) -> None:
        if self._screen is not None:
            import pygame

            pygame.display.quit()
            self._screen = None


def _rectangle(
    position: np.ndarray, heading: float, length: float, width: float
) -> list[tuple[float, float]]:
    """Corners (road frame, m) of a vehicle's footprint centred at ``position``."""
    c, s = math.cos(heading), math.sin(heading)
    px, py = float(position[0]), float(position[1])
    out = []
    for dx, dy in ((0.5, 0.5), (0.5, -0.5), (-0.5, -0.5), (-0.5, 0.5)):
        lx, ly = dx * length, dy * width
        out.append((px + lx * c - ly * s, py + lx * s + ly * c))
    return out
