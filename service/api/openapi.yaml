openapi: 3.0.3
info:
  title: Perch REST API
  version: "1"
  description: |
    Sweeps, envelopes, workers and live updates of a Perch coordinator
    (`perch-coordinator --api-port N`) or, read-only, of envelope directories
    (`perch serve DIR...`). Reads need nothing; submit and cancel need
    `Authorization: Bearer TOKEN` (the token the coordinator printed at its first start,
    in `--api-token-file`, by default `DB.api-token`, mode 0600). service/api/API.md.
    Errors are JSON `{"error": message, "status": code}`.
servers:
  - url: http://127.0.0.1:8765
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
  schemas:
    Error:
      type: object
      properties:
        error: {type: string, description: "what went wrong and how to fix it (file:line for sweep files)"}
        status: {type: integer}
    SweepStatus:
      type: object
      properties:
        sweep_id: {type: string}
        name: {type: string}
        state: {type: string, enum: [running, complete, cancelled, failed, incomplete], description: "incomplete: a perch serve directory of an interrupted run"}
        submitter: {type: string}
        error: {type: string}
        trajectories_total: {type: integer}
        trajectories_done: {type: integer}
        progress: {type: number, description: "trajectories_done / trajectories_total"}
        jobs_total: {type: integer}
        jobs_done: {type: integer}
        jobs_running: {type: integer}
        by_outcome: {type: object, additionalProperties: {type: integer}, description: "trajectories per outcome (success, no_latch, jam, pad_failure, slip, solver_error)"}
        trajectories_per_second: {type: number, description: "trajectories_done / elapsed_s"}
        eta_s: {type: number, nullable: true, description: "seconds left at that rate (running sweeps only)"}
        elapsed_s: {type: number}
        submitted: {type: string, description: "ISO 8601 UTC"}
        finished: {type: string}
        submitted_unix_ms: {type: integer}
        finished_unix_ms: {type: integer}
    Sweep:
      allOf:
        - $ref: '#/components/schemas/SweepStatus'
        - type: object
          properties:
            spec: {type: object, description: "the resolved sweep (proto/perch/v1/sweep.proto as JSON), without the inlined models"}
            samples_per_cell: {type: integer}
            num_cells: {type: integer}
            cells_started: {type: integer}
            cells_complete: {type: integer}
            complete: {type: boolean}
            panels: {type: array, items: {type: object}, description: "as in envelope.json: configuration, surface_angle_deg, pitch_deg, normal_velocities, tangential_velocities"}
            adaptive: {type: boolean, description: "an adaptive sweep (client/envelope/ADAPTIVE.md)"}
            refined: {type: array, items: {type: object}, description: "adaptive sweeps: the refined points, as envelope.json's adaptive.refined (empty otherwise)"}
            cursor: {type: integer, description: "change-feed position this view is as of"}
    Cell:
      type: object
      description: "one cell as envelope.json writes it, plus its index"
      properties:
        cell: {type: integer}
        panel: {type: integer}
        vn_index: {type: integer}
        vt_index: {type: integer}
        normal_velocity: {type: number}
        tangential_velocity: {type: number}
        n: {type: integer}
        k: {type: integer}
        counts: {type: object, additionalProperties: {type: integer}}
        p_hat: {type: number, nullable: true}
        wilson: {type: array, items: {type: number, nullable: true}}
        jeffreys: {type: array, items: {type: number, nullable: true}}
        dominant_failure: {type: string, nullable: true}
        uncertain_boundary: {type: boolean}
        mean_peak_rebound_force_n: {type: number, nullable: true}
        mean_limit_margin: {type: number, nullable: true}
        mean_latch_time_s: {type: number, nullable: true}
    Worker:
      type: object
      properties:
        worker_id: {type: string}
        name: {type: string}
        host: {type: string}
        version: {type: string}
        threads: {type: integer}
        queued: {type: integer}
        jobs_in_flight: {type: integer}
        jobs_done: {type: integer}
        trajectories_done: {type: integer}
        trajectories_per_second: {type: number, description: "the worker's recent throughput"}
        seconds_since_heard: {type: number}
        healthy: {type: boolean, description: "heard from within 1.5 s (statuses come every 0.5 s)"}
  responses:
    Error:
      description: error
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
paths:
  /:
    get:
      summary: The dashboard (one HTML page).
      responses:
        "200": {description: HTML, content: {text/html: {}}}
  /api/v1:
    get:
      summary: What this server is.
      responses:
        "200":
          description: "{api: perch, version: 1, source: coordinator|directories, read_only}"
          content: {application/json: {}}
  /api/v1/openapi.yaml:
    get:
      summary: This document.
      responses:
        "200": {description: OpenAPI 3, content: {application/yaml: {}}}
  /api/v1/sweeps:
    get:
      summary: Every sweep with its status.
      responses:
        "200":
          description: sweeps
          content:
            application/json:
              schema:
                type: object
                properties:
                  sweeps: {type: array, items: {$ref: '#/components/schemas/SweepStatus'}}
    post:
      summary: Submit a sweep (the YAML or JSON file `perch submit FILE` takes).
      description: |
        Checked exactly as `perch submit` / `perch run` check it; a bad sweep gets 400 with
        the loader's file:line message (the file is named by `filename`, default sweep.yaml
        or sweep.json). `extends` and `model_file` are refused: they would name files on the
        coordinator's machine (`perch submit` resolves them locally). A resolved sweep (JSON
        of perch.v1.SweepSpec with every configuration's `resolved_model`, as
        `perch.Client(url).submit` sends it) is taken as it is, checked as a DDS submit.
        Nothing is stored unless the answer is 201.
      security: [{bearer: []}]
      parameters:
        - {name: filename, in: query, schema: {type: string}, description: "name of the file in error messages"}
        - {name: X-Perch-Submitter, in: header, schema: {type: string}, description: "who submits (default rest-api@ADDRESS)"}
      requestBody:
        required: true
        content:
          application/yaml: {schema: {type: string}}
          application/json: {schema: {type: object}}
      responses:
        "201":
          description: stored; Location names the sweep
          content:
            application/json:
              schema: {type: object, properties: {sweep_id: {type: string}}}
        "400": {$ref: '#/components/responses/Error'}
        "401": {$ref: '#/components/responses/Error'}
        "405": {$ref: '#/components/responses/Error'}
        "413": {$ref: '#/components/responses/Error'}
        "503": {$ref: '#/components/responses/Error'}
  /api/v1/sweeps/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    get:
      summary: One sweep - spec, progress, rate, ETA, times, panels.
      responses:
        "200":
          description: the sweep
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Sweep'}
        "404": {$ref: '#/components/responses/Error'}
  /api/v1/sweeps/{id}/cancel:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    post:
      summary: Cancel a running sweep (its results so far are kept).
      security: [{bearer: []}]
      responses:
        "200":
          description: status after
          content:
            application/json:
              schema: {$ref: '#/components/schemas/SweepStatus'}
        "401": {$ref: '#/components/responses/Error'}
        "404": {$ref: '#/components/responses/Error'}
        "405": {$ref: '#/components/responses/Error'}
  /api/v1/sweeps/{id}/{file}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
      - name: file
        in: path
        required: true
        schema: {type: string, enum: [envelope.csv, envelope.csv-metadata.json, envelope.json, envelope.svg, envelope.png]}
    get:
      summary: The envelope - the same bytes `perch envelope ID --out DIR` writes (partial while running).
      responses:
        "200":
          description: the file
          content:
            text/csv: {}
            application/json: {}
            image/svg+xml: {}
            image/png: {}
        "404": {$ref: '#/components/responses/Error'}
  /api/v1/sweeps/{id}/events:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
      - {name: Last-Event-ID, in: header, schema: {type: integer}, description: "resume after this event (EventSource sends it on reconnect)"}
      - {name: after, in: query, schema: {type: integer}, description: "the same, for clients that cannot set headers"}
    get:
      summary: Server-sent events - cells as they change, progress, end.
      description: |
        `event: cells` (with `id:`, the change-feed position) carries
        `{"cells": [Cell...]}`: every cell whose totals changed after the previous id, with
        its totals now. The first connection (no id) gets every cell that has results, in
        batches. A client reconnecting with the last id it saw misses nothing.
        `event: progress` carries a SweepStatus when it changed; `event: end` the final
        status once a sweep is no longer running (then the stream closes). A comment line
        is sent every 15 s while nothing changes.
      responses:
        "200": {description: event stream, content: {text/event-stream: {}}}
        "400": {$ref: '#/components/responses/Error'}
        "404": {$ref: '#/components/responses/Error'}
        "503": {$ref: '#/components/responses/Error'}
  /api/v1/events:
    get:
      summary: Server-sent events of the sweep list and the workers (the dashboard's picker and worker panel).
      description: |
        `event: sweeps` carries `{"sweeps": [SweepStatus...]}`: every sweep in the first
        event, then only those whose status changed (at most every 0.5 s). `event: workers`
        carries `{"workers": [Worker...]}`, the whole list, when it changed (at most every
        1 s). A reconnecting client gets the whole list again. A comment line every 15 s
        while nothing changes.
      responses:
        "200": {description: event stream, content: {text/event-stream: {}}}
        "503": {$ref: '#/components/responses/Error'}
  /api/v1/workers:
    get:
      summary: Workers alive now, with their recent rates.
      responses:
        "200":
          description: workers
          content:
            application/json:
              schema:
                type: object
                properties:
                  workers: {type: array, items: {$ref: '#/components/schemas/Worker'}}
