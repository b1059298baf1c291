// How numbers and times are shown. Every figure the page shows comes from an API answer; the
// exact value is kept in data-value so the browser test (tests/dashboard) can compare it.
import type { Schemas } from "../../ts/src/a3p";
import { h } from "./dom";

/** Seconds, 4 significant digits (151.9 s, 0.1834). */
export function num(x: number): string {
  if (!Number.isFinite(x)) return "–";
  if (x !== 0 && Math.abs(x) < 1e-3) return x.toExponential(2);
  return Number(x.toPrecision(4)).toString();
}

export function pct(p: number): string {
  return `${Number((p * 100).toPrecision(3))} %`;
}

/** A number in an element that keeps its exact value. */
export function figure(x: number, unit = "", testid?: string): HTMLElement {
  return h("span", { class: "num", "data-value": String(x), "data-testid": testid }, num(x) + unit);
}

/** A tail figure (VaR, CVaR), drawn lighter with the reason on hover when it is the model's tail
 * beyond what was seen (docs/learning.md, "What r = 0 means"). */
export function tailFigure(f: Schemas["Figures"], x: number, testid?: string): HTMLElement {
  const el = figure(x, " s", testid);
  if (f.extrapolated) {
    el.classList.add("extrapolated");
    el.dataset.extrapolated = "true";
    const seen = f.largest_observed !== undefined ? `the longest seen is ${num(f.largest_observed)} s` : "fewer durations than the tail needs";
    el.title = `extrapolated: the model's tail beyond what was seen (${seen}), not a measurement`;
  }
  return el;
}

export function count(x: number, testid?: string): HTMLElement {
  return h("span", { class: "num", "data-value": String(x), "data-testid": testid }, x.toLocaleString("en"));
}

/** "3 min ago", with the RFC 3339 time as the title. */
export function ago(at: string): HTMLElement {
  const s = Math.max(0, (Date.now() - Date.parse(at)) / 1000);
  const text = s < 60 ? `${Math.round(s)} s ago` : s < 3600 ? `${Math.round(s / 60)} min ago` : s < 86400 ? `${Math.round(s / 3600)} h ago` : `${Math.round(s / 86400)} d ago`;
  return h("time", { datetime: at, title: at }, text);
}
