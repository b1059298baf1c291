// How long the dashboard takes to load from a3pd, with a task of 20 pairs on 10 robots: the
// task view, the fleet view and the robot comparison, each loaded 7 times in a warm headless
// chromium (navigation to the page drawn: body[data-rendered]); the baseline is the same API
// answers fetched by Node in the same run (what the page cannot be faster than). The first load
// of each view is printed apart: the browser is cold. Prints the figures and the ratio; it
// asserts nothing (docs/dashboard.md, "Speed").
//   node bench/dashboard_load.mjs [BUILD_DIR]   (tests/dashboard's npm packages)
import { spawn } from "node:child_process";
import { mkdtempSync, rmSync } from "node:fs";
import { createRequire } from "node:module";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";

const build = resolve(process.argv[2] ?? "build");
const require = createRequire(resolve("tests/dashboard/package.json"));
const { chromium } = require("playwright-core");
const work = mkdtempSync(join(tmpdir(), "a3p-dash-bench-"));
const daemon = spawn(join(build, "bin/a3pd"), ["--db", join(work, "a3p.db"), "--listen", "127.0.0.1:0", "--no-request-log"], { stdio: ["ignore", "pipe", "inherit"] });
let out = "";
daemon.stdout.on("data", (d) => (out += d));
while (!/listening on/.test(out)) await new Promise((r) => setTimeout(r, 20));
const base = `http://${/listening on (\S+)/.exec(out)[1]}`;

// 5 states in a chain, 4 approaches each (20 pairs), two modes per pair; 2,000 outcomes a robot.
const rows = [];
let seed = 7;
const rand = () => ((seed = (seed * 1103515245 + 12345) % 2147483648) / 2147483648);
for (let r = 0; r < 10; ++r) {
  for (let e = 0; e < 400; ++e) {
    for (let s = 0; s < 5; ++s) {
      const a = Math.floor(rand() * 4);
      const mean = 10 * (s + 1) + 5 * a + (rand() < 0.1 ? 40 : 0);
      rows.push(JSON.stringify({ robot: `robot-${r}`, task: "big", state: `S${s}`, approach: `a${a}`, duration: mean + rand() * 2, ...(s < 4 ? { next_state: `S${s + 1}` } : { end: true }) }));
    }
  }
}
const imp = await fetch(`${base}/v1/import`, { method: "POST", headers: { "Content-Type": "application/x-ndjson" }, body: rows.join("\n") + "\n" });
if (!imp.ok) throw new Error(`import: ${imp.status} ${await imp.text()}`);
// A user opens the dashboard some time after an import: a3pd computes the answers a view asks
// for first once a task is quiet (AnswerWarmer), and the history's policies in the background.
// The first loads below are timed once both are done; how long that took is printed.
const metric = async (name) => Number(new RegExp(`^${name} (\\S+)$`, "m").exec(await (await fetch(`${base}/metrics`)).text())?.[1] ?? NaN);
const imported = performance.now();
// The history's searches end with a change that warms its answer again: "computed ahead" is
// when that is done too.
let warmed = null, histories = null;
while (warmed === null && performance.now() - imported < 300000) {
  await new Promise((r) => setTimeout(r, 100));
  const since = performance.now() - imported;
  if (histories === null && (await metric("a3p_history_policies_pending")) === 0) histories = since;
  if (histories !== null && since > histories + 1500 && (await metric("a3p_answer_warming_pending")) === 0) warmed = since;
}
console.log(`after the import: answers computed ahead in ${(warmed / 1000).toFixed(1)} s, history policies in ${(histories / 1000).toFixed(1)} s`);

// Each view's goal for its first load (docs/dashboard.md, "Speed").
const views = [
  ["task view", "/#/task/robot-0/big", 300, ["/v1/robots/robot-0/tasks/big/table", "/v1/robots/robot-0/tasks/big/history", "/v1/robots/robot-0/tasks/big/risk-curve?steps=21", "/v1/robots/robot-0/tasks/big/policy?risk=1"]],
  ["fleet view", "/", 300, ["/v1/summary?limit=1000"]],
  ["comparison", "/#/compare/big", 500, ["/v1/tasks/big/fleet?risk=1"]],
];
const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];
// Headless chromium 156 builds its omnibox popup (a WebUI page: ~1 MB of script parsed) for
// every new tab, beside the page, on the same two cores; a user's browser has it ready. Off
// here, as is the browser's own start (a user's browser runs before they open the dashboard).
const browser = await chromium.launch({ executablePath: process.env.A3P_CHROMIUM ?? "/usr/bin/chromium", args: ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--disable-features=WebUIOmniboxPopup,WebUIOmniboxFullPopup,WebUIOmniboxAimPopup"] });
const settle = await browser.newPage();
await settle.goto("about:blank");
await new Promise((r) => setTimeout(r, 2000));
await settle.close();
try {
  const assets = await Promise.all(["/", "/ui/app.js", "/ui/app.css"].map(async (a) => (await (await fetch(base + a, { headers: { "Accept-Encoding": "identity" } })).arrayBuffer()).byteLength));
  const gz = await Promise.all(["/", "/ui/app.js", "/ui/app.css"].map(async (a) => Number((await fetch(base + a, { method: "GET", headers: { "Accept-Encoding": "gzip" } })).headers.get("content-length") ?? 0)));
  console.log(`assets: ${assets.reduce((a, b) => a + b)} bytes (${assets.join(" + ")}), ${gz.reduce((a, b) => a + b)} bytes as gzip on the wire; target < 500 kB`);
  // Two clocks: the page's own (from the navigation's start to the view drawn, what a user
  // waits for once the tab exists) and the harness's (from asking playwright to navigate to
  // seeing the drawn mark: adds the tab's renderer starting and playwright's injected script).
  for (const [name, hash, goal, calls] of views) {
    const page = await browser.newPage({ viewport: { width: 1366, height: 900 } });
    page.on("pageerror", (e) => console.log("page error:", e.message));
    page.on("console", (m) => m.type() === "error" && console.log("console:", m.text()));
    const loads = [], walls = [];
    let cold = 0, coldWall = 0;
    for (let i = 0; i < 8; ++i) {
      await page.goto("about:blank");
      const start = Date.now();
      await page.goto(base + hash);
      await page.waitForSelector("body[data-rendered]", { timeout: 10000 }).catch(async (e) => {
        console.log(await page.textContent("#message"));
        throw e;
      });
      const wall = Date.now() - start;
      const inPage = Math.round(await page.evaluate(() => Number(document.body.dataset.rendered) - performance.timeOrigin));
      if (i > 0) loads.push(inPage), walls.push(wall);
      else (cold = inPage), (coldWall = wall); // the first: the browser cold
    }
    await page.close();
    const fetches = [];
    for (let i = 0; i < 7; ++i) {
      const t = performance.now();
      await Promise.all(calls.map(async (c) => (await fetch(base + c)).text()));
      fetches.push(performance.now() - t);
    }
    const m = median(loads), b = median(fetches);
    console.log(`${name.padEnd(11)} first load ${cold} ms (goal ${goal} ms; the harness saw ${coldWall} ms), then median ${m} ms (max ${Math.max(...loads)}; harness ${median(walls)}) | API answers alone ${b.toFixed(1)} ms | ratio ${(m / b).toFixed(1)}`);
  }
} finally {
  await browser.close();
  daemon.kill("SIGTERM");
  rmSync(work, { recursive: true, force: true });
}
