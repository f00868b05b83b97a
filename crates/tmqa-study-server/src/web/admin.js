// The admin page: the token comes in the address's fragment (never sent to the server as
// part of a URL) and goes in a header; the page refreshes every 5 seconds.
"use strict";

const adminToken = location.hash.slice(1);

function fill(id, rows) {
  const body = document.querySelector("#" + id + " tbody");
  body.replaceChildren();
  for (const row of rows) {
    const tr = document.createElement("tr");
    for (const cell of row) tr.appendChild(Object.assign(document.createElement("td"), { textContent: cell ?? "" }));
    body.appendChild(tr);
  }
}

async function refresh() {
  const response = await fetch("/api/admin/progress", { headers: { "x-admin-token": adminToken } });
  if (!response.ok) {
    document.getElementById("admin-status").textContent = "Refused (" + response.status + "): open the admin address printed when the server started.";
    return;
  }
  const data = await response.json();
  const completed = data.playlists.reduce((sum, p) => sum + p.completed, 0);
  const target = data.playlists.reduce((sum, p) => sum + p.target, 0);
  document.getElementById("admin-status").textContent = completed + " of " + target + " completions; updated " + new Date().toLocaleTimeString();
  fill("admin-playlists", data.playlists.map((p) => [p.playlist, p.completed, p.in_progress, p.target]));
  fill("admin-rejections", data.rejections.map((r) => [r.reason, r.count]));
  fill("admin-completions", data.completions.map((c) => [c.participant, c.playlist, c.completion_code, c.time]));
  fill("admin-refusals", data.refusals.map((r) => [r.last, r.first, r.count, r.source, r.route, r.participant, r.reason]));
  document.getElementById("admin-rate-limited").textContent = data.rate_limited + " requests refused for going over the rate limits since the start; " +
    data.refusals_dropped + " refusals not kept because the log was full.";
}

async function act(action) {
  const participant = document.getElementById("admin-participant").value.trim();
  const response = await fetch("/api/admin/participant", {
    method: "POST",
    headers: { "x-admin-token": adminToken, "content-type": "application/json" },
    body: JSON.stringify({ participant, action }),
  });
  const data = await response.json().catch(() => ({}));
  document.getElementById("admin-action-result").textContent = response.ok ? (action === "reset" ? "reset " : "released ") + participant : (data.error || String(response.status));
  refresh();
}
document.getElementById("admin-release").addEventListener("click", () => act("release"));
document.getElementById("admin-reset").addEventListener("click", () => act("reset"));

refresh();
setInterval(refresh, 5000);
