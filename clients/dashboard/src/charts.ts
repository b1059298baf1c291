// The page's charts, all uPlot (pinned in package.json, bundled by esbuild): lines over time or
// risk with vertical markers, a histogram with the learned mode densities over it, and bars.
import uPlot from "uplot";
import { h } from "./dom";

export const palette = ["#0072b2", "#e69f00", "#009e73", "#cc79a7", "#56b4e9", "#d55e00", "#f0e442", "#000000", "#999999", "#882255"];
const outlierColor = "#c0392b";

const charts = new Set<uPlot>();
let resizeHooked = false;

function width(el: HTMLElement): number {
  return Math.max(240, Math.floor(el.clientWidth || el.parentElement?.clientWidth || 480));
}

/** Runs `draw` once `el` is near the viewport: charts below the fold cost nothing until seen. */
export function whenVisible(el: HTMLElement, draw: () => void): void {
  if (!("IntersectionObserver" in window)) return draw();
  const io = new IntersectionObserver(
    (entries) => {
      if (!entries.some((e) => e.isIntersecting)) return;
      io.disconnect();
      draw();
    },
    { rootMargin: "300px" },
  );
  io.observe(el);
}

/** Draws a uPlot chart into `el` (replacing one there) and keeps it sized to `el`. */
function mount(el: HTMLElement, opts: Omit<uPlot.Options, "width">, data: uPlot.AlignedData, label: string): uPlot {
  for (const c of charts) if (el.contains(c.root)) (c.destroy(), charts.delete(c));
  el.replaceChildren();
  el.setAttribute("role", "img");
  el.setAttribute("aria-label", label);
  const chart = new uPlot({ ...opts, width: width(el) }, data, el);
  charts.add(chart);
  if (!resizeHooked) {
    resizeHooked = true;
    window.addEventListener("resize", () => {
      for (const c of charts) {
        if (!c.root.isConnected) (c.destroy(), charts.delete(c));
        else c.setSize({ width: width(c.root.parentElement as HTMLElement), height: c.height });
      }
    });
  }
  return chart;
}

/** Vertical dashed lines at x values, labelled. */
function markers(xs: { x: number; label: string }[], color = "#555"): uPlot.Plugin {
  return {
    hooks: {
      draw: [
        (u: uPlot) => {
          const ctx = u.ctx;
          ctx.save();
          ctx.strokeStyle = color;
          ctx.fillStyle = color;
          ctx.setLineDash([5, 4]);
          ctx.lineWidth = 1.5 * devicePixelRatio;
          ctx.font = `${11 * devicePixelRatio}px sans-serif`;
          // Labels go on the first row where they clear the one before: close marks do not
          // write over each other.
          const rowEnds: number[] = [];
          const sorted = [...xs].sort((a, b) => a.x - b.x);
          for (const m of sorted) {
            const px = u.valToPos(m.x, "x", true);
            ctx.beginPath();
            ctx.moveTo(px, u.bbox.top);
            ctx.lineTo(px, u.bbox.top + u.bbox.height);
            ctx.stroke();
            const x0 = px + 4 * devicePixelRatio;
            const w = ctx.measureText(m.label).width;
            let row = rowEnds.findIndex((end) => x0 > end + 4 * devicePixelRatio);
            if (row < 0) row = rowEnds.length;
            rowEnds[row] = x0 + w;
            ctx.fillText(m.label, x0, u.bbox.top + (12 + 13 * row) * devicePixelRatio);
          }
          ctx.restore();
        },
      ],
    },
  };
}

export interface Line {
  label: string;
  values: (number | null)[];
  dash?: boolean;
  color?: string;
  step?: boolean;
  // Values at some x only (the history's policies come at every other point or less): the line
  // joins them across the gaps, and each value is marked.
  sparse?: boolean;
}

export function lineChart(
  el: HTMLElement,
  o: { x: number[]; xLabel: string; yLabel: string; lines: Line[]; marks?: { x: number; label: string }[]; height?: number; label: string; legend?: boolean },
): uPlot {
  const series: uPlot.Series[] = [{ label: o.xLabel }];
  o.lines.forEach((l, i) =>
    series.push({
      label: l.label,
      stroke: l.color ?? palette[i % palette.length],
      width: 2,
      dash: l.dash ? [6, 4] : undefined,
      spanGaps: l.sparse === true,
      paths: l.step ? uPlot.paths.stepped!({ align: 1 }) : undefined,
      points: { show: l.sparse === true || o.x.length < 40, size: 5 },
    }),
  );
  const chart = mount(
    el,
    {
      height: o.height ?? 240,
      scales: { x: { time: false } },
      axes: [{ label: o.xLabel }, { label: o.yLabel, size: 60 }],
      series,
      plugins: o.marks && o.marks.length > 0 ? [markers(o.marks)] : [],
      legend: { live: o.legend !== false },
    },
    [o.x, ...o.lines.map((l) => l.values)] as uPlot.AlignedData,
    o.label,
  );
  // What the chart was given to draw (the browser test compares it with the API's answer).
  el.dataset.points = String(o.x.length);
  el.dataset.drawn = JSON.stringify(Object.fromEntries(o.lines.map((l) => [l.label, { values: l.values.filter((v) => v !== null).length, joined: l.sparse === true }])));
  return chart;
}

export interface Mode {
  mean: number;
  sd: number;
  probability: number;
  outlier: boolean;
}

function normal(x: number, m: Mode): number {
  const sd = Math.max(m.sd, 1e-9);
  return (m.probability * Math.exp(-0.5 * ((x - m.mean) / sd) ** 2)) / (sd * Math.sqrt(2 * Math.PI));
}

/** A pair's recent durations as a density histogram, its counted modes' mixture over it (the
 *  normal part and the outlier part apart), and the outlier modes' means marked. */
export function densityChart(el: HTMLElement, durations: number[], modes: Mode[], label: string): uPlot {
  const values = durations.length > 0 ? durations : modes.map((m) => m.mean);
  let lo = Math.min(...values, ...modes.map((m) => m.mean - 3 * m.sd));
  let hi = Math.max(...values, ...modes.map((m) => m.mean + 3 * m.sd));
  if (!(hi > lo)) (lo -= 1), (hi += 1);
  const bins = Math.min(60, Math.max(10, Math.ceil(Math.sqrt(durations.length) * 2)));
  const w = (hi - lo) / bins;
  const xs: number[] = [];
  const hist: number[] = new Array<number>(bins).fill(0);
  for (let i = 0; i < bins; ++i) xs.push(lo + (i + 0.5) * w);
  for (const d of durations) hist[Math.min(bins - 1, Math.max(0, Math.floor((d - lo) / w)))] += 1 / (durations.length * w);
  const normalModes = modes.filter((m) => !m.outlier);
  const outlierModes = modes.filter((m) => m.outlier);
  // The mixture on a finer grid of its own, sampled at the bins' centres for uPlot's one x.
  const dens = xs.map((x) => normalModes.reduce((s, m) => s + normal(x, m), 0));
  const out = xs.map((x) => (outlierModes.length ? outlierModes.reduce((s, m) => s + normal(x, m), 0) : null));
  return mount(
    el,
    {
      height: 170,
      scales: { x: { time: false } },
      axes: [{ label: "duration (s)" }, { label: "density", size: 60 }],
      series: [
        { label: "s" },
        { label: `recent (${durations.length})`, stroke: "#7f8c8d", fill: "rgba(127,140,141,0.35)", paths: uPlot.paths.bars!({ size: [1, Infinity] }), points: { show: false } },
        { label: "modes", stroke: palette[0], width: 2, points: { show: false } },
        { label: "outlier modes", stroke: outlierColor, width: 2, points: { show: false }, show: outlierModes.length > 0 },
      ],
      plugins: [markers(outlierModes.map((m) => ({ x: m.mean, label: "outlier" })), outlierColor)],
      legend: { live: false },
    },
    [xs, hist, dens, out] as uPlot.AlignedData,
    label,
  );
}

export function barChart(el: HTMLElement, labels: string[], values: (number | null)[], yLabel: string, label: string): uPlot {
  const xs = labels.map((_, i) => i);
  return mount(
    el,
    {
      height: 220,
      // Bars start at 0: a bar's length is its value.
      scales: { x: { time: false, range: [-0.5, Math.max(0.5, labels.length - 0.5)] }, y: { range: (_u: uPlot, _min: number, max: number) => [0, max > 0 ? max * 1.1 : 1] } },
      axes: [{ values: (_u: uPlot, ticks: number[]) => ticks.map((t) => (Number.isInteger(t) ? (labels[t] ?? "") : "")), incrs: [1] }, { label: yLabel, size: 60 }],
      series: [{ label: "robot" }, { label: yLabel, stroke: palette[0], fill: "rgba(0,114,178,0.45)", paths: uPlot.paths.bars!({ size: [0.6, 80] }), points: { show: false } }],
      legend: { show: false },
    },
    [xs, values] as uPlot.AlignedData,
    label,
  );
}

export function note(text: string): HTMLElement {
  return h("p", { class: "muted" }, text);
}
