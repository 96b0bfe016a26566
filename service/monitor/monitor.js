// hdJade monitor: polls the JSON API (and listens to /api/events to refresh at once).
// The token, when the service needs one, is a cookie: the page opened once as /?token=…
// set it and redirected to / (so the token is in no history entry, log or referrer);
// fetch, EventSource and <img> send it with every request to this origin.
"use strict";

const params = new URLSearchParams(location.search);
const POLL_MS = 1000;
let selected = params.get("job") || null;
let refreshing = false, again = false;
const shownThumbs = new Map(); // job id → Set of frame indices with a thumbnail

async function api(path, options = {}) {
  const headers = Object.assign({ Accept: "application/json" }, options.headers || {});
  const response = await fetch(path, Object.assign({ credentials: "same-origin" }, options,
                                                   { headers }));
  if (!response.ok) {
    let detail = response.statusText;
    try { detail = (await response.json()).detail || detail; } catch (e) { /* not JSON */ }
    throw new Error(`${response.status}: ${detail}`);
  }
  return response.json();
}

function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") node.className = v;
    else if (k === "style") node.style.cssText = v;
    else if (k.startsWith("on")) node.addEventListener(k.slice(2), v);
    else node.setAttribute(k, v);
  }
  for (const c of children) node.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return node;
}

function progressBar(pct) {
  return el("span", {},
    el("span", { class: "bar" }, el("div", { style: `width:${pct}%` })), " ",
    el("span", { class: "pct" }, `${Math.round(pct)}%`));
}

const ACTIONS = { queued: ["pause", "cancel"], running: ["pause", "cancel"],
                  paused: ["resume", "cancel"], failed: ["retry"], canceled: ["retry"], done: [] };

function actionButtons(job) {
  return (ACTIONS[job.state] || []).map(verb => el("button", {
    "data-action": verb,
    onclick: async (ev) => {
      ev.stopPropagation();
      try { await api(`/api/jobs/${job.id}/${verb}`, { method: "POST" }); }
      catch (e) { setStatus(e.message, true); }
      refresh();
    } }, verb));
}

function renderJobs(jobs) {
  const body = document.querySelector("#jobs tbody");
  body.replaceChildren(...jobs.map(job => el("tr", {
      class: "job" + (job.id === selected ? " selected" : ""), "data-job": job.id,
      "data-state": job.state, "data-progress": job.progress,
      onclick: () => { selected = job.id; refresh(); } },
    el("td", {}, job.name, el("br"), el("small", { class: "muted" }, job.id)),
    el("td", {}, el("span", { class: `state ${job.state}` }, job.state)),
    el("td", { class: "progress" }, progressBar(job.progress)),
    el("td", {}, `${job.frames_done}/${job.frames_total}`),
    el("td", {}, job.priority),
    el("td", {}, ...actionButtons(job)))));
  document.getElementById("no-jobs").hidden = jobs.length > 0;
}

function renderDetail(job, log) {
  const section = document.getElementById("detail");
  section.hidden = false;
  section.dataset.job = job.id;
  document.getElementById("detail-name").textContent = job.name;
  const state = document.getElementById("detail-state");
  state.textContent = job.state;
  state.className = `state ${job.state}`;
  const error = document.getElementById("detail-error");
  error.hidden = !job.error;
  error.textContent = job.error || "";
  document.getElementById("frame-grid").replaceChildren(...job.frames.map(f => el("div", {
    class: `cell ${f.state}`, "data-frame": f.index,
    title: `t=${f.time_code ?? "default"} ${f.state}${f.wall_ms ? ` ${Math.round(f.wall_ms)} ms` : ""}` },
    f.index)));
  const thumbs = document.getElementById("thumbs");
  if (thumbs.dataset.job !== job.id) { thumbs.replaceChildren(); thumbs.dataset.job = job.id; }
  const seen = shownThumbs.get(job.id) || new Set();
  shownThumbs.set(job.id, seen);
  for (const f of job.frames) {
    if (f.state !== "done" || seen.has(f.index)) continue;
    seen.add(f.index);
    thumbs.append(el("figure", {}, el("img", {
      src: `/api/jobs/${job.id}/frames/${f.index}/thumbnail`, alt: `frame ${f.index}`,
      loading: "lazy" }), `t=${f.time_code ?? "default"}`));
  }
  document.getElementById("log").textContent = log.map(e =>
    `${new Date(e.ts * 1000).toLocaleTimeString()} [${e.level}] ${e.source}: ${e.message}`).join("\n");
}

function renderWorkers(workers) {
  document.querySelector("#workers tbody").replaceChildren(...workers.map(w => el("tr", {
      "data-worker": w.id, "data-state": w.state },
    el("td", {}, w.id), el("td", {}, el("span", { class: `state ${w.state}` }, w.state)),
    el("td", {}, w.chunk_id ?? "–"), el("td", {}, w.frames_rendered),
    el("td", {}, `${Math.max(0, Math.round(Date.now() / 1000 - w.last_seen))} s ago`))));
}

function setStatus(text, bad = false) {
  const status = document.getElementById("status");
  status.textContent = text;
  status.className = "status" + (bad ? " error" : "");
}

async function refresh() {
  if (refreshing) { again = true; return; }
  refreshing = true;
  try {
    const [jobs, workers] = await Promise.all([api("/api/jobs"), api("/api/workers")]);
    renderJobs(jobs);
    renderWorkers(workers);
    if (selected) {
      const [job, log] = await Promise.all([api(`/api/jobs/${selected}`),
                                            api(`/api/jobs/${selected}/log?tail=50`)]);
      renderDetail(job, log);
    }
    setStatus(`updated ${new Date().toLocaleTimeString()}`);
  } catch (e) {
    setStatus(e.message, true);
  } finally {
    refreshing = false;
    if (again) { again = false; refresh(); }
  }
}

function listen() {
  if (!window.EventSource) return;
  const source = new EventSource("/api/events");
  source.onmessage = refresh;
  for (const kind of ["submitted", "claimed", "frame", "done", "failed", "retry", "canceled",
                      "paused", "resumed", "retried", "priority"]) {
    source.addEventListener(kind, refresh);
  }
}

refresh();
setInterval(refresh, POLL_MS);
listen();
