openapi: 3.1.0
info:
  title: a3p
  version: 1.0.0
  description: >-
    A3P tables per robot and task over HTTP (docs/contract.md §4). Every body is described by a JSON
    Schema (2020-12) in this folder; errors are RFC 9457 problem+json (problem.json).
jsonSchemaDialect: https://json-schema.org/draft/2020-12/schema
servers:
  - url: http://127.0.0.1:7433
security:
  - bearer: []
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: >-
        An a3p token (a3p_...). Needed once a token exists, and always off loopback. Roles: admin
        (everything), reader (every GET), robot:ID (that robot's tasks; imports of its rows).
        401 without a valid token, 403 when the role does not reach (docs/ops.md).
  parameters:
    robot: {name: robot, in: path, required: true, schema: {$ref: 'common.json#/$defs/id'}}
    task: {name: task, in: path, required: true, schema: {$ref: 'common.json#/$defs/id'}}
  responses:
    Problem:
      description: The request was refused or failed (4xx or 5xx).
      content:
        application/problem+json:
          schema: {$ref: 'problem.json'}
paths:
  /healthz:
    get:
      summary: "Liveness"
      operationId: getHealthz
      security: []
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema: {$ref: 'health.json'}
  /readyz:
    get:
      summary: "Readiness: database open, tables loaded"
      operationId: getReadyz
      security: []
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema: {$ref: 'health.json'}
        '503':
          description: Not ready
          content:
            application/json:
              schema: {$ref: 'health.json'}
  /metrics:
    get:
      summary: "Prometheus metrics (text format 0.0.4)"
      operationId: getMetrics
      responses:
        '200':
          description: OK
          content:
            text/plain:
              schema: {type: string}
  /v1/robots:
    get:
      summary: "Robots with their task and outcome counts"
      operationId: getV1Robots
      parameters:
        - {name: limit, in: query, required: false, schema: {type: integer, minimum: 1, maximum: 10000, default: 1000}}
        - {name: cursor, in: query, required: false, schema: {type: string}, description: "the next_cursor of the page before"}
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema: {$ref: 'robots.json'}
        '4XX':
          $ref: '#/components/responses/Problem'
        '5XX':
          $ref: '#/components/responses/Problem'
  /v1/summary:
    get:
      summary: "Fleet summary"
      operationId: getV1Summary
      parameters:
        - {name: limit, in: query, required: false, schema: {type: integer, minimum: 1, maximum: 10000, default: 1000}}
        - {name: cursor, in: query, required: false, schema: {type: string}, description: "the next_cursor of the page before"}
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema: {$ref: 'summary.json'}
        '4XX':
          $ref: '#/components/responses/Problem'
        '5XX':
          $ref: '#/components/responses/Problem'
  /v1/import:
    post:
      summary: "Bulk import of logged durations (streamed CSV or NDJSON)"
      operationId: postV1Import
      parameters:
        - name: mode
          in: query
          required: false
          schema: {"enum": ["strict", "skip"], "default": "strict"}
      requestBody:
        required: true
        content:
          text/csv:
            schema: {type: string, description: 'header robot,task,state,approach,duration[,episode,seq,report_id,at]'}
          application/x-ndjson:
            schema: {$ref: 'import-row.json'}
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema: {$ref: 'import-result.json'}
        '4XX':
          $ref: '#/components/responses/Problem'
        '5XX':
          $ref: '#/components/responses/Problem'
  /v1/robots/{robot}/tasks:
    parameters:
      - $ref: '#/components/parameters/robot'
    get:
      summary: "A robot's tasks"
      operationId: getV1RobotsRobotTasks
      parameters:
        - {name: limit, in: query, required: false, schema: {type: integer, minimum: 1, maximum: 10000, default: 1000}}
        - {name: cursor, in: query, required: false, schema: {type: string}, description: "the next_cursor of the page before"}
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema: {$ref: 'task-list.json'}
        '4XX':
          $ref: '#/components/responses/Problem'
        '5XX':
          $ref: '#/components/responses/Problem'
  /v1/robots/{robot}/tasks/{task}:
    parameters:
      - $ref: '#/components/parameters/robot'
      - $ref: '#/components/parameters/task'
    put:
      summary: "Store the task's definition (start, states, approaches, profile)"
      operationId: putV1RobotsRobotTasksTask
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: 'task-definition.json'}
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema: {$ref: 'task.json'}
        '4XX':
          $ref: '#/components/responses/Problem'
        '5XX':
          $ref: '#/components/responses/Problem'
    get:
      summary: "The task: profile, counts, definition"
      operationId: getV1RobotsRobotTasksTask
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema: {$ref: 'task.json'}
        '4XX':
          $ref: '#/components/responses/Problem'
        '5XX':
          $ref: '#/components/responses/Problem'
    delete:
      summary: "Drop the task with its log"
      operationId: deleteV1RobotsRobotTasksTask
      responses:
        '204':
          description: Dropped
        '4XX':
          $ref: '#/components/responses/Problem'
        '5XX':
          $ref: '#/components/responses/Problem'
  /v1/robots/{robot}/tasks/{task}/outcomes:
    parameters:
      - $ref: '#/components/parameters/robot'
      - $ref: '#/components/parameters/task'
    post:
      summary: "Report outcomes; answered once durable"
      operationId: postV1RobotsRobotTasksTaskOutcomes
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: 'outcomes-request.json'}
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema: {$ref: 'ingest-result.json'}
        '4XX':
          $ref: '#/components/responses/Problem'
        '5XX':
          $ref: '#/components/responses/Problem'
  /v1/robots/{robot}/tasks/{task}/episodes:
    parameters:
      - $ref: '#/components/parameters/robot'
      - $ref: '#/components/parameters/task'
    post:
      summary: "Report a whole episode (state-delayed rewards applied)"
      operationId: postV1RobotsRobotTasksTaskEpisodes
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: 'episode-request.json'}
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema: {$ref: 'ingest-result.json'}
        '4XX':
          $ref: '#/components/responses/Problem'
        '5XX':
          $ref: '#/components/responses/Problem'
  /v1/robots/{robot}/tasks/{task}/table:
    parameters:
      - $ref: '#/components/parameters/robot'
      - $ref: '#/components/parameters/task'
    get:
      summary: "The whole A3P table"
      operationId: getV1RobotsRobotTasksTaskTable
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema: {$ref: 'table.json'}
        '4XX':
          $ref: '#/components/responses/Problem'
        '5XX':
          $ref: '#/components/responses/Problem'
  /v1/robots/{robot}/tasks/{task}/decision:
    parameters:
      - $ref: '#/components/parameters/robot'
      - $ref: '#/components/parameters/task'
    get:
      summary: "Which approach in a state at risk r"
      operationId: getV1RobotsRobotTasksTaskDecision
      parameters:
        - name: state
          in: query
          required: true
          schema: {"$ref": "https://a3p.dev/schemas/common.json#/$defs/id"}
        - name: risk
          in: query
          required: true
          schema: {"type": "number", "minimum": 0, "maximum": 1}
        - name: deadline
          in: query
          required: false
          schema: {"type": "number", "exclusiveMinimum": 0}
        - name: explore
          in: query
          required: false
          schema: {"type": "boolean"}
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema: {$ref: 'decision.json'}
        '4XX':
          $ref: '#/components/responses/Problem'
        '5XX':
          $ref: '#/components/responses/Problem'
  /v1/robots/{robot}/tasks/{task}/explore:
    parameters:
      - $ref: '#/components/parameters/robot'
      - $ref: '#/components/parameters/task'
    get:
      summary: "The behaviour decision: the greedy approach (least Q, or the policy's at risk r) with the exploration rule applied"
      operationId: getV1RobotsRobotTasksTaskExplore
      parameters:
        - name: state
          in: query
          required: true
          schema: {"$ref": "https://a3p.dev/schemas/common.json#/$defs/id"}
        - name: approaches
          in: query
          required: false
          schema: {"type": "string", "description": "candidate approaches in order, comma-separated"}
        - name: greedy
          in: query
          required: false
          schema: {"enum": ["q", "risk"], "default": "q"}
        - name: risk
          in: query
          required: false
          schema: {"type": "number", "minimum": 0, "maximum": 1}
        - name: u1
          in: query
          required: false
          schema: {"type": "number", "minimum": 0, "exclusiveMaximum": 1}
        - name: u2
          in: query
          required: false
          schema: {"type": "number", "minimum": 0, "exclusiveMaximum": 1}
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema: {$ref: 'explore.json'}
        '4XX':
          $ref: '#/components/responses/Problem'
        '5XX':
          $ref: '#/components/responses/Problem'
  /v1/robots/{robot}/tasks/{task}/policy:
    parameters:
      - $ref: '#/components/parameters/robot'
      - $ref: '#/components/parameters/task'
    get:
      summary: "The whole-task policy at risk r"
      operationId: getV1RobotsRobotTasksTaskPolicy
      parameters:
        - name: risk
          in: query
          required: true
          schema: {"type": "number", "minimum": 0, "maximum": 1}
        - name: deadline
          in: query
          required: false
          schema: {"type": "number", "exclusiveMinimum": 0}
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema: {$ref: 'policy.json'}
        '4XX':
          $ref: '#/components/responses/Problem'
        '5XX':
          $ref: '#/components/responses/Problem'
  /v1/robots/{robot}/tasks/{task}/risk-curve:
    parameters:
      - $ref: '#/components/parameters/robot'
      - $ref: '#/components/parameters/task'
    get:
      summary: "Policies over a grid of r, with switch points"
      operationId: getV1RobotsRobotTasksTaskRiskCurve
      parameters:
        - name: steps
          in: query
          required: false
          schema: {"type": "integer", "minimum": 2, "maximum": 1001, "default": 21}
        - name: deadline
          in: query
          required: false
          schema: {"type": "number", "exclusiveMinimum": 0}
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema: {$ref: 'risk-curve.json'}
        '4XX':
          $ref: '#/components/responses/Problem'
        '5XX':
          $ref: '#/components/responses/Problem'
  /v1/robots/{robot}/tasks/{task}/history:
    parameters:
      - $ref: '#/components/parameters/robot'
      - $ref: '#/components/parameters/task'
    get:
      summary: "Time series for dashboards"
      operationId: getV1RobotsRobotTasksTaskHistory
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema: {$ref: 'history.json'}
        '4XX':
          $ref: '#/components/responses/Problem'
        '5XX':
          $ref: '#/components/responses/Problem'
  /v1/tokens:
    post:
      summary: "Make a token (admin); its secret is answered this once"
      operationId: postV1Tokens
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: 'token-request.json'}
      responses:
        '201':
          description: Made
          content:
            application/json:
              schema: {$ref: 'token.json'}
        '4XX':
          $ref: '#/components/responses/Problem'
        '5XX':
          $ref: '#/components/responses/Problem'
    get:
      summary: "The tokens, without their secrets (admin)"
      operationId: getV1Tokens
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema: {$ref: 'token-list.json'}
        '4XX':
          $ref: '#/components/responses/Problem'
        '5XX':
          $ref: '#/components/responses/Problem'
  /v1/tokens/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string, pattern: '^[0-9a-f]{12}$'}}
    delete:
      summary: "Revoke a token at once (admin)"
      operationId: deleteV1TokensId
      responses:
        '204':
          description: Revoked
        '4XX':
          $ref: '#/components/responses/Problem'
        '5XX':
          $ref: '#/components/responses/Problem'
