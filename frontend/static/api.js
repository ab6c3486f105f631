// Fetch helpers: bearer token from localStorage, one error shape {error: {code, message, fields}}.

const TOKEN_KEY = "dexlab.token";
export const token = () => localStorage.getItem(TOKEN_KEY) || "";
export const setToken = (t) => localStorage.setItem(TOKEN_KEY, t.trim());
export const clearToken = () => localStorage.removeItem(TOKEN_KEY);

export class ApiError extends Error {
  constructor(status, body) {
    super(body?.error?.message || `HTTP ${status}`);
    this.status = status;
    this.code = body?.error?.code;
    this.fields = body?.error?.fields || [];
  }
}

export async function api(path, { method = "GET", body, query } = {}) {
  const url = new URL("/api/v1" + path, location.origin);
  for (const [k, v] of Object.entries(query || {})) {
    if (v === undefined || v === null || v === "") continue;
    (Array.isArray(v) ? v : [v]).forEach((item) => url.searchParams.append(k, item));
  }
  const headers = { Authorization: `Bearer ${token()}` };
  if (body !== undefined) headers["Content-Type"] = "application/json";
  const response = await fetch(url, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  const data = response.headers.get("content-type")?.includes("json") ? await response.json() : null;
  if (!response.ok) {
    const err = new ApiError(response.status, data);
    if (response.status === 401) window.dispatchEvent(new CustomEvent("dexlab:unauthorized"));
    throw err;
  }
  return data;
}

export function streamUrl(path) {
  return `/api/v1${path}?token=${encodeURIComponent(token())}`;
}
