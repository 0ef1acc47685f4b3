openapi: 3.1.0
info:
  title: scandet
  description: |
    Detection service for indoor 3-D laser scans: upload polar scans (.npz) and get their
    bearing-angle, depth, reflectance and mask images and their point clouds.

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
      summary: The database is reachable and migrated, and the blob store is writable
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
          c, epsilon, min_range, max_range), as the raw body or as the 'file' part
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
    DepthBits:
      type: integer
      enum:
      - 8
      - 16
      title: DepthBits
      description: Bit depth of the depth PNG.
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
