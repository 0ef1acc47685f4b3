openapi: 3.1.0
info:
  title: scandet
  description: |
    Detection service for indoor 3-D laser scans: upload polar scans (.npz) and get their
    bearing-angle, depth, reflectance and mask images and their point clouds; detect chairs,
    monitors, desks and sofas in them with stored, versioned detectors. Detection runs in a
    worker pool (a local Dask cluster, or the one SCANDET_DASK_SCHEDULER names). At its first
    start the service trains the `default` detector on a simulated dataset (a few minutes;
    see GET /v1/jobs); detection requests get 503 with Retry-After until it is ready.

    Errors are JSON `{"detail": ...}`. A rejected scan upload (422) has
    `{"detail": {"field": "<npz key or 'file'>", "message": "<key>: <what is wrong>"}}`;
    a request parameter that fails validation (422) has FastAPI's list
    `{"detail": [{"loc", "msg", "type"}]}`; every other error has `{"detail": "<sentence>"}`.
  version: 0.1.0
paths:
  /v1/health/live:
    get:
      tags:
      - health
      summary: The process answers
      operationId: health-live
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HealthStatus'
  /v1/health/ready:
    get:
      tags:
      - health
      summary: The database is reachable and migrated, the blob store is writable
        and the worker pool has workers
      operationId: health-ready
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HealthStatus'
        '503':
          description: Not ready; detail says why.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
  /v1/scans:
    post:
      tags:
      - scans
      summary: Upload a scan
      description: 'Validates the whole archive before storing anything. The scan''s
        id is the SHA-256 of the bytes: 201 when they are new, 200 when the same bytes
        were stored before (same id, same body). Location names the scan.'
      operationId: scans-upload_scan
      responses:
        '201':
          description: Stored.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ScanPublic'
          headers:
            Location:
              schema:
                type: string
        '200':
          description: These bytes were already stored.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ScanPublic'
        '400':
          description: Malformed multipart body.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '413':
          description: Body over the upload limit.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '415':
          description: Neither octet-stream nor multipart.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Not a valid scan; nothing stored.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ScanRejected'
      requestBody:
        required: true
        description: The scan archive (.npz with range, theta, phi and optional reflectance,
          c, epsilon, min_range, max_range). As the raw body or as the 'file' part
          of a form. The body's size is limited while it streams (413).
        content:
          application/octet-stream:
            schema:
              type: string
              format: binary
          multipart/form-data:
            schema:
              type: object
              required:
              - file
              properties:
                file:
                  type: string
                  format: binary
    get:
      tags:
      - scans
      summary: List stored scans, oldest first
      operationId: scans-list_scans
      parameters:
      - name: limit
        in: query
        required: false
        schema:
          type: integer
          maximum: 1000
          minimum: 1
          description: Page size.
          default: 100
          title: Limit
        description: Page size.
      - name: offset
        in: query
        required: false
        schema:
          type: integer
          minimum: 0
          description: Scans to skip.
          default: 0
          title: Offset
        description: Scans to skip.
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ScansPublic'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /v1/scans/{scan_id}:
    get:
      tags:
      - scans
      summary: A scan's metadata
      operationId: scans-get_scan
      parameters:
      - name: scan_id
        in: path
        required: true
        schema:
          type: string
          pattern: ^[0-9a-fA-F]{64}$
          description: 'Scan id: the SHA-256 of the uploaded bytes, 64 hex characters.'
          title: Scan Id
        description: 'Scan id: the SHA-256 of the uploaded bytes, 64 hex characters.'
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ScanPublic'
        '404':
          description: No scan with this id.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /v1/scans/{scan_id}/images/{kind}.png:
    get:
      tags:
      - scans
      summary: One image of a scan as PNG
      description: 'Shape (n_beam, n_rot): row 0 at the highest beam angle, columns
        in file order. ba: bearing angle, [0, pi] rad to 8-bit [0, 255]. depth: 16-bit
        millimetres (0 = no data) or, with bits=8, 8-bit min-max for viewing. reflectance:
        8-bit, percentile-clipped (404 when the scan has none). mask: 255 where there
        is a return. X-Hole-Fill-Passes (depth, ba) counts the hole-filling passes.'
      operationId: scans-get_scan_image
      parameters:
      - name: scan_id
        in: path
        required: true
        schema:
          type: string
          pattern: ^[0-9a-fA-F]{64}$
          description: 'Scan id: the SHA-256 of the uploaded bytes, 64 hex characters.'
          title: Scan Id
        description: 'Scan id: the SHA-256 of the uploaded bytes, 64 hex characters.'
      - name: kind
        in: path
        required: true
        schema:
          $ref: '#/components/schemas/ImageKind'
      - name: direction
        in: query
        required: false
        schema:
          $ref: '#/components/schemas/Direction'
          description: Neighbour defining the bearing angle (ba only).
          default: vertical
        description: Neighbour defining the bearing angle (ba only).
      - name: fill
        in: query
        required: false
        schema:
          type: boolean
          description: Hole-fill the depth; ba is then computed on it.
          default: true
          title: Fill
        description: Hole-fill the depth; ba is then computed on it.
      - name: bits
        in: query
        required: false
        schema:
          $ref: '#/components/schemas/DepthBits'
          description: Bit depth (depth only).
          default: 16
        description: Bit depth (depth only).
      responses:
        '200':
          description: The PNG.
          content:
            image/png:
              schema:
                type: string
                format: binary
          headers:
            X-Hole-Fill-Passes:
              description: Median-filter passes that filled the depth (depth, ba).
              schema:
                type: integer
        '404':
          description: No such scan, or no reflectance.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /v1/scans/{scan_id}/points.ply:
    get:
      tags:
      - scans
      summary: The scan's valid returns as a binary PLY point cloud (metres)
      operationId: scans-get_scan_points
      parameters:
      - name: scan_id
        in: path
        required: true
        schema:
          type: string
          pattern: ^[0-9a-fA-F]{64}$
          description: 'Scan id: the SHA-256 of the uploaded bytes, 64 hex characters.'
          title: Scan Id
        description: 'Scan id: the SHA-256 of the uploaded bytes, 64 hex characters.'
      responses:
        '200':
          description: The PLY.
          content:
            application/x-ply:
              schema:
                type: string
                format: binary
        '404':
          description: No scan with this id.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /v1/scans/{scan_id}/detections:
    post:
      tags:
      - detections
      summary: Detect objects in a stored scan
      description: Runs the detector on the scan in the worker pool (both stages and
        the object's points, mask and 3-D box for each detection) and stores the result.
      operationId: detections-detect_in_scan
      parameters:
      - name: scan_id
        in: path
        required: true
        schema:
          type: string
          pattern: ^[0-9a-fA-F]{64}$
          description: 'Scan id: the SHA-256 of the uploaded bytes, 64 hex characters.'
          title: Scan Id
        description: 'Scan id: the SHA-256 of the uploaded bytes, 64 hex characters.'
      - name: detector
        in: query
        required: false
        schema:
          type: string
          pattern: ^[a-z0-9][a-z0-9._-]{0,63}(:([1-9][0-9]{0,8}|[a-z][a-z0-9._-]{0,63}))?$
          description: 'The detector to run: NAME (its highest version), NAME:VERSION
            or NAME:ALIAS.'
          default: default
          title: Detector
        description: 'The detector to run: NAME (its highest version), NAME:VERSION
          or NAME:ALIAS.'
      - name: threshold
        in: query
        required: false
        schema:
          anyOf:
          - type: number
            maximum: 3.4028234663852886e+38
            minimum: -3.4028234663852886e+38
          - type: 'null'
          description: Peak threshold on the voting score instead of the detector's
            (a finite number).
          title: Threshold
        description: Peak threshold on the voting score instead of the detector's
          (a finite number).
      - name: reclassify
        in: query
        required: false
        schema:
          type: boolean
          description: Run the second stage, where the detector has one.
          default: true
          title: Reclassify
        description: Run the second stage, where the detector has one.
      - name: calibrated
        in: query
        required: false
        schema:
          type: boolean
          description: Rank by calibrated log-odds, where the detector is calibrated;
            false ranks by the voting score.
          default: true
          title: Calibrated
        description: Rank by calibrated log-odds, where the detector is calibrated;
          false ranks by the voting score.
      - name: skip_gate
        in: query
        required: false
        schema:
          anyOf:
          - type: array
            items:
              enum:
              - range
              - height
              type: string
          - type: 'null'
          description: A gate of the detector not to apply (repeatable).
          title: Skip Gate
        description: A gate of the detector not to apply (repeatable).
      - name: keep_rejected
        in: query
        required: false
        schema:
          type: boolean
          description: Keep the boxes the second stage rejects (stage rejected), scored
            below every kept box.
          default: false
          title: Keep Rejected
        description: Keep the boxes the second stage rejects (stage rejected), scored
          below every kept box.
      - name: max_detections
        in: query
        required: false
        schema:
          anyOf:
          - type: integer
            minimum: 1
          - type: 'null'
          description: Pass at most this many of the voting stage's best boxes on,
            instead of the detector's max_detections.
          title: Max Detections
        description: Pass at most this many of the voting stage's best boxes on, instead
          of the detector's max_detections.
      responses:
        '201':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/DetectionPublic'
        '404':
          description: No such scan or detector.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '500':
          description: A stored file no longer reads.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '503':
          description: The default detector is still being trained (Retry-After),
            its training failed, or the worker running the task died.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '504':
          description: Detection outran SCANDET_DETECT_TIMEOUT_S.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
    get:
      tags:
      - detections
      summary: The detection results stored for a scan, oldest first
      operationId: detections-list_detections
      parameters:
      - name: scan_id
        in: path
        required: true
        schema:
          type: string
          pattern: ^[0-9a-fA-F]{64}$
          description: 'Scan id: the SHA-256 of the uploaded bytes, 64 hex characters.'
          title: Scan Id
        description: 'Scan id: the SHA-256 of the uploaded bytes, 64 hex characters.'
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/DetectionsPublic'
        '404':
          description: No scan with this id.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /v1/detect:
    post:
      tags:
      - detections
      summary: Upload a scan and detect objects in it
      description: Stores the scan (as POST /v1/scans does, same id for the same bytes),
        then detects as POST /v1/scans/{scan_id}/detections does. The scan stays stored
        whatever happens to its detection.
      operationId: detections-upload_and_detect
      parameters:
      - name: detector
        in: query
        required: false
        schema:
          type: string
          pattern: ^[a-z0-9][a-z0-9._-]{0,63}(:([1-9][0-9]{0,8}|[a-z][a-z0-9._-]{0,63}))?$
          description: 'The detector to run: NAME (its highest version), NAME:VERSION
            or NAME:ALIAS.'
          default: default
          title: Detector
        description: 'The detector to run: NAME (its highest version), NAME:VERSION
          or NAME:ALIAS.'
      - name: threshold
        in: query
        required: false
        schema:
          anyOf:
          - type: number
            maximum: 3.4028234663852886e+38
            minimum: -3.4028234663852886e+38
          - type: 'null'
          description: Peak threshold on the voting score instead of the detector's
            (a finite number).
          title: Threshold
        description: Peak threshold on the voting score instead of the detector's
          (a finite number).
      - name: reclassify
        in: query
        required: false
        schema:
          type: boolean
          description: Run the second stage, where the detector has one.
          default: true
          title: Reclassify
        description: Run the second stage, where the detector has one.
      - name: calibrated
        in: query
        required: false
        schema:
          type: boolean
          description: Rank by calibrated log-odds, where the detector is calibrated;
            false ranks by the voting score.
          default: true
          title: Calibrated
        description: Rank by calibrated log-odds, where the detector is calibrated;
          false ranks by the voting score.
      - name: skip_gate
        in: query
        required: false
        schema:
          anyOf:
          - type: array
            items:
              enum:
              - range
              - height
              type: string
          - type: 'null'
          description: A gate of the detector not to apply (repeatable).
          title: Skip Gate
        description: A gate of the detector not to apply (repeatable).
      - name: keep_rejected
        in: query
        required: false
        schema:
          type: boolean
          description: Keep the boxes the second stage rejects (stage rejected), scored
            below every kept box.
          default: false
          title: Keep Rejected
        description: Keep the boxes the second stage rejects (stage rejected), scored
          below every kept box.
      - name: max_detections
        in: query
        required: false
        schema:
          anyOf:
          - type: integer
            minimum: 1
          - type: 'null'
          description: Pass at most this many of the voting stage's best boxes on,
            instead of the detector's max_detections.
          title: Max Detections
        description: Pass at most this many of the voting stage's best boxes on, instead
          of the detector's max_detections.
      responses:
        '201':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/DetectionPublic'
        '404':
          description: No such scan or detector.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '500':
          description: A stored file no longer reads.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '503':
          description: The default detector is still being trained (Retry-After),
            its training failed, or the worker running the task died.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '504':
          description: Detection outran SCANDET_DETECT_TIMEOUT_S.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '400':
          description: Malformed multipart body.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '413':
          description: Body over the upload limit.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '415':
          description: Neither octet-stream nor multipart.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Not a valid scan; nothing stored.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ScanRejected'
      requestBody:
        required: true
        description: The scan archive (.npz with range, theta, phi and optional reflectance,
          c, epsilon, min_range, max_range). As the raw body or as the 'file' part
          of a form. The body's size is limited while it streams (413).
        content:
          application/octet-stream:
            schema:
              type: string
              format: binary
          multipart/form-data:
            schema:
              type: object
              required:
              - file
              properties:
                file:
                  type: string
                  format: binary
  /v1/detectors:
    get:
      tags:
      - detectors
      summary: Every detector version, by name, then version
      operationId: detectors-list_detectors
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/DetectorsPublic'
  /v1/detectors/{name}/versions/{version}:
    get:
      tags:
      - detectors
      summary: One detector version
      operationId: detectors-get_detector
      parameters:
      - name: name
        in: path
        required: true
        schema:
          type: string
          pattern: ^[a-z0-9][a-z0-9._-]{0,63}$
          description: Detector name.
          title: Name
        description: Detector name.
      - name: version
        in: path
        required: true
        schema:
          type: integer
          minimum: 1
          description: Version, from 1.
          title: Version
        description: Version, from 1.
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/DetectorPublic'
        '404':
          description: No such version.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /v1/detectors/{name}/versions:
    post:
      tags:
      - detectors
      summary: Upload a detector or an RGB-D recognizer as the next version of NAME
      description: Loads the whole archive (format, SHA-256, every member) before
        registering it; versions are immutable. Location names the new version. A
        name holds one kind of model; 'default' holds laser detectors.
      operationId: detectors-upload_detector_version
      parameters:
      - name: name
        in: path
        required: true
        schema:
          type: string
          pattern: ^[a-z0-9][a-z0-9._-]{0,63}$
          description: Detector name.
          title: Name
        description: Detector name.
      responses:
        '201':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/DetectorPublic'
          headers:
            Location:
              schema:
                type: string
        '400':
          description: Malformed multipart body.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '413':
          description: Body over the upload limit.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '415':
          description: Neither octet-stream nor multipart.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '409':
          description: NAME holds models of the other kind.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Not a loadable detector or recognizer, or a recognizer named
            'default'; nothing stored.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
      requestBody:
        required: true
        description: The detector archive (MODEL.npz as `scandet train` writes it;
          the sidecar JSON is rebuilt from it). As the raw body or as the 'file' part
          of a form. The body's size is limited while it streams (413).
        content:
          application/octet-stream:
            schema:
              type: string
              format: binary
          multipart/form-data:
            schema:
              type: object
              required:
              - file
              properties:
                file:
                  type: string
                  format: binary
  /v1/detectors/{name}/aliases/{alias}:
    put:
      tags:
      - detectors
      summary: Point an alias at a version (201 new, 200 moved)
      description: Detection and evaluation requests may then name NAME:ALIAS.
      operationId: detectors-set_detector_alias
      parameters:
      - name: name
        in: path
        required: true
        schema:
          type: string
          pattern: ^[a-z0-9][a-z0-9._-]{0,63}$
          description: Detector name.
          title: Name
        description: Detector name.
      - name: alias
        in: path
        required: true
        schema:
          type: string
          pattern: ^[a-z][a-z0-9._-]{0,63}$
          description: Alias name.
          title: Alias
        description: Alias name.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/DetectorAliasUpdate'
      responses:
        '201':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/DetectorAliasPublic'
        '200':
          description: Moved.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/DetectorAliasPublic'
        '404':
          description: No such version.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /v1/detectors/{name}/aliases:
    get:
      tags:
      - detectors
      summary: The aliases of a detector, by alias
      operationId: detectors-list_detector_aliases
      parameters:
      - name: name
        in: path
        required: true
        schema:
          type: string
          pattern: ^[a-z0-9][a-z0-9._-]{0,63}$
          description: Detector name.
          title: Name
        description: Detector name.
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/DetectorAliasesPublic'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /v1/datasets/{name}:
    put:
      tags:
      - datasets
      summary: Create a dataset (201), or find the one of that name (200)
      description: 'An optional JSON body `{"n_views": V}` says how many views per
        class its annotations count (`view=K`, K in 0..V-1; default 12, DUT-3-D''s).'
      operationId: datasets-create_named_dataset
      parameters:
      - name: name
        in: path
        required: true
        schema:
          type: string
          pattern: ^[a-z0-9][a-z0-9._-]{0,63}$
          description: Dataset name.
          title: Name
        description: Dataset name.
      requestBody:
        content:
          application/json:
            schema:
              anyOf:
              - $ref: '#/components/schemas/DatasetCreate'
              - type: 'null'
              title: Body
      responses:
        '201':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/DatasetPublic'
        '200':
          description: It existed.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/DatasetPublic'
        '409':
          description: It exists with another n_views.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
    get:
      tags:
      - datasets
      summary: A dataset's counts
      operationId: datasets-get_named_dataset
      parameters:
      - name: name
        in: path
        required: true
        schema:
          type: string
          pattern: ^[a-z0-9][a-z0-9._-]{0,63}$
          description: Dataset name.
          title: Name
        description: Dataset name.
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/DatasetPublic'
        '404':
          description: No such dataset.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /v1/datasets:
    get:
      tags:
      - datasets
      summary: Every dataset, by name
      operationId: datasets-list_datasets
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/DatasetsPublic'
  /v1/datasets/{name}/items/{item}:
    put:
      tags:
      - datasets
      summary: Add an annotated scan to a dataset (201), or replace the item (200)
      description: The scan must be stored (POST /v1/scans); the annotation must be
        LabelMe of the scan's image size (n_beam rows, n_rot columns) with every box
        inside it. Labels no detector class names are kept and counted.
      operationId: datasets-put_dataset_item
      parameters:
      - name: name
        in: path
        required: true
        schema:
          type: string
          pattern: ^[a-z0-9][a-z0-9._-]{0,63}$
          description: Dataset name.
          title: Name
        description: Dataset name.
      - name: item
        in: path
        required: true
        schema:
          type: string
          pattern: ^[A-Za-z0-9][A-Za-z0-9._-]{0,127}$
          description: Item name (a file stem).
          title: Item
        description: Item name (a file stem).
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/DatasetItemCreate'
      responses:
        '201':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/DatasetItemPublic'
        '200':
          description: Replaced.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/DatasetItemPublic'
        '404':
          description: No such dataset.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Rejected; nothing stored.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
    get:
      tags:
      - datasets
      summary: One item, with its LabelMe annotation
      operationId: datasets-get_dataset_item
      parameters:
      - name: name
        in: path
        required: true
        schema:
          type: string
          pattern: ^[a-z0-9][a-z0-9._-]{0,63}$
          description: Dataset name.
          title: Name
        description: Dataset name.
      - name: item
        in: path
        required: true
        schema:
          type: string
          pattern: ^[A-Za-z0-9][A-Za-z0-9._-]{0,127}$
          description: Item name (a file stem).
          title: Item
        description: Item name (a file stem).
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/DatasetItemPublic'
        '404':
          description: No such dataset or item.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /v1/datasets/{name}/items:
    get:
      tags:
      - datasets
      summary: A dataset's items, by name
      operationId: datasets-list_dataset_items
      parameters:
      - name: name
        in: path
        required: true
        schema:
          type: string
          pattern: ^[a-z0-9][a-z0-9._-]{0,63}$
          description: Dataset name.
          title: Name
        description: Dataset name.
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/DatasetItemsPublic'
        '404':
          description: No such dataset.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /v1/datasets/{name}/trainings:
    post:
      tags:
      - datasets
      summary: Train the next version of a detector on the dataset (a job)
      description: Trains on the dataset's items not marked test (every item when
        none is), as `scandet train` does; the new version is registered when the
        job succeeds. Location names the job.
      operationId: datasets-train_on_dataset
      parameters:
      - name: name
        in: path
        required: true
        schema:
          type: string
          pattern: ^[a-z0-9][a-z0-9._-]{0,63}$
          description: Dataset name.
          title: Name
        description: Dataset name.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/TrainingCreate'
      responses:
        '202':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/JobPublic'
        '404':
          description: No such dataset.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Rejected; nothing stored.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '409':
          description: The detector name holds recognizers.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
  /v1/evaluations:
    get:
      tags:
      - evaluations
      summary: Every evaluation, newest first (without reports)
      operationId: evaluations-list_evaluations
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/EvaluationsPublic'
    post:
      tags:
      - evaluations
      summary: Evaluate a detector on a dataset (a job)
      description: 'As `scandet evaluate`: AP per class (and view) by the paper''s
        rule, on whole scans, the paper''s cropped objects, or those crops with the
        detector''s gates. The job''s result names the evaluation. Location names
        the job.'
      operationId: evaluations-evaluate_detector
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/EvaluationCreate'
        required: true
      responses:
        '202':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/JobPublic'
        '404':
          description: No such detector or dataset.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Empty dataset or split.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '503':
          description: The default detector is not ready.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
  /v1/evaluations/{evaluation_id}:
    get:
      tags:
      - evaluations
      summary: An evaluation with its report
      operationId: evaluations-get_evaluation
      parameters:
      - name: evaluation_id
        in: path
        required: true
        schema:
          type: integer
          minimum: 1
          description: Evaluation id.
          title: Evaluation Id
        description: Evaluation id.
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/EvaluationPublic'
        '404':
          description: No such evaluation.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /v1/evaluations/{evaluation_id}/plots/{plot}:
    get:
      tags:
      - evaluations
      summary: A PR plot of an evaluation (pr.png; pr_views.png for a multiview detector)
      operationId: evaluations-get_evaluation_plot
      parameters:
      - name: evaluation_id
        in: path
        required: true
        schema:
          type: integer
          minimum: 1
          description: Evaluation id.
          title: Evaluation Id
        description: Evaluation id.
      - name: plot
        in: path
        required: true
        schema:
          type: string
          pattern: ^[a-z_]+\.png$
          title: Plot
      responses:
        '200':
          description: The PNG.
          content:
            image/png:
              schema:
                type: string
                format: binary
        '404':
          description: No such evaluation.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /v1/jobs:
    get:
      tags:
      - jobs
      summary: List jobs, newest first
      operationId: jobs-list_jobs
      parameters:
      - name: limit
        in: query
        required: false
        schema:
          type: integer
          maximum: 1000
          minimum: 1
          description: Page size.
          default: 100
          title: Limit
        description: Page size.
      - name: offset
        in: query
        required: false
        schema:
          type: integer
          minimum: 0
          description: Jobs to skip.
          default: 0
          title: Offset
        description: Jobs to skip.
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/JobsPublic'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /v1/jobs/{job_id}:
    get:
      tags:
      - jobs
      summary: A job's status, result or error
      operationId: jobs-get_job
      parameters:
      - name: job_id
        in: path
        required: true
        schema:
          type: string
          pattern: ^[0-9a-f]{32}$
          description: Job id.
          title: Job Id
        description: Job id.
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/JobPublic'
        '404':
          description: No job with this id.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /v1/jobs/{job_id}/cancel:
    post:
      tags:
      - jobs
      summary: Cancel a running job
      description: 'The job ends failed, ''cancelled: a client cancelled it''; a task
        already running on a worker finishes there (Dask cannot stop it) and its result
        is dropped. Answers the job as it is after the cancel.'
      operationId: jobs-cancel_job
      parameters:
      - name: job_id
        in: path
        required: true
        schema:
          type: string
          pattern: ^[0-9a-f]{32}$
          description: Job id.
          title: Job Id
        description: Job id.
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/JobPublic'
        '404':
          description: No job with this id.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '409':
          description: The job has finished (or did first).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /v1/frames/segmentations:
    post:
      tags:
      - frames
      summary: Segment an RGB-D frame into object hypotheses
      description: 'Paper 001''s depth segmentation: the floor the pose implies is
        refitted and removed, the rest grouped by region growing on the floor plane;
        walls apart. Answered, not stored.'
      operationId: frames-segment_frame
      requestBody:
        description: The frame's files as the parts of a multipart form; the body's
          size is limited while it streams (413).
        content:
          multipart/form-data:
            schema:
              properties:
                color:
                  type: string
                  format: binary
                  description: Colour image, PNG or JPEG, the depth's size (needed
                    by recognizers that describe colour).
                depth:
                  type: string
                  format: binary
                  description: 'Depth along the optical axis: 16-bit PNG in millimetres
                    (0 = none), or a 2-D .npy of floats in metres.'
                intrinsics:
                  type: string
                  format: binary
                  description: JSON {"fx", "fy", "cx", "cy", "width", "height"} (pixels).
                pose:
                  type: string
                  format: binary
                  description: 'JSON {"height_m", "pitch_deg", "roll_deg"}: the camera
                    over the floor (pitch negative looking down). The segmentation
                    removes the floor it implies.'
              type: object
              required:
              - depth
              - intrinsics
              - pose
        required: true
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/FrameSegmentation'
        '400':
          description: Malformed multipart body.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '413':
          description: Body over the upload limit.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '415':
          description: Not multipart/form-data.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: A part is missing or does not decode, the parts do not fit
            together, or the frame is over SCANDET_MAX_FRAME_PIXELS; nothing stored.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '503':
          description: The worker running the task died.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '504':
          description: The task outran SCANDET_DETECT_TIMEOUT_S.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
  /v1/frames:
    post:
      tags:
      - frames
      summary: Upload an RGB-D frame
      description: Decodes and checks the whole frame before storing its parts; the
        same files give the same id (201 new, 200 stored before). Location names the
        frame.
      operationId: frames-upload_frame
      requestBody:
        description: The frame's files as the parts of a multipart form; the body's
          size is limited while it streams (413).
        content:
          multipart/form-data:
            schema:
              properties:
                color:
                  type: string
                  format: binary
                  description: Colour image, PNG or JPEG, the depth's size (needed
                    by recognizers that describe colour).
                depth:
                  type: string
                  format: binary
                  description: 'Depth along the optical axis: 16-bit PNG in millimetres
                    (0 = none), or a 2-D .npy of floats in metres.'
                intrinsics:
                  type: string
                  format: binary
                  description: JSON {"fx", "fy", "cx", "cy", "width", "height"} (pixels).
                pose:
                  type: string
                  format: binary
                  description: 'JSON {"height_m", "pitch_deg", "roll_deg"}: the camera
                    over the floor (pitch negative looking down). The segmentation
                    removes the floor it implies.'
              type: object
              required:
              - depth
              - intrinsics
              - pose
        required: true
      responses:
        '201':
          description: Successful Response
          headers:
            Location:
              schema:
                type: string
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/FramePublic'
        '200':
          description: The frame was stored before.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/FramePublic'
        '400':
          description: Malformed multipart body.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '413':
          description: Body over the upload limit.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '415':
          description: Not multipart/form-data.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: A part is missing or does not decode, the parts do not fit
            together, or the frame is over SCANDET_MAX_FRAME_PIXELS; nothing stored.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
  /v1/frames/recognitions:
    post:
      tags:
      - frames
      summary: Upload an RGB-D frame and recognise the objects in it
      description: Stores the frame (as POST /v1/frames does), then recognises as
        POST /v1/frames/{frame_id}/recognitions does. Segments as /v1/frames/segmentations,
        then describes each hypothesis (SIFT and hue bags of words, surflet histogram,
        as the recognizer was trained) and classifies it with the recognizer's perceptron;
        below its rejection threshold a hypothesis gets no label. The result is stored
        with the frame.
      operationId: frames-upload_and_recognize
      parameters:
      - name: recognizer
        in: query
        required: true
        schema:
          type: string
          pattern: ^[a-z0-9][a-z0-9._-]{0,63}(:([1-9][0-9]{0,8}|[a-z][a-z0-9._-]{0,63}))?$
          description: 'The recognizer: NAME (its highest version), NAME:VERSION or
            NAME:ALIAS, uploaded to /v1/detectors/{name}/versions.'
          title: Recognizer
        description: 'The recognizer: NAME (its highest version), NAME:VERSION or
          NAME:ALIAS, uploaded to /v1/detectors/{name}/versions.'
      - name: threshold
        in: query
        required: false
        schema:
          anyOf:
          - type: number
            maximum: 1.0
            minimum: 0.0
          - type: 'null'
          description: Rejection threshold instead of the recognizer's.
          title: Threshold
        description: Rejection threshold instead of the recognizer's.
      responses:
        '201':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/RecognitionPublic'
        '400':
          description: Malformed multipart body.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '413':
          description: Body over the upload limit.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '415':
          description: Not multipart/form-data.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: The frame does not decode or fit (nothing stored), or the model
            named is not a recognizer, or it describes colour and the frame has none.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '503':
          description: The worker running the task died.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '504':
          description: The task outran SCANDET_DETECT_TIMEOUT_S.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '404':
          description: No such frame or recognizer.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '500':
          description: A stored frame or recognizer no longer reads.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
      requestBody:
        required: true
        description: The frame's files as the parts of a multipart form; the body's
          size is limited while it streams (413).
        content:
          multipart/form-data:
            schema:
              type: object
              required:
              - depth
              - intrinsics
              - pose
              properties:
                color:
                  type: string
                  format: binary
                  description: Colour image, PNG or JPEG, the depth's size (needed
                    by recognizers that describe colour).
                depth:
                  type: string
                  format: binary
                  description: 'Depth along the optical axis: 16-bit PNG in millimetres
                    (0 = none), or a 2-D .npy of floats in metres.'
                intrinsics:
                  type: string
                  format: binary
                  description: JSON {"fx", "fy", "cx", "cy", "width", "height"} (pixels).
                pose:
                  type: string
                  format: binary
                  description: 'JSON {"height_m", "pitch_deg", "roll_deg"}: the camera
                    over the floor (pitch negative looking down). The segmentation
                    removes the floor it implies.'
  /v1/frames/{frame_id}:
    get:
      tags:
      - frames
      summary: A stored frame
      operationId: frames-get_frame
      parameters:
      - name: frame_id
        in: path
        required: true
        schema:
          type: string
          pattern: ^[0-9a-fA-F]{64}$
          description: 'Frame id: the SHA-256 over its parts, 64 hex characters.'
          title: Frame Id
        description: 'Frame id: the SHA-256 over its parts, 64 hex characters.'
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/FramePublic'
        '404':
          description: No frame with this id.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
  /v1/frames/{frame_id}/recognitions:
    post:
      tags:
      - frames
      summary: Recognise the objects in a stored frame
      description: Segments as /v1/frames/segmentations, then describes each hypothesis
        (SIFT and hue bags of words, surflet histogram, as the recognizer was trained)
        and classifies it with the recognizer's perceptron; below its rejection threshold
        a hypothesis gets no label. The result is stored with the frame.
      operationId: frames-recognize_in_frame
      parameters:
      - name: frame_id
        in: path
        required: true
        schema:
          type: string
          pattern: ^[0-9a-fA-F]{64}$
          description: 'Frame id: the SHA-256 over its parts, 64 hex characters.'
          title: Frame Id
        description: 'Frame id: the SHA-256 over its parts, 64 hex characters.'
      - name: recognizer
        in: query
        required: true
        schema:
          type: string
          pattern: ^[a-z0-9][a-z0-9._-]{0,63}(:([1-9][0-9]{0,8}|[a-z][a-z0-9._-]{0,63}))?$
          description: 'The recognizer: NAME (its highest version), NAME:VERSION or
            NAME:ALIAS, uploaded to /v1/detectors/{name}/versions.'
          title: Recognizer
        description: 'The recognizer: NAME (its highest version), NAME:VERSION or
          NAME:ALIAS, uploaded to /v1/detectors/{name}/versions.'
      - name: threshold
        in: query
        required: false
        schema:
          anyOf:
          - type: number
            maximum: 1.0
            minimum: 0.0
          - type: 'null'
          description: Rejection threshold instead of the recognizer's.
          title: Threshold
        description: Rejection threshold instead of the recognizer's.
      responses:
        '201':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/RecognitionPublic'
        '503':
          description: The worker running the task died.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '504':
          description: The task outran SCANDET_DETECT_TIMEOUT_S.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '404':
          description: No such frame or recognizer.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: The model named is not a recognizer, or it describes colour
            and the frame has none.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '500':
          description: A stored frame or recognizer no longer reads.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
    get:
      tags:
      - frames
      summary: The recognitions stored for a frame, oldest first
      operationId: frames-list_recognitions
      parameters:
      - name: frame_id
        in: path
        required: true
        schema:
          type: string
          pattern: ^[0-9a-fA-F]{64}$
          description: 'Frame id: the SHA-256 over its parts, 64 hex characters.'
          title: Frame Id
        description: 'Frame id: the SHA-256 over its parts, 64 hex characters.'
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/RecognitionsPublic'
        '404':
          description: No frame with this id.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorMessage'
        '422':
          description: Validation Error
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HTTPValidationError'
components:
  schemas:
    AngleSpan:
      properties:
        min_deg:
          type: number
          title: Min Deg
        max_deg:
          type: number
          title: Max Deg
        step_deg:
          type: number
          title: Step Deg
          description: Median step between neighbouring angles, degrees.
      type: object
      required:
      - min_deg
      - max_deg
      - step_deg
      title: AngleSpan
      description: Extent of one scan axis, degrees.
    Box3D:
      properties:
        center:
          items:
            type: number
          type: array
          title: Center
          description: x, y, z of the centre, metres.
        extent:
          items:
            type: number
          type: array
          title: Extent
          description: Sizes along the box's own x, y, z, metres.
        yaw:
          type: number
          title: Yaw
          description: Rotation about the vertical axis, radians.
      type: object
      required:
      - center
      - extent
      - yaw
      title: Box3D
      description: 'An oriented 3-D box in the sensor frame: centre and extent (metres),
        yaw (rad).'
    DatasetCreate:
      properties:
        n_views:
          type: integer
          maximum: 360.0
          minimum: 1.0
          title: N Views
          description: Views per class the annotations count (view=K, K in 0..n_views-1).
          default: 12
      type: object
      title: DatasetCreate
    DatasetItemCreate:
      properties:
        scan_id:
          type: string
          pattern: ^[0-9a-f]{64}$
          title: Scan Id
          description: Id of a stored scan.
        annotation:
          additionalProperties: true
          type: object
          title: Annotation
          description: 'LabelMe 5 JSON: imageHeight = n_beam, imageWidth = n_rot,
            shapes[] with label, points, shape_type rectangle or polygon, description
            (''view=K'').'
        split:
          anyOf:
          - type: string
            enum:
            - train
            - test
          - type: 'null'
          title: Split
          description: The split the item belongs to, if any.
      type: object
      required:
      - scan_id
      - annotation
      title: DatasetItemCreate
      description: 'An annotated scan: a stored scan''s id and its LabelMe document.'
    DatasetItemPublic:
      properties:
        name:
          type: string
          title: Name
        scan_id:
          type: string
          title: Scan Id
        split:
          anyOf:
          - type: string
          - type: 'null'
          title: Split
        labels:
          additionalProperties:
            type: integer
          type: object
          title: Labels
          description: Shapes per label.
        created_at:
          type: string
          format: date-time
          title: Created At
        annotation:
          anyOf:
          - additionalProperties: true
            type: object
          - type: 'null'
          title: Annotation
      type: object
      required:
      - name
      - scan_id
      - split
      - labels
      - created_at
      title: DatasetItemPublic
      description: A dataset item; ``annotation`` only when one item is asked for.
    DatasetItemsPublic:
      properties:
        data:
          items:
            $ref: '#/components/schemas/DatasetItemPublic'
          type: array
          title: Data
        count:
          type: integer
          title: Count
      type: object
      required:
      - data
      - count
      title: DatasetItemsPublic
    DatasetPublic:
      properties:
        name:
          type: string
          title: Name
        n_views:
          type: integer
          title: N Views
          description: Views per class its annotations count.
        created_at:
          type: string
          format: date-time
          title: Created At
        items:
          type: integer
          title: Items
        splits:
          additionalProperties:
            type: integer
          type: object
          title: Splits
          description: Items per split; 'none' for unmarked ones.
        labels:
          additionalProperties:
            type: integer
          type: object
          title: Labels
          description: Shapes per label, over all items.
      type: object
      required:
      - name
      - n_views
      - created_at
      - items
      - splits
      - labels
      title: DatasetPublic
      description: A dataset and what it holds.
    DatasetsPublic:
      properties:
        data:
          items:
            $ref: '#/components/schemas/DatasetPublic'
          type: array
          title: Data
        count:
          type: integer
          title: Count
      type: object
      required:
      - data
      - count
      title: DatasetsPublic
    DepthBits:
      type: integer
      enum:
      - 8
      - 16
      title: DepthBits
      description: Bit depth of the depth PNG.
    DetectedObject:
      properties:
        label:
          type: string
          title: Label
          description: Class name (chair, monitor, desk, sofa, ...).
        view:
          anyOf:
          - type: integer
          - type: 'null'
          title: View
          description: View group of a multiview detector, else null.
        score:
          type: number
          title: Score
          description: What detections are ranked by (calibrated or voting).
        vote_score:
          type: number
          title: Vote Score
          description: The Hough voting score F(x, c).
        box:
          items:
            type: number
          type: array
          title: Box
          description: '[x0, y0, x1, y1] in full-image pixels (x = column).'
        stage:
          type: string
          enum:
          - vote
          - reclassified
          - rejected
          title: Stage
          description: 'vote: kept by the voting stage; reclassified: accepted by
            the second stage; rejected: rejected by it and kept (keep_rejected), scored
            below every kept box.'
        low_confidence:
          type: boolean
          title: Low Confidence
          description: Inside the band sent to the reclassifier.
        points:
          type: integer
          title: Points
          description: 3-D points segmented as the object.
        mask:
          $ref: '#/components/schemas/RLEMask'
        centroid:
          anyOf:
          - items:
              type: number
            type: array
          - type: 'null'
          title: Centroid
          description: Mean of the object's points, metres.
        box3d:
          anyOf:
          - $ref: '#/components/schemas/Box3D'
          - type: 'null'
      type: object
      required:
      - label
      - view
      - score
      - vote_score
      - box
      - stage
      - low_confidence
      - points
      - mask
      - centroid
      - box3d
      title: DetectedObject
      description: 'One detection: DESIGN.md''s detection item.'
    DetectionPublic:
      properties:
        id:
          type: integer
          title: Id
        scan_id:
          type: string
          title: Scan Id
        detector:
          type: string
          title: Detector
          description: NAME:VERSION of the detector that ran.
        created_at:
          type: string
          format: date-time
          title: Created At
        image_size:
          items:
            type: integer
          type: array
          title: Image Size
          description: '[width, height] of the scan''s images, pixels.'
        detections:
          items:
            $ref: '#/components/schemas/DetectedObject'
          type: array
          title: Detections
        settings:
          anyOf:
          - $ref: '#/components/schemas/DetectionRunSettings'
          - type: 'null'
          description: What it ran with; null for results stored by earlier versions
            of the service.
        timings_ms:
          additionalProperties:
            type: number
          type: object
          title: Timings Ms
          description: image, detect and segment times, ms.
      type: object
      required:
      - id
      - scan_id
      - detector
      - created_at
      - image_size
      - detections
      - timings_ms
      title: DetectionPublic
      description: A stored detection result of one detector version on one scan.
    DetectionRunSettings:
      properties:
        threshold:
          type: number
          title: Threshold
          description: Peak threshold on the voting score.
        max_detections:
          anyOf:
          - type: integer
          - type: 'null'
          title: Max Detections
          description: 'At most this many detections (the voting stage''s best); null:
            no cap, as in results stored before the field existed.'
        score_sigma:
          anyOf:
          - type: number
          - type: 'null'
          title: Score Sigma
          description: 'The Gaussian (px at the normalised scale) that smoothed the
            score maps before their peaks were taken, the detector''s (0: none); null
            in results stored before the field existed.'
        mirror_average:
          anyOf:
          - type: boolean
          - type: 'null'
          title: Mirror Average
          description: Whether each score map was the mean of the image's and its
            mirror image's, the detector's; null in results stored before the field
            existed.
        gates:
          items:
            type: string
          type: array
          title: Gates
          description: The gates applied (range, height).
        reclassify:
          type: boolean
          title: Reclassify
          description: Whether the second stage ran.
        calibrated:
          type: boolean
          title: Calibrated
          description: Whether scores are calibrated log-odds.
        keep_rejected:
          type: boolean
          title: Keep Rejected
          description: Whether the boxes the second stage rejected were kept, ranked
            last (false in results stored before the field existed).
          default: false
      type: object
      required:
      - threshold
      - gates
      - reclassify
      - calibrated
      title: DetectionRunSettings
      description: 'What a detection ran with: the detector''s defaults and the request''s
        options.'
    DetectionsPublic:
      properties:
        data:
          items:
            $ref: '#/components/schemas/DetectionPublic'
          type: array
          title: Data
        count:
          type: integer
          title: Count
      type: object
      required:
      - data
      - count
      title: DetectionsPublic
      description: The detection results stored for a scan, oldest first.
    DetectorAliasPublic:
      properties:
        name:
          type: string
          title: Name
        alias:
          type: string
          title: Alias
        version:
          type: integer
          title: Version
        updated_at:
          type: string
          format: date-time
          title: Updated At
      type: object
      required:
      - name
      - alias
      - version
      - updated_at
      title: DetectorAliasPublic
      description: '``NAME:ALIAS`` and the version it points to.'
    DetectorAliasUpdate:
      properties:
        version:
          type: integer
          minimum: 1.0
          title: Version
          description: The version the alias points to.
      type: object
      required:
      - version
      title: DetectorAliasUpdate
    DetectorAliasesPublic:
      properties:
        data:
          items:
            $ref: '#/components/schemas/DetectorAliasPublic'
          type: array
          title: Data
        count:
          type: integer
          title: Count
      type: object
      required:
      - data
      - count
      title: DetectorAliasesPublic
    DetectorPublic:
      properties:
        name:
          type: string
          title: Name
        version:
          type: integer
          title: Version
        kind:
          type: string
          title: Kind
          description: '''detector'' (laser scans, /v1/detect) or ''recognizer'' (RGB-D
            frames, /v1/frames/recognitions).'
        reference:
          type: string
          title: Reference
          description: NAME:VERSION, as detection requests name it.
        npz_sha256:
          type: string
          title: Npz Sha256
          description: SHA-256 of the detector archive.
        created_at:
          type: string
          format: date-time
          title: Created At
        job_id:
          anyOf:
          - type: string
          - type: 'null'
          title: Job Id
          description: The job that trained it, if the service did.
        classes:
          items:
            type: string
          type: array
          title: Classes
        n_views:
          anyOf:
          - type: integer
          - type: 'null'
          title: N Views
          description: Views per class of a multiview detector.
        image_kind:
          type: string
          title: Image Kind
          description: 'The image it works on: bearing_angle, depth, bearing_angle+depth
            (two channels) or bearing_angle+depth+height (three, the height for metric
            probes) scan images, rgbd frames.'
        two_stage:
          type: boolean
          title: Two Stage
          description: Whether it reclassifies low-confidence boxes.
        calibrated:
          type: boolean
          title: Calibrated
          description: Whether its scores are calibrated log-odds.
        metadata:
          additionalProperties: true
          type: object
          title: Metadata
          description: The whole sidecar JSON of the archive.
      type: object
      required:
      - name
      - version
      - kind
      - reference
      - npz_sha256
      - created_at
      - job_id
      - classes
      - n_views
      - image_kind
      - two_stage
      - calibrated
      - metadata
      title: DetectorPublic
      description: A detector version.
    DetectorsPublic:
      properties:
        data:
          items:
            $ref: '#/components/schemas/DetectorPublic'
          type: array
          title: Data
        count:
          type: integer
          title: Count
      type: object
      required:
      - data
      - count
      title: DetectorsPublic
      description: Every detector version, by name, then version.
    Direction:
      type: string
      enum:
      - vertical
      - horizontal
      - diagonal
      - antidiagonal
      title: Direction
      description: Which neighbour Q of each pixel defines the segment, in image layout.
    ErrorMessage:
      properties:
        detail:
          type: string
          title: Detail
      type: object
      required:
      - detail
      title: ErrorMessage
      description: 'Every error but a rejected scan: `{"detail": "<what went wrong>"}`.'
    EvaluationCreate:
      properties:
        detector:
          type: string
          pattern: ^[a-z0-9][a-z0-9._-]{0,63}(:([1-9][0-9]{0,8}|[a-z][a-z0-9._-]{0,63}))?$
          title: Detector
          description: NAME, NAME:VERSION or NAME:ALIAS.
        dataset:
          type: string
          title: Dataset
        split:
          anyOf:
          - type: string
            enum:
            - train
            - test
          - type: 'null'
          title: Split
          description: 'Default: test when the dataset marks one, else all items.'
        protocol:
          type: string
          enum:
          - full
          - cropped
          - cropped_gated
          title: Protocol
          description: Whole scans; the paper's cropped and scaled objects; or those
            crops with the detector's range and height gates applied in the scan.
          default: full
        threshold:
          anyOf:
          - type: number
            maximum: 3.4028234663852886e+38
            minimum: -3.4028234663852886e+38
          - type: 'null'
          title: Threshold
          description: 'Peak threshold on the voting score (a finite number): instead
            of the detector''s (full), instead of none (cropped protocols, where every
            peak counts).'
        reclassify:
          type: boolean
          title: Reclassify
          description: Run the second stage, if any.
          default: true
        calibrated:
          type: boolean
          title: Calibrated
          description: Rank a calibrated detector's detections by log-odds (full;
            the cropped protocols never calibrate).
          default: true
        skip_gates:
          items:
            type: string
            enum:
            - range
            - height
          type: array
          title: Skip Gates
          description: Gates of the detector not to apply (full, cropped_gated).
        keep_rejected:
          type: boolean
          title: Keep Rejected
          description: Keep the boxes the second stage rejects, scored below every
            kept box (needs a threshold for the cropped protocols, which otherwise
            score every peak).
          default: false
        max_detections:
          anyOf:
          - type: integer
            minimum: 1.0
          - type: 'null'
          title: Max Detections
          description: 'Pass at most this many of the voting stage''s best boxes on:
            instead of the detector''s (full), instead of all (cropped protocols).'
      type: object
      required:
      - detector
      - dataset
      title: EvaluationCreate
      description: Evaluate a detector on a dataset's split, by the paper's matching
        rule.
    EvaluationPublic:
      properties:
        id:
          type: integer
          title: Id
        detector:
          type: string
          title: Detector
        dataset:
          type: string
          title: Dataset
        split:
          type: string
          title: Split
        protocol:
          type: string
          title: Protocol
        map:
          type: number
          title: Map
          description: Mean average precision over the classes.
        plots:
          items:
            type: string
          type: array
          title: Plots
          description: PNG names, under .../plots/NAME.
        job_id:
          type: string
          title: Job Id
        created_at:
          type: string
          format: date-time
          title: Created At
        report:
          anyOf:
          - additionalProperties: true
            type: object
          - type: 'null'
          title: Report
      type: object
      required:
      - id
      - detector
      - dataset
      - split
      - protocol
      - map
      - plots
      - job_id
      - created_at
      title: EvaluationPublic
      description: A stored evaluation; ``report`` only when one evaluation is asked
        for.
    EvaluationsPublic:
      properties:
        data:
          items:
            $ref: '#/components/schemas/EvaluationPublic'
          type: array
          title: Data
        count:
          type: integer
          title: Count
      type: object
      required:
      - data
      - count
      title: EvaluationsPublic
    FieldProblem:
      properties:
        field:
          type: string
          title: Field
          description: The offending .npz key (range, theta, phi, reflectance, c,
            epsilon, min_range, max_range) or 'file' for the upload as a whole.
        message:
          type: string
          title: Message
          description: What is wrong, starting with the field name.
      type: object
      required:
      - field
      - message
      title: FieldProblem
    FrameHypothesis:
      properties:
        mask:
          additionalProperties:
            items:
              type: integer
            type: array
          type: object
          title: Mask
          description: 'COCO uncompressed RLE over the image: {size: [H, W], counts}.'
        box3d:
          additionalProperties: true
          type: object
          title: Box3D
          description: 'Gravity-aligned box in the floor frame (x right, y forward,
            z up; metres): {center, extent, yaw}.'
        n_points:
          type: integer
          title: N Points
      type: object
      required:
      - mask
      - box3d
      - n_points
      title: FrameHypothesis
      description: An object hypothesis of the depth segmentation (paper 001, Sec.
        2.1).
    FramePublic:
      properties:
        id:
          type: string
          title: Id
          description: 'SHA-256 over, for each part in name order, its name, a NUL
            byte and the 32-byte SHA-256 of its bytes: the same files give the same
            id.'
        width:
          type: integer
          title: Width
        height:
          type: integer
          title: Height
        parts:
          items:
            type: string
          type: array
          title: Parts
          description: 'The parts stored: depth, intrinsics, pose, color.'
        size_bytes:
          type: integer
          title: Size Bytes
          description: The parts' total size, bytes.
        created_at:
          type: string
          format: date-time
          title: Created At
      type: object
      required:
      - id
      - width
      - height
      - parts
      - size_bytes
      - created_at
      title: FramePublic
      description: A stored RGB-D frame.
    FrameSegmentation:
      properties:
        hypotheses:
          items:
            $ref: '#/components/schemas/FrameHypothesis'
          type: array
          title: Hypotheses
        floor_plane:
          items:
            type: number
          type: array
          title: Floor Plane
          description: '(a, b, c, d) of the fitted floor in the camera frame: unit
            up normal, a x + b y + c z + d is a point''s height, metres.'
        timings_ms:
          additionalProperties:
            type: number
          type: object
          title: Timings Ms
      type: object
      required:
      - hypotheses
      - floor_plane
      - timings_ms
      title: FrameSegmentation
      description: '``scandet segment --json``''s result.'
    HTTPValidationError:
      properties:
        detail:
          items:
            $ref: '#/components/schemas/ValidationError'
          type: array
          title: Detail
      type: object
      title: HTTPValidationError
    HealthStatus:
      properties:
        status:
          type: string
          const: ok
          title: Status
          default: ok
      type: object
      title: HealthStatus
    ImageKind:
      type: string
      enum:
      - ba
      - depth
      - reflectance
      - mask
      title: ImageKind
      description: Which image of a scan to render.
    JobProgress:
      properties:
        stage:
          type: string
          title: Stage
          description: What it is doing, e.g. boosting.
        done:
          type: integer
          title: Done
          description: Steps of the stage done, 1..total.
        total:
          type: integer
          title: Total
          description: Steps of the stage.
        at:
          type: string
          format: date-time
          title: At
          description: When the service received the report.
      type: object
      required:
      - stage
      - done
      - total
      - at
      title: JobProgress
      description: A task's latest progress report.
    JobPublic:
      properties:
        id:
          type: string
          title: Id
        kind:
          type: string
          title: Kind
          description: What it does, e.g. bootstrap-default-detector.
        status:
          type: string
          enum:
          - running
          - succeeded
          - failed
          title: Status
        params:
          additionalProperties: true
          type: object
          title: Params
        result:
          anyOf:
          - additionalProperties: true
            type: object
          - type: 'null'
          title: Result
          description: What it returned, once succeeded.
        error:
          anyOf:
          - type: string
          - type: 'null'
          title: Error
          description: Why it failed.
        progress:
          anyOf:
          - $ref: '#/components/schemas/JobProgress'
          - type: 'null'
          description: How far its task was at its latest report (null before the
            first).
        created_at:
          type: string
          format: date-time
          title: Created At
        finished_at:
          anyOf:
          - type: string
            format: date-time
          - type: 'null'
          title: Finished At
      type: object
      required:
      - id
      - kind
      - status
      - params
      - result
      - error
      - progress
      - created_at
      - finished_at
      title: JobPublic
      description: A long task run by the worker pool.
    JobsPublic:
      properties:
        data:
          items:
            $ref: '#/components/schemas/JobPublic'
          type: array
          title: Data
        count:
          type: integer
          title: Count
          description: Number of jobs in total, over all pages.
      type: object
      required:
      - data
      - count
      title: JobsPublic
      description: A page of jobs, newest first.
    RLEMask:
      properties:
        size:
          items:
            type: integer
          type: array
          title: Size
          description: '[rows, columns] of the full image.'
        counts:
          items:
            type: integer
          type: array
          title: Counts
      type: object
      required:
      - size
      - counts
      title: RLEMask
      description: 'COCO uncompressed RLE: runs over the column-major mask, starting
        with zeros.'
    RangeSpan:
      properties:
        min:
          type: number
          title: Min
        max:
          type: number
          title: Max
      type: object
      required:
      - min
      - max
      title: RangeSpan
      description: Smallest and largest valid range, metres.
    RecognitionPublic:
      properties:
        id:
          type: integer
          title: Id
        frame_id:
          type: string
          title: Frame Id
        recognizer:
          type: string
          title: Recognizer
          description: NAME:VERSION of the recognizer that ran.
        created_at:
          type: string
          format: date-time
          title: Created At
        rejection_threshold:
          type: number
          title: Rejection Threshold
          description: 'The threshold used: the request''s, else the recognizer''s.'
        hypotheses:
          items:
            $ref: '#/components/schemas/RecognizedHypothesis'
          type: array
          title: Hypotheses
        floor_plane:
          items:
            type: number
          type: array
          title: Floor Plane
        timings_ms:
          additionalProperties:
            type: number
          type: object
          title: Timings Ms
      type: object
      required:
      - id
      - frame_id
      - recognizer
      - created_at
      - rejection_threshold
      - hypotheses
      - floor_plane
      - timings_ms
      title: RecognitionPublic
      description: 'A stored recognition: ``scandet recognize --json``''s result on
        a stored frame.'
    RecognitionsPublic:
      properties:
        data:
          items:
            $ref: '#/components/schemas/RecognitionPublic'
          type: array
          title: Data
        count:
          type: integer
          title: Count
      type: object
      required:
      - data
      - count
      title: RecognitionsPublic
      description: The recognitions stored for a frame, oldest first.
    RecognizedHypothesis:
      properties:
        mask:
          additionalProperties:
            items:
              type: integer
            type: array
          type: object
          title: Mask
          description: 'COCO uncompressed RLE over the image: {size: [H, W], counts}.'
        box3d:
          additionalProperties: true
          type: object
          title: Box3D
          description: 'Gravity-aligned box in the floor frame (x right, y forward,
            z up; metres): {center, extent, yaw}.'
        n_points:
          type: integer
          title: N Points
        box:
          items:
            type: integer
          type: array
          title: Box
          description: '[x0, y0, x1, y1] of the mask, pixel edges.'
        label:
          anyOf:
          - type: string
          - type: 'null'
          title: Label
          description: The most probable class, or null when its probability does
            not exceed the rejection threshold (no decision).
        score:
          type: number
          title: Score
          description: The most probable class's probability.
        probabilities:
          additionalProperties:
            type: number
          type: object
          title: Probabilities
      type: object
      required:
      - mask
      - box3d
      - n_points
      - box
      - label
      - score
      - probabilities
      title: RecognizedHypothesis
      description: A hypothesis with its class (paper 001, Sec. 2.2).
    ScanMetadata:
      properties:
        n_rot:
          type: integer
          title: N Rot
          description: Platform rotation angles (file rows).
        n_beam:
          type: integer
          title: N Beam
          description: Beams per scan line (file columns).
        image_height:
          type: integer
          title: Image Height
          description: Rows of every image of the scan (= n_beam).
        image_width:
          type: integer
          title: Image Width
          description: Columns of every image of the scan (= n_rot).
        theta:
          $ref: '#/components/schemas/AngleSpan'
          description: Beam angles in the scanning plane.
        phi:
          $ref: '#/components/schemas/AngleSpan'
          description: Platform rotation angles.
        c_m:
          type: number
          title: C M
          description: Optical-centre offset from the rotation axis, metres.
        epsilon_deg:
          type: number
          title: Epsilon Deg
          description: Angular offset of the scanning plane, degrees.
        min_range_m:
          anyOf:
          - type: number
          - type: 'null'
          title: Min Range M
          description: Returns nearer than this are invalid, m.
        max_range_m:
          anyOf:
          - type: number
          - type: 'null'
          title: Max Range M
          description: Returns farther than this are invalid, m.
        has_reflectance:
          type: boolean
          title: Has Reflectance
        valid_fraction:
          type: number
          title: Valid Fraction
          description: Fraction of (rotation, beam) cells with a return.
        range_m:
          $ref: '#/components/schemas/RangeSpan'
      type: object
      required:
      - n_rot
      - n_beam
      - image_height
      - image_width
      - theta
      - phi
      - c_m
      - epsilon_deg
      - min_range_m
      - max_range_m
      - has_reflectance
      - valid_fraction
      - range_m
      title: ScanMetadata
      description: Summary of a validated scan (`PolarScan.metadata()`).
    ScanPublic:
      properties:
        id:
          type: string
          title: Id
          description: SHA-256 of the uploaded bytes, 64 lowercase hex characters.
        size_bytes:
          type: integer
          title: Size Bytes
          description: Size of the uploaded .npz, bytes.
        created_at:
          type: string
          format: date-time
          title: Created At
          description: When the scan was first stored (UTC).
        metadata:
          $ref: '#/components/schemas/ScanMetadata'
      type: object
      required:
      - id
      - size_bytes
      - created_at
      - metadata
      title: ScanPublic
      description: A stored scan.
    ScanRejected:
      properties:
        detail:
          $ref: '#/components/schemas/FieldProblem'
      type: object
      required:
      - detail
      title: ScanRejected
      description: '422 for an upload that is not a valid scan: `{"detail": {"field",
        "message"}}`.'
    ScanSummary:
      properties:
        id:
          type: string
          title: Id
        n_rot:
          type: integer
          title: N Rot
        n_beam:
          type: integer
          title: N Beam
        created_at:
          type: string
          format: date-time
          title: Created At
      type: object
      required:
      - id
      - n_rot
      - n_beam
      - created_at
      title: ScanSummary
      description: A stored scan in a listing.
    ScansPublic:
      properties:
        data:
          items:
            $ref: '#/components/schemas/ScanSummary'
          type: array
          title: Data
        count:
          type: integer
          title: Count
          description: Number of stored scans in total, over all pages.
      type: object
      required:
      - data
      - count
      title: ScansPublic
      description: A page of stored scans, oldest first.
    TrainingCreate:
      properties:
        detector:
          type: string
          pattern: ^[a-z0-9][a-z0-9._-]{0,63}$
          title: Detector
          description: Detector name.
        seed:
          type: integer
          minimum: 0.0
          title: Seed
          default: 0
        options:
          additionalProperties: true
          type: object
          title: Options
          description: Training options, as SCANDET_BOOTSTRAP_TRAINING (docs/API.md).
      type: object
      required:
      - detector
      title: TrainingCreate
      description: Train the next version of ``detector`` on a dataset.
    ValidationError:
      properties:
        loc:
          items:
            anyOf:
            - type: string
            - type: integer
          type: array
          title: Location
        msg:
          type: string
          title: Message
        type:
          type: string
          title: Error Type
        input:
          title: Input
        ctx:
          type: object
          title: Context
      type: object
      required:
      - loc
      - msg
      - type
      title: ValidationError
