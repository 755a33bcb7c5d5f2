import type { components, paths } from "./schema.js";
type Schemas = components["schemas"];
const body: Schemas["CreateAgent"] = {
  name: "demo",
  preset: "auto-tm",
  config: { env: "Acrobot-v1", seed: 7 },
};
const approx: Schemas["Approximator"] = {
  kind: "dueling",
  encoder: { kind: "thermometer", bins: 32, ranges: "default" },
  tm: { clauses: 500, T: 3000, s: 2 },
  value: { clauses: 500, T: 5000 },
  advantage_range: 10,
};
type Created = paths["/v1/agents"]["post"]["responses"]["201"]["content"]["application/json"];
export function describe(agent: Created, event: Schemas["Event"]): string {
  const kind = agent.config?.approximator.kind ?? "none";
  return event.type === "lagged" ? `missed ${event.skipped}` : `${kind} ${event.seq}`;
}
export { body, approx };
