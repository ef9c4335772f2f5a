"""replay(): a recorded sequence in the TUM layout, posted frame by frame into a session.

The layout (as `semmap-data synth` writes it and as the TUM fr3/cabinet keyframes come):
rgb.txt and depth.txt (index files, "stamp path" per line), TUM3.yaml (Camera.fx, fy, cx, cy,
optionally Camera.width / height, DepthMapFactor), truth_cam_poses.txt ("stamp tx ty tz qx qy
qz qw": the colour camera's optical frame in the world, which becomes the map frame, z up,
floor at z = 0), masks/masks.json ("instances": [{"id", "class", "score"}]) with
masks/NNNN_mask.png (instance ids), and optionally grid.yaml with grid.pgm.
"""
from __future__ import annotations

import json
import math
import os
import struct
from dataclasses import dataclass
from typing import Callable, List, Optional, Sequence, Tuple

from .client import Client
from .errors import Conflict, NotFound
from .frames import Instance
from .types import FrameAnswer, FrameEdge, Intrinsics, SessionDetails


@dataclass
class ReplayResult:
    """The session, the frames posted now and those its frame log held already."""

    session: SessionDetails
    posted: int
    already_in_session: int
    answers: List[FrameAnswer]


def _index(path: str) -> List[str]:
    with open(path) as f:
        return [line.split()[1] for line in f if line.strip() and not line.startswith("#")]


def _image_size(path: str) -> Tuple[int, int]:
    """Width and height from a PNG's header or a JPEG's start-of-frame."""
    with open(path, "rb") as f:
        head = f.read(24)
        if head[:8] == b"\x89PNG\r\n\x1a\n":
            return struct.unpack(">II", head[16:24])
        f.seek(2)
        while True:
            marker = f.read(4)
            if len(marker) < 4 or marker[0] != 0xFF:
                raise ValueError("%s: neither PNG nor JPEG" % path)
            length = struct.unpack(">H", marker[2:4])[0]
            if marker[1] in (0xC0, 0xC1, 0xC2):
                h, w = struct.unpack(">xHH", f.read(5))
                return w, h
            f.seek(length - 2, 1)


def read_intrinsics(yaml_path: str, image_path: str) -> Tuple[Intrinsics, float]:
    """The depth camera's intrinsics (pixels) and depth scale (units per metre) of TUM3.yaml;
    the size from the yaml, else from the image."""
    values = {}
    with open(yaml_path) as f:
        for line in f:
            if ":" in line and not line.lstrip().startswith(("%", "#")):
                key, value = line.split(":", 1)
                values[key.strip()] = value.split("#")[0].strip()
    if "Camera.width" in values and "Camera.height" in values:
        w, h = int(values["Camera.width"]), int(values["Camera.height"])
    else:
        w, h = _image_size(image_path)
    K = Intrinsics(w, h, float(values["Camera.fx"]), float(values["Camera.fy"]),
                   float(values["Camera.cx"]), float(values["Camera.cy"]))
    return K, float(values.get("DepthMapFactor", 5000))


def _qmul(a: Sequence[float], b: Sequence[float]) -> Tuple[float, float, float, float]:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def split_camera_pose(t: Sequence[float], q: Sequence[float], map_frame: str = "map",
                      base: str = "base_footprint",
                      sensor: str = "camera_optical_frame") -> List[FrameEdge]:
    """A camera pose in the map (translation m, quaternion x y z w of the optical frame) as the
    robot's chain: map -> base_footprint (on the floor below the camera, heading where it
    looks) and base_footprint -> camera optical frame."""
    x, y, z, w = q
    # The optical z axis (third column of the rotation) projected on the floor is the heading.
    yaw = math.atan2(2 * (y * z - w * x), 2 * (x * z + w * y))
    q_yaw = (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
    q_yaw_inverse = (0.0, 0.0, -q_yaw[2], q_yaw[3])
    return [FrameEdge(map_frame, base, (float(t[0]), float(t[1]), 0.0), q_yaw),
            FrameEdge(base, sensor, (0.0, 0.0, float(t[2])), _qmul(q_yaw_inverse, q))]


def replay(client: Client, directory: str, name: str, *, rate_hz: float = 30.0,
           limit: Optional[int] = None, sigma_m: float = 0.01, sigma_rad: float = 0.005,
           progress: Optional[Callable[[int, FrameAnswer], None]] = None,
           **spec: object) -> ReplayResult:
    """Posts the TUM-layout sequence in ``directory`` into the session ``name`` (created with
    ``spec`` when it does not exist), frame i with stamp i / ``rate_hz`` s, its colour, depth
    and instance mask, the true camera pose split into map -> base_footprint -> camera and a
    diagonal pose covariance (``sigma_m`` m, ``sigma_rad`` rad). Frames whose stamp the
    session's log holds are not posted again (a Conflict counts as already there), so an
    interrupted replay resumes. ``limit``: at most this many frames. ``progress`` is called
    with each frame's index and answer.
    """
    colours = _index(os.path.join(directory, "rgb.txt"))
    depths = _index(os.path.join(directory, "depth.txt"))
    with open(os.path.join(directory, "truth_cam_poses.txt")) as f:
        poses = [[float(v) for v in line.split()[1:8]] for line in f
                 if line.strip() and not line.startswith("#")]
    masks_dir = os.path.join(directory, "masks")
    with open(os.path.join(masks_dir, "masks.json")) as f:
        listed = [Instance(i["class"], float(i.get("score", 1.0)), int(i["id"]))
                  for i in json.load(f)["instances"]]
    K, depth_scale = read_intrinsics(os.path.join(directory, "TUM3.yaml"),
                                     os.path.join(directory, depths[0]))
    n = min(len(colours), len(depths), len(poses))
    if limit is not None:
        n = min(n, limit)

    try:
        session = client.session(client.session_named(name).id)
    except NotFound:
        session = client.create_session(name, **spec)
        grid = os.path.join(directory, "grid.yaml")
        if os.path.exists(grid):
            client.put_grid(session, grid, os.path.join(directory, "grid.pgm"))
    held = {round(f.stamp, 6) for f in client.all_frames(session)}
    covariance = [(sigma_m if r < 3 else sigma_rad) ** 2 if r == c else 0.0
                  for r in range(6) for c in range(6)]
    posted, already, answers = 0, 0, []
    for i in range(n):
        stamp = i / rate_hz
        if round(stamp, 6) in held:
            already += 1
            continue
        mask = os.path.join(masks_dir, "%04d_mask.png" % i)
        try:
            answer = client.post_frame(
                session, stamp, intrinsics=K, depth=os.path.join(directory, depths[i]),
                depth_scale=depth_scale, colour=os.path.join(directory, colours[i]),
                instance_ids=mask if os.path.exists(mask) else None,
                instances=listed if os.path.exists(mask) else [],
                transforms=split_camera_pose(poses[i][0:3], poses[i][3:7]),
                covariance=covariance)
        except Conflict:
            already += 1
            continue
        posted += 1
        answers.append(answer)
        if progress is not None:
            progress(i, answer)
    return ReplayResult(client.session(session.id), posted, already, answers)
