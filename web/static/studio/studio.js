/* The formation studio: the form's parameters go to POST /api/v1/formations/preview as you
 * type (a quarter second after the last change; an older answer never replaces a newer one),
 * the answer is drawn by DroneScene, its problems listed and ringed; a bad parameter's
 * message appears next to it. Files go to POST /api/v1/formations/uploads first; "Save"
 * posts the previewed points to POST /api/v1/formations. */
import { DroneScene } from "./scene.js";
import { api, clearErrors, fieldError, message, rgb } from "./api.js";

const form = document.getElementById("generator");
const view = new DroneScene(document.getElementById("scene"));
const status = document.getElementById("preview-status");
const problemsBox = document.getElementById("problems");
const saveButton = document.getElementById("save-button");
const sizeLabels = JSON.parse(form.dataset.sizeLabels);
const limits = JSON.parse(form.dataset.limits);
const FIELDS = ["text", "upload", "drones", "spacing_m", "size_m", "center_m", "columns", "rows",
  "sides", "arms", "inner_ratio", "turns", "height_m", "threshold", "coloring"];
const ALIASES = { axis: "coloring", color: "coloring", start: "coloring", end: "coloring",
  mode: "coloring", file: "upload" };
let shown = null;          // the last good preview (what Save stores)
let asked = 0;             // the number of the latest preview request
let uploadOf = {};         // kind -> upload id of the file chosen for it

const kind = () => form.kind.value;
const coloring = () => form.querySelector("input[name=coloring]:checked").value;
const num = (name) => (form[name].value.trim() === "" ? null : Number(form[name].value));

function visibility() {
  document.querySelectorAll("[data-kinds]").forEach((el) => {
    el.hidden = !el.dataset.kinds.split(" ").includes(kind());
  });
  const source = form.querySelector("input[name=coloring][value=source]");
  if (source.closest("[data-kinds]").hidden && source.checked) form.querySelector("input[name=coloring][value=solid]").checked = true;
  document.querySelectorAll("[data-coloring]").forEach((el) => { el.hidden = el.dataset.coloring !== coloring(); });
  document.querySelector("label[for=size_m]").textContent = `${sizeLabels[kind()] || "Size"} (m)`;
  form.file.accept = { image: ".png,.jpg,.jpeg,.gif,.bmp,.webp", mesh: ".obj,.stl,.glb,.ply,.off", csv: ".csv,.txt" }[kind()] || "";
}

function params() {
  const k = kind();
  const p = { kind: k, spacing_m: num("spacing_m") };
  const visible = (name) => !form[name].closest(".field, fieldset").hidden;
  if (k !== "csv" || num("drones") !== null) p.drones = num("drones");
  if (k !== "csv") p.center_m = [num("cx") ?? 0, num("cy") ?? 0, num("cz") ?? 0];
  for (const name of ["size_m", "columns", "rows", "sides", "arms", "inner_ratio", "turns", "height_m", "threshold"]) {
    if (visible(name) && num(name) !== null) p[name] = num(name);
  }
  for (const name of ["plane", "fill", "mode"]) if (visible(name)) p[name] = form[name].value;
  if (k === "text") p.text = form.text.value;
  if (["image", "mesh", "csv"].includes(k)) p.upload = uploadOf[k] || "";
  const c = coloring();
  if (c === "solid") p.coloring = { mode: "solid", color: rgb(form.color.value) };
  else if (c === "gradient") p.coloring = { mode: "gradient", axis: form.g_axis.value, start: rgb(form.g_start.value), end: rgb(form.g_end.value) };
  else p.coloring = { mode: "source" };
  const name = form.ownerDocument.getElementById("save-name").value.trim();
  if (name) p.name = name;
  return p;
}

function say(html) { status.innerHTML = html; }

function listProblems(got) {
  if (got.ok) { problemsBox.hidden = true; problemsBox.textContent = ""; return; }
  problemsBox.hidden = false;
  problemsBox.innerHTML = "";
  const head = document.createElement("p");
  head.textContent = got.message;
  problemsBox.appendChild(head);
  if (got.problems.length) {
    const list = document.createElement("ul");
    got.problems.slice(0, 8).forEach((p) => {
      const li = document.createElement("li");
      li.textContent = `drone ${p.drone} is ${p.distance_m.toFixed(2)} m from drone ${p.nearest}`;
      list.appendChild(li);
    });
    if (got.problems.length > 8) {
      const li = document.createElement("li");
      li.textContent = `and ${got.problems.length - 8} more drones (ringed in red)`;
      list.appendChild(li);
    }
    problemsBox.appendChild(list);
  }
}

async function preview() {
  const mine = ++asked;
  clearErrors(form);
  const p = params();
  if (["image", "mesh", "csv"].includes(p.kind) && !p.upload) {
    say('<span class="muted">Choose a file to see it.</span>');
    saveButton.disabled = true;
    return;
  }
  say('<span class="working" aria-hidden="true"></span> <span>Working…</span>');
  const answer = await api("POST", "/formations/preview", p);
  if (mine !== asked) return;
  if (!answer.ok) {
    if (!fieldError(answer, FIELDS, ALIASES)) {
      problemsBox.hidden = false;
      problemsBox.textContent = message(answer);
    } else problemsBox.hidden = true;
    say(`<span class="badge fail">not made</span> <span>${escape(message(answer))}</span>`);
    saveButton.disabled = true;
    return;
  }
  const got = answer.body;
  view.show(got.points, got.colors, got.problems, false);
  listProblems(got);
  shown = got.ok ? got : null;
  saveButton.disabled = !got.ok;
  const spacing = got.min_spacing_m === null ? "" : `closest pair ${got.min_spacing_m.toFixed(2)} m`;
  say(got.ok
    ? `<span class="badge pass">keeps ${p.spacing_m} m</span> <span>${got.points.length} drones, ${spacing}</span>`
    : `<span class="badge fail">${got.problems.length} drones too close</span> <span>at most ${got.largest_n} fit at this size</span>`);
}

function escape(text) {
  const el = document.createElement("span");
  el.textContent = text;
  return el.innerHTML;
}

let timer = null;
function later() { clearTimeout(timer); timer = setTimeout(preview, 250); }

async function chooseFile() {
  const file = form.file.files[0];
  const box = document.getElementById("upload-status");
  clearErrors(form);
  if (!file) return;
  const k = kind();
  if (file.size > limits[k]) {
    const err = document.getElementById("err-upload");
    err.textContent = `${file.name} has ${(file.size / 1048576).toFixed(1)} MiB; at most ${limits[k] / 1048576} MiB`;
    err.hidden = false;
    return;
  }
  box.textContent = `Uploading ${file.name}…`;
  const data = new FormData();
  data.append("kind", k);
  data.append("file", file);
  const answer = await api("POST", "/formations/uploads", data);
  if (!answer.ok) {
    box.textContent = "";
    const err = document.getElementById("err-upload");
    err.textContent = message(answer);
    err.hidden = false;
    return;
  }
  uploadOf[k] = answer.body.id;
  box.textContent = `${answer.body.filename}: ${answer.body.description}`;
  if (k !== "mesh" && coloring() === "solid") form.querySelector("input[name=coloring][value=source]").checked = true;
  visibility();
  preview();
}

form.addEventListener("input", (event) => {
  if (event.target === form.file) return;
  visibility();
  later();
});
form.addEventListener("change", (event) => { if (event.target === form.file) chooseFile(); });
form.addEventListener("submit", (event) => event.preventDefault());
form.kind.addEventListener("change", () => {
  const box = document.getElementById("upload-status");
  box.textContent = uploadOf[kind()] ? "the file chosen before" : "";
  form.file.value = "";
});

document.getElementById("save").addEventListener("submit", async (event) => {
  event.preventDefault();
  const err = document.getElementById("err-save");
  err.hidden = true;
  if (!shown) return;
  const name = document.getElementById("save-name").value.trim();
  if (!name) { err.textContent = "give the formation a name"; err.hidden = false; return; }
  saveButton.disabled = true;
  const answer = await api("POST", "/formations", { name, points: shown.points, colors: shown.colors });
  if (!answer.ok) {
    err.textContent = message(answer);
    err.hidden = false;
    saveButton.disabled = false;
    return;
  }
  window.location.assign(`/studio?saved=${answer.body.id}#my-formations`);
});

document.addEventListener("click", async (event) => {
  const button = event.target.closest("button[data-view]");
  if (!button) return;
  const answer = await api("GET", `/formations/${button.dataset.view}`);
  if (!answer.ok) { say(escape(message(answer))); return; }
  const data = answer.body.data;
  view.show(data.points, data.colors, [], true);
  problemsBox.hidden = true;
  shown = null;
  saveButton.disabled = true;
  say(`<span class="badge">saved</span> <span>${escape(answer.body.name)}: ${data.points.length} drones</span>`);
  document.getElementById("view-title").scrollIntoView({ behavior: "smooth" });
});

visibility();
preview();
