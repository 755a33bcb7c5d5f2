// Remote agents (their environment is stepped by a client over the agent's /env WebSocket): the badge
// that says whether a client is connected and what the environment declares, whether the agent can
// take episodes now, and whether its declared solved threshold can be reached at all.

import { el } from "./dom.js";

/** What a remote agent without a client shows in place of its training controls. */
export const CLIENT_NOTE = "connect a client to train (agent.train(env, ...))";

/** What the replay of a remote agent without a client shows. */
export const REPLAY_NOTE = "Connect a client to replay: a remote agent's episodes are stepped by its client.";

/**
 * A remote agent's environment as its record says (`remote`, which carries the declaration on newer
 * servers) over its config's declaration (on its own page); null for an embedded agent. Fields it
 * knows nothing about are undefined; `maxSteps` is null when declared without a limit.
 */
export function remoteSpec(agent) {
  if (!agent.remote) return null;
  const declared = { ...agent.config?.remote, ...agent.remote };
  return {
    connected: Boolean(agent.remote.connected),
    features: declared.observations?.map((f) => (typeof f === "string" ? f : f.name)),
    actions: declared.actions,
    maxSteps: declared.max_episode_steps,
    solved: declared.solved_threshold ?? null,
    rewardPerStep: declared.reward_per_step ?? null,
  };
}

/** Whether `agent` is remote with no client connected: an episode it started would pause at once. */
export function needsClient(agent) {
  return Boolean(agent.remote) && !agent.remote.connected;
}

/**
 * The most an episode can return, as the server reckons it: every step rewarded up to the limit when
 * the reward per step is positive, a single step when it is a cost; Infinity when either is unknown.
 */
function bestReturn(spec) {
  if (spec.rewardPerStep == null || spec.maxSteps == null) return Infinity;
  return spec.rewardPerStep > 0 ? spec.rewardPerStep * spec.maxSteps : spec.rewardPerStep;
}

/** Whether the declared solved threshold is above what any episode can return. */
export function thresholdUnreachable(spec) {
  return spec.solved != null && spec.solved > bestReturn(spec);
}

/** The declared solved threshold a returns chart draws: null when none is declared or none can be reached. */
export const drawnThreshold = (spec) => (thresholdUnreachable(spec) ? null : spec.solved);

/** Why the declared threshold is not drawn, for people. */
export function unreachableText(spec) {
  return `The declared solved threshold ${spec.solved} is not drawn: it is out of reach, ${spec.maxSteps} steps rewarded ${spec.rewardPerStep} each return at most ${bestReturn(spec)}.`;
}

/** "2 features · 2 actions · ≤ 200 steps · solved at 195", with what is known. */
function specText(spec) {
  const parts = [];
  if (spec.features) parts.push(`${spec.features.length} features`);
  if (spec.actions) parts.push(`${spec.actions.length} actions`);
  if (spec.maxSteps !== undefined) parts.push(spec.maxSteps === null ? "no step limit" : `≤ ${spec.maxSteps} steps`);
  if (spec.solved != null) parts.push(`solved at ${spec.solved}${thresholdUnreachable(spec) ? " (unreachable)" : ""}`);
  return parts.join(" · ");
}

/** The declared names, for the spec's tooltip. */
function namesText(spec) {
  return [spec.features && `features: ${spec.features.join(", ")}`, spec.actions && `actions: ${spec.actions.join(", ")}`]
    .filter(Boolean).join("; ");
}

/**
 * Shows `agent`'s remote badge and declared environment in `node` (nothing for an embedded agent),
 * replacing its content only when what it shows changed.
 */
export function showRemote(node, agent) {
  const spec = remoteSpec(agent);
  const link = spec && (spec.connected ? "connected" : "disconnected");
  const text = spec ? `${link} ${specText(spec)} ${namesText(spec)}` : "";
  if (node.dataset.shown === text) return;
  node.dataset.shown = text;
  node.replaceChildren(...(spec ? [
    el("span", { class: `remote-badge ${link}`, "data-connected": String(spec.connected) }, `remote · ${link}`),
    " ",
    el("span", { class: "remote-spec", title: namesText(spec) }, specText(spec)),
  ] : []));
}
