// The JSON API under /v1, with the bearer token (asked once, kept for the browser session) and the
// server's errors as ApiError {status, field, message}.
const TOKEN_KEY = "cdpr-tune-token";

export class ApiError extends Error {
  constructor(status, field, message) {
    super(message);
    this.status = status;
    this.field = field;
  }
}

let asking = null;
function askToken() {
  if (asking) return asking;
  const dialog = document.getElementById("token-dialog");
  const input = document.getElementById("token-input");
  asking = new Promise((resolve) => {
    dialog.addEventListener("close", () => {
      sessionStorage.setItem(TOKEN_KEY, input.value.trim());
      asking = null;
      resolve();
    }, { once: true });
    input.value = "";
    dialog.showModal();
  });
  return asking;
}

function headers(extra = {}) {
  const h = { ...extra };
  const token = sessionStorage.getItem(TOKEN_KEY);
  if (token) h.Authorization = "Bearer " + token;
  return h;
}

/** fetch with the token; on 401 asks for it and tries again. Returns the Response (ok or not). */
export async function request(path, options = {}) {
  for (;;) {
    const r = await fetch(path, { ...options, headers: headers(options.headers) });
    if (r.status !== 401) return r;
    await askToken();
  }
}

/** JSON in, JSON out (or text for another Accept); throws ApiError on a non-2xx answer. */
export async function api(path, { method = "GET", body, accept, headers: extra = {} } = {}) {
  const h = { ...extra };
  if (body !== undefined) h["Content-Type"] = "application/json";
  if (accept) h.Accept = accept;
  const r = await request(path, { method, headers: h, body: body === undefined ? undefined : typeof body === "string" ? body : JSON.stringify(body) });
  const text = await r.text();
  if (!r.ok) {
    let e = null;
    try { e = JSON.parse(text).error; } catch { /* not JSON */ }
    throw new ApiError(r.status, e ? e.field : null, e ? e.message : text || r.statusText);
  }
  if (accept && accept !== "application/json") return text;
  return text ? JSON.parse(text) : null;
}

/**
 * Server-Sent Events of a job (GET /v1/jobs/{id}/events) read with fetch, so that the token goes in
 * a header (EventSource cannot send one). Resumes after `after` (Last-Event-ID); calls onEvent(name,
 * data, id) per event; returns when the stream ends or `signal` aborts.
 */
export async function streamEvents(id, after, onEvent, signal) {
  const r = await request(`/v1/jobs/${encodeURIComponent(id)}/events`, { headers: { "Last-Event-ID": String(after) }, signal });
  if (!r.ok || !r.body) throw new ApiError(r.status, null, "event stream: " + r.statusText);
  const reader = r.body.pipeThrough(new TextDecoderStream()).getReader();
  try {
    await readEvents(reader, onEvent);
  } finally {
    reader.cancel().catch(() => {});  // never hold one of the service's --max-streams slots
  }
}

// The service writes a keep-alive comment after ≤ 1 s of silence: a stream quiet for longer than
// this has died somewhere (a proxy holding a dead connection), and the caller reconnects.
const STREAM_SILENCE_MS = 5000;

async function readEvents(reader, onEvent) {
  let buffer = "";
  for (;;) {
    let timer;
    const silent = new Promise((_, reject) => { timer = setTimeout(() => reject(new ApiError(0, null, "event stream silent — reconnecting")), STREAM_SILENCE_MS); });
    const { value, done } = await Promise.race([reader.read(), silent]).finally(() => clearTimeout(timer));
    if (done) return;
    buffer += value;
    let end;
    while ((end = buffer.indexOf("\n\n")) >= 0) {
      const block = buffer.slice(0, end);
      buffer = buffer.slice(end + 2);
      let name = "message", data = "", eid = null;
      for (const line of block.split("\n")) {
        if (line.startsWith(":")) continue;  // keep-alive comment
        const colon = line.indexOf(":");
        const field = colon < 0 ? line : line.slice(0, colon);
        const v = colon < 0 ? "" : line.slice(colon + 1).replace(/^ /, "");
        if (field === "event") name = v;
        else if (field === "data") data += (data ? "\n" : "") + v;
        else if (field === "id") eid = v;
      }
      if (data) onEvent(name, JSON.parse(data), eid);
    }
  }
}
