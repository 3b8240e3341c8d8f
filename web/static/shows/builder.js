/* The show builder: edits the show's document (steps of saved formations with holds, a
 * method and LED keyframes; the planning settings), saves it through POST/PUT
 * /api/v1/shows, plans it (POST /api/v1/shows/{id}/plan) and polls the job every second until
 * it is done or failed; then shows the report's figures, the moves, the closest pairs, the
 * 3D playback of preview.json, the downloads, and the submission to an assignment that
 * accepts shows. */
import { DroneScene } from "../studio/scene.js";
import { api, clearErrors, fieldError, hex, message, rgb } from "../studio/api.js";

const boot = JSON.parse(document.getElementById("boot").textContent);
const form = document.getElementById("show");
const stepsBox = document.getElementById("steps");
const showError = document.getElementById("show-error");
const saveStatus = document.getElementById("save-status");
let showId = boot.show_id;
let scene = null;
let playing = null;

const el = (tag, attrs = {}, ...children) => {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "text") node.textContent = v;
    else if (v !== null && v !== undefined && v !== false) node.setAttribute(k, v === true ? "" : v);
  }
  node.append(...children);
  return node;
};
const options = (select, values, chosen, labels = {}) => {
  values.forEach((v) => select.append(el("option", { value: v, selected: v === chosen, text: labels[v] ?? v })));
  return select;
};
let uid = 0;
const labelled = (text, control) => {
  const id = `f${++uid}`;
  control.id = id;
  return el("div", { class: "field" }, el("label", { for: id, text }), control);
};

function keyRow(key = {}) {
  const own = key.color === null || key.color === undefined;
  const tr = el("tr", { class: "key" });
  const t = el("input", { type: "number", min: 0, step: 0.5, value: key.t_s ?? 0, "aria-label": "seconds after the formation is reached", "data-k": "t_s" });
  const ownBox = el("input", { type: "checkbox", checked: own, "data-k": "own", "aria-label": "the formation's own colours" });
  const color = el("input", { type: "color", value: own ? "#ffffff" : hex(key.color), disabled: own, "aria-label": "colour", "data-k": "color" });
  ownBox.addEventListener("change", () => { color.disabled = ownBox.checked; });
  const effect = options(el("select", { "aria-label": "effect", "data-k": "effect" }), boot.effects, key.effect || "solid");
  const g = key.group || null;
  const axis = options(el("select", { "aria-label": "group: the slice along", "data-k": "axis" }), ["all", "x", "y", "z"], g ? g.axis : "all",
    { all: "all drones", x: "slice west→east", y: "slice south→north", z: "slice bottom→top" });
  const parts = el("input", { type: "number", min: 2, max: 8, step: 1, value: g ? g.parts : 2, "aria-label": "number of slices", "data-k": "parts" });
  const part = el("input", { type: "number", min: 1, max: 8, step: 1, value: g ? g.part + 1 : 1, "aria-label": "which slice (1 is west, south or bottom)", "data-k": "part" });
  const sync = () => { parts.disabled = part.disabled = axis.value === "all"; };
  axis.addEventListener("change", sync);
  sync();
  const remove = el("button", { type: "button", class: "link danger", text: "Remove" });
  remove.addEventListener("click", () => tr.remove());
  tr.append(el("td", {}, t), el("td", {}, el("label", { class: "small" }, ownBox, " own"), color), el("td", {}, effect),
    el("td", {}, axis), el("td", {}, parts), el("td", {}, part), el("td", {}, remove));
  return tr;
}

function stepItem(step = {}) {
  const li = el("li", { class: "step" });
  const formation = options(el("select", { "data-k": "formation_id" }), boot.formations.map((f) => String(f.id)),
    String(step.formation_id ?? boot.formations[0].id),
    Object.fromEntries(boot.formations.map((f) => [String(f.id), `${f.name} (${f.n_points} drones)`])));
  const hold = el("input", { type: "number", min: 0, max: 600, step: 0.5, value: step.hold_s ?? 2, "data-k": "hold_s" });
  const method = options(el("select", { "data-k": "method" }), ["", ...boot.methods], step.method ?? "", { "": "the show's" });
  const up = el("button", { type: "button", "aria-label": "move up", text: "↑" });
  const down = el("button", { type: "button", "aria-label": "move down", text: "↓" });
  const remove = el("button", { type: "button", class: "link danger", text: "Remove" });
  up.addEventListener("click", () => li.previousElementSibling && li.parentNode.insertBefore(li, li.previousElementSibling));
  down.addEventListener("click", () => li.nextElementSibling && li.parentNode.insertBefore(li.nextElementSibling, li));
  remove.addEventListener("click", () => { if (stepsBox.children.length > 1) li.remove(); });
  const body = el("tbody");
  (step.leds || []).forEach((k) => body.append(keyRow(k)));
  const addKey = el("button", { type: "button", text: "Add an LED keyframe" });
  addKey.addEventListener("click", () => body.append(keyRow({ t_s: 0 })));
  const table = el("table", {}, el("thead", {}, el("tr", {},
    ...["At (s)", "Colour", "Effect", "Group", "Slices", "Slice", ""].map((h) => el("th", { scope: "col", text: h })))), body);
  li.append(
    el("div", { class: "step-head" }, el("h3", { class: "step-no" }),
      labelled("Formation", formation), labelled("Hold (s)", hold), labelled("Method", method),
      el("div", { class: "move" }, up, down, remove)),
    el("div", { class: "keys" }, el("div", { class: "table-wrap" }, table), addKey));
  return li;
}

function number(value) { return value.trim() === "" ? null : Number(value); }

function documentOf() {
  const steps = [...stepsBox.children].map((li) => {
    const get = (k) => li.querySelector(`.step-head [data-k=${k}]`).value;
    const step = { formation_id: Number(get("formation_id")), hold_s: Number(get("hold_s")) };
    if (get("method")) step.method = get("method");
    step.leds = [...li.querySelectorAll("tr.key")].map((tr) => {
      const v = (k) => tr.querySelector(`[data-k=${k}]`);
      const key = { t_s: Number(v("t_s").value), effect: v("effect").value,
        color: v("own").checked ? null : rgb(v("color").value) };
      if (v("axis").value !== "all") key.group = { axis: v("axis").value, parts: Number(v("parts").value), part: Number(v("part").value) - 1 };
      return key;
    });
    return step;
  });
  const settings = {};
  for (const k of ["keep_m", "seed", "generations", "population", "cell_m"]) {
    const value = number(form[k].value);
    if (value !== null) settings[k] = value;
  }
  for (const k of ["assignment", "extra"]) if (form[k].value) settings[k] = form[k].value;
  return { name: form.name.value, steps, method: form.method.value, landing_method: form.landing_method.value, settings };
}

function describe(loc) {
  const parts = loc.filter((p) => p !== "body");
  const out = [];
  for (let i = 0; i < parts.length; i++) {
    if (parts[i] === "steps" && typeof parts[i + 1] === "number") { out.push(`formation ${parts[i + 1] + 1}`); i++; }
    else if (parts[i] === "leds" && typeof parts[i + 1] === "number") { out.push(`keyframe ${parts[i + 1] + 1}`); i++; }
    else out.push(String(parts[i]));
  }
  return out.join(", ");
}

function showProblem(answer) {
  if (fieldError(answer, ["name", "keep_m", "seed", "generations", "population", "cell_m"])) return;
  const detail = answer.body?.error?.detail;
  showError.hidden = false;
  showError.textContent = Array.isArray(detail) && detail.length
    ? detail.map((d) => `${describe(d.loc || [])}: ${String(d.msg).replace(/^Value error, /, "")}`).join("; ")
    : message(answer);
}

async function save() {
  clearErrors(form);
  showError.hidden = true;
  saveStatus.textContent = "Saving…";
  const doc = documentOf();
  const answer = showId ? await api("PUT", `/shows/${showId}`, doc) : await api("POST", "/shows", doc);
  if (!answer.ok) { saveStatus.textContent = ""; showProblem(answer); return false; }
  if (!showId) {
    showId = answer.body.id;
    history.replaceState(null, "", `/shows/${showId}`);
  }
  document.getElementById("show-title").textContent = answer.body.name;
  document.title = `${answer.body.name} · Showlab`;
  saveStatus.textContent = "Saved.";
  return true;
}

const planBox = document.getElementById("plan");
const planStatus = document.getElementById("plan-status");

async function plan() {
  if (!(await save())) return;
  const answer = await api("POST", `/shows/${showId}/plan`);
  if (!answer.ok) { showProblem(answer); return; }
  follow(answer.body);
}

function follow(job) {
  planBox.hidden = false;
  document.getElementById("plan-error").hidden = true;
  if (job.status === "queued" || job.status === "running") {
    document.getElementById("plan-result").hidden = true;
    planStatus.innerHTML = "";
    planStatus.append(el("span", { class: "working", "aria-hidden": "true" }),
      el("span", { class: `badge status-${job.status}`, text: job.status }),
      el("span", { text: "Planning on the server; this page updates by itself." }));
    setTimeout(async () => {
      const answer = await api("GET", `/shows/${showId}/plan`);
      if (answer.ok) follow(answer.body); else follow(job);
    }, 1000);
    return;
  }
  planStatus.innerHTML = "";
  if (job.status === "failed") {
    planStatus.append(el("span", { class: "badge status-failed", text: "failed" }), el("span", { text: "The show could not be planned." }));
    const box = document.getElementById("plan-error");
    box.textContent = job.error;
    box.hidden = false;
    document.getElementById("plan-result").hidden = true;
    return;
  }
  const r = job.report;
  const safe = r.p_coll_ok && r.collisions === 0;
  planStatus.append(el("span", { class: `badge ${safe ? "pass" : "fail"}`, text: safe ? "safe" : "unsafe" }),
    el("span", { text: `${job.n_drones} drones, ${job.duration_s.toFixed(1)} s from takeoff to touchdown` }));
  result(job);
}

function figure(label, value, ok = null) {
  return el("div", { class: `figure${ok === null ? "" : ok ? " ok" : " bad"}` }, el("dt", { text: label }), el("dd", { text: value }));
}

async function result(job) {
  const r = job.report;
  const box = document.getElementById("plan-result");
  box.hidden = false;
  const figures = document.getElementById("figures");
  figures.replaceChildren(
    figure("max P_coll", `${r.max_p_coll === 0 ? "0" : r.max_p_coll.toExponential(1)} (ε ${r.params.epsilon})`, r.p_coll_ok),
    figure("min separation", r.min_separation_m === null ? "—" : `${r.min_separation_m.toFixed(2)} m`, r.min_separation_m === null ? null : r.min_separation_m >= r.params.d_safe_m),
    figure("collisions", String(r.collisions), r.collisions === 0),
    figure("mission time", `${r.mission_time_s.toFixed(1)} s`),
    figure("makespan (longest path)", `${r.makespan_m.toFixed(1)} m`),
    figure("within the limits", r.speed_within_limits && r.accel_within_limits ? "yes" : "no", r.speed_within_limits && r.accel_within_limits));
  const rows = document.querySelector("#transitions tbody");
  rows.replaceChildren(...job.transitions.map((t) => el("tr", {}, el("td", { text: t.to }), el("td", { text: t.method }),
    el("td", { class: "num", text: t.duration_s.toFixed(1) }), el("td", { class: "small", text: t.chosen_because || "" }))));
  const hot = document.getElementById("hotspots");
  if (r.hotspots.length) {
    const tbody = el("tbody");
    r.hotspots.slice(0, 10).forEach((h) => {
      const tr = el("tr", { tabindex: 0, title: "show this moment" }, el("td", { text: `${h.pair[0]} – ${h.pair[1]}` }),
        el("td", { class: "num", text: `${h.t_s.toFixed(1)} s` }), el("td", { class: "num", text: `${h.distance_m.toFixed(2)} m` }),
        el("td", { class: "num", text: h.p_coll === 0 ? "0" : h.p_coll.toExponential(1) }),
        el("td", {}, el("span", { class: `badge sev-${h.severity}`, text: h.severity.replaceAll("_", " ") })));
      const jump = () => {
        tbody.querySelectorAll("tr.active").forEach((row) => row.classList.remove("active"));
        tr.classList.add("active");
        seek(h.t_s, h.pair);
      };
      tr.addEventListener("click", jump);
      tr.addEventListener("keydown", (e) => { if (e.key === "Enter") jump(); });
      tbody.append(tr);
    });
    hot.replaceChildren(el("p", { class: "muted", text: `${r.hotspots_total} pairs came closer than the warning distance; choose one to see that moment.` }),
      el("div", { class: "table-wrap" }, el("table", { class: "hotspots" }, el("thead", {}, el("tr", {},
        ...["Pair", "Time:num", "Distance:num", "P_coll:num", "Severity"].map((h) => {
          const [text, kind] = h.split(":");
          return el("th", { scope: "col", class: kind || null, text });
        }))), tbody)));
  } else hot.replaceChildren(el("p", { class: "muted", text: "No pair came closer than the warning distance." }));
  const names = { "show.py": "show.py — the script that flies it (showlab run show.py)", "plan.json": "plan.json — the plan",
    "skybrush.zip": "skybrush.zip — Skybrush CSV per drone", "report.json": "report.json — the full report",
    "recording.npz": "recording.npz — showlab view plays it" };
  document.getElementById("downloads").replaceChildren(...Object.entries(names).map(([name, text]) =>
    el("li", {}, el("a", { href: `/api/v1/shows/${showId}/files/${name}`, download: true, text }))));
  submitBox(job);
  const answer = await api("GET", `/shows/${showId}/files/preview.json`);
  if (answer.ok) play(answer.body);
}

function submitBox(job) {
  const box = document.getElementById("submit-box");
  const fits = boot.assignments.filter((a) => a.drones === job.n_drones);
  if (!boot.assignments.length) { box.replaceChildren(el("p", { class: "muted", text: "None of your assignments takes shows; its instructor decides (accepts: show)." })); return; }
  if (!fits.length) { box.replaceChildren(el("p", { class: "muted", text: `Your assignments that take shows fly ${boot.assignments.map((a) => a.drones).join(" or ")} drones; this show has ${job.n_drones}.` })); return; }
  const select = options(el("select", { id: "submit-to" }), fits.map((a) => String(a.id)), String(fits[0].id),
    Object.fromEntries(fits.map((a) => [String(a.id), `${a.title} (${a.course})`])));
  const button = el("button", { type: "submit", class: "primary", text: "Submit this show" });
  const said = el("p", { role: "status" });
  const f = el("form", { class: "save-row" }, el("label", { for: "submit-to", class: "visually-hidden", text: "Assignment" }), select, button);
  f.addEventListener("submit", async (e) => {
    e.preventDefault();
    const answer = await api("POST", `/shows/${showId}/submit`, { assignment_id: Number(select.value) });
    said.replaceChildren();
    if (!answer.ok) { said.className = "field-error"; said.textContent = message(answer); return; }
    said.className = "";
    said.append(`Submitted as version ${answer.body.version}: `, el("a", { href: `/assignments/${select.value}#history`, text: "follow its grading" }));
  });
  box.replaceChildren(f, said);
}

function play(preview) {
  const n = preview.n_drones;
  const t = preview.t;
  const pos = Float32Array.from(preview.pos);
  const led = Uint8Array.from(preview.led);
  const slider = document.getElementById("time");
  const clock = document.getElementById("clock");
  const button = document.getElementById("play");
  if (!scene) scene = new DroneScene(document.getElementById("scene"));
  slider.max = t[t.length - 1];
  const frame = new Float32Array(n * 3);
  let pair = null;           // the hotspot chosen, marked until the playback moves on
  const draw = (time) => {
    const k = Math.max(0, Math.min(t.length - 2, t.findIndex((x) => x > time) - 1));
    const u = Math.max(0, Math.min(1, (time - t[k]) / (t[k + 1] - t[k])));
    for (let i = 0; i < n * 3; i++) frame[i] = pos[k * n * 3 + i] * (1 - u) + pos[(k + 1) * n * 3 + i] * u;
    const near = u < 0.5 ? k : k + 1;
    scene.frameAt(frame, led.subarray(near * n * 3, (near + 1) * n * 3), pair);
    clock.value = `${time.toFixed(1)} / ${t[t.length - 1].toFixed(0)} s`;
    slider.value = time;
  };
  const formed = preview.formation_times_s.length ? preview.formation_times_s[0] + 0.5 : 0;
  draw(formed);
  const k = t.findIndex((x) => x >= formed);
  scene.frameOn(pos.subarray(k * n * 3, (k + 1) * n * 3));
  seek = (time, chosen) => {
    stop();
    pair = chosen;
    draw(time);
    document.getElementById("scene").scrollIntoView({ behavior: "smooth", block: "center" });
  };
  const stop = () => { if (playing) cancelAnimationFrame(playing); playing = null; button.textContent = "▶"; button.setAttribute("aria-label", "Play"); };
  button.onclick = () => {
    if (playing) { stop(); return; }
    pair = null;
    button.textContent = "❚❚";
    button.setAttribute("aria-label", "Pause");
    let last = performance.now();
    let now = Number(slider.value) >= t[t.length - 1] ? 0 : Number(slider.value);
    const tick = (ms) => {
      now += (ms - last) / 1000;
      last = ms;
      if (now >= t[t.length - 1]) { draw(t[t.length - 1]); stop(); return; }
      draw(now);
      playing = requestAnimationFrame(tick);
    };
    playing = requestAnimationFrame(tick);
  };
  slider.oninput = () => { stop(); pair = null; draw(Number(slider.value)); };
}
let seek = () => {};

options(form.method, boot.methods, boot.spec?.method || "auto");
options(form.landing_method, boot.methods, boot.spec?.landing_method || "auto");
const s = boot.spec?.settings || {};
for (const k of ["keep_m", "seed", "generations", "population", "cell_m", "assignment", "extra"]) if (s[k] !== undefined && s[k] !== null) form[k].value = s[k];
const initial = boot.spec?.steps || boot.formations.slice(0, 2).reverse().map((f) => ({ formation_id: f.id, hold_s: 3 }));
initial.forEach((step) => stepsBox.append(stepItem(step)));
document.getElementById("add-step").addEventListener("click", () => stepsBox.append(stepItem({})));
document.getElementById("save-button").addEventListener("click", save);
form.addEventListener("submit", (e) => { e.preventDefault(); plan(); });
if (showId) api("GET", `/shows/${showId}/plan`).then((answer) => { if (answer.ok) follow(answer.body); });
