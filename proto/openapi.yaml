openapi: 3.0.3
info:
  title: semmap
  version: 0.1.0
  description: >
    Semantic 3D mapping service. This version serves the 3D segmentation of single frames
    (paper section 3.1). Units: metres; frames: camera optical frame (x right, y down,
    z forward). Every error is an Error object with a 4xx or 5xx status.
servers:
  - url: http://127.0.0.1:8080
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
  schemas:
    Error:
      type: object
      required: [error]
      properties:
        error:
          type: object
          required: [code, message]
          properties:
            code: {type: string, example: invalid_argument}
            message: {type: string}
    Detection:
      type: object
      required: [id, class, score, colour, points, voxels]
      properties:
        id: {type: integer, description: instance id in the mask}
        class: {type: string}
        score: {type: number}
        colour: {type: string, example: "#ff0000"}
        points: {type: integer, description: number of kept points}
        voxels:
          type: array
          description: occupied voxels of edge voxel_m, as integer keys [x, y, z]
          items: {type: array, items: {type: integer}, minItems: 3, maxItems: 3}
        centroid: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
        box:
          type: object
          properties:
            min: {type: array, items: {type: number}}
            max: {type: array, items: {type: number}}
        dropped: {type: string, description: why nothing was kept, when nothing was}
    Segmentation:
      type: object
      required: [method, voxel_m, frame_id, detections]
      properties:
        method: {type: string}
        voxel_m: {type: number}
        frame_id: {type: string}
        support_plane:
          type: object
          properties:
            normal: {type: array, items: {type: number}}
            d: {type: number}
        detections: {type: array, items: {$ref: '#/components/schemas/Detection'}}
  responses:
    BadRequest:
      description: malformed input
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Unauthorized:
      description: missing or wrong bearer token (when the server has one)
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
security:
  - {}
  - bearer: []
paths:
  /healthz:
    get:
      summary: liveness
      security: []
      responses:
        '200':
          description: the server runs
          content:
            application/json:
              schema:
                type: object
                properties:
                  status: {type: string, example: ok}
  /v1/classes:
    get:
      summary: class names and their colours
      responses:
        '200':
          description: the registry
          content:
            application/json:
              schema:
                type: object
                properties:
                  classes:
                    type: array
                    items:
                      type: object
                      properties:
                        name: {type: string}
                        colour: {type: string}
        '401': {$ref: '#/components/responses/Unauthorized'}
  /v1/methods:
    get:
      summary: names of the 3D segmentation methods
      responses:
        '200':
          description: the methods
          content:
            application/json:
              schema:
                type: object
                properties:
                  methods: {type: array, items: {type: string}}
        '401': {$ref: '#/components/responses/Unauthorized'}
  /v1/segment:
    post:
      summary: segment one RGB-D frame's detections in 3D
      requestBody:
        required: true
        content:
          multipart/form-data:
            schema:
              type: object
              required: [depth, intrinsics]
              properties:
                depth: {type: string, format: binary, description: 16-bit PNG (with depth_scale) or 32-bit float TIFF in metres}
                colour: {type: string, format: binary, description: PNG or JPEG of the same size}
                intrinsics: {type: string, description: 'JSON {"width", "height", "fx", "fy", "cx", "cy"}'}
                mask: {type: string, format: binary, description: instance-id PNG, 8 or 16 bit}
                instances: {type: string, description: 'JSON [{"id", "class", "score"}] for mask'}
                rle_instances: {type: string, description: 'JSON [{"id", "class", "score", "rle": COCO RLE}], instead of mask'}
                options: {type: string, description: 'JSON {"method", "voxel_m", "depth_scale", "erosion_kernel_px", "floor": "ransac" or {"normal": [x, y, z], "d": d}}'}
      responses:
        '200':
          description: the detections in 3D
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Segmentation'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '413': {description: body larger than the server's limit}
        '415': {description: not multipart/form-data}
  /v1/demo/frames/{frame}/segmentation:
    get:
      summary: segment a frame of the built-in synthetic demo scene
      parameters:
        - {name: frame, in: path, required: true, schema: {type: integer, minimum: 0, maximum: 23}}
        - {name: method, in: query, required: false, schema: {type: string, default: expansion}}
      responses:
        '200':
          description: the demo frame's detections in 3D
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Segmentation'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {description: no such demo frame}
