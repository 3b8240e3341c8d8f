/* Calls of the JSON API from a page: the session cookie plus the page's CSRF token (the
 * session's, in <meta name="csrf-token">) in the X-CSRF-Token header. Every answer resolves
 * to {ok, status, body} (body: the JSON, or null); errors are {error: {code, message, detail}}. */
const TOKEN = document.querySelector('meta[name="csrf-token"]')?.content || "";

export async function api(method, path, body) {
  const init = { method, credentials: "same-origin", headers: { "X-CSRF-Token": TOKEN } };
  if (body instanceof FormData) init.body = body;
  else if (body !== undefined) {
    init.body = JSON.stringify(body);
    init.headers["Content-Type"] = "application/json";
  }
  let answer;
  try {
    answer = await fetch(`/api/v1${path}`, init);
  } catch (err) {
    return { ok: false, status: 0, body: { error: { message: "the server cannot be reached; check your connection" } } };
  }
  const text = await answer.text();
  let parsed = null;
  try { parsed = text ? JSON.parse(text) : null; } catch (err) { parsed = null; }
  return { ok: answer.ok, status: answer.status, body: parsed };
}

/* The message of an error answer. */
export function message(answer) {
  return answer.body?.error?.message || `the server answered ${answer.status}`;
}

/* Show a 422's message next to its field: the element #err-<name> of the deepest known name
 * in the error's location; returns false when no field matched (show it elsewhere). */
export function fieldError(answer, known, aliases = {}) {
  const detail = answer.body?.error?.detail;
  if (!Array.isArray(detail) || !detail.length) return false;
  let placed = false;
  for (const item of detail) {
    const loc = (item.loc || []).map(String);
    const name = [...loc].reverse().map((p) => aliases[p] || p).find((p) => known.includes(p));
    const box = name && document.getElementById(`err-${name}`);
    if (!box) continue;
    box.textContent = String(item.msg || "").replace(/^Value error, /, "");
    box.hidden = false;
    const input = document.querySelector(`[aria-describedby~="err-${name}"]`);
    if (input) input.setAttribute("aria-invalid", "true");
    placed = true;
  }
  return placed;
}

export function clearErrors(root = document) {
  root.querySelectorAll(".field-error[id^=err-]").forEach((box) => { box.hidden = true; box.textContent = ""; });
  root.querySelectorAll("[aria-invalid=true]").forEach((el) => el.removeAttribute("aria-invalid"));
}

export const hex = ([r, g, b]) => "#" + [r, g, b].map((v) => v.toString(16).padStart(2, "0")).join("");
export const rgb = (value) => [1, 3, 5].map((i) => parseInt(value.slice(i, i + 2), 16));
