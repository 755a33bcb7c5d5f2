-- Idempotency keys of creates (Idempotency-Key on POST /v1/agents and /v1/sweeps): what each key's
-- request body was (its fingerprint) and what it made, kept for a day so a retried create makes one.
CREATE TABLE idempotency_keys (
    scope       TEXT NOT NULL,
    key         TEXT NOT NULL,
    fingerprint TEXT NOT NULL,
    resource    TEXT NOT NULL,
    created_at  REAL NOT NULL,
    PRIMARY KEY (scope, key)
);
