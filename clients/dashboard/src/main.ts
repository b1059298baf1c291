// The dashboard's entry: routes (#/, #/task/ROBOT/TASK, #/compare/TASK), the risk slider shared
// by the views, the token (kept for the browser tab only), and live updates from /v1/events.
import { A3pClient, ProblemError } from "../../ts/src/a3p";
import { renderCompare } from "./compare";
import { byId } from "./dom";
import { renderFleet } from "./fleet";
import { follow, type Change, type LiveState } from "./live";
import { fillCurve, loadTask, renderPolicy, renderTask, type TaskData } from "./task";

type Route = { view: "fleet" } | { view: "task"; robot: string; task: string } | { view: "compare"; task: string };

const TOKEN_KEY = "a3p.token";
let token = sessionStorage.getItem(TOKEN_KEY) ?? undefined;
let api = new A3pClient("", token);
let stopLive: (() => void) | undefined;
let current: TaskData | undefined;
let route: Route = { view: "fleet" };

const view = byId("view");
const message = byId("message");
const slider = byId<HTMLInputElement>("risk");
const sliderValue = byId<HTMLOutputElement>("risk-value");

function parseRoute(): Route {
  const parts = location.hash.replace(/^#\/?/, "").split("/").map(decodeURIComponent);
  if (parts[0] === "task" && parts[1] && parts[2]) return { view: "task", robot: parts[1], task: parts[2] };
  if (parts[0] === "compare" && parts[1]) return { view: "compare", task: parts[1] };
  return { view: "fleet" };
}

function risk(): number {
  return Number(slider.value);
}

function show(error: unknown): void {
  if (error instanceof ProblemError && error.status === 401) {
    message.textContent = "This daemon asks for a token: paste a reader token above (docs/ops.md, “Securing a3pd”).";
  } else if (error instanceof ProblemError) {
    message.textContent = `${error.status}: ${error.problem.detail}`;
  } else {
    message.textContent = `The daemon cannot be reached (${String(error)}); retrying with the live stream.`;
  }
  message.hidden = false;
}

let rendering: Promise<void> | undefined;
let again = false;

/** Draws the route's view; calls that come while one runs are folded into one more run. */
async function render(): Promise<void> {
  if (rendering) {
    again = true;
    return rendering;
  }
  rendering = (async () => {
    do {
      again = false;
      try {
        const r = route;
        if (r.view === "fleet") await renderFleet(api, view);
        else if (r.view === "compare") await renderCompare(api, view, r.task, risk());
        else {
          const d = await loadTask(api, r.robot, r.task, risk());
          const previous = current;
          current = d;
          // The curve of the table before stays until the new one comes (it changes slowly).
          if (previous?.curve && previous.table.robot === r.robot && previous.table.task === r.task) d.curve = previous.curve;
          renderTask(view, r.robot, r.task, d);
          void fillCurve(api, view, r.robot, r.task, d);
        }
        message.hidden = true;
        document.body.dataset.rendered = String(Date.now());
      } catch (e) {
        show(e);
      }
    } while (again);
  })();
  try {
    await rendering;
  } finally {
    rendering = undefined;
  }
}

async function riskMoved(): Promise<void> {
  sliderValue.value = slider.value;
  if (route.view === "task" && current && current.table.outcomes > 0) {
    try {
      const p = await api.policy(route.robot, route.task, { risk: risk() });
      if (Number(slider.value) === p.risk) (current.policy = p), renderPolicy(view, current.table, p);
    } catch (e) {
      show(e);
    }
  } else if (route.view === "compare") {
    await render();
  }
}

// Live updates: redraw when the view's data changed, at most one redraw in flight.
let pending: number | undefined;
function changed(c: Change): void {
  const r = route;
  const relevant = c.event === "reset" || r.view === "fleet" || (r.view === "task" && c.data.robot === r.robot && c.data.task === r.task) || (r.view === "compare" && c.data.task === r.task);
  if (!relevant || pending !== undefined) return;
  pending = window.setTimeout(() => {
    pending = undefined;
    void render();
  }, 150);
}

function connect(): void {
  stopLive?.();
  const live = byId("live");
  stopLive = follow("", token, changed, (s: LiveState) => {
    live.textContent = s === "live" ? "● live" : s === "connecting" ? "connecting…" : s === "refused" ? "needs a token" : "offline, retrying";
    live.dataset.state = s;
  });
}

byId<HTMLFormElement>("token-form").addEventListener("submit", (e) => {
  e.preventDefault();
  const input = byId<HTMLInputElement>("token");
  token = input.value.trim() || undefined;
  if (token) sessionStorage.setItem(TOKEN_KEY, token);
  else sessionStorage.removeItem(TOKEN_KEY);
  input.value = "";
  api = new A3pClient("", token);
  connect();
  void render();
});

let sliderTimer: number | undefined;
slider.addEventListener("input", () => {
  sliderValue.value = slider.value;
  window.clearTimeout(sliderTimer);
  sliderTimer = window.setTimeout(() => void riskMoved(), 120);
});

window.addEventListener("hashchange", () => {
  route = parseRoute();
  current = undefined;
  void render().then(() => byId("main").focus({ preventScroll: true }));
});

route = parseRoute();
sliderValue.value = slider.value;
connect();
void render();
