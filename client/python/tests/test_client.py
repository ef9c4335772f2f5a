"""The Python client against a real semmapd: every route of proto/openapi.yaml, frames from
arrays of every accepted dtype and from files, the answers' dataclasses and the errors."""
import json
import math
import os
import re
import time

import numpy as np
import pytest

import semmap
import scene


def near(a, b, tol):
    return math.dist(a, b) <= tol


def post_board(client, session, stamp, **parts):
    parts.setdefault("intrinsics", scene.K)
    parts.setdefault("transforms", [scene.ROBOT, scene.CAMERA])
    return client.post_frame(session, stamp, **parts)


def board_session(client, name, frames=4, **spec):
    s = client.create_session(name, **{**scene.SPEC, **spec})
    for i in range(frames):
        post_board(client, s, i * 0.1, depth=scene.depth_m(), colour=scene.colour(),
                   instances=[semmap.Instance("chair", 0.9, mask=scene.board_mask())])
    return s


def test_service_routes(client):
    assert client.health() is True
    assert "<html" in client.index().lower()
    assert "semmap_frames_total" in client.metrics()
    classes = client.classes()
    assert classes and all(isinstance(c, semmap.ClassInfo) and c.colour.startswith("#")
                           for c in classes)
    assert "expansion" in client.methods()


def test_session_lifecycle(client, name):
    created = client.create_session(name, voxel_m=0.04)
    assert isinstance(created, semmap.SessionDetails)
    assert len(created.id) == 12 and created.spec["voxel_m"] == 0.04 and created.frames == 0
    assert created.robot_pose is None
    assert created.id in [s.id for s in client.sessions()]
    assert client.session(created.id).name == name
    assert client.session_named(name).id == created.id
    client.delete_session(created)
    with pytest.raises(semmap.NotFound) as e:
        client.session(created.id)
    assert e.value.status == 404 and e.value.code == "not_found" and e.value.message


def test_errors_carry_the_api_code_and_message(client, name):
    client.create_session(name)
    with pytest.raises(semmap.Conflict) as taken:
        client.create_session(name)
    assert taken.value.code == "conflict" and name in taken.value.message
    with pytest.raises(semmap.InvalidArgument) as bad:
        client.create_session(name + "-bad", voxel_m=5.0)
    assert bad.value.status == 400 and bad.value.code in ("invalid_argument", "out_of_range")
    assert "voxel" in bad.value.message
    with pytest.raises(semmap.InvalidArgument):
        client.create_session(name + "-unknown", no_such_field=1)
    with pytest.raises(semmap.NotFound):
        client.objects("000000000000")
    with pytest.raises(semmap.TransportError) as down:
        semmap.Client("http://127.0.0.1:1", max_attempts=2, backoff_initial_s=0.01).health()
    assert down.value.status == 0 and down.value.code == "unreachable"
    with pytest.raises(ValueError):
        semmap.Client("ftp://example")


def test_transforms_and_grid(client, name):
    s = client.create_session(name)
    mount = semmap.FrameEdge("base_link", "camera_optical_frame", (0.1, 0.0, 1.2),
                             (-0.5, 0.5, -0.5, 0.5))

    def same(edges):
        # q and -q are one rotation: compare the matrices.
        return len(edges) == 1 and (edges[0].parent, edges[0].child) == (mount.parent, mount.child) \
            and np.allclose(semmap.Transform(edges[0].translation, edges[0].rotation).matrix(),
                            semmap.Transform(mount.translation, mount.rotation).matrix())

    assert same(client.put_transforms(s, [mount]))
    assert same(client.transforms(s))
    with pytest.raises(semmap.InvalidArgument):
        client.put_transforms(s, [semmap.FrameEdge("a", "b", rotation=(0, 0, 0, 2))])
    # A 40 x 30 map_server grid, free but for an occupied column of cells.
    image = np.full((30, 40), 254, np.uint8)
    image[:, 20] = 0
    pgm = b"P5\n40 30\n255\n" + image.tobytes()
    yaml = (b"image: grid.pgm\nresolution: 0.1\norigin: [-1.0, -1.5, 0.0]\nnegate: 0\n"
            b"occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    grid = client.put_grid(s, yaml, pgm)
    assert (grid.width, grid.height, grid.resolution) == (40, 30, 0.1)
    assert grid.origin == (-1.0, -1.5, 0.0)
    assert "resolution: 0.1" in client.grid_yaml(s)
    assert client.grid_image(s).startswith(b"P5")
    assert client.session(s).grid is True


FORMS = ["mask", "ids-uint8", "ids-uint16", "box"]
DEPTHS = ["uint16", "float32"]


@pytest.mark.parametrize("depth_kind", DEPTHS)
@pytest.mark.parametrize("form", FORMS)
def test_frames_from_arrays_of_every_dtype(client, name, depth_kind, form):
    s = client.create_session(name, **scene.SPEC)
    scale = 1000.0
    depth = (np.rint(scene.depth_m() * scale).astype(np.uint16) if depth_kind == "uint16"
             else scene.depth_m())
    for i in range(4):
        parts = {"depth": depth, "depth_scale": scale, "colour": scene.colour()}
        if form == "mask":
            parts["instances"] = [semmap.Instance("chair", 0.9, mask=scene.board_mask())]
        elif form.startswith("ids"):
            ids = scene.board_mask().astype(np.uint8 if form == "ids-uint8" else np.uint16)
            ids *= 7
            parts["instance_ids"] = ids
            parts["instances"] = [semmap.Instance("chair", 0.9, id=7)]
        else:
            parts["instances"] = [semmap.Instance("chair", 0.9, box=scene.box_px())]
        answer = post_board(client, s, i * 0.1, **parts)
        assert isinstance(answer, semmap.FrameAnswer) and answer.sequence == i + 1
        assert answer.kept == 1, answer.detections
        d = answer.detections[0]
        assert d.class_name == "chair" and d.dropped is None
        # The board's face is 2 m ahead: in the optical frame z = 2, in the map x = 2.
        assert abs(d.centroid_sensor[2] - 2.0) < 0.05
        assert near(d.centroid_map, scene.BOARD_CENTRE, 0.1)
    objects = client.objects(s).objects
    assert [o.class_name for o in objects] == ["chair"]
    assert near(objects[0].centroid, scene.BOARD_CENTRE, 0.1)


def test_frames_from_files(client, name, tmp_path):
    s = client.create_session(name, **scene.SPEC)
    colour, depth, ids = tmp_path / "c.png", tmp_path / "d.png", tmp_path / "m.png"
    colour.write_bytes(semmap.png(scene.colour()))
    depth.write_bytes(semmap.png(np.rint(scene.depth_m() * 5000).astype(np.uint16)))
    ids.write_bytes(semmap.png(scene.board_mask().astype(np.uint8) * 3))
    answer = post_board(client, s, 0.0, depth=str(depth), colour=colour, instance_ids=ids,
                        instances=[{"id": 3, "class": "chair", "score": 0.8}])
    assert answer.kept == 1 and near(answer.detections[0].centroid_map, scene.BOARD_CENTRE, 0.1)
    # A repeat of the stamp is refused: no frame is fused twice.
    with pytest.raises(semmap.Conflict) as repeat:
        post_board(client, s, 0.0, depth=str(depth), instances=[])
    assert repeat.value.status == 409
    # Bad input is a 400 with the server's message, and changes nothing.
    with pytest.raises(semmap.InvalidArgument) as bad:
        post_board(client, s, 1.0, depth=scene.depth_m()[:100], instances=[])
    assert bad.value.message
    assert client.session(s).frames == 1
    # Arrays of the wrong kind are refused before anything is sent.
    with pytest.raises(ValueError):
        post_board(client, s, 2.0, depth=scene.depth_m().astype(np.int32))
    with pytest.raises(ValueError):
        post_board(client, s, 2.0, depth=scene.depth_m(), colour=np.zeros((scene.H, scene.W)))


def test_queries_map_and_frame_log(client, name):
    s = board_session(client, name, keep_raw_frames=True)
    log = client.frames(s)
    assert [f.sequence for f in log] == [1, 2, 3, 4] and all(f.raw_kept for f in log)
    assert [f.sequence for f in client.all_frames(s)] == [1, 2, 3, 4]
    record = client.frame(s, 2)
    assert isinstance(record, semmap.FrameRecord) and record.meta["stamp"] == pytest.approx(0.1)
    assert record.result["sequence"] == 2
    poses = client.trajectory(s)
    assert len(poses) == 4 and poses[0].pose.translation == (0.0, 0.0, 0.0)

    objects = client.objects(s, "chair", min_confidence=0.0)
    assert objects.sequence == 4 and len(objects.objects) == 1
    chair = objects.objects[0]
    assert client.object(s, chair.id) == chair
    assert client.objects(s, box=[5, 5, 5, 6, 6, 6]).objects == []
    assert client.objects(s, box=chair.box).objects[0].id == chair.id
    nearest = client.nearest(s, "chair", (0.0, 0.0, 0.0))
    assert nearest.object.id == chair.id and nearest.metric == "euclidean"
    assert nearest.distance_m == pytest.approx(math.dist((0, 0, 0), chair.centroid), abs=1e-3)
    with pytest.raises(semmap.NotFound):
        client.nearest(s, "sofa")
    goal = client.goal(s, "chair")
    standoff = client.session(s).spec["navigation"]["standoff_m"]
    assert goal.object.id == chair.id and goal.position[2] == 0.0
    assert goal.clearance_m == pytest.approx(standoff, abs=0.05)
    assert abs(goal.yaw) < 0.2  # the robot at the origin faces the board along +x
    assert client.goal(s, object_id=chair.id).object.id == chair.id
    here = client.at(s, chair.centroid)
    assert here.occupied and here.object is not None and here.object.id == chair.id
    assert here.classes[0][0] == "chair"
    assert client.at(s, (10.0, 10.0, 10.0)).occupied is False

    cells = client.map_cells(s)
    assert cells["voxel_m"] == 0.05 and cells["voxels"]
    assert all(near(v[:3], scene.BOARD_CENTRE, 0.5) for v in cells["voxels"])
    assert len(client.map_cells(s, class_name="chair")["voxels"]) == len(cells["voxels"])
    assert client.export_map(s, "ply").startswith(b"ply")
    assert client.export_map(s, "voxels", limit=10).startswith(b"SMVX")
    tree = client.export_map(s, "ot")
    copy = client.create_session(name + "-copy", voxel_m=0.05)
    imported = client.import_map(copy, tree)
    assert imported.cells == len(cells["voxels"]) and imported.objects == 1
    assert client.objects(copy).objects[0].class_name == "chair"

    # Localizing a frame of the board: one flat object without a prior is a 422 that says how
    # many objects are needed, and the map does not change. (A found pose is parsed below, from
    # the answer's documented form; the C++ tests localize frames through the API.)
    with pytest.raises(semmap.ApiError) as refused:
        client.localize(s, 9.0, intrinsics=scene.K, depth=scene.depth_m(),
                        transforms=[scene.CAMERA],
                        instances=[semmap.Instance("chair", 0.9, mask=scene.board_mask())])
    assert refused.value.status == 422 and "too few objects" in refused.value.message
    assert client.session(s).frames == 4
    # The same frame posted to be fused where the server finds it: the same 422, nothing fused.
    with pytest.raises(semmap.ApiError) as not_fused:
        client.post_frame(s, 9.0, intrinsics=scene.K, depth=scene.depth_m(),
                          transforms=[scene.CAMERA], localize=True,
                          instances=[semmap.Instance("chair", 0.9, mask=scene.board_mask())])
    assert not_fused.value.status == 422 and "too few objects" in not_fused.value.message
    assert client.session(s).frames == 4
    with pytest.raises(semmap.NotFound):
        client.localize("ffffffffffff", 9.0, intrinsics=scene.K, depth=scene.depth_m())
    found = semmap.Localization.from_json({
        "frame_id": "map", "frame": "base_footprint", "planar": True, "accepted": True,
        "ambiguous": False, "detections": 1, "matched": 1,
        "hypotheses": [{"pose": {"translation": [0.1, 0.2, 0.0], "rotation": [0, 0, 0, 1]},
                        "covariance": [0.01 if i % 7 == 0 else 0.0 for i in range(36)],
                        "score": 0.9, "fitness_m": 0.004, "converged": True,
                        "matches": [{"instance": 1, "class": "chair", "object": chair.id,
                                     "residual_m": 0.003}]}],
        "times_ms": {"segmentation": 5.0, "total": 20.0}})
    assert found.hypotheses[0].pose.translation == (0.1, 0.2, 0.0)
    assert found.hypotheses[0].covariance.shape == (6, 6)
    assert found.hypotheses[0].covariance[5, 5] == 0.01
    assert found.hypotheses[0].matches[0].object == chair.id
    fused = semmap.FrameAnswer.from_json({
        "sequence": 5, "stamp": 9.0, "detections": [],
        "T_map_sensor": found.raw["hypotheses"][0]["pose"],
        "fusion": {"observed_cells": 0, "decayed_cells": 0, "pruned_cells": 0, "cells": 1},
        "times_ms": {"localize": 30.0}, "objects": 1,
        "localized": dict(found.raw["hypotheses"][0], frame="base_footprint")})
    assert fused.localized is not None and fused.localized.score == 0.9
    assert fused.localized.matches[0].object == chair.id

    again = client.replay_session(s, name + "-again", **scene.SPEC)
    assert again.replayed_from == s.id and again.replayed_frames == 4 and again.frames == 4
    assert client.objects(again).objects[0].class_name == "chair"


def test_stateless_segmentation(client):
    for instances, ids in (([semmap.Instance("chair", 0.9, mask=scene.board_mask())], None),
                           ([semmap.Instance("chair", 0.9, id=1)],
                            scene.board_mask().astype(np.uint8))):
        seg = client.segment(intrinsics=scene.K, depth=scene.depth_m(), colour=scene.colour(),
                             instances=instances, instance_ids=ids, method="expansion")
        assert isinstance(seg, semmap.Segmentation) and seg.method == "expansion"
        assert "optical" in seg.frame_id
        d = seg.detections[0]
        assert d.class_name == "chair" and d.dropped is None and d.voxels
        assert d.centroid[2] == pytest.approx(2.0, abs=0.05)  # z forward, 2 m
    demo = client.demo_segmentation(0, method="direct")
    assert demo.method == "direct" and demo.detections
    with pytest.raises(semmap.NotFound):
        client.demo_segmentation(99)


def test_rle_and_png_helpers():
    m = np.zeros((3, 4), bool)
    m[0, 0] = m[1, 0] = m[2, 3] = True
    # Column-major: column 0 is 1, 1, 0; then 0 0 0, 0 0 0, 0 0 1.
    assert semmap.rle(m) == {"size": [3, 4], "counts": [0, 2, 9, 1]}
    assert semmap.rle(np.zeros((2, 2), bool))["counts"] == [4]
    data = semmap.png(np.arange(12, dtype=np.uint16).reshape(3, 4))
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and b"IHDR" in data
    with pytest.raises(ValueError):
        semmap.png(np.zeros((2, 2), np.float32))
    assert json.dumps(semmap.rle(m))  # JSON as it stands


# Each operation of proto/openapi.yaml and the Client method that calls it (the tests above call
# each of them against the server).
OPERATIONS = {
    "index": "index", "healthz": "health", "metrics": "metrics", "listClasses": "classes",
    "listMethods": "methods", "segment": "segment", "demoSegmentation": "demo_segmentation",
    "createSession": "create_session", "listSessions": "sessions",
    "replaySession": "replay_session", "getSession": "session",
    "deleteSession": "delete_session", "putTransforms": "put_transforms",
    "getTransforms": "transforms", "putGrid": "put_grid", "getGrid": "grid_yaml",
    "postFrame": "post_frame", "localize": "localize", "listFrames": "frames", "getFrame": "frame",
    "getTrajectory": "trajectory", "exportMap": "export_map", "importMap": "import_map",
    "listObjects": "objects", "getObject": "object", "nearest": "nearest", "goal": "goal",
    "at": "at", "events": "events", "putRegions": "put_regions", "getRegions": "regions",
    "query": "query",
}


def test_every_operation_of_the_api_has_a_call():
    spec = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "proto",
                        "openapi.yaml")
    with open(spec) as f:
        operations = re.findall(r"operationId:\s*(\w+)", f.read())
    assert operations and sorted(operations) == sorted(OPERATIONS)
    for method in OPERATIONS.values():
        assert callable(getattr(semmap.Client, method)), method
        assert getattr(semmap.Client, method).__doc__, method


def test_a_frame_posted_after_the_server_closed_the_idle_connection_goes_through(client, name):
    s = client.create_session(name, **scene.SPEC)
    post_board(client, s, 0.0, depth=scene.depth_m(), instances=[])
    time.sleep(5.5)  # semmapd closes a keep-alive connection idle for 5 s
    assert post_board(client, s, 1.0, depth=scene.depth_m(), instances=[]).sequence == 2
    assert client.session(s).frames == 2
