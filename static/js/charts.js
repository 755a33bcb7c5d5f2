// Learning curves with uPlot: episode returns (raw and EMA-smoothed, as TensorBoard smooths), greedy
// evaluations on top, and the environment's solved threshold as a line (none when it has none an
// episode can reach).

import uPlot from "../vendor/uplot/uPlot.esm.js";

/** TensorBoard-style exponential moving average with debiasing. */
export function ema(values, weight) {
  const out = [];
  let last = 0;
  let n = 0;
  for (const v of values) {
    n += 1;
    last = last * weight + (1 - weight) * v;
    out.push(weight === 0 ? v : last / (1 - Math.pow(weight, n)));
  }
  return out;
}

const palette = ["#2463eb", "#c0362c", "#1a7f37", "#9a6700", "#7c3aed", "#0e7490", "#be185d", "#4b5563"];

export function color(i) {
  return palette[i % palette.length];
}

function size(element, height = 260) {
  return { width: Math.max(280, element.clientWidth - 8), height };
}

/**
 * A uPlot in `element` that follows the element's width. Its ResizeObserver is disconnected when the
 * plot is destroyed: whoever replaces the chart or leaves its view must call destroy().
 */
function plotIn(element, opts, data) {
  const observer = new ResizeObserver(() => plot.setSize(size(element, opts.height)));
  const plot = new uPlot({ ...opts, ...size(element, opts.height), hooks: { destroy: [() => observer.disconnect()] } }, data, element);
  observer.observe(element);
  return plot;
}

/** The x value of an episode: environment steps (the RL convention) or the episode number. */
export function xOf(episode, mode) {
  return mode === "episodes" ? episode.episode : episode.total_steps;
}

/** The x-axis label of a mode. */
export function xLabel(mode) {
  return mode === "episodes" ? "episode" : "environment steps";
}

/** A returns chart for one agent; call update() with its episodes and evaluations. */
export class ReturnChart {
  constructor(element, solved, mode) {
    this.element = element;
    this.solved = solved;
    this.smoothing = 0.9;
    this.mode = mode;
    this.plot = plotIn(
      element,
      {
        height: 260,
        scales: { x: { time: false } },
        axes: [{ label: xLabel(mode) }, { label: "return" }],
        series: [
          {},
          { label: "return", stroke: "#9db4f0", width: 1 },
          { label: "smoothed", stroke: "#2463eb", width: 2 },
          { label: "evaluation", stroke: "#c0362c", width: 0, points: { show: true, size: 7, fill: "#c0362c" } },
          { label: "solved", stroke: "#1a7f37", dash: [6, 4], width: 1, points: { show: false } },
          { label: "served policy", stroke: "#1a7f37", width: 0, points: { show: true, size: 13, fill: "#ffffff", width: 3 } },
        ],
      },
      [[], [], [], [], [], []],
    );
  }

  /** Redraws with the agent's episodes, evaluations and, with keep-best, the evaluation it serves. */
  update(episodes, evaluations, served = null) {
    const x = episodes.map((e) => xOf(e, this.mode));
    const raw = episodes.map((e) => e.return);
    const evalAt = new Map(evaluations.map((e) => [e.after_episode, e.mean_return]));
    const evals = episodes.map((e) => (evalAt.has(e.episode) ? evalAt.get(e.episode) : null));
    const servedAt = episodes.map((e) => (served && e.episode === served.after_episode ? served.mean_return : null));
    this.plot.setData([x, raw, ema(raw, this.smoothing), evals, x.map(() => this.solved), servedAt]);
    this.element.dataset.served = served ? String(served.after_episode) : "";
    this.element.dataset.episodes = String(x.length);
    this.element.dataset.mode = this.mode;
    this.element.dataset.solved = this.solved == null ? "" : String(this.solved);
  }

  destroy() {
    this.plot.destroy();
  }
}

/** A small line chart of one series (epsilon, steps/s) against `xLabelText`; destroy() it when done. */
export function lineChart(element, label, stroke, xLabelText) {
  return plotIn(
    element,
    { height: 140, scales: { x: { time: false } }, axes: [{ label: xLabelText }, { label, size: 70 }], series: [{}, { label, stroke, width: 1.5, spanGaps: false }] },
    [[], []],
  );
}

/** Wall-clock seconds over which training speed is averaged. */
export const RATE_WINDOW_S = 5;

/**
 * Training speed per episode: environment steps per second over the last RATE_WINDOW_S seconds of
 * wall time (null until a second has passed). Warm-up episodes (begun before `learningStarts`, which
 * run at millions of steps per second because nothing trains) are left out, and a window never spans a
 * restart (where the trainer's clock starts again).
 */
export function trainingRates(episodes, learningStarts) {
  const rates = [];
  let start = 0; // first episode of the current stretch: past warm-up, on one trainer clock
  let j = 0;
  for (let i = 0; i < episodes.length; i++) {
    const e = episodes[i];
    if (e.total_steps - e.steps < learningStarts) {
      start = i + 1;
      rates.push(null);
      continue;
    }
    if (i > start && e.wall_s < episodes[i - 1].wall_s) start = i;
    j = Math.max(j, start);
    while (j < i && e.wall_s - episodes[j].wall_s > RATE_WINDOW_S) j++;
    const dt = e.wall_s - episodes[j].wall_s;
    rates.push(j < i && dt >= 1 ? (e.total_steps - episodes[j].total_steps) / dt : null);
  }
  return rates;
}

/**
 * Smoothed return curves of several agents against steps (default) or episodes, in place of `previous`
 * (the plot this function returned last time for the element, destroyed here); destroy() the result
 * when the view is left.
 */
export function compareChart(element, runs, weight, mode, previous) {
  if (previous) previous.destroy();
  element.replaceChildren();
  const tables = runs.map((r) => [r.episodes.map((e) => xOf(e, mode)), ema(r.episodes.map((e) => e.return), weight)]);
  const data = tables.length ? uPlot.join(tables) : [[]];
  const plot = plotIn(
    element,
    {
      height: 360,
      scales: { x: { time: false } },
      axes: [{ label: xLabel(mode) }, { label: "smoothed return" }],
      series: [{}, ...runs.map((r, i) => ({ label: r.label, stroke: color(i), width: 2, spanGaps: true }))],
    },
    data,
  );
  element.dataset.series = String(runs.length);
  element.dataset.mode = mode;
  return plot;
}
