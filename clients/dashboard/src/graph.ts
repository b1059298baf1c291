// The task graph as SVG: states in columns by their distance from the start (breadth first over
// the next states the table has seen), an arrow per observed transition, the policy's choice in
// each state written in its box and its transitions drawn bold with their probabilities.
import type { Schemas } from "../../ts/src/a3p";

const NS = "http://www.w3.org/2000/svg";
const END = "$end";

function svg<K extends keyof SVGElementTagNameMap>(tag: K, attrs: Record<string, string | number>, text?: string): SVGElementTagNameMap[K] {
  const el = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs)) el.setAttribute(k, String(v));
  if (text !== undefined) el.textContent = text;
  return el;
}

export function taskGraph(table: Schemas["Table"], start: string, policy: Record<string, string>): SVGSVGElement {
  const next = new Map<string, Map<string, Record<string, number>>>();
  for (const s of table.states) {
    const m = new Map<string, Record<string, number>>();
    for (const a of s.approaches) m.set(a.approach, a.next_states);
    next.set(s.state, m);
  }
  // Columns: breadth-first distance from the start; states it never reaches go last.
  const depth = new Map<string, number>([[start, 0]]);
  const queue = [start];
  while (queue.length > 0) {
    const s = queue.shift() as string;
    for (const ns of next.get(s)?.values() ?? []) {
      for (const t of Object.keys(ns)) {
        if (!depth.has(t)) (depth.set(t, (depth.get(s) ?? 0) + 1), queue.push(t));
      }
    }
  }
  let maxDepth = Math.max(...depth.values());
  for (const s of next.keys()) if (!depth.has(s)) depth.set(s, ++maxDepth);
  if (depth.has(END)) depth.set(END, Math.max(...[...depth.entries()].filter(([k]) => k !== END).map(([, v]) => v)) + 1);
  // Columns numbered without gaps (the end goes one past the last state, which may leave a
  // depth empty): the picture is as wide as its columns, so no box falls off its right side.
  const order = [...new Set(depth.values())].sort((a, b) => a - b);
  const column = new Map<string, number>();
  for (const [s, d] of depth) column.set(s, order.indexOf(d));
  const columns = new Map<number, string[]>();
  for (const [s, c] of column) columns.set(c, [...(columns.get(c) ?? []), s].sort());
  const colW = 200, rowH = 84, boxW = 150, boxH = 46;
  // A lane above the boxes for edges that skip a column: they go over the boxes, not through.
  const lane = 34;
  const rows = Math.max(...[...columns.values()].map((c) => c.length));
  const W = columns.size * colW, H = rows * rowH + 10 + lane;
  const pos = new Map<string, { x: number; y: number }>();
  for (const [c, states] of columns) {
    states.forEach((s, i) => pos.set(s, { x: c * colW + 20, y: lane + (H - lane - states.length * rowH) / 2 + i * rowH + 8 }));
  }
  const root = svg("svg", { viewBox: `0 0 ${W} ${H}`, width: "100%", role: "img", "aria-label": `task graph: ${next.size} states, the chosen approach in each` });
  root.classList.add("graph");
  const defs = svg("defs", {});
  const marker = svg("marker", { id: "arrow", viewBox: "0 0 10 10", refX: 9, refY: 5, markerWidth: 9, markerHeight: 9, markerUnits: "userSpaceOnUse", orient: "auto-start-reverse" });
  marker.append(svg("path", { d: "M 0 0 L 10 5 L 0 10 z", class: "arrowhead" }));
  defs.append(marker);
  root.append(defs);
  // Edges first, so boxes sit on top.
  for (const [s, approaches] of next) {
    for (const [a, ns] of approaches) {
      const chosen = policy[s] === a;
      for (const [t, p] of Object.entries(ns)) {
        const from = pos.get(s), to = pos.get(t);
        if (!from || !to) continue;
        const x1 = from.x + boxW, y1 = from.y + boxH / 2, x2 = to.x, y2 = to.y + boxH / 2;
        const mid = (x1 + x2) / 2;
        const span = (column.get(t) ?? 0) - (column.get(s) ?? 0);
        let path: string;
        let labelY = Math.min(y1, y2) - 6;
        if (span === 1) {
          path = `M ${x1} ${y1} C ${mid} ${y1}, ${mid} ${y2}, ${x2} ${y2}`;
        } else if (span > 1) {
          // Over the columns between, in the lane, then down into the target's left side.
          const top = lane / 2;
          path = `M ${from.x + boxW / 2} ${from.y} C ${from.x + boxW / 2} ${top}, ${from.x + boxW / 2} ${top}, ${x1 + 20} ${top} L ${x2 - 30} ${top} C ${x2 - 10} ${top}, ${x2 - 20} ${y2}, ${x2} ${y2}`;
          labelY = top - 4;
        } else {
          path = `M ${from.x + boxW / 2} ${from.y} C ${from.x + boxW / 2} ${from.y - 40}, ${to.x + boxW / 2} ${to.y - 40}, ${to.x + boxW / 2} ${to.y}`;
        }
        root.append(svg("path", { d: path, class: chosen ? "edge chosen" : "edge", "marker-end": "url(#arrow)" }));
        if (chosen) root.append(svg("text", { x: mid, y: labelY, class: "edge-label", "text-anchor": "middle" }, `${Math.round(p * 100)} %`));
      }
    }
  }
  for (const [s, p] of pos) {
    const g = svg("g", { class: s === END ? "node end" : s === start ? "node start" : "node", "data-state": s });
    g.append(svg("rect", { x: p.x, y: p.y, width: boxW, height: boxH, rx: 8 }));
    g.append(svg("text", { x: p.x + boxW / 2, y: p.y + 19, "text-anchor": "middle", class: "node-name" }, s === END ? "end" : s));
    if (policy[s]) g.append(svg("text", { x: p.x + boxW / 2, y: p.y + 37, "text-anchor": "middle", class: "node-choice" }, `→ ${policy[s]}`));
    root.append(g);
  }
  return root;
}
