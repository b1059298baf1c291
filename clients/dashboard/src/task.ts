// One task of one robot: the policy at the slider's risk level on the task graph, the risk curve
// with its switch points, each pair's modes over its recent durations, learning over time
// (Fig. 5 of the paper: entries and mode means per pair), and the events.
import { ProblemError, type A3pClient, type Schemas } from "../../ts/src/a3p";
import { densityChart, lineChart, palette, whenVisible, type Line } from "./charts";
import { h } from "./dom";
import { ago, count, figure, num, pct, tailFigure } from "./format";
import { taskGraph } from "./graph";

export interface TaskData {
  table: Schemas["Table"];
  history: Schemas["History"];
  curve: Schemas["RiskCurve"] | null;
  policy: Schemas["Policy"] | null;
}

/** What the view draws at once; the risk curve (a search at many risk levels, the costliest
 *  answer) follows into its panel (fillCurve). */
export async function loadTask(api: A3pClient, robot: string, task: string, risk: number): Promise<TaskData> {
  // All three at once (one round trip); a task with no outcomes yet has no policy to show.
  const policy = api.policy(robot, task, { risk });
  policy.catch(() => undefined);  // read below, or not needed
  const [table, history] = await Promise.all([api.table(robot, task), api.history(robot, task)]);
  if (table.outcomes === 0) return { table, history, curve: null, policy: null };
  return { table, history, curve: null, policy: await policy };
}

export async function fillCurve(api: A3pClient, root: HTMLElement, robot: string, task: string, d: TaskData): Promise<void> {
  const panel = root.querySelector<HTMLElement>('section[aria-label="risk curve"]');
  if (!panel) return;
  try {
    d.curve = await api.riskCurve(robot, task, { steps: 21 });
    if (panel.isConnected) curvePanel(panel, d.curve);
  } catch (e) {
    const why = e instanceof ProblemError ? e.problem.detail : String(e);
    panel.replaceChildren(h("h3", {}, "Risk curve"), h("p", { class: "muted", "data-testid": "curve-unavailable" }, `Not available: ${why}`));
  }
}

function policyText(p: Record<string, string>): string {
  return Object.entries(p).map(([s, a]) => `${s}: ${a}`).join(", ");
}

/** " (95 %: lo – hi)", or why there is none (a state seen once). */
function interval(iv: Schemas["Intervals"] | undefined, pair: number[] | null | undefined): HTMLElement | null {
  if (!iv) return null;
  if (!pair) return h("span", { class: "muted", "data-testid": "no-interval" }, ` (no interval: ${iv.unknown ?? "too few durations"})`);
  return h("span", { class: "muted" }, " (95 %: ", figure(pair[0]), " – ", figure(pair[1]), ")");
}

/** The policy panel's figures at the slider's risk level. */
export function policyPanel(p: Schemas["Policy"]): HTMLElement {
  const iv = p.intervals;
  const rows = Object.entries(p.policy).map(([state, approach]) =>
    h("tr", { "data-state": state }, h("th", { scope: "row" }, state), h("td", { "data-testid": "policy-choice", "data-state": state }, approach)),
  );
  return h(
    "div",
    { class: "policy", "aria-live": "polite" },
    h("table", { class: "list compact", "aria-label": `policy at r = ${p.risk}` }, h("thead", {}, h("tr", {}, h("th", { scope: "col" }, "state"), h("th", { scope: "col" }, "approach"))), h("tbody", {}, ...rows)),
    h(
      "dl",
      { class: "figures" },
      h("div", {}, h("dt", {}, "expected time"), h("dd", {}, figure(p.expected_time, " s", "policy-expected"), interval(iv, iv?.expected_time))),
      h("div", {}, h("dt", {}, `CVaR at r = ${p.risk}`), h("dd", {}, tailFigure(p, p.cvar, "policy-cvar"), interval(iv, iv?.cvar))),
      h("div", {}, h("dt", {}, `VaR at r = ${p.risk}`), h("dd", {}, tailFigure(p, p.var, "policy-var"), interval(iv, iv?.var))),
      h("div", {}, h("dt", {}, "outlier probability"), h("dd", {}, h("span", { class: "num", "data-value": String(p.outlier_probability), "data-testid": "policy-outlier" }, pct(p.outlier_probability)), iv ? h("span", { class: "muted" }, ` (95 %: ${pct(iv.outlier_probability[0])} – ${pct(iv.outlier_probability[1])})`) : null)),
      h("div", {}, h("dt", {}, "search"), h("dd", {}, p.method)),
    ),
  );
}

function curvePanel(el: HTMLElement, curve: Schemas["RiskCurve"]): HTMLElement {
  const chart = h("div", { class: "chart" });
  const list = h(
    "ul",
    { class: "switches", "aria-label": "switch points" },
    ...(curve.switch_points.length === 0
      ? [h("li", {}, "one policy at every risk level")]
      : curve.switch_points.map((s) =>
          h(
            "li",
            { "data-testid": "switch-point", "data-value": String(s.risk) },
            "r = ",
            h("strong", {}, num(s.risk)),
            `: ${policyText(s.from)} → ${policyText(s.to)}`,
          ),
        )),
  );
  // Where the CVaR is the model's tail beyond what was seen, say so under the chart.
  const beyond = curve.points.filter((p) => p.extrapolated);
  const note = beyond.length
    ? h(
        "p",
        { class: "muted", "data-testid": "curve-extrapolated", "data-value": String(Math.max(...beyond.map((p) => p.risk))) },
        `r ≤ ${num(Math.max(...beyond.map((p) => p.risk)))}: the figures are the model's tail, beyond the longest seen${beyond[0].largest_observed !== undefined ? ` (${num(beyond[0].largest_observed)} s)` : ""}.`,
      )
    : null;
  el.replaceChildren(h("h3", {}, "Risk curve"), chart, list, ...(note ? [note] : []));
  lineChart(chart, {
    x: curve.points.map((p) => p.risk),
    xLabel: "risk level r",
    yLabel: "seconds",
    lines: [
      { label: "expected time", values: curve.points.map((p) => p.expected_time) },
      { label: "CVaR", values: curve.points.map((p) => p.cvar), dash: true },
    ],
    marks: curve.switch_points.map((s) => ({ x: s.risk, label: `switch ${num(s.risk)}` })),
    label: `expected time and CVaR against the risk level, ${curve.switch_points.length} switch points`,
  });
  return el;
}

function modesPanel(el: HTMLElement, d: TaskData): void {
  const recent = new Map(d.history.recent.map((r) => [`${r.state}/${r.approach}`, r.durations]));
  const grid = h("div", { class: "small-multiples" });
  el.replaceChildren(h("h3", {}, "Outcome modes"), h("p", { class: "muted" }, "Each pair's newest durations (bars) and its counted modes' densities; outlier modes in red."), grid);
  for (const s of d.table.states) {
    for (const a of s.approaches) {
      const modes = a.modes.filter((m) => !m.tentative);
      const cell = h("figure", { class: "pair", "data-pair": `${s.state}/${a.approach}` });
      const chart = h("div", { class: "chart" });
      const caption = h(
        "figcaption",
        {},
        h("strong", {}, `${s.state} · ${a.approach}`),
        " n = ",
        count(a.n),
        ", Q = ",
        figure(a.q, " s"),
        ", ",
        ...modes.flatMap((m, i) => [i > 0 ? "; " : "", h("span", { class: m.outlier ? "outlier" : undefined }, figure(m.mean, " s"), " ± ", figure(m.sd), ` (${pct(m.probability)})${m.outlier ? " outlier" : ""}`)]),
      );
      cell.append(chart, caption);
      grid.append(cell);
      whenVisible(chart, () => densityChart(chart, recent.get(`${s.state}/${a.approach}`) ?? [], modes, `${s.state} ${a.approach}: histogram of recent durations with the learned modes`));
    }
  }
}

function learningPanel(el: HTMLElement, history: Schemas["History"]): void {
  const pts = history.points;
  const entries = h("div", { class: "chart" });
  const means = h("div", { class: "chart" });
  const policies = h("div", { class: "chart", "data-testid": "history-policies" });
  el.replaceChildren(h("h3", {}, "Learning over time"), h("p", { class: "muted" }, `${pts.length} points, one every ${history.stride} outcomes.`), entries, means, policies);
  if (pts.length === 0) return;
  const x = pts.map((p) => p.outcomes);
  lineChart(entries, { x, xLabel: "outcomes", yLabel: "entries", lines: [{ label: "entries", values: pts.map((p) => p.entries), step: true }], height: 180, label: "table entries against outcomes" });
  // One line per pair and mode rank (modes sorted by mean), as in the paper's Fig. 5.
  const keys = new Map<string, Line>();
  pts.forEach((p, i) => {
    for (const pair of p.pairs) {
      const modes = [...pair.modes].sort((a, b) => a.mean - b.mean);
      modes.slice(0, 3).forEach((m, k) => {
        const key = `${pair.state}/${pair.approach}${k > 0 ? ` #${k + 1}` : ""}`;
        if (!keys.has(key)) keys.set(key, { label: key, values: new Array<number | null>(pts.length).fill(null), dash: k > 0 });
        (keys.get(key) as Line).values[i] = m.mean;
      });
    }
  });
  const lines = [...keys.values()].sort((a, b) => a.label.localeCompare(b.label));
  const pairColor = new Map<string, string>();
  for (const l of lines) {
    const pair = l.label.split(" #")[0] as string;
    if (!pairColor.has(pair)) pairColor.set(pair, palette[pairColor.size % palette.length] as string);
    l.color = pairColor.get(pair);
  }
  whenVisible(means, () => lineChart(means, { x, xLabel: "outcomes", yLabel: "mode mean (s)", lines, legend: false, label: "mode means per pair against outcomes" }));
  const risks = [...new Set(pts.flatMap((p) => p.policies.map((q) => q.risk)))].sort();
  whenVisible(policies, () => lineChart(policies, {
    x,
    xLabel: "outcomes",
    yLabel: "expected time (s)",
    lines: risks.map((r) => ({ label: `policy at r = ${r}`, values: pts.map((p) => p.policies.find((q) => q.risk === r)?.expected_time ?? null), sparse: true })),
    height: 200,
    label: "the expected time of the risk-optimal policy against outcomes",
  }));
}

function eventsPanel(el: HTMLElement, history: Schemas["History"]): void {
  const events = [...history.events].reverse().slice(0, 200);
  const describe = (e: (typeof events)[number]): string => {
    if (e.kind === "definition") return "new definition";
    const ev = e as Schemas["Event"];
    if (ev.kind === "drift" && ev.drift) return `${ev.state} · ${ev.approach}: ${ev.drift.direction}, ${num(ev.drift.before.mean)} s → ${num(ev.drift.after.mean)} s`;
    return `${ev.state} · ${ev.approach}: mode at ${num(ev.mean)} s`;
  };
  el.replaceChildren(
    h("h3", {}, "Events"),
    events.length === 0
      ? h("p", { class: "muted" }, "none yet")
      : h(
          "table",
          { class: "list compact", "aria-label": "events, newest first" },
          h("thead", {}, h("tr", {}, ...["when", "kind", "what", "entries"].map((c) => h("th", { scope: "col" }, c)))),
          h("tbody", {}, ...events.map((e) => h("tr", { "data-testid": "event-row", "data-kind": e.kind, class: e.kind === "drift" ? "drifted" : undefined }, h("td", {}, e.at ? ago(e.at) : "–"), h("td", {}, e.kind.replace("_", " ")), h("td", {}, describe(e)), h("td", { class: "r" }, count(e.entries))))),
        ),
  );
}

/** The whole view; `panels` keeps the elements so that a live update redraws in place. */
export function renderTask(root: HTMLElement, robot: string, task: string, d: TaskData): void {
  const t = d.table;
  const header = h(
    "div",
    { class: "task-header" },
    h("h2", {}, `${robot} · ${task}`),
    h(
      "dl",
      { class: "totals" },
      h("div", {}, h("dt", {}, "outcomes"), h("dd", {}, count(t.outcomes, "task-view-outcomes"))),
      h("div", {}, h("dt", {}, "entries"), h("dd", {}, count(t.entries, "task-view-entries"))),
      h("div", {}, h("dt", {}, "states"), h("dd", {}, count(t.states.length))),
      h("div", {}, h("dt", {}, "profile"), h("dd", {}, t.profile)),
    ),
    h("p", {}, h("a", { href: `#/compare/${encodeURIComponent(task)}` }, `compare the robots on ${task}`)),
  );
  if (!d.policy) {
    root.replaceChildren(header, h("p", {}, "No outcomes yet."));
    return;
  }
  const graph = h("section", { class: "panel wide", "aria-label": "task graph and policy" }, h("h3", {}, `Policy at r = ${d.policy.risk}`), h("div", { class: "graph-box", id: "graph" }, taskGraph(t, d.policy.start, d.policy.policy)), policyPanel(d.policy));
  const curve = h("section", { class: "panel", "aria-label": "risk curve" }, h("h3", {}, "Risk curve"), h("p", { class: "muted" }, "computing the policy at 21 risk levels…"));
  if (d.curve) curvePanel(curve, d.curve);
  const learning = h("section", { class: "panel", "aria-label": "learning over time" });
  const modes = h("section", { class: "panel wide below", "aria-label": "outcome modes" });
  const events = h("section", { class: "panel wide below", "aria-label": "events" });
  root.replaceChildren(header, h("div", { class: "panels" }, graph, curve, learning, modes, events));
  learningPanel(learning, d.history);
  modesPanel(modes, d);
  eventsPanel(events, d.history);
}

/** Redraws only the policy and graph (the slider moved). */
export function renderPolicy(root: HTMLElement, t: Schemas["Table"], p: Schemas["Policy"]): void {
  const panel = root.querySelector<HTMLElement>('section[aria-label="task graph and policy"]');
  if (!panel) return;
  panel.replaceChildren(h("h3", {}, `Policy at r = ${p.risk}`), h("div", { class: "graph-box", id: "graph" }, taskGraph(t, p.start, p.policy)), policyPanel(p));
}

export { ago };
