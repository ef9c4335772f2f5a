"""semmap: the Python client of semmapd, the semantic 3D map server.

    import numpy as np
    import semmap

    client = semmap.Client("http://127.0.0.1:8080")
    session = client.create_session("kitchen", voxel_m=0.05)
    client.post_frame(session, stamp=0.0, intrinsics=semmap.Intrinsics(640, 480, 525, 525,
                      319.5, 239.5), depth=depth_m.astype(np.float32), colour=rgb,
                      instances=[semmap.Instance("chair", 0.9, mask=chair_mask)],
                      transforms=semmap.split_camera_pose(t, q))
    nearest = client.nearest(session, "chair")
    goal = client.goal(session, "chair")
    client.put_regions(session, [semmap.Region("kitchen", [(0, 0), (4, 0), (4, 3), (0, 3)])])
    answer = client.query(session, "the chair in the kitchen")
    goal = client.goal(session, phrase="go to the kitchen")

Lengths are metres, angles radians, stamps seconds; map answers are in the session's map
frame, frame detections also in the camera optical frame (x right, y down, z forward).
"""
from .client import Client
from .errors import (ApiError, Conflict, InvalidArgument, NotFound, PhraseProblem, ServerError,
                     TooLarge, TransportError, Unauthorized, Unavailable, Unsupported)
from .frames import Instance, png, rle
from .replay import ReplayResult, read_intrinsics, replay, split_camera_pose
from .types import (Box, ClassInfo, Correction, Detection, Event, FrameAnswer, FrameEdge,
                    FrameLogEntry, FrameRecord, Goal, GridInfo, ImportAnswer, Intrinsics,
                    Localization, LocalizeHypothesis, LocalizeMatch, Nearest,
                    NounPhrase, Object, ObjectList, PhraseAnswer, PhraseParse, PointAnswer,
                    RankedObject, Region, Relation, SegmentedDetection, Segmentation,
                    SessionDetails, SessionSummary, Transform, TrajectoryPose)

__all__ = [
    "ApiError", "Box", "ClassInfo", "Client", "Conflict", "Correction", "Detection", "Event",
    "FrameAnswer", "FrameEdge", "FrameLogEntry", "FrameRecord", "Goal", "GridInfo",
    "ImportAnswer", "Instance", "Intrinsics", "InvalidArgument", "Localization",
    "LocalizeHypothesis", "LocalizeMatch", "Nearest", "NotFound",
    "NounPhrase", "Object", "ObjectList", "PhraseAnswer", "PhraseParse", "PhraseProblem",
    "PointAnswer", "RankedObject", "Region", "Relation", "ReplayResult", "SegmentedDetection",
    "Segmentation", "ServerError", "SessionDetails", "SessionSummary", "TooLarge", "Transform",
    "TrajectoryPose", "TransportError", "Unauthorized", "Unavailable", "Unsupported", "png",
    "read_intrinsics", "replay", "rle", "split_camera_pose",
]
__version__ = "0.1.0"
