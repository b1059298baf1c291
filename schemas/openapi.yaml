openapi: 3.1.0
info:
  title: a3p
  version: 1.0.0
  summary: Which approach is fastest at a chosen risk, learned per robot and task.
  description: >-
    a3pd keeps an A3P table per robot and task: for each (state, approach) a few Gaussian outcome
    modes of the time it takes (the usual outcome and its rare outliers) and the expected time to
    the task's end. Robots report outcomes; anyone with a token asks which approach to take at risk
    level r in [0, 1] (1: the fastest on average; 0: the one that avoids outliers), with expected
    time, CVaR, outlier probability and 95 % intervals. Every body is described by a JSON Schema
    (2020-12) in this folder; every error is RFC 9457 problem+json naming the field and the reason.
    docs/api.md lists the rules a schema cannot say.
jsonSchemaDialect: https://json-schema.org/draft/2020-12/schema
servers:
  - url: http://127.0.0.1:7433
    description: a3pd's default address (loopback)
# A token once any exists, and always off loopback; a fresh daemon on loopback takes none.
security:
  - bearer: []
  - {}
tags:
  - name: health
    description: Liveness, readiness, metrics and this description; no token needed.
  - name: reporting
    description: What robots send (outcomes, episodes) and bulk imports of logged durations.
  - name: deciding
    description: Which approach at risk r, the behaviour decision while learning, policies, the risk curve.
  - name: tasks
    description: Task definitions, listings and the learned tables.
  - name: operations
    description: Backups of the whole database (admin).
  - name: tokens
    description: Bearer tokens and their roles (admin only).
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
    robot: {name: robot, in: path, required: true, description: the robot's id, schema: {$ref: 'common.json#/$defs/id'}, example: pr2}
    task: {name: task, in: path, required: true, description: the task's id, schema: {$ref: 'common.json#/$defs/id'}, example: corridor}
    limit: {name: limit, in: query, required: false, description: the page's size, schema: {type: integer, minimum: 1, maximum: 10000, default: 1000}}
    cursor: {name: cursor, in: query, required: false, description: the next_cursor of the page before, schema: {type: string, maxLength: 256}}
    risk: {name: risk, in: query, required: true, description: 'the risk level: 1 minimises the expected time, 0 the worst outcomes (CVaR at 1 - r)', schema: {type: number, minimum: 0, maximum: 1}, example: 0.5}
    deadline: {name: deadline, in: query, required: false, description: seconds; the answer adds the probability of finishing in time, schema: {type: number, exclusiveMinimum: 0}}
    state: {name: state, in: query, required: true, description: the state the robot is in, schema: {$ref: 'common.json#/$defs/id'}, example: START}
  headers:
    WWW-Authenticate:
      description: Bearer, with the error (RFC 6750)
      schema: {type: string}
    Retry-After:
      description: seconds to wait before trying again
      schema: {type: integer}
  responses:
    BadRequest:
      description: The request breaks a rule; `errors` names each field (a JSON pointer or /query/NAME) and why.
      content:
        application/problem+json:
          schema: {$ref: 'problem.json'}
          example: {type: 'urn:a3p:problem:invalid_argument', title: Bad Request, status: 400, code: invalid_argument, detail: '/query/risk must be a number in [0, 1]', errors: [{pointer: /query/risk, message: 'must be a number in [0, 1]'}]}
    Unauthorized:
      description: No valid token, where one is needed.
      headers:
        WWW-Authenticate: {$ref: '#/components/headers/WWW-Authenticate'}
      content:
        application/problem+json:
          schema: {$ref: 'problem.json'}
          example: {type: 'urn:a3p:problem:unauthenticated', title: Unauthorized, status: 401, code: unauthenticated, detail: a bearer token is needed}
    Forbidden:
      description: The token's role does not reach this (a reader writing, a robot another robot's task).
      content:
        application/problem+json:
          schema: {$ref: 'problem.json'}
          example: {type: 'urn:a3p:problem:permission_denied', title: Forbidden, status: 403, code: permission_denied, detail: 'role reader may not write'}
    NotFound:
      description: No such robot, task, state or token.
      content:
        application/problem+json:
          schema: {$ref: 'problem.json'}
          example: {type: 'urn:a3p:problem:not_found', title: Not Found, status: 404, code: not_found, detail: "no outcomes reported for state 'START'"}
    Conflict:
      description: The request is well formed but the task refuses it (no outcomes yet, a definition it breaks, a limit reached, a report id logged with another outcome).
      content:
        application/problem+json:
          schema: {$ref: 'problem.json'}
          example: {type: 'urn:a3p:problem:failed_precondition', title: Conflict, status: 409, code: failed_precondition, detail: 'task pr2/corridor has no outcomes yet'}
    TooLarge:
      description: The body is over its limit (--max-body, for JSON bodies; imports are streamed).
      content:
        application/problem+json:
          schema: {$ref: 'problem.json'}
    UnsupportedMediaType:
      description: The body's Content-Type is not one this operation reads.
      content:
        application/problem+json:
          schema: {$ref: 'problem.json'}
          example: {type: 'urn:a3p:problem:invalid_argument', title: Unsupported Media Type, status: 415, code: invalid_argument, detail: 'the body must be application/json', errors: [{pointer: /headers/content-type, message: must be application/json}]}
    TooManyRequests:
      description: This client address has too many connections open (--max-connections-per-client).
      content:
        application/problem+json:
          schema: {$ref: 'problem.json'}
    Unavailable:
      description: Not ready, shedding load, stopping, or a query that gave up on its budget (--query-budget).
      headers:
        Retry-After: {$ref: '#/components/headers/Retry-After'}
      content:
        application/problem+json:
          schema: {$ref: 'problem.json'}
    Problem:
      description: Any other refusal or failure (405, 408, 431, 500, 504), as problem+json.
      content:
        application/problem+json:
          schema: {$ref: 'problem.json'}
paths:
  /healthz:
    get:
      tags: [health]
      summary: Liveness
      description: 200 while the process serves HTTP, whatever the state of its tables. No token needed.
      operationId: getHealthz
      security: []
      responses:
        '200':
          description: Alive
          content:
            application/json:
              schema: {$ref: 'health.json'}
              example: {status: ok, detail: alive}
        '4XX': {$ref: '#/components/responses/Problem'}
  /readyz:
    get:
      tags: [health]
      summary: 'Readiness: database open, tables loaded'
      description: 200 once the database is open and every table is loaded; 503 while loading or stopping. No token needed.
      operationId: getReadyz
      security: []
      responses:
        '200':
          description: Ready
          content:
            application/json:
              schema: {$ref: 'health.json'}
              example: {status: ok, detail: 'ready: 1 tasks loaded'}
        '503':
          description: Not ready
          content:
            application/json:
              schema: {$ref: 'health.json'}
              example: {status: unavailable, detail: loading}
        '4XX': {$ref: '#/components/responses/Problem'}
  /metrics:
    get:
      tags: [health]
      summary: Prometheus metrics
      description: Counters, gauges and histograms in Prometheus' text format 0.0.4 (docs/ops.md lists them). Needs a reader token when tokens are enforced.
      operationId: getMetrics
      responses:
        '200':
          description: The metrics
          content:
            text/plain:
              schema: {type: string}
              example: "# TYPE a3p_steps_logged_total counter\na3p_steps_logged_total 9000\n"
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '4XX': {$ref: '#/components/responses/Problem'}
  /v1/openapi.json:
    get:
      tags: [health]
      summary: This description, as one document
      description: The OpenAPI document with every schema it refers to bundled in (no external reference), for client generators. No token needed.
      operationId: getOpenApi
      security: []
      responses:
        '200':
          description: The OpenAPI 3.1 document
          content:
            application/json:
              schema: {type: object}
              example: {openapi: 3.1.0, info: {title: a3p, version: 1.0.0}, paths: {}}
        '4XX': {$ref: '#/components/responses/Problem'}
  /v1/robots:
    get:
      tags: [tasks]
      summary: Robots with their task and outcome counts
      description: Every robot that has a task, in id order, a page at a time (`limit`, `cursor`).
      operationId: getV1Robots
      parameters:
        - $ref: '#/components/parameters/limit'
        - $ref: '#/components/parameters/cursor'
      responses:
        '200':
          description: A page of robots
          content:
            application/json:
              schema: {$ref: 'robots.json'}
              examples:
                corridor: {$ref: 'examples/robots.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '5XX': {$ref: '#/components/responses/Problem'}
  /v1/summary:
    get:
      tags: [tasks]
      summary: Fleet summary
      description: Totals over every robot, and one line per task (profile, outcomes, entries, drift), a page at a time.
      operationId: getV1Summary
      parameters:
        - $ref: '#/components/parameters/limit'
        - $ref: '#/components/parameters/cursor'
      responses:
        '200':
          description: A page of the fleet's tasks
          content:
            application/json:
              schema: {$ref: 'summary.json'}
              examples:
                corridor: {$ref: 'examples/summary.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '5XX': {$ref: '#/components/responses/Problem'}
  /v1/import:
    post:
      tags: [reporting]
      summary: Bulk import of logged durations
      description: >-
        A streamed CSV or NDJSON body (chunked or not) of logged durations, any robots and tasks.
        `strict` (default): one bad row and nothing is imported (400 listing every bad row);
        `skip`: bad rows are listed in the answer and the others imported, but an episode with a
        bad row is left out whole (its steps would be joined into transitions no robot made).
        The rows of an episode must be contiguous (and in `seq` order when given). Rows are
        committed once, at the end; a row already known (its report_id, or without one its key
        from `source`) is a duplicate, not an error. A robot token imports only its own robot's
        rows.
      operationId: postV1Import
      parameters:
        - name: mode
          in: query
          required: false
          description: strict (all or nothing) or skip (bad rows left out and listed; an episode with a bad row is left out whole)
          schema: {enum: [strict, skip], default: strict}
        - name: source
          in: query
          required: false
          description: the log's origin (a3p import sends the file's path); rows without a report id are keyed by it, their content and their order among identical rows, so importing the same log again counts every row once
          schema: {type: string, minLength: 1, maxLength: 1024}
        - name: columns
          in: query
          required: false
          description: 'CSV: the header''s names for fields, FIELD=COLUMN,... (robot=robot_id,duration=secs)'
          schema: {type: string}
      requestBody:
        required: true
        description: CSV with a header line, or NDJSON (one import row per line)
        content:
          text/csv:
            schema:
              type: string
              description: 'UTF-8 (a BOM is allowed); the header names the columns, in any order: robot,task,state,approach,duration and optionally episode,seq,report_id,at,next_state,end (other names for them: docs/api.md); other columns are ignored and listed in the answer'
            example: "robot,task,state,approach,duration\npr2,corridor,START,tuck,20.1\npr2,corridor,START,keep,2.3\n"
          application/x-ndjson:
            schema:
              type: string
              description: newline-delimited JSON, one object per line; contentSchema is the schema of each line (an ImportRow); blank lines are skipped
              contentMediaType: application/x-ndjson
              contentSchema: {$ref: 'import-row.json'}
            example: "{\"robot\":\"pr2\",\"task\":\"corridor\",\"state\":\"START\",\"approach\":\"tuck\",\"duration\":20.1}\n{\"robot\":\"pr2\",\"task\":\"corridor\",\"state\":\"START\",\"approach\":\"keep\",\"duration\":2.3}\n"
      responses:
        '200':
          description: Imported (with the rows left out, in skip mode)
          content:
            application/json:
              schema: {$ref: 'import-result.json'}
              examples:
                skip: {$ref: 'examples/import-result.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '429': {$ref: '#/components/responses/TooManyRequests'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '503': {$ref: '#/components/responses/Unavailable'}
        '5XX': {$ref: '#/components/responses/Problem'}
  /v1/robots/{robot}/tasks:
    parameters:
      - $ref: '#/components/parameters/robot'
    get:
      tags: [tasks]
      summary: A robot's tasks
      description: The robot's tasks in id order, with their counts, a page at a time.
      operationId: getV1RobotsRobotTasks
      parameters:
        - $ref: '#/components/parameters/limit'
        - $ref: '#/components/parameters/cursor'
      responses:
        '200':
          description: A page of tasks
          content:
            application/json:
              schema: {$ref: 'task-list.json'}
              examples:
                corridor: {$ref: 'examples/task-list.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '5XX': {$ref: '#/components/responses/Problem'}
  /v1/robots/{robot}/tasks/{task}:
    parameters:
      - $ref: '#/components/parameters/robot'
      - $ref: '#/components/parameters/task'
    put:
      tags: [tasks]
      summary: Store the task's definition
      description: >-
        The start state, each state's approaches (so untried ones are explored), terminal states,
        the learning profile, the logger's resolution and the drift rule. Creates the task when it
        is new. A change of profile or resolution rebuilds the table from the task's log.
      operationId: putV1RobotsRobotTasksTask
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: 'task-definition.json'}
            example: {profile: robust, start: START, states: [{state: START, approaches: [keep, tuck]}, {state: DONE, terminal: true}]}
      responses:
        '200':
          description: Stored; the task as it now is
          content:
            application/json:
              schema: {$ref: 'task.json'}
              examples:
                corridor: {$ref: 'examples/task.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '503': {$ref: '#/components/responses/Unavailable'}
        '5XX': {$ref: '#/components/responses/Problem'}
    get:
      tags: [tasks]
      summary: The task
      description: Its profile, outcome and entry counts, and its definition when one was stored.
      operationId: getV1RobotsRobotTasksTask
      responses:
        '200':
          description: The task
          content:
            application/json:
              schema: {$ref: 'task.json'}
              examples:
                corridor: {$ref: 'examples/task.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '5XX': {$ref: '#/components/responses/Problem'}
    delete:
      tags: [tasks]
      summary: Drop the task with its log
      description: The task, its outcome log, snapshots and definition are deleted at once; posts racing the delete land in a fresh task.
      operationId: deleteV1RobotsRobotTasksTask
      responses:
        '204':
          description: Dropped
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '503': {$ref: '#/components/responses/Unavailable'}
        '5XX': {$ref: '#/components/responses/Problem'}
  /v1/robots/{robot}/tasks/{task}/outcomes:
    parameters:
      - $ref: '#/components/parameters/robot'
      - $ref: '#/components/parameters/task'
    post:
      tags: [reporting]
      summary: Report outcomes
      description: >-
        One outcome or a batch: the time an approach took in a state. Answered once durable (the
        whole batch committed, or none of it). Give each outcome a report_id and resend the same
        body after a timeout: an outcome already stored is counted as a duplicate, never twice.
        A report_id names one outcome of the task: an id sent again with another outcome (another
        state, approach, duration, episode or next state) is refused with 409 and nothing of the
        request is stored, so make ids unique (robot, episode, step). Ids are remembered for the
        retention window (--report-id-days, 30 by default): docs/ops.md, "Report ids".
      operationId: postV1RobotsRobotTasksTaskOutcomes
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: 'outcomes-request.json'}
            example: {outcomes: [{state: START, approach: tuck, duration: 19.7, report_id: pr2-0001-0}]}
      responses:
        '200':
          description: Stored (or already stored)
          content:
            application/json:
              schema: {$ref: 'ingest-result.json'}
              examples:
                one: {$ref: 'examples/ingest-result.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '503': {$ref: '#/components/responses/Unavailable'}
        '5XX': {$ref: '#/components/responses/Problem'}
  /v1/robots/{robot}/tasks/{task}/episodes:
    parameters:
      - $ref: '#/components/parameters/robot'
      - $ref: '#/components/parameters/task'
    post:
      tags: [reporting]
      summary: Report a whole episode
      description: >-
        The steps of one run through the task in order; each step's expected time to go is
        learned from the steps after it (state-delayed rewards). A step without an approach is a
        plain state: its time counts, nothing is learned for it. Idempotent per report_id (default
        `episode:index`).
      operationId: postV1RobotsRobotTasksTaskEpisodes
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: 'episode-request.json'}
            example: {episode: pr2-0001, steps: [{state: START, approach: tuck, duration: 19.7}, {state: NAV_PACKED, approach: auto, duration: 60.2}, {state: TASK, approach: auto, duration: 30.4}]}
      responses:
        '200':
          description: Stored (or already stored)
          content:
            application/json:
              schema: {$ref: 'ingest-result.json'}
              examples:
                one: {$ref: 'examples/ingest-result.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '503': {$ref: '#/components/responses/Unavailable'}
        '5XX': {$ref: '#/components/responses/Problem'}
  /v1/robots/{robot}/tasks/{task}/table:
    parameters:
      - $ref: '#/components/parameters/robot'
      - $ref: '#/components/parameters/task'
    get:
      tags: [tasks]
      summary: The whole A3P table
      description: Every (state, approach) entry with its outcome count, Q (expected time to go), outcome modes and drift state.
      operationId: getV1RobotsRobotTasksTaskTable
      responses:
        '200':
          description: The table
          content:
            application/json:
              schema: {$ref: 'table.json'}
              examples:
                corridor: {$ref: 'examples/table.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '5XX': {$ref: '#/components/responses/Problem'}
  /v1/robots/{robot}/tasks/{task}/decision:
    parameters:
      - $ref: '#/components/parameters/robot'
      - $ref: '#/components/parameters/task'
    get:
      tags: [deciding]
      summary: Which approach in a state at risk r
      description: >-
        The approach whose remaining-time distribution has the least CVaR at level r, with its
        expected time, VaR, CVaR, outlier probability, 95 % intervals and every alternative's
        figures. With `explore=true` the exploration rule may pick another approach; when it picks
        one nobody has tried, the answer says `untried` and has no figures for it (there is no
        outcome to have them from).
      operationId: getV1RobotsRobotTasksTaskDecision
      parameters:
        - $ref: '#/components/parameters/state'
        - $ref: '#/components/parameters/risk'
        - $ref: '#/components/parameters/deadline'
        - name: explore
          in: query
          required: false
          description: apply the exploration rule (true, false, 1 or 0; the daemon also takes any case of true and false)
          schema:
            anyOf:
              - {type: boolean}
              - {type: string, enum: ['1', '0']}
            default: false
      responses:
        '200':
          description: The decision
          content:
            application/json:
              schema: {$ref: 'decision.json'}
              examples:
                corridor: {$ref: 'examples/decision.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '503': {$ref: '#/components/responses/Unavailable'}
        '5XX': {$ref: '#/components/responses/Problem'}
  /v1/robots/{robot}/tasks/{task}/explore:
    parameters:
      - $ref: '#/components/parameters/robot'
      - $ref: '#/components/parameters/task'
    get:
      tags: [deciding]
      summary: The behaviour decision of a learning robot
      description: >-
        The greedy approach (least Q, or the policy's at risk r with `greedy=risk`) with the
        exploration rule applied: an approach whose outcomes are few or far apart is tried with a
        probability that grows with its urgency. `u1`, `u2` replace the daemon's random draws
        (tests and replays). `risk` is needed with `greedy=risk`, and only then.
      operationId: getV1RobotsRobotTasksTaskExplore
      parameters:
        - $ref: '#/components/parameters/state'
        - name: approaches
          in: query
          required: false
          description: candidate approaches in order, comma-separated (default the task's own)
          schema: {type: string}
          example: keep,tuck
        - name: greedy
          in: query
          required: false
          description: q (least expected time to go) or risk (the policy's at `risk`)
          schema: {enum: [q, risk], default: q}
        - name: risk
          in: query
          required: false
          description: the risk level, with greedy=risk
          schema: {type: number, minimum: 0, maximum: 1}
        - name: u1
          in: query
          required: false
          description: the first uniform draw, in [0, 1) (with u2)
          schema: {type: number, minimum: 0, exclusiveMaximum: 1}
        - name: u2
          in: query
          required: false
          description: the second uniform draw, in [0, 1) (with u1)
          schema: {type: number, minimum: 0, exclusiveMaximum: 1}
      responses:
        '200':
          description: The approach to run
          content:
            application/json:
              schema: {$ref: 'explore.json'}
              examples:
                corridor: {$ref: 'examples/explore.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '503': {$ref: '#/components/responses/Unavailable'}
        '5XX': {$ref: '#/components/responses/Problem'}
  /v1/robots/{robot}/tasks/{task}/policy:
    parameters:
      - $ref: '#/components/parameters/robot'
      - $ref: '#/components/parameters/task'
    get:
      tags: [deciding]
      summary: The whole-task policy at risk r
      description: One approach per state, from the start state, chosen for the least CVaR of the whole task's time at level r, with its figures and 95 % intervals.
      operationId: getV1RobotsRobotTasksTaskPolicy
      parameters:
        - $ref: '#/components/parameters/risk'
        - $ref: '#/components/parameters/deadline'
      responses:
        '200':
          description: The policy
          content:
            application/json:
              schema: {$ref: 'policy.json'}
              examples:
                corridor: {$ref: 'examples/policy.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '503': {$ref: '#/components/responses/Unavailable'}
        '5XX': {$ref: '#/components/responses/Problem'}
  /v1/robots/{robot}/tasks/{task}/risk-curve:
    parameters:
      - $ref: '#/components/parameters/robot'
      - $ref: '#/components/parameters/task'
    get:
      tags: [deciding]
      summary: Policies over a grid of r, with switch points
      description: The policy and its figures at `steps` risk levels evenly spaced in [0, 1], and each risk level where the policy changes (found by bisection).
      operationId: getV1RobotsRobotTasksTaskRiskCurve
      parameters:
        - name: steps
          in: query
          required: false
          description: grid points, ends included
          schema: {type: integer, minimum: 2, maximum: 1001, default: 21}
        - $ref: '#/components/parameters/deadline'
      responses:
        '200':
          description: The curve
          content:
            application/json:
              schema: {$ref: 'risk-curve.json'}
              examples:
                corridor: {$ref: 'examples/risk-curve.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '503': {$ref: '#/components/responses/Unavailable'}
        '5XX': {$ref: '#/components/responses/Problem'}
  /v1/robots/{robot}/tasks/{task}/history:
    parameters:
      - $ref: '#/components/parameters/robot'
      - $ref: '#/components/parameters/task'
    get:
      tags: [tasks]
      summary: The task's learning over time
      description: >-
        What a dashboard draws of the task's learning, from its whole log: points sampled every
        `stride` outcomes (at most 128; the stride doubles as the log grows), each with the
        counters, every pair's counted modes and Q, and the risk-optimal policy at r = 0, 0.5
        and 1; the events (modes made, merged, split, retired; drift; new definitions); and each
        pair's newest 256 durations. `since`, `limit` and `cursor` page the points.
      operationId: getV1RobotsRobotTasksTaskHistory
      parameters:
        - name: since
          in: query
          required: false
          description: only points and events at or after this time
          schema: {$ref: 'common.json#/$defs/timestamp'}
          example: '2026-12-16T10:00:00Z'
        - $ref: '#/components/parameters/limit'
        - {name: cursor, in: query, required: false, description: the next_cursor of the page before, schema: {type: string, pattern: '^[0-9]{1,16}$'}}
      responses:
        '200':
          description: The history
          content:
            application/json:
              schema: {$ref: 'history.json'}
              examples:
                corridor: {$ref: 'examples/history.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '5XX': {$ref: '#/components/responses/Problem'}
  /v1/tasks/{task}/fleet:
    parameters:
      - $ref: '#/components/parameters/task'
    get:
      tags: [tasks]
      summary: One task over the fleet
      description: >-
        Every robot that has the task (in robot order, paged), with its counters, drift events,
        and the risk-optimal policy from its start state at `risk` with its figures: what a
        robot-vs-robot comparison draws, in one request. The policies share the request's query budget: past it the remaining rows come without a policy and `complete` is false.
      operationId: getV1TasksTaskFleet
      parameters:
        - name: risk
          in: query
          required: false
          description: the risk level r in [0, 1]
          schema: {type: number, minimum: 0, maximum: 1, default: 1}
        - {name: limit, in: query, required: false, description: robots per page, schema: {type: integer, minimum: 1, maximum: 1000, default: 100}}
        - $ref: '#/components/parameters/cursor'
      responses:
        '200':
          description: The fleet's robots with the task
          content:
            application/json:
              schema: {$ref: 'fleet.json'}
              examples:
                corridor: {$ref: 'examples/fleet.json'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '503': {$ref: '#/components/responses/Unavailable'}
        '5XX': {$ref: '#/components/responses/Problem'}
  /v1/events:
    get:
      tags: [tasks]
      summary: Live changes (Server-Sent Events)
      description: >-
        A text/event-stream of what changes, as it is committed: `outcomes` (a task's new
        outcomes: its counters after them), `table-event` (a mode made, merged, split or retired,
        or a drift), `definition`, `deleted`, `history` (a history point's policies were searched: the history answer changed, the table did not); `reset` when changes were missed (the client then
        reloads). Each frame's id resumes the stream (Last-Event-ID); a comment every 15 s keeps
        idle proxies from closing it. At most --max-event-streams streams are open (503 beyond).
      operationId: getV1Events
      parameters:
        - {name: robot, in: query, required: false, description: only this robot's changes, schema: {$ref: 'common.json#/$defs/id'}}
        - {name: task, in: query, required: false, description: only this task's changes, schema: {$ref: 'common.json#/$defs/id'}}
        - {name: Last-Event-ID, in: header, required: false, description: the id of the last frame seen, schema: {type: string, maxLength: 64}}
      responses:
        '200':
          description: The stream; it ends when the client or the daemon closes it
          content:
            text/event-stream:
              schema: {type: string}
              example: "retry: 2000\n\nid: 1765879200000.7\nevent: outcomes\ndata: {\"robot\":\"pr2\",\"task\":\"corridor\",\"at\":\"2026-12-16T10:00:00.000Z\",\"outcomes\":601,\"entries\":17}\n\n"
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '503': {$ref: '#/components/responses/Unavailable'}
        '5XX': {$ref: '#/components/responses/Problem'}
  /v1/backup:
    get:
      tags: [operations]
      summary: A consistent copy of the whole database
      description: >-
        Admin only. The SQLite database as it was at one commit (every outcome acknowledged before
        the request is in it), taken while the daemon goes on serving and writing; it holds the
        log, tasks, snapshots, events and the tokens' hashes. `a3p backup --out FILE` writes it
        to a file; `a3pd --restore FILE` makes a database of it (docs/ops.md, "Backup and
        restore"). The copy is made before the first byte is sent (the daemon's folder needs room
        for it), then streamed; one backup at a time (409 while one is taken).
      operationId: getV1Backup
      responses:
        '200':
          description: The database file
          headers:
            A3p-Backup-Bytes: {description: the size of the copy (the body is chunked), schema: {type: integer, minimum: 0}}
            A3p-Backup-Last-Log-Id: {description: the newest outcome in the copy (0 for none), schema: {type: integer, minimum: 0}}
            A3p-Backup-Steps: {description: 'steps in the copy''s log (docs/api.md, "Words")', schema: {type: integer, minimum: 0}}
            A3p-Backup-Schema-Version: {description: the database schema version of the copy, schema: {type: integer, minimum: 1}}
            Content-Disposition: {description: 'a file name with the time of the copy: attachment; filename="a3p-20261216T101500Z.db"', schema: {type: string}}
          content:
            application/vnd.sqlite3:
              schema: {type: string, format: binary}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '409': {$ref: '#/components/responses/Conflict'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '5XX': {$ref: '#/components/responses/Problem'}
  /v1/tokens:
    post:
      tags: [tokens]
      summary: Make a token
      description: Admin only. The secret is in this answer and nowhere else (the daemon keeps its SHA-256).
      operationId: postV1Tokens
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: 'token-request.json'}
            example: {role: 'robot:pr2', name: pr2-lab}
      responses:
        '201':
          description: Made
          content:
            application/json:
              schema: {$ref: 'token.json'}
              example: {id: 3f2a9c41d0b7, role: 'robot:pr2', name: pr2-lab, created_at: '2026-12-15T21:10:10.845Z', token: a3p_4qJm9XWf0n8sVt2Lb6PzK1cRy7Ue3Hd5Ao0GiXw3Tb9}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '5XX': {$ref: '#/components/responses/Problem'}
    get:
      tags: [tokens]
      summary: The tokens, without their secrets
      description: Admin only. Every token made, revoked ones with their revocation time.
      operationId: getV1Tokens
      responses:
        '200':
          description: The tokens
          content:
            application/json:
              schema: {$ref: 'token-list.json'}
              example: {tokens: [{id: 3f2a9c41d0b7, role: 'robot:pr2', name: pr2-lab, created_at: '2026-12-15T21:10:10.845Z'}]}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '5XX': {$ref: '#/components/responses/Problem'}
  /v1/tokens/{id}:
    parameters:
      - {name: id, in: path, required: true, description: the token's id (GET /v1/tokens), schema: {type: string, pattern: '^[0-9a-f]{12}$'}, example: 3f2a9c41d0b7}
    delete:
      tags: [tokens]
      summary: Revoke a token
      description: Admin only. Refused from the next request on; the last admin token cannot be revoked.
      operationId: deleteV1TokensId
      responses:
        '204':
          description: Revoked
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '4XX': {$ref: '#/components/responses/Problem'}
        '5XX': {$ref: '#/components/responses/Problem'}
