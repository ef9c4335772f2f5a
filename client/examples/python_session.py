#!/usr/bin/env python3
"""Drives one semmap session with the Python client (client/python, package semmap).

usage: python_session.py SEQUENCE_DIR [SESSION_NAME]

SEQUENCE_DIR is a recorded sequence in the TUM layout (rgb.txt, depth.txt, TUM3.yaml,
truth_cam_poses.txt, masks/), e.g. one written by `semmap-data synth`. The server is
$SEMMAP_SERVER (default http://127.0.0.1:8080), with $SEMMAP_TOKEN as bearer token if set.

semmap.replay() creates the session, uploads the sequence's occupancy grid when it has one and
posts every frame; then the script asks for the objects, the nearest object of the first class
found and a goal pose next to it, and exports the map.
"""
import json
import os
import sys

try:
    import semmap
except ImportError:  # run from the source tree
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
    import semmap


def main():
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    client = semmap.Client(os.environ.get("SEMMAP_SERVER", "http://127.0.0.1:8080"),
                           os.environ.get("SEMMAP_TOKEN"))
    name = sys.argv[2] if len(sys.argv) == 3 else "python-example"
    result = semmap.replay(client, sys.argv[1], name, progress=lambda i, a: print(
        "frame", a.sequence, len(a.detections), "detections,", a.objects, "objects"))
    session = result.session
    objects = client.objects(session).objects
    for o in objects:
        print("object", o.id, o.class_name, "at", ["%.2f" % v for v in o.centroid])
    if not objects:
        sys.exit("the map holds no object")
    nearest = client.nearest(session, objects[0].class_name, from_point=(0.0, 0.0, 0.0))
    print("nearest", nearest.object.class_name, nearest.object.id,
          "%.2f m" % nearest.distance_m, "by", nearest.metric)
    goal = client.goal(session, objects[0].class_name)
    print("goal", ["%.2f" % v for v in goal.position], "yaw %.2f" % goal.yaw)
    print("map", len(client.export_map(session, "ot")), "bytes (.ot)")
    print(json.dumps({"session": session.id, "frames": client.session(session).frames,
                      "objects": len(objects), "nearest": nearest.object.id}))


if __name__ == "__main__":
    main()
