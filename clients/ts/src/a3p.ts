// A small typed client of a3pd for browsers and Node (fetch), on the types openapi-typescript
// generates from the bundled description (src/api.d.ts, made by scripts/check-api.sh from
// /v1/openapi.json). The dashboard uses it; compiling it with tsc is the proof that the
// description is usable by code generators.
import type { components, paths } from "./api";

export type Schemas = components["schemas"];
type TaskPath<T extends string> = `/v1/robots/{robot}/tasks/{task}${T}`;
type Query<P extends keyof paths> = paths[P] extends { get: { parameters: { query?: infer Q } } } ? Q : never;

/** The daemon's refusal or failure, with its problem+json. */
export class ProblemError extends Error {
  constructor(readonly status: number, readonly problem: Schemas["Problem"]) {
    super(`${status} ${problem.code}: ${problem.detail}`);
  }
}

export class A3pClient {
  /** `base`: the daemon's URL ("" for the page's own origin); `token`: a bearer token. */
  constructor(private readonly base = "", private readonly token?: string) {}

  private async call<T>(method: string, path: string, query?: object, body?: unknown): Promise<T> {
    const params = new URLSearchParams();
    for (const [k, v] of Object.entries(query ?? {})) if (v !== undefined) params.set(k, String(v));
    const qs = params.toString(); // (URLSearchParams.size is missing in older browsers)
    const url = `${this.base}${path}${qs ? `?${qs}` : ""}`;
    const headers: Record<string, string> = { Accept: "application/json" };
    if (this.token) headers.Authorization = `Bearer ${this.token}`;
    if (body !== undefined) headers["Content-Type"] = "application/json";
    const r = await fetch(url, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
    if (!r.ok) throw new ProblemError(r.status, (await r.json()) as Schemas["Problem"]);
    return (r.status === 204 ? undefined : await r.json()) as T;
  }

  private task(robot: string, task: string, tail = ""): string {
    return `/v1/robots/${encodeURIComponent(robot)}/tasks/${encodeURIComponent(task)}${tail}`;
  }

  summary(query?: Query<"/v1/summary">): Promise<Schemas["Summary"]> {
    return this.call("GET", "/v1/summary", query);
  }
  robots(query?: Query<"/v1/robots">): Promise<Schemas["Robots"]> {
    return this.call("GET", "/v1/robots", query);
  }
  table(robot: string, task: string): Promise<Schemas["Table"]> {
    return this.call("GET", this.task(robot, task, "/table"));
  }
  history(robot: string, task: string, query?: Query<TaskPath<"/history">>): Promise<Schemas["History"]> {
    return this.call("GET", this.task(robot, task, "/history"), query);
  }
  fleet(task: string, query?: Query<"/v1/tasks/{task}/fleet">): Promise<Schemas["Fleet"]> {
    return this.call("GET", `/v1/tasks/${encodeURIComponent(task)}/fleet`, query);
  }
  /** The daemon's base URL and token, for a stream of GET /v1/events (see the dashboard). */
  get connection(): { base: string; token: string | undefined } {
    return { base: this.base, token: this.token };
  }
  decision(robot: string, task: string, query: Query<TaskPath<"/decision">>): Promise<Schemas["Decision"]> {
    return this.call("GET", this.task(robot, task, "/decision"), query);
  }
  policy(robot: string, task: string, query: Query<TaskPath<"/policy">>): Promise<Schemas["Policy"]> {
    return this.call("GET", this.task(robot, task, "/policy"), query);
  }
  riskCurve(robot: string, task: string, query?: Query<TaskPath<"/risk-curve">>): Promise<Schemas["RiskCurve"]> {
    return this.call("GET", this.task(robot, task, "/risk-curve"), query);
  }
  report(robot: string, task: string, outcomes: Schemas["Outcome"][]): Promise<Schemas["IngestResult"]> {
    return this.call("POST", this.task(robot, task, "/outcomes"), undefined, { outcomes });
  }
}

/** The figures of a decision, or null when it chose an approach nobody has tried. */
export function figuresOf(d: Schemas["Decision"]): Schemas["Figures"] | null {
  return d.untried === true ? null : d;
}
