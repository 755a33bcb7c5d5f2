openapi: 3.1.0
info:
  title: Clausal
  version: 0.1.0
  license: {name: MIT, url: "https://opensource.org/licenses/MIT"}
  description: |
    Train and serve interpretable reinforcement-learning agents built on Regression Tsetlin Machines.
    Every error has the body `{"error": {"code", "message", "field"?}}` (`field`: the path of a wrong value in the body). With a token configured, every `/v1`
    route but `/v1/health` needs `Authorization: Bearer <token>` (WebSocket clients may pass
    `?token=`): the master token, or a scoped key's token, which must grant the action each
    operation's `x-required-action` names (such as `agents.read`; see /v1/keys). Lists answer `{"items": [...], "next_cursor": "..." | null}` and take `limit`
    (1..=1000) and `cursor`. Times are RFC 3339 in UTC (`Z`).
servers:
  - url: http://127.0.0.1:8080
security:
  - bearer: []
  - {}
tags:
  - {name: system, description: "Health, the embedded environments, presets and metrics."}
  - {name: agents, description: "Create, list, read and delete agents."}
  - {name: keys, description: "Scoped API keys and the audit trail (keys.admin)."}
  - {name: training, description: "Training requests, the lifecycle (pause, resume, stop), episodes and evaluations."}
  - {name: decisions, description: "Act and explain: Q-values, fired clauses, clause summaries, rollouts and policy maps."}
  - {name: policies, description: "Compact rule policies and pruned agents."}
  - {name: transfer, description: "Export an agent to a file and import it elsewhere."}
  - {name: sweeps, description: "Sweeps of settings × seeds, on the server or a Slurm cluster."}
  - {name: streams, description: "WebSocket routes (described in full in asyncapi.yaml): live events and the remote-environment protocol."}
paths:
  /v1/health:
    get:
      operationId: health
      tags: [system]
      summary: Liveness and a count of agents (never needs a token).
      security: []
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: The server is up.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Health"}
  /v1/environments:
    get:
      operationId: listEnvironments
      tags: [system]
      summary: The embedded environments and how they describe themselves.
      parameters: [{$ref: "#/components/parameters/limit"}, {$ref: "#/components/parameters/cursor"}]
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: A page of environments.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/EnvironmentPage"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "422": {$ref: "#/components/responses/Invalid"}
  /v1/presets:
    get:
      operationId: listPresets
      tags: [system]
      summary: Named agent configurations.
      parameters: [{$ref: "#/components/parameters/limit"}, {$ref: "#/components/parameters/cursor"}]
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: A page of presets.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/PresetPage"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "422": {$ref: "#/components/responses/Invalid"}
  /v1/agents:
    post:
      operationId: createAgent
      x-required-action: agents.write
      tags: [agents]
      summary: Create an agent from a preset, a full config, or a preset with a merge-patch config.
      parameters: [{$ref: "#/components/parameters/idempotencyKey"}]
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/CreateAgent"}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "201":
          description: The new agent, with its resolved configuration (or, for a repeated Idempotency-Key with the same body, the agent the first request made, as it is now).
          headers: {Location: {$ref: "#/components/headers/AgentLocation"}, Idempotent-Replayed: {$ref: "#/components/headers/IdempotentReplayed"}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Agent"}
        "400": {$ref: "#/components/responses/Malformed"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "409": {$ref: "#/components/responses/InFlight"}
        "422": {$ref: "#/components/responses/Invalid"}
        "429": {$ref: "#/components/responses/OverCapacity"}
        "503": {$ref: "#/components/responses/Unavailable"}
    get:
      operationId: listAgents
      x-required-action: agents.read
      tags: [agents]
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
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: A page of agents (without their configurations).
          content:
            application/json:
              schema: {$ref: "#/components/schemas/AgentPage"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "422": {$ref: "#/components/responses/Invalid"}
  /v1/agents/{id}:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: getAgent
      x-required-action: agents.read
      tags: [agents]
      summary: One agent with configuration, status and progress.
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: The agent.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Agent"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
    delete:
      operationId: deleteAgent
      x-required-action: agents.write
      tags: [agents]
      summary: Stop (if training) and remove an agent.
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "204": {description: Deleted.}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
  /v1/agents/{id}/train:
    parameters: [{$ref: "#/components/parameters/id"}]
    post:
      operationId: trainAgent
      x-required-action: agents.train
      tags: [training]
      summary: Start a training request; the agent becomes queued, then training.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/TrainRequest"}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "202": {$ref: "#/components/responses/AgentAccepted"}
        "400": {$ref: "#/components/responses/Malformed"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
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
      x-required-action: agents.train
      tags: [training]
      summary: Pause a queued or training agent at its next step boundary (an agent already paused answers 200 and stays as it is, so a retry is safe).
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200": {$ref: "#/components/responses/AgentUnchanged"}
        "202": {$ref: "#/components/responses/AgentAccepted"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
  /v1/agents/{id}/resume:
    parameters: [{$ref: "#/components/parameters/id"}]
    post:
      operationId: resumeAgent
      x-required-action: agents.train
      tags: [training]
      summary: Resume a paused agent.
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "202": {$ref: "#/components/responses/AgentAccepted"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
  /v1/agents/{id}/stop:
    parameters: [{$ref: "#/components/parameters/id"}]
    post:
      operationId: stopAgent
      x-required-action: agents.train
      tags: [training]
      summary: Stop a queued, training or paused agent (an agent already stopped answers 200 and stays as it is, so a retry is safe).
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200": {$ref: "#/components/responses/AgentUnchanged"}
        "202": {$ref: "#/components/responses/AgentAccepted"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
  /v1/agents/{id}/episodes:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: listEpisodes
      x-required-action: agents.read
      tags: [training]
      summary: Training episodes, oldest first.
      parameters: [{$ref: "#/components/parameters/limit"}, {$ref: "#/components/parameters/cursor"}]
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: A page of episodes.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/EpisodePage"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
        "422": {$ref: "#/components/responses/Invalid"}
  /v1/agents/{id}/evaluations:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: listEvaluations
      x-required-action: agents.read
      tags: [training]
      summary: Greedy evaluations made during training, oldest first.
      parameters: [{$ref: "#/components/parameters/limit"}, {$ref: "#/components/parameters/cursor"}]
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: A page of evaluations.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/EvaluationPage"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
        "422": {$ref: "#/components/responses/Invalid"}
  /v1/agents/{id}/evaluate:
    parameters: [{$ref: "#/components/parameters/id"}]
    post:
      operationId: evaluateAgent
      x-required-action: agents.read
      tags: [training]
      summary: Run greedy episodes on the latest policy snapshot (off the async runtime).
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/EvaluateRequest"}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "408": {$ref: "#/components/responses/Timeout"}
        "409": {$ref: "#/components/responses/Conflict"}
        "200":
          description: The evaluation, with every episode's return.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/EvaluationResult"}
        "400": {$ref: "#/components/responses/Malformed"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /v1/agents/{id}/act:
    parameters: [{$ref: "#/components/parameters/id"}]
    post:
      operationId: act
      x-required-action: agents.act
      tags: [decisions]
      summary: The greedy action for an observation, all Q-values, and optionally the clauses behind them.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/ActRequest"}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: "The decision of the policy asked for (by default the one the agent serves): its machine (policy full) or its compact policy (policy compact)."
          content:
            application/json:
              schema: {$ref: "#/components/schemas/ActResponse"}
        "409": {$ref: "#/components/responses/Conflict"}
        "400": {$ref: "#/components/responses/Malformed"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /v1/agents/{id}/policy:
    parameters: [{$ref: "#/components/parameters/id"}]
    post:
      operationId: buildPolicy
      x-required-action: agents.write
      tags: [policies]
      summary: Distil the agent's served policy into a compact rule policy (synchronous, a few seconds, off the async runtime).
      requestBody:
        required: false
        content:
          application/json:
            schema: {$ref: "#/components/schemas/BuildPolicyRequest"}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: The compact policy, now kept with the agent.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/CompactPolicy"}
        "400": {$ref: "#/components/responses/Malformed"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
        "408": {$ref: "#/components/responses/Timeout"}
        "409": {$ref: "#/components/responses/Conflict"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
    get:
      operationId: getPolicy
      x-required-action: agents.read
      tags: [policies]
      summary: The agent's compact policy, as JSON or as dependency-free source code.
      parameters:
        - name: format
          in: query
          description: JSON, or C, Rust or Python source deciding as the server does (what /policy/export writes with policy=compact).
          schema: {type: string, enum: [json, c, python, rust], default: json}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: The policy (JSON), or a source file with act (text/x-c, text/x-python, text/x-rust).
          content:
            application/json:
              schema: {$ref: "#/components/schemas/CompactPolicy"}
            text/x-c: {schema: {type: string}}
            text/x-python: {schema: {type: string}}
            text/x-rust: {schema: {type: string}}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {description: "The agent has no compact policy yet (code no_policy, as on every route that needs one).", content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}}
        "422": {$ref: "#/components/responses/Invalid"}
  /v1/agents/{id}/policy/export:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: exportPolicy
      x-required-action: agents.read
      tags: [policies]
      summary: "The served, compact or full policy as one dependency-free source file that decides exactly as the server does on finite float32 observations: C99 (int clausal_act(const float x[N]), and void clausal_q(const float x[N], double q[A]) for machines; no allocation, no libm), no_std Rust (act, q) or Python (act, q_values). Thresholds, clauses and weights are baked in; the file says the agent, its training episode and its evaluation."
      parameters:
        - {name: format, in: query, required: true, description: "The language: C99, no_std Rust or Python.", schema: {type: string, enum: [c, rust, python]}}
        - {name: policy, in: query, description: "The policy the agent serves, its machine (full) or its compact policy.", schema: {type: string, enum: [served, full, compact], default: served}}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: The source file, as an attachment (Content-Disposition names it).
          content:
            text/x-c: {schema: {type: string}}
            text/x-rust: {schema: {type: string}}
            text/x-python: {schema: {type: string}}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {description: "No compact policy yet (no_policy), or the machine is an MLP (not_interpretable).", content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /v1/agents/{id}/verify:
    parameters: [{$ref: "#/components/parameters/id"}]
    post:
      operationId: verifyPolicy
      x-required-action: agents.read
      tags: [policies]
      summary: "Check a property of a policy on every observation in a box, exactly: the decision is constant between consecutive thresholds of the policy's input, so the box splits into finitely many cells and each is checked (cells no test the decision reads tells apart are checked once); no sampling. Answers holds, or a counterexample that act reproduces. CPU work on the blocking pool, cancelled with the request."
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/VerifyRequest"}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: The verdict.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Verification"}
        "400": {$ref: "#/components/responses/Malformed"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
        "408": {$ref: "#/components/responses/Timeout"}
        "409": {description: "No compact policy yet (no_policy), or the machine is an MLP (not_interpretable).", content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}}
        "413": {$ref: "#/components/responses/TooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {description: "A bad region (unknown feature, not [low, high], empty or inverted, not a float32), property (none or several, an unknown action, a margin for a compact policy) or max_cells, or a box with more cells to check than max_cells (the message says how many it has); error.field names it.", content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}}
        "503": {$ref: "#/components/responses/Unavailable"}
  /v1/agents/{id}/prune:
    parameters: [{$ref: "#/components/parameters/id"}]
    post:
      operationId: pruneAgent
      x-required-action: agents.write
      tags: [policies]
      summary: "Prune the agent's served policy to at most max_clauses clauses in all (synchronous, seconds, off the async runtime): a new agent derived from it, with the same environment and encoder, whose kept clauses are re-weighted to act as the parent does."
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/PruneRequest"}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "201":
          description: The pruned agent (derived_from names the parent; pruning holds the report).
          headers: {Location: {$ref: "#/components/headers/AgentLocation"}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Agent"}
        "400": {$ref: "#/components/responses/Malformed"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "408": {$ref: "#/components/responses/Timeout"}
        "409": {description: "The agent learned nothing yet (nothing_learned), is an MLP (not_interpretable), or its remote environment has no client (no_environment).", content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}}
        "413": {$ref: "#/components/responses/TooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/Invalid"}
        "429": {$ref: "#/components/responses/OverCapacity"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /v1/agents/{id}/clauses:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: clauses
      x-required-action: agents.read
      tags: [decisions]
      summary: Clause summaries per action (rules, literals, weights, recent firing counts) and literal importance.
      parameters:
        - name: action
          in: query
          description: "One of the agent's actions, by index or name; another is refused with 409 env_mismatch."
          schema: {type: string, minLength: 1}
        - name: limit
          in: query
          description: Clauses per action.
          schema: {type: integer, minimum: 1, maximum: 1000, default: 20}
        - name: sort
          in: query
          description: "Largest weight first, or most recent firings first."
          schema: {type: string, enum: [weight, fired], default: weight}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: The summaries.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/ClauseReport"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /v1/agents/{id}/rollout:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: rollout
      x-required-action: agents.read
      tags: [decisions]
      summary: One greedy episode's frames (state, action, Q-values, fired clauses) for replay.
      parameters:
        - name: seed
          in: query
          description: The episode's seed (default the agent's first evaluation seed).
          schema: {type: integer, minimum: 0, maximum: 18446744073709551615}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: The episode.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Rollout"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /v1/agents/{id}/policy-map.svg:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: policyMap
      x-required-action: agents.read
      tags: [decisions]
      summary: >-
        A policy map as an SVG image: the action the served (full or compact) policy chooses over a grid of
        two observation features, every other feature held at its median along one greedy episode,
        with that episode's trajectory drawn over it. Without x and y, the two features the policy is
        most sensitive to (the share of values across a feature's range that change its action at
        states along the episode). The root element's data-x and data-y name the features drawn.
      parameters:
        - {name: x, in: query, description: The horizontal feature's name (with y)., schema: {type: string}}
        - {name: y, in: query, description: The vertical feature's name (with x)., schema: {type: string}}
        - {name: policy, in: query, description: "The policy the agent serves, its machine (full) or its compact policy.", schema: {type: string, enum: [served, full, compact], default: served}}
        - {name: resolution, in: query, description: Grid cells per axis., schema: {type: integer, minimum: 2, maximum: 128, default: 48}}
        - {name: seed, in: query, description: The episode's seed (default the agent's first evaluation seed)., schema: {type: integer, minimum: 0, maximum: 18446744073709551615}}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: The image.
          content:
            image/svg+xml:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /v1/agents/{id}/stream:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: agentStream
      x-required-action: agents.read
      tags: [streams]
      summary: WebSocket stream of one agent's events (see x-websocket-events).
      parameters:
        - {$ref: "#/components/parameters/wsUpgrade"}
        - {$ref: "#/components/parameters/wsConnection"}
        - {$ref: "#/components/parameters/wsVersion"}
        - {$ref: "#/components/parameters/wsKey"}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "101": {description: Switching to the WebSocket protocol; text frames carry Event objects.}
        "400": {$ref: "#/components/responses/NotWebSocket"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
      x-websocket-events: {$ref: "#/components/schemas/Event"}
  /v1/agents/{id}/env:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: agentEnvironment
      x-required-action: env.connect
      tags: [streams]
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
        With `?protocol=2` requests the server makes together (the steps of side-by-side greedy
        episodes) come as one `batch` frame, which the client may answer with one `batch_result`.
        With `?protocol=3`, an agent with `training.envs` K > 1 steps a vector of K environments on
        slot 0: `vector_reset` and `vector_step` requests, answered with `vector_reset_result` and
        `vector_step_result` (K entries in every list); such an agent refuses protocols 1 and 2.
      parameters:
        - name: protocol
          in: query
          required: false
          description: The protocol version the client speaks (1 when absent); any other value is a 400 bad_request.
          schema: {type: string, enum: ["1", "2", "3"]}
        - name: autoreset
          in: query
          required: false
          description: "How the client's vector starts a sub-environment's next episode: same_step (the default; the step that ends an episode resets it and reports its final observation) or next_step (the following step resets it, ignoring its action). Any other value is a 400 bad_request."
          schema: {type: string, enum: [same_step, next_step]}
        - {$ref: "#/components/parameters/wsUpgrade"}
        - {$ref: "#/components/parameters/wsConnection"}
        - {$ref: "#/components/parameters/wsVersion"}
        - {$ref: "#/components/parameters/wsKey"}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "101": {description: Switching to the WebSocket protocol; text frames carry RemoteServerMessage and RemoteClientMessage objects.}
        "400": {$ref: "#/components/responses/NotWebSocket"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
      x-websocket-messages:
        server: {$ref: "#/components/schemas/RemoteServerMessage"}
        client: {$ref: "#/components/schemas/RemoteClientMessage"}
  /v1/agents/{id}/export:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: exportAgent
      x-required-action: agents.read
      tags: [transfer]
      summary: One self-contained file (checkpoint with configuration, plus history) to import elsewhere.
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: The export file (served as an attachment).
          content:
            application/json:
              schema: {$ref: "#/components/schemas/ExportFile"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /v1/agents/import:
    post:
      operationId: importAgent
      x-required-action: agents.write
      tags: [transfer]
      summary: A new agent (new id) from an export file; a corrupt, truncated or foreign file changes nothing.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/ExportFile"}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "201":
          description: The imported agent.
          headers: {Location: {$ref: "#/components/headers/AgentLocation"}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Agent"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "422": {$ref: "#/components/responses/Invalid"}
        "429": {$ref: "#/components/responses/OverCapacity"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /v1/sweeps:
    post:
      operationId: createSweep
      x-required-action: sweeps.write
      tags: [sweeps]
      summary: Start a sweep (settings × seeds); every trial runs as an agent tagged with the sweep.
      parameters: [{$ref: "#/components/parameters/idempotencyKey"}]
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
        "500": {$ref: "#/components/responses/Internal"}
        "202":
          description: The sweep with every trial (pending, or submitted on Slurm); its scheduler runs them on the worker slots or follows the cluster's job.
          headers: {Location: {$ref: "#/components/headers/SweepLocation"}, Idempotent-Replayed: {$ref: "#/components/headers/IdempotentReplayed"}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Sweep"}
        "400": {$ref: "#/components/responses/Malformed"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "409": {$ref: "#/components/responses/InFlight"}
        "422": {$ref: "#/components/responses/Invalid"}
        "503": {$ref: "#/components/responses/Unavailable"}
    get:
      operationId: listSweeps
      x-required-action: sweeps.read
      tags: [sweeps]
      summary: Every sweep, in creation order, with its progress.
      parameters: [{$ref: "#/components/parameters/limit"}, {$ref: "#/components/parameters/cursor"}]
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: A page of sweeps.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/SweepPage"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "422": {$ref: "#/components/responses/Invalid"}
  /v1/sweeps/{id}:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: getSweep
      x-required-action: sweeps.read
      tags: [sweeps]
      summary: One sweep with its spec, settings, trials and results table.
      parameters:
        - name: curves
          in: query
          description: Include each finished trial's learning curve (at most 200 points).
          schema: {type: boolean, default: false}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: The sweep.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Sweep"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
        "422": {$ref: "#/components/responses/Invalid"}
    delete:
      operationId: deleteSweep
      x-required-action: sweeps.write
      tags: [sweeps]
      summary: Cancel (if running) and remove a sweep with its trial agents.
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "204": {description: Deleted.}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
  /v1/sweeps/{id}/cancel:
    parameters: [{$ref: "#/components/parameters/id"}]
    post:
      operationId: cancelSweep
      x-required-action: sweeps.write
      tags: [sweeps]
      summary: Cancel a running sweep; running trials stop and the rest never start (then status cancelled).
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "202":
          description: The sweep; it becomes cancelled once its scheduler has stopped the trials.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Sweep"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
  /v1/stream:
    get:
      operationId: stream
      x-required-action: agents.read
      tags: [streams]
      summary: WebSocket stream of every agent's events (see x-websocket-events).
      parameters:
        - {$ref: "#/components/parameters/wsUpgrade"}
        - {$ref: "#/components/parameters/wsConnection"}
        - {$ref: "#/components/parameters/wsVersion"}
        - {$ref: "#/components/parameters/wsKey"}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "101": {description: Switching to the WebSocket protocol; text frames carry Event objects.}
        "400": {$ref: "#/components/responses/NotWebSocket"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
      x-websocket-events: {$ref: "#/components/schemas/Event"}
  /v1/keys:
    post:
      operationId: createKey
      x-required-action: keys.admin
      tags: [keys]
      summary: Make a scoped API key; the answer holds its token this once, and no answer after does.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/CreateKeyRequest"}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "201":
          description: The key, with its token.
          headers: {Location: {description: "The new key's path, /v1/keys/{id}.", schema: {type: string}}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/CreatedKey"}
        "400": {$ref: "#/components/responses/Malformed"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/Invalid"}
    get:
      operationId: listKeys
      x-required-action: keys.admin
      tags: [keys]
      summary: Every key, revoked and expired ones too, in creation order; never a secret.
      parameters: [{$ref: "#/components/parameters/limit"}, {$ref: "#/components/parameters/cursor"}]
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: A page of keys.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/KeyPage"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "422": {$ref: "#/components/responses/Invalid"}
  /v1/keys/{id}:
    parameters: [{$ref: "#/components/parameters/id"}]
    get:
      operationId: getKey
      x-required-action: keys.admin
      tags: [keys]
      summary: One key; never its secret.
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: The key.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Key"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
    patch:
      operationId: updateKey
      x-required-action: keys.admin
      tags: [keys]
      summary: Rename a key or change its description (a null description clears it); its scopes never change.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/UpdateKeyRequest"}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: The key as it is now.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Key"}
        "400": {$ref: "#/components/responses/Malformed"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/Invalid"}
    delete:
      operationId: revokeKey
      x-required-action: keys.admin
      tags: [keys]
      summary: Revoke a key for good; its next request gets 401 and its open streams close with 4403. It stays listed as revoked.
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "204": {description: Revoked.}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "404": {$ref: "#/components/responses/NotFound"}
  /v1/audit:
    get:
      operationId: listAudit
      x-required-action: keys.admin
      tags: [keys]
      summary: The audit trail of state-changing requests (refused ones too), oldest first, kept --audit-days days.
      parameters:
        - {$ref: "#/components/parameters/limit"}
        - {$ref: "#/components/parameters/cursor"}
        - {name: key, in: query, description: "Only this key's requests (a key id, or master).", schema: {type: string}}
        - {name: resource, in: query, description: "Only requests about this agent, sweep or key.", schema: {type: string}}
        - {name: method, in: query, description: Only this HTTP method., schema: {type: string}}
        - {name: outcome, in: query, description: Only this outcome., schema: {type: string, enum: [ok, refused, failed]}}
        - {name: since, in: query, description: Only requests answered at or after this time (RFC 3339)., schema: {type: string, format: date-time, pattern: "Z$"}}
        - {name: until, in: query, description: Only requests answered before this time (RFC 3339)., schema: {type: string, format: date-time, pattern: "Z$"}}
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: A page of audit entries.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/AuditPage"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
        "422": {$ref: "#/components/responses/Invalid"}
  /metrics:
    get:
      operationId: metrics
      x-required-action: metrics.read
      tags: [system]
      summary: >-
        Prometheus metrics, in the OpenMetrics text format to a scraper whose Accept header prefers it
        (Prometheus's does) and in the classic text format (0.0.4) otherwise: requests and a latency histogram by method,
        route and status (timeouts and panics included), agents by status, each agent's steps,
        episodes, steps/s and latest evaluation return, environment steps, store failures and queued
        writes, blocking slots in use. With a token configured it needs the API token or the
        server's metrics token (--metrics-token), unless the server was started with --public-metrics.
      responses:
        "500": {$ref: "#/components/responses/Internal"}
        "200":
          description: OpenMetrics or the Prometheus text format, as negotiated.
          content:
            application/openmetrics-text:
              schema: {type: string}
            text/plain:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "429": {$ref: "#/components/responses/RateLimited"}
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
    IdempotentReplayed:
      description: "true when the answer is the one of an earlier request with the same Idempotency-Key and body (nothing new was made)."
      schema: {type: string, enum: ["true"]}
    RetryAfter:
      description: Seconds after which the request may be tried again (a fixed, short wait).
      schema: {type: integer}
  parameters:
    idempotencyKey:
      name: Idempotency-Key
      in: header
      description: "Makes the create safe to retry: for 24 hours, the same key with the same body (keys in any order) answers with what the first request made, without making another; with another body it is 422 idempotency_key_reused, and while the first is still being made, 409 request_in_flight. A refused create leaves the key free. Kept across restarts."
      schema: {type: string, minLength: 1, maxLength: 255, pattern: "^[!-~]+$"}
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
      description: The WebSocket protocol version (RFC 6455).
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
      description: The agent's, sweep's or key's id.
      schema: {type: string}
    limit:
      name: limit
      in: query
      description: Items per page.
      schema: {type: integer, minimum: 1, maximum: 1000, default: 100}
    cursor:
      name: cursor
      in: query
      description: "The next_cursor of the previous page, passed back unchanged (opaque, URL-safe base64). Agent and sweep lists continue after the last item returned, even if it has been deleted since; another cursor is 422."
      schema: {type: string, pattern: "^[A-Za-z0-9_-]{1,200}$"}
  responses:
    Malformed:
      description: The body is not valid JSON.
      content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}
    Unauthorized:
      description: A token is configured and the request lacks it or has a wrong one.
      content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}
    Forbidden:
      description: The request's key does not grant the action this route needs (code forbidden; the operation's x-required-action names it), or a key limited to some agents creates one without a name they reach (field name).
      content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}
    RateLimited:
      description: The key sent more requests than its requests_per_minute allows (code rate_limited); Retry-After says when to retry.
      headers: {Retry-After: {$ref: "#/components/headers/RetryAfter"}}
      content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}
    NotFound:
      description: No such agent or route.
      content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}
    Conflict:
      description: "The agent's status does not allow this (code invalid_state), it has no clauses (not_interpretable), no compact policy (no_policy), its remote environment has no client connected (no_environment), it is not remote (not_remote, on /env), or its remote environment already has a client (environment_connected)."
      content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}
    TooLarge:
      description: The body is over the size limit.
      content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}
    UnsupportedMediaType:
      description: The body is not declared as application/json.
      content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}
    Invalid:
      description: "A value is out of range, of the wrong type or unknown (invalid_value, invalid_config, unknown_preset, idempotency_key_reused); error.field names it where it can (its path in the body, or the header)."
      content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}
    OverCapacity:
      description: The server hosts as many agents as it may (too_many_agents), the key holds as many agents or jobs as its limits allow (key_limit_reached), or the key's request rate is spent (rate_limited).
      headers: {Retry-After: {$ref: "#/components/headers/RetryAfter"}}
      content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}
    Unavailable:
      description: Too many CPU-heavy requests at once, or shutting down.
      headers: {Retry-After: {$ref: "#/components/headers/RetryAfter"}}
      content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}
    Internal:
      description: The server failed to handle the request (code internal; the details are in its log).
      content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}
    InFlight:
      description: The first request with this Idempotency-Key is still being answered (code request_in_flight); retry it later.
      content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}
    Timeout:
      description: The request took longer than the server's request timeout.
      content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}
    NotWebSocket:
      description: The request is not a WebSocket handshake.
      content: {application/json: {schema: {$ref: "#/components/schemas/ErrorResponse"}}}
    AgentAccepted:
      description: Accepted; the command takes effect at the next step boundary.
      content: {application/json: {schema: {$ref: "#/components/schemas/Agent"}}}
    AgentUnchanged:
      description: The agent already is where the command leads (a repeated pause or stop); nothing changed.
      content: {application/json: {schema: {$ref: "#/components/schemas/Agent"}}}
  schemas:
    ErrorResponse:
      type: object
      required: [error]
      properties:
        error: {$ref: "#/components/schemas/ErrorDetail"}
    ErrorDetail:
      type: object
      required: [code, message]
      properties:
        code: {$ref: "#/components/schemas/ErrorCode"}
        message: {type: string, description: What went wrong, for people.}
        field: {type: string, description: "For a value that is wrong (422): the path of the field in the request body, e.g. config.approximator.tm.clauses."}
    Health:
      type: object
      required: [status, version, agents, storage]
      properties:
        status: {type: string, enum: [ok, degraded], description: "degraded: some writes could not be stored (see storage and reason); the server still answers."}
        version: {type: string}
        agents: {type: integer, minimum: 0}
        storage: {$ref: "#/components/schemas/StorageHealth"}
        reason: {type: string, description: What failed last (only when degraded).}
    StorageHealth:
      type: object
      required: [failed_writes, unsaved_checkpoints]
      properties:
        failed_writes: {type: integer, minimum: 0}
        unsaved_checkpoints: {type: integer, minimum: 0}
    ReasonCode:
      type: string
      description: "Why the server put an agent where it is, for programs (docs/api.md#reason-codes has the catalogue)."
      enum: [interrupted_by_restart, server_shutdown, solved, environment_lost, training_panicked, worker_unavailable, internal, checkpoint_unsaved, unspecified]
    ErrorCode:
      type: string
      description: "What went wrong, for programs (docs/api.md#error-codes has the catalogue: each code's status and meaning)."
      enum: [bad_request, body_too_large, corrupt_checkpoint, env_mismatch, environment_connected, executor_unavailable, forbidden, idempotency_key_reused, internal, invalid_config, invalid_import, invalid_state, invalid_sweep, invalid_value, key_limit_reached, malformed_json, method_not_allowed, no_environment, no_policy, not_found, not_interpretable, not_remote, nothing_learned, rate_limited, request_in_flight, storage_failed, timeout, too_many_agents, unauthorized, unknown_preset, unavailable, unsupported_media_type, websocket_required]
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
        The agent configuration (see `clausal train --print-config`): env, seed, gamma, approximator,
        replay, exploration, training, eval_seed and selection. Every field but env and approximator
        has a default; unknown fields are rejected. Seeds are unsigned 64-bit integers: a JavaScript
        client reads those above 2^53 − 1 rounded, so keep seeds below it there.
      additionalProperties: false
      required: [env, approximator]
      properties:
        env:
          description: An embedded environment's Gymnasium id, or (with remote) the remote environment's name.
          anyOf:
            - {$ref: "#/components/schemas/EnvName"}
            - {type: string, pattern: "^[A-Za-z0-9_.-]{1,64}(/[A-Za-z0-9_.-]{1,64})*$"}
        remote: {$ref: "#/components/schemas/RemoteDecl"}
        seed: {type: integer, minimum: 0, maximum: 18446744073709551615, default: 1, description: "Seed of everything random: environment resets, exploration, sampling, machines."}
        gamma: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.99, description: "The discount γ, in (0, 1]."}
        approximator: {$ref: "#/components/schemas/Approximator"}
        replay: {$ref: "#/components/schemas/Replay"}
        exploration: {$ref: "#/components/schemas/Exploration"}
        training: {$ref: "#/components/schemas/TrainingConfig"}
        eval_seed: {type: integer, minimum: 0, maximum: 18446744073709551615, default: 1000000, description: First seed of greedy evaluation episodes (episode i uses eval_seed + i).}
        selection: {$ref: "#/components/schemas/Selection"}
    Selection:
      type: object
      additionalProperties: false
      description: What evaluations decide (off by default).
      properties:
        keep_best: {type: boolean, default: false, description: Serve the policy of the best evaluation so far (strictly better replaces it).}
        stop_when_solved: {type: boolean, default: false, description: End a training request as finished when an evaluation reaches the threshold.}
        threshold: {type: [number, "null"], description: The mean return that counts as solved (default the environment's).}
        eval_every: {type: integer, minimum: 1, default: 10, description: "With keep_best or stop_when_solved, evaluate every this many episodes (of the request's eval_episodes each) when a training request sets no eval_every of its own."}
        confirm_episodes: {type: integer, minimum: 0, maximum: 1000, default: 0, description: "With keep_best, an evaluation that beats the best is confirmed over this many more episodes on seeds of their own (eval_seed + 2000000 on) and replaces the best only if its confirmation beats the best's; a confirmation stops as soon as it can no longer beat it (0: none)."}
        average_snapshots: {type: integer, minimum: 0, maximum: 16, default: 0, description: "Without keep_best: act greedily (evaluate, serve) with one approximator pooling the clauses of the learner's last this many snapshots, its value that of their mean vote sum (0 or 1: the learner alone). With keep_best the best evaluated machine is served instead and no snapshots are taken. Tsetlin machines only (checked when it applies); training and exploration still use the learner."}
        snapshot_every: {type: integer, minimum: 0, maximum: 18446744073709551615, default: 5, description: Episodes between the snapshots average_snapshots pools (at least 1 when it pools more than one).}
        distill:
          description: "Serve a compact rule policy instead of the machine when it plays at least as well: after every training request that spends its budget (or ends solved) the served machine is distilled within these limits (as POST …/policy does, seeded by the agent's seed) and both are evaluated over the same 100 greedy episodes from eval_seed + 3000000. The agent then acts with the rules (policy served, the default everywhere) while they come from the machine it serves and scored at least as well as it; otherwise with the machine. null: always the machine."
          oneOf:
            - {$ref: "#/components/schemas/Distill"}
            - {type: "null"}
        eval_share:
          type: [number, "null"]
          exclusiveMinimum: 0
          maximum: 1000
          description: "Bounds what evaluating costs training: the greedy steps of its evaluations (periodic, final, and keep-best confirmations) may be at most this share of its training steps so far, over the agent's life; an evaluation the cadence asks for runs only while they are within it and is skipped otherwise. null: every evaluation runs. Through a remote client a greedy step costs a round trip, as a training step does, so this bounds the time evaluating takes there, at the price of fewer evaluations to choose the served policy from."
    Distill:
      type: object
      additionalProperties: false
      description: The limits of selection.distill's compact policy.
      properties:
        max_rules_per_action: {type: integer, minimum: 1, maximum: 1000, default: 10}
        max_conditions: {type: integer, minimum: 1, maximum: 1000, default: 4}
        min_interval_share: {type: number, minimum: 0, exclusiveMaximum: 0.5, default: 0.02, description: "The narrowest interval a rule may give a feature, as a share of its range over the machine's rollouts."}
    Approximator:
      description: The Q-function approximator, by kind.
      oneOf:
        - {$ref: "#/components/schemas/RtmApproximator"}
        - {$ref: "#/components/schemas/IwRtmApproximator"}
        - {$ref: "#/components/schemas/MultiOutputApproximator"}
        - {$ref: "#/components/schemas/DuelingApproximator"}
        - {$ref: "#/components/schemas/MlpApproximator"}
      discriminator:
        propertyName: kind
        mapping:
          rtm: "#/components/schemas/RtmApproximator"
          iw_rtm: "#/components/schemas/IwRtmApproximator"
          multi_output: "#/components/schemas/MultiOutputApproximator"
          dueling: "#/components/schemas/DuelingApproximator"
          mlp: "#/components/schemas/MlpApproximator"
    QRange:
      type: [array, "null"]
      description: The Q range the votes map onto, [low, high]; eq. 4.1 of the thesis when absent or null.
      minItems: 2
      maxItems: 2
      items: {type: number}
    RtmApproximator:
      type: object
      additionalProperties: false
      description: One plain RTM per action.
      required: [kind, encoder]
      properties:
        kind: {type: string, enum: [rtm]}
        encoder: {$ref: "#/components/schemas/Encoder"}
        tm: {$ref: "#/components/schemas/TmParams"}
        q_range: {$ref: "#/components/schemas/QRange"}
    IwRtmApproximator:
      type: object
      additionalProperties: false
      description: One integer-weighted RTM per action.
      required: [kind, encoder]
      properties:
        kind: {type: string, enum: [iw_rtm]}
        encoder: {$ref: "#/components/schemas/Encoder"}
        tm: {$ref: "#/components/schemas/TmParams"}
        q_range: {$ref: "#/components/schemas/QRange"}
    MultiOutputApproximator:
      type: object
      additionalProperties: false
      description: One clause bank shared by all actions, a signed weight per clause and action.
      required: [kind, encoder]
      properties:
        kind: {type: string, enum: [multi_output]}
        encoder: {$ref: "#/components/schemas/Encoder"}
        tm: {$ref: "#/components/schemas/TmParams"}
        q_range: {$ref: "#/components/schemas/QRange"}
    DuelingApproximator:
      type: object
      additionalProperties: false
      description: "Q(s, a) = V(s) + A(s, a): a state-value machine (value, on q_range) and one clause bank shared by all actions for advantages in [−advantage_range, advantage_range] (tm)."
      required: [kind, encoder]
      properties:
        kind: {type: string, enum: [dueling]}
        encoder: {$ref: "#/components/schemas/Encoder"}
        tm: {$ref: "#/components/schemas/TmParams"}
        q_range: {$ref: "#/components/schemas/QRange"}
        value: {$ref: "#/components/schemas/TmParams"}
        advantage_range: {type: number, default: 20.0}
    MlpApproximator:
      type: object
      additionalProperties: false
      description: An MLP Q-network (the DQN baseline).
      required: [kind]
      properties:
        kind: {type: string, enum: [mlp]}
        hidden: {type: array, minItems: 1, maxItems: 8, items: {type: integer, minimum: 1, maximum: 4096}, default: [64, 64], description: Hidden layer widths.}
        learning_rate: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.001, description: Adam learning rate.}
        max_grad_norm: {type: number, exclusiveMinimum: 0, default: 10.0, description: Gradient-norm clip.}
        input_scaling: {type: string, enum: [none, ranges], default: none, description: "How observations are scaled before the first layer: raw (none), or each feature divided by the largest magnitude of its default encoder range."}
    TmParams:
      type: object
      additionalProperties: false
      description: Tsetlin-machine hyperparameters (the Q range, seed and weighting come from the agent).
      properties:
        clauses: {type: integer, minimum: 1, maximum: 100000, description: Clauses per machine.}
        T: {type: integer, minimum: 1, maximum: 1073741824, description: The vote threshold.}
        s: {type: number, minimum: 1, description: Specificity.}
        states: {type: integer, description: Automaton states (a power of two in 2..=65536).}
        boost_true_positive: {type: boolean}
        max_included_literals: {type: [integer, "null"], minimum: 1, description: A clause that already includes this many literals gets no more.}
        feedback: {type: string, enum: [squared, linear], description: "How a clause's feedback probability grows with the error: (e/T)² (CAIR's) or |e|/T."}
        feedback_cap: {type: number, exclusiveMinimum: 0, maximum: 1, description: Cap on the feedback probability.}
        weight_cap: {type: integer, minimum: 1, maximum: 1073741824, description: Largest clause weight magnitude.}
        optimistic: {type: boolean, description: Votes count down from the top of the Q range, so an untrained machine predicts the highest Q-value.}
        predicted_error: {type: boolean, description: The feedback error is the one of the predicted value (empty clauses vote 0).}
    Ranges:
      description: "Where an encoder's per-feature ranges come from: Clausal's defaults, the thesis's tables, one [low, high] per observation feature, or the default ranges of the embedded environment named (for a remote environment of its shape; a preset used with a remote environment that declares an embedded one's id and shape takes them)."
      oneOf:
        - {type: string, enum: [default, thesis]}
        - type: object
          additionalProperties: false
          required: [explicit]
          properties:
            explicit: {type: array, items: {type: array, minItems: 2, maxItems: 2, items: {type: number}}}
        - type: object
          additionalProperties: false
          required: [embedded]
          properties:
            embedded: {type: string, description: "An embedded environment's name, e.g. CartPole-v1."}
    Encoder:
      description: How observations become input bits, by kind.
      oneOf:
        - {$ref: "#/components/schemas/ThesisUnsignedEncoder"}
        - {$ref: "#/components/schemas/ThesisSignedBinsEncoder"}
        - {$ref: "#/components/schemas/ThesisGreaterThanEncoder"}
        - {$ref: "#/components/schemas/ThesisLessThanEncoder"}
        - {$ref: "#/components/schemas/OnehotEncoder"}
        - {$ref: "#/components/schemas/ThermometerEncoder"}
        - {$ref: "#/components/schemas/QuantileThermometerEncoder"}
      discriminator:
        propertyName: kind
        mapping:
          thesis_unsigned: "#/components/schemas/ThesisUnsignedEncoder"
          thesis_signed_bins: "#/components/schemas/ThesisSignedBinsEncoder"
          thesis_greater_than: "#/components/schemas/ThesisGreaterThanEncoder"
          thesis_less_than: "#/components/schemas/ThesisLessThanEncoder"
          onehot: "#/components/schemas/OnehotEncoder"
          thermometer: "#/components/schemas/ThermometerEncoder"
          quantile_thermometer: "#/components/schemas/QuantileThermometerEncoder"
    ThesisUnsignedEncoder:
      type: object
      additionalProperties: false
      description: "The thesis's Algorithm 3: bins over |x|, closed on both sides."
      required: [kind, bins]
      properties:
        kind: {type: string, enum: [thesis_unsigned]}
        bins: {type: integer, minimum: 1, maximum: 256, description: Bits or thresholds per feature.}
        ranges: {$ref: "#/components/schemas/Ranges"}
    ThesisSignedBinsEncoder:
      type: object
      additionalProperties: false
      description: "The thesis's Algorithm 4: a sign bit, then bins over |x|."
      required: [kind, bins]
      properties:
        kind: {type: string, enum: [thesis_signed_bins]}
        bins: {type: integer, minimum: 1, maximum: 256, description: Bits or thresholds per feature.}
        ranges: {$ref: "#/components/schemas/Ranges"}
    ThesisGreaterThanEncoder:
      type: object
      additionalProperties: false
      description: "The thesis's Algorithm 5: a sign bit, then |x| ≥ threshold bits."
      required: [kind, bins]
      properties:
        kind: {type: string, enum: [thesis_greater_than]}
        bins: {type: integer, minimum: 1, maximum: 256, description: Bits or thresholds per feature.}
        ranges: {$ref: "#/components/schemas/Ranges"}
    ThesisLessThanEncoder:
      type: object
      additionalProperties: false
      description: "The thesis's Algorithm 6: x ≤ threshold bits."
      required: [kind, bins]
      properties:
        kind: {type: string, enum: [thesis_less_than]}
        bins: {type: integer, minimum: 1, maximum: 256, description: Bits or thresholds per feature.}
        ranges: {$ref: "#/components/schemas/Ranges"}
    OnehotEncoder:
      type: object
      additionalProperties: false
      description: "One bit per half-open bin [lo, hi) (the last bin closed): exactly one bit set per feature."
      required: [kind, bins]
      properties:
        kind: {type: string, enum: [onehot]}
        bins: {type: integer, minimum: 1, maximum: 256, description: Bits or thresholds per feature.}
        ranges: {$ref: "#/components/schemas/Ranges"}
    ThermometerEncoder:
      type: object
      additionalProperties: false
      description: "Bits x ≥ tᵢ for bins evenly spaced interior thresholds."
      required: [kind, bins]
      properties:
        kind: {type: string, enum: [thermometer]}
        bins: {type: integer, minimum: 1, maximum: 256, description: Bits or thresholds per feature.}
        ranges: {$ref: "#/components/schemas/Ranges"}
    QuantileThermometerEncoder:
      type: object
      additionalProperties: false
      description: Bits x ≥ tᵢ with thresholds at the quantiles of a warm-up rollout's observations.
      required: [kind, bins]
      properties:
        kind: {type: string, enum: [quantile_thermometer]}
        bins: {type: integer, minimum: 1, maximum: 256}
        warmup_steps: {type: integer, minimum: 100, maximum: 1000000, default: 5000, description: Random-policy steps observed to fit the thresholds.}
    Replay:
      description: The replay memory, by kind.
      oneOf:
        - {$ref: "#/components/schemas/UniformReplay"}
        - {$ref: "#/components/schemas/PrioritizedReplay"}
      discriminator:
        propertyName: kind
        mapping:
          uniform: "#/components/schemas/UniformReplay"
          prioritized: "#/components/schemas/PrioritizedReplay"
    UniformReplay:
      type: object
      additionalProperties: false
      description: Uniform sampling with replacement.
      required: [kind, capacity]
      properties:
        kind: {type: string, enum: [uniform]}
        capacity: {type: integer, minimum: 1, maximum: 10000000, description: Transitions kept.}
    PrioritizedReplay:
      type: object
      additionalProperties: false
      description: Proportional prioritized replay.
      required: [kind, capacity]
      properties:
        kind: {type: string, enum: [prioritized]}
        capacity: {type: integer, minimum: 1, maximum: 10000000}
        alpha: {type: number, minimum: 0, maximum: 1, default: 0.6, description: Priority exponent α.}
        beta0: {type: number, minimum: 0, maximum: 1, default: 0.4, description: Initial importance exponent β₀ (annealed to 1).}
        beta_steps: {type: integer, minimum: 0, default: 100000, description: Environment steps over which β reaches 1.}
        epsilon: {type: number, exclusiveMinimum: 0, default: 0.001, description: Added to |δ| so no transition has zero priority.}
    Per:
      type: string
      enum: [episode, step]
      default: episode
      description: Whether a schedule counts completed training episodes or environment steps.
    Exploration:
      description: The ε schedule, by kind.
      oneOf:
        - {$ref: "#/components/schemas/ConstantExploration"}
        - {$ref: "#/components/schemas/ExponentialExploration"}
        - {$ref: "#/components/schemas/StretchedExponentialExploration"}
        - {$ref: "#/components/schemas/LinearExploration"}
      discriminator:
        propertyName: kind
        mapping:
          constant: "#/components/schemas/ConstantExploration"
          exponential: "#/components/schemas/ExponentialExploration"
          stretched_exponential: "#/components/schemas/StretchedExponentialExploration"
          linear: "#/components/schemas/LinearExploration"
    ConstantExploration:
      type: object
      additionalProperties: false
      required: [kind, epsilon]
      properties:
        kind: {type: string, enum: [constant]}
        epsilon: {type: number, minimum: 0, maximum: 1}
    ExponentialExploration:
      type: object
      additionalProperties: false
      description: "ε = max(eps_max · decayⁿ, eps_min) (the thesis's eq. 3.5)."
      required: [kind, eps_max, eps_min, decay]
      properties:
        kind: {type: string, enum: [exponential]}
        eps_max: {type: number, minimum: 0, maximum: 1}
        eps_min: {type: number, minimum: 0, maximum: 1}
        decay: {type: number, minimum: 0, maximum: 1}
        per: {$ref: "#/components/schemas/Per"}
    StretchedExponentialExploration:
      type: object
      additionalProperties: false
      description: The thesis's eq. 3.6.
      required: [kind, alpha, beta, delta, eps_min, eps_max, horizon]
      properties:
        kind: {type: string, enum: [stretched_exponential]}
        alpha: {type: number, minimum: 0, maximum: 1}
        beta: {type: number, exclusiveMinimum: 0, maximum: 1}
        delta: {type: number, minimum: 0, maximum: 1}
        eps_min: {type: number, minimum: 0, maximum: 1}
        eps_max: {type: number, minimum: 0, maximum: 1}
        horizon: {type: integer, minimum: 1}
        per: {$ref: "#/components/schemas/Per"}
    LinearExploration:
      type: object
      additionalProperties: false
      description: ε moves linearly from start to end over duration units, then stays at end.
      required: [kind, start, end, duration]
      properties:
        kind: {type: string, enum: [linear]}
        start: {type: number, minimum: 0, maximum: 1}
        end: {type: number, minimum: 0, maximum: 1}
        duration: {type: integer, minimum: 0}
        per: {$ref: "#/components/schemas/Per"}
    TrainingConfig:
      type: object
      additionalProperties: false
      description: When and how learning happens.
      properties:
        learning_starts: {type: integer, minimum: 0, default: 1000, description: Environment steps before the first update.}
        train_every: {type: integer, minimum: 1, default: 1, description: Environment steps between training rounds.}
        batch_size: {type: integer, minimum: 1, maximum: 4096, default: 32, description: Transitions per sampled batch.}
        updates_per_train: {type: integer, minimum: 1, maximum: 1024, default: 1, description: Batches per training round.}
        per_episode: {type: boolean, default: false, description: Train once after each episode instead of every train_every steps (the thesis's Algorithm 2).}
        n_step: {type: integer, minimum: 1, maximum: 100, default: 1, description: n of n-step returns.}
        target_sync_every: {type: integer, minimum: 0, default: 500, description: "Copy the online approximator to the target one every this many batches (0: none, unless target_sync_steps is set)."}
        target_sync_steps: {type: integer, minimum: 0, default: 0, description: Or every this many environment steps (at most one of the two is non-zero).}
        random_until_learning_starts: {type: boolean, default: false, description: Act uniformly at random until learning_starts steps (as Stable-Baselines3 does).}
        double_q: {type: boolean, default: false, description: "Double Q-learning: the online approximator picks the bootstrap action, the target values it."}
        q_learning_rate: {type: number, exclusiveMinimum: 0, maximum: 1, default: 1.0, description: "α of the thesis's eq. 3.4: the target is Q + α·(y − Q)."}
        action_gap: {type: number, minimum: 0, exclusiveMaximum: 1, default: 0.0, description: "κ of advantage learning: the target is lowered by κ·(max_b Q_target(s, b) − Q_target(s, a)), widening the gap between the greedy action and the others (0: plain Q-learning)."}
        terminal_reservoir: {type: integer, minimum: 0, maximum: 10000000, default: 0, description: "Terminal transitions (their return ends in a termination) kept in a reservoir beside the replay memory after the main memory has overwritten them (0: none); set with terminal_share."}
        terminal_share: {type: number, minimum: 0, exclusiveMaximum: 1, default: 0.0, description: "Share of each batch drawn from the terminal reservoir once it holds any (rounded down, so at least one transition comes from the main memory); non-zero exactly when terminal_reservoir is."}
        overlap_env_step: {type: boolean, default: false, description: Train a step's round before its environment step, so a remote client steps while the server learns.}
        envs: {type: integer, minimum: 1, maximum: 256, default: 1, description: "Copies of an embedded environment stepped together as one vector (Gymnasium's SyncVectorEnv, SAME_STEP autoreset): one action each per vector step, train_every counted in vector steps, copy i's first reset seeded seed + i. A remote environment is then one client's vector of K (protocol 3)."}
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
          items: {$ref: "#/components/schemas/RemoteFeature"}
        actions: {type: array, minItems: 2, maxItems: 256, items: {type: string, pattern: "^[A-Za-z0-9_.-]{1,64}$"}, description: "Action names of a Discrete(n) space, indexed by action."}
        max_episode_steps: {type: [integer, "null"], minimum: 1, maximum: 4294967295, description: The server truncates episodes at this many steps.}
        solved_threshold: {type: [number, "null"], description: Mean return that counts as solved.}
        win: {type: [string, "null"], enum: [reach_time_limit, reach_goal, reach_threshold, null], description: "What counts as a win (default: a return of at least solved_threshold)."}
        reward_per_step: {type: [number, "null"], description: "A constant reward per step; with max_episode_steps it lets a Tsetlin preset derive its Q range (eq. 4.1), otherwise give approximator.q_range."}
        timeout_ms: {type: integer, minimum: 1, maximum: 600000, default: 30000, description: How long the server waits for each answer before it disconnects the client and pauses the agent.}
    RemoteFeature:
      type: object
      additionalProperties: false
      required: [name]
      properties:
        name: {type: string, pattern: "^[A-Za-z0-9_.-]{1,64}$"}
        unit: {type: [string, "null"], maxLength: 64}
        low: {type: [number, "null"], description: Lower bound; null or absent when unbounded.}
        high: {type: [number, "null"], description: Upper bound; null or absent when unbounded.}
    RemoteServerMessage:
      description: A frame the server sends on the remote-environment WebSocket.
      oneOf:
        - {$ref: "#/components/schemas/RemoteHello"}
        - {$ref: "#/components/schemas/RemoteReset"}
        - {$ref: "#/components/schemas/RemoteStep"}
        - {$ref: "#/components/schemas/RemoteBatch"}
        - {$ref: "#/components/schemas/RemoteVectorReset"}
        - {$ref: "#/components/schemas/RemoteVectorStep"}
        - {$ref: "#/components/schemas/RemoteStatus"}
        - {$ref: "#/components/schemas/RemoteError"}
      discriminator:
        propertyName: type
        mapping:
          hello: "#/components/schemas/RemoteHello"
          reset: "#/components/schemas/RemoteReset"
          step: "#/components/schemas/RemoteStep"
          batch: "#/components/schemas/RemoteBatch"
          vector_reset: "#/components/schemas/RemoteVectorReset"
          vector_step: "#/components/schemas/RemoteVectorStep"
          status: "#/components/schemas/RemoteStatus"
          error: "#/components/schemas/RemoteError"
    RemoteHello:
      type: object
      description: Sent once on connect.
      required: [type, agent, spec, timeout_ms]
      properties:
        type: {type: string, enum: [hello]}
        protocol: {type: integer, enum: [1, 2, 3], description: The protocol version of this connection.}
        agent: {type: string}
        envs: {type: integer, minimum: 1, description: "The agent's training.envs: how many environments slot 0 steps together (protocol 3)."}
        spec: {$ref: "#/components/schemas/RemoteDecl"}
        timeout_ms: {type: integer}
    RemoteReset:
      type: object
      required: [type, id, env, seed]
      properties:
        type: {type: string, enum: [reset]}
        id: {type: integer}
        env: {type: integer, description: "The client-side environment: 0 training, 1 greedy episodes."}
        seed: {type: [integer, "null"], description: "Reset with this seed, or (null) continue the environment's own random stream."}
    RemoteStep:
      type: object
      required: [type, id, env, action]
      properties:
        type: {type: string, enum: [step]}
        id: {type: integer}
        env: {type: integer}
        action: {type: integer}
    RemoteBatch:
      type: object
      description: "Protocol 2: requests the server made together, in the order it made them."
      required: [type, calls]
      properties:
        type: {type: string, enum: [batch]}
        calls:
          type: array
          minItems: 2
          items:
            oneOf:
              - {$ref: "#/components/schemas/RemoteReset"}
              - {$ref: "#/components/schemas/RemoteStep"}
    RemoteVectorReset:
      type: object
      description: "Protocol 3: reset the sub-environments of slot 0's vector that `mask` marks, sub-environment i with `seeds[i]` (null continues its stream); the others are left as they are."
      required: [type, id, env, seeds, mask]
      properties:
        type: {type: string, enum: [vector_reset]}
        id: {type: integer}
        env: {type: integer, enum: [0]}
        seeds: {type: array, items: {type: [integer, "null"]}}
        mask: {type: array, items: {type: boolean}}
    RemoteVectorStep:
      type: object
      description: "Protocol 3: step every sub-environment of slot 0's vector, sub-environment i with `actions[i]`."
      required: [type, id, env, actions]
      properties:
        type: {type: string, enum: [vector_step]}
        id: {type: integer}
        env: {type: integer, enum: [0]}
        actions: {type: array, items: {type: integer}}
    RemoteStatus:
      type: object
      description: The agent's status changed.
      required: [type, status]
      properties:
        type: {type: string, enum: [status]}
        status: {$ref: "#/components/schemas/Status"}
        allowed: {type: array, items: {$ref: "#/components/schemas/Command"}}
        reason: {type: [string, "null"]}
        reason_code:
          oneOf:
            - {$ref: "#/components/schemas/ReasonCode"}
            - {type: "null"}
        episodes: {type: integer}
        steps: {type: integer}
    RemoteError:
      type: object
      required: [type, code, message]
      properties:
        type: {type: string, enum: [error]}
        code: {type: string, enum: [invalid_json, unknown_message, invalid_frame, unexpected_reply, invalid_observation, timeout]}
        message: {type: string}
        id: {type: [integer, "null"], description: The request still awaiting an answer, if any.}
    RemoteClientMessage:
      description: A frame a remote environment's client sends (other fields, such as Gymnasium's info, are ignored).
      oneOf:
        - {$ref: "#/components/schemas/RemoteResetResult"}
        - {$ref: "#/components/schemas/RemoteStepResult"}
        - {$ref: "#/components/schemas/RemoteBatchResult"}
        - {$ref: "#/components/schemas/RemoteVectorResetResult"}
        - {$ref: "#/components/schemas/RemoteVectorStepResult"}
      discriminator:
        propertyName: type
        mapping:
          reset_result: "#/components/schemas/RemoteResetResult"
          step_result: "#/components/schemas/RemoteStepResult"
          batch_result: "#/components/schemas/RemoteBatchResult"
          vector_reset_result: "#/components/schemas/RemoteVectorResetResult"
          vector_step_result: "#/components/schemas/RemoteVectorStepResult"
    RemoteBatchResult:
      type: object
      description: Any number of results at once, in any order; each is checked as if it came alone.
      required: [type, results]
      properties:
        type: {type: string, enum: [batch_result]}
        results:
          type: array
          items:
            oneOf:
              - {$ref: "#/components/schemas/RemoteResetResult"}
              - {$ref: "#/components/schemas/RemoteStepResult"}
              - {$ref: "#/components/schemas/RemoteVectorResetResult"}
              - {$ref: "#/components/schemas/RemoteVectorStepResult"}
    RemoteVectorResetResult:
      type: object
      description: "Every sub-environment's observation after a vector_reset (those not reset too)."
      required: [type, id, observations]
      properties:
        type: {type: string, enum: [vector_reset_result]}
        id: {type: integer}
        env: {type: integer}
        observations: {type: array, items: {type: array, items: {type: number}}}
    RemoteVectorStepResult:
      type: object
      description: "A vector step's outcome, entry i for sub-environment i. With same_step autoreset, observations[i] of an ended episode is the next episode's first and final_observations[i] the ended one's last."
      required: [type, id, observations, rewards, terminated, truncated]
      properties:
        type: {type: string, enum: [vector_step_result]}
        id: {type: integer}
        env: {type: integer}
        observations: {type: array, items: {type: array, items: {type: number}}}
        final_observations: {type: array, items: {type: [array, "null"], items: {type: number}}}
        rewards: {type: array, items: {type: number}}
        terminated: {type: array, items: {type: boolean}}
        truncated: {type: array, items: {type: boolean}}
    RemoteResetResult:
      type: object
      required: [type, id, observation]
      properties:
        type: {type: string, enum: [reset_result]}
        id: {type: integer}
        env: {type: integer}
        observation: {type: array, items: {type: number}}
    RemoteStepResult:
      type: object
      required: [type, id, observation, reward, terminated, truncated]
      properties:
        type: {type: string, enum: [step_result]}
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
      description: "A preset, a whole config, or a preset with a partial config merged into it (JSON merge patch): at least one of preset and config (422 otherwise)."
      properties:
        name: {type: string, minLength: 1, maxLength: 64}
        preset: {$ref: "#/components/schemas/PresetName"}
        config: {$ref: "#/components/schemas/ConfigOrPatch"}
    ConfigOrPatch:
      description: "A whole AgentConfig or, beside a preset, a JSON merge patch over the preset's configuration (RFC 7386: any subset of its fields, null removes one)."
      anyOf:
        - {$ref: "#/components/schemas/AgentConfig"}
        - {type: object, additionalProperties: true, description: A merge patch.}
    Status:
      type: string
      enum: [created, queued, training, paused, finished, stopped, failed]
    TrainRequest:
      description: "Exactly one of episodes or steps. Without eval_every (or 0), an agent whose selection keeps its best policy or stops when solved evaluates on its own selection cadence; otherwise it evaluates only at the end."
      oneOf:
        - {$ref: "#/components/schemas/TrainEpisodes"}
        - {$ref: "#/components/schemas/TrainSteps"}
    TrainEpisodes:
      type: object
      additionalProperties: false
      required: [episodes]
      properties:
        episodes: {type: integer, minimum: 1, maximum: 100000000}
        eval_every: {type: integer, minimum: 0}
        eval_episodes: {type: integer, minimum: 1, maximum: 1000, default: 20}
    TrainSteps:
      type: object
      additionalProperties: false
      required: [steps]
      properties:
        steps: {type: integer, minimum: 1, maximum: 100000000}
        eval_every: {type: integer, minimum: 0}
        eval_episodes: {type: integer, minimum: 1, maximum: 1000, default: 20}
    PresetName:
      type: string
      description: "A preset's name (GET /v1/presets lists them with their configurations). auto-tm is derived from the environment the request's config names (env, and remote for a remote one; CartPole-v1 when it names none)."
      enum: [auto-tm, cartpole-tm, mountaincar-tm, acrobot-tm, cartpole-dqn, mountaincar-dqn, acrobot-dqn, cartpole-thesis-rtm-er, cartpole-thesis-rtm-per, cartpole-thesis-iwrtm-er, cartpole-thesis-iwrtm-per, mountaincar-thesis-rtm-er, mountaincar-thesis-rtm-per, mountaincar-thesis-iwrtm-er, mountaincar-thesis-iwrtm-per]
    Agent:
      type: object
      required: [id, name, preset, env, approximator, status, requested_status, allowed, reason, reason_code, created_at, progress, derived_from, serves]
      properties:
        id: {type: string}
        created_by: {type: string, description: "The id of the scoped key that made it; absent when the master token (or anyone, on a server without one) did."}
        name: {type: [string, "null"]}
        preset: {type: [string, "null"]}
        env: {type: string}
        approximator: {type: string, enum: [rtm, iw_rtm, multi_output, dueling, mlp]}
        status: {$ref: "#/components/schemas/Status"}
        requested_status:
          description: "Requested against observed: the status an accepted pause or stop leads to (paused, stopped) while the agent is still queued or training, until its worker reaches the next step boundary; null when nothing is pending."
          oneOf:
            - {$ref: "#/components/schemas/Status"}
            - {type: "null"}
        allowed:
          type: array
          description: The lifecycle commands (POST …/train, …/pause, …/resume, …/stop) its status allows now.
          items: {$ref: "#/components/schemas/Command"}
        remote: {$ref: "#/components/schemas/RemoteConnection"}
        reason: {type: [string, "null"], description: "Why the server put the agent where it is (failed, paused by a restart or a lost environment, finished when solved), for people; null when its user did."}
        reason_code:
          description: The reason, for programs.
          oneOf:
            - {$ref: "#/components/schemas/ReasonCode"}
            - {type: "null"}
        created_at: {type: string, format: date-time, description: "RFC 3339 in UTC, e.g. 2026-12-13T12:21:38.123Z."}
        policy:
          description: A summary of its compact policy, if one was built (GET …/policy has it whole).
          oneOf:
            - {$ref: "#/components/schemas/PolicySummary"}
            - {type: "null"}
        serves: {type: string, enum: [full, compact], description: "The policy it acts with by default (policy served): full, its machine, or compact, its compact policy (selection.distill)."}
        derived_from: {type: [string, "null"], description: "The agent this one was pruned from (POST …/prune), if it was."}
        pruning: {$ref: "#/components/schemas/PruneReport"}
        sweep:
          description: The sweep trial this agent runs, if any.
          oneOf:
            - {$ref: "#/components/schemas/SweepTrialRef"}
            - {type: "null"}
        progress: {$ref: "#/components/schemas/Progress"}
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
        evaluation: {$ref: "#/components/schemas/PruneEvaluation"}
        explanations: {$ref: "#/components/schemas/ExplanationLengths"}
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
        sub_env: {type: integer, minimum: 0, description: "The sub-environment it ran on, for an agent stepping several copies (training.envs > 1); absent with one."}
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
    ClauseLiteral:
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
        literals: {type: array, items: {$ref: "#/components/schemas/ClauseLiteral"}}
        weight: {type: integer}
        share: {type: number}
    ActResponse:
      description: The decision of the full agent, or of its compact policy (policy compact).
      oneOf:
        - {$ref: "#/components/schemas/Decision"}
        - {$ref: "#/components/schemas/CompactDecision"}
      discriminator:
        propertyName: policy
        mapping:
          full: "#/components/schemas/Decision"
          compact: "#/components/schemas/CompactDecision"
    Decision:
      type: object
      required: [agent, policy, action, action_name, q_values, snapshot_episode]
      properties:
        agent: {type: string}
        policy: {type: string, enum: [full]}
        action: {type: integer}
        action_name: {type: string}
        q_values: {type: array, items: {type: number}}
        snapshot_episode: {type: integer}
        explanation: {type: array, items: {$ref: "#/components/schemas/ActionExplanation"}}
        margin: {$ref: "#/components/schemas/Margin"}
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
        actions: {type: array, items: {$ref: "#/components/schemas/CompactAction"}}
        default_action: {type: integer}
        default_action_name: {type: string}
        fidelity: {type: number, minimum: 0, maximum: 1, description: "Share of states on both policies' own greedy rollouts where they choose the same action."}
        evaluation: {$ref: "#/components/schemas/CompactEvaluation"}
        limits: {$ref: "#/components/schemas/CompactLimits"}
        built_at_episode: {type: integer}
        seed: {type: integer}
    CompactDecision:
      type: object
      required: [agent, policy, action, action_name, scores, default, fired, built_at_episode]
      properties:
        agent: {type: string}
        policy: {type: string, enum: [compact]}
        action: {type: integer}
        action_name: {type: string}
        scores: {type: array, items: {type: number}}
        default: {type: boolean, description: No rule fired; the default action was taken.}
        fired: {type: array, items: {$ref: "#/components/schemas/CompactFiredRule"}}
        built_at_episode: {type: integer}
    ClauseReport:
      type: object
      required: [agent, snapshot_episode, actions, literal_importance]
      properties:
        agent: {type: string}
        snapshot_episode: {type: integer}
        actions: {type: array, items: {$ref: "#/components/schemas/ActionClauses"}}
        literal_importance: {type: array, items: {$ref: "#/components/schemas/FeatureImportance"}}
    Rollout:
      type: object
      required: [agent, env, seed, frames, return, votes_lower_q]
      properties:
        agent: {type: string}
        env: {type: string}
        seed: {type: integer}
        return: {type: number}
        votes_lower_q: {type: boolean, description: "The frames' fired clauses lower Q instead of raising it (approximator.tm.optimistic)."}
        frames: {type: array, items: {$ref: "#/components/schemas/RolloutFrame"}}
    ExportFile:
      type: object
      required: [format, version, source_id, name, preset, exported_at, checkpoint, history]
      properties:
        format: {type: string, enum: [clausal-agent]}
        version: {type: integer, enum: [1]}
        source_id: {type: string}
        name: {type: [string, "null"]}
        preset: {type: [string, "null"]}
        exported_at: {type: string, format: date-time, description: RFC 3339 in UTC.}
        checkpoint: {$ref: "#/components/schemas/Checkpoint"}
        history: {$ref: "#/components/schemas/History"}
        policy: {$ref: "#/components/schemas/CompactPolicy"}
    RandomParam:
      description: How one parameter of a random search is drawn.
      oneOf:
        - {$ref: "#/components/schemas/UniformParam"}
        - {$ref: "#/components/schemas/LogUniformParam"}
        - {$ref: "#/components/schemas/IntUniformParam"}
        - {$ref: "#/components/schemas/ChoiceParam"}
    UniformParam: {type: object, additionalProperties: false, required: [uniform], properties: {uniform: {type: array, minItems: 2, maxItems: 2, items: {type: number}}}}
    LogUniformParam: {type: object, additionalProperties: false, required: [log_uniform], properties: {log_uniform: {type: array, minItems: 2, maxItems: 2, items: {type: number, exclusiveMinimum: 0}}}}
    IntUniformParam: {type: object, additionalProperties: false, required: [int_uniform], properties: {int_uniform: {type: array, minItems: 2, maxItems: 2, items: {type: integer}}}}
    ChoiceParam: {type: object, additionalProperties: false, required: [choice], properties: {choice: {type: array, minItems: 1, items: {}}}}
    SweepSpec:
      type: object
      additionalProperties: false
      required: [name, base, seeds, budget]
      properties:
        name: {type: string, minLength: 1, maxLength: 128}
        base: {$ref: "#/components/schemas/SweepBase"}
        settings:
          type: array
          description: Explicit settings, each a map from path to value; crossed with the grid and the random samples.
          items: {type: object, minProperties: 1}
        grid:
          type: object
          description: Path → values; every combination is a grid point.
          additionalProperties: {type: array, minItems: 1, items: {}}
        random: {$ref: "#/components/schemas/RandomSearch"}
        seeds: {type: array, minItems: 1, maxItems: 1000, uniqueItems: true, items: {type: integer, minimum: 0}}
        budget: {$ref: "#/components/schemas/SweepBudget"}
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
      required: [id, name, status, requested_status, created_at, progress, best]
      properties:
        id: {type: string}
        name: {type: string}
        status: {type: string, enum: [running, finished, cancelled]}
        requested_status: {type: [string, "null"], enum: [cancelled, null], description: "Requested against observed: cancelled while an accepted cancel is being carried out (the scheduler stops the running trials, then status becomes cancelled); null otherwise."}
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
        - {$ref: "#/components/schemas/SweepDetail"}
    SweepDetail:
      type: object
      required: [spec, settings, table, trials]
      properties:
        cluster: {$ref: "#/components/schemas/SweepCluster"}
        spec: {$ref: "#/components/schemas/SweepSpec"}
        settings: {type: array, items: {type: object}}
        table: {$ref: "#/components/schemas/SweepTable"}
        trials: {type: array, items: {$ref: "#/components/schemas/Trial"}}
    SweepCluster:
      type: object
      description: A sweep run on Slurm — its plan directory and array job.
      required: [dir, job]
      properties:
        dir: {type: string}
        job: {type: [string, "null"]}
    SweepTable:
      type: object
      required: [metric, rows, best]
      properties:
        metric: {type: string, enum: [mean_return]}
        best: {type: [integer, "null"]}
        rows:
          type: array
          description: One row per setting, best first (by the mean over seeds of the final evaluation's mean return).
          items: {$ref: "#/components/schemas/SweepRow"}
    SweepRow:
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
    Event:
      description: A WebSocket text frame. Episode and evaluation events carry the fields of `clausal train --json` lines plus `agent`. Every event but `lagged` carries `seq` and `time`.
      oneOf:
        - {$ref: "#/components/schemas/EpisodeEvent"}
        - {$ref: "#/components/schemas/EvaluationEvent"}
        - {$ref: "#/components/schemas/StatusEvent"}
        - {$ref: "#/components/schemas/ClausesEvent"}
        - {$ref: "#/components/schemas/SolvedEvent"}
        - {$ref: "#/components/schemas/RemoteEvent"}
        - {$ref: "#/components/schemas/SweepProgressEvent"}
        - {$ref: "#/components/schemas/SweepFinishedEvent"}
        - {$ref: "#/components/schemas/LaggedEvent"}
      discriminator:
        propertyName: type
        mapping:
          episode: "#/components/schemas/EpisodeEvent"
          evaluation: "#/components/schemas/EvaluationEvent"
          status: "#/components/schemas/StatusEvent"
          clauses: "#/components/schemas/ClausesEvent"
          solved: "#/components/schemas/SolvedEvent"
          remote: "#/components/schemas/RemoteEvent"
          sweep_progress: "#/components/schemas/SweepProgressEvent"
          sweep_finished: "#/components/schemas/SweepFinishedEvent"
          lagged: "#/components/schemas/LaggedEvent"
    EventMeta:
      type: object
      required: [seq, time]
      properties:
        seq: {type: integer, minimum: 1, description: "The server's event number: one more on every event the server publishes, so a gap between two a subscriber sees is what it missed (those about other agents, on an agent's stream). It starts at 1 when the server starts."}
        time: {type: string, format: date-time, description: When the event was published, RFC 3339 in UTC.}
    EpisodeEvent:
      description: A training episode ended.
      allOf:
        - {$ref: "#/components/schemas/EventMeta"}
        - {$ref: "#/components/schemas/Episode"}
        - {type: object, required: [type, agent], properties: {type: {type: string, enum: [episode]}, agent: {type: string}}}
    EvaluationEvent:
      description: A greedy evaluation during training ended.
      allOf:
        - {$ref: "#/components/schemas/EventMeta"}
        - {$ref: "#/components/schemas/Evaluation"}
        - {type: object, required: [type, agent], properties: {type: {type: string, enum: [evaluation]}, agent: {type: string}}}
    StatusEvent:
      description: The agent's status changed.
      allOf:
        - {$ref: "#/components/schemas/EventMeta"}
        - type: object
          required: [type, agent, status, allowed, reason, reason_code, episodes, steps]
          properties:
            type: {type: string, enum: [status]}
            agent: {type: string}
            status: {$ref: "#/components/schemas/Status"}
            allowed: {type: array, items: {$ref: "#/components/schemas/Command"}, description: The lifecycle commands the new status allows.}
            reason: {type: [string, "null"]}
            reason_code:
              oneOf:
                - {$ref: "#/components/schemas/ReasonCode"}
                - {type: "null"}
            episodes: {type: integer}
            steps: {type: integer}
    ClausesEvent:
      description: Top clauses per action and literal importance, every few episodes.
      allOf:
        - {$ref: "#/components/schemas/EventMeta"}
        - type: object
          required: [type, agent, episode, actions, literal_importance]
          properties:
            type: {type: string, enum: [clauses]}
            agent: {type: string}
            episode: {type: integer}
            actions: {type: array, items: {$ref: "#/components/schemas/ActionClauses"}}
            literal_importance: {type: array, items: {$ref: "#/components/schemas/FeatureImportance"}}
    RemoteEvent:
      description: A remote environment's client attached to GET /v1/agents/{id}/env (connected true) or left it (false).
      allOf:
        - {$ref: "#/components/schemas/EventMeta"}
        - type: object
          required: [type, agent, connected]
          properties:
            type: {type: string, enum: [remote]}
            agent: {type: string}
            connected: {type: boolean}
    SolvedEvent:
      description: An evaluation reached the solved threshold for the first time.
      allOf:
        - {$ref: "#/components/schemas/EventMeta"}
        - type: object
          required: [type, agent, after_episode, total_steps, mean_return, threshold]
          properties:
            type: {type: string, enum: [solved]}
            agent: {type: string}
            after_episode: {type: integer}
            total_steps: {type: integer}
            mean_return: {type: number}
            threshold: {type: number}
    SweepProgressEvent:
      description: A sweep's trial ended (only on /v1/stream).
      allOf:
        - {$ref: "#/components/schemas/EventMeta"}
        - type: object
          required: [type, sweep, total, done, running, pending, failed, trial, best]
          properties:
            type: {type: string, enum: [sweep_progress]}
            sweep: {type: string}
            total: {type: integer}
            done: {type: integer}
            running: {type: integer}
            pending: {type: integer}
            failed: {type: integer}
            trial: {$ref: "#/components/schemas/TrialResult"}
            best: {type: [integer, "null"]}
    SweepFinishedEvent:
      description: A sweep ended (only on /v1/stream).
      allOf:
        - {$ref: "#/components/schemas/EventMeta"}
        - type: object
          required: [type, sweep, status, total, done, running, pending, failed, best]
          properties:
            type: {type: string, enum: [sweep_finished]}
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
        type: {type: string, enum: [lagged]}
        skipped: {type: integer, minimum: 1}
    ActRequest:
      type: object
      additionalProperties: false
      required: [observation]
      properties:
        observation:
          type: array
          description: "The environment's observation, float32 values (CartPole 4, MountainCar 2, Acrobot 6, a remote environment as many as it declares); one of another length is refused with 409 env_mismatch."
          minItems: 1
          maxItems: 1024
          items: {type: number, minimum: -3.4028234663852886e38, maximum: 3.4028234663852886e38}
        explain: {type: boolean, default: false}
        explain_top: {type: integer, minimum: 1, maximum: 1000, default: 5, description: "With explain: at most this many clauses per action (the fewest that carry 80 % of its vote)."}
        policy: {type: string, enum: [served, full, compact], default: served, description: "served: the policy the agent serves (its compact policy with selection.distill, see the agent's serves), full: its machine, compact: its compact policy."}
    VerifyRequest:
      type: object
      additionalProperties: false
      required: [property]
      properties:
        region:
          type: object
          description: "The box: feature name → [low, high], closed, null for an open end; a feature not named is unbounded. Values are read as float32, as act reads them."
          additionalProperties:
            type: array
            minItems: 2
            maxItems: 2
            items: {type: [number, "null"], minimum: -3.4028234663852886e38, maximum: 3.4028234663852886e38}
        property: {$ref: "#/components/schemas/VerifyProperty"}
        policy: {type: string, enum: [served, full, compact], default: served}
        max_cells: {type: integer, minimum: 1, maximum: 100000000, default: 10000000, description: "The most cells to check; a box with more is refused with 422."}
    VerifyProperty:
      type: object
      additionalProperties: false
      minProperties: 1
      maxProperties: 1
      description: "Exactly one of: never (none of these actions, by name or index), always (this action), q_margin_at_least (machines: the greedy action's Q-value leads every other by at least this)."
      properties:
        never:
          type: array
          minItems: 1
          items: {oneOf: [{type: string}, {type: integer, minimum: 0}]}
        always: {oneOf: [{type: string}, {type: integer, minimum: 0}]}
        q_margin_at_least: {type: number}
    Verification:
      type: object
      required: [holds, cells, cells_checked, policy, episode, agent]
      properties:
        holds: {type: boolean}
        cells: {type: integer, minimum: 1, description: "Cells the policy's input splits the box into (a machine's: its encoder's thresholds)."}
        cells_checked: {type: integer, minimum: 1, description: "Cells checked: merged where no test the decision reads tells them apart; up to the counterexample when it fails."}
        policy: {type: string, enum: [full, compact]}
        episode: {type: integer, minimum: 0, description: "Training episode of the policy checked."}
        agent: {type: string}
        action_name: {type: string, description: "The action taken at the counterexample, by name."}
        counterexample: {type: array, items: {type: number}, description: "Where the property fails: an observation inside the box; act on it takes action."}
        action: {type: integer, minimum: 0, description: "The action taken at the counterexample."}
        q_values: {type: array, items: {type: number}, description: "Machines: every action's Q-value at the counterexample."}
        margin: {type: number, description: "With q_margin_at_least: the greedy action's lead at the counterexample."}
    BuildPolicyRequest:
      type: object
      additionalProperties: false
      properties:
        max_rules_per_action: {type: integer, minimum: 1, maximum: 1000, default: 10}
        max_conditions: {type: integer, minimum: 1, maximum: 1000, default: 4}
        min_interval_share: {type: number, minimum: 0, exclusiveMaximum: 0.5, default: 0.02, description: "The narrowest interval a rule may give a feature, as a share of the feature's range over the distillation's rollouts (no slivers)."}
        seed: {type: integer, minimum: 0, maximum: 18446744073709551615, description: Seed of the distillation's rollouts (default the agent's seed).}
    PruneRequest:
      type: object
      additionalProperties: false
      required: [max_clauses]
      properties:
        max_clauses: {type: integer, minimum: 1, maximum: 18446744073709551615, description: "Clauses the pruned agent keeps over all its machines: at least one per machine (per-action RTMs: the number of actions; dueling: 2), at most the agent's clauses; another budget is 422."}
        seed: {type: integer, minimum: 0, maximum: 18446744073709551615, description: Seed of the pruning's rollouts (default the agent's seed).}
        name: {type: [string, "null"], minLength: 1, maxLength: 64, description: "The new agent's name."}
        fine_tune_steps: {type: integer, minimum: 1, maximum: 100000000, description: "Fine-tuning: the new agent starts a training job of this many environment steps at once (its clauses learn on; with selection.keep_best it serves a new policy only if one evaluates better)."}
    Command:
      type: string
      enum: [train, pause, resume, stop]
      description: A lifecycle command (POST /v1/agents/{id}/{command}).
    RemoteConnection:
      type: object
      description: Present for an agent of a remote environment; what its configuration declares, and whether a client is attached.
      required: [connected, env, observations, actions, max_episode_steps, solved_threshold]
      properties:
        connected: {type: boolean, description: "Whether a client is attached to GET /v1/agents/{id}/env now."}
        env: {type: string, description: The declared environment's name (its Gymnasium id).}
        observations: {type: array, items: {type: string}, description: The declared features' names.}
        actions: {type: array, items: {type: string}, description: The declared actions' names.}
        max_episode_steps: {type: [integer, "null"], description: The declared step limit, if any.}
        solved_threshold: {type: [number, "null"], description: The declared solved threshold, if any.}
    PolicySummary:
      type: object
      required: [built_at_episode, rules, fidelity]
      properties:
        built_at_episode: {type: integer}
        rules: {type: integer}
        fidelity: {type: number}
    SweepTrialRef:
      type: object
      required: [sweep, trial]
      properties:
        sweep: {type: string}
        trial: {type: integer}
    Progress:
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
          description: The training request under way or queued, if any.
          oneOf:
            - {$ref: "#/components/schemas/TrainRequest"}
            - {type: "null"}
    PruneEvaluation:
      type: object
      description: Both agents' greedy episodes on the same seeds.
      required: [pruned, full, seed]
      properties:
        pruned: {$ref: "#/components/schemas/Evaluation"}
        full: {$ref: "#/components/schemas/Evaluation"}
        seed: {type: integer}
    ExplanationLengths:
      type: object
      description: "Over the pruned agent's evaluation steps: how many fired clauses carry `share` of the chosen action's margin over the runner-up."
      required: [share, median_clauses, p90_clauses, decisions]
      properties:
        share: {type: number}
        median_clauses: {type: number}
        p90_clauses: {type: number}
        decisions: {type: integer}
    ActionExplanation:
      type: object
      required: [action, action_name, q_value, fired, rest, votes_lower_q]
      properties:
        votes_lower_q: {type: boolean, description: "The fired clauses' votes lower Q instead of raising it (a machine counting down from an optimistic Q, approximator.tm.optimistic): they are the case against the action."}
        action: {type: integer}
        action_name: {type: string}
        q_value: {type: number}
        fired: {type: array, description: "The fewest fired clauses that carry at least 80 % of the action's vote (at most explain_top).", items: {$ref: "#/components/schemas/FiredRule"}}
        rest: {$ref: "#/components/schemas/OtherClauses"}
    OtherClauses:
      type: object
      required: [clauses, share]
      description: The other fired clauses.
      properties:
        clauses: {type: integer}
        share: {type: number}
    Margin:
      type: object
      description: "With explain, for Tsetlin machines with two actions or more: why this action and not the runner-up. The margin splits exactly into the fired clauses' parts plus base; the listed clauses are the fewest (largest part first, at most explain_top) that carry 80 % of it, and shown_share says how much they carry."
      required: [runner_up, runner_up_name, margin, clauses, shown_share, other_clauses, base]
      properties:
        runner_up: {type: integer}
        runner_up_name: {type: string}
        margin: {type: number, description: "Q(action) − Q(runner_up), at least 0."}
        clauses: {type: array, items: {$ref: "#/components/schemas/MarginClause"}}
        shown_share: {type: number}
        other_clauses: {type: integer, description: Fired clauses with a part in the margin that are not listed.}
        base: {type: number, description: "The part no clause carries (the two machines' Q at no vote told apart)."}
    MarginClause:
      type: object
      required: [clause, rule, part, share]
      properties:
        machine: {type: integer, description: "Per-action machines: the action whose machine holds the clause (absent for a shared bank)."}
        clause: {type: integer}
        rule: {type: string}
        part: {type: number, description: "The clause's part of the margin in Q units (negative: it argues for the runner-up)."}
        share: {type: number, description: part / margin.}
    CompactAction:
      type: object
      required: [action, action_name, rules]
      properties:
        action: {type: integer}
        action_name: {type: string}
        rules: {type: array, items: {$ref: "#/components/schemas/CompactRule"}}
    CompactRule:
      type: object
      required: [rule, conditions, weight]
      properties:
        rule: {type: string}
        conditions: {type: array, items: {$ref: "#/components/schemas/CompactCondition"}}
        weight: {type: number}
    CompactEvaluation:
      type: object
      description: The compact and the full policy's greedy episodes on the same seeds.
      required: [compact, full, seed]
      properties:
        compact: {$ref: "#/components/schemas/Evaluation"}
        full: {$ref: "#/components/schemas/Evaluation"}
        seed: {type: integer}
    CompactLimits:
      type: object
      required: [max_rules_per_action, max_conditions]
      properties:
        max_rules_per_action: {type: integer}
        max_conditions: {type: integer}
        min_interval_share: {type: number, description: 0 for policies built before there was a minimum.}
    CompactFiredRule:
      type: object
      required: [action, index, rule, weight]
      properties:
        action: {type: integer}
        index: {type: integer, description: The rule's index among its action's rules.}
        rule: {type: string}
        weight: {type: number}
    ActionClauses:
      type: object
      required: [action, action_name, total_clauses, clauses]
      properties:
        action: {type: integer}
        action_name: {type: string}
        total_clauses: {type: integer}
        clauses: {type: array, items: {$ref: "#/components/schemas/ClauseSummary"}}
    ClauseSummary:
      type: object
      required: [clause, rule, literals, weight, fired]
      properties:
        clause: {type: integer}
        rule: {type: string}
        literals: {type: array, items: {$ref: "#/components/schemas/ClauseLiteral"}}
        weight: {type: integer}
        fired: {type: integer, description: Recent observations the clause fired on.}
    FeatureImportance:
      type: object
      required: [feature, importance, bits]
      properties:
        feature: {type: string}
        importance: {type: number}
        bits: {type: array, items: {$ref: "#/components/schemas/BitImportance"}}
    BitImportance:
      type: object
      required: [meaning, positive, negative]
      properties:
        meaning: {type: string}
        positive: {type: number}
        negative: {type: number}
    RolloutFrame:
      type: object
      required: [t, state, observation, q_values, action, action_name, fired, reward, terminated, truncated]
      properties:
        t: {type: integer}
        state: {type: array, items: {type: number}}
        observation: {type: array, items: {type: number}}
        q_values: {type: array, items: {type: number}}
        action: {type: integer}
        action_name: {type: string}
        fired: {type: array, items: {$ref: "#/components/schemas/FrameClause"}}
        reward: {type: number}
        terminated: {type: boolean}
        truncated: {type: boolean}
        compact: {$ref: "#/components/schemas/FrameCompact"}
    FrameClause:
      type: object
      required: [clause, rule, weight, share]
      properties:
        clause: {type: integer}
        rule: {type: string}
        weight: {type: integer}
        share: {type: number}
    FrameCompact:
      type: object
      description: What the agent's compact policy (if it has one) does here, and which of its rules fired.
      required: [action, action_name, scores, default, fired]
      properties:
        action: {type: integer}
        action_name: {type: string}
        scores: {type: array, items: {type: number}}
        default: {type: boolean}
        fired: {type: array, items: {$ref: "#/components/schemas/CompactFiredRule"}}
    Checkpoint:
      type: object
      description: The whole trainer (configuration, approximators, replay, random streams, counters, environment); the schema names its outline, and every other field is kept as it is (a client that models it must keep unknown fields, or an import loses the trained state).
      required: [config, episodes, steps]
      additionalProperties: true
      properties:
        config: {$ref: "#/components/schemas/AgentConfig"}
        episodes: {type: integer}
        steps: {type: integer}
    History:
      type: object
      required: [episodes, evaluations]
      properties:
        episodes: {type: array, items: {$ref: "#/components/schemas/Episode"}}
        evaluations: {type: array, items: {$ref: "#/components/schemas/Evaluation"}}
    SweepBase:
      type: object
      additionalProperties: false
      description: "A preset, a merge patch over it (config), or a whole config: at least one of preset and config (422 otherwise)."
      properties:
        preset: {$ref: "#/components/schemas/PresetName"}
        config: {$ref: "#/components/schemas/ConfigOrPatch"}
    RandomSearch:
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
    SweepBudget:
      description: Exactly one of steps or episodes, each trial.
      oneOf:
        - {$ref: "#/components/schemas/StepBudget"}
        - {$ref: "#/components/schemas/EpisodeBudget"}
    StepBudget:
      type: object
      additionalProperties: false
      required: [steps]
      properties:
        steps: {type: integer, minimum: 1, maximum: 100000000}
    EpisodeBudget:
      type: object
      additionalProperties: false
      required: [episodes]
      properties:
        episodes: {type: integer, minimum: 1, maximum: 100000000}
    Trial:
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
    EpisodePage:
      type: object
      required: [items, next_cursor]
      properties:
        items: {type: array, items: {$ref: "#/components/schemas/Episode"}}
        next_cursor: {type: [string, "null"]}
    EvaluationPage:
      type: object
      required: [items, next_cursor]
      properties:
        items: {type: array, items: {$ref: "#/components/schemas/Evaluation"}}
        next_cursor: {type: [string, "null"]}
    Action:
      description: "What a key grants: an action, a group of them (agents.*) or everything (*)."
      type: string
      pattern: "^(\\*|agents\\.(read|act|train|write|\\*)|sweeps\\.(read|write|\\*)|env\\.(connect|\\*)|metrics\\.(read|\\*)|keys\\.(admin|\\*))$"
    AgentPattern:
      description: An agent id or name; * stands for any run of characters.
      type: string
      minLength: 1
      maxLength: 64
      pattern: "^[^\\u0000-\\u001f\\u007f-\\u009f]+$"
    CreateKeyRequest:
      type: object
      additionalProperties: false
      required: [name, actions, agents]
      properties:
        name: {type: string, minLength: 1, maxLength: 64}
        description: {type: [string, "null"], maxLength: 1000}
        actions: {type: array, minItems: 1, items: {$ref: "#/components/schemas/Action"}}
        agents: {type: array, minItems: 1, items: {$ref: "#/components/schemas/AgentPattern"}}
        expires_at: {type: [string, "null"], format: date-time, pattern: "Z$", description: In the future, in UTC.}
        max_agents: {type: [integer, "null"], minimum: 1, maximum: 4294967295}
        max_training_jobs: {type: [integer, "null"], minimum: 1, maximum: 4294967295}
        requests_per_minute: {type: [integer, "null"], minimum: 1, maximum: 4294967295}
    UpdateKeyRequest:
      type: object
      additionalProperties: false
      properties:
        name: {type: string, minLength: 1, maxLength: 64}
        description: {type: [string, "null"], maxLength: 1000}
    Key:
      type: object
      required: [id, name, description, actions, agents, expires_at, created_at, revoked_at, status]
      properties:
        id: {type: string, description: "k- and 8 hex digits: the part of the token before the dot."}
        name: {type: string}
        description: {type: [string, "null"]}
        actions: {type: array, items: {$ref: "#/components/schemas/Action"}}
        agents: {type: array, items: {$ref: "#/components/schemas/AgentPattern"}}
        expires_at: {type: [string, "null"], format: date-time}
        created_at: {type: string, format: date-time}
        revoked_at: {type: [string, "null"], format: date-time}
        status: {type: string, enum: [active, expired, revoked]}
        max_agents: {type: integer, minimum: 1}
        max_training_jobs: {type: integer, minimum: 1}
        requests_per_minute: {type: integer, minimum: 1}
    CreatedKey:
      allOf:
        - {$ref: "#/components/schemas/Key"}
      type: object
      required: [token]
      properties:
        token: {type: string, description: "The bearer token, <id>.<64 hex digits>; shown in this answer only."}
    KeyPage:
      type: object
      required: [items, next_cursor]
      properties:
        items: {type: array, items: {$ref: "#/components/schemas/Key"}}
        next_cursor: {type: [string, "null"]}
    AuditEntry:
      type: object
      additionalProperties: false
      required: [id, at, key, key_name, method, route, resource, status, error, outcome]
      properties:
        id: {type: string}
        at: {type: string, format: date-time}
        key: {type: [string, "null"], description: "The key id, master for the master token, metrics for the metrics token, null on a server without a token or when no valid token was given."}
        key_name: {type: [string, "null"]}
        method: {type: string}
        route: {type: string, description: "The route's template, e.g. /v1/agents/{id}/train."}
        resource: {type: [string, "null"], description: The agent, sweep or key id the path named.}
        status: {type: integer}
        error: {type: [string, "null"], description: The error code of a refused or failed request.}
        outcome: {type: string, enum: [ok, refused, failed]}
    AuditPage:
      type: object
      required: [items, next_cursor]
      properties:
        items: {type: array, items: {$ref: "#/components/schemas/AuditEntry"}}
        next_cursor: {type: [string, "null"]}
    SweepPage:
      type: object
      required: [items, next_cursor]
      properties:
        items: {type: array, items: {$ref: "#/components/schemas/SweepSummary"}}
        next_cursor: {type: [string, "null"]}
    EvaluateRequest:
      type: object
      additionalProperties: false
      required: [episodes]
      properties:
        episodes: {type: integer, minimum: 1, maximum: 1000}
        seed: {type: integer, minimum: 0, maximum: 18446744073709551615}
        policy: {type: string, enum: [served, full, compact], default: served, description: "served: the policy the agent serves (its compact policy with selection.distill, see the agent's serves), full: its machine, compact: its compact policy."}
    EvaluationResult:
      description: An evaluation with every episode's return.
      allOf:
        - {$ref: "#/components/schemas/Evaluation"}
        - {$ref: "#/components/schemas/EpisodeReturns"}
    EpisodeReturns:
      type: object
      required: [returns, seed, policy]
      properties:
        returns: {type: array, items: {type: number}}
        seed: {type: integer}
        policy: {type: string, enum: [full, compact], description: The policy evaluated (served resolved to the one the agent serves).}
