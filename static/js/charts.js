// Learning curves with uPlot: episode returns (raw and EMA-smoothed, as TensorBoard smooths), greedy
// evaluations on top, and the environment's solved threshold as a line.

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

function size(element) {
  return { width: Math.max(280, element.clientWidth - 8), height: 260 };
}

/** A returns chart for one agent; call update() with its episodes and evaluations. */
export class ReturnChart {
  constructor(element, solved) {
    this.element = element;
    this.solved = solved;
    this.smoothing = 0.9;
    this.plot = new uPlot(
      {
        ...size(element),
        scales: { x: { time: false } },
        axes: [{ label: "episode" }, { label: "return" }],
        series: [
          {},
          { label: "return", stroke: "#9db4f0", width: 1 },
          { label: "smoothed", stroke: "#2463eb", width: 2 },
          { label: "evaluation", stroke: "#c0362c", width: 0, points: { show: true, size: 7, fill: "#c0362c" } },
          { label: "solved", stroke: "#1a7f37", dash: [6, 4], width: 1, points: { show: false } },
        ],
      },
      [[], [], [], [], []],
      element,
    );
    new ResizeObserver(() => this.plot.setSize(size(element))).observe(element);
  }

  update(episodes, evaluations) {
    const x = episodes.map((e) => e.episode);
    const raw = episodes.map((e) => e.return);
    const evalAt = new Map(evaluations.map((e) => [e.after_episode, e.mean_return]));
    const evals = x.map((ep) => (evalAt.has(ep) ? evalAt.get(ep) : null));
    this.plot.setData([x, raw, ema(raw, this.smoothing), evals, x.map(() => this.solved)]);
    this.element.dataset.episodes = String(x.length);
  }
}

/** A small line chart of one series per episode (epsilon, steps/s). */
export function lineChart(element, label, stroke) {
  const plot = new uPlot(
    { ...size(element), height: 140, scales: { x: { time: false } }, axes: [{}, { label }], series: [{}, { label, stroke, width: 1.5 }] },
    [[], []],
    element,
  );
  new ResizeObserver(() => plot.setSize({ ...size(element), height: 140 })).observe(element);
  return plot;
}

/** Smoothed return curves of several agents. */
export function compareChart(element, runs, weight) {
  element.replaceChildren();
  const longest = runs.reduce((n, r) => Math.max(n, r.episodes.length), 0);
  const x = Array.from({ length: longest }, (_, i) => i + 1);
  const data = [x, ...runs.map((r) => x.map((_, i) => (i < r.episodes.length ? ema(r.episodes.map((e) => e.return), weight)[i] : null)))];
  const plot = new uPlot(
    {
      ...size(element),
      height: 360,
      scales: { x: { time: false } },
      axes: [{ label: "episode" }, { label: "smoothed return" }],
      series: [{}, ...runs.map((r, i) => ({ label: r.label, stroke: color(i), width: 2 }))],
    },
    data,
    element,
  );
  element.dataset.series = String(runs.length);
  return plot;
}
