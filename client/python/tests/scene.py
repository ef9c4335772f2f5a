"""A small synthetic RGB-D frame: a wall 3 m ahead and a 0.64 m square board 2 m ahead of a
camera 1 m above the floor, looking along the map's x axis; the board is a "chair"."""
import numpy as np

import semmap

H, W = 240, 320
K = semmap.Intrinsics(W, H, 250.0, 250.0, W / 2 - 0.5, H / 2 - 0.5)
# base_footprint -> camera optical frame (x right, y down, z forward): the camera looks along x.
CAMERA = semmap.FrameEdge("base_footprint", "camera_optical_frame", (0.0, 0.0, 1.0),
                          (-0.5, 0.5, -0.5, 0.5))
ROBOT = semmap.FrameEdge("map", "base_footprint")
BOARD_CENTRE = (2.0, 0.0, 1.0)  # the board's centre in the map (m)
ROWS, COLS = slice(80, 160), slice(120, 200)
SPEC = {"voxel_m": 0.05, "segmentation": {"floor": "off"}}


def depth_m():
    d = np.full((H, W), 3.0, np.float32)
    d[ROWS, COLS] = 2.0
    return d


def board_mask():
    m = np.zeros((H, W), bool)
    m[ROWS, COLS] = True
    return m


def colour():
    c = np.full((H, W, 3), 90, np.uint8)
    c[board_mask()] = (200, 40, 40)
    return c


def box_px():
    """The board's box: x, y, width, height (pixels)."""
    return [COLS.start, ROWS.start, COLS.stop - COLS.start, ROWS.stop - ROWS.start]
