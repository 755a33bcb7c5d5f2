-- Sweeps: the spec as given, the status, and one row per trial that has a state beyond pending.
-- Agents that run a sweep's trial name it.
ALTER TABLE agents ADD COLUMN sweep TEXT;

CREATE TABLE sweeps (
    id          TEXT PRIMARY KEY,
    seq         INTEGER NOT NULL,
    spec        TEXT NOT NULL,
    status      TEXT NOT NULL,
    created_at  REAL NOT NULL,
    updated_at  REAL NOT NULL
);

CREATE TABLE sweep_trials (
    sweep_id    TEXT NOT NULL REFERENCES sweeps(id) ON DELETE CASCADE,
    trial       INTEGER NOT NULL,
    state       TEXT NOT NULL,
    PRIMARY KEY (sweep_id, trial)
) WITHOUT ROWID;
