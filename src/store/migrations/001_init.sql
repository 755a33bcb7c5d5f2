-- Agents, their history and their latest checkpoint.
CREATE TABLE agents (
    id          TEXT PRIMARY KEY,
    seq         INTEGER NOT NULL,
    name        TEXT,
    preset      TEXT,
    config      TEXT NOT NULL,
    status      TEXT NOT NULL,
    reason      TEXT,
    job         TEXT,
    episodes    INTEGER NOT NULL DEFAULT 0,
    steps       INTEGER NOT NULL DEFAULT 0,
    created_at  REAL NOT NULL,
    updated_at  REAL NOT NULL
);

CREATE TABLE episodes (
    agent_id    TEXT NOT NULL REFERENCES agents(id) ON DELETE CASCADE,
    episode     INTEGER NOT NULL,
    report      TEXT NOT NULL,
    PRIMARY KEY (agent_id, episode)
) WITHOUT ROWID;

CREATE TABLE evaluations (
    agent_id    TEXT NOT NULL REFERENCES agents(id) ON DELETE CASCADE,
    seq         INTEGER NOT NULL,
    after_episode INTEGER NOT NULL,
    report      TEXT NOT NULL,
    PRIMARY KEY (agent_id, seq)
) WITHOUT ROWID;

CREATE TABLE checkpoints (
    agent_id    TEXT PRIMARY KEY REFERENCES agents(id) ON DELETE CASCADE,
    episodes    INTEGER NOT NULL,
    steps       INTEGER NOT NULL,
    job_remaining TEXT,
    created_at  REAL NOT NULL,
    data        BLOB NOT NULL
);
