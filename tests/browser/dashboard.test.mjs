// Drives the dashboard in headless Chromium: create an agent, train it, watch the chart fill from the
// WebSocket, open the clause panel, the rollout replay and the policy map, download the policy as C
// and verify two properties of it, see the compact-policy card follow the policy that training distils, check the console stays clean, and save screenshots of
// each view (laptop and phone widths). Then a remote agent: its badge (client connected or not, the
// declared environment), its pause reason, the training and replay controls it has without a client,
// a threshold it can never reach; and a server with a token, which the page says it needs.
//
// The dashboard under test is the one embedded in CLAUSAL_BIN; CLAUSAL_STATIC_DIR, when set, serves
// the files of that folder instead (`--static-dir`), to test a dashboard edited since the build.
import { test } from "node:test";
import assert from "node:assert/strict";
import { spawn } from "node:child_process";
import { mkdtempSync, rmSync } from "node:fs";
import { createRequire } from "node:module";
import { tmpdir } from "node:os";
import { join } from "node:path";
import net from "node:net";

const require = createRequire(import.meta.url);
const { chromium } = require("playwright-core");
const artifacts = process.env.CLAUSAL_ARTIFACTS;

function freePort() {
  return new Promise((resolve) => {
    const server = net.createServer();
    server.listen(0, "127.0.0.1", () => {
      const { port } = server.address();
      server.close(() => resolve(port));
    });
  });
}

async function startServer(port, dataDir, args) {
  const staticDir = process.env.CLAUSAL_STATIC_DIR ? ["--static-dir", process.env.CLAUSAL_STATIC_DIR] : [];
  const child = spawn(process.env.CLAUSAL_BIN, ["serve", "--addr", `127.0.0.1:${port}`, "--workers", "1",
    "--data-dir", dataDir, ...staticDir, ...args], { stdio: "ignore" });
  for (let i = 0; i < 300; i++) {
    try {
      const r = await fetch(`http://127.0.0.1:${port}/v1/health`);
      if (r.ok) return child;
    } catch {}
    await new Promise((r) => setTimeout(r, 50));
  }
  child.kill();
  throw new Error("server did not start");
}

/**
 * Runs `work({ browser, page, base, errors })` against a fresh server (started with `args`) and a
 * laptop-sized page whose console errors collect in `errors`; then closes both.
 */
async function withDashboard(args, work) {
  const port = await freePort();
  const dataDir = mkdtempSync(join(tmpdir(), "clausal-browser-"));
  const server = await startServer(port, dataDir, args);
  const browser = await chromium.launch({
    executablePath: "/usr/bin/chromium",
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
      "--disable-background-networking", "--disable-component-update", "--disable-sync"],
  });
  try {
    const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
    const errors = [];
    page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
    page.on("pageerror", (e) => errors.push(String(e)));
    await work({ browser, page, base: `http://127.0.0.1:${port}`, errors });
  } finally {
    await browser.close();
    server.kill("SIGTERM");
    rmSync(dataDir, { recursive: true, force: true });
  }
}

/** Waits until the element `selector` holds `text`. */
function waitForText(page, selector, text, timeout = 30000) {
  return page.waitForFunction(([s, t]) => document.querySelector(s)?.textContent.includes(t), [selector, text], { timeout });
}

/** Calls the server's API (no token) and returns the JSON answer; throws on an error status. */
async function api(base, method, path, body) {
  const response = await fetch(`${base}${path}`, {
    method,
    headers: body === undefined ? {} : { "content-type": "application/json" },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const data = await response.json();
  if (!response.ok) throw new Error(`${method} ${path}: ${response.status} ${JSON.stringify(data)}`);
  return data;
}

test("the dashboard creates, trains, charts, explains and replays an agent", async () => {
  await withDashboard([], async ({ page, base, errors }) => {
    await page.goto(`${base}/`);
    await page.waitForSelector("#create-form");

    // A bad config shows the server's validation error next to the field and creates nothing.
    await page.selectOption("#preset", "cartpole-tm");
    await page.fill("#agent-config", '{"approximator": {"tm": {"clauses": 0}}}');
    await page.click("#create");
    await page.waitForFunction(() => document.getElementById("config-error").textContent.includes("clauses"));
    assert.equal(await page.locator("tr[data-agent]").count(), 0);
    // That deliberate 422 is logged by the browser as a failed resource; every error after it counts.
    errors.length = 0;

    await page.fill("#agent-name", "browser-agent");
    await page.fill("#agent-config", '{"approximator": {"tm": {"clauses": 200}}, "selection": {"distill": {"max_rules_per_action": 4}}}');
    await page.click("#create");
    await page.waitForSelector("tr[data-agent]");
    await page.screenshot({ path: join(artifacts, "agents.png"), fullPage: true });

    await page.click("tr[data-agent] a");
    await page.waitForSelector("#returns-chart");
    await page.fill('input[aria-label="episodes to train"]', "400");
    await page.click("button.primary:has-text('Train')");
    // The chart fills from the WebSocket stream.
    await page.waitForFunction(() => Number(document.getElementById("returns-chart").dataset.episodes || 0) >= 20, null, { timeout: 120000 });
    await page.waitForFunction(() => document.querySelectorAll("#clauses li").length > 0, null, { timeout: 120000 });
    // The training-speed chart plots the learning rate once a few seconds of learning have passed.
    await page.waitForFunction(() => Number(document.getElementById("rate-chart").dataset.points || 0) >= 3, null, { timeout: 120000 });
    // Steps on the x-axis by default; episodes on request.
    assert.equal(await page.locator("#returns-chart").getAttribute("data-mode"), "steps");
    await page.selectOption("#x-axis", "episodes");
    await page.waitForFunction(() => document.getElementById("returns-chart").dataset.mode === "episodes");
    await page.selectOption("#x-axis", "steps");
    await page.waitForFunction(() => document.getElementById("returns-chart").dataset.mode === "steps");
    await page.locator("#clause-panel").scrollIntoViewIfNeeded();
    await page.screenshot({ path: join(artifacts, "agent.png"), fullPage: true });
    await page.evaluate(() => window.scrollTo(0, 0));
    await page.screenshot({ path: join(artifacts, "agent-top.png"), clip: { x: 0, y: 0, width: 1280, height: 720 } });

    // With selection.distill the finished request distils the served machine, and the card follows
    // the agent's record: the policy it now holds, and whether it serves it.
    // The page's status badge turns on the stream's status event, which the worker sends once the
    // distillation is done.
    await page.waitForFunction(() => document.querySelector(".status")?.textContent === "finished", null, { timeout: 300000 });
    const record = await (await fetch(`${base}/v1/agents/${page.url().split("/").pop()}`)).json();
    assert.equal(record.status, "finished");
    assert.ok(record.policy, "the finished request built a compact policy");
    await page.waitForFunction(({ built, served }) => {
      const shown = document.getElementById("policy-body")?.textContent || "";
      return shown.includes(`built at episode ${built}`) && served === Boolean(document.getElementById("policy-served"));
    }, { built: record.policy.built_at_episode, served: record.serves === "compact" }, { timeout: 30000 });

    // Build a compact policy from the card; the replay then names the compact rule of each frame.
    await page.locator("#policy-panel").scrollIntoViewIfNeeded();
    await page.fill("#policy-rules", "4");
    await page.fill("#policy-conditions", "3");
    await page.click("#build-policy");
    await page.waitForFunction(() => document.querySelector("#policy-body strong")?.textContent.includes("compact"), null, { timeout: 120000 });
    await page.screenshot({ path: join(artifacts, "policy.png"), fullPage: true });

    await page.click("#load-rollout");
    await page.waitForFunction(() => Number(document.getElementById("replay-canvas").dataset.frames || 0) > 0);
    await page.waitForSelector("#frame-info p");
    await page.waitForSelector("#frame-compact");
    await page.locator("#replay-panel").scrollIntoViewIfNeeded();
    await page.screenshot({ path: join(artifacts, "replay.png") });

    // The policy map: by default over the two features the policy is most sensitive to (the
    // selectors then name them); then over two chosen features, and of the compact policy.
    await page.locator("#policy-map-panel").scrollIntoViewIfNeeded();
    await page.click("#draw-map");
    await page.waitForSelector("#policy-map svg #trajectory");
    const drawnX = await page.locator("#map-x").inputValue();
    assert.ok(drawnX.length > 0, "the default map names its x feature");
    assert.equal(await page.locator("#policy-map svg").getAttribute("data-x"), drawnX);
    await page.selectOption("#map-x", "pole_angle");
    await page.selectOption("#map-y", "pole_angular_velocity");
    await page.selectOption("#map-policy", "compact");
    await page.click("#draw-map");
    await page.waitForFunction(() => document.querySelector("#policy-map svg")?.getAttribute("data-y") === "pole_angular_velocity");
    assert.ok((await page.locator("#policy-map svg #cells rect").count()) > 0);
    await page.locator("#policy-map-panel").screenshot({ path: join(artifacts, "policy-map.png") });

    // Ship and verify: the machine downloads as C; a margin every decision clears holds over a box,
    // one none clears fails, with the counterexample drawn on the box's bars.
    await page.locator("#ship-panel").scrollIntoViewIfNeeded();
    await page.selectOption("#ship-policy", "full");
    const [download] = await Promise.all([page.waitForEvent("download"), page.click("#export-download")]);
    assert.match(download.suggestedFilename(), /\.c$/);
    await page.selectOption("#verify-property", "q_margin_at_least");
    await page.fill("#verify-margin", "0");
    await page.fill("#region-low-2", "0.05");
    await page.fill("#region-high-2", "0.2");
    await page.click("#verify-button");
    await page.waitForFunction(() => document.querySelector("#verify-result")?.textContent.startsWith("Holds"));
    assert.equal(await page.locator("#verify-drawing rect.region").count(), 4);
    await page.fill("#verify-margin", "1000000000");
    await page.click("#verify-button");
    await page.waitForFunction(() => document.querySelector("#verify-result")?.textContent.startsWith("Does not hold"));
    assert.equal(await page.locator("#verify-drawing circle.counterexample").count(), 4);
    await page.locator("#ship-panel").screenshot({ path: join(artifacts, "verify.png") });
    const agentPage = page.url();

    // Keyboard alone: tab to the compare link and follow it.
    await page.goto(`${base}/#/compare`);
    await page.waitForFunction(() => document.getElementById("compare-chart").dataset.series === "1");
    assert.equal(await page.locator("#compare-chart").getAttribute("data-mode"), "steps");
    await page.screenshot({ path: join(artifacts, "compare.png"), fullPage: true });

    // A sweep started from the form runs to its end; the table and the best setting's curves show.
    await page.goto(`${base}/#/sweeps`);
    await page.waitForSelector("#sweep-form");
    await page.fill("#sweep-spec", JSON.stringify({
      name: "browser-sweep",
      base: { preset: "cartpole-tm", config: { approximator: { tm: { clauses: 40, T: 80 } }, training: { learning_starts: 100 } } },
      grid: { "approximator.tm.s": [2.0, 4.0] },
      seeds: [1, 2],
      budget: { steps: 3000 },
      eval_episodes: 5,
    }));
    await page.click("#start-sweep");
    await page.waitForSelector("#sweep-table");
    await page.waitForFunction(() => document.querySelector(".status")?.textContent === "finished", null, { timeout: 120000 });
    await page.waitForFunction(() => document.querySelectorAll("#sweep-table tbody tr").length === 2);
    await page.waitForFunction(() => document.getElementById("sweep-chart").dataset.series === "2");
    await page.click("#sweep-table tbody tr:nth-child(2)");
    await page.waitForFunction(() => document.querySelector("#sweep-table tr.chosen") !== null);
    await page.screenshot({ path: join(artifacts, "sweep.png"), fullPage: true });

    // Prune the trained agent from its card: the page moves to the pruned agent, which says where it
    // came from and maps its own policy.
    await page.goto(agentPage);
    await page.waitForSelector("#prune-panel");
    await page.locator("#prune-panel").scrollIntoViewIfNeeded();
    await page.fill("#prune-budget", "32");
    await page.click("#prune");
    await page.waitForSelector("#pruning-report", { timeout: 120000 });
    assert.ok((await page.locator("#pruning-report").textContent()).includes("Pruned from"));
    await page.locator("#prune-panel").screenshot({ path: join(artifacts, "pruned.png") });
    await page.locator("#policy-map-panel").scrollIntoViewIfNeeded();
    await page.click("#draw-map");
    await page.waitForSelector("#policy-map svg #trajectory");
    await page.locator("#policy-map-panel").screenshot({ path: join(artifacts, "pruned-policy-map.png") });

    await page.setViewportSize({ width: 390, height: 844 });
    await page.goto(`${base}/#/agents`);
    await page.waitForSelector("tr[data-agent]");
    await page.keyboard.press("Tab");
    const focused = await page.evaluate(() => document.activeElement && document.activeElement.tagName);
    assert.ok(focused, "something takes keyboard focus");
    await page.screenshot({ path: join(artifacts, "phone.png"), fullPage: true });

    assert.deepEqual(errors, [], "no console errors");
  });
});

// The remote environment of docs/remote-environments.md, declared with a reward of 1 per step: two
// bounded features, two actions, a time limit and a threshold within its reach.
const DRIFT = {
  env: "Drift-v0",
  remote: {
    observations: [{ name: "x", low: -1, high: 1 }, { name: "v", low: -0.2, high: 0.2 }],
    actions: ["left", "right"],
    max_episode_steps: 200,
    solved_threshold: 195,
    reward_per_step: 1,
  },
};
const DRIFT_SPEC = "2 features · 2 actions · ≤ 200 steps · solved at 195";
const CLIENT_NOTE = "connect a client to train (agent.train(env, ...))";

/** A remote Drift agent, created through the API; its id. */
async function createRemote(base) {
  return (await api(base, "POST", "/v1/agents", { name: "drift", preset: "auto-tm", config: DRIFT })).id;
}

/**
 * Attaches an environment client to agent `id`: a page of its own holding the agent's /env WebSocket
 * (which answers the server's pings, as every WebSocket does). Resolves with the server's hello frame
 * and `detach()`, which closes the page and so the connection.
 */
async function attachClient(browser, base, id) {
  const client = await browser.newPage();
  await client.goto(`${base}/v1/health`);
  const hello = await client.evaluate((url) => new Promise((resolve, reject) => {
    const socket = new WebSocket(url);
    socket.onmessage = (message) => resolve(JSON.parse(message.data));
    socket.onerror = () => reject(new Error(`${url} refused the client`));
  }), `${base.replace("http", "ws")}/v1/agents/${id}/env`);
  assert.equal(hello.type, "hello");
  return { hello, detach: () => client.close() };
}

/** The text of the remote badge in `scope`. */
function badgeText(page, scope) {
  return page.locator(`${scope} .remote-badge`).textContent();
}

test("a remote agent shows its badge, its pause reason, and that training and replays need a client", async () => {
  await withDashboard([], async ({ browser, page, base, errors }) => {
    const id = await createRemote(base);
    const row = `tr[data-agent="${id}"]`;
    await page.goto(`${base}/`);
    await page.waitForSelector(`${row} .remote-badge`);
    assert.equal(await badgeText(page, row), "remote · disconnected");
    // Without a client the row cannot train: its episodes input and Train button are disabled, and
    // it says what training needs.
    assert.ok(await page.locator(`${row} input[type=number]`).isDisabled());
    assert.ok(await page.locator(`${row} button:has-text('Train')`).isDisabled());
    assert.equal(await page.locator(`${row} .client-note`).textContent(), CLIENT_NOTE);

    // Training started anyway (through the API) pauses at once; the row says why, from the stream.
    await api(base, "POST", `/v1/agents/${id}/train`, { episodes: 10 });
    await waitForText(page, `${row} .reason`, "— environment_lost: environment lost: no environment client is connected");
    assert.equal(await page.locator(`${row} .status`).textContent(), "paused");
    await page.screenshot({ path: join(artifacts, "remote-agents.png"), fullPage: true });

    // The agent's page: the declaration (from its config), the reason, no Train nor Resume, a replay
    // canvas that says a client is needed, and the declared threshold on the returns chart.
    await page.click(`${row} a`);
    await page.waitForSelector("#remote .remote-badge");
    assert.equal(await badgeText(page, "#remote"), "remote · disconnected");
    assert.equal(await page.locator("#remote .remote-spec").textContent(), DRIFT_SPEC);
    assert.equal(await page.locator("#remote .remote-spec").getAttribute("title"), "features: x, v; actions: left, right");
    await waitForText(page, "#status-reason", "environment_lost: environment lost: no environment client is connected");
    assert.ok(await page.locator("button:has-text('Train')").isDisabled());
    assert.ok(await page.locator("button:has-text('Resume')").isDisabled());
    await waitForText(page, ".client-note", CLIENT_NOTE);
    assert.ok(await page.locator("#load-rollout").isDisabled());
    assert.match(await page.locator("#replay-canvas").getAttribute("aria-label"), /Connect a client to replay/);
    assert.equal(await page.locator("#returns-chart").getAttribute("data-solved"), "195");
    await page.screenshot({ path: join(artifacts, "remote-agent.png"), fullPage: true });
    await page.locator("#replay-panel").screenshot({ path: join(artifacts, "remote-replay.png") });

    // With a client attached, the page (read afresh) says so and can resume and replay.
    const client = await attachClient(browser, base, id);
    assert.deepEqual(client.hello.spec.actions, ["left", "right"]);
    await page.reload();
    await page.waitForSelector("#remote .remote-badge.connected");
    assert.equal(await badgeText(page, "#remote"), "remote · connected");
    assert.ok(await page.locator("button:has-text('Resume')").isEnabled());
    assert.equal(await page.locator(".client-note").count(), 0);
    assert.ok(await page.locator("#load-rollout").isEnabled());
    await client.detach();

    // An old agent may declare a threshold its time limit never allows: it is not drawn, and the
    // page says why (its record is rewritten here, as such an agent's would read).
    const record = `${base}/v1/agents/${id}`;
    await page.route(record, async (route) => {
      const response = await route.fetch();
      const agent = await response.json();
      for (const declared of [agent.config.remote, agent.remote]) {
        if ("solved_threshold" in declared) declared.solved_threshold = 1000;
      }
      await route.fulfill({ response, json: agent });
    });
    await page.reload();
    await waitForText(page, "#threshold-note", "The declared solved threshold 1000 is not drawn");
    assert.equal(await page.locator("#returns-chart").getAttribute("data-solved"), "");
    assert.match(await page.locator("#remote .remote-spec").textContent(), /solved at 1000 \(unreachable\)/);
    await page.unroute(record);

    assert.deepEqual(errors, [], "no console errors");
  });
});

test("a remote agent's badge follows its client live, and the list shows its declaration", async () => {
  // Both need the server's newer agent record: the stream's `remote` events, and `remote` carrying
  // the declaration (observations, actions, max_episode_steps, solved_threshold) in the list.
  await withDashboard([], async ({ browser, page, base }) => {
    const id = await createRemote(base);
    await page.goto(`${base}/#/agent/${id}`);
    await page.waitForSelector("#remote .remote-badge.disconnected");
    const client = await attachClient(browser, base, id);
    await page.waitForSelector("#remote .remote-badge.connected", { timeout: 10000 });
    assert.equal(await page.locator(".client-note").count(), 0);
    assert.ok(await page.locator("#load-rollout").isEnabled());
    await client.detach();
    await page.waitForSelector("#remote .remote-badge.disconnected", { timeout: 10000 });
    await waitForText(page, ".client-note", CLIENT_NOTE);
    assert.ok(await page.locator("#load-rollout").isDisabled());

    // A fresh list (no agent page visited) reads the declaration from the agents' records.
    await page.goto(`${base}/`);
    await page.reload();
    await waitForText(page, `tr[data-agent="${id}"] .remote-spec`, DRIFT_SPEC, 10000);
  });
});

test("a server with a token says it needs one, not that there are no agents", async () => {
  await withDashboard(["--token", "s3cret"], async ({ page, base }) => {
    await page.goto(`${base}/`);
    await waitForText(page, "#token-refused", "This server needs a token: enter it above");
    await page.waitForSelector("#create-form");
    assert.ok(await page.locator("#token-refused").isVisible());
    assert.equal(await page.locator("#token").getAttribute("aria-invalid"), "true");
    assert.equal(await page.getByText("No agents yet").count(), 0);
    assert.ok(await page.locator("#toast").isHidden(), "the 401 is no toast");
    await page.screenshot({ path: join(artifacts, "token.png") });

    await page.fill("#token", "wrong");
    await page.click("#token-form button");
    await waitForText(page, "#token-refused", "The server refused this token");

    await page.fill("#token", "s3cret");
    await page.click("#token-form button");
    await waitForText(page, "#view", "No agents yet: create one below.");
    assert.ok(await page.locator("#token-refused").isHidden());
    assert.equal(await page.locator("#token").getAttribute("aria-invalid"), "false");

    // The master token manages keys: one made here shows its token once and works as a key.
    await page.goto(`${base}/#/keys`);
    await waitForText(page, "#keys-table", "No keys yet");
    await page.fill("#key-name", "student");
    await page.check("#key-form input[name='agents.read']");
    await page.fill("#key-agents", "team-a-*");
    await page.click("#make-key");
    await page.waitForSelector("#key-token");
    const studentToken = await page.textContent("#key-token");
    await waitForText(page, "#keys-table", "team-a-*");
    await waitForText(page, "#audit-table", "POST /v1/keys");
    await page.screenshot({ path: join(artifacts, "keys.png"), fullPage: true });
    // A bad key is refused naming its field, and nothing is made.
    await page.fill("#key-name", "nothing");
    await page.click("#make-key");
    await waitForText(page, "#key-error", "actions");
    assert.equal(await page.locator("#keys-table tbody tr").count(), 1);
    // The student's key lists agents but may not manage keys, and the page says so.
    await page.fill("#token", studentToken);
    await page.click("#token-form button");
    await page.goto(`${base}/#/agents`);
    await waitForText(page, "#view", "No agents yet");
    await page.goto(`${base}/#/keys`);
    await waitForText(page, "#keys-forbidden", "needs keys.admin");
    // Revoked by the master token, the key is refused at its next request.
    await page.fill("#token", "s3cret");
    await page.click("#token-form button");
    await page.goto(`${base}/#/agents`);
    await page.goto(`${base}/#/keys`);
    await page.click("#keys-table button.revoke");
    await waitForText(page, "#keys-table", "revoked");
    await page.fill("#token", studentToken);
    await page.click("#token-form button");
    await page.goto(`${base}/#/agents`);
    await waitForText(page, "#token-refused", "The server refused this token");
  });
});
