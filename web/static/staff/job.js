/* The regrade job page follows its job without a reload: it asks for the progress fragment
 * every data-poll-ms until the job's status is "done". Without this script the page has a
 * Refresh link. */
(() => {
  const live = document.getElementById("job-live");
  if (!live) return;
  const every = Number(live.dataset.pollMs) || 1000;
  async function poll() {
    const current = live.querySelector("#job-progress");
    if (current && current.dataset.status === "done") return;
    try {
      const answer = await fetch(live.dataset.url, { headers: { Accept: "text/html" } });
      if (answer.ok) live.innerHTML = await answer.text();
    } catch (err) {
      /* a missed poll: try again next time */
    }
    setTimeout(poll, every);
  }
  setTimeout(poll, every);
})();
