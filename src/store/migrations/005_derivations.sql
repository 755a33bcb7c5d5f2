-- Where an agent was derived from (a pruned agent's parent and its pruning report), kept with the agent.
CREATE TABLE derivations (
    agent_id    TEXT PRIMARY KEY REFERENCES agents(id) ON DELETE CASCADE,
    data        TEXT NOT NULL
);
