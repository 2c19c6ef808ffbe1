"""PNG picture of one frame: the field to scale, robots as rotated squares, the ball.

Absolute frame (team 0 starts defending -x). Team 0 is drawn blue, team 1
yellow (the MiroSot team colours); each robot carries its index, and its
front face (the side its heading points through) is drawn white.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from engine_c import field

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

TEAM_COLOURS = ("#1f5fd6", "#f2c40f")
BALL_COLOUR = "#ff7f0e"
FIELD_COLOUR = "#2e7d32"
LINE_COLOUR = "white"
WALL_COLOUR = "#202020"


def field_outline() -> np.ndarray:
    """Inner wall polygon `(N, 2)` with the corner triangles cut off and the goal mouths open."""
    hx, hy, c, g = field.HALF_LENGTH, field.HALF_WIDTH, field.CORNER_TRIANGLE, field.GOAL_HALF_WIDTH
    d = field.GOAL_DEPTH
    return np.array([
        (-hx + c, -hy), (hx - c, -hy), (hx, -hy + c), (hx, -g), (hx + d, -g), (hx + d, g),
        (hx, g), (hx, hy - c), (hx - c, hy), (-hx + c, hy), (-hx, hy - c), (-hx, g),
        (-hx - d, g), (-hx - d, -g), (-hx, -g), (-hx, -hy + c), (-hx + c, -hy),
    ])


def draw_field(ax: Axes) -> None:
    """Field surface, walls, goals, areas, centre line and circle, marks."""
    from matplotlib.patches import Circle, Polygon, Rectangle

    hx, hy = field.HALF_LENGTH, field.HALF_WIDTH
    margin = field.GOAL_DEPTH + 60.0
    ax.add_patch(Rectangle((-hx - margin, -hy - 60), 2 * (hx + margin), 2 * hy + 120,
                           color=WALL_COLOUR, zorder=0))
    ax.add_patch(Polygon(field_outline(), closed=True, facecolor=FIELD_COLOUR,
                         edgecolor=LINE_COLOUR, linewidth=1.5, zorder=1))
    for side in (-1, 1):
        for area in (field.goal_area(side), field.penalty_area(side)):
            ax.add_patch(Rectangle((area.x_min, area.y_min), area.x_max - area.x_min,
                                   area.y_max - area.y_min, fill=False, edgecolor=LINE_COLOUR,
                                   linewidth=1.0, zorder=2))
        px, py = field.penalty_mark(side)
        ax.plot([px], [py], "+", color=LINE_COLOUR, markersize=6, zorder=2)
    ax.plot([0, 0], [-hy, hy], color=LINE_COLOUR, linewidth=1.0, zorder=2)
    for side in (-1, 1):  # goal lines across the mouths
        ax.plot([side * hx, side * hx], [-field.GOAL_HALF_WIDTH, field.GOAL_HALF_WIDTH],
                color=LINE_COLOUR, linewidth=0.8, linestyle=":", zorder=2)
    ax.add_patch(Circle((0, 0), field.CENTRE_CIRCLE_RADIUS, fill=False, edgecolor=LINE_COLOUR,
                        linewidth=1.0, zorder=2))
    for mx, my in field.FREE_BALL_MARKS:
        ax.plot([mx], [my], "+", color=LINE_COLOUR, markersize=6, zorder=2)
    ax.set_xlim(-hx - margin, hx + margin)
    ax.set_ylim(-hy - 60, hy + 60)
    ax.set_aspect("equal")
    ax.set_axis_off()


def robot_corners(pose: np.ndarray) -> np.ndarray:
    """Corners `(..., 4, 2)` of robots at `pose (..., 3)`, squares of the rules' size."""
    h = field.ROBOT_HALF
    local = np.array([(h, h), (-h, h), (-h, -h), (h, -h)])
    c, s = np.cos(pose[..., 2])[..., None], np.sin(pose[..., 2])[..., None]
    x = pose[..., None, 0] + c * local[:, 0] - s * local[:, 1]
    y = pose[..., None, 1] + s * local[:, 0] + c * local[:, 1]
    return np.stack((x, y), axis=-1)


def draw_state(ax: Axes, robots: np.ndarray, ball: np.ndarray) -> None:
    """Robots `(2, 5, 3)` (absolute x, y, theta) and the ball `(2,)`."""
    from matplotlib.patches import Circle, Polygon

    robots = np.asarray(robots, dtype=float)
    if robots.shape != (2, 5, 3):
        raise ValueError(f"robots must have shape (2, 5, 3), got {robots.shape}")
    corners = robot_corners(robots)
    for team in range(2):
        for i in range(5):
            x, y, _ = robots[team, i]
            ax.add_patch(Polygon(corners[team, i], closed=True, facecolor=TEAM_COLOURS[team],
                                 edgecolor="black", linewidth=0.8, zorder=4))
            front = corners[team, i, [0, 3]]  # the face the heading points through
            ax.plot(front[:, 0], front[:, 1], color="white", linewidth=2.5, zorder=5)
            ax.text(x, y, str(i), ha="center", va="center", fontsize=7, color="black",
                    zorder=6, fontweight="bold")
    bx, by = np.asarray(ball, dtype=float)
    ax.add_patch(Circle((bx, by), field.BALL_RADIUS, facecolor=BALL_COLOUR, edgecolor="black",
                        linewidth=0.6, zorder=7))


@contextmanager
def _picture(robots: np.ndarray, ball: np.ndarray, title: str, dpi: int) -> Iterator[Figure]:
    """A figure with the field, the robots and the ball drawn; closed on leaving."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9.6, 7.4), dpi=dpi)
    try:
        draw_field(ax)
        draw_state(ax, robots, ball)
        if title:
            ax.set_title(title, fontsize=11)
        yield fig
    finally:
        plt.close(fig)


def render_png(
    path: str | Path,
    robots: np.ndarray,
    ball: np.ndarray,
    title: str = "",
    dpi: int = 100,
) -> Path:
    """Write a PNG of one frame to `path` and return the path."""
    out = Path(path)
    with _picture(robots, ball, title, dpi) as fig:
        fig.tight_layout()
        fig.savefig(out, format="png")
    return out


def render_rgb(robots: np.ndarray, ball: np.ndarray, title: str = "", dpi: int = 60) -> np.ndarray:
    """The same picture as an RGB array `(H, W, 3)` of uint8 (the env's `rgb_array` mode)."""
    with _picture(robots, ball, title, dpi) as fig:
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
