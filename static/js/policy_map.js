// The policy-map card of an agent's page: the action the served (or compact) policy picks over a
// grid of two features, the others at their median along a greedy episode drawn over it. The server
// renders the SVG (GET …/policy-map.svg); the card picks the features and the policy, and shows the
// image inline.

import { getText } from "./api.js";
import { attempt, el } from "./dom.js";

/** The card for agent `agentId` whose observation features are `features` (names). */
export function policyMapPanel(agentId, features) {
  const option = (name) => el("option", { value: name }, name);
  const xSelect = el("select", { id: "map-x", "aria-label": "horizontal feature" }, option(""), features.map(option));
  const ySelect = el("select", { id: "map-y", "aria-label": "vertical feature" }, option(""), features.map(option));
  const policySelect = el("select", { id: "map-policy", "aria-label": "policy" },
    el("option", { value: "served" }, "served policy"), el("option", { value: "full" }, "machine"),
    el("option", { value: "compact" }, "compact policy"));
  const seed = el("input", { type: "number", min: "0", value: "7", id: "map-seed", "aria-label": "episode seed", style: "width:6rem" });
  const image = el("div", { id: "policy-map", class: "policy-map" },
    el("p", { class: "muted" }, "Draw the map: by default over the two features the policy is most sensitive to."));
  const draw = () => attempt(async () => {
    const query = new URLSearchParams({ policy: policySelect.value, seed: String(Number(seed.value) || 0) });
    if (xSelect.value && ySelect.value) {
      query.set("x", xSelect.value);
      query.set("y", ySelect.value);
    }
    const text = await getText(`/v1/agents/${agentId}/policy-map.svg?${query}`);
    const svg = new DOMParser().parseFromString(text, "image/svg+xml").documentElement;
    if (svg.nodeName !== "svg") throw new Error("the server's policy map is not an SVG image");
    image.replaceChildren(document.importNode(svg, true));
    xSelect.value = svg.getAttribute("data-x") || "";
    ySelect.value = svg.getAttribute("data-y") || "";
  });
  return el("section", { class: "panel", id: "policy-map-panel" },
    el("h2", {}, "Policy map"),
    el("div", { class: "controls" },
      el("label", {}, "x ", xSelect), el("label", {}, "y ", ySelect), policySelect,
      el("label", {}, "seed ", seed),
      el("button", { id: "draw-map", class: "primary", onclick: draw }, "Draw"),
      el("a", { id: "map-svg-link", href: "#", onclick: (e) => {
        e.preventDefault();
        const svg = image.querySelector("svg");
        if (!svg) return;
        const blob = new Blob([new XMLSerializer().serializeToString(svg)], { type: "image/svg+xml" });
        const link = el("a", { href: URL.createObjectURL(blob), download: `policy-map-${agentId}.svg` });
        link.click();
        URL.revokeObjectURL(link.href);
      } }, "download SVG")),
    image,
    el("p", { class: "muted" }, "Cells: the action chosen with every other feature at its median along the episode; the line: the episode itself (its actions depend on all features, so it may cross cells of another colour)."));
}
