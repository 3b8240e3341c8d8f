/* The grading report's "Print or save as PDF" button (shown only with JavaScript; without
 * it the browser's own Print does the same, with staff/print.css). */
(() => {
  const button = document.getElementById("print-report");
  if (!button) return;
  button.hidden = false;
  button.addEventListener("click", () => window.print());
})();
