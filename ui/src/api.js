// The API client: the key from sessionStorage on every call; errors carry the RFC 9457 detail.
const KEY = "disasm.apiKey";

export class ApiError extends Error {
  constructor(status, detail, problem) {
    super(detail);
    this.status = status;
    this.problem = problem;
  }
}

export const session = {
  get key() {
    return sessionStorage.getItem(KEY);
  },
  set key(value) {
    if (value) sessionStorage.setItem(KEY, value);
    else sessionStorage.removeItem(KEY);
  },
};

async function problemOf(r) {
  let detail = `${r.status} ${r.statusText}`;
  let problem = null;
  try {
    problem = await r.json();
    if (problem && problem.detail) detail = problem.detail;
    else if (problem && problem.title) detail = problem.title;
    // the items name the field / part / file: shown when the detail does not say it already
    const items = (problem && Array.isArray(problem.errors) ? problem.errors : [])
      .map((e) => [e.field || e.part || e.file, e.message].filter(Boolean).join(": "))
      .filter((text) => text && !detail.includes(text));
    if (items.length) detail += " " + items.slice(0, 4).join("; ");
  } catch {
    // not JSON: keep the status line
  }
  return new ApiError(r.status, detail, problem);
}

export async function api(path, { method = "GET", json, form, binary = false, signal } = {}) {
  const headers = { "X-API-Key": session.key || "" };
  let body;
  if (json !== undefined) {
    headers["Content-Type"] = "application/json";
    body = JSON.stringify(json);
  } else if (form) {
    body = form;
  }
  let r;
  try {
    r = await fetch(path, { method, headers, body, signal });
  } catch (err) {
    if (err.name === "AbortError") throw err;
    throw new ApiError(0, `The service could not be reached (${err.message}).`, null);
  }
  if (!r.ok) throw await problemOf(r);
  if (binary) return r.arrayBuffer();
  if (r.status === 204) return null;
  return r.json();
}
