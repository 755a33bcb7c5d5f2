// The pruning card of an agent's page: for a pruned agent, where it came from and how closely it
// follows its parent (clauses kept, fidelity, both greedy evaluations, how many clauses carry a
// decision); for any Tsetlin-machine agent, a form that prunes it to a clause budget and opens the
// new agent.

import { call } from "./api.js";
import { attempt, el, fmt } from "./dom.js";

/** What the pruning that made `agent` did, or null for an agent that was not pruned. */
function derivation(agent) {
  const p = agent.pruning;
  if (!agent.derived_from || !p) return null;
  const e = p.evaluation;
  return el("p", { id: "pruning-report" },
    "Pruned from ", el("a", { href: `#/agent/${agent.derived_from}` }, agent.derived_from),
    `: ${p.clauses} of ${p.full_clauses} clauses · fidelity ${fmt(100 * p.fidelity)} % · `,
    el("strong", {}, `pruned ${fmt(e.pruned.mean_return)} ± ${fmt(e.pruned.std_return)}`),
    ` vs full ${fmt(e.full.mean_return)} ± ${fmt(e.full.std_return)} (${e.pruned.episodes} greedy episodes) · `,
    `median ${fmt(p.explanations.median_clauses)} clauses carry ${fmt(100 * p.explanations.share)} % of a decision's margin · `,
    `pruned in ${fmt(p.seconds, 2)} s`);
}

/** The card for `agent` (its JSON), or null for an MLP agent (no clauses to prune). */
export function prunePanel(agent) {
  if (agent.approximator === "mlp") return null;
  const budget = el("input", { type: "number", min: "1", value: "64", id: "prune-budget", style: "width:6rem" });
  const status = el("span", { class: "muted", "aria-live": "polite" });
  const prune = () => attempt(async () => {
    status.textContent = "pruning…";
    try {
      const pruned = await call("POST", `/v1/agents/${agent.id}/prune`, { max_clauses: Number(budget.value) });
      status.textContent = "";
      location.hash = `#/agent/${pruned.id}`;
    } catch (e) {
      status.textContent = e.message;
    }
  });
  return el("section", { class: "panel", id: "prune-panel" },
    el("h2", {}, "Pruning"),
    derivation(agent) ?? el("p", { class: "muted" }, "Prune the agent into a new one of a few clauses that acts as it does."),
    el("div", { class: "controls" },
      el("label", {}, "clauses in all ", budget),
      el("button", { id: "prune", class: "primary", onclick: prune }, "Prune"), status));
}
