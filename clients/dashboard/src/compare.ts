// Robot against robot on one task: each robot's entries, chosen approach at the start, and
// expected time with its 95 % interval at the risk level of the slider (GET /v1/tasks/T/fleet).
import type { A3pClient } from "../../ts/src/a3p";
import { barChart } from "./charts";
import { h } from "./dom";
import { ago, count, figure, tailFigure } from "./format";

export async function renderCompare(api: A3pClient, root: HTMLElement, task: string, risk: number): Promise<void> {
  // An incomplete answer (the budget ran out) is asked again: the daemon keeps the policies it
  // found, so each round adds robots, up to 5 rounds.
  let f = await api.fleet(task, { risk });
  for (let round = 0; !f.complete && round < 4; ++round) f = await api.fleet(task, { risk });
  const chart = h("div", { class: "chart" });
  const rows = f.robots.map((r) =>
    h(
      "tr",
      { "data-robot": r.robot },
      h("th", { scope: "row" }, h("a", { href: `#/task/${encodeURIComponent(r.robot)}/${encodeURIComponent(task)}` }, r.robot)),
      h("td", { class: "r" }, count(r.outcomes)),
      h("td", { class: "r" }, count(r.entries, "compare-entries")),
      h("td", { "data-testid": "compare-start" }, r.start ?? "–"),
      h("td", {}, r.approach ?? "–"),
      h("td", { class: "r" }, r.figures ? figure(r.figures.expected_time, " s", "compare-expected") : r.outcomes > 0 && !f.complete ? h("span", { class: "muted", title: "the request's query budget ran out before this robot's policy" }, "over budget") : "–"),
      h("td", { class: "r" }, r.figures?.intervals?.expected_time ? h("span", {}, figure(r.figures.intervals.expected_time[0]), " – ", figure(r.figures.intervals.expected_time[1])) : r.figures?.intervals?.unknown ? h("span", { class: "muted", title: r.figures.intervals.unknown }, "none yet") : "–"),
      h("td", { class: "r" }, r.figures ? tailFigure(r.figures, r.figures.cvar) : "–"),
      h("td", {}, ago(r.last_at)),
      h("td", {}, r.drift_events > 0 ? h("span", { class: "flag" }, `drift × ${r.drift_events}`) : "–"),
    ),
  );
  // Robots that start the task elsewhere are not compared like for like: say so.
  const starts = new Set(f.robots.map((r) => r.start).filter((s): s is string => !!s));
  const mixed = starts.size > 1 ? [h("p", { class: "message", "data-testid": "compare-starts" }, `These robots start ${task} in different states (${[...starts].sort().join(", ")}): their expected times are from there, not comparable one to one.`)] : [];
  const incomplete = f.complete ? [] : [h("p", { class: "message", "data-testid": "fleet-incomplete" }, "The query budget ran out before every robot's policy was found (a3pd --query-budget): the rows without figures were not computed.")];
  root.replaceChildren(
    h("h2", {}, `Robots on ${task}`, h("span", { class: "muted" }, ` at r = ${risk}`)),
    ...incomplete,
    ...mixed,
    chart,
    h(
      "table",
      { class: "list", "aria-label": `robots on ${task}` },
      h("thead", {}, h("tr", {}, ...["robot", "outcomes", "entries", "start", "its choice", "expected time", "95 % interval", "CVaR", "last report", "drift"].map((c) => h("th", { scope: "col" }, c)))),
      h("tbody", {}, ...rows),
    ),
  );
  barChart(chart, f.robots.map((r) => (starts.size > 1 && r.start ? `${r.robot} (${r.start})` : r.robot)), f.robots.map((r) => r.figures?.expected_time ?? null), "expected time (s)", `expected time per robot on ${task} at r = ${risk}`);
}
