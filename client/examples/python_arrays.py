#!/usr/bin/env python3
"""What a robot's own Python code does with semmap: post frames from its own numpy arrays,
then ask for the nearest object and a navigation goal next to it.

usage: python_arrays.py [SESSION_NAME]

The server is $SEMMAP_SERVER (default http://127.0.0.1:8080), with $SEMMAP_TOKEN as bearer
token if set. The "camera" here is synthetic: a 320 x 240 depth camera 1 m above the floor,
looking along the map's x axis at a wall 3 m away, with a 0.64 m board 2 m ahead that a
segmenter called a chair. A robot would take these arrays from its camera driver, its
segmenter and its localization.
"""
import os
import sys

import numpy as np

try:
    import semmap
except ImportError:  # run from the source tree
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
    import semmap

H, W = 240, 320


def camera_frame():
    """Colour (HxWx3 uint8), depth (HxW float32, metres) and the chair's mask (HxW bool)."""
    depth = np.full((H, W), 3.0, np.float32)
    mask = np.zeros((H, W), bool)
    mask[80:160, 120:200] = True
    depth[mask] = 2.0
    colour = np.full((H, W, 3), 90, np.uint8)
    colour[mask] = (200, 40, 40)
    return colour, depth, mask


def main():
    client = semmap.Client(os.environ.get("SEMMAP_SERVER", "http://127.0.0.1:8080"),
                           os.environ.get("SEMMAP_TOKEN"))
    name = sys.argv[1] if len(sys.argv) > 1 else "arrays-example"
    session = client.create_session(name, voxel_m=0.05, segmentation={"floor": "off"})
    # The camera's mounting on the robot: optical frame (x right, y down, z forward) 1 m up,
    # looking along the robot's x axis.
    client.put_transforms(session, [semmap.FrameEdge(
        "base_footprint", "camera_optical_frame", (0.0, 0.0, 1.0), (-0.5, 0.5, -0.5, 0.5))])
    K = semmap.Intrinsics(W, H, fx=250.0, fy=250.0, cx=159.5, cy=119.5)
    for i in range(5):
        colour, depth, mask = camera_frame()
        robot = semmap.FrameEdge("map", "base_footprint", (0.0, 0.0, 0.0))  # from localization
        answer = client.post_frame(session, stamp=i * 0.1, intrinsics=K, depth=depth,
                                   colour=colour, transforms=[robot],
                                   instances=[semmap.Instance("chair", 0.9, mask=mask)])
        print("frame", answer.sequence, answer.kept, "kept,", answer.objects, "objects")
    nearest = client.nearest(session, "chair")
    print("nearest chair: object %d at %s, %.2f m" % (
        nearest.object.id, ["%.2f" % v for v in nearest.object.centroid], nearest.distance_m))
    goal = client.goal(session, "chair")
    print("goal %s yaw %.2f" % (["%.2f" % v for v in goal.position], goal.yaw))


if __name__ == "__main__":
    main()
