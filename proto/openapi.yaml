openapi: 3.0.3
info:
  title: semmap
  version: 0.1.0
  description: >
    Semantic 3D mapping service (semmapd). Clients create mapping sessions, post RGB-D frames
    with their instance masks, transforms and pose covariance, and query the fused semantic map:
    objects, the nearest object of a class, navigation goals, single points, exports. The same
    server segments single frames without a session (POST /v1/segment).


    Units and frames: lengths in metres, angles in radians, stamps in seconds, rotations as
    unit quaternions [x, y, z, w]. Positions, boxes and poses of sessions are in the session's
    map frame unless a field says otherwise (detections also carry their sensor-frame form;
    /v1/segment answers in the camera optical frame: x right, y down, z forward).


    Authentication: when the server runs with a token (--token or SEMMAP_TOKEN), every request
    but GET /healthz and the web viewer's own files (GET /, /index.html, /assets/...: code, no
    data) needs the header "Authorization: Bearer <token>"; otherwise the answer is 401 with a
    WWW-Authenticate header. Without a token no request needs one.


    Errors: every error answer is an Error object ({"error": {"code", "message"}}) with a 4xx or
    5xx status. Codes and statuses: invalid_argument and out_of_range 400, unauthorized 401,
    not_found 404, conflict 409, too_large 413, unsupported 415, unprocessable 422, io_error and
    internal 500,
    unavailable 503 (with Retry-After). A path that matches no route gets 404 not_found with
    the message "no route METHOD PATH"; a body larger than the server's limit (--max-body-mb,
    64 MiB by default) gets 413 too_large; a body sent with a Transfer-Encoding (chunked) or a
    Content-Encoding (gzip) gets 415 unsupported before any of it is read; a request with two
    different Content-Length headers, more than 100 header lines, a "." or ".." path segment or
    a multipart part given twice gets 400 invalid_argument; other statuses the HTTP layer
    produces itself keep their status and have the code invalid_argument. A store that cannot
    serve for the moment (a full disk, a database lock held too long) answers 503 unavailable
    with Retry-After, and the request changed nothing. More event streams than the server's
    limit (--max-event-streams) get 503 unavailable.


    Numbers: single-precision values (object centroids, boxes, confidences, detection scores,
    cell probabilities) are written in the shortest decimal that reads back as the same float
    (0.6, not 0.5999999642372131); read them as floats to get the server's value exactly.
servers:
  - url: http://127.0.0.1:8080
security:
  - {}
  - bearer: []
tags:
  - name: service
  - name: segmentation
  - name: sessions
  - name: frames
  - name: map
  - name: queries
paths:
  /:
    get:
      tags: [service]
      summary: the web viewer, or a short HTML page pointing to the API
      description: >
        With a web root (--web-root, by default the build's web/ beside bin/), the viewer's
        index.html; its scripts and styles are served from /assets/ beside it, not as routes of
        this document. Without one, a page of links. Both need no token.
      operationId: index
      security: []
      responses:
        '200':
          description: the page
          content:
            text/html:
              schema: {type: string}
  /healthz:
    get:
      tags: [service]
      summary: liveness and the store's reachability; needs no token
      operationId: healthz
      security: []
      responses:
        '200':
          description: the server runs and its store answers
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Health'}
        '503':
          description: >
            the server runs but its store does not answer (e.g. PostgreSQL unreachable); with
            Retry-After. Frames get 503 meanwhile and the service goes on by itself once the
            store is back.
          headers:
            Retry-After: {$ref: '#/components/headers/RetryAfter'}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Health'}
  /metrics:
    get:
      tags: [service]
      summary: Prometheus metrics
      description: >
        Prometheus text exposition format 0.0.4 (Content-Type "text/plain; version=0.0.4").
        Counters semmap_frames_total{result}, semmap_http_requests_total{method,status},
        semmap_errors_total{code}, semmap_queue_rejections_total, semmap_store_errors_total{op}
        (calls the store failed: unreachable, I/O); histograms
        semmap_frame_stage_seconds{stage} (decode, segmentation, fusion, objects, store, total),
        semmap_store_commit_seconds{result} (one frame's commit) and
        semmap_http_request_seconds{route}; gauges semmap_sessions, semmap_map_cells,
        semmap_objects, semmap_frames_in_flight, semmap_frame_queue_limit.
      operationId: metrics
      responses:
        '200':
          description: the metrics
          content:
            text/plain:
              schema: {type: string}
        '401': {$ref: '#/components/responses/Unauthorized'}
  /v1/classes:
    get:
      tags: [service]
      summary: the default class names and their colours
      description: >
        The built-in class registry. A session may set other colours (SessionSpec.classes); a
        session's own classes are listed in its SessionDetails.
      operationId: listClasses
      responses:
        '200':
          description: the registry
          content:
            application/json:
              schema: {$ref: '#/components/schemas/ClassList'}
        '401': {$ref: '#/components/responses/Unauthorized'}
  /v1/methods:
    get:
      tags: [service]
      summary: names of the 3D segmentation methods
      operationId: listMethods
      responses:
        '200':
          description: the methods
          content:
            application/json:
              schema: {$ref: '#/components/schemas/MethodList'}
        '401': {$ref: '#/components/responses/Unauthorized'}
  /v1/segment:
    post:
      tags: [segmentation]
      summary: segment one RGB-D frame's detections in 3D, without a session
      description: >
        The answer is in the camera optical frame (x right, y down, z forward). The instances
        come either as an instance-id PNG ("mask") with its list ("instances"), or as a list
        with COCO RLE masks ("rle_instances"). Note that this route reads the colour image from
        the part "color" or "colour", as the frame route does.
      operationId: segment
      requestBody:
        required: true
        content:
          multipart/form-data:
            schema:
              type: object
              required: [depth, intrinsics]
              properties:
                depth:
                  type: string
                  format: binary
                  description: 16-bit PNG (divided by options.depth_scale) or 32-bit float TIFF in metres
                colour:
                  type: string
                  format: binary
                  description: PNG or JPEG of the depth image's size; optional
                intrinsics: {$ref: '#/components/schemas/Intrinsics'}
                mask:
                  type: string
                  format: binary
                  description: instance-id PNG (8 or 16 bit, one channel, 0 = no instance)
                instances:
                  type: array
                  description: the instances of "mask" (default []); every id in the mask must be listed
                  items: {$ref: '#/components/schemas/Instance'}
                rle_instances:
                  type: array
                  description: instances with COCO RLE masks, instead of "mask" and "instances"
                  items: {$ref: '#/components/schemas/Instance'}
                options: {$ref: '#/components/schemas/SegmentOptions'}
            encoding:
              intrinsics: {contentType: application/json}
              instances: {contentType: application/json}
              rle_instances: {contentType: application/json}
              options: {contentType: application/json}
      responses:
        '200':
          description: the detections in 3D
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Segmentation'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/Unsupported'}
        '500': {$ref: '#/components/responses/ServerError'}
  /v1/demo/frames/{frame}/segmentation:
    get:
      tags: [segmentation]
      summary: segment a frame of the built-in synthetic demo scene
      description: >
        Renders frame `frame` of the demo scene (a camera on an arc), degrades its masks as a
        segmenter would and segments it, removing the floor (known exactly).
      operationId: demoSegmentation
      parameters:
        - name: frame
          in: path
          required: true
          description: index of the demo frame, 0 to 23; other non-negative integers get 404
          schema: {type: integer, minimum: 0}
        - name: method
          in: query
          required: false
          schema: {$ref: '#/components/schemas/MethodName'}
      responses:
        '200':
          description: the demo frame's detections in 3D
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Segmentation'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /v1/sessions:
    post:
      tags: [sessions]
      summary: create a mapping session
      description: >
        Missing fields take their defaults; unknown fields are refused (400). Session names are
        unique (409 when taken). The answer is the new session's details, with its whole
        specification written out.
      operationId: createSession
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/SessionSpecRequest'}
      responses:
        '201':
          description: the session was created
          headers:
            Location:
              description: the new session's path, /v1/sessions/{id}
              schema: {type: string}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/SessionDetails'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/Unsupported'}
        '500': {$ref: '#/components/responses/ServerError'}
    get:
      tags: [sessions]
      summary: every session with its counters, oldest first
      operationId: listSessions
      responses:
        '200':
          description: the sessions
          content:
            application/json:
              schema: {$ref: '#/components/schemas/SessionList'}
        '401': {$ref: '#/components/responses/Unauthorized'}
  /v1/sessions/{id}/replay:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    post:
      tags: [sessions]
      summary: fuse a session's recorded frames again, into a new session with another specification
      description: >
        Creates a session from the body (as POST /v1/sessions does) and feeds it the raw frames
        of session `id` in sequence order, with that session's static transforms and grid: the
        same recording mapped with other parameters. Session `id` must keep raw frames
        (keep_raw_frames, else 409). When a frame fails, the new session is deleted again and
        the error names the frame. The answer comes when every frame is fused.
      operationId: replaySession
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/SessionSpecRequest'}
      responses:
        '201':
          description: the new session, with every frame replayed
          headers:
            Location:
              description: the new session's path, /v1/sessions/{id}
              schema: {type: string}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/ReplayAnswer'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/Unsupported'}
        '500': {$ref: '#/components/responses/ServerError'}
        '503': {$ref: '#/components/responses/Unavailable'}
  /v1/sessions/{id}:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    get:
      tags: [sessions]
      summary: one session with its specification, robot pose and per-class counts
      operationId: getSession
      responses:
        '200':
          description: the session
          content:
            application/json:
              schema: {$ref: '#/components/schemas/SessionDetails'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
    delete:
      tags: [sessions]
      summary: delete a session with its map, objects and frame log
      description: Event streams of the session get a "deleted" event and end.
      operationId: deleteSession
      responses:
        '204': {description: 'the session is gone'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '500': {$ref: '#/components/responses/ServerError'}
  /v1/sessions/{id}/transforms:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    put:
      tags: [sessions]
      summary: set static transforms of the session's frame tree
      description: >
        Adds or replaces static edges (for example base_link -> camera_optical_frame). All or
        nothing: when one edge is refused (an invalid frame name, a frame given a second
        parent, a loop, a non-unit quaternion) none is set. Other top-level fields of the body are ignored. The answer
        lists every static transform of the session.
      operationId: putTransforms
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/TransformList'}
      responses:
        '200':
          description: the session's static transforms after the change
          content:
            application/json:
              schema: {$ref: '#/components/schemas/TransformList'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/Unsupported'}
        '500': {$ref: '#/components/responses/ServerError'}
    get:
      tags: [sessions]
      summary: the session's static transforms
      operationId: getTransforms
      responses:
        '200':
          description: the static transforms
          content:
            application/json:
              schema: {$ref: '#/components/schemas/TransformList'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /v1/sessions/{id}/grid:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    put:
      tags: [sessions]
      summary: set the session's 2D occupancy grid (a ROS map_server map)
      description: >
        Replaces any earlier grid. From then on nearest answers rank objects by path length
        over the grid (leaving out unreachable ones) and goals are checked against it. The
        grid lies in the map frame's z = 0 plane.
      operationId: putGrid
      requestBody:
        required: true
        content:
          multipart/form-data:
            schema:
              type: object
              required: [yaml, image]
              properties:
                yaml:
                  type: string
                  description: >
                    map_server YAML with image, resolution, origin [x, y, yaw], negate,
                    occupied_thresh, free_thresh and optionally mode (trinary, scale or raw);
                    the image key is not opened, the "image" part is the image
                image:
                  type: string
                  format: binary
                  description: PGM or PNG, at most 16384 pixels on a side and 2^24 pixels
      responses:
        '200':
          description: the grid was set
          content:
            application/json:
              schema: {$ref: '#/components/schemas/GridInfo'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/Unsupported'}
        '500': {$ref: '#/components/responses/ServerError'}
    get:
      tags: [sessions]
      summary: the session's occupancy grid, as map_server YAML or its PGM image
      operationId: getGrid
      parameters:
        - name: part
          in: query
          required: false
          description: yaml (its image named grid.pgm) or image (8-bit PGM, trinary)
          schema: {type: string, enum: [yaml, image], default: yaml}
      responses:
        '200':
          description: the YAML document or the image
          content:
            application/yaml:
              schema: {type: string}
            image/x-portable-graymap:
              schema: {type: string, format: binary}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /v1/sessions/{id}/frames:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    post:
      tags: [frames]
      summary: post one frame; it is segmented, fused into the map and logged
      description: >
        Frames of one session apply in arrival order. The parts: meta (JSON, required), color
        or colour (PNG or JPEG, optional), exactly one of depth (16-bit PNG scaled by
        meta.depth_scale, or 32-bit float TIFF in metres) and cloud (organized PCD in the
        sensor frame), and masks (instance-id PNG; omitted when the instances carry COCO RLE
        masks or there are none). Images must have the intrinsics' size. Every part is checked
        before anything changes: a refused frame leaves the session as it was. A frame whose
        stamp the session already holds is a repeat (a client sending again a frame whose answer
        it lost) and gets 409, so that no frame is fused twice. When the server's frame queue is
        full, or the server is stopping, the answer is 503 with Retry-After.


        With "pose": "localize" in meta the server finds the frame's pose itself, as POST
        .../localize does (from meta.localize_prior when given; the frame's transforms from the
        map or odom frame and its covariance are not used, its mounting base_footprint ->
        sensor is needed), and fuses the frame at the best hypothesis with that hypothesis's
        covariance as its pose uncertainty, only when the localization is accepted and
        unambiguous; the answer's "localized" says the pose and score it was fused at, and a
        localized event is published. Otherwise the answer is 422 saying why (too few objects,
        no pose agrees, not accepted, ambiguous) and nothing changes: no frame is logged, the
        map stays and the stamp stays free. The repeat check comes first: a frame sent again is
        not localized again. With keep_raw_frames the kept meta holds the pose found (a map ->
        base_footprint transform and the covariance) in place of "pose", so that a replay fuses
        the frame where it was fused.
      operationId: postFrame
      requestBody:
        required: true
        content:
          multipart/form-data:
            schema:
              type: object
              required: [meta]
              properties:
                meta: {$ref: '#/components/schemas/FrameMeta'}
                color: {type: string, format: binary, description: 'PNG or JPEG colour image'}
                colour: {type: string, format: binary, description: 'the same as color (color wins)'}
                depth:
                  type: string
                  format: binary
                  description: 16-bit PNG (divided by meta.depth_scale) or 32-bit float TIFF in metres
                cloud:
                  type: string
                  format: binary
                  description: organized PCD cloud in the sensor frame, instead of depth
                masks:
                  type: string
                  format: binary
                  description: instance-id PNG (8 or 16 bit); every non-zero id must be in meta.instances
            encoding:
              meta: {contentType: application/json}
      responses:
        '201':
          description: the frame was fused and stored
          content:
            application/json:
              schema: {$ref: '#/components/schemas/FrameAnswer'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/Unsupported'}
        '422': {$ref: '#/components/responses/Unprocessable'}
        '500': {$ref: '#/components/responses/ServerError'}
        '503': {$ref: '#/components/responses/Unavailable'}
    get:
      tags: [frames]
      summary: the frame log, a page at a time
      operationId: listFrames
      parameters:
        - name: after
          in: query
          required: false
          description: list frames whose sequence number is greater than this
          schema: {type: integer, minimum: 0, maximum: 4294967295, default: 0}
        - name: limit
          in: query
          required: false
          description: most frames in the page; values above 1000 count as 1000
          schema: {type: integer, minimum: 0, maximum: 4294967295, default: 100}
      responses:
        '200':
          description: the page, in sequence order
          content:
            application/json:
              schema: {$ref: '#/components/schemas/FrameLog'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '500': {$ref: '#/components/responses/ServerError'}
  /v1/sessions/{id}/localize:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    post:
      tags: [frames]
      summary: where a frame was taken in the session's map, from the objects it sees
      description: >
        Semantic relocalization (README, "Semantic relocalization"). The parts are those of
        POST .../frames, plus an optional prior. The frame is segmented in 3D with the
        session's method, its detections are paired with the map's objects of their class,
        pairs (a ground robot with a known mounting: x, y, yaw) or triples (6 DoF) give pose
        hypotheses, each scored by how every detection agrees with the map, and the best are
        refined by ICP against the objects' cells, which gives the covariance. The answer is
        base_footprint's pose when the mounting base_footprint -> sensor is known (the session's
        static transforms or the frame's own), else the sensor's. The frame's transforms from
        the map or odom frame (the pose it believes) are not used: give a prior instead. The map
        is not changed. 422 when too few detections match an object of their class (2 planar,
        3 in 6 DoF, 1 with a prior) or no pose agrees with them, saying how many matched and
        how many are needed; 400 for a prior whose covariance is not symmetric positive definite
        in the estimated axes. It takes a place in the frame queue (503 when it is full). The
        prior may come as meta.localize_prior instead of the prior part (not both). Every call
        publishes a localized event on the session's stream.
      operationId: localize
      requestBody:
        required: true
        content:
          multipart/form-data:
            schema:
              type: object
              required: [meta]
              properties:
                meta: {$ref: '#/components/schemas/FrameMeta'}
                color: {type: string, format: binary, description: 'PNG or JPEG colour image'}
                colour: {type: string, format: binary, description: 'the same as color (color wins)'}
                depth: {type: string, format: binary, description: 'as for POST .../frames'}
                cloud: {type: string, format: binary, description: 'as for POST .../frames'}
                masks: {type: string, format: binary, description: 'as for POST .../frames'}
                prior: {$ref: '#/components/schemas/LocalizePrior'}
            encoding:
              meta: {contentType: application/json}
              prior: {contentType: application/json}
      responses:
        '200':
          description: the hypotheses, best first
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Localization'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/Unsupported'}
        '422': {$ref: '#/components/responses/Unprocessable'}
        '503': {$ref: '#/components/responses/Unavailable'}
  /v1/sessions/{id}/frames/{sequence}:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
      - name: sequence
        in: path
        required: true
        description: the frame's sequence number (the first frame is 1)
        schema: {type: integer, minimum: 0, maximum: 4294967295}
    get:
      tags: [frames]
      summary: one logged frame with its meta and its result
      operationId: getFrame
      responses:
        '200':
          description: the frame
          content:
            application/json:
              schema: {$ref: '#/components/schemas/FrameRecord'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '500': {$ref: '#/components/responses/ServerError'}
  /v1/sessions/{id}/trajectory:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    get:
      tags: [frames]
      summary: the robot's pose (base_footprint in the map) at every frame
      operationId: getTrajectory
      responses:
        '200':
          description: the poses in sequence order
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Trajectory'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '500': {$ref: '#/components/responses/ServerError'}
  /v1/sessions/{id}/map:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    get:
      tags: [map]
      summary: export the map's cells
      description: >
        Exports the cells whose most likely class reaches min_probability (default: the
        session's fusion.min_probability), optionally of one class and with centres inside a
        box. Formats: json (MapJson), ot (OctoMap ColorOcTree, each cell with its class colour
        and the log-odds of its probability; the header names the classes in comment lines
        "# semmap class #rrggbb NAME", which an import reads first), bt (OctoMap binary occupancy of the same cells),
        ply (binary little-endian PLY of the cell centres with colour, class index and
        probability; the classes are named in the comment line "comment classes a,b,c"),
        voxels (the web viewer's binary pages, below).
        The header X-Semmap-Cells gives the number of cells written.


        format=voxels answers one page of at most `limit` cells in the order of their keys,
        starting after the cursor `after` (from the start without it). All numbers little
        endian: the 4 bytes "SMVX"; uint32 version (1); uint32 n; n bytes of JSON
        {"voxel_m", "sequence" (the last frame fused into the map read), "classes": [{"name",
        "colour"}], "cells" (in this page), "total" (cells the filter admits in the whole map),
        "next" (the cursor of the next page as a decimal string, or null on the last page)},
        padded with spaces so that the records start on a 4-byte boundary; then 16 bytes per
        cell: int32 kx, ky, kz (the integer cell key, as in the map events: cell k spans
        [k, k + 1) * voxel_m), uint16 class (index into "classes"), uint16 probability times
        65535. Pages read while frames arrive may each show a later map; a client that listens
        to the event stream before the first page and applies the map events after the last
        page ends up with the current map.
      operationId: exportMap
      parameters:
        - name: format
          in: query
          required: false
          schema: {type: string, enum: [ot, bt, ply, json, voxels], default: json}
        - name: after
          in: query
          required: false
          description: format=voxels only, the "next" cursor of the previous page
          schema: {type: string, example: '4611690417105223680'}
        - name: limit
          in: query
          required: false
          description: format=voxels only, the most cells in the page
          schema: {type: integer, minimum: 1, maximum: 1048576, default: 262144}
        - {$ref: '#/components/parameters/ClassFilter'}
        - {$ref: '#/components/parameters/BoxFilter'}
        - name: min_probability
          in: query
          required: false
          description: a number in [0, 1]; default the session's fusion.min_probability
          schema: {type: number, minimum: 0, maximum: 1}
      responses:
        '200':
          description: the exported cells
          headers:
            X-Semmap-Cells:
              description: cells written
              schema: {type: integer}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/MapJson'}
            application/octet-stream:
              schema: {type: string, format: binary}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
    put:
      tags: [map]
      summary: replace the session's map with an OctoMap tree
      description: >
        Reads a .ot ColorOcTree or a .ot / .bt OcTree. A ColorOcTree leaf whose probability is
        above fusion.prune_below gets the class whose colour it has: the session's own classes
        first (so that the session's exports come back with their classes), then the class
        registry (built-in and spec classes), else default_class; an OcTree's occupied leaves
        get default_class. The resolution must equal the session's voxel_m; at most 2^24
        cells. The objects are regrouped from the new map; event streams get a "reset" and an
        "objects" event. The Content-Type is application/octet-stream.
      operationId: importMap
      parameters:
        - name: default_class
          in: query
          required: false
          description: class of leaves whose colour names none
          schema: {type: string, default: unknown}
      requestBody:
        required: true
        content:
          application/octet-stream:
            schema: {type: string, format: binary}
      responses:
        '200':
          description: the map was replaced
          content:
            application/json:
              schema: {$ref: '#/components/schemas/ImportAnswer'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/Unsupported'}
        '500': {$ref: '#/components/responses/ServerError'}
  /v1/sessions/{id}/objects:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    get:
      tags: [queries]
      summary: the session's objects
      operationId: listObjects
      parameters:
        - {$ref: '#/components/parameters/ClassFilter'}
        - name: box
          in: query
          required: false
          description: only objects whose box intersects minx,miny,minz,maxx,maxy,maxz (map frame, m)
          schema: {type: string, example: '-1,-1,0,1,1,2'}
        - {$ref: '#/components/parameters/MinConfidence'}
      responses:
        '200':
          description: the objects
          content:
            application/json:
              schema: {$ref: '#/components/schemas/ObjectList'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /v1/sessions/{id}/objects/{object}:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
      - name: object
        in: path
        required: true
        description: the object's id
        schema: {type: integer, minimum: 0, maximum: 4294967295}
    get:
      tags: [queries]
      summary: one object
      operationId: getObject
      responses:
        '200':
          description: the object
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Object'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /v1/sessions/{id}/nearest:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    get:
      tags: [queries]
      summary: the nearest object of a class
      description: >
        Without a grid the nearest by straight-line distance from `from` to the centroids
        (metric euclidean); with a grid the one with the shortest path over the grid to a free
        cell at the session's standoff from its footprint (metric path, with path_length_m),
        unreachable ones left out. 404 when there is none.
      operationId: nearest
      parameters:
        - name: class
          in: query
          required: true
          description: the class name
          schema: {type: string}
        - {$ref: '#/components/parameters/From'}
        - {$ref: '#/components/parameters/MinConfidence'}
      responses:
        '200':
          description: the nearest object
          content:
            application/json:
              schema: {$ref: '#/components/schemas/NearestAnswer'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /v1/sessions/{id}/goal:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    get:
      tags: [queries]
      summary: a navigation goal next to an object, or for a phrase
      description: >
        A pose at the session's navigation.standoff_m from the footprint of object `object`,
        or of the nearest object of `class` when no object is given, facing the object. With a
        grid the goal is a free cell reachable from `from`. With `q`, a phrase ("the cup on the
        table", "go to the kitchen"; see GET .../query): the goal is next to the phrase's first
        object, or, for a phrase that names a region, a free pose inside the region (with a
        grid, the reachable free cell inside it nearest to its centroid; without, its centroid
        or the nearest point of a 5 cm lattice inside it), and the answer adds the region and
        the phrase's answer (query). Give exactly one of q, class and object.
      operationId: goal
      parameters:
        - name: q
          in: query
          required: false
          description: a phrase; its errors are those of GET .../query
          schema: {type: string, example: go to the oven}
        - name: class
          in: query
          required: false
          description: the class name; required without object
          schema: {type: string}
        - name: object
          in: query
          required: false
          description: an object id; 0 or absent means the nearest object of class
          schema: {type: integer, minimum: 0, maximum: 4294967295}
        - {$ref: '#/components/parameters/From'}
      responses:
        '200':
          description: the goal
          content:
            application/json:
              schema: {$ref: '#/components/schemas/GoalAnswer'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /v1/sessions/{id}/at:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    get:
      tags: [queries]
      summary: what the map holds at one point
      operationId: at
      parameters:
        - name: point
          in: query
          required: true
          description: x,y,z in the map frame (m)
          schema: {type: string, example: '0.5,1.2,0.3'}
      responses:
        '200':
          description: the cell at the point
          content:
            application/json:
              schema: {$ref: '#/components/schemas/PointAnswer'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /v1/sessions/{id}/regions:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    put:
      tags: [queries]
      summary: set the session's named regions
      description: >
        Replaces every named region of the session ("kitchen", "hall") with the body's; an
        empty list removes them. A region is a simple polygon in the map frame's x-y plane
        (at least 3 vertices, a positive area, no two edges crossing) with an optional floor
        and ceiling height (map z, m; floor below ceiling). Names are class names by the one
        name rule (lower case, single spaces; letters, digits, spaces, '-' and '_') and unique.
        All or nothing: one bad region changes nothing. At most 256 regions of at most 1,024
        vertices. Regions are persisted, listed in the session's details, published as a
        "regions" event and read by GET .../query ("the chair in the kitchen").
      operationId: putRegions
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/RegionList'}
      responses:
        '200':
          description: the session's regions after the change, their names canonical
          content:
            application/json:
              schema: {$ref: '#/components/schemas/RegionList'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/Unsupported'}
        '503': {$ref: '#/components/responses/Unavailable'}
    get:
      tags: [queries]
      summary: the session's named regions
      operationId: getRegions
      responses:
        '200':
          description: the regions, in the order they were put
          content:
            application/json:
              schema: {$ref: '#/components/schemas/RegionList'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /v1/sessions/{id}/query:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    get:
      tags: [queries]
      summary: the objects a phrase denotes
      description: >
        Parses a phrase over the session's objects and regions with a fixed grammar (README,
        "Goals in words": class names, plurals, synonyms and one typo; the, a, all, how many;
        nearest, farthest, largest, smallest and ordinals; near, on, under, above, below,
        between, in front of, behind, left of, right of, in REGION, nested; go to / find) and
        answers the objects it denotes, best first, with the parse as structured JSON and as
        one line (reading). Nearest, farthest, ordinals and the directional relations are
        seen from `from`, else the robot's latest position. "the" with several equally good
        candidates answers them all, marked ambiguous. A word not understood is a 400 whose
        error has "phrase" (the word, its position and the closest known words); a phrase
        that denotes nothing is a 404 whose error's "phrase" says which part found nothing.
        "how many" of none is an answer (count 0).
      operationId: query
      parameters:
        - name: q
          in: query
          required: true
          description: the phrase, at most 1,024 bytes
          schema: {type: string, example: the cup on the table in the kitchen}
        - {$ref: '#/components/parameters/From'}
      responses:
        '200':
          description: the phrase's answer
          content:
            application/json:
              schema: {$ref: '#/components/schemas/PhraseAnswer'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /v1/sessions/{id}/events:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
    get:
      tags: [queries]
      summary: the session's changes as server-sent events
      description: >
        A text/event-stream. It opens with the comment ": connected" and "retry: 1000"; a
        comment ": ping" follows every 10 s without events. Each event has "id:" (increasing),
        "event:" (its type) and "data:" (one line of JSON). The types and their data:


        - frame (EventFrame): a frame was fused: its sequence, stamp, robot pose, sensor pose,
        kept detections in the map frame and the map's cell and object counts.

        - map (EventMap): the cells the frame changed: "set" [kx, ky, kz, class, p] with
        integer cell keys (cell k spans [k, k + 1) * voxel_m), "removed" [kx, ky, kz]; or,
        when nobody listened as the frame was fused, only {"sequence", "omitted": true}: a
        client resuming past it fetches the map.

        - objects (EventObjects): every object after a frame or an import.

        - grid (GridInfo): an occupancy grid was set.

        - regions (RegionList): the named regions were replaced.

        - reset (EventReset): the map was replaced by an import; fetch it again.

        - resync (EventResync): the client missed events (the server keeps the last 256).

        - deleted (EventDeleted): the session was deleted; the stream ends.

        - localized (EventLocalized): a localization ran, by POST .../localize (source
        "localize") or for a frame posted with "pose": "localize" (source "frame"): the best
        pose with its score and matched objects, whether it was accepted, ambiguous and fused
        (then with the frame's sequence), or why it was refused. The viewer draws it.


        Every fused frame publishes frame, map and objects events. An id says which frame it
        follows, (sequence << 20) + n, so ids are the same wherever the session is served: after
        a restart, or at the replica of a fleet that took the session over. A client that
        reconnects sends Last-Event-ID to get the events after that id: a resync first when
        they are no longer kept (the last 256) or the id is from before the frame the server
        loaded the session at, and a resync alone when the id is newer than the session's last
        event; without it the stream starts with the next event. Events of other changes
        (transforms, regions, grid) made after the session's last frame by an earlier server
        are not sent again.
        The stream ends when the session is deleted or the server stops. x-events names the
        schema of each type's data.
      operationId: events
      parameters:
        - name: Last-Event-ID
          in: header
          required: false
          description: the id of the last event the client got
          schema: {type: integer, minimum: 0}
      responses:
        '200':
          description: the event stream
          headers:
            Cache-Control:
              schema: {type: string, example: no-cache}
          content:
            text/event-stream:
              schema: {type: string}
              x-events:
                frame: {$ref: '#/components/schemas/EventFrame'}
                map: {$ref: '#/components/schemas/EventMap'}
                objects: {$ref: '#/components/schemas/EventObjects'}
                grid: {$ref: '#/components/schemas/GridInfo'}
                regions: {$ref: '#/components/schemas/RegionList'}
                reset: {$ref: '#/components/schemas/EventReset'}
                resync: {$ref: '#/components/schemas/EventResync'}
                deleted: {$ref: '#/components/schemas/EventDeleted'}
                localized: {$ref: '#/components/schemas/EventLocalized'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: the server's token (--token or SEMMAP_TOKEN), when it has one
  parameters:
    SessionId:
      name: id
      in: path
      required: true
      description: the session's id (12 hexadecimal digits, from POST /v1/sessions)
      schema: {type: string, example: 3f9a0c1b2d4e}
    ClassFilter:
      name: class
      in: query
      required: false
      description: only this class
      schema: {type: string}
    BoxFilter:
      name: box
      in: query
      required: false
      description: only cells whose centre lies in minx,miny,minz,maxx,maxy,maxz (map frame, m)
      schema: {type: string, example: '-1,-1,0,1,1,2'}
    MinConfidence:
      name: min_confidence
      in: query
      required: false
      description: only objects whose confidence reaches this number in [0, 1]
      schema: {type: number, minimum: 0, maximum: 1, default: 0}
    From:
      name: from
      in: query
      required: false
      description: start point x,y,z in the map frame (m); default the robot's latest position
      schema: {type: string, example: '0,0,0'}
  headers:
    RetryAfter:
      description: seconds to wait before retrying
      schema: {type: integer, example: 1}
    WwwAuthenticate:
      description: the authentication scheme
      schema: {type: string, example: Bearer}
  responses:
    BadRequest:
      description: malformed input (invalid_argument or out_of_range)
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Unauthorized:
      description: missing or wrong bearer token, when the server has one (unauthorized)
      headers:
        WWW-Authenticate: {$ref: '#/components/headers/WwwAuthenticate'}
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    NotFound:
      description: no such session or resource (not_found)
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Conflict:
      description: the session name is taken, or the session keeps no raw frames to replay (conflict)
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    TooLarge:
      description: the body, an image or a list is larger than the server's limit (too_large)
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Unsupported:
      description: the body's media type (or an OctoMap tree type) is not supported (unsupported)
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Unprocessable:
      description: well-formed input the request cannot be answered from (unprocessable)
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Unavailable:
      description: the frame queue is full or the server is stopping (unavailable); retry later
      headers:
        Retry-After: {$ref: '#/components/headers/RetryAfter'}
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    ServerError:
      description: the store failed (io_error) or the server did (internal)
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
  schemas:
    Error:
      type: object
      required: [error]
      additionalProperties: false
      properties:
        error:
          type: object
          required: [code, message]
          additionalProperties: false
          properties:
            code:
              type: string
              enum: [invalid_argument, out_of_range, unauthorized, not_found, conflict, too_large,
                     unprocessable, unsupported, unavailable, io_error, internal, http_error]
            message: {type: string}
            phrase: {$ref: '#/components/schemas/PhraseProblem'}
    Health:
      type: object
      required: [status]
      additionalProperties: false
      properties:
        status: {type: string, enum: [ok, unavailable, stopping], description: "stopping: the server got SIGTERM and takes no new work (503)"}
        store: {type: string, enum: [ok, unreachable]}
        error: {type: string, description: why the store does not answer}
    Colour:
      type: string
      description: '"#rrggbb", lower-case hexadecimal'
      example: '#ff8000'
    Vector3:
      type: array
      description: x, y, z (m)
      items: {type: number}
      minItems: 3
      maxItems: 3
    Quaternion:
      type: array
      description: x, y, z, w of a unit quaternion
      items: {type: number}
      minItems: 4
      maxItems: 4
    Box:
      type: object
      description: axis-aligned box
      required: [min, max]
      additionalProperties: false
      properties:
        min: {$ref: '#/components/schemas/Vector3'}
        max: {$ref: '#/components/schemas/Vector3'}
    Transform:
      type: object
      description: a rigid transform T_parent_child (a pose of the child in the parent)
      required: [translation, rotation]
      additionalProperties: false
      properties:
        translation: {$ref: '#/components/schemas/Vector3'}
        rotation: {$ref: '#/components/schemas/Quaternion'}
    FrameEdge:
      type: object
      description: >
        A transform between two named frames, T_parent_child. Frame names have 1 to 128
        characters from [A-Za-z0-9_/.-] and neither start nor end with '/'. The quaternion must
        have a norm within 1e-3 of 1 (it is normalized).
      required: [parent, child, translation, rotation]
      additionalProperties: false
      properties:
        parent: {type: string}
        child: {type: string}
        translation: {$ref: '#/components/schemas/Vector3'}
        rotation: {$ref: '#/components/schemas/Quaternion'}
    TransformList:
      type: object
      required: [transforms]
      properties:
        transforms:
          type: array
          maxItems: 64
          items: {$ref: '#/components/schemas/FrameEdge'}
    ClassList:
      type: object
      required: [classes]
      additionalProperties: false
      properties:
        classes:
          type: array
          items:
            type: object
            required: [name, colour]
            additionalProperties: false
            properties:
              name: {type: string}
              colour: {$ref: '#/components/schemas/Colour'}
    MethodName:
      type: string
      description: a 3D segmentation method
      enum: [direct, erosion, expansion-reference, expansion]
      default: expansion
    MethodList:
      type: object
      required: [methods]
      additionalProperties: false
      properties:
        methods:
          type: array
          items: {$ref: '#/components/schemas/MethodName'}
    Intrinsics:
      type: object
      description: pinhole camera intrinsics (pixels)
      required: [width, height, fx, fy, cx, cy]
      properties:
        width: {type: integer, minimum: 1, maximum: 65535}
        height: {type: integer, minimum: 1, maximum: 65535}
        fx: {type: number}
        fy: {type: number}
        cx: {type: number}
        cy: {type: number}
    CocoRle:
      type: object
      description: COCO run-length encoding of one binary mask, column-major as COCO writes it
      required: [size, counts]
      properties:
        size:
          type: array
          description: '[height, width]'
          items: {type: integer}
          minItems: 2
          maxItems: 2
        counts:
          description: compressed counts string, or the counts as integers
          oneOf:
            - {type: string}
            - {type: array, items: {type: integer, minimum: 0}}
    Instance:
      type: object
      description: one detected instance; ids are unique within a frame
      required: [id]
      properties:
        id: {type: integer, minimum: 1, maximum: 65535, description: 'its value in the id mask'}
        class: {type: string, description: 'class name (normalized by the server)'}
        class_name: {type: string, description: 'accepted instead of class'}
        score: {type: number, minimum: 0, maximum: 1, default: 1}
        rle: {$ref: '#/components/schemas/CocoRle'}
        box:
          type: array
          description: >
            a box-only instance (a box detector's output): x, y of its top-left corner, width
            and height, in pixels (COCO's bbox); the pixels whose centres lie in it are the
            instance's. Without a mask ("rle" or its id in the "masks" part, which it must not
            have), the 3D segmentation grows the object from the box's centre, leaving the
            background inside the box out. Width and height above 0; it must overlap the image
          items: {type: number}
          minItems: 4
          maxItems: 4
      anyOf:
        - required: [class]
        - required: [class_name]
    SegmentOptions:
      type: object
      description: options of POST /v1/segment; all optional
      properties:
        method: {$ref: '#/components/schemas/MethodName'}
        voxel_m: {type: number, default: 0.02, description: 'segmentation voxel edge, in [0.001, 1]'}
        depth_scale: {type: number, default: 5000, description: '16-bit depth units per metre'}
        erosion_kernel_px: {type: integer, default: 9, description: 'odd, in [3, 101]'}
        floor:
          description: >
            floor removal: "ransac", or the floor plane in the camera frame (normal pointing
            up, points p on it with normal . p + d = 0); default none
          oneOf:
            - {type: string, enum: [ransac]}
            - type: object
              required: [normal, d]
              properties:
                normal: {$ref: '#/components/schemas/Vector3'}
                d: {type: number}
    SegmentedDetection:
      type: object
      description: >
        One instance segmented in 3D (camera optical frame). Either "dropped" (nothing was kept)
        or "centroid" and "box" are present.
      required: [id, class, score, colour, points, voxels]
      additionalProperties: false
      properties:
        id: {type: integer, description: 'instance id in the mask'}
        class: {type: string}
        score: {type: number}
        colour: {$ref: '#/components/schemas/Colour'}
        points: {type: integer, description: 'number of kept points'}
        voxels:
          type: array
          description: occupied voxels of edge voxel_m, as integer keys [x, y, z]
          items: {type: array, items: {type: integer}, minItems: 3, maxItems: 3}
        centroid: {$ref: '#/components/schemas/Vector3'}
        box: {$ref: '#/components/schemas/Box'}
        dropped: {type: string, description: 'why nothing was kept'}
      oneOf:
        - required: [dropped]
        - required: [centroid, box]
    Segmentation:
      type: object
      required: [method, voxel_m, frame_id, detections]
      additionalProperties: false
      properties:
        method: {$ref: '#/components/schemas/MethodName'}
        voxel_m: {type: number}
        frame_id: {type: string, example: 'camera optical frame (x right, y down, z forward)'}
        support_plane:
          type: object
          description: the floor plane removed, in the camera frame, when one was
          required: [normal, d]
          additionalProperties: false
          properties:
            normal: {$ref: '#/components/schemas/Vector3'}
            d: {type: number}
        detections:
          type: array
          items: {$ref: '#/components/schemas/SegmentedDetection'}
    SegmentationSettings:
      type: object
      description: how each frame's detections are segmented in 3D
      additionalProperties: false
      properties:
        method: {$ref: '#/components/schemas/MethodName'}
        voxel_m:
          type: number
          default: 0.02
          description: segmentation voxel edge, in [0.001, 1] m, not larger than the map's voxel_m
        erosion_kernel_px: {type: integer, default: 9, description: 'erosion method: odd, in [3, 101]'}
        floor:
          type: string
          enum: [frame_tree, ransac, 'off']
          default: frame_tree
          description: >
            floor removal: frame_tree (the plane z = 0 of base_footprint, through the frame
            tree), ransac (found in each frame) or off
        floor_distance_m: {type: number, default: 0.005, description: 'points this close to the floor belong to it, in [0, 1]'}
        contact_voxels: {type: integer, default: 2, description: 'expansion: floor voxels this close join the object, in [1, 5]'}
        min_points_per_voxel: {type: integer, default: 1, description: 'expansion: points a voxel needs to conduct growth, in [1, 1000]'}
        seed:
          type: string
          enum: [largest_component, centre_pixel]
          default: largest_component
          description: 'expansion: where the growth starts'
    FusionSettings:
      type: object
      description: how detections are fused into the map (equations 1-5 of the paper)
      additionalProperties: false
      properties:
        k: {type: number, default: 0.85, description: 'weight of the previous value, in [0, 1)'}
        samples: {type: integer, default: 10, description: 'noisy poses N per frame, in [1, 1000]'}
        min_probability: {type: number, default: 0.15, description: 'a cell joins objects and exports from this probability, in (0, 1]'}
        core_probability: {type: number, default: 0.3, description: 'a group is an object when a cell reaches this, in [min_probability, 1]'}
        prune_below: {type: number, default: 0.02, description: 'cells below this everywhere are dropped, in [0, min_probability)'}
        surface_band_m: {type: number, default: 0.03, description: 'depth noise allowed when judging a cell seen, in [0, 1]'}
        max_view_depth_m: {type: number, default: 6, description: 'cells farther from the camera are not judged seen, in (0.1, 100]'}
        decay: {type: boolean, default: true, description: 'whether seen cells without an observation decay'}
        min_object_voxels: {type: integer, default: 3, description: 'smaller groups are not objects, in [1, 1000000]'}
        noise_model: {type: string, enum: [full, diagonal], default: full, description: 'use the full pose covariance or its diagonal'}
        noise_at: {type: string, enum: [robot_pose, odom], default: robot_pose, description: 'where the pose noise applies'}
        seed: {type: integer, minimum: 0, default: 1, description: 'noisy poses of frame s are drawn from (seed, s)'}
    FrameNames:
      type: object
      description: names of the frames of the robot's chain; five distinct valid frame names
      additionalProperties: false
      properties:
        map: {type: string, default: map}
        odom: {type: string, default: odom}
        base_footprint: {type: string, default: base_footprint}
        base_link: {type: string, default: base_link}
        sensor: {type: string, default: camera_optical_frame}
    NavigationSettings:
      type: object
      additionalProperties: false
      properties:
        robot_radius_m: {type: number, default: 0.2, description: 'obstacles are inflated by this, in [0, 10]'}
        standoff_m: {type: number, default: 0.6, description: 'goal distance from an object''s footprint, in (0, 20]'}
        unknown_is_free: {type: boolean, default: false, description: 'whether the robot may drive through unknown grid cells'}
    SessionSpecRequest:
      type: object
      description: a session's specification; missing fields take their defaults, unknown ones are refused
      required: [name]
      additionalProperties: false
      properties:
        name: {type: string, description: '1 to 128 characters, no control characters; unique'}
        voxel_m: {type: number, default: 0.05, description: 'map cell edge, in [0.005, 1] m'}
        segmentation: {$ref: '#/components/schemas/SegmentationSettings'}
        fusion: {$ref: '#/components/schemas/FusionSettings'}
        frames: {$ref: '#/components/schemas/FrameNames'}
        classes:
          type: object
          description: class colours (at most 1024), class name to colour
          additionalProperties: {$ref: '#/components/schemas/Colour'}
        navigation: {$ref: '#/components/schemas/NavigationSettings'}
        keep_raw_frames: {type: boolean, default: false, description: 'store the posted parts of every frame with the frame log'}
        segmenter_2d:
          type: string
          nullable: true
          default: null
          description: >
            one of the server's 2D segmenters (the "segmenters" of its configuration), which
            segments the colour image of every frame posted without "instances"; an unknown
            name is a 400. Null: frames bring their own instances
    SessionSpec:
      description: the whole specification of a session, every default written out
      allOf:
        - {$ref: '#/components/schemas/SessionSpecRequest'}
        - type: object
          required: [name, voxel_m, segmentation, fusion, frames, classes, navigation, keep_raw_frames,
                     segmenter_2d]
          properties:
            segmentation:
              allOf:
                - {$ref: '#/components/schemas/SegmentationSettings'}
                - required: [method, voxel_m, erosion_kernel_px, floor, floor_distance_m, contact_voxels,
                             min_points_per_voxel, seed]
            fusion:
              allOf:
                - {$ref: '#/components/schemas/FusionSettings'}
                - required: [k, samples, min_probability, core_probability, prune_below, surface_band_m,
                             max_view_depth_m, decay, min_object_voxels, noise_model, noise_at, seed]
            frames:
              allOf:
                - {$ref: '#/components/schemas/FrameNames'}
                - required: [map, odom, base_footprint, base_link, sensor]
            navigation:
              allOf:
                - {$ref: '#/components/schemas/NavigationSettings'}
                - required: [robot_radius_m, standoff_m, unknown_is_free]
    SessionSummary:
      type: object
      required: [id, name, created, frames, cells, objects, last_stamp]
      additionalProperties: false
      properties:
        id: {type: string}
        name: {type: string}
        created: {type: number, description: 'creation time, Unix seconds'}
        frames: {type: integer, description: 'frames fused (the last sequence number)'}
        cells: {type: integer, description: 'cells in the map'}
        objects: {type: integer, description: 'objects in the map'}
        last_stamp: {type: number, description: 'stamp of the last frame (0 before the first)'}
        owner: {type: string, description: 'only on a replica of a fleet: the id of the replica holding the session (README, "Running a fleet")'}
    SessionList:
      type: object
      required: [sessions]
      additionalProperties: false
      properties:
        sessions:
          type: array
          items: {$ref: '#/components/schemas/SessionSummary'}
    SessionDetails:
      type: object
      required: [id, name, created, frames, cells, objects, last_stamp, spec, grid, robot_pose, classes,
                 regions]
      additionalProperties: false
      properties:
        replayed_from: {type: string, description: 'only in the answer of POST .../replay: the source session'}
        replayed_frames: {type: integer, description: 'only in the answer of POST .../replay: frames fused'}
        owner: {type: string, description: 'only on a replica of a fleet: the id of the replica holding the session'}
        id: {type: string}
        name: {type: string}
        created: {type: number, description: 'creation time, Unix seconds'}
        frames: {type: integer}
        cells: {type: integer}
        objects: {type: integer}
        last_stamp: {type: number}
        spec: {$ref: '#/components/schemas/SessionSpec'}
        grid: {type: boolean, description: 'whether the session has an occupancy grid'}
        robot_pose:
          description: base_footprint in the map at the last frame; null before the first
          nullable: true
          allOf:
            - {$ref: '#/components/schemas/Transform'}
        classes:
          type: array
          description: >
            every class with cells or objects: its colour, the cells whose most likely class it
            is (at fusion.min_probability) and its objects
          items:
            type: object
            required: [name, colour, voxels, objects]
            additionalProperties: false
            properties:
              name: {type: string}
              colour: {$ref: '#/components/schemas/Colour'}
              voxels: {type: integer}
              objects: {type: integer}
        regions:
          type: array
          description: the named regions (PUT .../regions)
          items: {$ref: '#/components/schemas/Region'}
    ReplayAnswer:
      description: the details of the new session, with where its frames came from
      allOf:
        - {$ref: '#/components/schemas/SessionDetails'}
        - required: [replayed_from, replayed_frames]
    GridInfo:
      type: object
      required: [width, height, resolution, origin]
      additionalProperties: false
      properties:
        width: {type: integer, description: 'cells'}
        height: {type: integer, description: 'cells'}
        resolution: {type: number, description: 'cell edge (m)'}
        origin:
          type: array
          description: x (m), y (m), yaw (rad) of the corner of cell (0, 0), as map_server defines it
          items: {type: number}
          minItems: 3
          maxItems: 3
    FrameMeta:
      type: object
      description: the "meta" part of a posted frame; unknown fields are refused
      required: [stamp]
      additionalProperties: false
      properties:
        stamp: {type: number, description: 'seconds'}
        intrinsics:
          allOf:
            - {$ref: '#/components/schemas/Intrinsics'}
          description: required with a depth image; with a cloud, its size must match
        depth_scale: {type: number, default: 5000, description: '16-bit depth units per metre'}
        transforms:
          type: array
          description: >
            this frame's dynamic transforms (for example map -> odom -> base_footprint); with the
            session's static ones they must link the sensor frame to the map frame
          maxItems: 64
          items: {$ref: '#/components/schemas/FrameEdge'}
        covariance:
          type: array
          description: >
            6 x 6 covariance of the robot's pose in the map, row-major, order x y z roll pitch
            yaw (m^2, rad^2); symmetric positive semi-definite; default zero
          items: {type: number}
          minItems: 36
          maxItems: 36
        pose:
          type: string
          enum: [localize]
          description: >
            "localize": the server finds the frame's pose in the map (POST .../localize) and
            fuses the frame there only when the answer is accepted and unambiguous, else 422
        localize_prior:
          allOf:
            - {$ref: '#/components/schemas/LocalizePrior'}
          description: with "pose" "localize", the pose the robot believes, as the prior part of POST .../localize
        instances:
          type: array
          description: >
            the frame's instances (at most the server's limit, 256 by default); give each a
            mask ("rle", or its id in the "masks" part) or a "box". Without this field, a session
            with a 2D segmenter (SessionSpec.segmenter_2d) segments the colour image itself; an
            empty list says the client's segmenter found nothing
          items: {$ref: '#/components/schemas/Instance'}
    StoredTimes:
      type: object
      description: time spent per stage (ms)
      required: [decode, segmentation, fusion, objects]
      additionalProperties: false
      properties:
        decode: {type: number}
        segmentation: {type: number}
        fusion: {type: number}
        objects: {type: number}
        segment_2d: {type: number, description: 'the 2D segmentation by the session''s segmenter, when it ran'}
        localize: {type: number, description: 'the localization of a frame posted with "pose" "localize"'}
        store: {type: number}
        total: {type: number}
    FrameDetection:
      type: object
      description: >
        One detection of a frame. Either "dropped" (nothing was kept) or "sensor" and "map"
        (its centroid and box in the sensor frame, and in the map frame: the sensor box's
        corners moved into the map and boxed again) are present.
      required: [instance, class, score, points, voxels]
      additionalProperties: false
      properties:
        instance: {type: integer, description: 'its id in the mask'}
        class: {type: string}
        score: {type: number}
        points: {type: integer, description: 'points kept by the 3D segmentation'}
        voxels: {type: integer, description: 'segmentation voxels'}
        dropped: {type: string, description: 'why nothing was kept'}
        sensor: {$ref: '#/components/schemas/PlacedBox'}
        map: {$ref: '#/components/schemas/PlacedBox'}
      oneOf:
        - required: [dropped]
        - required: [sensor, map]
    PlacedBox:
      type: object
      required: [centroid, box]
      additionalProperties: false
      properties:
        centroid: {$ref: '#/components/schemas/Vector3'}
        box: {$ref: '#/components/schemas/Box'}
    FusionStats:
      type: object
      required: [observed_cells, decayed_cells, pruned_cells, cells]
      additionalProperties: false
      properties:
        observed_cells: {type: integer, description: 'cells that got an observation'}
        decayed_cells: {type: integer, description: 'seen cells without one'}
        pruned_cells: {type: integer}
        cells: {type: integer, description: 'cells in the map afterwards'}
    FrameResult:
      type: object
      description: >
        A frame's result as the frame log keeps it: the answer of POST .../frames without the
        fields known only after it was stored (times_ms.store, times_ms.total, objects).
      required: [sequence, detections, fusion, T_map_sensor, stamp, times_ms]
      additionalProperties: false
      properties:
        sequence: {type: integer}
        stamp: {type: number}
        detections:
          type: array
          items: {$ref: '#/components/schemas/FrameDetection'}
        fusion: {$ref: '#/components/schemas/FusionStats'}
        T_map_sensor: {$ref: '#/components/schemas/Transform'}
        times_ms: {$ref: '#/components/schemas/StoredTimes'}
        objects: {type: integer}
        segmented_2d:
          type: object
          description: >
            present when the session's 2D segmenter segmented the frame: the instances it found,
            whose ids are the detections' "instance"
          required: [segmenter, instances]
          additionalProperties: false
          properties:
            segmenter: {type: string}
            instances:
              type: array
              items:
                type: object
                required: [id, class, score, box, pixels]
                additionalProperties: false
                properties:
                  id: {type: integer}
                  class: {type: string}
                  score: {type: number}
                  box:
                    type: array
                    description: x, y, width, height in pixels
                    items: {type: integer}
                    minItems: 4
                    maxItems: 4
                  pixels: {type: integer, description: 'pixels of its mask (of its box when it has none)'}
        localized: {$ref: '#/components/schemas/FrameLocalization'}
    FrameLocalization:
      type: object
      description: >
        present when meta said "pose": "localize": the hypothesis the frame was fused at, the
        pose of `frame` (base_footprint) in the map and the covariance that became its pose
        uncertainty
      required: [frame, pose, covariance, score, fitness_m, converged, matches]
      additionalProperties: false
      properties:
        frame: {type: string}
        pose: {$ref: '#/components/schemas/Transform'}
        covariance: {$ref: '#/components/schemas/Covariance6'}
        score: {type: number, minimum: 0, maximum: 1}
        fitness_m: {type: number}
        converged: {type: boolean}
        matches:
          type: array
          items: {$ref: '#/components/schemas/LocalizeMatch'}
    FrameAnswer:
      description: the answer to a posted frame
      allOf:
        - {$ref: '#/components/schemas/FrameResult'}
        - type: object
          required: [objects]
          properties:
            objects: {type: integer, description: 'objects in the map afterwards'}
            times_ms:
              type: object
              required: [store, total]
    FrameLogEntry:
      type: object
      required: [sequence, stamp, received, robot_pose, raw]
      additionalProperties: false
      properties:
        sequence: {type: integer}
        stamp: {type: number}
        received: {type: number, description: 'when the server got it, Unix seconds'}
        robot_pose:
          description: base_footprint in the map at this frame (null when the stored pose is unreadable)
          nullable: true
          allOf:
            - {$ref: '#/components/schemas/Transform'}
        raw: {type: boolean, description: 'whether the posted parts are stored (keep_raw_frames)'}
    FrameLog:
      type: object
      required: [frames]
      additionalProperties: false
      properties:
        frames:
          type: array
          items: {$ref: '#/components/schemas/FrameLogEntry'}
    FrameRecord:
      type: object
      required: [sequence, stamp, received, meta, result, robot_pose, raw]
      additionalProperties: false
      properties:
        sequence: {type: integer}
        stamp: {type: number}
        received: {type: number, description: 'Unix seconds'}
        meta: {$ref: '#/components/schemas/FrameMeta'}
        result: {$ref: '#/components/schemas/FrameResult'}
        robot_pose:
          nullable: true
          allOf:
            - {$ref: '#/components/schemas/Transform'}
        raw: {type: boolean}
    TrajectoryPose:
      type: object
      required: [sequence, stamp, translation, rotation]
      additionalProperties: false
      properties:
        sequence: {type: integer}
        stamp: {type: number}
        translation: {$ref: '#/components/schemas/Vector3'}
        rotation: {$ref: '#/components/schemas/Quaternion'}
    Trajectory:
      type: object
      required: [frame_id, poses]
      additionalProperties: false
      properties:
        frame_id: {type: string, enum: [map]}
        poses:
          type: array
          items: {$ref: '#/components/schemas/TrajectoryPose'}
    MapJson:
      type: object
      required: [voxel_m, classes, voxels]
      additionalProperties: false
      properties:
        voxel_m: {type: number}
        classes:
          type: array
          description: every class of the map; "voxels" name them by index
          items:
            type: object
            required: [name, colour]
            additionalProperties: false
            properties:
              name: {type: string}
              colour: {$ref: '#/components/schemas/Colour'}
        voxels:
          type: array
          description: '[x, y, z, class, p]: the cell centre (map frame), the index of its most likely class and its probability'
          items:
            type: array
            items: {type: number}
            minItems: 5
            maxItems: 5
    ImportAnswer:
      type: object
      required: [cells, objects]
      additionalProperties: false
      properties:
        cells: {type: integer, description: 'cells set from the tree'}
        objects: {type: integer, description: 'objects after the regrouping'}
    Object:
      type: object
      description: an object of the map (map frame)
      required: [id, class, centroid, box, confidence, voxels, observations, first_seen, last_seen]
      additionalProperties: false
      properties:
        id: {type: integer}
        class: {type: string}
        centroid: {$ref: '#/components/schemas/Vector3'}
        box:
          allOf:
            - {$ref: '#/components/schemas/Box'}
          description: in whole cells, between the 1 % and 99 % quantiles of the probability mass per axis
        confidence: {type: number, description: 'mean probability of the class over its cells'}
        voxels: {type: integer}
        observations: {type: integer, description: 'frames in which an observation reached it'}
        first_seen: {type: number, description: 'stamp of the frame it became an object in'}
        last_seen: {type: number, description: 'stamp of the last frame that observed it'}
    ObjectList:
      type: object
      required: [frame_id, sequence, objects]
      additionalProperties: false
      properties:
        frame_id: {type: string, enum: [map]}
        sequence: {type: integer, description: 'frames fused when the list was taken'}
        objects:
          type: array
          items: {$ref: '#/components/schemas/Object'}
    NearestAnswer:
      type: object
      required: [frame_id, from, object, distance_m, metric]
      additionalProperties: false
      properties:
        frame_id: {type: string, enum: [map]}
        from: {$ref: '#/components/schemas/Vector3'}
        object: {$ref: '#/components/schemas/Object'}
        distance_m: {type: number, description: 'straight line from "from" to the centroid'}
        metric: {type: string, enum: [path, euclidean], description: 'how objects were ranked'}
        path_length_m: {type: number, description: 'with a grid, the path length to the goal cells'}
    GoalAnswer:
      type: object
      required: [frame_id, object, goal, checked_against_grid]
      additionalProperties: false
      properties:
        frame_id: {type: string, enum: [map]}
        object:
          description: the object the goal is next to; null for a region's goal (goal?q=)
          nullable: true
          allOf:
            - {$ref: '#/components/schemas/Object'}
        region: {allOf: [{$ref: '#/components/schemas/Region'}], description: 'goal?q= of a region: the region'}
        query: {allOf: [{$ref: '#/components/schemas/PhraseAnswer'}], description: 'goal?q=: the phrase''s answer'}
        goal:
          type: object
          required: [position, yaw, orientation, path_length_m, clearance_m]
          additionalProperties: false
          properties:
            position: {allOf: [{$ref: '#/components/schemas/Vector3'}], description: 'z = 0'}
            yaw: {type: number, description: 'heading facing the object (rad)'}
            orientation: {allOf: [{$ref: '#/components/schemas/Quaternion'}], description: 'the yaw as a quaternion'}
            path_length_m: {type: number, description: 'over the grid, else straight-line'}
            clearance_m: {type: number, description: 'distance from the goal to the object''s footprint'}
        checked_against_grid: {type: boolean}
    Region:
      type: object
      required: [name, polygon]
      additionalProperties: false
      properties:
        name: {type: string, example: kitchen}
        polygon:
          type: array
          description: the vertices [x, y] in order (either winding), map frame (m), not closed
          minItems: 3
          maxItems: 1024
          items:
            type: array
            items: {type: number}
            minItems: 2
            maxItems: 2
        floor_z_m: {type: number, description: 'lowest z inside the region (map frame); absent: no bound'}
        ceiling_z_m: {type: number, description: 'highest z inside the region (map frame); absent: no bound'}
    RegionList:
      type: object
      required: [regions]
      additionalProperties: false
      properties:
        frame_id: {type: string, enum: [map], description: 'in answers'}
        regions:
          type: array
          maxItems: 256
          items: {$ref: '#/components/schemas/Region'}
    NounPhrase:
      type: object
      description: a noun phrase as read
      required: [head_class, head_words, position, plural, determiner, superlative, ordinal,
                 reference, relations]
      additionalProperties: false
      properties:
        head_class: {type: string, description: 'the canonical class ("dining table")'}
        head_words: {type: string, description: 'as written ("tables")'}
        position: {type: integer, description: 'index of the head''s first word in the phrase'}
        plural: {type: boolean}
        determiner: {type: string, enum: [none, the, a, all, how many]}
        superlative: {type: string, enum: [none, nearest, farthest, largest, smallest]}
        ordinal: {type: integer, minimum: 0, description: '0 = none, 2 = "the second ..."'}
        reference:
          type: array
          description: 'the reference of nearest, farthest or an ordinal ("from the door"); empty: the viewpoint'
          maxItems: 1
          items: {$ref: '#/components/schemas/NounPhrase'}
        relations:
          type: array
          description: all must hold, in the order written
          items: {$ref: '#/components/schemas/PhraseRelation'}
    PhraseRelation:
      type: object
      required: [relation, words, objects, seen_from]
      additionalProperties: false
      properties:
        relation:
          type: string
          enum: [near, 'on', under, above, below, between, in front of, behind, left of, right of,
                 in region, inside]
        words: {type: string, description: 'as written ("next to")'}
        objects:
          type: array
          description: 'the arguments: 1, 2 for between, none for in region'
          maxItems: 2
          items: {$ref: '#/components/schemas/NounPhrase'}
        region: {type: string, description: 'in region: the region''s name'}
        seen_from:
          type: array
          description: 'the viewer of a directional relation ("as seen from the sofa"); empty: the viewpoint'
          maxItems: 1
          items: {$ref: '#/components/schemas/NounPhrase'}
    PhraseParse:
      type: object
      required: [order, goal, targets_region, region, corrections]
      additionalProperties: false
      properties:
        order: {type: string, description: '"go to", "bring me to", "take me to", "navigate to", "find" or empty'}
        goal: {type: boolean, description: 'an order: the answer is a place to go to'}
        targets_region: {type: boolean, description: 'the phrase names a region ("go to the kitchen")'}
        region: {type: string}
        object: {allOf: [{$ref: '#/components/schemas/NounPhrase'}], description: 'absent when targets_region'}
        corrections:
          type: array
          description: words read as others (one typo within edit distance 1)
          items:
            type: object
            required: [written, read_as, position]
            additionalProperties: false
            properties:
              written: {type: string}
              read_as: {type: string}
              position: {type: integer}
    PhraseAnswer:
      type: object
      required: [frame_id, phrase, reading, parse, objects, rank_by, ambiguous, count, goal, note]
      additionalProperties: false
      properties:
        frame_id: {type: string, enum: [map]}
        phrase: {type: string}
        reading: {type: string, description: 'the parse on one line, e.g. "find: the cup [on: a dining table]"'}
        parse: {$ref: '#/components/schemas/PhraseParse'}
        objects:
          type: array
          description: the objects the phrase denotes, best first (empty for a region)
          items:
            type: object
            required: [object, rank_value]
            additionalProperties: false
            properties:
              object: {$ref: '#/components/schemas/Object'}
              rank_value: {type: number, description: 'what rank_by names'}
              distance_m: {type: number, description: 'centroid distance from the viewpoint, when there is one'}
        rank_by:
          type: string
          enum: [distance_m, volume_m3, relation_m, id]
          description: >
            what objects are ranked by: the distance from the viewpoint (or the reference), the
            box volume, the sum of the relations' measures (then distance, then id), or the id
        region: {allOf: [{$ref: '#/components/schemas/Region'}], description: 'the region the phrase names'}
        ambiguous: {type: boolean, description: '"the" met several equally good candidates: all are answered'}
        count: {type: integer, description: 'how many objects the phrase denotes (the answer to "how many")'}
        goal: {type: boolean, description: 'an order ("go to X")'}
        note: {type: string, description: '"how many" of none: which part found nothing'}
    PhraseProblem:
      type: object
      description: what an error says about a phrase
      required: [word, position, offset, suggestions, failed_part]
      additionalProperties: false
      properties:
        word: {type: string, description: 'the word not understood (400), else empty'}
        position: {type: integer, description: 'its index among the phrase''s words'}
        offset: {type: integer, description: 'its first byte in the phrase'}
        suggestions:
          type: array
          description: the closest known words, closest first
          items: {type: string}
        failed_part: {type: string, description: '404: the part of the parse that found nothing'}
    Covariance6:
      type: array
      description: a 6 x 6 covariance, row-major, ROS order x, y, z, roll, pitch, yaw (m^2, rad^2)
      items: {type: number}
      minItems: 36
      maxItems: 36
    LocalizePrior:
      type: object
      description: the pose the robot believes (base_footprint, or the sensor without a mounting) and its covariance
      required: [pose, covariance]
      additionalProperties: false
      properties:
        pose: {$ref: '#/components/schemas/Transform'}
        covariance: {$ref: '#/components/schemas/Covariance6'}
    Localization:
      type: object
      required: [frame_id, frame, planar, accepted, ambiguous, detections, matched, hypotheses, times_ms]
      additionalProperties: false
      properties:
        frame_id: {type: string, enum: [map]}
        frame: {type: string, description: 'the frame whose pose is answered: base_footprint, or the sensor'}
        planar: {type: boolean, description: 'x, y, yaw estimated; z, roll and pitch from the mounting'}
        accepted: {type: boolean, description: 'the best hypothesis reaches the acceptance score and its covariance is tight'}
        ambiguous: {type: boolean, description: 'a distinct hypothesis scores close to the best'}
        detections: {type: integer, description: 'detections the 3D segmentation kept'}
        matched: {type: integer, description: 'detections with an object of their class in reach'}
        hypotheses:
          type: array
          items: {$ref: '#/components/schemas/LocalizeHypothesis'}
        times_ms:
          type: object
          required: [segmentation, total]
          additionalProperties: false
          properties:
            segmentation: {type: number}
            total: {type: number}
    LocalizeHypothesis:
      type: object
      required: [pose, covariance, score, fitness_m, converged, matches]
      additionalProperties: false
      properties:
        pose: {$ref: '#/components/schemas/Transform'}
        covariance: {$ref: '#/components/schemas/Covariance6'}
        score: {type: number, minimum: 0, maximum: 1}
        fitness_m: {type: number, description: 'RMS distance of the aligned points to the cells'}
        converged: {type: boolean, description: 'the ICP refinement converged'}
        matches:
          type: array
          items: {$ref: '#/components/schemas/LocalizeMatch'}
    LocalizeMatch:
      type: object
      required: [instance, class, object, residual_m]
      additionalProperties: false
      properties:
        instance: {type: integer, description: 'the detection''s id in the frame''s mask'}
        class: {type: string}
        object: {type: integer, description: 'the map object''s id'}
        residual_m: {type: number}
    EventLocalized:
      type: object
      description: a localization ran (the "localized" event)
      required: [source, stamp, frame, planar, accepted, ambiguous, fused]
      additionalProperties: false
      properties:
        source:
          type: string
          enum: [localize, frame]
          description: POST .../localize, or a frame posted with "pose" "localize"
        stamp: {type: number, description: 'the frame''s stamp'}
        sequence: {type: integer, description: 'the frame fused at the pose, when one was'}
        frame: {type: string, description: 'whose pose: base_footprint or the sensor; empty when refused before any pose'}
        planar: {type: boolean}
        accepted: {type: boolean}
        ambiguous: {type: boolean}
        fused: {type: boolean, description: 'a frame was fused at best'}
        best:
          allOf:
            - {$ref: '#/components/schemas/LocalizeHypothesis'}
          description: the best hypothesis, absent when no pose was found
        refused: {type: string, description: 'why nothing was answered or fused'}
    PointAnswer:
      type: object
      required: [frame_id, point, key, occupied, classes, object]
      additionalProperties: false
      properties:
        frame_id: {type: string, enum: [map]}
        point: {$ref: '#/components/schemas/Vector3'}
        key:
          type: array
          description: the integer key of the cell holding the point
          items: {type: integer}
          minItems: 3
          maxItems: 3
        occupied: {type: boolean, description: 'whether the map has a cell there'}
        classes:
          type: array
          items:
            type: object
            required: [class, p]
            additionalProperties: false
            properties:
              class: {type: string}
              p: {type: number}
        object:
          description: the object the cell belongs to, or null
          nullable: true
          allOf:
            - {$ref: '#/components/schemas/Object'}
    EventFrame:
      type: object
      description: data of a "frame" event
      required: [sequence, stamp, robot_pose, T_map_sensor, detections, cells, objects]
      additionalProperties: false
      properties:
        sequence: {type: integer}
        stamp: {type: number}
        robot_pose:
          nullable: true
          allOf:
            - {$ref: '#/components/schemas/Transform'}
        T_map_sensor: {$ref: '#/components/schemas/Transform'}
        detections:
          type: array
          description: the kept detections, in the map frame
          items:
            type: object
            required: [class, score, centroid, box]
            additionalProperties: false
            properties:
              class: {type: string}
              score: {type: number}
              centroid: {$ref: '#/components/schemas/Vector3'}
              box: {$ref: '#/components/schemas/Box'}
        cells: {type: integer}
        objects: {type: integer}
    EventMap:
      type: object
      description: data of a "map" event; voxel_m, set and removed are absent when omitted
      required: [sequence]
      additionalProperties: false
      properties:
        sequence: {type: integer}
        omitted:
          type: boolean
          description: true when the cells were not listed (nobody listened); fetch the map
        voxel_m: {type: number}
        set:
          type: array
          description: '[kx, ky, kz, class name, p] of cells at or above fusion.min_probability'
          items: {type: array, minItems: 5, maxItems: 5}
        removed:
          type: array
          description: '[kx, ky, kz] of cells gone or below fusion.min_probability'
          items: {type: array, items: {type: integer}, minItems: 3, maxItems: 3}
    EventObjects:
      type: object
      description: data of an "objects" event
      required: [sequence, objects]
      additionalProperties: false
      properties:
        sequence: {type: integer}
        objects:
          type: array
          items: {$ref: '#/components/schemas/Object'}
    EventReset:
      type: object
      description: data of a "reset" event
      required: [reason, cells]
      additionalProperties: false
      properties:
        reason: {type: string}
        cells: {type: integer}
    EventResync:
      type: object
      description: data of a "resync" event
      required: [reason]
      additionalProperties: false
      properties:
        reason: {type: string}
    EventDeleted:
      type: object
      description: data of a "deleted" event
      required: [session]
      additionalProperties: false
      properties:
        session: {type: string, description: 'the session''s id'}
