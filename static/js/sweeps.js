// The sweeps views: a list of sweeps with a form that starts one from a JSON spec, and a sweep's page
// with its progress, the results table (best first) and, for the chosen setting, every seed's
// learning curve. Both refresh when the stream reports a trial's end. `current()` says whether the
// view is still the one shown: a render that finds it is not does nothing.

import { all, call } from "./api.js";
import { compareChart } from "./charts.js";
import { attempt, el, fmt } from "./dom.js";
import { onEvent } from "./stream.js";

const EXAMPLE = {
  name: "tm-clauses",
  base: { preset: "cartpole-tm" },
  grid: { "approximator.tm.clauses": [250, 500], "approximator.tm.T": [1000, 5000] },
  seeds: [1, 2, 3],
  budget: { steps: 20000 },
  eval_episodes: 20,
};

const progressText = (p) => `${p.done}/${p.total} done · ${p.running} running${p.failed ? ` · ${p.failed} failed` : ""}`;

/** The list of sweeps and a form to start one. */
export async function sweepsView(view, cleanup, current) {
  const tbody = el("tbody");
  let renders = 0;
  const render = async () => {
    const n = ++renders;
    const sweeps = await all("/v1/sweeps");
    if (n !== renders || !current()) return; // a newer render or another view took over
    tbody.replaceChildren(...sweeps.map((s) => el("tr", { "data-sweep": s.id },
      el("td", {}, el("a", { href: `#/sweep/${s.id}` }, s.name)),
      el("td", {}, el("span", { class: `status ${s.status}` }, s.status)),
      el("td", {}, progressText(s.progress)),
      el("td", {}, s.best == null ? "–" : `setting ${s.best}`),
      el("td", {}, new Date(s.created_at).toLocaleString()))));
    if (!sweeps.length) tbody.append(el("tr", {}, el("td", { colspan: "5", class: "muted" }, "No sweeps yet: start one below.")));
  };
  const spec = el("textarea", { id: "sweep-spec", spellcheck: "false", rows: "12", "aria-describedby": "sweep-error" }, JSON.stringify(EXAMPLE, null, 2));
  const error = el("p", { id: "sweep-error", class: "field-error", role: "alert" });
  const form = el("form", { id: "sweep-form", class: "panel", onsubmit: (e) => {
    e.preventDefault();
    error.textContent = "";
    attempt(async () => {
      let body;
      try {
        body = JSON.parse(spec.value);
      } catch (err) {
        error.textContent = `not JSON: ${err.message}`;
        return;
      }
      try {
        const sweep = await call("POST", "/v1/sweeps", body);
        location.hash = `#/sweep/${sweep.id}`;
      } catch (err) {
        error.textContent = err.message;
      }
    });
  } },
  el("h2", {}, "Start a sweep"),
  el("p", { class: "muted" }, "Paths address the agent configuration; a setting is a grid point (× a random sample); every setting runs with every seed."),
  el("label", { for: "sweep-spec" }, "spec (JSON)"), spec, error,
  el("button", { type: "submit", class: "primary", id: "start-sweep" }, "Start"));
  view.replaceChildren(el("h1", {}, "Sweeps"),
    el("section", { class: "panel" }, el("div", { class: "table-wrap" }, el("table", {},
      el("thead", {}, el("tr", {}, ["name", "status", "progress", "best", "created"].map((h) => el("th", {}, h)))), tbody))),
    form);
  cleanup.push(onEvent((event) => {
    if (event.type === "sweep_progress" || event.type === "sweep_finished") render();
  }));
  await render();
}

/** One sweep: progress, the results table, the chosen setting's curves. */
export async function sweepView(view, id, cleanup, current) {
  const title = el("h1", {});
  const status = el("span", { class: "status" });
  const progress = el("span", {});
  const tbody = el("tbody");
  const chartBox = el("div", { class: "chart", id: "sweep-chart" });
  const failures = el("section", { class: "panel", id: "sweep-failures", hidden: true });
  const where = el("p", { class: "muted", id: "sweep-executor" });
  const chartTitle = el("h2", {}, "Learning curves");
  let chosen = null;
  let sweep = null;
  let plot = null;
  cleanup.push(() => plot && plot.destroy());
  const showCurves = () => {
    const setting = chosen ?? sweep.table.best ?? 0;
    const runs = sweep.trials
      .filter((t) => t.setting === setting && t.result && t.result.curve)
      .map((t) => ({
        label: `seed ${t.seed}`,
        episodes: t.result.curve.map(([steps, ret], i) => ({ episode: i + 1, total_steps: steps, return: ret })),
      }));
    chartTitle.textContent = `Learning curves of setting ${setting} (one line per seed)`;
    plot = compareChart(chartBox, runs, 0, "steps", plot);
  };
  let cancel = null;
  let renders = 0;
  const render = async () => {
    const n = ++renders;
    const fresh = await call("GET", `/v1/sweeps/${id}?curves=true`);
    if (n !== renders || !current()) return; // a newer render or another view took over
    sweep = fresh;
    title.replaceChildren(`${sweep.name} `, el("span", { class: "muted" }, id));
    status.className = `status ${sweep.status}`;
    status.textContent = sweep.status;
    progress.textContent = progressText(sweep.progress);
    cancel.disabled = sweep.status !== "running";
    where.textContent = sweep.cluster
      ? `On Slurm: array job ${sweep.cluster.job ?? "(not submitted)"}, plan in ${sweep.cluster.dir}`
      : "On this server's workers";
    const failed = sweep.trials.filter((t) => t.result && t.result.outcome === "failed");
    failures.hidden = failed.length === 0;
    failures.replaceChildren(el("h2", {}, `Failed trials (${failed.length})`),
      ...failed.map((t) => el("div", { class: "failure" },
        el("p", {}, `trial ${t.index} · setting ${t.setting} · seed ${t.seed}`),
        el("pre", {}, t.result.reason ?? ""))));
    tbody.replaceChildren(...sweep.table.rows.map((r, rank) => el("tr", {
      "data-setting": String(r.setting),
      class: r.setting === (chosen ?? sweep.table.best) ? "chosen" : "",
      tabindex: "0",
      onclick: () => { chosen = r.setting; render(); },
      onkeydown: (e) => { if (e.key === "Enter") { chosen = r.setting; render(); } },
    },
    el("td", {}, String(rank + 1)),
    el("td", {}, Object.entries(r.values).map(([k, v]) => `${k} = ${JSON.stringify(v)}`).join(", ") || "(base)"),
    el("td", {}, `${r.seeds_done}/${r.seeds_total}`),
    el("td", {}, r.mean_return == null ? "–" : `${fmt(r.mean_return)} ± ${fmt(r.std_return)}`),
    el("td", {}, fmt(r.win_rate, 2)),
    el("td", {}, fmt(r.training_win_rate, 2)),
    el("td", {}, fmt(r.steps, 0)),
    el("td", {}, fmt(r.wall_s, 1)))));
    showCurves();
  };
  cancel = el("button", { id: "cancel-sweep", onclick: () => attempt(async () => { await call("POST", `/v1/sweeps/${id}/cancel`, {}); render(); }) }, "Cancel");
  const buttons = el("div", { class: "actions" },
    cancel,
    el("button", { onclick: () => attempt(async () => {
      if (!confirm("Delete this sweep and its trial agents?")) return;
      await call("DELETE", `/v1/sweeps/${id}`);
      location.hash = "#/sweeps";
    }) }, "Delete"),
    el("a", { href: `#/agents` }, "agents"));
  view.replaceChildren(title,
    el("section", { class: "panel" }, el("div", { class: "controls" }, status, progress, buttons), where),
    el("section", { class: "panel" }, el("h2", {}, "Results (best first; click a row for its curves)"),
      el("div", { class: "table-wrap" }, el("table", { id: "sweep-table" },
        el("thead", {}, el("tr", {}, ["rank", "setting", "seeds", "mean return ± std", "win rate", "train win", "steps", "wall s"].map((h) => el("th", {}, h)))), tbody))),
    failures,
    el("section", { class: "panel" }, chartTitle, chartBox));
  cleanup.push(onEvent((event) => {
    if ((event.type === "sweep_progress" || event.type === "sweep_finished") && event.sweep === id) render();
  }));
  await render();
}
