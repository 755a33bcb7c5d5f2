openapi: 3.1.0
info:
  title: Clausal
  version: 0.1.0
  description: |
    Train and serve interpretable reinforcement-learning agents built on Regression Tsetlin Machines.
    Every error has the body `{"error": {"code", "message"}}`. With a token configured, every `/v1`
    route but `/v1/health` needs `Authorization: Bearer <token>` (WebSocket clients may pass
    `?token=`). Lists answer `{"items": [...], "next_cursor": "..." | null}` and take `limit`
    (1..=1000) and `cursor`.
servers:
  - url: http://127.0.0.1:8080
security:
  - bearer: []
  - {}
paths:
  /v1/health:
    get:
      operationId: health
      summary: Liveness and a count of agents (never needs a token).
      security: []
      responses:
        "200":
          description: The server is up.
          content:
            application/json:
              schema:
                type: object
                required: [status, version, agents, storage]
                properties:
                  status: {type: string, enum: [ok, degraded], description: "degraded: some writes could not be stored (see storage and reason); the server still answers."}
                  version: {type: string}
                  agents: {type: integer, minimum: 0}
                  storage:
                    type: object
                    required: [failed_writes, unsaved_checkpoints]
                    properties:
                      failed_writes: {type: integer, minimum: 0}
                      unsaved_checkpoints: {type: integer, minimum: 0}
                  reason: {type: string, description: What failed last (only when degraded).}
  /v1/environments:
    get:
      operationId: listEnvironments
      summary: The embedded environments and how they describe themselves.
      parameters: [{$ref: "#/components/parameters/limit"}, {$ref: "#/components/parameters/cursor"}]
      responses:
        "200":
          description: A page of environments.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/EnvironmentPage"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "422": {$ref: "#/components/responses/Invalid"}
  /v1/presets:
    get:
      operationId: listPresets
      summary: Named agent configurations.
      parameters: [{$ref: "#/components/parameters/limit"}, {$ref: "#/components/parameters/cursor"}]
      responses:
        "200":
          description: A page of presets.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/PresetPage"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "422": {$ref: "#/components/responses/Invalid"}
  /v1/agents:
    post:
      operationId: createAgent
      summary: Create an agent from a preset, a full config, or a preset with a merge-patch config.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/CreateAgent"}
      responses:
        "201":
          description: The new agent, with its resolved configuration.
          headers: {Location: {$ref: "#/components/headers/AgentLocation"}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Agent"}
        "400": {$ref: "#/components/responses/Malformed"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/Invalid"}
        "429": {$ref: "#/components/responses/OverCapacity"}
        "503": {$ref: "#/components/responses/Unavailable"}
    get:
      operationId: listAgents
      summary: Every agent, in creation order.
      parameters:
        - {$ref: "#/components/parameters/limit"}
        - {$ref: "#/components/parameters/cursor"}
        - name: sweep
          in: query
          description: Only the trial agents of this sweep.
          schema: {type: string}
        - name: status
          in: query
          description: Only agents with this status now.
          schema: {$ref: "#/components/schemas/Status"}
        - name: env
          in: query
          description: Only agents of this environment (its exact id, e.g. CartPole-v1).
          schema: {type: string}
      responses:
        "200":
          description: A page of agents (without their configurations).
          content:
            application/json:
              schema: {$ref: "#/components/schemas/AgentPage"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "422": {$ref: "#/components/responses/Invalid"}
  /v1/agents/{id}:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: getAgent
      summary: One agent with configuration, status and progress.
      responses:
        "200":
          description: The agent.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Agent"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
    delete:
      operationId: deleteAgent
      summary: Stop (if training) and remove an agent.
      responses:
        "204": {description: Deleted.}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
  /v1/agents/{id}/train:
    parameters: [{$ref: "#/components/parameters/id"}]
    post:
      operationId: trainAgent
      summary: Start a training request; the agent becomes queued, then training.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/TrainRequest"}
      responses:
        "202": {$ref: "#/components/responses/AgentAccepted"}
        "400": {$ref: "#/components/responses/Malformed"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /v1/agents/{id}/pause:
    parameters: [{$ref: "#/components/parameters/id"}]
    post:
      operationId: pauseAgent
      summary: Pause a queued or training agent at its next step boundary (an agent already paused answers 200 and stays as it is, so a retry is safe).
      responses:
        "200": {$ref: "#/components/responses/AgentUnchanged"}
        "202": {$ref: "#/components/responses/AgentAccepted"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
  /v1/agents/{id}/resume:
    parameters: [{$ref: "#/components/parameters/id"}]
    post:
      operationId: resumeAgent
      summary: Resume a paused agent.
      responses:
        "202": {$ref: "#/components/responses/AgentAccepted"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
  /v1/agents/{id}/stop:
    parameters: [{$ref: "#/components/parameters/id"}]
    post:
      operationId: stopAgent
      summary: Stop a queued, training or paused agent (an agent already stopped answers 200 and stays as it is, so a retry is safe).
      responses:
        "200": {$ref: "#/components/responses/AgentUnchanged"}
        "202": {$ref: "#/components/responses/AgentAccepted"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
  /v1/agents/{id}/episodes:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: listEpisodes
      summary: Training episodes, oldest first.
      parameters: [{$ref: "#/components/parameters/limit"}, {$ref: "#/components/parameters/cursor"}]
      responses:
        "200":
          description: A page of episodes.
          content:
            application/json:
              schema:
                type: object
                required: [items, next_cursor]
                properties:
                  items: {type: array, items: {$ref: "#/components/schemas/Episode"}}
                  next_cursor: {type: [string, "null"]}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "422": {$ref: "#/components/responses/Invalid"}
  /v1/agents/{id}/evaluations:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: listEvaluations
      summary: Greedy evaluations made during training, oldest first.
      parameters: [{$ref: "#/components/parameters/limit"}, {$ref: "#/components/parameters/cursor"}]
      responses:
        "200":
          description: A page of evaluations.
          content:
            application/json:
              schema:
                type: object
                required: [items, next_cursor]
                properties:
                  items: {type: array, items: {$ref: "#/components/schemas/Evaluation"}}
                  next_cursor: {type: [string, "null"]}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "422": {$ref: "#/components/responses/Invalid"}
  /v1/agents/{id}/evaluate:
    parameters: [{$ref: "#/components/parameters/id"}]
    post:
      operationId: evaluateAgent
      summary: Run greedy episodes on the latest policy snapshot (off the async runtime).
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              required: [episodes]
              properties:
                episodes: {type: integer, minimum: 1, maximum: 1000}
                seed: {type: integer, minimum: 0, maximum: 18446744073709551615}
                policy: {type: string, enum: [full, compact], default: full, description: The agent's served policy, or its compact rule policy.}
      responses:
        "408": {$ref: "#/components/responses/Timeout"}
        "409": {$ref: "#/components/responses/Conflict"}
        "200":
          description: The evaluation, with every episode's return.
          content:
            application/json:
              schema:
                allOf:
                  - {$ref: "#/components/schemas/Evaluation"}
                  - type: object
                    required: [returns, seed, policy]
                    properties:
                      returns: {type: array, items: {type: number}}
                      seed: {type: integer}
                      policy: {type: string, enum: [full, compact]}
        "400": {$ref: "#/components/responses/Malformed"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /v1/agents/{id}/act:
    parameters: [{$ref: "#/components/parameters/id"}]
    post:
      operationId: act
      summary: The greedy action for an observation, all Q-values, and optionally the clauses behind them.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              required: [observation]
              properties:
                observation:
                  type: array
                  description: "The environment's observation, float32 values (CartPole 4, MountainCar 2); one of another length is refused with 409 env_mismatch."
                  minItems: 2
                  maxItems: 4
                  items: {type: number, minimum: -3.4028234663852886e38, maximum: 3.4028234663852886e38}
                explain: {type: boolean, default: false}
                explain_top: {type: integer, minimum: 1, maximum: 1000, default: 5, description: "With explain: at most this many clauses per action (the fewest that carry 80 % of its vote)."}
                policy: {type: string, enum: [full, compact], default: full}
      responses:
        "200":
          description: The decision of the full agent, or of its compact policy (policy = compact).
          content:
            application/json:
              schema:
                oneOf:
                  - {$ref: "#/components/schemas/Decision"}
                  - {$ref: "#/components/schemas/CompactDecision"}
        "409": {$ref: "#/components/responses/Conflict"}
        "400": {$ref: "#/components/responses/Malformed"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /v1/agents/{id}/policy:
    parameters: [{$ref: "#/components/parameters/id"}]
    post:
      operationId: buildPolicy
      summary: Distil the agent's served policy into a compact rule policy (synchronous, a few seconds, off the async runtime).
      requestBody:
        required: false
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              properties:
                max_rules_per_action: {type: integer, minimum: 1, maximum: 1000, default: 10}
                max_conditions: {type: integer, minimum: 1, maximum: 1000, default: 4}
                min_interval_share: {type: number, minimum: 0, exclusiveMaximum: 0.5, default: 0.02, description: "The narrowest interval a rule may give a feature, as a share of the feature's range over the distillation's rollouts (no slivers)."}
                seed: {type: integer, minimum: 0, maximum: 18446744073709551615, description: Seed of the distillation's rollouts (default the agent's seed).}
      responses:
        "200":
          description: The compact policy, now kept with the agent.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/CompactPolicy"}
        "400": {$ref: "#/components/responses/Malformed"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "408": {$ref: "#/components/responses/Timeout"}
        "409": {$ref: "#/components/responses/Conflict"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
    get:
      operationId: getPolicy
      summary: The agent's compact policy, as JSON or as dependency-free source code.
      parameters:
        - name: format
          in: query
          schema: {type: string, enum: [json, python, rust], default: json}
      responses:
        "200":
          description: The policy (JSON), or a module with act(observation) -> action (text/x-python, text/x-rust).
          content:
            application/json:
              schema: {$ref: "#/components/schemas/CompactPolicy"}
            text/x-python: {schema: {type: string}}
            text/x-rust: {schema: {type: string}}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {description: "The agent has no compact policy yet (code no_policy, as on every route that needs one).", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
        "422": {$ref: "#/components/responses/Invalid"}
  /v1/agents/{id}/prune:
    parameters: [{$ref: "#/components/parameters/id"}]
    post:
      operationId: pruneAgent
      summary: "Prune the agent's served policy to at most max_clauses clauses in all (synchronous, seconds, off the async runtime): a new agent derived from it, with the same environment and encoder, whose kept clauses are re-weighted to act as the parent does."
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              required: [max_clauses]
              properties:
                max_clauses: {type: integer, minimum: 1, maximum: 18446744073709551615, description: "Clauses the pruned agent keeps over all its machines: at least one per machine (per-action RTMs: the number of actions; dueling: 2), at most the agent's clauses; another budget is 422."}
                seed: {type: integer, minimum: 0, maximum: 18446744073709551615, description: Seed of the pruning's rollouts (default the agent's seed).}
                name: {type: [string, "null"], minLength: 1, maxLength: 64, description: "The new agent's name."}
                fine_tune_steps: {type: integer, minimum: 1, maximum: 100000000, description: "Fine-tuning: the new agent starts a training job of this many environment steps at once (its clauses learn on; with selection.keep_best it serves a new policy only if one evaluates better)."}
      responses:
        "201":
          description: The pruned agent (derived_from names the parent; pruning holds the report).
          headers: {Location: {$ref: "#/components/headers/AgentLocation"}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Agent"}
        "400": {$ref: "#/components/responses/Malformed"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "408": {$ref: "#/components/responses/Timeout"}
        "409": {description: "The agent learned nothing yet (nothing_learned), is an MLP (not_interpretable), or its remote environment has no client (no_environment).", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
        "413": {$ref: "#/components/responses/TooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/Invalid"}
        "429": {$ref: "#/components/responses/OverCapacity"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /v1/agents/{id}/clauses:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: clauses
      summary: Clause summaries per action (rules, literals, weights, recent firing counts) and literal importance.
      parameters:
        - name: action
          in: query
          description: "One of the agent's actions, by index or name; another is refused with 409 env_mismatch."
          schema: {type: string, minLength: 1}
        - name: limit
          in: query
          schema: {type: integer, minimum: 1, maximum: 1000, default: 20}
        - name: sort
          in: query
          schema: {type: string, enum: [weight, fired], default: weight}
      responses:
        "200":
          description: The summaries.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/ClauseReport"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /v1/agents/{id}/rollout:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: rollout
      summary: One greedy episode's frames (state, action, Q-values, fired clauses) for replay.
      parameters:
        - name: seed
          in: query
          schema: {type: integer, minimum: 0, maximum: 18446744073709551615}
      responses:
        "200":
          description: The episode.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Rollout"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /v1/agents/{id}/policy-map.svg:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: policyMap
      summary: >-
        A policy map as an SVG image: the action the served (or compact) policy chooses over a grid of
        two observation features, every other feature held at its median along one greedy episode,
        with that episode's trajectory drawn over it. Without x and y, the two features the policy is
        most sensitive to (the share of values across a feature's range that change its action at
        states along the episode). The root element's data-x and data-y name the features drawn.
      parameters:
        - {name: x, in: query, description: The horizontal feature's name (with y)., schema: {type: string}}
        - {name: y, in: query, description: The vertical feature's name (with x)., schema: {type: string}}
        - {name: policy, in: query, schema: {type: string, enum: [full, compact], default: full}}
        - {name: resolution, in: query, description: Grid cells per axis., schema: {type: integer, minimum: 2, maximum: 128, default: 48}}
        - {name: seed, in: query, description: The episode's seed (default the agent's first evaluation seed)., schema: {type: integer, minimum: 0, maximum: 18446744073709551615}}
      responses:
        "200":
          description: The image.
          content:
            image/svg+xml:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /v1/agents/{id}/stream:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: agentStream
      summary: WebSocket stream of one agent's events (see x-websocket-events).
      parameters:
        - {$ref: "#/components/parameters/wsUpgrade"}
        - {$ref: "#/components/parameters/wsConnection"}
        - {$ref: "#/components/parameters/wsVersion"}
        - {$ref: "#/components/parameters/wsKey"}
      responses:
        "101": {description: Switching to the WebSocket protocol; text frames carry Event objects.}
        "400": {$ref: "#/components/responses/NotWebSocket"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
      x-websocket-events: {$ref: "#/components/schemas/Event"}
  /v1/agents/{id}/env:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: agentEnvironment
      summary: WebSocket a remote environment's client attaches to (see x-websocket-messages and docs/remote-environments.md).
      description: |
        The server drives: it sends `hello` on connect, then `reset` and `step` requests (each with an
        `id` and the client-side environment `env`: 0 for training, 1 for evaluations, rollouts and
        policy builds, always reset with a seed), and the agent's `status` events. The client answers each
        request with `reset_result` or `step_result` echoing its id. A frame that is not JSON, of an
        unknown type, malformed, not the answer awaited, or whose observation does not fit (length,
        non-finite values) gets an `error` frame and changes nothing; the request still waits for a
        valid answer until the declaration's `timeout_ms`, after which the client is sent an `error`
        of code `timeout`, disconnected, and the agent paused. One client at a time per agent.
      parameters:
        - {$ref: "#/components/parameters/wsUpgrade"}
        - {$ref: "#/components/parameters/wsConnection"}
        - {$ref: "#/components/parameters/wsVersion"}
        - {$ref: "#/components/parameters/wsKey"}
      responses:
        "101": {description: Switching to the WebSocket protocol; text frames carry RemoteServerMessage and RemoteClientMessage objects.}
        "400": {$ref: "#/components/responses/NotWebSocket"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
      x-websocket-messages:
        server: {$ref: "#/components/schemas/RemoteServerMessage"}
        client: {$ref: "#/components/schemas/RemoteClientMessage"}
  /v1/agents/{id}/export:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: exportAgent
      summary: One self-contained file (checkpoint with configuration, plus history) to import elsewhere.
      responses:
        "200":
          description: The export file (served as an attachment).
          content:
            application/json:
              schema: {$ref: "#/components/schemas/ExportFile"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /v1/agents/import:
    post:
      operationId: importAgent
      summary: A new agent (new id) from an export file; a corrupt, truncated or foreign file changes nothing.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/ExportFile"}
      responses:
        "201":
          description: The imported agent.
          headers: {Location: {$ref: "#/components/headers/AgentLocation"}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Agent"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "422": {$ref: "#/components/responses/Invalid"}
        "429": {$ref: "#/components/responses/OverCapacity"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /v1/sweeps:
    post:
      operationId: createSweep
      summary: Start a sweep (settings × seeds); every trial runs as an agent tagged with the sweep.
      description: |
        A setting is one explicit setting × one grid point × one random sample (each part optional); a
        trial is a setting × a seed. Paths such as `approximator.tm.clauses` address the agent
        configuration (the base preset merged with the base config). Every value is applied and
        validated before anything runs; an error's message starts with the spec path that is wrong.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/SweepSpec"}
      responses:
        "202":
          description: The sweep with every trial (pending, or submitted on Slurm); its scheduler runs them on the worker slots or follows the cluster's job.
          headers: {Location: {$ref: "#/components/headers/SweepLocation"}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Sweep"}
        "400": {$ref: "#/components/responses/Malformed"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
    get:
      operationId: listSweeps
      summary: Every sweep, in creation order, with its progress.
      parameters: [{$ref: "#/components/parameters/limit"}, {$ref: "#/components/parameters/cursor"}]
      responses:
        "200":
          description: A page of sweeps.
          content:
            application/json:
              schema:
                type: object
                required: [items, next_cursor]
                properties:
                  items: {type: array, items: {$ref: "#/components/schemas/SweepSummary"}}
                  next_cursor: {type: [string, "null"]}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "422": {$ref: "#/components/responses/Invalid"}
  /v1/sweeps/{id}:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: getSweep
      summary: One sweep with its spec, settings, trials and results table.
      parameters:
        - name: curves
          in: query
          description: Include each finished trial's learning curve (at most 200 points).
          schema: {type: boolean, default: false}
      responses:
        "200":
          description: The sweep.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Sweep"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "422": {$ref: "#/components/responses/Invalid"}
    delete:
      operationId: deleteSweep
      summary: Cancel (if running) and remove a sweep with its trial agents.
      responses:
        "204": {description: Deleted.}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
  /v1/sweeps/{id}/cancel:
    parameters: [{$ref: "#/components/parameters/id"}]
    post:
      operationId: cancelSweep
      summary: Cancel a running sweep; running trials stop and the rest never start (then status cancelled).
      responses:
        "202":
          description: The sweep; it becomes cancelled once its scheduler has stopped the trials.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Sweep"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
  /v1/stream:
    get:
      operationId: stream
      summary: WebSocket stream of every agent's events (see x-websocket-events).
      parameters:
        - {$ref: "#/components/parameters/wsUpgrade"}
        - {$ref: "#/components/parameters/wsConnection"}
        - {$ref: "#/components/parameters/wsVersion"}
        - {$ref: "#/components/parameters/wsKey"}
      responses:
        "101": {description: Switching to the WebSocket protocol; text frames carry Event objects.}
        "400": {$ref: "#/components/responses/NotWebSocket"}
        "401": {$ref: "#/components/responses/Unauthorized"}
      x-websocket-events: {$ref: "#/components/schemas/Event"}
  /metrics:
    get:
      operationId: metrics
      summary: >-
        Prometheus metrics, in the OpenMetrics text format to a scraper whose Accept header prefers it
        (Prometheus's does) and in the classic text format (0.0.4) otherwise: requests and a latency histogram by method,
        route and status (timeouts and panics included), agents by status, each agent's steps,
        episodes, steps/s and latest evaluation return, environment steps, store failures and queued
        writes, blocking slots in use. With a token configured it needs the API token or the
        server's metrics token (--metrics-token), unless the server was started with --public-metrics.
      responses:
        "200":
          description: OpenMetrics or the Prometheus text format, as negotiated.
          content:
            application/openmetrics-text:
              schema: {type: string}
            text/plain:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
components:
  securitySchemes:
    bearer: {type: http, scheme: bearer}
  headers:
    AgentLocation:
      description: "The new agent's path, /v1/agents/{id}."
      schema: {type: string}
    SweepLocation:
      description: "The new sweep's path, /v1/sweeps/{id}."
      schema: {type: string}
    RetryAfter:
      description: Seconds after which the request may be tried again (a fixed, short wait).
      schema: {type: integer}
  parameters:
    wsUpgrade:
      name: Upgrade
      in: header
      required: true
      description: The WebSocket handshake (RFC 6455 §4.1), in any case.
      schema: {type: string, pattern: "^[Ww][Ee][Bb][Ss][Oo][Cc][Kk][Ee][Tt]$"}
    wsConnection:
      name: Connection
      in: header
      required: true
      description: A list of connection options that includes upgrade (in any case).
      schema: {type: string, pattern: "^(.*,)?[ \\t]*[Uu][Pp][Gg][Rr][Aa][Dd][Ee][ \\t]*(,.*)?$"}
    wsVersion:
      name: Sec-WebSocket-Version
      in: header
      required: true
      schema: {type: string, enum: ["13"]}
    wsKey:
      name: Sec-WebSocket-Key
      in: header
      required: true
      description: A nonce of 16 bytes in base64.
      schema: {type: string, pattern: "^[A-Za-z0-9+/]{21}[AQgw]==$"}
    id:
      name: id
      in: path
      required: true
      schema: {type: string}
    limit:
      name: limit
      in: query
      schema: {type: integer, minimum: 1, maximum: 1000, default: 100}
    cursor:
      name: cursor
      in: query
      description: "The next_cursor of the previous page, passed back unchanged (opaque, URL-safe base64). Agent and sweep lists continue after the last item returned, even if it has been deleted since; another cursor is 422."
      schema: {type: string, pattern: "^[A-Za-z0-9_-]{1,200}$"}
  responses:
    Malformed:
      description: The body is not valid JSON.
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Unauthorized:
      description: A token is configured and the request lacks it or has a wrong one.
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    NotFound:
      description: No such agent or route.
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Conflict:
      description: "The agent's status does not allow this (code invalid_state), it has no clauses (not_interpretable), no compact policy (no_policy), its remote environment has no client connected (no_environment), it is not remote (not_remote, on /env), or its remote environment already has a client (environment_connected)."
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    TooLarge:
      description: The body is over the size limit.
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    UnsupportedMediaType:
      description: The body is not declared as application/json.
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Invalid:
      description: A value is out of range, of the wrong type or unknown (invalid_value, invalid_config, unknown_preset).
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    OverCapacity:
      description: The server hosts as many agents as it may.
      headers: {Retry-After: {$ref: "#/components/headers/RetryAfter"}}
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Unavailable:
      description: Too many CPU-heavy requests at once, or shutting down.
      headers: {Retry-After: {$ref: "#/components/headers/RetryAfter"}}
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Timeout:
      description: The request took longer than the server's request timeout.
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    NotWebSocket:
      description: The request is not a WebSocket handshake.
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    AgentAccepted:
      description: Accepted; the command takes effect at the next step boundary.
      content: {application/json: {schema: {$ref: "#/components/schemas/Agent"}}}
    AgentUnchanged:
      description: The agent already is where the command leads (a repeated pause or stop); nothing changed.
      content: {application/json: {schema: {$ref: "#/components/schemas/Agent"}}}
  schemas:
    Error:
      type: object
      required: [error]
      properties:
        error:
          type: object
          required: [code, message]
          properties:
            code: {$ref: "#/components/schemas/ErrorCode"}
            message: {type: string}
    ErrorCode:
      type: string
      description: "What went wrong, for programs (docs/api.md#error-codes has the catalogue: each code's status and meaning)."
      enum: [bad_request, body_too_large, corrupt_checkpoint, env_mismatch, environment_connected, executor_unavailable, internal, invalid_config, invalid_import, invalid_state, invalid_sweep, invalid_value, malformed_json, method_not_allowed, no_environment, no_policy, not_found, not_interpretable, not_remote, nothing_learned, storage_failed, timeout, too_many_agents, unauthorized, unknown_preset, unavailable, unsupported_media_type, websocket_required]
    Feature:
      type: object
      required: [name, unit, low, high]
      properties:
        name: {type: string}
        unit: {type: string}
        low: {type: [number, "null"]}
        high: {type: [number, "null"]}
    Environment:
      type: object
      required: [name, family, observations, actions, max_episode_steps, solved_threshold, win, reward_per_step]
      properties:
        name: {type: string}
        family: {type: string}
        observations: {type: array, items: {$ref: "#/components/schemas/Feature"}}
        actions: {type: array, items: {type: string}}
        max_episode_steps: {type: integer}
        solved_threshold: {type: number}
        win: {type: string, enum: [reach_time_limit, reach_goal]}
        reward_per_step: {type: number}
    EnvironmentPage:
      type: object
      required: [items, next_cursor]
      properties:
        items: {type: array, items: {$ref: "#/components/schemas/Environment"}}
        next_cursor: {type: [string, "null"]}
    EnvName:
      type: string
      enum: [CartPole-v1, CartPole-v0, MountainCar-v0, Acrobot-v1]
    AgentConfig:
      type: object
      description: |
        The agent configuration (see `clausal train --print-config`): env, seed, gamma, approximator
        (kind rtm | iw_rtm | multi_output with encoder, tm and q_range; dueling with encoder, tm (the
        advantage bank), q_range and value (the value machine), advantage_range; or kind mlp), replay (uniform |
        prioritized), exploration (constant | exponential | stretched_exponential | linear), training
        (cadence, n-step, target sync, double Q) and eval_seed. Unknown fields are rejected.
      additionalProperties: false
      required: [env, approximator]
      properties:
        env:
          description: An embedded environment's Gymnasium id, or (with remote) the remote environment's name.
          anyOf:
            - {$ref: "#/components/schemas/EnvName"}
            - {type: string, pattern: "^[A-Za-z0-9_.-]{1,64}(/[A-Za-z0-9_.-]{1,64})*$"}
        remote: {$ref: "#/components/schemas/RemoteDecl"}
        seed: {type: integer, minimum: 0}
        gamma: {type: number}
        approximator: {type: object, required: [kind], properties: {kind: {type: string, enum: [rtm, iw_rtm, multi_output, dueling, mlp]}}}
        replay: {type: object, required: [kind], properties: {kind: {type: string, enum: [uniform, prioritized]}}}
        exploration: {type: object, required: [kind], properties: {kind: {type: string, enum: [constant, exponential, stretched_exponential, linear]}}}
        training: {type: object}
        eval_seed: {type: integer, minimum: 0}
        selection:
          type: object
          additionalProperties: false
          description: What evaluations decide (off by default).
          properties:
            keep_best: {type: boolean, description: Serve the policy of the best evaluation so far (strictly better replaces it).}
            stop_when_solved: {type: boolean, description: End a training request as finished when an evaluation reaches the threshold.}
            threshold: {type: [number, "null"], description: The mean return that counts as solved (default the environment's).}
            eval_every: {type: integer, minimum: 1, description: "With keep_best or stop_when_solved, evaluate every this many episodes (of the request's eval_episodes each) when a training request sets no eval_every of its own (default 10)."}
            confirm_episodes: {type: integer, minimum: 0, maximum: 1000, description: "With keep_best, an evaluation that beats the best is confirmed over this many more episodes on seeds of their own (eval_seed + 2000000 on) and replaces the best only if its confirmation beats the best's; a confirmation stops as soon as it can no longer beat it (default 0, none)."}
    RemoteDecl:
      type: object
      description: "A remote environment, stepped by a client over GET /v1/agents/{id}/env instead of an embedded simulator."
      additionalProperties: false
      required: [observations, actions]
      properties:
        observations:
          type: array
          minItems: 1
          maxItems: 1024
          items:
            type: object
            additionalProperties: false
            required: [name]
            properties:
              name: {type: string, pattern: "^[A-Za-z0-9_.-]{1,64}$"}
              unit: {type: [string, "null"], maxLength: 64}
              low: {type: [number, "null"], description: Lower bound; null or absent when unbounded.}
              high: {type: [number, "null"], description: Upper bound; null or absent when unbounded.}
        actions: {type: array, minItems: 2, maxItems: 256, items: {type: string, pattern: "^[A-Za-z0-9_.-]{1,64}$"}, description: "Action names of a Discrete(n) space, indexed by action."}
        max_episode_steps: {type: [integer, "null"], minimum: 1, maximum: 4294967295, description: The server truncates episodes at this many steps.}
        solved_threshold: {type: [number, "null"], description: Mean return that counts as solved.}
        win: {type: [string, "null"], enum: [reach_time_limit, reach_goal, reach_threshold, null], description: "What counts as a win (default: a return of at least solved_threshold)."}
        reward_per_step: {type: [number, "null"], description: "A constant reward per step; with max_episode_steps it lets a Tsetlin preset derive its Q range (eq. 4.1), otherwise give approximator.q_range."}
        timeout_ms: {type: integer, minimum: 1, maximum: 600000, default: 30000, description: How long the server waits for each answer before it disconnects the client and pauses the agent.}
    RemoteServerMessage:
      description: A frame the server sends on the remote-environment WebSocket.
      oneOf:
        - type: object
          required: [type, agent, spec, timeout_ms]
          properties:
            type: {type: string, const: hello}
            agent: {type: string}
            spec: {$ref: "#/components/schemas/RemoteDecl"}
            timeout_ms: {type: integer}
        - type: object
          required: [type, id, env, seed]
          properties:
            type: {type: string, const: reset}
            id: {type: integer}
            env: {type: integer, description: "The client-side environment: 0 training, 1 greedy episodes."}
            seed: {type: [integer, "null"], description: "Reset with this seed, or (null) continue the environment's own random stream."}
        - type: object
          required: [type, id, env, action]
          properties:
            type: {type: string, const: step}
            id: {type: integer}
            env: {type: integer}
            action: {type: integer}
        - type: object
          required: [type, status]
          properties:
            type: {type: string, const: status}
            status: {$ref: "#/components/schemas/Status"}
            allowed: {type: array, items: {type: string, enum: [train, pause, resume, stop]}}
            reason: {type: [string, "null"]}
            episodes: {type: integer}
            steps: {type: integer}
        - type: object
          required: [type, code, message]
          properties:
            type: {type: string, const: error}
            code: {type: string, enum: [invalid_json, unknown_message, invalid_frame, unexpected_reply, invalid_observation, timeout]}
            message: {type: string}
            id: {type: [integer, "null"], description: The request still awaiting an answer, if any.}
    RemoteClientMessage:
      description: A frame a remote environment's client sends (other fields, such as Gymnasium's info, are ignored).
      oneOf:
        - type: object
          required: [type, id, observation]
          properties:
            type: {type: string, const: reset_result}
            id: {type: integer}
            env: {type: integer}
            observation: {type: array, items: {type: number}}
        - type: object
          required: [type, id, observation, reward, terminated, truncated]
          properties:
            type: {type: string, const: step_result}
            id: {type: integer}
            env: {type: integer}
            observation: {type: array, items: {type: number}}
            reward: {type: number}
            terminated: {type: boolean}
            truncated: {type: boolean}
    Preset:
      type: object
      required: [name, description, config]
      properties:
        name: {type: string}
        description: {type: string}
        config: {$ref: "#/components/schemas/AgentConfig"}
    PresetPage:
      type: object
      required: [items, next_cursor]
      properties:
        items: {type: array, items: {$ref: "#/components/schemas/Preset"}}
        next_cursor: {type: [string, "null"]}
    CreateAgent:
      type: object
      additionalProperties: false
      description: A preset, a full config, or a preset with a partial config merged into it (JSON merge patch).
      anyOf:
        - required: [preset]
        - required: [config]
          properties:
            config: {$ref: "#/components/schemas/AgentConfig"}
      properties:
        name: {type: string, minLength: 1, maxLength: 64}
        preset: {$ref: "#/components/schemas/PresetName"}
        config: {type: object}
    Status:
      type: string
      enum: [created, queued, training, paused, finished, stopped, failed]
    TrainRequest:
      description: "Exactly one of episodes or steps. Without eval_every (or 0), an agent whose selection keeps its best policy or stops when solved evaluates on its own selection cadence; otherwise it evaluates only at the end."
      oneOf:
        - type: object
          additionalProperties: false
          required: [episodes]
          properties:
            episodes: {type: integer, minimum: 1, maximum: 100000000}
            eval_every: {type: integer, minimum: 0}
            eval_episodes: {type: integer, minimum: 1, maximum: 1000, default: 20}
        - type: object
          additionalProperties: false
          required: [steps]
          properties:
            steps: {type: integer, minimum: 1, maximum: 100000000}
            eval_every: {type: integer, minimum: 0}
            eval_episodes: {type: integer, minimum: 1, maximum: 1000, default: 20}
    PresetName:
      type: string
      description: "A preset's name (GET /v1/presets lists them with their configurations). auto-tm is derived from the environment the request's config names (env, and remote for a remote one; CartPole-v1 when it names none)."
      enum: [auto-tm, cartpole-tm, mountaincar-tm, cartpole-dqn, mountaincar-dqn, acrobot-dqn, cartpole-thesis-rtm-er, cartpole-thesis-rtm-per, cartpole-thesis-iwrtm-er, cartpole-thesis-iwrtm-per, mountaincar-thesis-rtm-er, mountaincar-thesis-rtm-per, mountaincar-thesis-iwrtm-er, mountaincar-thesis-iwrtm-per]
    Agent:
      type: object
      required: [id, name, preset, env, approximator, status, allowed, reason, created_at, progress, derived_from]
      properties:
        id: {type: string}
        name: {type: [string, "null"]}
        preset: {type: [string, "null"]}
        env: {type: string}
        approximator: {type: string, enum: [rtm, iw_rtm, multi_output, dueling, mlp]}
        status: {$ref: "#/components/schemas/Status"}
        allowed:
          type: array
          description: The lifecycle commands (POST …/train, …/pause, …/resume, …/stop) its status allows now.
          items: {type: string, enum: [train, pause, resume, stop]}
        remote:
          type: object
          description: Present for an agent of a remote environment.
          required: [connected]
          properties:
            connected: {type: boolean, description: "Whether a client is attached to GET /v1/agents/{id}/env now."}
        reason: {type: [string, "null"]}
        created_at: {type: string, format: date-time, description: "RFC 3339 in UTC, e.g. 2026-12-13T12:21:38.123Z."}
        policy:
          description: A summary of its compact policy, if one was built (GET …/policy has it whole).
          oneOf:
            - type: object
              required: [built_at_episode, rules, fidelity]
              properties:
                built_at_episode: {type: integer}
                rules: {type: integer}
                fidelity: {type: number}
            - {type: "null"}
        derived_from: {type: [string, "null"], description: "The agent this one was pruned from (POST …/prune), if it was."}
        pruning: {$ref: "#/components/schemas/PruneReport"}
        sweep:
          description: The sweep trial this agent runs, if any.
          oneOf:
            - {type: object, required: [sweep, trial], properties: {sweep: {type: string}, trial: {type: integer}}}
            - {type: "null"}
        progress:
          type: object
          required: [episodes, steps, steps_per_s, last_evaluation, best_evaluation, job]
          properties:
            episodes: {type: integer}
            steps: {type: integer}
            steps_per_s: {type: number}
            last_evaluation:
              oneOf:
                - {$ref: "#/components/schemas/Evaluation"}
                - {type: "null"}
            best_evaluation:
              description: With selection.keep_best, the evaluation of the policy the agent serves.
              oneOf:
                - {$ref: "#/components/schemas/Evaluation"}
                - {type: "null"}
            job:
              oneOf:
                - {$ref: "#/components/schemas/TrainRequest"}
                - {type: "null"}
        config: {$ref: "#/components/schemas/AgentConfig"}
    PruneReport:
      type: object
      description: What the pruning that made a pruned agent did (present on pruned agents only).
      required: [max_clauses, clauses, full_clauses, fidelity, evaluation, explanations, states, seconds, seed]
      properties:
        max_clauses: {type: integer, description: The budget asked for.}
        clauses: {type: integer, description: Clauses kept, over all machines.}
        full_clauses: {type: integer, description: Clauses of the parent.}
        fidelity: {type: number, minimum: 0, maximum: 1, description: "Share of states on fresh greedy rollouts of both agents where the pruned agent takes the parent's greedy action."}
        evaluation:
          type: object
          required: [pruned, full, seed]
          properties:
            pruned: {$ref: "#/components/schemas/Evaluation"}
            full: {$ref: "#/components/schemas/Evaluation"}
            seed: {type: integer}
        explanations:
          type: object
          description: "Over the pruned agent's evaluation steps: how many fired clauses carry `share` of the chosen action's margin over the runner-up."
          required: [share, median_clauses, p90_clauses, decisions]
          properties:
            share: {type: number}
            median_clauses: {type: number}
            p90_clauses: {type: number}
            decisions: {type: integer}
        states: {type: integer, description: Distinct states the weights were fit on.}
        seconds: {type: number, description: How long the pruning took.}
        seed: {type: integer}
    AgentPage:
      type: object
      required: [items, next_cursor]
      properties:
        items: {type: array, items: {$ref: "#/components/schemas/Agent"}}
        next_cursor: {type: [string, "null"]}
    Episode:
      type: object
      required: [episode, return, steps, total_steps, epsilon, win, wall_s]
      properties:
        episode: {type: integer}
        return: {type: number}
        steps: {type: integer}
        total_steps: {type: integer}
        epsilon: {type: number}
        win: {type: boolean}
        wall_s: {type: number, description: Seconds since the trainer was created (a duration).}
        time: {type: string, format: date-time, description: "When the episode ended, RFC 3339 in UTC (absent in records from before timestamps were kept)."}
        td_error: {type: number, description: "Mean |TD error| (target minus Q, in return units) of the samples of the episode's updates; absent without updates."}
        mean_max_q: {type: number, description: "Mean of max_a Q(s, a) at the states where the agent acted greedily; absent when it never did."}
        literals_per_clause: {type: number, description: "Tsetlin machines: mean literals a clause includes at the episode's end."}
        firing_share: {type: number, minimum: 0, maximum: 1, description: "Tsetlin machines: share of clauses firing on the last 32 observations at the episode's end."}
    Evaluation:
      type: object
      required: [after_episode, total_steps, mean_return, std_return, win_rate, episodes]
      properties:
        after_episode: {type: integer}
        total_steps: {type: integer}
        mean_return: {type: number}
        std_return: {type: number}
        win_rate: {type: number, minimum: 0, maximum: 1}
        episodes: {type: integer}
        time: {type: string, format: date-time, description: "When the evaluation finished, RFC 3339 in UTC (absent in records from before timestamps were kept)."}
    Literal:
      type: object
      required: [feature, negated]
      properties:
        feature: {type: integer, description: Index of the input bit.}
        negated: {type: boolean}
    FiredRule:
      type: object
      required: [clause, rule, literals, weight, share]
      properties:
        clause: {type: integer}
        rule: {type: string, description: "Literals joined with AND, e.g. pole_angle ≥ 0.03 AND cart_velocity < 0.4"}
        literals: {type: array, items: {$ref: "#/components/schemas/Literal"}}
        weight: {type: integer}
        share: {type: number}
    Decision:
      type: object
      required: [agent, action, action_name, q_values, snapshot_episode]
      properties:
        agent: {type: string}
        action: {type: integer}
        action_name: {type: string}
        q_values: {type: array, items: {type: number}}
        snapshot_episode: {type: integer}
        explanation:
          type: array
          items:
            type: object
            required: [action, action_name, q_value, fired, rest, votes_lower_q]
            properties:
              votes_lower_q: {type: boolean, description: "The fired clauses' votes lower Q instead of raising it (a machine counting down from an optimistic Q, approximator.tm.optimistic): they are the case against the action."}
              action: {type: integer}
              action_name: {type: string}
              q_value: {type: number}
              fired: {type: array, description: "The fewest fired clauses that carry at least 80 % of the action's vote (at most explain_top).", items: {$ref: "#/components/schemas/FiredRule"}}
              rest:
                type: object
                required: [clauses, share]
                description: The other fired clauses.
                properties:
                  clauses: {type: integer}
                  share: {type: number}
        margin:
          type: object
          description: "With explain, for Tsetlin machines with two actions or more: why this action and not the runner-up. The margin splits exactly into the fired clauses' parts plus base; the listed clauses are the fewest (largest part first, at most explain_top) that carry 80 % of it, and shown_share says how much they carry."
          required: [runner_up, runner_up_name, margin, clauses, shown_share, other_clauses, base]
          properties:
            runner_up: {type: integer}
            runner_up_name: {type: string}
            margin: {type: number, description: "Q(action) − Q(runner_up), at least 0."}
            clauses:
              type: array
              items:
                type: object
                required: [clause, rule, part, share]
                properties:
                  machine: {type: integer, description: "Per-action machines: the action whose machine holds the clause (absent for a shared bank)."}
                  clause: {type: integer}
                  rule: {type: string}
                  part: {type: number, description: "The clause's part of the margin in Q units (negative: it argues for the runner-up)."}
                  share: {type: number, description: part / margin.}
            shown_share: {type: number}
            other_clauses: {type: integer, description: Fired clauses with a part in the margin that are not listed.}
            base: {type: number, description: "The part no clause carries (the two machines' Q at no vote told apart)."}
    CompactCondition:
      type: object
      required: [feature, index, low, high]
      description: "low ≤ observation[index] < high; a null end is open."
      properties:
        feature: {type: string}
        index: {type: integer}
        low: {type: [number, "null"]}
        high: {type: [number, "null"]}
    CompactPolicy:
      type: object
      required: [env, actions, default_action, default_action_name, fidelity, evaluation, limits, built_at_episode, seed]
      description: |
        The action is the argmax of the summed weights of the rules that fire (all conditions hold, on the
        observation rounded to float32); ties go to the lowest action index; when no rule fires, the
        default action.
      properties:
        env: {type: string}
        actions:
          type: array
          items:
            type: object
            required: [action, action_name, rules]
            properties:
              action: {type: integer}
              action_name: {type: string}
              rules:
                type: array
                items:
                  type: object
                  required: [rule, conditions, weight]
                  properties:
                    rule: {type: string}
                    conditions: {type: array, items: {$ref: "#/components/schemas/CompactCondition"}}
                    weight: {type: number}
        default_action: {type: integer}
        default_action_name: {type: string}
        fidelity: {type: number, minimum: 0, maximum: 1, description: "Share of states on both policies' own greedy rollouts where they choose the same action."}
        evaluation:
          type: object
          required: [compact, full, seed]
          properties:
            compact: {$ref: "#/components/schemas/Evaluation"}
            full: {$ref: "#/components/schemas/Evaluation"}
            seed: {type: integer}
        limits:
          type: object
          required: [max_rules_per_action, max_conditions]
          properties:
            max_rules_per_action: {type: integer}
            max_conditions: {type: integer}
            min_interval_share: {type: number, description: 0 for policies built before there was a minimum.}
        built_at_episode: {type: integer}
        seed: {type: integer}
    CompactDecision:
      type: object
      required: [agent, policy, action, action_name, scores, default, fired, built_at_episode]
      properties:
        agent: {type: string}
        policy: {const: compact}
        action: {type: integer}
        action_name: {type: string}
        scores: {type: array, items: {type: number}}
        default: {type: boolean, description: No rule fired; the default action was taken.}
        fired:
          type: array
          items:
            type: object
            required: [action, index, rule, weight]
            properties:
              action: {type: integer}
              index: {type: integer}
              rule: {type: string}
              weight: {type: number}
        built_at_episode: {type: integer}
    ClauseReport:
      type: object
      required: [agent, snapshot_episode, actions, literal_importance]
      properties:
        agent: {type: string}
        snapshot_episode: {type: integer}
        actions:
          type: array
          items:
            type: object
            required: [action, action_name, total_clauses, clauses]
            properties:
              action: {type: integer}
              action_name: {type: string}
              total_clauses: {type: integer}
              clauses:
                type: array
                items:
                  type: object
                  required: [clause, rule, literals, weight, fired]
                  properties:
                    clause: {type: integer}
                    rule: {type: string}
                    literals: {type: array, items: {$ref: "#/components/schemas/Literal"}}
                    weight: {type: integer}
                    fired: {type: integer, description: Recent observations the clause fired on.}
        literal_importance:
          type: array
          items:
            type: object
            required: [feature, importance, bits]
            properties:
              feature: {type: string}
              importance: {type: number}
              bits:
                type: array
                items:
                  type: object
                  required: [meaning, positive, negative]
                  properties:
                    meaning: {type: string}
                    positive: {type: number}
                    negative: {type: number}
    Rollout:
      type: object
      required: [agent, env, seed, frames, return, votes_lower_q]
      properties:
        agent: {type: string}
        env: {type: string}
        seed: {type: integer}
        return: {type: number}
        votes_lower_q: {type: boolean, description: "The frames' fired clauses lower Q instead of raising it (approximator.tm.optimistic)."}
        frames:
          type: array
          items:
            type: object
            required: [t, state, observation, q_values, action, action_name, fired, reward, terminated, truncated]
            properties:
              t: {type: integer}
              state: {type: array, items: {type: number}}
              observation: {type: array, items: {type: number}}
              q_values: {type: array, items: {type: number}}
              action: {type: integer}
              action_name: {type: string}
              fired:
                type: array
                items:
                  type: object
                  required: [clause, rule, weight, share]
                  properties:
                    clause: {type: integer}
                    rule: {type: string}
                    weight: {type: integer}
                    share: {type: number}
              reward: {type: number}
              terminated: {type: boolean}
              truncated: {type: boolean}
              compact:
                type: object
                description: What the agent's compact policy (if it has one) does here, and which of its rules fired.
                required: [action, action_name, scores, default, fired]
                properties:
                  action: {type: integer}
                  action_name: {type: string}
                  scores: {type: array, items: {type: number}}
                  default: {type: boolean}
                  fired: {type: array, items: {type: object}}
    ExportFile:
      type: object
      required: [format, version, source_id, name, preset, exported_at, checkpoint, history]
      properties:
        format: {type: string, const: clausal-agent}
        version: {type: integer, const: 1}
        source_id: {type: string}
        name: {type: [string, "null"]}
        preset: {type: [string, "null"]}
        exported_at: {type: string, format: date-time, description: RFC 3339 in UTC.}
        checkpoint:
          type: object
          description: The whole trainer (configuration, approximators, replay, random streams, counters, environment).
          required: [config, episodes, steps]
          properties:
            config: {$ref: "#/components/schemas/AgentConfig"}
            episodes: {type: integer}
            steps: {type: integer}
        history:
          type: object
          required: [episodes, evaluations]
          properties:
            episodes: {type: array, items: {$ref: "#/components/schemas/Episode"}}
            evaluations: {type: array, items: {$ref: "#/components/schemas/Evaluation"}}
        policy: {$ref: "#/components/schemas/CompactPolicy"}
    RandomParam:
      description: How one parameter of a random search is drawn.
      oneOf:
        - {type: object, additionalProperties: false, required: [uniform], properties: {uniform: {type: array, minItems: 2, maxItems: 2, items: {type: number}}}}
        - {type: object, additionalProperties: false, required: [log_uniform], properties: {log_uniform: {type: array, minItems: 2, maxItems: 2, items: {type: number, exclusiveMinimum: 0}}}}
        - {type: object, additionalProperties: false, required: [int_uniform], properties: {int_uniform: {type: array, minItems: 2, maxItems: 2, items: {type: integer}}}}
        - {type: object, additionalProperties: false, required: [choice], properties: {choice: {type: array, minItems: 1}}}
    SweepSpec:
      type: object
      additionalProperties: false
      required: [name, base, seeds, budget]
      properties:
        name: {type: string, minLength: 1, maxLength: 128}
        base:
          type: object
          additionalProperties: false
          description: A preset, a merge patch over it (config), or a whole config.
          anyOf:
            - required: [preset]
            - required: [config]
              properties:
                config: {$ref: "#/components/schemas/AgentConfig"}
          properties:
            preset: {$ref: "#/components/schemas/PresetName"}
            config: {type: object}
        settings:
          type: array
          description: Explicit settings, each a map from path to value; crossed with the grid and the random samples.
          items: {type: object, minProperties: 1}
        grid:
          type: object
          description: Path → values; every combination is a grid point.
          additionalProperties: {type: array, minItems: 1}
        random:
          type: object
          additionalProperties: false
          required: [samples, params]
          properties:
            samples: {type: integer, minimum: 1}
            seed: {type: integer, minimum: 0, default: 0}
            params:
              type: object
              description: "Path → one of {uniform: [lo, hi]}, {log_uniform: [lo, hi]}, {int_uniform: [lo, hi]}, {choice: [values]}."
              minProperties: 1
              additionalProperties: {$ref: "#/components/schemas/RandomParam"}
        seeds: {type: array, minItems: 1, maxItems: 1000, uniqueItems: true, items: {type: integer, minimum: 0}}
        budget:
          description: Exactly one of steps or episodes, each trial.
          oneOf:
            - type: object
              additionalProperties: false
              required: [steps]
              properties:
                steps: {type: integer, minimum: 1, maximum: 100000000}
            - type: object
              additionalProperties: false
              required: [episodes]
              properties:
                episodes: {type: integer, minimum: 1, maximum: 100000000}
        eval_episodes: {type: integer, minimum: 1, maximum: 1000, default: 100}
        eval_every: {type: integer, minimum: 0, default: 0}
        keep_agents: {type: boolean, default: false, description: "Keep each finished trial's agent (it counts toward --max-agents); otherwise a finished trial becomes a result and its agent is removed. Not with executor slurm (422)."}
        executor:
          type: string
          enum: [local, slurm]
          default: local
          description: >-
            Where the trials run: the server's workers, or a Slurm job array (`slurm`: allowed only on a
            server started with --sweep-dir whose host runs sbatch, else 422 executor_unavailable). The
            server writes the plan into the sweep directory, submits the array, collects each result as
            it lands (sweep_progress), cancels with scancel, and after a restart follows the same job.
    SweepProgress:
      type: object
      required: [total, done, running, pending, failed]
      properties:
        total: {type: integer}
        done: {type: integer}
        running: {type: integer}
        pending: {type: integer}
        failed: {type: integer}
    SweepSummary:
      type: object
      required: [id, name, status, created_at, progress, best]
      properties:
        id: {type: string}
        name: {type: string}
        status: {type: string, enum: [running, finished, cancelled]}
        created_at: {type: string, format: date-time}
        progress: {$ref: "#/components/schemas/SweepProgress"}
        best: {type: [integer, "null"], description: The best setting so far.}
    TrialResult:
      type: object
      required: [index, setting, seed, outcome, episodes, steps, wall_s]
      properties:
        index: {type: integer}
        setting: {type: integer}
        seed: {type: integer}
        outcome: {type: string, enum: [finished, failed]}
        reason: {type: string}
        evaluation: {$ref: "#/components/schemas/Evaluation"}
        episodes: {type: integer}
        steps: {type: integer}
        wall_s: {type: number}
        training_win_rate: {type: number, description: Share of ε-greedy training episodes won (the thesis's measure).}
        curve: {type: array, items: {type: array, items: {type: number}}, description: "(environment steps, mean return) pairs, only with ?curves=true."}
    Sweep:
      allOf:
        - {$ref: "#/components/schemas/SweepSummary"}
        - type: object
          required: [spec, settings, table, trials]
          properties:
            cluster:
              type: object
              description: A sweep run on Slurm — its plan directory and array job.
              required: [dir, job]
              properties:
                dir: {type: string}
                job: {type: [string, "null"]}
            spec: {$ref: "#/components/schemas/SweepSpec"}
            settings: {type: array, items: {type: object}}
            table:
              type: object
              required: [metric, rows, best]
              properties:
                metric: {type: string, const: mean_return}
                best: {type: [integer, "null"]}
                rows:
                  type: array
                  description: One row per setting, best first (by the mean over seeds of the final evaluation's mean return).
                  items:
                    type: object
                    required: [setting, values, seeds_done, seeds_total, mean_return, std_return, win_rate, training_win_rate, steps, wall_s, returns]
                    properties:
                      setting: {type: integer}
                      values: {type: object}
                      seeds_done: {type: integer}
                      seeds_total: {type: integer}
                      mean_return: {type: [number, "null"]}
                      std_return: {type: [number, "null"], description: Sample standard deviation over seeds.}
                      win_rate: {type: [number, "null"]}
                      training_win_rate: {type: [number, "null"]}
                      steps: {type: [number, "null"]}
                      wall_s: {type: [number, "null"]}
                      returns: {type: array, items: {type: array, items: {type: number}}, description: "(seed, final mean return) pairs."}
            trials:
              type: array
              items:
                type: object
                required: [index, setting, seed, state]
                properties:
                  index: {type: integer}
                  setting: {type: integer}
                  seed: {type: integer}
                  state: {type: string, enum: [pending, running, submitted, done, cancelled]}
                  agent: {type: string, description: The trial's agent while it runs.}
                  job: {type: string, description: "The cluster's array job (task `{job}_{index}`) while the trial is submitted."}
                  result: {$ref: "#/components/schemas/TrialResult"}
    Event:
      description: A WebSocket text frame. Episode and evaluation events carry the fields of `clausal train --json` lines plus `agent`. Every event but `lagged` carries `seq` and `time`.
      oneOf:
        - allOf:
            - {$ref: "#/components/schemas/EventMeta"}
            - {$ref: "#/components/schemas/BusEvent"}
        - {$ref: "#/components/schemas/LaggedEvent"}
    EventMeta:
      type: object
      required: [seq, time]
      properties:
        seq: {type: integer, minimum: 1, description: "The server's event number: one more on every event the server publishes, so a gap between two a subscriber sees is what it missed (those about other agents, on an agent's stream). It starts at 1 when the server starts."}
        time: {type: string, format: date-time, description: When the event was published, RFC 3339 in UTC.}
    BusEvent:
      oneOf:
        - allOf:
            - {$ref: "#/components/schemas/Episode"}
            - {type: object, required: [type, agent], properties: {type: {const: episode}, agent: {type: string}}}
        - allOf:
            - {$ref: "#/components/schemas/Evaluation"}
            - {type: object, required: [type, agent], properties: {type: {const: evaluation}, agent: {type: string}}}
        - type: object
          required: [type, agent, status, allowed, reason, episodes, steps]
          properties:
            type: {const: status}
            agent: {type: string}
            status: {$ref: "#/components/schemas/Status"}
            allowed: {type: array, items: {type: string, enum: [train, pause, resume, stop]}, description: The lifecycle commands the new status allows.}
            reason: {type: [string, "null"]}
            episodes: {type: integer}
            steps: {type: integer}
        - type: object
          required: [type, agent, episode, actions, literal_importance]
          description: Top clauses per action and literal importance, every few episodes.
          properties:
            type: {const: clauses}
            agent: {type: string}
            episode: {type: integer}
            actions: {type: array}
            literal_importance: {type: array}
        - type: object
          required: [type, agent, after_episode, total_steps, mean_return, threshold]
          description: An evaluation reached the solved threshold for the first time.
          properties:
            type: {const: solved}
            agent: {type: string}
            after_episode: {type: integer}
            total_steps: {type: integer}
            mean_return: {type: number}
            threshold: {type: number}
        - type: object
          required: [type, sweep, total, done, running, pending, failed, trial, best]
          description: A sweep's trial ended (only on /v1/stream).
          properties:
            type: {const: sweep_progress}
            sweep: {type: string}
            total: {type: integer}
            done: {type: integer}
            running: {type: integer}
            pending: {type: integer}
            failed: {type: integer}
            trial: {$ref: "#/components/schemas/TrialResult"}
            best: {type: [integer, "null"]}
        - type: object
          required: [type, sweep, status, total, done, running, pending, failed, best]
          description: A sweep ended (only on /v1/stream).
          properties:
            type: {const: sweep_finished}
            sweep: {type: string}
            status: {type: string, enum: [finished, cancelled]}
            total: {type: integer}
            done: {type: integer}
            running: {type: integer}
            pending: {type: integer}
            failed: {type: integer}
            best: {type: [integer, "null"]}
    LaggedEvent:
      type: object
      required: [type, skipped]
      description: This subscriber fell behind and missed `skipped` events; the stream continues.
      properties:
        type: {const: lagged}
        skipped: {type: integer, minimum: 1}
