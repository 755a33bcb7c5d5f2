// The Clausal dashboard: an agents table with lifecycle buttons and a create form, an agent page with
// live learning curves, clauses, feature importance and a rollout replay, and a compare page.
// Live events arrive over one WebSocket; a view subscribes to them before it fetches its history from
// the REST API, then applies the events the history does not hold yet.

import { all, call, onTokenRefusal, setToken, token, tokenRefused } from "./api.js";
import { attempt, el, fmt, label, toast } from "./dom.js";
import { compactFrameText, policyPanel } from "./policy.js";
import { policyMapPanel } from "./policy_map.js";
import { verifyPanel } from "./verify.js";
import { prunePanel } from "./prune.js";
import { keysView } from "./keys.js";
import { sweepsView, sweepView } from "./sweeps.js";
import { compareChart, lineChart, RATE_WINDOW_S, ReturnChart, trainingRates, xLabel, xOf } from "./charts.js";
import { drawFrame, drawMessage } from "./replay.js";
import { CLIENT_NOTE, drawnThreshold, needsClient, remoteSpec, REPLAY_NOTE, showRemote, thresholdUnreachable, unreachableText } from "./remote.js";
import { connect, onConnection, onEvent, opened, reconnect } from "./stream.js";

const view = document.getElementById("view");
const state = { agents: new Map(), presets: [], envs: new Map(), cleanup: [] };

/**
 * Which lifecycle buttons the agent's status allows, as the server says (`allowed`); train and resume
 * also wait for a remote agent's client, without which the agent would pause at its first step.
 */
function allowed(agent) {
  const commands = new Set(agent.allowed || []);
  const steps = !needsClient(agent);
  return {
    train: commands.has("train") && steps,
    pause: commands.has("pause"),
    resume: commands.has("resume") && steps,
    stop: commands.has("stop"),
  };
}

function lifecycleButtons(agent, episodesInput) {
  const can = allowed(agent);
  const act = (verb, body) => () =>
    attempt(async () => {
      await call("POST", `/v1/agents/${agent.id}/${verb}`, body);
      // The POST's answer can be older than status events that raced ahead of it on the stream, so
      // read the agent afresh; later events apply on top.
      mergeAgent(await call("GET", `/v1/agents/${agent.id}`));
    });
  return el(
    "div",
    { class: "actions" },
    el("button", { class: "primary", disabled: !can.train, onclick: () => act("train", { episodes: Number(episodesInput.value) || 300, eval_every: 50, eval_episodes: 10 })() }, "Train"),
    el("button", { disabled: !can.pause, onclick: act("pause") }, "Pause"),
    el("button", { disabled: !can.resume, onclick: act("resume") }, "Resume"),
    el("button", { disabled: !can.stop, onclick: act("stop") }, "Stop"),
    el("button", {
      onclick: () =>
        attempt(async () => {
          if (!confirm(`Delete agent ${label(agent)}?`)) return;
          await call("DELETE", `/v1/agents/${agent.id}`);
          state.agents.delete(agent.id);
          route();
        }),
    }, "Delete"),
  );
}

/** What the lifecycle controls depend on: they are rebuilt when it changes, not on every episode. */
const controlsKey = (agent) => `${agent.status} ${needsClient(agent)}`;

/**
 * Rebuilds the agent's lifecycle buttons in `buttonsSlot`; for a remote agent with no client, disables
 * the episodes input and says in `noteSlot` what training needs.
 */
function showControls(agent, episodesInput, buttonsSlot, noteSlot) {
  const waiting = needsClient(agent);
  episodesInput.disabled = waiting;
  buttonsSlot.replaceChildren(lifecycleButtons(agent, episodesInput));
  noteSlot.replaceChildren(...(waiting ? [el("p", { class: "muted client-note" }, CLIENT_NOTE)] : []));
}

/** "— environment_lost: environment lost: …": why the server put the agent where it is, if it said. */
function reasonText(agent) {
  if (!agent.reason) return "";
  return `— ${agent.reason_code ? `${agent.reason_code}: ` : ""}${agent.reason}`;
}

/** Shows the agent's status in `badge` and the server's reason for it in `reasonNode`. */
function showStatus(agent, badge, reasonNode) {
  badge.className = `status ${agent.status}`;
  setText(badge, agent.status);
  setText(reasonNode, reasonText(agent));
}

function mergeAgent(agent) {
  const old = state.agents.get(agent.id) || {};
  state.agents.set(agent.id, { ...old, ...agent });
  scheduleRender();
}

let renderPending = false;
let renderCurrent = () => {};
function scheduleRender() {
  if (renderPending) return;
  renderPending = true;
  requestAnimationFrame(() => {
    renderPending = false;
    renderCurrent();
  });
}

// ---------- agents view ----------

/** An evaluation as "mean ± std (n% wins)". */
const evaluationText = (ev) => `${fmt(ev.mean_return)} ± ${fmt(ev.std_return)} (${Math.round(ev.win_rate * 100)}% wins)`;

/** The learner's latest evaluation and, with keep-best, that of the policy the agent serves. */
function evaluationsText(progress) {
  const last = progress && progress.last_evaluation;
  const best = progress && progress.best_evaluation;
  if (!best) return last ? evaluationText(last) : "–";
  return `latest ${last ? evaluationText(last) : "–"} · served ${evaluationText(best)}`;
}

/** Sets a node's text only when it differs (leaves the node alone otherwise). */
function setText(node, text) {
  const value = String(text);
  if (node.textContent !== value) node.textContent = value;
}

const DEFAULT_PRESET = "cartpole-tm";

function agentsView() {
  const tbody = el("tbody");
  const table = el("div", { class: "table-scroll" }, el("table", {},
    el("thead", {}, el("tr", {}, ["Agent", "Environment", "Approximator", "Status", "Episodes", "Evaluation", "Steps/s", "Train episodes", ""].map((h) => el("th", { scope: "col" }, h)))),
    tbody));
  // One row per agent, kept across renders: a render updates the cells whose value changed (and the
  // buttons when the status did), so an episodes count being typed, or a focused button, stays.
  const rows = new Map();
  const empty = el("tr", {}, el("td", { colspan: "9", class: "muted" }, "No agents yet: create one below."));
  const newRow = (a) => {
    const episodes = el("input", { type: "number", min: "1", value: "300", "aria-label": `episodes to train ${label(a)}`, style: "width:6rem" });
    const cells = {
      link: el("a", { href: `#/agent/${a.id}` }),
      env: el("span"),
      remote: el("div", { class: "remote" }),
      approximator: el("td"),
      status: el("span"),
      reason: el("span", { class: "reason" }),
      episodes: el("td", { "data-field": "episodes" }),
      evaluation: el("td"),
      rate: el("td"),
      note: el("div"),
      buttons: el("td"),
    };
    const tr = el("tr", { "data-agent": a.id },
      el("td", {}, cells.link), el("td", {}, cells.env, cells.remote), cells.approximator,
      el("td", {}, cells.status, " ", cells.reason),
      cells.episodes, cells.evaluation, cells.rate, el("td", {}, episodes, cells.note), cells.buttons);
    return { tr, cells, episodes, controls: null };
  };
  const render = () => {
    for (const [id, row] of rows) {
      if (!state.agents.has(id)) {
        row.tr.remove();
        rows.delete(id);
      }
    }
    for (const a of state.agents.values()) {
      let row = rows.get(a.id);
      if (!row) {
        row = newRow(a);
        rows.set(a.id, row);
        tbody.append(row.tr);
      }
      const { cells } = row;
      setText(cells.link, label(a));
      setText(cells.env, a.env);
      showRemote(cells.remote, a);
      setText(cells.approximator, a.approximator);
      showStatus(a, cells.status, cells.reason);
      setText(cells.episodes, a.progress ? a.progress.episodes : 0);
      setText(cells.evaluation, evaluationsText(a.progress));
      setText(cells.rate, a.progress ? fmt(a.progress.steps_per_s, 0) : "–");
      if (row.controls !== controlsKey(a)) {
        row.controls = controlsKey(a);
        showControls(a, row.episodes, cells.buttons, cells.note);
      }
    }
    // A server that refuses the token lists nothing: the token banner says why, not "no agents".
    if (state.agents.size || tokenRefused()) empty.remove();
    else if (!empty.isConnected) tbody.append(empty);
  };
  renderCurrent = render;
  render();

  const preset = el("select", { id: "preset" }, state.presets.map((p) => el("option", { value: p.name }, p.name.includes("thesis") ? `${p.name} (thesis replica)` : p.name)));
  if (state.presets.some((p) => p.name === DEFAULT_PRESET)) preset.value = DEFAULT_PRESET;
  const name = el("input", { id: "agent-name", maxlength: "64", placeholder: "optional" });
  const config = el("textarea", { id: "agent-config", spellcheck: "false", "aria-describedby": "config-help config-error" }, "{}");
  const error = el("p", { id: "config-error", class: "field-error", role: "alert" });
  const description = el("p", { class: "muted" });
  const describe = () => {
    const p = state.presets.find((x) => x.name === preset.value);
    description.textContent = p ? p.description : "";
  };
  preset.addEventListener("change", describe);
  describe();
  const form = el("form", {
    id: "create-form",
    onsubmit: (e) => {
      e.preventDefault();
      error.textContent = "";
      let patch;
      try {
        patch = JSON.parse(config.value || "{}");
      } catch (err) {
        error.textContent = `config is not valid JSON: ${err.message}`;
        config.focus();
        return;
      }
      const body = { preset: preset.value, config: patch };
      if (name.value) body.name = name.value;
      call("POST", "/v1/agents", body)
        .then((agent) => {
          mergeAgent(agent);
          name.value = "";
        })
        .catch((err) => {
          error.textContent = err.message;
          config.focus();
        });
    },
  },
    el("label", { for: "preset" }, "Preset"), preset, description,
    el("label", { for: "agent-name" }, "Name"), name,
    el("label", { for: "agent-config" }, "Config (merged into the preset, JSON merge patch)"),
    el("p", { id: "config-help", class: "muted" }, 'e.g. {"seed": 2, "approximator": {"tm": {"clauses": 500}}}'),
    config, error,
    el("div", { class: "actions" },
      el("button", { type: "button", onclick: () => { const p = state.presets.find((x) => x.name === preset.value); config.value = JSON.stringify(p ? p.config : {}, null, 2); } }, "Show full preset config"),
      el("button", { type: "submit", class: "primary", id: "create" }, "Create agent")));

  view.replaceChildren(
    el("h1", {}, "Agents"),
    el("section", { class: "panel" }, table),
    el("section", { class: "panel" }, el("h2", {}, "Create an agent"), form));
}

// ---------- agent view ----------

async function agentView(id, current) {
  const cleanup = state.cleanup;
  // Subscribe before fetching the history so that no event falls between the two: until the history
  // is in, this agent's events (and `lagged`) wait in `buffered`; then those the history does not
  // hold yet are applied. `lagged` (events were lost) fetches the history again the same way.
  let buffered = [];
  let apply = null; // applies one live event, once the page is built
  cleanup.push(onEvent((event) => {
    if (event.type !== "lagged" && event.agent !== id) return;
    if (buffered) buffered.push(event);
    else apply(event);
  }));
  const flush = () => {
    const pending = buffered;
    buffered = null;
    pending.forEach((event) => apply(event));
  };
  const fetchHistory = () => Promise.all([all(`/v1/agents/${id}/episodes`), all(`/v1/agents/${id}/evaluations`)]);
  const [agent, [firstEpisodes, firstEvaluations]] = await Promise.all([call("GET", `/v1/agents/${id}`), fetchHistory()]);
  // A remote environment's declared feature names label its replay.
  const featureNames = (agent.config?.remote?.observations || []).map((f) => f.name);
  const embedded = agent.config?.remote ? null : (await all("/v1/environments")).find((e) => e.name === agent.env);
  const observationNames = featureNames.length ? featureNames : (embedded?.observations || []).map((f) => f.name);
  const actionNames = agent.config?.remote?.actions || embedded?.actions || [];
  if (!current()) return; // the user has moved on: paint nothing
  mergeAgent(agent);
  // A remote agent's threshold is the one it declares (its env may share an embedded one's name).
  const remote = remoteSpec(agent);
  const solved = remote ? drawnThreshold(remote) : state.envs.get(agent.env)?.solved_threshold ?? null;
  let episodes = firstEpisodes;
  let evaluations = firstEvaluations;

  const title = el("h1", {}, `${label(agent)} `, el("span", { class: "muted" }, `${agent.env} · ${agent.approximator}`));
  const statusBadge = el("span", { class: "status" });
  const reasonLine = el("span", { class: "reason", id: "status-reason" });
  const remoteBox = el("div", { class: "remote", id: "remote" });
  const buttonsSlot = el("div");
  const noteSlot = el("div");
  const episodesInput = el("input", { type: "number", min: "1", value: "300", "aria-label": "episodes to train", style: "width:6rem" });
  const statEls = {};
  const statBoxes = {};
  const stats = el("div", { class: "stats" }, ["episodes", "steps", "steps/s", "epsilon", "last evaluation", "served policy"].map((k) => {
    statEls[k] = el("strong", {}, "–");
    statBoxes[k] = el("div", {}, el("span", {}, k), statEls[k]);
    return statBoxes[k];
  }));

  const chartBox = el("div", { class: "chart", id: "returns-chart" });
  const thresholdNote = remote && thresholdUnreachable(remote) ? [el("p", { class: "muted", id: "threshold-note" }, unreachableText(remote))] : [];
  const smoothing = el("input", { id: "smoothing", type: "range", min: "0", max: "0.99", step: "0.01", value: "0.9" });
  const smoothingValue = el("output", { for: "smoothing" }, "0.90");
  const epsBox = el("div", { class: "chart" });
  const rateBox = el("div", { class: "chart", id: "rate-chart" });
  // What people debug learning with: TD error and mean max-Q of the updates and greedy steps, and for
  // Tsetlin machines how many literals a clause holds and how many clauses fire.
  const tdBox = el("div", { class: "chart", id: "td-chart" });
  const qBox = el("div", { class: "chart", id: "maxq-chart" });
  const literalsBox = el("div", { class: "chart", id: "literals-chart" });
  const firingBox = el("div", { class: "chart", id: "firing-chart" });
  const learningStarts = agent.config && agent.config.training ? agent.config.training.learning_starts ?? 0 : 0;
  const rateNote = el("p", { class: "muted" }, `Over ${RATE_WINDOW_S} s of wall time; the warm-up before learning starts (${learningStarts} steps of random actions, nothing trained) is left out.`);
  let mode = localStorage.getItem("clausal.xaxis") || "steps";
  const axisSelect = xAxisSelect("x-axis", mode, (m) => {
    mode = m;
    rebuildCharts();
  });

  const clausesBox = el("div", { id: "clauses" }, el("p", { class: "muted" }, "Clauses appear once the agent has learnt some."));
  const heatBox = el("div", { id: "importance", class: "heat" });
  const clausesPanel = el("section", { class: "panel", id: "clause-panel" }, el("h2", {}, "Top clauses per action"), clausesBox, el("h2", {}, "Literal importance"), heatBox);

  const canvas = el("canvas", { class: "replay", id: "replay-canvas", "aria-label": "rollout replay" });
  const frameInfo = el("div", { id: "frame-info", "aria-live": "polite" });
  const frameSlider = el("input", { type: "range", min: "0", max: "0", value: "0", "aria-label": "frame", id: "frame" });
  const seedInput = el("input", { type: "number", min: "0", value: "7", "aria-label": "rollout seed", style: "width:6rem" });
  let rollout = null;
  let timer = null;
  const showFrame = (i) => {
    if (!rollout) return;
    const f = rollout.frames[i];
    frameSlider.value = String(i);
    drawFrame(canvas, rollout.env, f.state, featureNames);
    document.querySelectorAll("#policy-panel li.fired").forEach((li) => li.classList.remove("fired"));
    const compact = compactFrameText(f.compact);
    if (f.compact) {
      for (const r of f.compact.fired) document.querySelector(`#policy-panel li[data-rule="${r.action}-${r.index}"]`)?.classList.add("fired");
    }
    frameInfo.replaceChildren(
      el("p", {}, `t = ${f.t}: action ${f.action_name}, Q = [${f.q_values.map((q) => fmt(q, 2)).join(", ")}]`),
      ...(compact ? [el("p", { id: "frame-compact" }, compact)] : []),
      ...(f.fired.length && rollout.votes_lower_q ? [el("p", { class: "muted" }, "these clauses lower the action's Q (an optimistic machine counting down)")] : []),
      f.fired.length ? el("ul", { class: "rules" }, f.fired.map((c) => el("li", {}, `${c.rule} `, el("span", { class: "weight" }, `(w ${c.weight}, ${fmt(100 * c.share, 0)}%)`)))) : el("p", { class: "muted" }, "no clause fired for the chosen action"));
  };
  const play = () => {
    clearInterval(timer);
    timer = setInterval(() => {
      const next = Number(frameSlider.value) + 1;
      if (!rollout || next >= rollout.frames.length) return clearInterval(timer);
      showFrame(next);
    }, 40);
  };
  cleanup.push(() => clearInterval(timer));
  frameSlider.addEventListener("input", () => showFrame(Number(frameSlider.value)));
  const loadRollout = el("button", { id: "load-rollout", class: "primary", onclick: () => attempt(async () => {
    rollout = await call("GET", `/v1/agents/${id}/rollout?seed=${Number(seedInput.value) || 0}`);
    frameSlider.max = String(rollout.frames.length - 1);
    canvas.dataset.frames = String(rollout.frames.length);
    canvas.setAttribute("aria-label", "rollout replay");
    showFrame(0);
    play();
  }) }, "Replay greedy episode");
  // A remote agent rolls out through its client: without one the canvas says so, and nothing loads.
  let replayBlocked = null;
  const showReplayState = (a) => {
    if (needsClient(a) === replayBlocked) return;
    replayBlocked = needsClient(a);
    loadRollout.disabled = replayBlocked;
    if (rollout) return; // the episode shown stays playable
    drawMessage(canvas, replayBlocked ? REPLAY_NOTE : "");
    canvas.setAttribute("aria-label", replayBlocked ? REPLAY_NOTE : "rollout replay");
  };
  const replayPanel = el("section", { class: "panel", id: "replay-panel" }, el("h2", {}, "Greedy rollout replay"),
    el("div", { class: "controls" },
      el("label", {}, "seed ", seedInput),
      loadRollout,
      el("button", { onclick: play }, "Play"),
      el("button", { onclick: () => clearInterval(timer) }, "Pause"),
      frameSlider),
    canvas, frameInfo);
  const policyCard = policyPanel(agent, () => { rollout = null; });

  view.replaceChildren(
    title,
    el("section", { class: "panel" }, remoteBox,
      el("div", { class: "controls" }, statusBadge, reasonLine), el("div", { class: "controls" }, el("label", {}, "episodes ", episodesInput), buttonsSlot, noteSlot), stats),
    el("section", { class: "panel" }, el("h2", {}, "Return per episode"),
      el("div", { class: "controls" }, el("label", { for: "smoothing" }, "smoothing"), smoothing, smoothingValue, axisSelect), chartBox, ...thresholdNote),
    el("div", { class: "grid two" },
      el("section", { class: "panel" }, el("h2", {}, "Exploration ε"), epsBox),
      el("section", { class: "panel" }, el("h2", {}, "Training speed (steps/s)"), rateBox, rateNote)),
    el("div", { class: "grid two" },
      el("section", { class: "panel" }, el("h2", {}, "Mean |TD error| of the updates"), tdBox),
      el("section", { class: "panel" }, el("h2", {}, "Mean max-Q at greedy steps"), qBox)),
    el("div", { class: "grid two" },
      el("section", { class: "panel" }, el("h2", {}, "Literals per clause"), literalsBox),
      el("section", { class: "panel" }, el("h2", {}, "Share of clauses firing"), firingBox)),
    el("div", { class: "grid two" }, clausesPanel, replayPanel),
    policyCard.panel,
    ...[prunePanel(agent)].filter(Boolean),
    el("div", { class: "grid two" }, policyMapPanel(id, observationNames), verifyPanel(id, observationNames, actionNames)));

  let chart, epsChart, rateChart, learningCharts;
  let rates = [];
  const destroyCharts = () => {
    if (chart) [chart, epsChart, rateChart, ...learningCharts.map(([c]) => c)].forEach((c) => c.destroy());
    chart = epsChart = rateChart = learningCharts = null;
  };
  cleanup.push(destroyCharts);
  const rebuildCharts = () => {
    destroyCharts();
    chart = new ReturnChart(chartBox, solved, mode);
    chart.smoothing = Number(smoothing.value);
    epsChart = lineChart(epsBox, "ε", "#9a6700", xLabel(mode));
    rateChart = lineChart(rateBox, "steps/s", "#1a7f37", xLabel(mode));
    learningCharts = [
      [lineChart(tdBox, "|TD error|", "#cf222e", xLabel(mode)), "td_error"],
      [lineChart(qBox, "max Q", "#0969da", xLabel(mode)), "mean_max_q"],
      [lineChart(literalsBox, "literals", "#8250df", xLabel(mode)), "literals_per_clause"],
      [lineChart(firingBox, "share", "#bf8700", xLabel(mode)), "firing_share"],
    ];
    redrawSeries();
  };
  const redrawSeries = () => {
    if (!chart) return;
    chart.update(episodes, evaluations, state.agents.get(id)?.progress?.best_evaluation ?? null);
    const x = episodes.map((e) => xOf(e, mode));
    epsChart.setData([x, episodes.map((e) => e.epsilon)]);
    rates = trainingRates(episodes, learningStarts);
    rateChart.setData([x, rates]);
    rateBox.dataset.points = String(rates.filter((r) => r !== null).length);
    for (const [c, field] of learningCharts) c.setData([x, episodes.map((e) => e[field] ?? null)]);
  };
  smoothing.addEventListener("input", () => {
    chart.smoothing = Number(smoothing.value);
    smoothingValue.textContent = Number(smoothing.value).toFixed(2);
    redrawSeries();
  });

  const renderClauses = (report) => {
    if (!report || !report.actions) return;
    clausesBox.replaceChildren(...report.actions.map((a) => el("div", { class: "action-clauses" },
      el("h3", {}, `${a.action_name} `, el("span", { class: "muted" }, `(${a.total_clauses} active clauses)`)),
      a.clauses.length ? el("ol", { class: "rules" }, a.clauses.map((c) => el("li", {}, `${c.rule} `, el("span", { class: "weight" }, `w ${c.weight} · fired ${c.fired ?? "–"}`)))) : el("p", { class: "muted" }, "none yet"))));
    const max = Math.max(1e-9, ...report.literal_importance.flatMap((f) => f.bits.map((b) => b.positive + b.negative)));
    heatBox.replaceChildren(...report.literal_importance.map((f) => el("div", { class: "heat-row" },
      el("span", {}, `${f.feature} (${fmt(f.importance, 0)})`),
      el("div", { class: "heat-cells" }, f.bits.map((b) => el("span", { title: `${b.meaning}: ${fmt(b.positive, 0)} / ¬ ${fmt(b.negative, 0)}`, style: `opacity:${(0.08 + 0.92 * (b.positive + b.negative) / max).toFixed(3)}` }))))));
  };
  const loadClauses = () => call("GET", `/v1/agents/${id}/clauses?limit=8`).then(renderClauses).catch((e) => {
    if (e.code === "not_interpretable") clausesBox.replaceChildren(el("p", { class: "muted" }, "An MLP has no clauses to show."));
  });
  loadClauses();

  let shownControls = null;
  const render = () => {
    const a = state.agents.get(id);
    if (!a) return;
    showRemote(remoteBox, a);
    showStatus(a, statusBadge, reasonLine);
    showReplayState(a);
    if (controlsKey(a) !== shownControls) {
      shownControls = controlsKey(a);
      showControls(a, episodesInput, buttonsSlot, noteSlot);
    }
    const last = episodes[episodes.length - 1];
    statEls.episodes.textContent = a.progress.episodes;
    statEls.steps.textContent = a.progress.steps;
    const rate = rates.length ? rates[rates.length - 1] : null;
    statEls["steps/s"].textContent = fmt(rate ?? a.progress.steps_per_s, 0);
    statEls.epsilon.textContent = last ? fmt(last.epsilon, 3) : "–";
    const ev = evaluations[evaluations.length - 1];
    statEls["last evaluation"].textContent = ev ? `${fmt(ev.mean_return)} ± ${fmt(ev.std_return)}` : "–";
    // With keep-best the agent serves the policy of its best evaluation, not the learner's latest.
    const best = a.progress.best_evaluation;
    statBoxes["served policy"].hidden = !best;
    statEls["served policy"].textContent = best ? `${fmt(best.mean_return)} ± ${fmt(best.std_return)} (after episode ${best.after_episode})` : "–";
    redrawSeries();
  };
  renderCurrent = render;
  rebuildCharts();
  render();

  const resync = async () => {
    buffered = [];
    try {
      [episodes, evaluations] = await fetchHistory();
    } catch (e) {
      toast(e.message || String(e));
    }
    if (!current()) return;
    flush();
    scheduleRender();
  };
  // An evaluation may make its policy the served one (keep-best), which the server records after it
  // sends the evaluation: the agent's next episode reads the agent's record afresh.
  let servedStale = false;
  const refreshServed = () => {
    call("GET", `/v1/agents/${id}`).then((fresh) => {
      if (!current()) return;
      mergeAgent(fresh);
      policyCard.follow(fresh);
    }).catch(() => {});
  };
  apply = (event) => {
    if (servedStale && event.type === "episode" && current()) {
      servedStale = false;
      refreshServed();
    }
    if (event.type === "lagged") {
      resync();
    } else if (event.type === "episode") {
      const last = episodes[episodes.length - 1];
      if (last && event.episode <= last.episode) return; // already in the history
      episodes.push(event);
      const a = state.agents.get(id);
      if (a) a.progress = { ...a.progress, episodes: event.episode, steps: event.total_steps };
      scheduleRender();
    } else if (event.type === "evaluation") {
      const last = evaluations[evaluations.length - 1];
      if (last && event.after_episode <= last.after_episode) return; // already in the history
      evaluations.push(event);
      servedStale = true;
      scheduleRender();
    } else if (event.type === "clauses") {
      renderClauses(event);
    } else if (event.type === "status" && current()) {
      // A job's end can change the policy the agent serves (keep-best): read its record afresh.
      servedStale = false;
      refreshServed();
    }
  };
  flush();
}

// ---------- compare view ----------

/** A steps/episodes choice for the x-axis of return curves; the choice is remembered. */
function xAxisSelect(id, mode, onChange) {
  const select = el("select", { id }, el("option", { value: "steps" }, "environment steps"), el("option", { value: "episodes" }, "episodes"));
  select.value = mode;
  select.addEventListener("change", () => {
    localStorage.setItem("clausal.xaxis", select.value);
    onChange(select.value);
  });
  return el("label", {}, "x-axis ", select);
}

function compareView(current) {
  const chartBox = el("div", { class: "chart", id: "compare-chart" });
  const weight = el("input", { type: "range", min: "0", max: "0.99", step: "0.01", value: "0.9", id: "compare-smoothing" });
  let mode = localStorage.getItem("clausal.xaxis") || "steps";
  const axisSelect = xAxisSelect("compare-x-axis", mode, (m) => {
    mode = m;
    draw();
  });
  const boxes = [...state.agents.values()].map((a) => el("label", {}, el("input", { type: "checkbox", value: a.id, checked: true }), `${label(a)} (${a.approximator})`));
  let plot = null;
  let draws = 0;
  state.cleanup.push(() => plot && plot.destroy());
  const draw = () => attempt(async () => {
    const n = ++draws;
    const chosen = boxes.map((b) => b.querySelector("input")).filter((i) => i.checked).map((i) => state.agents.get(i.value));
    const runs = await Promise.all(chosen.map(async (a) => ({ label: `${label(a)} · ${a.approximator}`, episodes: await all(`/v1/agents/${a.id}/episodes`) })));
    if (n !== draws || !current()) return; // a newer draw or another view took over
    plot = compareChart(chartBox, runs, Number(weight.value), mode, plot);
  });
  boxes.forEach((b) => b.addEventListener("change", draw));
  weight.addEventListener("change", draw);
  view.replaceChildren(el("h1", {}, "Compare agents"),
    el("section", { class: "panel" },
      el("div", { class: "compare-list" }, boxes.length ? boxes : el("p", { class: "muted" }, "No agents yet.")),
      el("div", { class: "controls" }, el("label", { for: "compare-smoothing" }, "smoothing"), weight, axisSelect),
      chartBox));
  draw();
}

// ---------- routing and start-up ----------

// Bumped by every route(): a view's async work checks with current() that it is still the view shown,
// so a slow view cannot paint over the next one.
let navigation = 0;

async function route() {
  const nav = ++navigation;
  const current = () => nav === navigation;
  state.cleanup.forEach((f) => f());
  state.cleanup = [];
  renderCurrent = () => {};
  const [, page, id] = location.hash.split("/");
  document.querySelectorAll("[data-nav]").forEach((a) => a.toggleAttribute("aria-current", a.dataset.nav === ({ sweep: "sweeps", agent: "agents" }[page] || page || "agents")));
  document.querySelectorAll("[data-nav][aria-current]").forEach((a) => a.setAttribute("aria-current", "page"));
  await attempt(async () => {
    if (page === "agent" && id) await agentView(id, current);
    else if (page === "compare") compareView(current);
    else if (page === "keys") await keysView(view, current);
    else if (page === "sweeps" || page === "sweep") {
      if (id) await sweepView(view, id, state.cleanup, current);
      else await sweepsView(view, state.cleanup, current);
    }
    else agentsView();
  });
  if (current()) view.focus();
}

async function load() {
  await attempt(async () => {
    const [agents, presets, envs] = await Promise.all([all("/v1/agents"), all("/v1/presets"), all("/v1/environments")]);
    // A listed agent keeps what its page fetched (its config); agents gone from the list are dropped.
    state.agents = new Map(agents.map((a) => [a.id, { ...state.agents.get(a.id), ...a }]));
    state.presets = presets;
    state.envs = new Map(envs.map((e) => [e.name, e]));
  });
}

onEvent((event) => {
  if (event.type === "status") {
    const a = state.agents.get(event.agent);
    if (a) {
      a.status = event.status;
      a.allowed = event.allowed;
      a.reason = event.reason;
      a.reason_code = event.reason_code;
      a.progress = { ...a.progress, episodes: event.episodes, steps: event.steps };
      scheduleRender();
    } else {
      call("GET", `/v1/agents/${event.agent}`).then(mergeAgent).catch(() => {});
    }
  } else if (event.type === "evaluation") {
    const a = state.agents.get(event.agent);
    if (a) {
      a.progress = { ...a.progress, last_evaluation: event };
      scheduleRender();
    }
  } else if (event.type === "remote") {
    // A client attached to a remote agent's environment, or left it.
    const a = state.agents.get(event.agent);
    if (a) {
      a.remote = { ...a.remote, connected: event.connected };
      scheduleRender();
    }
  } else if (event.type === "lagged") {
    load().then(scheduleRender);
  }
});

/** Says beside the token field that the server refuses the token (none, or a wrong one), or clears it. */
function showTokenRefusal(refused) {
  const message = document.getElementById("token-refused");
  message.hidden = !refused;
  message.textContent = !refused ? "" : token() ? "The server refused this token: enter the right one above." : "This server needs a token: enter it above.";
  document.getElementById("token").setAttribute("aria-invalid", String(refused));
  scheduleRender();
}
onTokenRefusal(showTokenRefusal);

onConnection((live) => {
  const c = document.getElementById("connection");
  c.textContent = live ? "live" : "reconnecting…";
  c.classList.toggle("live", live);
});

document.getElementById("token").value = token();
document.getElementById("token-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  setToken(document.getElementById("token").value.trim());
  reconnect();
  await opened(); // subscribed before anything is fetched
  await load();
  route();
});

window.addEventListener("hashchange", route);
connect();
await opened(); // subscribed before anything is fetched
await load();
route();
