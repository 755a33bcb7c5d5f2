asyncapi: 3.1.0
info:
  title: Clausal streams
  version: 0.1.0
  description: |
    The WebSocket routes of the Clausal server, from the server's side: the two event streams it sends
    and the remote-environment protocol it drives. `openapi.yaml` describes the handshakes (GET with
    an Upgrade) and holds the message schemas referenced here; every frame is one JSON text frame.

    Events carry `seq`, one more on every event the server publishes (on an agent's stream the others'
    events leave gaps), and `time`. A subscriber that falls behind gets a `lagged` event saying how many
    it missed; the stream goes on. After a reconnect, the agent's episodes and evaluations that were
    missed are in `GET /v1/agents/{id}/episodes` and `…/evaluations`.

    A stream opened with a scoped key (see `/v1/keys` in `openapi.yaml`) needs the key's action at
    the handshake (`agents.read` for the event streams, `env.connect` for a remote environment) and
    forwards only the events of agents the key reaches. When the key is revoked the server closes the
    connection with code 4403 ("the key was revoked"); when its `expires_at` passes, with 4401 ("the
    key expired"). Code 1001 means the server is shutting down.
  license: {name: MIT, url: "https://opensource.org/licenses/MIT"}
defaultContentType: application/json
servers:
  local:
    host: 127.0.0.1:8080
    protocol: ws
    description: "`clausal serve` with its defaults; behind TLS the protocol is wss."
    security:
      - $ref: "#/components/securitySchemes/bearer"
      - $ref: "#/components/securitySchemes/queryToken"
channels:
  agentStream:
    address: /v1/agents/{id}/stream
    description: One agent's events.
    parameters:
      id: {$ref: "#/components/parameters/agentId"}
    messages:
      event: {$ref: "#/components/messages/event"}
    bindings:
      $ref: "#/components/channelBindings/tokenQuery"
  stream:
    address: /v1/stream
    description: Every agent's events, and the sweeps' progress.
    messages:
      event: {$ref: "#/components/messages/event"}
    bindings:
      $ref: "#/components/channelBindings/tokenQuery"
  agentEnvironment:
    address: /v1/agents/{id}/env
    description: |
      A remote environment's client attaches here (one at a time per agent). The server sends `hello`,
      then `reset` and `step` requests, each with an `id` and the client-side environment `env` (0
      training, 1 evaluations, rollouts and policy builds), and the agent's `status`; the client answers
      each request with `reset_result` or `step_result` echoing its id. A frame that is not JSON, of an
      unknown type, malformed, not the answer awaited, or with an observation that does not fit gets an
      `error` frame and changes nothing; the request waits for a valid answer until the declaration's
      `timeout_ms`, after which the client gets an `error` of code `timeout` and is disconnected, and
      the agent is paused. With `?protocol=2` at the handshake, requests the server makes together
      (the steps of side-by-side greedy episodes) come as one `batch` frame, which the client may
      answer with one `batch_result`. With `?protocol=3` (and `autoreset=same_step` or `next_step`),
      an agent with `training.envs` K > 1 steps a vector of K environments on slot 0, one
      `vector_reset` or `vector_step` frame per call, answered with `vector_reset_result` or
      `vector_step_result`; `hello` says `envs`. docs/remote-environments.md has the whole protocol.
    parameters:
      id: {$ref: "#/components/parameters/agentId"}
    messages:
      serverMessage: {$ref: "#/components/messages/remoteServerMessage"}
      clientMessage: {$ref: "#/components/messages/remoteClientMessage"}
    bindings:
      $ref: "#/components/channelBindings/tokenQuery"
operations:
  sendAgentEvents:
    action: send
    channel: {$ref: "#/channels/agentStream"}
    summary: The server sends the agent's events as they happen.
    messages:
      - $ref: "#/channels/agentStream/messages/event"
  sendEvents:
    action: send
    channel: {$ref: "#/channels/stream"}
    summary: The server sends every agent's and sweep's events as they happen.
    messages:
      - $ref: "#/channels/stream/messages/event"
  driveEnvironment:
    action: send
    channel: {$ref: "#/channels/agentEnvironment"}
    summary: The server sends hello, reset, step and vector requests, status changes and errors.
    messages:
      - $ref: "#/channels/agentEnvironment/messages/serverMessage"
  receiveEnvironmentResults:
    action: receive
    channel: {$ref: "#/channels/agentEnvironment"}
    summary: The client answers each reset and step request.
    messages:
      - $ref: "#/channels/agentEnvironment/messages/clientMessage"
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: "`Authorization: Bearer <token>` when the server has a token: the master token or a scoped key's."
    queryToken:
      type: httpApiKey
      name: token
      in: query
      description: "The same token as `?token=`, for WebSocket clients (browsers) that cannot set headers."
  parameters:
    agentId:
      description: The agent's id.
  channelBindings:
    tokenQuery:
      ws:
        method: GET
        query:
          type: object
          properties:
            token: {type: string, description: "The API token or a scoped key's token, for clients that cannot send an Authorization header."}
        bindingVersion: 0.1.0
  messages:
    event:
      name: Event
      title: A stream event
      summary: "episode, evaluation, status, clauses, solved, remote, sweep_progress, sweep_finished or lagged, by `type`."
      payload:
        schemaFormat: application/schema+json;version=draft-07
        schema: {$ref: "openapi.yaml#/components/schemas/Event"}
    remoteServerMessage:
      name: RemoteServerMessage
      title: A frame the server sends to a remote environment's client
      payload:
        schemaFormat: application/schema+json;version=draft-07
        schema: {$ref: "openapi.yaml#/components/schemas/RemoteServerMessage"}
    remoteClientMessage:
      name: RemoteClientMessage
      title: A frame a remote environment's client sends
      payload:
        schemaFormat: application/schema+json;version=draft-07
        schema: {$ref: "openapi.yaml#/components/schemas/RemoteClientMessage"}
