// The dashboard in a real browser (Debian's chromium, driven by playwright-core): after the
// corridor simulator learned the corridor, every figure the page shows is the API's.
// Usage: node dashboard.mjs BUILD_DIR SHOTS_DIR  (scripts/check-dashboard.sh runs it)
import { spawn, execFileSync } from "node:child_process";
import { mkdtempSync, readFileSync, rmSync, mkdirSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { chromium } from "playwright-core";

const [build, shots] = process.argv.slice(2);
mkdirSync(shots, { recursive: true });
const work = mkdtempSync(join(tmpdir(), "a3p-dash-"));
let failures = 0;
const check = (ok, what) => {
  console.log(`${ok ? "ok  " : "FAIL"} ${what}`);
  if (!ok) failures++;
};
const deadline = (ms) => Date.now() + ms;

// --- the daemon, with tokens (a reader token is what the page is given)
const daemon = spawn(join(build, "bin/a3pd"), ["--db", join(work, "a3p.db"), "--listen", "127.0.0.1:0", "--new-admin-token", "--no-request-log"], { stdio: ["ignore", "pipe", "inherit"] });
let out = "";
daemon.stdout.on("data", (d) => (out += d));
for (const end = deadline(10000); !/admin token[^:]*: (\S+)/.test(out); ) {
  if (Date.now() > end) throw new Error(`a3pd did not start: ${out}`);
  await new Promise((r) => setTimeout(r, 50));
}
const base = `http://${/listening on (127\.0\.0\.1:\d+)/.exec(out)[1]}`;
const admin = /admin token[^:]*: (\S+)/.exec(out)[1];
const call = async (method, path, body, token = admin) => {
  const r = await fetch(base + path, { method, headers: { Authorization: `Bearer ${token}`, ...(body ? { "Content-Type": "application/json" } : {}) }, body: body ? JSON.stringify(body) : undefined });
  const text = await r.text();
  if (!r.ok) throw new Error(`${method} ${path}: ${r.status} ${text}`);
  return text ? JSON.parse(text) : null;
};
const reader = (await call("POST", "/v1/tokens", { role: "reader", name: "dashboard-test" })).token;

let browser;
try {
  // --- two robots learn the corridor (the simulator is a real client)
  execFileSync(join(build, "bin/a3p-corridor"), ["--server", base, "--robot", "pr2", "--robots", "2", "--episodes", "5000", "--quiet"], { env: { ...process.env, A3P_TOKEN: admin }, stdio: "inherit" });
  const robot = "pr2-1", task = "corridor";
  const T = `/v1/robots/${robot}/tasks/${task}`;

  browser = await chromium.launch({ executablePath: process.env.A3P_CHROMIUM ?? "/usr/bin/chromium", args: ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--disable-background-networking"] });

  // --- without a token the page says what to do
  {
    const ctx = await browser.newContext();
    const page = await ctx.newPage();
    await page.goto(base + "/");
    await page.waitForSelector("#message:not([hidden])", { timeout: 10000 });
    check((await page.textContent("#message")).includes("token"), "without a token the page asks for one");
    await page.waitForFunction(() => document.querySelector("#live")?.dataset.state === "refused", null, { timeout: 10000 }).then(
      async () => check((await page.textContent("#live")).includes("needs a token"), "without a token the live status says it needs one, not 'offline'"),
      () => check(false, "without a token the live status says it needs one, not 'offline'"),
    );
    await page.fill("#token", reader);
    await page.click("#token-form button");
    await page.waitForSelector('tr[data-robot="pr2-1"]', { timeout: 10000 });
    check(true, "a reader token entered in the form opens the fleet view");
    await ctx.close();
  }

  // --- the real session: the token kept for the tab, console watched
  const ctx = await browser.newContext({ viewport: { width: 1366, height: 900 } });
  await ctx.addInitScript((t) => sessionStorage.setItem("a3p.token", t), reader);
  const page = await ctx.newPage();
  const consoleErrors = [];
  page.on("console", (m) => m.type() === "error" && consoleErrors.push(m.text()));
  page.on("pageerror", (e) => consoleErrors.push(e.message));
  const rendered = async (after = 0) => page.waitForFunction((t) => Number(document.body.dataset.rendered ?? 0) > t, after, { timeout: 10000 });
  const stamp = () => page.evaluate(() => Number(document.body.dataset.rendered ?? 0));

  // Fleet view
  await page.goto(base + "/");
  await rendered();
  const summary = await call("GET", "/v1/summary", null, reader);
  const val = async (sel) => Number(await page.getAttribute(sel, "data-value"));
  check((await val('[data-testid="fleet-entries"]')) === summary.entries, `fleet entries ${summary.entries} as the API says`);
  check((await val('[data-testid="fleet-outcomes"]')) === summary.outcomes, `fleet outcomes ${summary.outcomes}`);
  for (const t of summary.task_list) {
    const row = `tr[data-robot="${t.robot}"][data-task="${t.task}"]`;
    check((await val(`${row} [data-testid="task-entries"]`)) === t.entries, `${t.robot}: ${t.entries} entries`);
  }
  await page.screenshot({ path: join(shots, "fleet.png") });

  // Task view: entries, the slider at r = 1 and r = 0, the switch point
  // The history's policies are searched in the background: the page and the checks below read
  // the same answers once none is pending (and no search competes with a query's budget).
  // The history's searches and the answers computed ahead (docs/dashboard.md, "Speed") are done.
  const settled = async () => {
    const pending = async () => {
      const r = await fetch(base + "/metrics", { headers: { Authorization: `Bearer ${admin}` } });
      const text = await r.text();
      const metric = (name) => Number(new RegExp(`^${name} (\\S+)$`, "m").exec(text)?.[1] ?? 1);
      return metric("a3p_history_policies_pending") + metric("a3p_answer_warming_pending");
    };
    const giveUp = Date.now() + 60000;
    while ((await pending()) > 0 && Date.now() < giveUp);
  };
  await settled();
  {
    const before = await stamp();  // a hash-only navigation keeps the old stamp
    await page.goto(`${base}/#/task/${robot}/${task}`);
    await rendered(before);
  }
  const table = await call("GET", `${T}/table`, null, reader);
  check((await val('[data-testid="task-view-entries"]')) === table.entries, `task view: ${table.entries} entries as the API says`);
  check(table.entries === 17, `the corridor learned: 17 entries (got ${table.entries})`);
  const choices = async () => Object.fromEntries(await page.$$eval('[data-testid="policy-choice"]', (els) => els.map((e) => [e.dataset.state, e.textContent])));
  const atRisk = async (key) => {
    const before = await page.getAttribute('[data-testid="policy-expected"]', "data-value");
    await page.focus("#risk");
    await page.keyboard.press(key); // keyboard: Home is r = 0, End is r = 1
    await page.waitForFunction((b) => document.querySelector('[data-testid="policy-expected"]')?.getAttribute("data-value") !== b || document.querySelector("#risk").value === "1", before, { timeout: 5000 }).catch(() => {});
    await page.waitForTimeout(400);
  };
  for (const [key, r] of [["End", 1], ["Home", 0]]) {
    await atRisk(key);
    const api = await call("GET", `${T}/policy?risk=${r}`, null, reader);
    const shown = await choices();
    check(JSON.stringify(shown) === JSON.stringify(api.policy), `r = ${r}: the page's policy ${JSON.stringify(shown)} is the API's`);
    check((await val('[data-testid="policy-expected"]')) === api.expected_time, `r = ${r}: expected time ${api.expected_time}`);
    check((await val('[data-testid="policy-cvar"]')) === api.cvar, `r = ${r}: CVaR ${api.cvar}`);
    const marked = (await page.getAttribute('[data-testid="policy-cvar"]', "data-extrapolated")) === "true";
    const hover = (await page.getAttribute('[data-testid="policy-cvar"]', "title")) ?? "";
    check(marked === api.extrapolated && (!marked || hover.includes("extrapolated")), `r = ${r}: CVaR marked extrapolated as the API says (${api.extrapolated}), with a note on hover`);
    if (r === 0) await page.screenshot({ path: join(shots, "task-r0.png") });
  }
  const p1 = await call("GET", `${T}/policy?risk=1`, null, reader), p0 = await call("GET", `${T}/policy?risk=0`, null, reader);
  check(JSON.stringify(p1.policy) !== JSON.stringify(p0.policy), "the two policies differ (tuck at r = 1, keep at r = 0)");
  const curve = await call("GET", `${T}/risk-curve?steps=21`, null, reader);
  await page.waitForSelector('[data-testid="switch-point"]', { timeout: 10000 });
  const switches = await page.$$eval('[data-testid="switch-point"]', (els) => els.map((e) => Number(e.dataset.value)));
  check(switches.length > 0 && JSON.stringify(switches) === JSON.stringify(curve.switch_points.map((s) => s.risk)), `switch points ${JSON.stringify(switches)} are the API's`);
  {
    const beyond = curve.points.filter((p) => p.extrapolated).map((p) => p.risk);
    const shown = await page.waitForSelector('[data-testid="curve-extrapolated"]', { timeout: 5000 }).then((e) => e.getAttribute("data-value")).catch(() => null);
    check(beyond.length > 0 && shown !== null && Number(shown) === Math.max(...beyond), `the risk curve says where it extrapolates: r <= ${Math.max(...beyond)} as the API says (page: ${shown})`);
  }

  // Learning over time: every point the history has is on the chart, and the policies (kept at
  // some points only) are joined across the points without one
  {
    const history = await call("GET", `${T}/history`, null, reader);
    await page.locator('[data-testid="history-policies"]').scrollIntoViewIfNeeded();
    await page.waitForFunction(() => document.querySelector('[data-testid="history-policies"]')?.dataset.drawn, null, { timeout: 5000 });
    const drawn = JSON.parse(await page.getAttribute('[data-testid="history-policies"]', "data-drawn"));
    const points = Number(await page.getAttribute('[data-testid="history-policies"]', "data-points"));
    check(points === history.points.length, `the history chart has all ${history.points.length} points (got ${points})`);
    for (const r of [0, 0.5, 1]) {
      const want = history.points.filter((p) => p.policies.some((q) => q.risk === r)).length;
      const got = drawn[`policy at r = ${r}`];
      check(got && got.values === want && got.joined, `the policy at r = ${r}: ${want} values drawn and joined (got ${JSON.stringify(got)})`);
    }
    // The task graph: every box inside the picture
    const inside = await page.$eval("svg.graph", (svg) => {
      const w = svg.viewBox.baseVal.width, hgt = svg.viewBox.baseVal.height;
      return [...svg.querySelectorAll("rect")].every((r) => r.x.baseVal.value + r.width.baseVal.value <= w && r.y.baseVal.value + r.height.baseVal.value <= hgt);
    });
    check(inside, "the task graph: no box falls outside the picture");
    await page.evaluate(() => window.scrollTo(0, 0));
  }

  // Live: a new outcome shows within 2 s, with no reload
  await atRisk("End");
  const before = await val('[data-testid="task-view-outcomes"]');
  const t0 = Date.now();
  await call("POST", `${T}/outcomes`, { state: "TASK", approach: "auto", duration: 30.1 });
  await page.waitForFunction((n) => Number(document.querySelector('[data-testid="task-view-outcomes"]')?.getAttribute("data-value")) === n, before + 1, { timeout: 2000 }).then(
    () => check(true, `a new outcome shown after ${Date.now() - t0} ms (live, no reload)`),
    () => check(false, "a new outcome shown within 2 s"),
  );

  // Drift: TASK/auto takes three times as long from now on; the page shows the event
  const slow = Array.from({ length: 80 }, (_, i) => ({ state: "TASK", approach: "auto", duration: 90 + (i % 7) }));
  const ingest = await call("POST", `${T}/outcomes`, { outcomes: slow });
  check(ingest.events.some((e) => e.kind === "drift"), "the API found the drift");
  await page.waitForSelector('[data-testid="event-row"][data-kind="drift"]', { timeout: 3000 }).then(
    () => check(true, "the page shows the drift event"),
    () => check(false, "the page shows the drift event"),
  );
  await page.evaluate(() => window.scrollTo(0, document.body.scrollHeight));
  await page.waitForTimeout(500);
  await page.evaluate(() => window.scrollTo(0, 0));
  await page.screenshot({ path: join(shots, "task.png"), fullPage: true });

  // Robot against robot
  await settled();
  {
    const before = await stamp();  // a hash-only navigation keeps the old stamp
    await page.goto(`${base}/#/compare/${task}`);
    await rendered(before);
  }
  const fleet = await call("GET", `/v1/tasks/${task}/fleet?risk=1`, null, reader);
  const shownExpected = await page.$$eval('[data-testid="compare-expected"]', (els) => els.map((e) => Number(e.dataset.value)));
  check(JSON.stringify(shownExpected) === JSON.stringify(fleet.robots.map((r) => r.figures.expected_time)), `comparison: each robot's expected time is the API's (page ${JSON.stringify(shownExpected)})`);
  await page.screenshot({ path: join(shots, "compare.png") });
  // A robot that starts the task elsewhere: named, and the comparison says it is not like for like
  {
    const late = Array.from({ length: 6 }, (_, i) => ({ state: "NAV_PACKED", approach: "auto", duration: 60 + i, next_state: "TASK" }))
      .concat(Array.from({ length: 6 }, (_, i) => ({ state: "TASK", approach: "auto", duration: 30 + i, end: true })));
    await call("POST", `/v1/robots/pr3/tasks/${task}/outcomes`, { outcomes: late });
    let t = await stamp();
    await page.goto(base + "/");
    await rendered(t);
    t = await stamp();
    await page.goto(`${base}/#/compare/${task}`);
    await rendered(t);
    const starts = await page.$$eval('[data-testid="compare-start"]', (els) => els.map((e) => e.textContent));
    check(starts.includes("START") && starts.includes("NAV_PACKED"), `comparison names each robot's start (${starts.join(", ")})`);
    check((await page.$('[data-testid="compare-starts"]')) !== null, "comparison says the robots start in different states");
  }

  // Back to the fleet: the drift flag
  {
    const before = await stamp();  // a hash-only navigation keeps the old stamp
    await page.goto(base + "/");
    await rendered(before);
  }
  check((await page.$(`tr[data-robot="${robot}"] [data-testid="drift-flag"]`)) !== null, "the fleet view flags the drift");

  // Assets: what a3pd serves for the page, under 500 kB
  let bytes = 0;
  for (const a of ["/", "/ui/app.js", "/ui/app.css"]) bytes += (await (await fetch(base + a, { headers: { "Accept-Encoding": "identity" } })).arrayBuffer()).byteLength;
  check(bytes < 500 * 1024, `the page's files: ${bytes} bytes (< 500 kB, uncompressed)`);

  // Tablet width: nothing wider than the screen
  await page.setViewportSize({ width: 820, height: 1180 });
  {
    const before = await stamp();  // a hash-only navigation keeps the old stamp
    await page.goto(`${base}/#/task/${robot}/${task}`);
    await rendered(before);
  }
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  check(overflow <= 1, `tablet width (820 px): no horizontal overflow (${overflow} px)`);
  await page.screenshot({ path: join(shots, "task-tablet.png") });

  check(consoleErrors.length === 0, `no console error${consoleErrors.length ? `: ${consoleErrors.join(" | ")}` : ""}`);
} finally {
  await browser?.close();
  daemon.kill("SIGTERM");
  rmSync(work, { recursive: true, force: true });
}
console.log(failures === 0 ? "dashboard: all checks passed" : `dashboard: ${failures} check(s) failed`);
process.exit(failures === 0 ? 0 : 1);
