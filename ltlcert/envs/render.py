"""Pictures for ``render_mode="rgb_array"``: the workspace, its regions and the cars, as an
(H, W, 3) uint8 array drawn with numpy alone (no display, no matplotlib, ~1 ms a frame).

North is up: row 0 is y = ymax, column 0 is x = xmin. Regions are filled in light colours
(in the order of the workspace's regions), each car is a dark disc with a line along its
heading θ.
"""

from __future__ import annotations

import numpy as np

from ltlcert.envs.workspace import Workspace

__all__ = ["render_frame", "REGION_COLORS"]

#: Fill colours of the regions (matplotlib's tab10, lightened), cycled.
REGION_COLORS = np.array([(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40),
                          (148, 103, 189), (140, 86, 75), (227, 119, 194), (127, 127, 127)])
_CAR = np.array([40, 40, 40], dtype=np.uint8)


def render_frame(workspace: Workspace, states: np.ndarray, size: int = 256) -> np.ndarray:
    """The workspace with the cars at ``states`` (K, 3) = (x, y, θ): (size, size, 3) uint8."""
    b = workspace.bounds
    t = (np.arange(size) + 0.5) / size
    xs = b.xmin + t * (b.xmax - b.xmin)                  # column centres
    ys = b.ymax - t * (b.ymax - b.ymin)                  # row centres, north up
    img = np.full((size, size, 3), 255, dtype=np.uint8)
    for k, box in enumerate(workspace.regions.values()):
        cols = (xs >= box.xmin) & (xs <= box.xmax)
        rows = (ys >= box.ymin) & (ys <= box.ymax)
        light = 255 - (255 - REGION_COLORS[k % len(REGION_COLORS)]) * 0.45
        img[np.ix_(rows, cols)] = light.astype(np.uint8)
    img[[0, -1], :] = 160                                # the walls
    img[:, [0, -1]] = 160
    scale = size / max(b.xmax - b.xmin, b.ymax - b.ymin)
    radius = max(2.0, 0.15 * scale)                      # 0.15 workspace units
    st = np.asarray(states, dtype=np.float64).reshape(-1, 3)
    px = (st[:, 0] - b.xmin) * size / (b.xmax - b.xmin)     # pixel coordinates
    py = (b.ymax - st[:, 1]) * size / (b.ymax - b.ymin)
    theta = st[:, 2]
    cc, rr = np.meshgrid(np.arange(size) + 0.5, np.arange(size) + 0.5)
    for x, y, th in zip(px, py, theta):
        img[(cc - x) ** 2 + (rr - y) ** 2 <= radius ** 2] = _CAR
        s = np.linspace(0.0, 2.2 * radius, 24)            # the heading, north up
        c = np.clip((x + s * np.cos(th)).astype(int), 0, size - 1)
        r = np.clip((y - s * np.sin(th)).astype(int), 0, size - 1)
        img[r, c] = _CAR
    return img
