// The ship-and-verify card of an agent's page: download the policy as C, Rust or Python source
// (GET …/policy/export), and check a property of it over a box of observations (POST …/verify),
// drawn as one bar per feature with the box's interval and, when the property fails, the
// counterexample's value on it.

import { call, getText } from "./api.js";
import { attempt, el, fmt } from "./dom.js";

const SVG = "http://www.w3.org/2000/svg";
const EXTENSIONS = { c: "c", rust: "rs", python: "py" };

function svgEl(tag, attrs, ...children) {
  const node = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, String(v));
  node.append(...children);
  return node;
}

/** Downloads `text` as a file named `name`. */
function save(text, name) {
  const link = el("a", { href: URL.createObjectURL(new Blob([text], { type: "text/plain" })), download: name });
  link.click();
  URL.revokeObjectURL(link.href);
}

/**
 * The bars of a box: per feature its asked interval (an open end runs to the edge) and the
 * counterexample's value (a dot), each on a scale that holds every finite value shown.
 */
export function boxDrawing(features, region, counterexample) {
  const width = 420, row = 26, left = 150, right = 12;
  const svg = svgEl("svg", { id: "verify-drawing", viewBox: `0 0 ${width} ${row * features.length + 8}`, role: "img",
    "aria-label": "the verified box and its counterexample" });
  features.forEach((name, i) => {
    const [low, high] = region[name] || [null, null];
    const x = counterexample ? counterexample[i] : null;
    const finite = [low, high, x].filter((v) => v !== null && Number.isFinite(v));
    let lo = finite.length ? Math.min(...finite) : -1;
    let hi = finite.length ? Math.max(...finite) : 1;
    if (!(hi - lo > 1e-9 * Math.max(1, Math.abs(lo)))) {
      const d = Math.max(1, Math.abs(lo) * 0.1);
      lo -= d;
      hi += d;
    }
    const pad = (hi - lo) * 0.15;
    lo -= pad;
    hi += pad;
    const at = (v) => left + ((v - lo) / (hi - lo)) * (width - left - right);
    const y = 6 + i * row;
    const from = low === null ? left : at(low);
    const to = high === null ? width - right : at(high);
    svg.append(
      svgEl("text", { x: 4, y: y + 13, "font-size": 12 }, name),
      svgEl("line", { x1: left, x2: width - right, y1: y + 9, y2: y + 9, stroke: "#8c959f" }),
      svgEl("rect", { class: "region", x: from, y: y + 3, width: Math.max(to - from, 1), height: 12, fill: "#0969da", "fill-opacity": 0.35 }));
    if (x !== null) {
      svg.append(svgEl("circle", { class: "counterexample", cx: at(x), cy: y + 9, r: 5, fill: "#cf222e" },
        svgEl("title", {}, `${name} = ${x}`)));
    }
  });
  return svg;
}

/** The card for agent `agentId` with observation `features` and `actions` (names). */
export function verifyPanel(agentId, features, actions) {
  const policy = el("select", { id: "ship-policy", "aria-label": "policy" },
    el("option", { value: "served" }, "served policy"), el("option", { value: "full" }, "machine"),
    el("option", { value: "compact" }, "compact policy"));
  const format = el("select", { id: "export-format", "aria-label": "language" },
    el("option", { value: "c" }, "C"), el("option", { value: "rust" }, "Rust (no_std)"), el("option", { value: "python" }, "Python"));
  const exportNote = el("span", { class: "muted", id: "export-note", "aria-live": "polite" });
  const download = () => attempt(async () => {
    const text = await getText(`/v1/agents/${agentId}/policy/export?format=${format.value}&policy=${policy.value}`);
    save(text, `clausal_${agentId}.${EXTENSIONS[format.value]}`);
    exportNote.textContent = `${new Blob([text]).size} bytes of source`;
  });

  const bounds = features.map((name, i) => ({
    name,
    low: el("input", { type: "number", step: "any", id: `region-low-${i}`, "aria-label": `${name} low`, placeholder: "open", style: "width:7rem" }),
    high: el("input", { type: "number", step: "any", id: `region-high-${i}`, "aria-label": `${name} high`, placeholder: "open", style: "width:7rem" }),
  }));
  const property = el("select", { id: "verify-property", "aria-label": "property" },
    el("option", { value: "never" }, "never takes"), el("option", { value: "always" }, "always takes"),
    el("option", { value: "q_margin_at_least" }, "Q margin at least"));
  const action = el("select", { id: "verify-action", "aria-label": "action" },
    actions.map((name, i) => el("option", { value: String(i) }, name)));
  const margin = el("input", { type: "number", step: "any", value: "0", id: "verify-margin", "aria-label": "margin", style: "width:6rem", hidden: true });
  property.addEventListener("change", () => {
    const byMargin = property.value === "q_margin_at_least";
    action.hidden = byMargin;
    margin.hidden = !byMargin;
  });
  const result = el("p", { id: "verify-result", "aria-live": "polite" });
  const drawing = el("div", { class: "verify-drawing" });
  const check = () => attempt(async () => {
    const region = {};
    for (const b of bounds) {
      const low = b.low.value === "" ? null : Number(b.low.value);
      const high = b.high.value === "" ? null : Number(b.high.value);
      if (low !== null || high !== null) region[b.name] = [low, high];
    }
    const chosen = property.value === "q_margin_at_least" ? Number(margin.value)
      : property.value === "never" ? [Number(action.value)] : Number(action.value);
    result.textContent = "checking…";
    try {
      const answer = await call("POST", `/v1/agents/${agentId}/verify`,
        { region, property: { [property.value]: chosen }, policy: policy.value });
      const cells = `${answer.cells} cells (${answer.cells_checked} checked), ${answer.policy} policy at episode ${answer.episode}`;
      if (answer.holds) {
        result.textContent = `Holds on every observation in the box: ${cells}.`;
      } else {
        const where = features.map((name, i) => `${name} = ${Number(answer.counterexample[i].toPrecision(7))}`).join(", ");
        const lead = answer.margin === undefined ? "" : ` (its Q-value leads by ${fmt(answer.margin, 4)})`;
        result.textContent = `Does not hold: at ${where} the policy takes ${answer.action_name}${lead}; ${cells}.`;
      }
      drawing.replaceChildren(boxDrawing(features, region, answer.counterexample || null));
    } catch (e) {
      result.textContent = e.message;
    }
  });
  return el("section", { class: "panel", id: "ship-panel" },
    el("h2", {}, "Ship and verify"),
    el("div", { class: "controls" }, policy, format,
      el("button", { id: "export-download", onclick: download }, "Download source"), exportNote),
    el("table", { class: "region" },
      el("thead", {}, el("tr", {}, el("th", {}, "feature"), el("th", {}, "low"), el("th", {}, "high"))),
      el("tbody", {}, bounds.map((b) => el("tr", {}, el("td", {}, b.name), el("td", {}, b.low), el("td", {}, b.high))))),
    el("div", { class: "controls" }, "The policy ", property, action, margin,
      el("button", { id: "verify-button", class: "primary", onclick: check }, "Verify")),
    result, drawing,
    el("p", { class: "muted" }, "Checked exactly, cell by cell between the policy's thresholds, over observations (read as float32): not over what the dynamics can reach."));
}
