// The keys view, for admins (a key granting keys.admin, or the master token): the server's keys with
// their scopes and status, a form that makes one (its token shown once, here), a revoke button per
// live key, and the latest entries of the audit trail. A key that may not manage keys sees why.

import { all, call } from "./api.js";
import { attempt, el } from "./dom.js";

const ACTIONS = ["agents.read", "agents.act", "agents.train", "agents.write", "sweeps.read", "sweeps.write", "env.connect", "metrics.read", "keys.admin"];

/** Entries of the audit trail shown, newest first. */
const AUDIT_SHOWN = 50;

const when = (t) => (t ? new Date(t).toLocaleString() : "–");

/** The form's fields as a `POST /v1/keys` body. */
function keyBody(form) {
  const value = (name) => form.elements[name].value.trim();
  const body = {
    name: value("name"),
    actions: ACTIONS.filter((a) => form.elements[a].checked),
    agents: value("agents").split(",").map((p) => p.trim()).filter(Boolean),
  };
  if (value("expires")) body.expires_at = new Date(value("expires")).toISOString();
  for (const limit of ["max_agents", "max_training_jobs", "requests_per_minute"]) {
    if (value(limit)) body[limit] = Number(value(limit));
  }
  return body;
}

/** The keys page. */
export async function keysView(view, current) {
  const tbody = el("tbody");
  const audit = el("tbody");
  const error = el("p", { id: "key-error", class: "field-error", role: "alert" });
  const made = el("section", { class: "panel", id: "key-made", hidden: true });
  const render = async () => {
    let keys;
    let entries;
    try {
      [keys, entries] = await Promise.all([all("/v1/keys"), all("/v1/audit")]);
    } catch (e) {
      if (e.status !== 403) throw e;
      if (current()) view.replaceChildren(el("h1", {}, "Keys"), el("p", { class: "muted", id: "keys-forbidden" }, "This key cannot manage keys: that needs keys.admin or the server's master token."));
      return;
    }
    if (!current()) return;
    tbody.replaceChildren(...keys.map((k) => el("tr", { "data-key": k.id },
      el("td", {}, k.name), el("td", {}, el("code", {}, k.id)),
      el("td", {}, k.actions.join(", ")), el("td", {}, k.agents.join(", ")),
      el("td", {}, el("span", { class: `status ${k.status}` }, k.status)),
      el("td", {}, when(k.expires_at)),
      el("td", {}, k.status === "active" ? el("button", { type: "button", class: "revoke", onclick: () => attempt(async () => {
        await call("DELETE", `/v1/keys/${k.id}`);
        await render();
      }) }, "Revoke") : ""))));
    if (!keys.length) tbody.append(el("tr", {}, el("td", { colspan: "7", class: "muted" }, "No keys yet: make one below.")));
    audit.replaceChildren(...entries.slice(-AUDIT_SHOWN).reverse().map((e) => el("tr", {},
      el("td", {}, when(e.at)), el("td", {}, e.key_name || e.key || "–"), el("td", {}, `${e.method} ${e.route}`),
      el("td", {}, e.resource || "–"), el("td", {}, el("span", { class: `outcome ${e.outcome}` }, `${e.status} ${e.error || e.outcome}`)))));
  };
  const form = el("form", { id: "key-form", class: "panel", onsubmit: (e) => {
    e.preventDefault();
    error.textContent = "";
    attempt(async () => {
      try {
        const key = await call("POST", "/v1/keys", keyBody(form));
        made.hidden = false;
        made.replaceChildren(el("h2", {}, `Key “${key.name}” made`),
          el("p", {}, "Its token, shown this once: copy it now."),
          el("code", { id: "key-token", class: "token-once" }, key.token));
        form.reset();
        await render();
      } catch (err) {
        error.textContent = err.field ? `${err.field}: ${err.message}` : err.message;
      }
    });
  } },
  el("h2", {}, "Make a key"),
  el("label", { for: "key-name" }, "name"), el("input", { id: "key-name", name: "name", required: true }),
  el("fieldset", {}, el("legend", {}, "actions"), ...ACTIONS.map((a) => el("label", { class: "check" }, el("input", { type: "checkbox", name: a }), a))),
  el("label", { for: "key-agents" }, "agents (ids or names, * for any run; comma-separated)"), el("input", { id: "key-agents", name: "agents", value: "*" }),
  el("label", { for: "key-expires" }, "expires (optional)"), el("input", { id: "key-expires", name: "expires", type: "datetime-local" }),
  ...["max_agents", "max_training_jobs", "requests_per_minute"].map((limit) => el("label", {}, `${limit.replaceAll("_", " ")} (optional) `, el("input", { name: limit, type: "number", min: "1" }))),
  error,
  el("button", { type: "submit", class: "primary", id: "make-key" }, "Make key"));
  const table = (id, heads, body) => el("section", { class: "panel" }, el("div", { class: "table-wrap" }, el("table", { id }, el("thead", {}, el("tr", {}, heads.map((h) => el("th", {}, h)))), body)));
  view.replaceChildren(el("h1", {}, "Keys"),
    table("keys-table", ["name", "id", "actions", "agents", "status", "expires", ""], tbody),
    made, form,
    el("h2", {}, "Audit trail"),
    table("audit-table", ["when", "key", "request", "resource", "outcome"], audit));
  await render();
}
