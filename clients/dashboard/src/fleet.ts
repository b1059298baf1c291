// The fleet overview: totals, and every task of every robot with its entries, last report and
// drift flag; a task opens its view, a task name its robot-vs-robot comparison.
import type { A3pClient, Schemas } from "../../ts/src/a3p";
import { h } from "./dom";
import { ago, count } from "./format";

/** Every page of the summary (a fleet of 10,000 tasks is 10 pages). */
async function allTasks(api: A3pClient): Promise<Schemas["Summary"]> {
  const first = await api.summary({ limit: 1000 });
  let next = first.next_cursor;
  for (let pages = 1; next !== undefined && pages < 20; ++pages) {
    const more = await api.summary({ limit: 1000, cursor: next });
    first.task_list.push(...more.task_list);
    next = more.next_cursor;
  }
  return first;
}

/** On a node of a cluster: which nodes' tasks the list holds, and whose it lacks (docs/api.md). */
function clusterNote(c: Schemas["Summary"]["cluster"]): HTMLElement[] {
  if (c === undefined) return [];
  const whole = c.missing.length === 0 && c.unloaded === 0 && c.membership_age_s !== null;
  return [h(
    "p",
    { class: whole ? "muted" : "flag", "data-testid": "cluster-note" },
    `A cluster: answered by ${c.node}, with the tasks of ${c.answered} of ${c.nodes} nodes.`,
    c.unloaded > 0 ? ` ${c.unloaded} tasks nobody held are not loaded yet (reload).` : null,
    c.membership_age_s === null ? " Which nodes hold tasks is not known yet (reload)." : null,
    ...c.missing.map((m) => ` Missing ${m.node} (${m.why}): its tasks are not listed.`),
  )];
}

export async function renderFleet(api: A3pClient, root: HTMLElement): Promise<void> {
  const s = await allTasks(api);
  const totals = h(
    "dl",
    { class: "totals", "aria-label": "fleet totals" },
    h("div", {}, h("dt", {}, "robots"), h("dd", {}, count(s.robots, "fleet-robots"))),
    h("div", {}, h("dt", {}, "tasks"), h("dd", {}, count(s.tasks, "fleet-tasks"))),
    h("div", {}, h("dt", {}, "outcomes"), h("dd", {}, count(s.outcomes, "fleet-outcomes"))),
    h("div", {}, h("dt", {}, "entries"), h("dd", {}, count(s.entries, "fleet-entries"))),
  );
  const rows = s.task_list.map((t) =>
    h(
      "tr",
      { "data-robot": t.robot, "data-task": t.task, class: t.drift_events > 0 ? "drifted" : undefined },
      h("th", { scope: "row" }, h("a", { href: `#/task/${encodeURIComponent(t.robot)}/${encodeURIComponent(t.task)}` }, t.robot)),
      h("td", {}, h("a", { href: `#/compare/${encodeURIComponent(t.task)}`, title: `compare the robots on ${t.task}` }, t.task)),
      h("td", {}, t.profile),
      h("td", { class: "r" }, count(t.outcomes, "task-outcomes")),
      h("td", { class: "r" }, count(t.entries, "task-entries")),
      h("td", { class: "r" }, count(t.states)),
      h("td", {}, ago(t.last_at)),
      h("td", {}, t.drift_events > 0 ? h("span", { class: "flag", "data-testid": "drift-flag" }, `drift × ${t.drift_events}`) : "–"),
    ),
  );
  const table = h(
    "table",
    { class: "list", "aria-label": "tasks of the fleet" },
    h("thead", {}, h("tr", {}, ...["robot", "task", "profile", "outcomes", "entries", "states", "last report", "drift"].map((c) => h("th", { scope: "col" }, c)))),
    h("tbody", {}, ...rows),
  );
  root.replaceChildren(
    h("h2", {}, "Fleet"),
    totals,
    ...clusterNote(s.cluster),
    s.task_list.length === 0 ? h("p", {}, "No outcomes yet: report some (docs/clients.md) and this page fills in as they arrive.") : table,
  );
}
