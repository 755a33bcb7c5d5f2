-- Scoped API keys (their secrets as SHA-256 digests only), the key that made each agent or sweep,
-- and the audit trail of state-changing requests.
CREATE TABLE api_keys (
    id          TEXT PRIMARY KEY,
    name        TEXT NOT NULL,
    description TEXT,
    actions     TEXT NOT NULL,
    agents      TEXT NOT NULL,
    expires_at  REAL,
    created_at  REAL NOT NULL,
    revoked_at  REAL,
    limits      TEXT NOT NULL,
    secret_hash TEXT NOT NULL
);

CREATE TABLE resource_owners (
    resource TEXT PRIMARY KEY,
    key_id   TEXT NOT NULL
);

CREATE TABLE audit (
    id        TEXT PRIMARY KEY,
    at        REAL NOT NULL,
    key_id    TEXT,
    key_name  TEXT,
    method    TEXT NOT NULL,
    route     TEXT NOT NULL,
    resource  TEXT,
    status    INTEGER NOT NULL,
    error     TEXT
);
CREATE INDEX audit_at ON audit (at);
