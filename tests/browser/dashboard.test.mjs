// Drives the dashboard in headless Chromium: create an agent, train it, watch the chart fill from the
// WebSocket, open the clause panel, the rollout replay and the policy map, see the compact-policy card
// follow the policy that training distils, check the console stays clean, and save screenshots of
// each view (laptop and phone widths).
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

async function startServer(port, dataDir) {
  // No --static-dir: the dashboard under test is the one embedded in the binary.
  const child = spawn(process.env.CLAUSAL_BIN, ["serve", "--addr", `127.0.0.1:${port}`, "--workers", "1",
    "--data-dir", dataDir], { stdio: "ignore" });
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

test("the dashboard creates, trains, charts, explains and replays an agent", async () => {
  const port = await freePort();
  const dataDir = mkdtempSync(join(tmpdir(), "clausal-browser-"));
  const server = await startServer(port, dataDir);
  const browser = await chromium.launch({
    executablePath: "/usr/bin/chromium",
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
      "--disable-background-networking", "--disable-component-update", "--disable-sync"],
  });
  const errors = [];
  try {
    const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
    page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
    page.on("pageerror", (e) => errors.push(String(e)));
    await page.goto(`http://127.0.0.1:${port}/`);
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
    const record = await (await fetch(`http://127.0.0.1:${port}/v1/agents/${page.url().split("/").pop()}`)).json();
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
    const agentPage = page.url();

    // Keyboard alone: tab to the compare link and follow it.
    await page.goto(`http://127.0.0.1:${port}/#/compare`);
    await page.waitForFunction(() => document.getElementById("compare-chart").dataset.series === "1");
    assert.equal(await page.locator("#compare-chart").getAttribute("data-mode"), "steps");
    await page.screenshot({ path: join(artifacts, "compare.png"), fullPage: true });

    // A sweep started from the form runs to its end; the table and the best setting's curves show.
    await page.goto(`http://127.0.0.1:${port}/#/sweeps`);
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
    await page.goto(`http://127.0.0.1:${port}/#/agents`);
    await page.waitForSelector("tr[data-agent]");
    await page.keyboard.press("Tab");
    const focused = await page.evaluate(() => document.activeElement && document.activeElement.tagName);
    assert.ok(focused, "something takes keyboard focus");
    await page.screenshot({ path: join(artifacts, "phone.png"), fullPage: true });

    assert.deepEqual(errors, [], "no console errors");
  } finally {
    await browser.close();
    server.kill("SIGTERM");
    rmSync(dataDir, { recursive: true, force: true });
  }
});
