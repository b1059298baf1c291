// The Grafana board (docker/grafana/a3p-dashboard.json) against a real /metrics answer: it is a
// dashboard Grafana imports (a Prometheus datasource input, unique panel ids, panels inside the
// 24-column grid), every query filters by $instance, and every metric a query names is one a3pd
// exports. Usage: node check_grafana.mjs DASHBOARD.json METRICS.txt
import { readFileSync } from "node:fs";

const [file, metricsFile] = process.argv.slice(2);
const board = JSON.parse(readFileSync(file, "utf8"));
const metrics = readFileSync(metricsFile, "utf8");
const exported = new Set(metrics.split("\n").filter((l) => l && !l.startsWith("#")).map((l) => l.split(/[{ ]/)[0]));
let problems = 0;
const fail = (m) => (console.log(`FAIL ${m}`), problems++);

if (!board.__inputs?.some((i) => i.pluginId === "prometheus")) fail("no Prometheus datasource input");
const ids = new Set();
let queries = 0;
for (const p of board.panels ?? []) {
  if (ids.has(p.id)) fail(`panel id ${p.id} twice`);
  ids.add(p.id);
  const g = p.gridPos;
  if (!g || g.x < 0 || g.w < 1 || g.x + g.w > 24 || g.h < 1) fail(`panel "${p.title}" is outside the grid`);
  if (!p.targets?.length) fail(`panel "${p.title}" has no query`);
  for (const t of p.targets ?? []) {
    queries++;
    if (!t.expr.includes('instance=~"$instance"')) fail(`"${p.title}": ${t.expr} ignores $instance`);
    for (const name of t.expr.match(/\b(a3p_[a-z_]+|process_[a-z_]+)\b/g) ?? []) {
      if (!exported.has(name)) fail(`"${p.title}": a3pd exports no ${name}`);
    }
  }
}
console.log(`${board.panels.length} panels, ${queries} queries checked against ${exported.size} exported series names`);
process.exit(problems === 0 ? 0 : 1);
