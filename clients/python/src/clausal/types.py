"""The server's answers as typed dictionaries, one per ``openapi.yaml`` schema.

Each ``TypedDict`` has its schema's name (``AgentInfo`` is the schema
``Agent``, whose name the :class:`clausal.Agent` class has), its fields and
their types; a field the schema does not require is ``NotRequired``, one it
lets be ``null`` is ``... | None``, and an enumeration is a ``Literal``. A
test holds them to the schemas, so a typo such as
``agent.evaluate()["mean_retrun"]`` is a type checker's error. Agent
configurations stay plain dictionaries (``dict[str, Any]``): their shape
depends on the approximator and is checked by the server.
"""

# No ``from __future__ import annotations``: the TypedDicts are built at
# import time, and Python 3.11's TypedDict reads ``NotRequired`` only in
# evaluated annotations.

import sys
from typing import Any, Literal, Union

if sys.version_info >= (3, 11):
    from typing import NotRequired, TypedDict
else:  # pragma: no cover - depends on the interpreter
    from typing_extensions import NotRequired, TypedDict

# -- enumerations ------------------------------------------------------------

#: An agent's status.
Status = Literal[
    "created", "queued", "training", "paused", "finished", "stopped", "failed"
]

#: Why the server put an agent where it is (docs/api.md#reason-codes).
ReasonCode = Literal[
    "interrupted_by_restart", "server_shutdown", "solved", "environment_lost",
    "training_panicked", "worker_unavailable", "internal",
    "checkpoint_unsaved", "unspecified",
]

#: A lifecycle command (``POST /v1/agents/{id}/{command}``).
Command = Literal["train", "pause", "resume", "stop"]

# -- the server and its environments -----------------------------------------


class StorageHealth(TypedDict):
    """Writes the server could not store."""

    failed_writes: int
    unsaved_checkpoints: int


class Health(TypedDict):
    """``GET /v1/health``."""

    status: Literal["ok", "degraded"]
    version: str
    agents: int
    storage: StorageHealth
    reason: NotRequired[str]


class Feature(TypedDict):
    """An embedded environment's observation feature."""

    name: str
    unit: str
    low: float | None
    high: float | None


class Environment(TypedDict):
    """An embedded environment and how it describes itself."""

    name: str
    family: str
    observations: list[Feature]
    actions: list[str]
    max_episode_steps: int
    solved_threshold: float
    win: Literal["reach_time_limit", "reach_goal"]
    reward_per_step: float


class Preset(TypedDict):
    """A named configuration."""

    name: str
    description: str
    config: dict[str, Any]


# -- training history --------------------------------------------------------

# An episode's and an evaluation's fields but ``time``, which their records
# may lack and their events carry. (Functional syntax: ``return`` is a
# keyword.)
_EpisodeFields = TypedDict("_EpisodeFields", {
    "episode": int,
    "return": float,
    "steps": int,
    "total_steps": int,
    "epsilon": float,
    "win": bool,
    "wall_s": float,
    "td_error": NotRequired[float],
    "mean_max_q": NotRequired[float],
    "literals_per_clause": NotRequired[float],
    "firing_share": NotRequired[float],
    "sub_env": NotRequired[int],
})


class _EvaluationFields(TypedDict):
    after_episode: int
    total_steps: int
    mean_return: float
    std_return: float
    win_rate: float
    episodes: int


class Episode(_EpisodeFields):
    """A training episode (``episode["return"]`` is its return)."""

    time: NotRequired[str]


class Evaluation(_EvaluationFields):
    """Greedy episodes: their mean return, spread and wins."""

    time: NotRequired[str]


class EvaluationResult(Evaluation):
    """``POST …/evaluate``: an evaluation with every episode's return."""

    returns: list[float]
    seed: int
    policy: Literal["full", "compact"]


class TrainSteps(TypedDict):
    """A training request of this many steps."""

    steps: int
    eval_every: NotRequired[int]
    eval_episodes: NotRequired[int]


class TrainEpisodes(TypedDict):
    """A training request of this many episodes."""

    episodes: int
    eval_every: NotRequired[int]
    eval_episodes: NotRequired[int]


#: A training request: exactly one of ``steps`` and ``episodes``.
TrainRequest = Union[TrainEpisodes, TrainSteps]

# -- agents ------------------------------------------------------------------


class Progress(TypedDict):
    """How far an agent has trained."""

    episodes: int
    steps: int
    steps_per_s: float
    last_evaluation: Evaluation | None
    best_evaluation: Evaluation | None
    job: TrainRequest | None


class RemoteConnection(TypedDict):
    """A remote agent's environment: whether a client is connected, and
    what its configuration declares."""

    connected: bool
    env: str
    observations: list[str]
    actions: list[str]
    max_episode_steps: int | None
    solved_threshold: float | None


class PolicySummary(TypedDict):
    """A summary of an agent's compact policy."""

    built_at_episode: int
    rules: int
    fidelity: float


class PruneEvaluation(TypedDict):
    """A pruned agent's and its parent's greedy episodes on the same seeds."""

    pruned: Evaluation
    full: Evaluation
    seed: int


class ExplanationLengths(TypedDict):
    """How many fired clauses carry ``share`` of a pruned agent's margins."""

    share: float
    median_clauses: float
    p90_clauses: float
    decisions: int


class PruneReport(TypedDict):
    """What the pruning that made a pruned agent did."""

    max_clauses: int
    clauses: int
    full_clauses: int
    fidelity: float
    evaluation: PruneEvaluation
    explanations: ExplanationLengths
    states: int
    seconds: float
    seed: int


class SweepTrialRef(TypedDict):
    """The sweep trial an agent runs."""

    sweep: str
    trial: int


class AgentInfo(TypedDict):
    """An agent's JSON (the schema ``Agent``): :attr:`clausal.Agent.info`.

    ``remote`` is there for an agent of a remote environment only,
    ``config`` in ``GET /v1/agents/{id}`` but not in lists, ``pruning`` on
    pruned agents only.
    """

    id: str
    name: str | None
    preset: str | None
    env: str
    approximator: Literal["rtm", "iw_rtm", "multi_output", "dueling", "mlp"]
    status: Status
    requested_status: Status | None
    allowed: list[Command]
    remote: NotRequired[RemoteConnection]
    reason: str | None
    reason_code: ReasonCode | None
    created_at: str
    policy: NotRequired[PolicySummary | None]
    serves: Literal["full", "compact"]
    derived_from: str | None
    created_by: NotRequired[str]
    pruning: NotRequired[PruneReport]
    sweep: NotRequired[SweepTrialRef | None]
    progress: Progress
    config: NotRequired[dict[str, Any]]


# -- decisions ---------------------------------------------------------------


class ClauseLiteral(TypedDict):
    """One literal of a clause: an input bit, maybe negated."""

    feature: int
    negated: bool


class FiredRule(TypedDict):
    """A fired clause behind an action's Q-value."""

    clause: int
    rule: str
    literals: list[ClauseLiteral]
    weight: int
    share: float


class OtherClauses(TypedDict):
    """The fired clauses an explanation does not list."""

    clauses: int
    share: float


class ActionExplanation(TypedDict):
    """The clauses behind one action's Q-value."""

    votes_lower_q: bool
    action: int
    action_name: str
    q_value: float
    fired: list[FiredRule]
    rest: OtherClauses


class MarginClause(TypedDict):
    """A fired clause's part of the margin over the runner-up."""

    machine: NotRequired[int]
    clause: int
    rule: str
    part: float
    share: float


class Margin(TypedDict):
    """Why this action and not the runner-up."""

    runner_up: int
    runner_up_name: str
    margin: float
    clauses: list[MarginClause]
    shown_share: float
    other_clauses: int
    base: float


class Decision(TypedDict):
    """``POST …/act`` of an agent's machine (policy ``full``)."""

    agent: str
    policy: Literal["full"]
    action: int
    action_name: str
    q_values: list[float]
    snapshot_episode: int
    explanation: NotRequired[list[ActionExplanation]]
    margin: NotRequired[Margin]


class Verification(TypedDict):
    """``POST …/verify``: whether a property holds on every observation in
    a box, checked cell by cell."""

    holds: bool
    cells: int
    cells_checked: int
    policy: Literal["full", "compact"]
    episode: int
    agent: str
    counterexample: NotRequired[list[float]]
    action: NotRequired[int]
    action_name: NotRequired[str]
    q_values: NotRequired[list[float]]
    margin: NotRequired[float]


class CompactFiredRule(TypedDict):
    """A compact policy's rule that fired."""

    action: int
    index: int
    rule: str
    weight: float


class CompactDecision(TypedDict):
    """``POST …/act`` of an agent's compact policy (policy ``compact``)."""

    agent: str
    policy: Literal["compact"]
    action: int
    action_name: str
    scores: list[float]
    default: bool
    fired: list[CompactFiredRule]
    built_at_episode: int


#: The decision of the policy asked for (``policy`` tells which).
ActResponse = Union[Decision, CompactDecision]


class ClauseSummary(TypedDict):
    """One clause: its rule, weight and recent firings."""

    clause: int
    rule: str
    literals: list[ClauseLiteral]
    weight: int
    fired: int


class ActionClauses(TypedDict):
    """One action's clauses."""

    action: int
    action_name: str
    total_clauses: int
    clauses: list[ClauseSummary]


class BitImportance(TypedDict):
    """How much one input bit matters, included and negated."""

    meaning: str
    positive: float
    negative: float


class FeatureImportance(TypedDict):
    """How much one feature matters, over its bits."""

    feature: str
    importance: float
    bits: list[BitImportance]


class ClauseReport(TypedDict):
    """``GET …/clauses``."""

    agent: str
    snapshot_episode: int
    actions: list[ActionClauses]
    literal_importance: list[FeatureImportance]


class FrameClause(TypedDict):
    """A clause that fired at a rollout frame."""

    clause: int
    rule: str
    weight: int
    share: float


class FrameCompact(TypedDict):
    """What the compact policy does at a rollout frame."""

    action: int
    action_name: str
    scores: list[float]
    default: bool
    fired: list[CompactFiredRule]


class RolloutFrame(TypedDict):
    """One step of a greedy episode."""

    t: int
    state: list[float]
    observation: list[float]
    q_values: list[float]
    action: int
    action_name: str
    fired: list[FrameClause]
    reward: float
    terminated: bool
    truncated: bool
    compact: NotRequired[FrameCompact]


#: ``GET …/rollout``: one greedy episode's frames.
Rollout = TypedDict("Rollout", {
    "agent": str,
    "env": str,
    "seed": int,
    "return": float,
    "votes_lower_q": bool,
    "frames": list[RolloutFrame],
})

# -- compact policies --------------------------------------------------------


class CompactCondition(TypedDict):
    """``low ≤ observation[index] < high``; a ``None`` end is open."""

    feature: str
    index: int
    low: float | None
    high: float | None


class CompactRule(TypedDict):
    """A rule: its conditions and weight."""

    rule: str
    conditions: list[CompactCondition]
    weight: float


class CompactAction(TypedDict):
    """One action's rules."""

    action: int
    action_name: str
    rules: list[CompactRule]


class CompactEvaluation(TypedDict):
    """The compact and the full policy's greedy episodes on the same seeds."""

    compact: Evaluation
    full: Evaluation
    seed: int


class CompactLimits(TypedDict):
    """The limits a compact policy was built with."""

    max_rules_per_action: int
    max_conditions: int
    min_interval_share: NotRequired[float]


class CompactPolicy(TypedDict):
    """``POST …/policy`` and ``GET …/policy``: a compact rule policy."""

    env: str
    actions: list[CompactAction]
    default_action: int
    default_action_name: str
    fidelity: float
    evaluation: CompactEvaluation
    limits: CompactLimits
    built_at_episode: int
    seed: int


# -- export files ------------------------------------------------------------


class Checkpoint(TypedDict):
    """The whole trainer; only its outline is typed."""

    config: dict[str, Any]
    episodes: int
    steps: int


class History(TypedDict):
    """An agent's training episodes and evaluations."""

    episodes: list[Episode]
    evaluations: list[Evaluation]


class ExportFile(TypedDict):
    """``GET …/export``: a self-contained agent to import elsewhere."""

    format: Literal["clausal-agent"]
    version: Literal[1]
    source_id: str
    name: str | None
    preset: str | None
    exported_at: str
    checkpoint: Checkpoint
    history: History
    policy: NotRequired[CompactPolicy]


# -- events (WebSocket …/stream and /v1/stream) ------------------------------


class EventMeta(TypedDict):
    """What every event but ``lagged`` carries."""

    seq: int
    time: str


class EpisodeEvent(EventMeta, _EpisodeFields):
    """A training episode ended."""

    type: Literal["episode"]
    agent: str


class EvaluationEvent(EventMeta, _EvaluationFields):
    """A greedy evaluation during training ended."""

    type: Literal["evaluation"]
    agent: str


class StatusEvent(EventMeta):
    """An agent's status changed."""

    type: Literal["status"]
    agent: str
    status: Status
    allowed: list[Command]
    reason: str | None
    reason_code: ReasonCode | None
    episodes: int
    steps: int


class ClausesEvent(EventMeta):
    """Top clauses per action and literal importance."""

    type: Literal["clauses"]
    agent: str
    episode: int
    actions: list[ActionClauses]
    literal_importance: list[FeatureImportance]


class RemoteEvent(EventMeta):
    """A remote environment's client connected (``connected``) or left."""

    type: Literal["remote"]
    agent: str
    connected: bool


class SolvedEvent(EventMeta):
    """An evaluation reached the solved threshold for the first time."""

    type: Literal["solved"]
    agent: str
    after_episode: int
    total_steps: int
    mean_return: float
    threshold: float


class TrialResult(TypedDict):
    """A sweep trial's outcome."""

    index: int
    setting: int
    seed: int
    outcome: Literal["finished", "failed"]
    reason: NotRequired[str]
    evaluation: NotRequired[Evaluation]
    episodes: int
    steps: int
    wall_s: float
    training_win_rate: NotRequired[float]
    curve: NotRequired[list[list[float]]]


class SweepProgressEvent(EventMeta):
    """A sweep's trial ended (only on ``/v1/stream``)."""

    type: Literal["sweep_progress"]
    sweep: str
    total: int
    done: int
    running: int
    pending: int
    failed: int
    trial: TrialResult
    best: int | None


class SweepFinishedEvent(EventMeta):
    """A sweep ended (only on ``/v1/stream``)."""

    type: Literal["sweep_finished"]
    sweep: str
    status: Literal["finished", "cancelled"]
    total: int
    done: int
    running: int
    pending: int
    failed: int
    best: int | None


class LaggedEvent(TypedDict):
    """The subscriber fell behind and missed ``skipped`` events."""

    type: Literal["lagged"]
    skipped: int


#: An event of a stream; ``type`` tells which (``if e["type"] == "status"``
#: narrows it for a type checker).
Event = Union[
    EpisodeEvent, EvaluationEvent, StatusEvent, ClausesEvent, SolvedEvent,
    RemoteEvent, SweepProgressEvent, SweepFinishedEvent, LaggedEvent,
]

# -- remote environments -----------------------------------------------------


class RemoteFeature(TypedDict):
    """A remote environment's observation feature (``None``: unbounded)."""

    name: str
    unit: NotRequired[str | None]
    low: NotRequired[float | None]
    high: NotRequired[float | None]


class RemoteDecl(TypedDict):
    """A remote environment's declaration (see :func:`clausal.remote_spec`)."""

    observations: list[RemoteFeature]
    actions: list[str]
    max_episode_steps: NotRequired[int | None]
    solved_threshold: NotRequired[float | None]
    win: NotRequired[
        Literal["reach_time_limit", "reach_goal", "reach_threshold"] | None]
    reward_per_step: NotRequired[float | None]
    timeout_ms: NotRequired[int]


class RemoteHello(TypedDict):
    """The frame the server sends when an environment client connects."""

    type: Literal["hello"]
    #: The protocol the server speaks on this connection (1 to 3).
    protocol: NotRequired[Literal[1, 2, 3]]
    agent: str
    #: How many environments the agent steps together on the training slot
    #: (its ``training.envs``; protocol 3 servers say so).
    envs: NotRequired[int]
    spec: RemoteDecl
    timeout_ms: int


class RemoteStatus(TypedDict):
    """The agent's status changed (on the environment connection)."""

    type: Literal["status"]
    status: Status
    allowed: NotRequired[list[Command]]
    reason: NotRequired[str | None]
    reason_code: NotRequired[ReasonCode | None]
    episodes: NotRequired[int]
    steps: NotRequired[int]


class RemoteError(TypedDict):
    """A client frame the server refused."""

    type: Literal["error"]
    code: Literal["invalid_json", "unknown_message", "invalid_frame",
                  "unexpected_reply", "invalid_observation", "timeout"]
    message: str
    id: NotRequired[int | None]


class Key(TypedDict):
    """A scoped API key (``GET /v1/keys/{id}``); never its secret."""

    id: str
    name: str
    description: str | None
    actions: list[str]
    agents: list[str]
    expires_at: str | None
    created_at: str
    revoked_at: str | None
    status: Literal["active", "expired", "revoked"]
    max_agents: NotRequired[int]
    max_training_jobs: NotRequired[int]
    requests_per_minute: NotRequired[int]


class CreatedKey(Key):
    """``POST /v1/keys``: the new key and, this once, its bearer token."""

    token: str


class AuditEntry(TypedDict):
    """One state-changing request in the audit trail (``GET /v1/audit``)."""

    id: str
    at: str
    key: str | None
    key_name: str | None
    method: str
    route: str
    resource: str | None
    status: int
    error: str | None
    outcome: Literal["ok", "refused", "failed"]
