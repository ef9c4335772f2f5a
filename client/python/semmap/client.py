"""semmap.Client: one call per route of semmapd's API (proto/openapi.yaml)."""
from __future__ import annotations

import json
import time
from typing import Any, Callable, Dict, Iterator, List, Optional, Sequence, Union

import numpy as np
import requests
import urllib3

from . import frames as _frames
from .errors import ApiError, TransportError, error_for
from .types import (Box, ClassInfo, Event, FrameAnswer, FrameEdge, FrameLogEntry, FrameRecord,
                    Goal, GridInfo, ImportAnswer, Intrinsics, Localization, Nearest, Object,
                    ObjectList, PhraseAnswer, PointAnswer, Region, Segmentation, SessionDetails,
                    SessionSummary, Transform, TrajectoryPose)

Point = Sequence[float]
_IDEMPOTENT, _UNSENT_ONLY = "idempotent", "unsent-only"
_IDLE_S = 4.0


def _point(p: Point) -> str:
    return ",".join(repr(float(v)) for v in p[:3])


def _box(b: Union[Box, Sequence[float]]) -> str:
    if isinstance(b, Box):
        return ",".join(repr(float(v)) for v in (*b.min, *b.max))
    return ",".join(repr(float(v)) for v in b)


def _never_sent(e: requests.exceptions.RequestException) -> bool:
    """Whether a failed request cannot have reached the server: no connection was made."""
    if isinstance(e, requests.exceptions.ConnectTimeout):
        return True
    reason = e.args[0] if e.args else None
    reason = getattr(reason, "reason", reason)
    return isinstance(reason, (urllib3.exceptions.NewConnectionError,
                               urllib3.exceptions.ConnectTimeoutError))


class Client:
    """A client of one semmapd.

    ``server``: "http://host:port"; ``token``: the server's bearer token, if it has one;
    ``timeout_s``: the read timeout of one request (s); ``connect_timeout_s``: of connecting.

    Retries follow the C++ client's rule (client/client.cpp): idempotent calls (GET, PUT,
    DELETE) are repeated with exponential backoff (``backoff_initial_s`` doubling up to
    ``backoff_max_s``; a 503's Retry-After wins) when the server answers 503 or the
    connection fails, up to ``max_attempts`` in all. A POST (a frame, a new session, a replay,
    a segmentation) is repeated only when the server answered 503 (it refused the request and
    changed nothing) or no connection could be made, never when its answer was lost: a frame
    that may have been taken is never posted again.

    A Client keeps one connection pool (keep-alive) and is not meant for concurrent calls from
    several threads; use one per thread.
    """

    def __init__(self, server: str = "http://127.0.0.1:8080", token: Optional[str] = None, *,
                 timeout_s: float = 60.0, connect_timeout_s: float = 5.0, max_attempts: int = 5,
                 backoff_initial_s: float = 0.1, backoff_max_s: float = 2.0) -> None:
        # Several servers, separated by commas (the replicas of a fleet): a refused connection
        # moves the client to the next one.
        self.servers = [u.strip().rstrip("/") for u in server.split(",")]
        for url in self.servers:
            if not url.startswith("http://") or len(url) <= len("http://"):
                raise ValueError("server must be an http://host:port URL, not %r" % url)
        if max_attempts < 1 or not timeout_s > 0 or not connect_timeout_s > 0:
            raise ValueError("max_attempts must be >= 1 and the timeouts > 0")
        self._current = 0
        self._refused = 0  # servers that refused the connection in a row
        self.timeout_s = timeout_s
        self.connect_timeout_s = connect_timeout_s
        self.max_attempts = max_attempts
        self.backoff_initial_s = backoff_initial_s
        self.backoff_max_s = backoff_max_s
        self._http = requests.Session()
        self._last_used = 0.0
        self._http.trust_env = False  # a proxy of the environment must not see a local server
        if token:
            self._http.headers["Authorization"] = "Bearer " + token

    @property
    def server(self) -> str:
        """The server the next call goes to."""
        return self.servers[self._current]

    def _fail_over(self) -> bool:
        """After a refused connection: the next server, unless every one refused in a row."""
        self._refused += 1
        if len(self.servers) < 2 or self._refused >= len(self.servers):
            return False
        self._current = (self._current + 1) % len(self.servers)
        return True

    def close(self) -> None:
        self._http.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def _fresh_connection(self) -> None:
        # semmapd closes connections idle for 5 s: one idle for 4 s is dropped before the next
        # request rather than raced (a POST on a connection the server has just closed would
        # fail with its fate unknown), as the C++ client does.
        if self._last_used and time.monotonic() - self._last_used > _IDLE_S:
            self._http.close()

    # The one place requests are sent.
    def _send(self, method: str, path: str, retry: str = _IDEMPOTENT,
              **kwargs: Any) -> requests.Response:
        self._fresh_connection()
        backoff = self.backoff_initial_s
        self._refused = 0  # every server may be tried again by a new call
        for attempt in range(1, self.max_attempts + 1):
            wait = backoff
            try:
                r = self._http.request(method, self.server + path,
                                       timeout=(self.connect_timeout_s, self.timeout_s), **kwargs)
                self._last_used = time.monotonic()
            except requests.exceptions.RequestException as e:
                self._last_used = 0.0
                error: ApiError = TransportError("%s %s: %s" % (method, path, e))
                retriable = retry == _IDEMPOTENT or _never_sent(e)
                if (_never_sent(e) and attempt < self.max_attempts and self._fail_over()):
                    continue
            else:
                self._refused = 0
                if 200 <= r.status_code < 300:
                    return r
                error = self._error(r)
                retriable = r.status_code == 503
                if retriable and error.retry_after:
                    wait = min(error.retry_after, self.backoff_max_s)
            if not retriable or attempt >= self.max_attempts:
                raise error
            time.sleep(wait)
            backoff = min(backoff * 2, self.backoff_max_s)
        raise AssertionError("unreachable")

    @staticmethod
    def _error(r: requests.Response) -> ApiError:
        code, message, details = "http_error", r.text[:300], None
        try:
            e = r.json()["error"]
            code, message = e["code"], e["message"]
            details = e if isinstance(e, dict) else None
        except (ValueError, KeyError, TypeError):
            pass
        retry_after = None
        if r.headers.get("Retry-After"):
            try:
                retry_after = float(r.headers["Retry-After"])
            except ValueError:
                pass
        return error_for(r.status_code, code, message, retry_after, details)

    def _json(self, method: str, path: str, retry: str = _IDEMPOTENT, **kwargs: Any) -> Any:
        r = self._send(method, path, retry, **kwargs)
        try:
            return r.json()
        except ValueError:
            raise ApiError(r.status_code, "malformed", "%s %s: the answer is not JSON"
                           % (method, path)) from None

    @staticmethod
    def _sid(session: Union[str, SessionSummary]) -> str:
        return session.id if isinstance(session, SessionSummary) else str(session)

    def _path(self, session: Union[str, SessionSummary], tail: str = "") -> str:
        return "/v1/sessions/" + requests.utils.quote(self._sid(session), safe="") + tail

    # Service
    def index(self) -> str:
        """GET /: the web viewer's page (or a page of links when the server has no viewer)."""
        return self._send("GET", "/").text

    def health(self) -> bool:
        """GET /healthz: True when the server runs (raises otherwise)."""
        return self._json("GET", "/healthz").get("status") == "ok"

    def metrics(self) -> str:
        """GET /metrics: the Prometheus text exposition."""
        return self._send("GET", "/metrics").text

    def classes(self) -> List[ClassInfo]:
        """GET /v1/classes: the built-in class names and their colours."""
        return [ClassInfo(c["name"], c["colour"]) for c in self._json("GET", "/v1/classes")["classes"]]

    def methods(self) -> List[str]:
        """GET /v1/methods: the 3D segmentation methods."""
        return list(self._json("GET", "/v1/methods")["methods"])

    # Sessions
    def create_session(self, name: str, **spec: Any) -> SessionDetails:
        """POST /v1/sessions: a new session. ``spec`` takes the SessionSpec fields (voxel_m in
        m, segmentation, fusion, frames, classes, navigation, keep_raw_frames, segmenter_2d);
        missing ones take their defaults. Conflict when the name is taken."""
        return SessionDetails.from_json(
            self._json("POST", "/v1/sessions", _UNSENT_ONLY, json={"name": name, **spec}))

    def sessions(self) -> List[SessionSummary]:
        """GET /v1/sessions: every session, oldest first."""
        return [SessionSummary.from_json(s) for s in self._json("GET", "/v1/sessions")["sessions"]]

    def session(self, session: Union[str, SessionSummary]) -> SessionDetails:
        """GET /v1/sessions/{id}."""
        return SessionDetails.from_json(self._json("GET", self._path(session)))

    def session_named(self, name: str) -> SessionSummary:
        """The session of that name (NotFound when there is none)."""
        for s in self.sessions():
            if s.name == name:
                return s
        raise error_for(404, "not_found", "no session named %r" % name)

    def delete_session(self, session: Union[str, SessionSummary]) -> None:
        """DELETE /v1/sessions/{id}: the session with its map, objects and frame log."""
        self._send("DELETE", self._path(session))

    def replay_session(self, session: Union[str, SessionSummary], name: str,
                       **spec: Any) -> SessionDetails:
        """POST /v1/sessions/{id}/replay: a new session (named ``name``, with ``spec``) fed the
        kept raw frames of ``session`` (which must keep them: keep_raw_frames)."""
        return SessionDetails.from_json(self._json("POST", self._path(session, "/replay"),
                                                   _UNSENT_ONLY, json={"name": name, **spec}))

    # Frame tree and grid
    def put_transforms(self, session: Union[str, SessionSummary],
                       edges: Sequence[FrameEdge]) -> List[FrameEdge]:
        """PUT .../transforms: add or replace static edges of the frame tree (all or none);
        answers every static edge."""
        j = self._json("PUT", self._path(session, "/transforms"),
                       json={"transforms": [e.to_json() for e in edges]})
        return [FrameEdge.from_json(e) for e in j["transforms"]]

    def transforms(self, session: Union[str, SessionSummary]) -> List[FrameEdge]:
        """GET .../transforms: the static edges of the session's frame tree."""
        return [FrameEdge.from_json(e)
                for e in self._json("GET", self._path(session, "/transforms"))["transforms"]]

    def put_grid(self, session: Union[str, SessionSummary], yaml: _frames.ImageLike,
                 image: _frames.ImageLike) -> GridInfo:
        """PUT .../grid: a ROS map_server grid (its YAML, and its PGM or PNG image; paths or
        bytes) in the map frame's z = 0 plane."""
        return GridInfo.from_json(self._json("PUT", self._path(session, "/grid"), files={
            "yaml": ("grid.yaml", _frames.read_bytes(yaml), "application/yaml"),
            "image": ("grid", _frames.read_bytes(image), "application/octet-stream")}))

    def grid_yaml(self, session: Union[str, SessionSummary]) -> str:
        """GET .../grid?part=yaml: the grid's map_server YAML (its image named grid.pgm)."""
        return self._send("GET", self._path(session, "/grid"), params={"part": "yaml"}).text

    def grid_image(self, session: Union[str, SessionSummary]) -> bytes:
        """GET .../grid?part=image: the grid as an 8-bit trinary PGM."""
        return self._send("GET", self._path(session, "/grid"), params={"part": "image"}).content

    # Regions
    def put_regions(self, session: Union[str, SessionSummary],
                    regions: Sequence[Union[Region, Dict[str, Any]]]) -> List[Region]:
        """PUT .../regions: replace every region of the session (an empty list removes them
        all); answers them with canonical names (lower case, single spaces). A bad polygon or a
        repeated name is an InvalidArgument and changes nothing."""
        body = {"regions": [r.to_json() if isinstance(r, Region) else dict(r) for r in regions]}
        j = self._json("PUT", self._path(session, "/regions"), json=body)
        return [Region.from_json(r) for r in j["regions"]]

    def regions(self, session: Union[str, SessionSummary]) -> List[Region]:
        """GET .../regions: the session's named regions (map frame)."""
        return [Region.from_json(r)
                for r in self._json("GET", self._path(session, "/regions"))["regions"]]

    # Frames
    def post_frame(self, session: Union[str, SessionSummary], stamp: float, *,
                   intrinsics: Union[Intrinsics, Dict[str, Any], None] = None,
                   depth: Optional[_frames.ImageLike] = None, depth_scale: float = 5000.0,
                   colour: Optional[_frames.ImageLike] = None,
                   instance_ids: Optional[_frames.ImageLike] = None,
                   instances: Optional[Sequence[Union[_frames.Instance, Dict[str, Any]]]] = None,
                   transforms: Sequence[FrameEdge] = (),
                   covariance: Optional[Union[np.ndarray, Sequence[float]]] = None,
                   cloud: Optional[_frames.ImageLike] = None, localize: bool = False,
                   prior: Optional[Transform] = None,
                   prior_covariance: Optional[Union[np.ndarray, Sequence[float]]] = None
                   ) -> FrameAnswer:
        """POST .../frames: one frame, segmented, fused into the map and logged.

        ``stamp``: seconds, unique within the session (a repeat is a Conflict: the frame is
        already there). ``intrinsics``: of the depth image (pixels). ``depth``: ``HxW uint16``
        in units of ``1 / depth_scale`` m, or float32 metres, or a 16-bit PNG / float TIFF file
        (path or bytes); or ``cloud``, an organized PCD file in the sensor frame. ``colour``:
        ``HxWx3 uint8`` RGB or a PNG / JPEG file. ``instance_ids``: an ``HxW uint8 / uint16``
        instance-id array or PNG file whose ids ``instances`` lists; otherwise ``instances``
        carry their own masks or boxes (see :class:`semmap.Instance`). Without ``instances``,
        a session with a 2D segmenter segments the colour image itself. ``transforms``: this
        frame's dynamic edges (e.g. map -> base_footprint), which with the session's static
        ones must link the sensor frame (camera optical frame: x right, y down, z forward) to
        the map. ``covariance``: 6 x 6 of the robot's pose in the map, order x y z roll pitch
        yaw (m^2, rad^2).

        ``localize=True`` ("pose": "localize"): the server finds the pose as :meth:`localize`
        does (from ``prior`` and ``prior_covariance`` when given; transforms from the map or
        odom frame are not used, the mounting is) and fuses the frame there when the answer is
        accepted and unambiguous; the answer's ``localized`` is that pose. Otherwise an
        ApiError with status 422, and nothing changes.
        """
        files = _frame_files(stamp, intrinsics, depth, depth_scale, colour, instance_ids,
                             instances, transforms, covariance, cloud)
        if localize:
            meta = json.loads(files[0][1][1])
            meta["pose"] = "localize"
            if prior is not None:
                meta["localize_prior"] = _prior_json(prior, prior_covariance)
            files[0] = ("meta", (None, json.dumps(meta), "application/json"))
        elif prior is not None:
            raise ValueError("a prior is for localize=True")
        return FrameAnswer.from_json(
            self._json("POST", self._path(session, "/frames"), _UNSENT_ONLY, files=files))

    def localize(self, session: Union[str, SessionSummary], stamp: float, *,
                 intrinsics: Union[Intrinsics, Dict[str, Any], None] = None,
                 depth: Optional[_frames.ImageLike] = None, depth_scale: float = 5000.0,
                 colour: Optional[_frames.ImageLike] = None,
                 instance_ids: Optional[_frames.ImageLike] = None,
                 instances: Optional[Sequence[Union[_frames.Instance, Dict[str, Any]]]] = None,
                 transforms: Sequence[FrameEdge] = (),
                 cloud: Optional[_frames.ImageLike] = None,
                 prior: Optional[Transform] = None,
                 prior_covariance: Optional[Union[np.ndarray, Sequence[float]]] = None
                 ) -> Localization:
        """POST .../localize: where a frame (the parts :meth:`post_frame` takes) was taken in
        the session's map, from the objects it sees; the map is not changed. ``transforms``
        from the map or odom frame are not used: give the pose the robot believes as ``prior``
        (of base_footprint, or of the sensor without a mounting) with its 6 x 6
        ``prior_covariance`` (x y z roll pitch yaw). Too few objects is an ApiError with status
        422."""
        files = _frame_files(stamp, intrinsics, depth, depth_scale, colour, instance_ids,
                             instances, transforms, None, cloud)
        if prior is not None:
            body = _prior_json(prior, prior_covariance)
            files.append(("prior", ("prior.json", json.dumps(body), "application/json")))
        return Localization.from_json(
            self._json("POST", self._path(session, "/localize"), files=files))

    def frames(self, session: Union[str, SessionSummary], after: int = 0,
               limit: int = 1000) -> List[FrameLogEntry]:
        """GET .../frames: a page of the frame log, the frames after sequence ``after``."""
        j = self._json("GET", self._path(session, "/frames"),
                       params={"after": int(after), "limit": int(limit)})
        return [FrameLogEntry.from_json(f) for f in j["frames"]]

    def all_frames(self, session: Union[str, SessionSummary]) -> Iterator[FrameLogEntry]:
        """The whole frame log, a page at a time."""
        after = 0
        while True:
            page = self.frames(session, after)
            yield from page
            if len(page) < 1000:
                return
            after = page[-1].sequence

    def frame(self, session: Union[str, SessionSummary], sequence: int) -> FrameRecord:
        """GET .../frames/{sequence}: the logged frame with its meta and result."""
        return FrameRecord.from_json(self._json("GET", self._path(session, "/frames/%d" % sequence)))

    def trajectory(self, session: Union[str, SessionSummary]) -> List[TrajectoryPose]:
        """GET .../trajectory: the robot's pose (base_footprint in the map) at every frame."""
        return [TrajectoryPose.from_json(p)
                for p in self._json("GET", self._path(session, "/trajectory"))["poses"]]

    # Map
    def export_map(self, session: Union[str, SessionSummary], format: str = "ot", *,
                   class_name: Optional[str] = None, box: Union[Box, Sequence[float], None] = None,
                   min_probability: Optional[float] = None, after: Optional[str] = None,
                   limit: Optional[int] = None) -> bytes:
        """GET .../map: the map's cells as ``format`` (ot, bt, ply, json or voxels), optionally
        of one class, with centres in ``box`` (map frame, m: min x y z, max x y z) and from
        ``min_probability``."""
        params: Dict[str, Any] = {"format": format}
        if class_name:
            params["class"] = class_name
        if box is not None:
            params["box"] = _box(box)
        if min_probability is not None:
            params["min_probability"] = repr(float(min_probability))
        if after is not None:
            params["after"] = after
        if limit is not None:
            params["limit"] = int(limit)
        return self._send("GET", self._path(session, "/map"), params=params).content

    def map_cells(self, session: Union[str, SessionSummary], **filters: Any) -> Dict[str, Any]:
        """The map as JSON: voxel_m, classes and voxels [x, y, z, class index, p] (cell centres
        in the map frame, m)."""
        return json.loads(self.export_map(session, "json", **filters))

    def import_map(self, session: Union[str, SessionSummary], tree: _frames.ImageLike,
                   default_class: Optional[str] = None) -> ImportAnswer:
        """PUT .../map: replace the map with an OctoMap .ot / .bt tree (a path or bytes) of the
        session's voxel_m."""
        params = {"default_class": default_class} if default_class else {}
        j = self._json("PUT", self._path(session, "/map"), params=params,
                       data=_frames.read_bytes(tree),
                       headers={"Content-Type": "application/octet-stream"})
        return ImportAnswer(int(j["cells"]), int(j["objects"]))

    # Queries
    def objects(self, session: Union[str, SessionSummary], class_name: Optional[str] = None, *,
                box: Union[Box, Sequence[float], None] = None,
                min_confidence: Optional[float] = None) -> ObjectList:
        """GET .../objects: the objects (map frame), optionally of one class, intersecting
        ``box`` (m) and from ``min_confidence``."""
        params: Dict[str, Any] = {}
        if class_name:
            params["class"] = class_name
        if box is not None:
            params["box"] = _box(box)
        if min_confidence is not None:
            params["min_confidence"] = repr(float(min_confidence))
        return ObjectList.from_json(self._json("GET", self._path(session, "/objects"), params=params))

    def object(self, session: Union[str, SessionSummary], object_id: int) -> Object:
        """GET .../objects/{object}."""
        return Object.from_json(self._json("GET", self._path(session, "/objects/%d" % object_id)))

    def nearest(self, session: Union[str, SessionSummary], class_name: str,
                from_point: Optional[Point] = None,
                min_confidence: Optional[float] = None) -> Nearest:
        """GET .../nearest: the nearest object of a class from ``from_point`` (map frame, m;
        default the robot's last position); by path length over the grid when the session has
        one. NotFound when there is none."""
        params: Dict[str, Any] = {"class": class_name}
        if from_point is not None:
            params["from"] = _point(from_point)
        if min_confidence is not None:
            params["min_confidence"] = repr(float(min_confidence))
        return Nearest.from_json(self._json("GET", self._path(session, "/nearest"), params=params))

    def query(self, session: Union[str, SessionSummary], phrase: str,
              from_point: Optional[Point] = None) -> PhraseAnswer:
        """GET .../query: the objects a phrase denotes ("the cup on the table", "all chairs in
        the kitchen", "how many bottles"), best first, with how it was read. "nearest", ordinals
        and directions count from ``from_point`` (map frame, m; default the robot's last
        position). A word not understood is an InvalidArgument, a phrase that denotes nothing
        a NotFound; either carries what failed in ``.phrase`` (:class:`PhraseProblem`)."""
        params: Dict[str, Any] = {"q": phrase}
        if from_point is not None:
            params["from"] = _point(from_point)
        return PhraseAnswer.from_json(self._json("GET", self._path(session, "/query"),
                                                 params=params))

    def goal(self, session: Union[str, SessionSummary], class_name: Optional[str] = None, *,
             object_id: Optional[int] = None, from_point: Optional[Point] = None,
             phrase: Optional[str] = None) -> Goal:
        """GET .../goal: a pose at the session's standoff from object ``object_id``, or from the
        nearest object of ``class_name``, facing it (map frame); or the goal of a ``phrase``
        ("go to the cup on the table": its first object; "go to the kitchen": a reachable free
        pose inside the region), with the phrase's answer in ``query``. Errors as for
        :meth:`query`."""
        params: Dict[str, Any] = {}
        if class_name:
            params["class"] = class_name
        if object_id is not None:
            params["object"] = int(object_id)
        if phrase is not None:
            params["q"] = phrase
        if from_point is not None:
            params["from"] = _point(from_point)
        return Goal.from_json(self._json("GET", self._path(session, "/goal"), params=params))

    def at(self, session: Union[str, SessionSummary], point: Point) -> PointAnswer:
        """GET .../at: what the map holds at ``point`` (map frame, m)."""
        return PointAnswer.from_json(self._json("GET", self._path(session, "/at"),
                                                params={"point": _point(point)}))

    # Stateless segmentation
    def segment(self, *, intrinsics: Union[Intrinsics, Dict[str, Any]],
                depth: _frames.ImageLike, depth_scale: float = 5000.0,
                colour: Optional[_frames.ImageLike] = None,
                instance_ids: Optional[_frames.ImageLike] = None,
                instances: Sequence[Union[_frames.Instance, Dict[str, Any]]] = (),
                **options: Any) -> Segmentation:
        """POST /v1/segment: one RGB-D frame's instances segmented in 3D, without a session;
        the answer is in the camera optical frame (x right, y down, z forward; m). Images as
        for :meth:`post_frame`. ``options``: SegmentOptions (method, voxel_m in m,
        erosion_kernel_px, floor)."""
        K = intrinsics.to_json() if isinstance(intrinsics, Intrinsics) else dict(intrinsics)
        opts = {"depth_scale": float(depth_scale), **options}
        listed = _frames.instances_json(instances)
        files: List[Any] = [
            ("depth", ("depth", _frames.depth_part(depth, depth_scale), "application/octet-stream")),
            ("intrinsics", (None, json.dumps(K), "application/json")),
            ("options", (None, json.dumps(opts), "application/json"))]
        if colour is not None:
            files.append(("color", ("color", _frames.colour_part(colour),
                                    "application/octet-stream")))
        if instance_ids is not None:
            files.append(("mask", ("mask.png", _frames.ids_part(instance_ids), "image/png")))
            files.append(("instances", (None, json.dumps(listed), "application/json")))
        else:
            files.append(("rle_instances", (None, json.dumps(listed), "application/json")))
        return Segmentation.from_json(self._json("POST", "/v1/segment", _UNSENT_ONLY, files=files))

    def demo_segmentation(self, frame: int, method: Optional[str] = None) -> Segmentation:
        """GET /v1/demo/frames/{frame}/segmentation: frame 0 to 23 of the built-in demo scene,
        segmented (camera optical frame)."""
        params = {"method": method} if method else {}
        return Segmentation.from_json(
            self._json("GET", "/v1/demo/frames/%d/segmentation" % frame, params=params))

    # Events
    def events(self, session: Union[str, SessionSummary], last_event_id: Optional[str] = None, *,
               reconnect: bool = True, max_reconnects: Optional[int] = None,
               idle_timeout_s: float = 30.0,
               on_connect: Optional[Callable[[], None]] = None) -> Iterator[Event]:
        """GET .../events: the session's events as a generator (frame, map, objects, grid,
        reset, resync, deleted; see proto/openapi.yaml for each one's data).

        ``last_event_id`` resumes after that event. With ``reconnect`` the generator follows
        the stream across broken connections and server restarts: it connects again, sending
        the id of the last event it yielded as Last-Event-ID (a "resync" event comes first when
        events were missed), and gives up with a :class:`TransportError` after
        ``max_reconnects`` failed connections in a row (default the client's max_attempts;
        they are spaced by the server's "retry:" hint, doubling up to backoff_max_s, so give
        more to outlast a server restart). It ends after a "deleted" event, or when
        the stream ends and ``reconnect`` is off. ``idle_timeout_s``: a silent connection (the
        server pings every 10 s) counts as broken after this long. ``on_connect`` is called
        each time the stream is open, before its first event. Close the generator (or break
        out of the loop) to stop listening.
        """
        path = self._path(session, "/events")
        limit = self.max_attempts if max_reconnects is None else max(1, int(max_reconnects))
        failures = 0
        retry_s = self.backoff_initial_s
        while True:
            headers = {"Accept": "text/event-stream"}
            if last_event_id:
                headers["Last-Event-ID"] = str(last_event_id)
            try:
                r = self._http.get(self.server + path, headers=headers, stream=True,
                                   timeout=(self.connect_timeout_s, idle_timeout_s))
            except requests.exceptions.RequestException as e:
                r, error = None, TransportError("GET %s: %s" % (path, e))
            if r is not None and r.status_code != 200:
                error = self._error(r)
                r.close()
                if r.status_code != 503:
                    raise error
                r = None
            if r is None:
                failures += 1
                if not reconnect or failures >= limit:
                    raise error
                time.sleep(min(retry_s * 2 ** (failures - 1), self.backoff_max_s))
                continue
            failures = 0
            if on_connect is not None:
                on_connect()
            try:
                for event, retry_ms in _parse_sse(r):
                    if retry_ms is not None:
                        retry_s = retry_ms / 1000.0
                        continue
                    last_event_id = event.id or last_event_id
                    yield event
                    if event.type == "deleted":
                        return
            except requests.exceptions.RequestException:
                pass  # the connection broke: connect again below
            finally:
                r.close()
            if not reconnect:
                return
            time.sleep(min(retry_s, self.backoff_max_s))


def _prior_json(prior: Transform,
                covariance: Optional[Union[np.ndarray, Sequence[float]]]) -> Dict[str, Any]:
    """A LocalizePrior: the pose and its 6 x 6 covariance (default 0.01 on the diagonal)."""
    cov = [float(v) for v in np.asarray(
        covariance if covariance is not None else np.eye(6) * 0.01, float).ravel()]
    return {"pose": {"translation": list(prior.translation), "rotation": list(prior.rotation)},
            "covariance": cov}


def _frame_files(stamp: float, intrinsics: Union[Intrinsics, Dict[str, Any], None],
                 depth: Optional[_frames.ImageLike], depth_scale: float,
                 colour: Optional[_frames.ImageLike], instance_ids: Optional[_frames.ImageLike],
                 instances: Optional[Sequence[Union[_frames.Instance, Dict[str, Any]]]],
                 transforms: Sequence[FrameEdge],
                 covariance: Optional[Union[np.ndarray, Sequence[float]]],
                 cloud: Optional[_frames.ImageLike]) -> List[Any]:
    """The multipart parts of a frame (POST .../frames and .../localize)."""
    meta: Dict[str, Any] = {"stamp": float(stamp), "depth_scale": float(depth_scale)}
    if intrinsics is not None:
        meta["intrinsics"] = (intrinsics.to_json() if isinstance(intrinsics, Intrinsics)
                              else dict(intrinsics))
    if transforms:
        meta["transforms"] = [e.to_json() for e in transforms]
    if covariance is not None:
        meta["covariance"] = [float(v) for v in np.asarray(covariance, float).ravel()]
    if instances is not None:
        meta["instances"] = _frames.instances_json(instances)
    files: List[Any] = [("meta", (None, json.dumps(meta), "application/json"))]
    if colour is not None:
        files.append(("color", ("color", _frames.colour_part(colour),
                                "application/octet-stream")))
    if depth is not None:
        files.append(("depth", ("depth", _frames.depth_part(depth, depth_scale),
                                "application/octet-stream")))
    if cloud is not None:
        files.append(("cloud", ("cloud.pcd", _frames.read_bytes(cloud),
                                "application/octet-stream")))
    if instance_ids is not None:
        files.append(("masks", ("masks.png", _frames.ids_part(instance_ids), "image/png")))
    return files


def _parse_sse(r: requests.Response) -> Iterator[Any]:
    """(Event, None) per event and (None, ms) per "retry:" line of a text/event-stream."""
    ident, kind, data = "", "message", []
    for raw in r.iter_lines(chunk_size=None, decode_unicode=False):
        line = raw.decode("utf-8", "replace")
        if not line:
            if data:
                text = "\n".join(data)
                try:
                    payload = json.loads(text)
                except ValueError:
                    payload = {"text": text}
                yield Event(ident, kind, payload), None
            kind, data = "message", []
            continue
        if line.startswith(":"):
            continue
        name, _, value = line.partition(":")
        value = value[1:] if value.startswith(" ") else value
        if name == "id":
            ident = value
        elif name == "event":
            kind = value
        elif name == "data":
            data.append(value)
        elif name == "retry" and value.isdigit():
            yield None, int(value)
