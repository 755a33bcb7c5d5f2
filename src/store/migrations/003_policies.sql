-- An agent's compact rule policy (the latest one built), kept with the agent.
CREATE TABLE policies (
    agent_id    TEXT PRIMARY KEY REFERENCES agents(id) ON DELETE CASCADE,
    data        TEXT NOT NULL,
    created_at  REAL NOT NULL
);
