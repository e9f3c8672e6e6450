"""Rendering of ``LaneChange-v0``.

- Highway scenarios: highway-env's own road and vehicle graphics (pygame) drawn onto an
  off-screen surface, with the planned lane change as a polyline. No display is needed for
  ``rgb_array``; ``human`` opens a pygame window. (We draw with highway-env's ``RoadGraphics`` /
  ``VehicleGraphics`` directly rather than its ``EnvViewer``, which is tied to its own envs.)
- Synthetic (and given) scenarios: a matplotlib figure of y(x) and a_y(x), drawn with the Agg
  canvas (``rgb_array``) or in a pyplot window (``human``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lc_env.constants import mps_to_kmh
from lc_env.trajectory import lateral_accel, lateral_offset

__all__ = ["make_renderer", "HighwayRenderer", "PlotRenderer"]


def make_renderer(env: Any):
    """The renderer for ``env``'s traffic source and render mode."""
    if env.traffic == "highway":
        return HighwayRenderer(env.render_mode)
    return PlotRenderer(env.render_mode, env.a_lim)


class PlotRenderer:
    """y(x) and a_y(x) of the planned lane change; the feasible range is shaded."""

    def __init__(self, mode: str, a_lim: float, size_px: tuple[int, int] = (640, 420)) -> None:
        self.mode = mode
        self.a_lim = a_lim
        self.size_px = size_px
        self._fig = None

    def _figure(self):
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

    def render(self, scenario, last: dict | None) -> np.ndarray | None:
        fig = self._figure()
        ax_y, ax_a = fig.subplots(2, 1, sharex=True)
        v, lo, hi, sy = scenario.speed, scenario.sx_min, scenario.sx_max, scenario.lane_width
        for ax in (ax_y, ax_a):
            ax.axvspan(lo, hi, color="tab:green", alpha=0.12, label="feasible range")
        title = f"V_s = {mps_to_kmh(v):.1f} km/h, S_x in [{lo:.1f}, {hi:.1f}] m"
        if last is not None:
            sx = last["sx"]
            x = np.linspace(0.0, max(hi, sx) * 1.05, 300)
            ax_y.plot(x, lateral_offset(x, sx, sy), color="tab:blue", label=f"S_x = {sx:.1f} m")
            ax_a.plot(x, lateral_accel(x, sx, v, sy), color="tab:blue")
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
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        if self.mode == "human" and self._fig is not None:
            import matplotlib.pyplot as plt

            plt.close(self._fig)
        self._fig = None


class HighwayRenderer:
    """Road, vehicles (ego green, crashed red) and the planned path (red line).

    The view starts just behind the ego's position at the decision and spans about 270 m ahead,
    enough for the longest lane change. After a ``"simulate"`` step the vehicles are drawn at the
    end of the closed loop (where a collision happened, if any); otherwise at the decision.
    """

    PATH_COLOR = (220, 40, 40)

    def __init__(self, mode: str, size_px: tuple[int, int] = (960, 160), scaling: float = 3.5):
        import pygame

        self.mode = mode
        self.size_px = size_px
        self.scaling = scaling
        self._screen = None
        del pygame  # imported to fail early if missing; not kept (a module cannot be pickled)

    def render(self, scenario, last: dict | None) -> np.ndarray | None:
        import pygame
        from highway_env.road.graphics import RoadGraphics, WorldSurface

        scene = scenario.scene
        surface = WorldSurface(self.size_px, 0, pygame.Surface(self.size_px))
        surface.scaling = self.scaling
        surface.centering_position = [0.1, 0.5]
        x0, y0 = scene.start_position
        surface.move_display_window_to(
            np.array([x0, y0 + 0.5 * scenario.direction * scenario.lane_width])
        )
        RoadGraphics.display(scene.road, surface)
        if last is not None:
            sx = last["sx"]
            x = np.linspace(0.0, sx, 60)
            y = scenario.direction * lateral_offset(x, sx, scenario.lane_width)
            pts = [surface.pos2pix(x0 + xi, y0 + yi) for xi, yi in zip(x, y)]
            pts.append(surface.pos2pix(x0 + sx + 30.0, y0 + y[-1]))
            pygame.draw.lines(surface, self.PATH_COLOR, False, pts, 2)
        RoadGraphics.display_traffic(scene.road, surface, offscreen=True)
        frame = np.moveaxis(pygame.surfarray.array3d(surface), 0, 1).copy()
        if self.mode == "human":
            if self._screen is None:
                pygame.display.init()
                pygame.display.set_caption("LaneChange-v0")
                self._screen = pygame.display.set_mode(self.size_px)
            for event in pygame.event.get():
                if event.type == pygame.QUIT:
                    self.close()
                    return None
            self._screen.blit(surface, (0, 0))
            pygame.display.flip()
            return None
        return frame

    def close(self) -> None:
        if self._screen is not None:
            import pygame

            pygame.display.quit()
            self._screen = None
