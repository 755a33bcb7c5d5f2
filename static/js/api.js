// REST client for the Clausal API: adds the saved bearer token, turns error bodies into Errors
// that carry the server's code and message, and tells listeners when the server starts or stops
// refusing the token (401).

const TOKEN_KEY = "clausal.token";
const refusalListeners = new Set();
let refused = false;

export function token() {
  return localStorage.getItem(TOKEN_KEY) || "";
}

/** Saves the token; the server has not refused this one yet. */
export function setToken(value) {
  if (value) localStorage.setItem(TOKEN_KEY, value);
  else localStorage.removeItem(TOKEN_KEY);
  setRefused(false);
}

/** Calls `listener(refused)` whenever the server starts refusing the token (401) or stops. */
export function onTokenRefusal(listener) {
  refusalListeners.add(listener);
}

/** Whether the server's last answer was 401: it needs a token, or another one. */
export const tokenRefused = () => refused;

function setRefused(value) {
  if (value === refused) return;
  refused = value;
  refusalListeners.forEach((l) => l(refused));
}

/** Notes whether an answer's status says the server refuses the token. */
const noteStatus = (status) => setRefused(status === 401);

/** An API error: HTTP status, machine-readable code, message, and the field it is about, if any. */
export class ApiError extends Error {
  constructor(status, code, message, field) {
    super(message);
    this.status = status;
    this.code = code;
    this.field = field;
  }
}

function authorization() {
  return token() ? { Authorization: `Bearer ${token()}` } : {};
}

/** Calls the API and returns the parsed JSON body (null for 204). */
export async function call(method, path, body) {
  const headers = authorization();
  if (body !== undefined) headers["Content-Type"] = "application/json";
  const response = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  noteStatus(response.status);
  if (response.status === 204) return null;
  const text = await response.text();
  let data;
  try {
    data = text ? JSON.parse(text) : null;
  } catch {
    data = undefined; // not the API's JSON, e.g. a proxy's HTML error page
  }
  if (!response.ok || data === undefined) {
    const error = data && data.error ? data.error : { code: `http_${response.status}`, message: httpMessage(response, text) };
    throw new ApiError(response.status, error.code, error.message, error.field);
  }
  return data;
}

/** GETs a resource that is not JSON (an SVG image) as text; errors as `call` reports them. */
export async function getText(path) {
  const response = await fetch(path, { headers: authorization() });
  noteStatus(response.status);
  const text = await response.text();
  if (!response.ok) {
    let error = null;
    try {
      error = JSON.parse(text).error;
    } catch {
      error = null;
    }
    throw new ApiError(response.status, error?.code ?? `http_${response.status}`, error?.message ?? httpMessage(response, text));
  }
  return text;
}

/** "HTTP 502 Bad Gateway: …" with the body's readable text (tags dropped, cut to 200 characters). */
function httpMessage(response, text) {
  const flat = text.replace(/<[^>]*>/g, " ").replace(/\s+/g, " ").trim();
  const head = `HTTP ${response.status} ${response.statusText}`.trim();
  return flat ? `${head}: ${flat.length > 200 ? `${flat.slice(0, 200)}…` : flat}` : head;
}

/** Every item of a paginated list. */
export async function all(path) {
  const items = [];
  let cursor = null;
  do {
    const sep = path.includes("?") ? "&" : "?";
    const page = await call("GET", `${path}${sep}limit=1000${cursor ? `&cursor=${cursor}` : ""}`);
    items.push(...page.items);
    cursor = page.next_cursor;
  } while (cursor);
  return items;
}
