/* The run page's hotspot table drives the embedded viser playback (iframe#playback).
 *
 * The viser client takes no playback time from its URL or from messages; its playback bar
 * has a time field whose change handler seeks (and pauses). The frame is same-origin, so a
 * hotspot sets that field as a person typing would (React listens to the input event).
 */
"use strict";

const TIME_FIELD = ".mantine-NumberInput-input";

function timeField(frame) {
  try {
    return frame.contentDocument && frame.contentDocument.querySelector(TIME_FIELD);
  } catch (e) {
    return null;
  }
}

function seek(frame, seconds, tries) {
  const field = timeField(frame);
  if (!field) {
    if (tries > 0) setTimeout(() => seek(frame, seconds, tries - 1), 200);
    return;
  }
  const win = frame.contentWindow;
  const setter = Object.getOwnPropertyDescriptor(win.HTMLInputElement.prototype, "value").set;
  setter.call(field, seconds.toFixed(2));
  field.dispatchEvent(new win.Event("input", { bubbles: true }));
  field.dispatchEvent(new win.Event("blur", { bubbles: true }));
  frame.dataset.seekedTo = seconds.toFixed(2);
}

document.addEventListener("click", (event) => {
  const row = event.target.closest("table.hotspots tr[data-t]");
  const frame = document.getElementById("playback");
  if (!row || !frame) return;
  document.querySelectorAll("table.hotspots tr.active").forEach((r) => r.classList.remove("active"));
  row.classList.add("active");
  frame.scrollIntoView({ behavior: "smooth", block: "center" });
  seek(frame, parseFloat(row.dataset.t), 150);
});
