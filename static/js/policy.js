// The compact-policy card of an agent's page: its rules per action in physical units, the default
// action, fidelity, both greedy evaluations, code export links (C, Python, Rust), and a form that builds (or rebuilds)
// the policy with rule and condition limits.

import { call } from "./api.js";
import { attempt, el, fmt } from "./dom.js";

/**
 * The card of `agent` (its record); `onBuilt(policy)` is called after a build (the replay uses it).
 * Returns the card and `follow(agent)`, which shows a fresher record's policy (one that training
 * built with `selection.distill`) and whether the agent serves it.
 */
export function policyPanel(agent, onBuilt) {
  const agentId = agent.id;
  let servesCompact = agent.serves === "compact";
  let shownBuild = agent.policy ? agent.policy.built_at_episode : null;
  const body = el("div", { id: "policy-body" }, el("p", { class: "muted" }, "Loading…"));
  const rules = el("input", { type: "number", min: "1", max: "1000", value: "10", id: "policy-rules", style: "width:5rem" });
  const conditions = el("input", { type: "number", min: "1", max: "1000", value: "4", id: "policy-conditions", style: "width:5rem" });
  const status = el("span", { class: "muted", "aria-live": "polite" });
  const show = (policy) => {
    if (!policy) {
      body.replaceChildren(el("p", { class: "muted" }, "No compact policy yet: build one from what the agent has learned."));
      return;
    }
    const e = policy.evaluation;
    body.replaceChildren(
      ...(servesCompact ? [el("p", { id: "policy-served" }, "Served: the agent acts with these rules (selection.distill).")] : []),
      el("p", {}, `${policy.actions.reduce((n, a) => n + a.rules.length, 0)} rules · fidelity ${fmt(100 * policy.fidelity)} % · `,
        el("strong", {}, `compact ${fmt(e.compact.mean_return)} ± ${fmt(e.compact.std_return)}`),
        ` vs full agent ${fmt(e.full.mean_return)} ± ${fmt(e.full.std_return)} (${e.compact.episodes} greedy episodes) · built at episode ${policy.built_at_episode}`),
      ...policy.actions.filter((a) => a.rules.length).map((a) => el("div", { class: "action-clauses" },
        el("h3", {}, a.action_name),
        el("ol", { class: "rules", id: `policy-rules-${a.action}` }, a.rules.map((r, i) => el("li", { "data-rule": `${a.action}-${i}` },
          `${r.rule} `, el("span", { class: "weight" }, `weight ${fmt(r.weight, 3)}`)))))),
      el("p", {}, el("strong", {}, policy.default_action_name), " when no rule fires"),
      el("p", { class: "muted" }, "Export: ",
        el("a", { href: `/v1/agents/${agentId}/policy?format=c`, download: `policy-${agentId}.c` }, "C"), " · ",
        el("a", { href: `/v1/agents/${agentId}/policy?format=python`, download: `policy-${agentId}.py` }, "Python"), " · ",
        el("a", { href: `/v1/agents/${agentId}/policy?format=rust`, download: `policy-${agentId}.rs` }, "Rust")));
  };
  const build = () => attempt(async () => {
    status.textContent = "building…";
    try {
      const policy = await call("POST", `/v1/agents/${agentId}/policy`, {
        max_rules_per_action: Number(rules.value),
        max_conditions: Number(conditions.value),
      });
      shownBuild = policy.built_at_episode;
      servesCompact = (await call("GET", `/v1/agents/${agentId}`)).serves === "compact";
      show(policy);
      onBuilt(policy);
      status.textContent = "";
    } catch (e) {
      status.textContent = e.message;
    }
  });
  const load = () => call("GET", `/v1/agents/${agentId}/policy`)
    .then((policy) => { show(policy); return policy; })
    .catch(() => { show(null); return null; });
  if (agent.policy) load();
  else show(null);
  const follow = (fresh) => {
    const built = fresh.policy ? fresh.policy.built_at_episode : null;
    const serves = fresh.serves === "compact";
    if (built === shownBuild && serves === servesCompact) return;
    shownBuild = built;
    servesCompact = serves;
    if (built === null) show(null);
    else load().then((policy) => { if (policy) onBuilt(policy); });
  };
  const panel = el("section", { class: "panel", id: "policy-panel" },
    el("h2", {}, "Compact policy"),
    el("div", { class: "controls" },
      el("label", {}, "rules per action ", rules),
      el("label", {}, "conditions per rule ", conditions),
      el("button", { id: "build-policy", class: "primary", onclick: build }, "Build"), status),
    body);
  return { panel, follow };
}

/** The frame text for a compact decision: the action and the rule that fired (or the default). */
export function compactFrameText(decision) {
  if (!decision) return null;
  if (decision.default) return `compact policy: ${decision.action_name} (no rule fired: default)`;
  return `compact policy: ${decision.action_name} because ${decision.fired.map((f) => f.rule).join("; ")}`;
}
