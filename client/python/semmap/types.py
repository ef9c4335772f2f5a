"""The API's answers as dataclasses (proto/openapi.yaml names each schema).

Units and frames, everywhere: lengths in metres, angles in radians, times in seconds
(``stamp`` as posted, ``created`` / ``received`` as Unix time). Positions and boxes of the map's
cells and objects are in the session's map frame; a frame answer's detections carry their box
in the sensor frame (camera optical frame: x right, y down, z forward) and in the map frame.
Quaternions are (x, y, z, w). Every dataclass keeps the JSON it was read from in ``raw``, so a
field the server adds later is still at hand.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

Vector3 = Tuple[float, float, float]
Quaternion = Tuple[float, float, float, float]


def _v3(v: Sequence[float]) -> Vector3:
    return (float(v[0]), float(v[1]), float(v[2]))


@dataclass
class Box:
    """An axis-aligned box: its min and max corners (m)."""

    min: Vector3
    max: Vector3

    @property
    def centre(self) -> Vector3:
        return tuple((a + b) / 2 for a, b in zip(self.min, self.max))  # type: ignore[return-value]

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "Box":
        return cls(_v3(j["min"]), _v3(j["max"]))

    def to_json(self) -> Dict[str, Any]:
        return {"min": list(self.min), "max": list(self.max)}


@dataclass
class Transform:
    """A rigid transform T_parent_child: translation (m) and unit quaternion (x, y, z, w)."""

    translation: Vector3 = (0.0, 0.0, 0.0)
    rotation: Quaternion = (0.0, 0.0, 0.0, 1.0)

    @classmethod
    def from_json(cls, j: Optional[Dict[str, Any]]) -> Optional["Transform"]:
        if j is None:
            return None
        return cls(_v3(j["translation"]), tuple(float(x) for x in j["rotation"]))  # type: ignore[arg-type]

    def matrix(self) -> np.ndarray:
        """The 4 x 4 homogeneous matrix."""
        x, y, z, w = self.rotation
        m = np.eye(4)
        m[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
        m[:3, 3] = self.translation
        return m


@dataclass
class FrameEdge:
    """An edge of the frame tree: the pose of frame ``child`` in frame ``parent``
    (T_parent_child; translation in m, quaternion x, y, z, w)."""

    parent: str
    child: str
    translation: Vector3 = (0.0, 0.0, 0.0)
    rotation: Quaternion = (0.0, 0.0, 0.0, 1.0)

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "FrameEdge":
        return cls(j["parent"], j["child"], _v3(j["translation"]),
                   tuple(float(x) for x in j["rotation"]))  # type: ignore[arg-type]

    def to_json(self) -> Dict[str, Any]:
        return {"parent": self.parent, "child": self.child,
                "translation": [float(x) for x in self.translation],
                "rotation": [float(x) for x in self.rotation]}


@dataclass
class Intrinsics:
    """Pinhole intrinsics of the depth image (pixels): its size, focal lengths and principal
    point."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def to_json(self) -> Dict[str, Any]:
        return {"width": int(self.width), "height": int(self.height), "fx": float(self.fx),
                "fy": float(self.fy), "cx": float(self.cx), "cy": float(self.cy)}


@dataclass
class ClassInfo:
    """A class name and its colour ("#rrggbb")."""

    name: str
    colour: str


@dataclass
class Object:
    """An object of the map (map frame): its class, centroid (m), box (m, in whole cells),
    confidence in [0, 1], cells, the frames that observed it and the stamps (s) of the first
    and last of them."""

    id: int
    class_name: str
    centroid: Vector3
    box: Box
    confidence: float
    voxels: int
    observations: int
    first_seen: float
    last_seen: float
    raw: Dict[str, Any] = field(default_factory=dict, repr=False)

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "Object":
        return cls(int(j["id"]), j["class"], _v3(j["centroid"]), Box.from_json(j["box"]),
                   float(j["confidence"]), int(j["voxels"]), int(j["observations"]),
                   float(j["first_seen"]), float(j["last_seen"]), j)


@dataclass
class ObjectList:
    """The session's objects (map frame) after ``sequence`` frames."""

    sequence: int
    objects: List[Object]
    frame_id: str = "map"

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "ObjectList":
        return cls(int(j["sequence"]), [Object.from_json(o) for o in j["objects"]],
                   j.get("frame_id", "map"))


@dataclass
class Region:
    """A named region of the map frame: a simple polygon of (x, y) vertices (m) and optional
    floor and ceiling heights (m) that bound it in z. The server makes names canonical (lower
    case, single spaces)."""

    name: str
    polygon: List[Tuple[float, float]]
    floor_z_m: Optional[float] = None
    ceiling_z_m: Optional[float] = None

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "Region":
        return cls(j["name"], [(float(p[0]), float(p[1])) for p in j["polygon"]],
                   None if j.get("floor_z_m") is None else float(j["floor_z_m"]),
                   None if j.get("ceiling_z_m") is None else float(j["ceiling_z_m"]))

    def to_json(self) -> Dict[str, Any]:
        j: Dict[str, Any] = {"name": self.name,
                             "polygon": [[float(x), float(y)] for x, y in self.polygon]}
        if self.floor_z_m is not None:
            j["floor_z_m"] = float(self.floor_z_m)
        if self.ceiling_z_m is not None:
            j["ceiling_z_m"] = float(self.ceiling_z_m)
        return j


@dataclass
class SessionSummary:
    """One session: id, name, creation (Unix s), frames fused, map cells, objects and the last
    frame's stamp (s; 0 before the first)."""

    id: str
    name: str
    created: float
    frames: int
    cells: int
    objects: int
    last_stamp: float
    raw: Dict[str, Any] = field(default_factory=dict, repr=False)

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "SessionSummary":
        return cls(j["id"], j["name"], float(j["created"]), int(j["frames"]), int(j["cells"]),
                   int(j["objects"]), float(j["last_stamp"]), j)


@dataclass
class SessionDetails(SessionSummary):
    """A session with its whole specification (``spec``, the API's SessionSpec as a dict),
    whether it has a grid, the robot's pose (base_footprint in the map, None before the first
    frame), its classes with their cell and object counts, and its regions."""

    spec: Dict[str, Any] = field(default_factory=dict)
    grid: bool = False
    robot_pose: Optional[Transform] = None
    classes: List[Dict[str, Any]] = field(default_factory=list)
    replayed_from: Optional[str] = None
    replayed_frames: Optional[int] = None
    regions: List[Region] = field(default_factory=list)

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "SessionDetails":
        return cls(j["id"], j["name"], float(j["created"]), int(j["frames"]), int(j["cells"]),
                   int(j["objects"]), float(j["last_stamp"]), j, j["spec"], bool(j["grid"]),
                   Transform.from_json(j.get("robot_pose")), list(j["classes"]),
                   j.get("replayed_from"), j.get("replayed_frames"),
                   [Region.from_json(r) for r in j.get("regions", [])])


@dataclass
class Detection:
    """One detection of a posted frame: the instance id, class, score, points and voxels the
    3D segmentation kept, and either why it was dropped or its centroid and box in the sensor
    frame (camera optical frame) and in the map frame (m)."""

    instance: int
    class_name: str
    score: float
    points: int
    voxels: int
    dropped: Optional[str] = None
    centroid_sensor: Optional[Vector3] = None
    box_sensor: Optional[Box] = None
    centroid_map: Optional[Vector3] = None
    box_map: Optional[Box] = None

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "Detection":
        d = cls(int(j["instance"]), j["class"], float(j["score"]), int(j["points"]),
                int(j["voxels"]), j.get("dropped"))
        if "sensor" in j:
            d.centroid_sensor = _v3(j["sensor"]["centroid"])
            d.box_sensor = Box.from_json(j["sensor"]["box"])
        if "map" in j:
            d.centroid_map = _v3(j["map"]["centroid"])
            d.box_map = Box.from_json(j["map"]["box"])
        return d


@dataclass
class FrameAnswer:
    """What the server did with a posted frame: its sequence number, stamp (s), detections,
    fusion counters, the sensor's pose in the map (T_map_sensor), the time per stage (ms) and
    the objects in the map afterwards."""

    sequence: int
    stamp: float
    detections: List[Detection]
    fusion: Dict[str, int]
    T_map_sensor: Transform
    times_ms: Dict[str, float]
    objects: int
    segmented_2d: Optional[Dict[str, Any]] = None
    raw: Dict[str, Any] = field(default_factory=dict, repr=False)
    #: posted with ``localize=True``: the hypothesis the frame was fused at (of base_footprint)
    localized: Optional["LocalizeHypothesis"] = None

    @property
    def kept(self) -> int:
        """Detections the map took (not dropped)."""
        return sum(1 for d in self.detections if d.dropped is None)

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "FrameAnswer":
        return cls(int(j["sequence"]), float(j["stamp"]),
                   [Detection.from_json(d) for d in j["detections"]], dict(j["fusion"]),
                   Transform.from_json(j["T_map_sensor"]), dict(j["times_ms"]),  # type: ignore[arg-type]
                   int(j.get("objects", 0)), j.get("segmented_2d"), j,
                   _hypothesis(j["localized"]) if "localized" in j else None)


@dataclass
class FrameLogEntry:
    """One entry of the frame log: sequence, stamp (s), when the server got it (Unix s), the
    robot's pose (base_footprint in the map) and whether the posted parts are kept."""

    sequence: int
    stamp: float
    received: float
    robot_pose: Optional[Transform]
    raw_kept: bool

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "FrameLogEntry":
        return cls(int(j["sequence"]), float(j["stamp"]), float(j["received"]),
                   Transform.from_json(j.get("robot_pose")), bool(j["raw"]))


@dataclass
class FrameRecord(FrameLogEntry):
    """A logged frame with the meta it was posted with and the result it got (both as JSON)."""

    meta: Dict[str, Any] = field(default_factory=dict)
    result: Dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "FrameRecord":
        return cls(int(j["sequence"]), float(j["stamp"]), float(j["received"]),
                   Transform.from_json(j.get("robot_pose")), bool(j["raw"]), j["meta"],
                   j["result"])


@dataclass
class TrajectoryPose:
    """The robot's pose (base_footprint in the map frame) at frame ``sequence``."""

    sequence: int
    stamp: float
    pose: Transform

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "TrajectoryPose":
        return cls(int(j["sequence"]), float(j["stamp"]),
                   Transform(_v3(j["translation"]), tuple(j["rotation"])))  # type: ignore[arg-type]


@dataclass
class GridInfo:
    """An occupancy grid: cells across and down, cell edge (m) and the origin (x m, y m, yaw
    rad) of cell (0, 0) in the map frame, as ROS map_server defines it."""

    width: int
    height: int
    resolution: float
    origin: Vector3

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "GridInfo":
        return cls(int(j["width"]), int(j["height"]), float(j["resolution"]), _v3(j["origin"]))


@dataclass
class ImportAnswer:
    """Cells set from an imported OctoMap tree and the objects after regrouping."""

    cells: int
    objects: int


@dataclass
class Nearest:
    """The nearest object of a class from ``from_point`` (map frame, m): the straight-line
    distance to its centroid (m), how objects were ranked ("euclidean", or "path" over the
    grid, with the path length in m)."""

    object: Object
    from_point: Vector3
    distance_m: float
    metric: str
    path_length_m: Optional[float] = None

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "Nearest":
        return cls(Object.from_json(j["object"]), _v3(j["from"]), float(j["distance_m"]),
                   j["metric"], j.get("path_length_m"))


@dataclass
class Correction:
    """A typo the parser corrected: the word as ``written``, what it was ``read_as`` and its
    position (0-based word index)."""

    written: str
    read_as: str
    position: int

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "Correction":
        return cls(j["written"], j["read_as"], int(j["position"]))


@dataclass
class Relation:
    """A relation of a noun phrase: its kind (``relation``: on, near, under, between, left of,
    in, ...), the ``words`` that said it ("on top of"), the noun phrases it relates to
    (``objects``; two for "between"), the region of "in REGION" and the noun phrase a direction
    is ``seen_from`` ("left of the tv as seen from the sofa")."""

    relation: str
    words: str
    objects: List["NounPhrase"] = field(default_factory=list)
    region: Optional[str] = None
    seen_from: Optional["NounPhrase"] = None

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "Relation":
        seen = j.get("seen_from") or []
        return cls(j["relation"], j.get("words", ""),
                   [NounPhrase.from_json(o) for o in j.get("objects", [])],
                   j.get("region") or None, NounPhrase.from_json(seen[0]) if seen else None)


@dataclass
class NounPhrase:
    """How a noun phrase was read: its class (``head_class``, canonical) and the words that
    named it (``head_words``), their word position, whether plural, the determiner (the, a,
    all, how many, none), the superlative (nearest, farthest, largest, smallest, none), the
    ordinal (0 for none; 2 for "the second nearest"), the noun phrase the superlative counts
    from (``reference``: "the chair nearest to the door") and its relations."""

    head_class: str
    head_words: str
    position: int
    plural: bool
    determiner: str
    superlative: str
    ordinal: int
    reference: Optional["NounPhrase"] = None
    relations: List[Relation] = field(default_factory=list)

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "NounPhrase":
        ref = j.get("reference") or []
        return cls(j["head_class"], j.get("head_words", ""), int(j.get("position", 0)),
                   bool(j.get("plural", False)), j.get("determiner", "none"),
                   j.get("superlative", "none"), int(j.get("ordinal", 0)),
                   NounPhrase.from_json(ref[0]) if ref else None,
                   [Relation.from_json(r) for r in j.get("relations", [])])


@dataclass
class PhraseParse:
    """The structured parse of a phrase: the order ("" when none; "go to", "find", ...),
    whether it asks for a goal, whether it names a region (``region``) rather than an object
    (``object``), and the typos corrected."""

    order: str
    goal: bool
    targets_region: bool
    region: str
    object: Optional[NounPhrase]
    corrections: List[Correction] = field(default_factory=list)

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "PhraseParse":
        return cls(j.get("order", ""), bool(j.get("goal", False)),
                   bool(j.get("targets_region", False)), j.get("region", ""),
                   NounPhrase.from_json(j["object"]) if j.get("object") else None,
                   [Correction.from_json(c) for c in j.get("corrections", [])])


@dataclass
class RankedObject:
    """An object a phrase denotes, with the value it was ranked by (``rank_value``: m, m^3 or
    the sum of its relations' measures in m; see :attr:`PhraseAnswer.rank_by`) and its
    centroid's distance from the viewpoint (m), when there is one."""

    object: Object
    rank_value: float
    distance_m: Optional[float] = None

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "RankedObject":
        return cls(Object.from_json(j["object"]), float(j["rank_value"]),
                   None if j.get("distance_m") is None else float(j["distance_m"]))


@dataclass
class PhraseAnswer:
    """The answer to a phrase (GET .../query): the phrase, its one-line bracketed ``reading``
    and structured ``parse``, the objects it denotes best first (ranked by ``rank_by``:
    distance_m, volume_m3, relation_m or id), the region it names, whether "the" met several
    equally good candidates (``ambiguous``: all are answered), how many objects it denotes
    (``count``, the answer to "how many"), whether it is an order with a goal, and a note (for
    "how many" of none, which part found nothing)."""

    phrase: str
    reading: str
    parse: PhraseParse
    objects: List[RankedObject]
    rank_by: str
    region: Optional[Region]
    ambiguous: bool
    count: int
    goal: bool
    note: str = ""
    raw: Dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def object_ids(self) -> List[int]:
        """The ids of the objects, best first."""
        return [r.object.id for r in self.objects]

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "PhraseAnswer":
        return cls(j["phrase"], j["reading"], PhraseParse.from_json(j["parse"]),
                   [RankedObject.from_json(o) for o in j["objects"]], j["rank_by"],
                   Region.from_json(j["region"]) if j.get("region") else None,
                   bool(j["ambiguous"]), int(j["count"]), bool(j["goal"]), j.get("note", ""), j)


@dataclass
class Goal:
    """A navigation goal in the map frame, next to an object or inside a region: position (m,
    z = 0), heading (yaw, rad, and as a quaternion x, y, z, w; facing the object), path length
    (m; over the grid, else straight-line), clearance (m; to the object's footprint) and
    whether it was checked against the session's grid. ``object`` is the object it faces
    (None for a region's goal), ``region`` the region of "go to the kitchen", ``query`` the
    answer to the phrase of GET .../goal?q= (else None)."""

    object: Optional[Object]
    position: Vector3
    yaw: float
    orientation: Quaternion
    path_length_m: float
    clearance_m: float
    checked_against_grid: bool
    region: Optional[Region] = None
    query: Optional[PhraseAnswer] = None

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "Goal":
        g = j["goal"]
        return cls(Object.from_json(j["object"]) if j.get("object") else None,
                   _v3(g["position"]), float(g["yaw"]),
                   tuple(float(x) for x in g["orientation"]),  # type: ignore[arg-type]
                   float(g["path_length_m"]), float(g["clearance_m"]),
                   bool(j["checked_against_grid"]),
                   Region.from_json(j["region"]) if j.get("region") else None,
                   PhraseAnswer.from_json(j["query"]) if j.get("query") else None)


@dataclass
class PointAnswer:
    """What the map holds at a point (map frame, m): the cell's integer key, whether the map
    has a cell there, its class probabilities and the object it belongs to."""

    point: Vector3
    key: Tuple[int, int, int]
    occupied: bool
    classes: List[Tuple[str, float]]
    object: Optional[Object]

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "PointAnswer":
        return cls(_v3(j["point"]), tuple(int(k) for k in j["key"]),  # type: ignore[arg-type]
                   bool(j["occupied"]), [(c["class"], float(c["p"])) for c in j["classes"]],
                   Object.from_json(j["object"]) if j.get("object") else None)


@dataclass
class SegmentedDetection:
    """One instance segmented in 3D by POST /v1/segment, in the camera optical frame (x right,
    y down, z forward; m): either dropped, or its centroid, box and occupied voxel keys."""

    id: int
    class_name: str
    score: float
    colour: str
    points: int
    voxels: List[Tuple[int, int, int]]
    centroid: Optional[Vector3] = None
    box: Optional[Box] = None
    dropped: Optional[str] = None

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "SegmentedDetection":
        return cls(int(j["id"]), j["class"], float(j["score"]), j["colour"], int(j["points"]),
                   [tuple(v) for v in j.get("voxels", [])],  # type: ignore[misc]
                   _v3(j["centroid"]) if "centroid" in j else None,
                   Box.from_json(j["box"]) if "box" in j else None, j.get("dropped"))


@dataclass
class Segmentation:
    """The answer of a stateless segmentation: the method, its voxel edge (m), the frame the
    answer is in (the camera optical frame), the floor plane removed (if any) and the
    detections."""

    method: str
    voxel_m: float
    frame_id: str
    detections: List[SegmentedDetection]
    support_plane: Optional[Dict[str, Any]] = None

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "Segmentation":
        return cls(j["method"], float(j["voxel_m"]), j["frame_id"],
                   [SegmentedDetection.from_json(d) for d in j["detections"]],
                   j.get("support_plane"))


@dataclass
class Event:
    """One server-sent event of a session: its id (increasing, also across server restarts),
    its type (frame, map, objects, grid, reset, resync, deleted) and its data (JSON)."""

    id: str
    type: str
    data: Dict[str, Any]


@dataclass
class LocalizeMatch:
    """A detection of the localized frame paired with a map object, and the RMS residual (m)
    of its points against the object's cells."""

    instance: int
    class_name: str
    object: int
    residual_m: float


@dataclass
class LocalizeHypothesis:
    """One pose of the answer's frame in the map, its 6 x 6 covariance (x y z roll pitch yaw),
    its score in [0, 1], the ICP fitness (m), whether ICP converged, and the matches."""

    pose: Transform
    covariance: np.ndarray
    score: float
    fitness_m: float
    converged: bool
    matches: List[LocalizeMatch]


def _hypothesis(h: Dict[str, Any]) -> LocalizeHypothesis:
    return LocalizeHypothesis(
        Transform.from_json(h["pose"]),  # type: ignore[arg-type]
        np.asarray(h["covariance"], float).reshape(6, 6), float(h["score"]),
        float(h["fitness_m"]), bool(h["converged"]),
        [LocalizeMatch(int(m["instance"]), m["class"], int(m["object"]), float(m["residual_m"]))
         for m in h["matches"]])


@dataclass
class Localization:
    """The answer of POST .../localize: the frame whose pose it is (base_footprint, or the
    sensor without a mounting), whether it is planar, accepted and ambiguous, the detections
    kept and matched, the hypotheses best first and the times (ms)."""

    frame: str
    planar: bool
    accepted: bool
    ambiguous: bool
    detections: int
    matched: int
    hypotheses: List[LocalizeHypothesis]
    times_ms: Dict[str, float]
    raw: Dict[str, Any] = field(default_factory=dict, repr=False)

    @classmethod
    def from_json(cls, j: Dict[str, Any]) -> "Localization":
        hypotheses = [_hypothesis(h) for h in j["hypotheses"]]
        return cls(j["frame"], bool(j["planar"]), bool(j["accepted"]), bool(j["ambiguous"]),
                   int(j["detections"]), int(j["matched"]), hypotheses, dict(j["times_ms"]), j)
