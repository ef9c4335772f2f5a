#!/usr/bin/env python3
"""Drives one semmap session with Python requests, as robot software would.

usage: python_session.py SEQUENCE_DIR [SESSION_NAME]

SEQUENCE_DIR is a recorded sequence in the TUM layout (rgb.txt, depth.txt, TUM3.yaml,
truth_cam_poses.txt, masks/), e.g. one written by `semmap-data synth`. The server is
$SEMMAP_SERVER (default http://127.0.0.1:8080), with $SEMMAP_TOKEN as bearer token if set.

It creates the session, uploads the sequence's occupancy grid when it has one, posts every
frame (colour, depth, instance mask, the pose split into map -> base_footprint ->
camera_optical_frame, a diagonal pose covariance), then asks for the objects, the nearest
object of the first class found and a goal pose next to it, and exports the map.
"""
import json
import math
import os
import sys

import requests

SERVER = os.environ.get("SEMMAP_SERVER", "http://127.0.0.1:8080").rstrip("/")
HEADERS = {"Authorization": "Bearer " + os.environ["SEMMAP_TOKEN"]} if os.environ.get("SEMMAP_TOKEN") else {}


class TimedSession(requests.Session):
    """A session whose requests give up after 60 s instead of waiting forever."""

    def request(self, *args, **kwargs):
        kwargs.setdefault("timeout", 60)
        return super().request(*args, **kwargs)


def check(response):
    """The JSON answer, or exit with the server's error."""
    if response.status_code >= 300:
        try:
            error = response.json()["error"]
            message = "%s: %s" % (error["code"], error["message"])
        except (ValueError, KeyError):
            message = response.text[:200]
        sys.exit("%s %s -> HTTP %d %s" % (response.request.method, response.url,
                                          response.status_code, message))
    return response.json()


def index(path):
    """The "stamp file" lines of rgb.txt / depth.txt, in order."""
    with open(path) as f:
        return [line.split()[1] for line in f if line.strip() and not line.startswith("#")]


def intrinsics(yaml_path):
    values = {}
    with open(yaml_path) as f:
        for line in f:
            if ":" in line and not line.startswith("%"):
                key, value = line.split(":", 1)
                values[key.strip()] = value.strip()
    return ({"width": int(values["Camera.width"]), "height": int(values["Camera.height"]),
             "fx": float(values["Camera.fx"]), "fy": float(values["Camera.fy"]),
             "cx": float(values["Camera.cx"]), "cy": float(values["Camera.cy"])},
            float(values.get("DepthMapFactor", 5000)))


def quaternion_multiply(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return [aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz]


def split_camera_pose(t, q):
    """map -> base_footprint (on the floor below the camera, heading where it looks) and
    base_footprint -> camera_optical_frame."""
    x, y, z, w = q
    # The optical z axis (third column of the rotation) projected on the floor gives the heading.
    zx = 2 * (x * z + w * y)
    zy = 2 * (y * z - w * x)
    yaw = math.atan2(zy, zx)
    q_yaw = [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]
    q_yaw_inverse = [0.0, 0.0, -q_yaw[2], q_yaw[3]]
    map_base = {"parent": "map", "child": "base_footprint",
                "translation": [t[0], t[1], 0.0], "rotation": q_yaw}
    base_camera = {"parent": "base_footprint", "child": "camera_optical_frame",
                   "translation": [0.0, 0.0, t[2]],
                   "rotation": quaternion_multiply(q_yaw_inverse, q)}
    return [map_base, base_camera]


def main():
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    root = sys.argv[1]
    name = sys.argv[2] if len(sys.argv) == 3 else "python-example"
    http = TimedSession()
    http.headers.update(HEADERS)

    session = check(http.post(SERVER + "/v1/sessions", json={"name": name}))
    sid = session["id"]
    base = SERVER + "/v1/sessions/" + sid
    print("session", sid, "voxel", session["spec"]["voxel_m"], "m")

    if os.path.exists(os.path.join(root, "grid.yaml")):
        with open(os.path.join(root, "grid.yaml"), "rb") as y, \
                open(os.path.join(root, "grid.pgm"), "rb") as image:
            grid = check(http.put(base + "/grid", files={"yaml": y, "image": image}))
        print("grid", grid["width"], "x", grid["height"])

    K, depth_scale = intrinsics(os.path.join(root, "TUM3.yaml"))
    colours = index(os.path.join(root, "rgb.txt"))
    depths = index(os.path.join(root, "depth.txt"))
    with open(os.path.join(root, "masks", "masks.json")) as f:
        instances = [{"id": i["id"], "class": i["class"], "score": i.get("score", 1.0)}
                     for i in json.load(f)["instances"]]
    with open(os.path.join(root, "truth_cam_poses.txt")) as f:
        poses = [[float(v) for v in line.split()[1:8]] for line in f
                 if line.strip() and not line.startswith("#")]
    sigma_m, sigma_rad = 0.01, 0.005
    covariance = [(sigma_m if r < 3 else sigma_rad) ** 2 if r == c else 0.0
                  for r in range(6) for c in range(6)]

    for i, (colour, depth) in enumerate(zip(colours, depths)):
        if i >= len(poses):
            break
        meta = {"stamp": i / 30.0, "intrinsics": K, "depth_scale": depth_scale,
                "transforms": split_camera_pose(poses[i][0:3], poses[i][3:7]),
                "covariance": covariance, "instances": instances}
        with open(os.path.join(root, colour), "rb") as c, \
                open(os.path.join(root, depth), "rb") as d, \
                open(os.path.join(root, "masks", "%04d_mask.png" % i), "rb") as m:
            answer = check(http.post(base + "/frames", files={
                "meta": (None, json.dumps(meta), "application/json"),
                "color": c, "depth": d, "masks": m}))
        print("frame", answer["sequence"], len(answer["detections"]), "detections,",
              answer["objects"], "objects,", "%.1f ms" % answer["times_ms"]["total"])

    objects = check(http.get(base + "/objects"))["objects"]
    for o in objects:
        print("object", o["id"], o["class"], "at", ["%.2f" % v for v in o["centroid"]])
    if not objects:
        sys.exit("the map holds no object")
    wanted = objects[0]["class"]
    nearest = check(http.get(base + "/nearest", params={"class": wanted, "from": "0,0,0"}))
    print("nearest", wanted, nearest["object"]["id"], "%.2f m" % nearest["distance_m"],
          "by", nearest["metric"])
    goal = check(http.get(base + "/goal", params={"class": wanted}))["goal"]
    print("goal", ["%.2f" % v for v in goal["position"]], "yaw %.2f" % goal["yaw"])
    tree = http.get(base + "/map", params={"format": "ot"})
    if tree.status_code != 200:
        check(tree)
    print("map", len(tree.content), "bytes (.ot)")
    print(json.dumps({"session": sid, "frames": check(http.get(base))["frames"],
                      "objects": len(objects), "nearest": nearest["object"]["id"]}))


if __name__ == "__main__":
    main()
