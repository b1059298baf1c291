// The live stream of GET /v1/events, read with fetch rather than EventSource so that it can
// carry the bearer token. Reconnects after 2 s with the last id seen (the daemon resumes from
// it, or sends "reset" when it cannot).
export interface Change {
  event: string;
  data: { robot?: string; task?: string; outcomes?: number; entries?: number; event?: { kind: string } };
}

// "refused": the daemon answered, and refused the token (401: none or unknown, 403: its role):
// not offline, and retrying changes nothing until the token does.
export type LiveState = "live" | "connecting" | "offline" | "refused";

export function follow(base: string, token: string | undefined, onChange: (c: Change) => void, onState: (s: LiveState) => void): () => void {
  let lastId: string | undefined;
  let stopped = false;
  let controller: AbortController | undefined;

  const dispatch = (frame: string): void => {
    let event = "message";
    const data: string[] = [];
    for (const line of frame.split("\n")) {
      if (line.startsWith(":")) continue;
      const colon = line.indexOf(":");
      const field = colon < 0 ? line : line.slice(0, colon);
      const value = colon < 0 ? "" : line.slice(colon + 1).replace(/^ /, "");
      if (field === "id") lastId = value;
      else if (field === "event") event = value;
      else if (field === "data") data.push(value);
    }
    if (data.length === 0) return;
    try {
      onChange({ event, data: JSON.parse(data.join("\n")) as Change["data"] });
    } catch {
      /* a frame that is not JSON is not ours */
    }
  };

  const run = async (): Promise<void> => {
    while (!stopped) {
      onState("connecting");
      controller = new AbortController();
      try {
        const headers: Record<string, string> = { Accept: "text/event-stream" };
        if (token) headers.Authorization = `Bearer ${token}`;
        if (lastId) headers["Last-Event-ID"] = lastId;
        const r = await fetch(`${base}/v1/events`, { headers, signal: controller.signal, cache: "no-store" });
        if (r.status === 401 || r.status === 403) {
          onState("refused");
          return;  // a new token reconnects (main.ts)
        }
        if (!r.ok || !r.body) throw new Error(`events: ${r.status}`);
        onState("live");
        const reader = r.body.pipeThrough(new TextDecoderStream()).getReader();
        let buffer = "";
        for (;;) {
          const { value, done } = await reader.read();
          if (done) break;
          buffer += value.replace(/\r\n?/g, "\n");
          let end: number;
          while ((end = buffer.indexOf("\n\n")) >= 0) {
            dispatch(buffer.slice(0, end));
            buffer = buffer.slice(end + 2);
          }
        }
      } catch {
        /* dropped, refused or aborted: wait and try again */
      }
      if (stopped) break;
      onState("offline");
      await new Promise((res) => setTimeout(res, 2000));
    }
  };
  void run();
  return () => {
    stopped = true;
    controller?.abort();
  };
}
