/* The gradebook at once in the browser: typing in the filter or choosing a section hides
 * the rows that do not match, and a column header sorts by that column (again: the other
 * way), without a reload. Without this script the same happens on the server (the filter
 * form and the header links). An empty cell is lower than every score. */
(() => {
  const table = document.getElementById("gradebook");
  const form = document.getElementById("gradebook-filter");
  if (!table || !form) return;
  const body = table.tBodies[0];
  const count = document.getElementById("gradebook-count");
  const q = form.querySelector("#q");
  const section = form.querySelector("#section");
  const total = body.rows.length;

  function filter() {
    const text = q.value.trim().toLowerCase();
    let shown = 0;
    for (const row of body.rows) {
      const ok = row.dataset.text.includes(text) && (!section.value || row.dataset.section === section.value);
      row.hidden = !ok;
      shown += ok;
    }
    if (count) count.textContent = `${shown} of ${total} students shown.`;
  }
  q.addEventListener("input", filter);
  section.addEventListener("change", filter);

  const heads = [...table.tHead.rows[0].cells];
  heads.forEach((th, col) => {
    const link = th.querySelector("a.sort");
    if (!link) return;
    link.addEventListener("click", (event) => {
      event.preventDefault();
      const asc = th.getAttribute("aria-sort") !== "ascending";
      heads.forEach((h) => h.removeAttribute("aria-sort"));
      table.tHead.querySelectorAll("a.sort .arrow").forEach((a) => a.remove());
      th.setAttribute("aria-sort", asc ? "ascending" : "descending");
      link.insertAdjacentHTML("beforeend", ` <span class="arrow" aria-hidden="true">${asc ? "▲" : "▼"}</span>`);
      const value = (row) => row.cells[col].dataset.value;
      const rows = [...body.rows].sort((a, b) => {
        const x = value(a), y = value(b);
        const nx = parseFloat(x), ny = parseFloat(y);
        let d;
        if (x === "" || y === "") d = (y === "") - (x === "");
        else if (!isNaN(nx) && !isNaN(ny)) d = nx - ny;
        else d = x.localeCompare(y);
        return asc ? d : -d;
      });
      body.append(...rows);
    });
  });
})();
