/* Showlab pages: small progressive enhancements. Every page works without this file.
 * - [data-copy="#id"] buttons copy the text of that element.
 * - [data-poll] sections are fetched again every data-poll-ms and updated in place (the same
 *   live region), until the answer no longer asks to be polled (a run that finished).
 * - textarea[data-editor=python] becomes a CodeMirror 5 editor when CodeMirror is loaded.
 * - forms with data-max-bytes refuse a chosen file that is too large before uploading it
 *   (the server checks again).
 */
"use strict";

document.addEventListener("click", (event) => {
  const button = event.target.closest("button[data-copy]");
  if (!button) return;
  const source = document.querySelector(button.dataset.copy);
  if (!source || !navigator.clipboard) return;
  navigator.clipboard.writeText(source.textContent.trim()).then(() => {
    const label = button.textContent;
    button.textContent = "Copied";
    setTimeout(() => { button.textContent = label; }, 1500);
  });
});

function poll(section) {
  const url = section.dataset.poll;
  const every = parseInt(section.dataset.pollMs || "1000", 10);
  const tick = () => {
    fetch(url, { headers: { Accept: "text/html" }, credentials: "same-origin" })
      .then((answer) => (answer.ok ? answer.text() : Promise.reject(answer.status)))
      .then((html) => {
        const box = document.createElement("div");
        box.innerHTML = html;
        const fresh = box.querySelector("section[data-status]");
        if (!fresh) return;
        if (fresh.dataset.status !== section.dataset.status || !fresh.dataset.poll) {
          // Update in place: the section stays the same live region, so the change is read out.
          section.innerHTML = fresh.innerHTML;
          section.dataset.status = fresh.dataset.status;
          if (!fresh.dataset.poll) delete section.dataset.poll;
        }
        if (fresh.dataset.poll) setTimeout(tick, every);
      })
      .catch(() => setTimeout(tick, every * 3));
  };
  setTimeout(tick, every);
}

function editor(textarea) {
  if (typeof CodeMirror === "undefined") return;
  const next = textarea.form.querySelector("button[type=submit]");
  CodeMirror.fromTextArea(textarea, {
    mode: "python", lineNumbers: true, indentUnit: 4, viewportMargin: Infinity,
    inputStyle: "contenteditable", screenReaderLabel: "Paste your script (Escape leaves the editor)",
    extraKeys: { Esc: () => next && next.focus(), Tab: (cm) => cm.execCommand("indentMore") },
  });
}

function sizeCheck(form) {
  const limit = parseInt(form.dataset.maxBytes, 10);
  form.addEventListener("submit", (event) => {
    const input = form.querySelector("input[type=file]");
    const file = input && input.files && input.files[0];
    if (file && file.size > limit) {
      event.preventDefault();
      alert(`${file.name} has ${file.size} bytes; at most ${limit} are accepted.`);
    }
  });
}

document.addEventListener("DOMContentLoaded", () => {
  document.querySelectorAll("section[data-poll]").forEach(poll);
  document.querySelectorAll("textarea[data-editor=python]").forEach(editor);
  document.querySelectorAll("form[data-max-bytes]").forEach(sizeCheck);
});
