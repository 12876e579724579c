// The cdpr-tune dashboard: jobs, submit, a job (live convergence, gains, metrics, the tuned loop's
// time series), a comparison (box plots, table, CSV). Plain DOM, hash routes, the JSON API under /v1.
import { api, ApiError, request, streamEvents } from "./api.js";
import { bandPlot, boxPlot, linePlot, yScale } from "./plots.js";
import { frameView } from "./view3d.js";
import { candidatesCsv, download, exploreView, loadCandidates } from "./explore.js";
import realistic from "../../examples/realistic-lab-cdpr.json";  // bundled: the same file the CLI examples use

const view = document.getElementById("view");
let leave = () => {};  // the current view's clean-up (timers, streams)
let generation = 0;    // bumped by every route(): async work of an older view must not write into this one
const stale = (gen) => gen !== generation;

const esc = (s) => String(s).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" })[c]);
const num = (v, digits = 4) => (v === null || v === undefined || !Number.isFinite(v) ? "—" : v === 0 ? "0" : Math.abs(v) >= 1e4 || (Math.abs(v) < 1e-3 && v !== 0) ? v.toExponential(digits - 1) : v.toPrecision(digits));
const seconds = (s) => (!Number.isFinite(s) || s <= 0 ? "—" : s < 10 ? `${s.toFixed(1)} s` : s < 90 ? `${s.toFixed(0)} s` : s < 5400 ? `${(s / 60).toFixed(1)} min` : `${(s / 3600).toFixed(1)} h`);
const el = (html) => { const t = document.createElement("template"); t.innerHTML = html.trim(); return t.content.firstElementChild; };

function fraction(p) {
  if (!p) return 0;
  if (p.budget > 0) return Math.min(1, p.evaluations / p.budget);
  if (p.iterations > 0) return Math.min(1, p.iteration / p.iterations);
  return 0;
}

// A job request's fields around its job document: what /v1/simulate and /v1/workspace do not take.
const SERVICE_FIELDS = ["kind", "algorithms", "seeds", "concurrency", "name", "description"];

// What a job's cost is, with its unit (model.md §6: e = P_d − P in m, t in s).
const UNITS = { itae: "m·s²", iae: "m·s", ise: "m²·s", rmse: "m", mae: "m" };
function costLabel(doc) {
  if (doc && doc.problem && doc.problem.type && doc.problem.type !== "tuning")
    return doc.problem.type === "bbob" ? `f(x), bbob f${doc.problem.function ?? ""}` : `f(x), ${doc.problem.name || "function"}`;
  const metric = (doc && doc.cost && doc.cost.metric) || "itae";
  const many = doc && Array.isArray(doc.scenarios) && doc.scenarios.length > 1;
  const platform = doc && doc.plant && (doc.plant.platform || /^(cogiro|ipanema)/.test(doc.plant.preset || ""));
  return `${many ? ((doc.cost && doc.cost.aggregate) || "mean") + " " : ""}${metric.toUpperCase()}${platform ? " (+ weighted orientation)" : ""} [${UNITS[metric] || ""}]`;
}

// A job in one line: its algorithm(s), its frame or problem, its budget.
function jobName(j) {
  const d = j.document || j.summary || {}, o = d.optimizer || {};  // (a listing carries the document's summary)
  if (j.kind === "benchmark")
    return `bbob: ${(d.algorithms || ["da"]).join(", ")} · ${(d.functions || []).length || 24} functions · ${(d.dims || [2, 3, 5, 10, 20]).join(", ")}-D · ${d.budget_per_dim ?? 1000} × d`;
  const cables = d.plant && (d.plant.cables || (Array.isArray(d.plant.anchors) && d.plant.anchors.length));
  const what = d.problem && d.problem.type && d.problem.type !== "tuning" ? (d.problem.type === "bbob" ? `bbob f${d.problem.function}` : d.problem.name || "function")
    : (d.plant && d.plant.preset) || (cables ? `${cables} cables` : "paper frame");
  const algos = j.kind === "compare" ? `${(d.algorithms || []).length || "default"} algorithms × ${d.seeds || 10} seeds` : o.algorithm || "da";
  return `${algos} · ${what} · ${o.population ?? 100} × ${o.iterations ?? 250}`;
}

// The page's title and its heading focused after a route change (screen readers hear the new view).
function entered(title) {
  document.title = `${title} · cdpr-tune`;
  const h = view.querySelector("h1");
  if (h) { h.tabIndex = -1; h.focus({ preventScroll: true }); }
}

// Connection state: the header says whether the service answers; views say they are retrying.
let online = true;
function setOnline(up) {
  online = up;
  const s = document.getElementById("service-status");
  s.textContent = up ? "service up" : "service unreachable — retrying";
  s.className = up ? "muted" : "offline";
  s.dataset.state = up ? "up" : "down";
}
async function watchService() {
  try { await fetch("/healthz", { cache: "no-store" }).then((r) => { if (!r.ok) throw new Error(r.statusText); }); setOnline(true); } catch { setOnline(false); }
  setTimeout(watchService, online ? 5000 : 2000);
}
// A failed request as a user reads it: the service's own message; a network failure as a lost
// connection, "retrying" where the view does retry, else what to do; anything else as what it is.
const lost = (e, retrying = true) => (e instanceof ApiError ? e.message
  : e instanceof TypeError && /fetch|network/i.test(e.message) ? (retrying ? "connection lost — retrying" : "connection lost: the service did not answer; reload to try again")
  : String(e && e.message ? e.message : e));

function statusBadge(s) { return `<span class="status ${esc(s)}" data-status="${esc(s)}">${esc(s)}</span>`; }

// ---------- Jobs ----------
async function jobsView() {
  const filter = new URLSearchParams(location.hash.split("?")[1] || "").get("status") || "";
  view.innerHTML = `<h1>Jobs</h1>
    <div class="card toolbar"><label>Status<select id="status-filter">
      ${["", "queued", "running", "succeeded", "failed", "cancelled"].map((s) => `<option value="${s}" ${s === filter ? "selected" : ""}>${s || "all"}</option>`).join("")}
    </select></label>
    <label>Search<input id="search" type="search" placeholder="algorithm, frame, id"></label>
    <a class="button primary" href="#/submit">Submit a job</a>
    <button id="overlay" disabled>Overlay the curves of the selected jobs</button></div>
    <div class="scroll" tabindex="0"><table id="jobs"><thead><tr>${[["id", "Job"], ["name", "What"], ["status", "Status"], ["progress", "Progress"], ["best", "Best cost", "num"], ["eta", "ETA", "num"], ["created", "Created"]]
      .map(([k, label, cls]) => `<th class="${cls || ""}" data-key="${k}" aria-sort="${k === "created" ? "descending" : "none"}"><button class="sort" data-key="${k}">${label}</button></th>`).join("")}<th><span class="sr-only">Overlay</span></th><th><span class="sr-only">Actions</span></th></tr></thead><tbody></tbody></table></div>
    <p id="jobs-more" hidden><button id="more">Load older jobs</button></p>
    <p class="muted" id="jobs-empty" hidden>No jobs yet. <a href="#/submit">Submit the paper's job</a>.</p>
    <p class="muted" id="jobs-nomatch" hidden>No job matches this filter.</p>
    <div id="jobs-error" role="alert"></div>`;
  entered("Jobs");
  view.querySelector("#status-filter").addEventListener("change", (e) => { location.hash = e.target.value ? `#/?status=${e.target.value}` : "#/"; });
  const body = view.querySelector("#jobs tbody");
  let timer = null, stopped = false, pages = 1, next = null, jobs = [], sortKey = "created", ascending = false;
  const selected = new Set();  // jobs picked to overlay their curves
  const key = {
    id: (j) => j.id, name: (j) => `${j.name || "\uffff"} ${jobName(j)}`, status: (j) => j.status, progress: (j) => (j.status === "succeeded" ? 1 : fraction(j.progress)),
    best: (j) => (j.progress && Number.isFinite(j.progress.best_cost) ? j.progress.best_cost : Infinity), eta: (j) => (j.progress ? j.progress.eta_s : 0), created: (j) => j.created_at,
  };
  function render() {
    const q = view.querySelector("#search").value.trim().toLowerCase();
    const shown = jobs.filter((j) => !q || `${j.id} ${j.name || ""} ${j.description || ""} ${j.kind}: ${jobName(j)} ${j.status}`.toLowerCase().includes(q));
    const k = key[sortKey];
    shown.sort((a, b) => { const x = k(a), y = k(b); return (ascending ? 1 : -1) * (x < y ? -1 : x > y ? 1 : 0); });
    const html = shown.map((j) => {
      const p = j.progress;
      const active = j.status === "queued" || j.status === "running";
      return `<tr data-id="${esc(j.id)}"><td><a href="#/jobs/${esc(j.id)}"><code>${esc(j.id)}</code></a></td><td>${j.name ? `<strong>${esc(j.name)}</strong><br>` : ""}<span${j.description ? ` title="${esc(j.description)}"` : ""}>${esc(j.kind)}: ${esc(jobName(j))}</span></td><td>${statusBadge(j.status)}</td>
        <td><span class="bar" role="progressbar" aria-label="progress of ${esc(j.id)}" aria-valuemin="0" aria-valuemax="100" aria-valuenow="${(100 * key.progress(j)).toFixed(0)}"><span style="width:${(100 * key.progress(j)).toFixed(1)}%"></span></span></td>
        <td class="num">${num(p ? p.best_cost : null)}</td><td class="num">${active && p ? seconds(p.eta_s) : "—"}</td>
        <td class="muted">${esc((j.created_at || "").replace("T", " ").replace("Z", ""))}</td>
        <td><input type="checkbox" data-select="${esc(j.id)}" aria-label="select job ${esc(j.id)} to overlay its curve" ${selected.has(j.id) ? "checked" : ""}></td>
        <td>${active ? `<button data-cancel="${esc(j.id)}">Cancel</button>` : `<button data-delete="${esc(j.id)}">Delete</button>`}</td></tr>`;
    }).join("");
    // Rebuilt only when it changed: a poll must not take the focus or a click away.
    if (html !== shownHtml) { body.innerHTML = html; shownHtml = html; }
    view.querySelectorAll("#jobs th").forEach((th) => { if (th.dataset.key) th.setAttribute("aria-sort", th.dataset.key === sortKey ? (ascending ? "ascending" : "descending") : "none"); });
    view.querySelector("#jobs-empty").hidden = jobs.length > 0 || !!filter;
    view.querySelector("#jobs-nomatch").hidden = shown.length > 0 || (jobs.length === 0 && !filter);
    view.querySelector("#jobs-more").hidden = !next;
  }
  let calls = 0, shownHtml = "";
  async function refresh() {
    const call = ++calls;  // only the newest call renders and schedules the next (no parallel loops)
    clearTimeout(timer);
    try {
      // As many pages as were asked for (Load older jobs), each of 100, by the service's next links.
      let url = `/v1/jobs?page_size=100${filter ? "&status=" + filter : ""}`, got = [], left = pages;
      next = null;
      while (url && left-- > 0) {
        const list = await api(url);
        got = got.concat(list.jobs);
        url = list.next || null;
      }
      if (stopped || call !== calls) return;
      next = url;
      jobs = got;
      view.querySelector("#jobs-error").textContent = "";
      render();
    } catch (e) {
      if (stopped || call !== calls) return;
      view.querySelector("#jobs-error").innerHTML = `<div class="error">${esc(lost(e))}</div>`;
    }
    timer = setTimeout(refresh, 2000);
  }
  view.querySelector("#search").addEventListener("input", render);
  view.querySelector("#jobs thead").addEventListener("click", (e) => {
    const b = e.target.closest("button.sort");
    if (!b) return;
    ascending = b.dataset.key === sortKey ? !ascending : true;
    sortKey = b.dataset.key;
    render();
  });
  view.querySelector("#more").addEventListener("click", () => { ++pages; refresh(); });
  body.addEventListener("change", (e) => {
    const id = e.target.dataset.select;
    if (!id) return;
    if (e.target.checked) selected.add(id); else selected.delete(id);
    view.querySelector("#overlay").disabled = selected.size < 2;
  });
  view.querySelector("#overlay").addEventListener("click", () => { location.hash = `#/overlay?ids=${[...selected].map(encodeURIComponent).join(",")}`; });
  body.addEventListener("click", async (e) => {
    const c = e.target.dataset.cancel, d = e.target.dataset.delete;
    if (d && !confirm(`Delete job ${d} and everything stored with it? This cannot be undone.`)) return;
    if (c) await api(`/v1/jobs/${encodeURIComponent(c)}:cancel`, { method: "POST", body: {} }).catch((x) => alert(x.message));
    if (d) await api(`/v1/jobs/${encodeURIComponent(d)}`, { method: "DELETE" }).catch((x) => alert(x.message));
    if (c || d) refresh();
  });
  leave = () => { stopped = true; clearTimeout(timer); };
  refresh();
}

// ---------- The job-document reference ----------
// The specification's Markdown (served at /assets/job-document.md) as HTML: headings, paragraphs,
// lists, fenced code, inline code and bold; everything escaped first.
function markdown(text) {
  const inline = (t) => esc(t).replace(/`([^`]+)`/g, "<code>$1</code>").replace(/\*\*([^*]+)\*\*/g, "<strong>$1</strong>");
  const out = [];
  let para = [], list = null, code = null;
  const flush = () => {
    if (para.length) out.push(`<p>${inline(para.join(" "))}</p>`);
    para = [];
    if (list) out.push(`<ul>${list.map((i) => `<li>${inline(i)}</li>`).join("")}</ul>`);
    list = null;
  };
  for (const line of text.replace(/<!--[\s\S]*?-->\n?/g, "").split("\n")) {
    if (code !== null) {
      if (line.startsWith("```")) { out.push(`<pre tabindex="0"><code>${esc(code.join("\n"))}</code></pre>`); code = null; } else code.push(line);
      continue;
    }
    if (line.startsWith("```")) { flush(); code = []; continue; }
    const h = line.match(/^(#{1,4})\s+(.*)/);
    if (h) { flush(); const n = Math.min(4, h[1].length + 1); out.push(`<h${n}>${inline(h[2])}</h${n}>`); continue; }
    const li = line.match(/^\s*[-*]\s+(.*)/);
    if (li) { if (para.length) { out.push(`<p>${inline(para.join(" "))}</p>`); para = []; } (list ||= []).push(li[1]); continue; }
    if (!line.trim()) { flush(); continue; }
    if (list) list[list.length - 1] += " " + line.trim(); else para.push(line.trim());
  }
  flush();
  return out.join("\n");
}

async function referenceView(gen) {
  view.innerHTML = `<h1>The job document</h1><div class="card doc" id="reference"><p class="muted">Loading…</p></div>`;  // (web/src/docs/job-document.md)
  entered("The job document");
  const r = await request("/assets/job-document.md");
  const text = await r.text();
  if (stale(gen)) return;
  view.querySelector("#reference").innerHTML = `<p class="muted">The specification this service follows (the project's <code>shared/spec/job-document.md</code>, as copied into <code>web/src/docs/</code>). The fields this build adds —
    model.md §8's real-robot effects, §9's rigid platforms, <code>problem</code> types, <code>checks</code>, and the service's
    <code>kind</code>, <code>algorithms</code>, <code>seeds</code>, <code>name</code>, <code>description</code> — are in the README and in
    <a href="/openapi.json">the OpenAPI description</a>.</p>${markdown(text)}`;
}

// ---------- Curves of several jobs ----------
// Each job's best cost so far on one axis of evaluations: at every x, the best its curve had reached
// by then (nothing before its first point).
async function overlayView(gen) {
  const ids = (new URLSearchParams(location.hash.split("?")[1] || "").get("ids") || "").split(",").filter(Boolean);
  view.innerHTML = `<h1>Curves of ${ids.length} jobs</h1><div class="card"><div id="overlay-plot" class="plot"></div><p class="muted" id="overlay-about"></p></div>`;
  entered(`Curves of ${ids.length} jobs`);
  const jobs = await Promise.all(ids.map((id) => api(`/v1/jobs/${encodeURIComponent(id)}`)));
  const curves = await Promise.all(ids.map((id) => api(`/v1/jobs/${encodeURIComponent(id)}/convergence`)));
  if (stale(gen)) return;
  const xs = [...new Set(curves.flatMap((c) => c.points.map((p) => p.evaluations)))].sort((a, b) => a - b);
  const series = curves.map((c, i) => {
    let k = -1;
    const values = xs.map((x) => { while (k + 1 < c.points.length && c.points[k + 1].evaluations <= x) ++k; return k < 0 ? null : c.points[k].best_cost; });
    const j = jobs[i];
    return { label: `${j.name || j.id} (${jobName(j)})`, values };
  });
  const labels = [...new Set(jobs.map((j) => costLabel(j.document)))];
  linePlot(view.querySelector("#overlay-plot"), { title: "best cost so far", x: xs, xlabel: "evaluations", ylabel: labels.length === 1 ? labels[0] : "cost", log: true, series, height: 360 });
  view.querySelector("#overlay-about").textContent = labels.length === 1 ? "" : `These jobs minimise different costs (${labels.join("; ")}): compare their shapes, not their values.`;
  view.querySelector("#overlay-plot").dataset.jobs = String(ids.length);
}

// ---------- Submit ----------
const TWO = { name: "two", mass_scale: 1.1, disturbance: { type: "sinusoid" } };
const PRESETS = [
  { id: "scenario-one", label: "Paper: scenario one (no disturbance, exact mass)", doc: {} },
  { id: "scenario-two", label: "Paper: scenario two (sinusoidal disturbance, +10 % mass)", doc: { scenarios: [TWO] } },
  { id: "robust", label: "Robust ensemble (scenario one + two, mean ITAE)", doc: { scenarios: [{ name: "nominal" }, TWO] } },
  { id: "realistic", label: "Realistic lab CDPR (noise, quantisation, delay, motor lag, a tension floor; examples/)", doc: realistic },
];

// The registry's algorithms with their one-line descriptions (the service's OpenAPI document
// carries `cdpr-tune algorithms --details`).
let algorithmList = null;
async function algorithms() {
  if (!algorithmList) algorithmList = (await api("/openapi.json")).components.schemas.Algorithm["x-cdpr-algorithms"];
  return algorithmList;
}

// The rate of the newest finished optimize job (evaluations per second): the form's time estimate.
async function measuredRate() {
  try {
    const list = await api("/v1/jobs?status=succeeded&page_size=20");
    const j = list.jobs.find((x) => x.kind === "optimize" && x.progress && x.progress.elapsed_s > 0.5);
    return j ? { rate: j.progress.evaluations / j.progress.elapsed_s, from: j } : null;
  } catch { return null; }
}

function idempotencyKey(text, nonce) {
  let h = 0x811c9dc5;  // FNV-1a of the body: the same form, submitted twice, is the same job
  for (let i = 0; i < text.length; ++i) { h ^= text.charCodeAt(i); h = Math.imul(h, 0x01000193) >>> 0; }
  return `dashboard-${nonce}-${h.toString(16)}`;
}

async function submitView(gen) {
  const [algos, frames, rate] = await Promise.all([algorithms(), api("/v1/presets").catch(() => ({ presets: [] })), measuredRate()]);
  const names = algos.map((a) => a.name);
  const describe = (n) => { const a = algos.find((x) => x.name === n); return a ? `${a.description} (${a.library})` : ""; };
  const stopsEarly = (n) => (algos.find((x) => x.name === n) || {}).early_stop || "none";
  if (stale(gen)) return;
  const presets = [...PRESETS, ...frames.presets.filter((p) => p.name !== "paper-4").map((p) => ({
    id: "frame-" + p.name, label: `${p.plant.platform ? "Rigid platform" : "Frame"} ${p.name}: ${p.description}`,
    doc: { plant: { preset: p.name } } }))];
  const nonce = Math.random().toString(36).slice(2);
  view.innerHTML = `<h1>Submit a tuning job</h1>
    <div class="card">
      <label data-for="optimize compare">Start from<select id="preset">${presets.map((p) => `<option value="${p.id}">${esc(p.label)}</option>`).join("")}</select></label><br>
      <label>Name<input id="job-name-input" data-path="name" maxlength="120" placeholder="e.g. lab frame, new pulleys"></label>
      <label class="wide-field">Description<textarea id="job-description" data-path="description" maxlength="4000" rows="1" placeholder="what this job is for (kept with it)"></textarea></label><br>
      <label>Kind<select id="kind"><option value="optimize">optimize (one algorithm)</option><option value="compare">compare (algorithms × seeds)</option><option value="benchmark">benchmark (COCO's bbob suite)</option></select></label>
      <label data-for="optimize">Algorithm<select id="algorithm" data-path="optimizer.algorithm" aria-describedby="algorithm-about">${names.map((n) => `<option value="${n}">${n}</option>`).join("")}</select></label>
      <label data-for="optimize compare">Population<input id="population" data-path="optimizer.population" type="number" value="100" min="2"></label>
      <label data-for="optimize compare">Iterations<input id="iterations" data-path="optimizer.iterations" type="number" value="250" min="1"></label>
      <label data-for="optimize compare">Seed<input id="seed" data-path="optimizer.seed" type="number" value="1" min="0"></label>
      <label data-for="optimize" title="optimizer.early_stop: cut a candidate's rollouts once its ITAE, IAE or ISE so far proves it worse than the algorithm's bound (exact for random, de, sade, pso; approximate for da)">Early stop<input id="early-stop" data-path="optimizer.early_stop" type="checkbox"></label>
      <label data-for="benchmark" hidden>Dimensions<input id="bench-dims" data-path="dims" value="2,3,5"></label>
      <label data-for="benchmark" hidden>Instances<input id="bench-instances" data-path="instances" value="1-5"></label>
      <label data-for="benchmark" hidden>Budget per dimension<input id="bench-budget" data-path="budget_per_dim" type="number" value="100" min="1"></label>
      <label data-for="compare" hidden>Seeds<input id="seeds" data-path="seeds" type="number" value="10" min="1"></label>
      <p id="algorithm-about" class="muted" data-for="optimize"></p>
      <fieldset class="algos" data-for="compare benchmark" hidden data-path="algorithms"><legend>Algorithms to compare</legend>${names.filter((n) => n !== "nsga2").map((n) => `<label title="${esc(describe(n))}"><input type="checkbox" value="${n}" ${["da", "pso", "cmaes", "crs2"].includes(n) ? "checked" : ""}>${n}</label>`).join("")}</fieldset>
      <p id="budget" class="muted" aria-live="polite"></p>
    </div>
    <div class="card"><label for="document" class="block">The job document</label><p class="muted" id="document-about">The fields above write into it; edit anything else here. Every field: <a href="#/reference" target="_blank" rel="noopener">the job-document reference</a>.</p>
      <textarea id="document" class="json" spellcheck="false" aria-describedby="document-about"></textarea>
      <div id="submit-error" role="alert"></div>
      <button class="primary" id="submit">Submit</button> <span class="muted" id="submit-note"></span></div>`;
  const $ = (id) => view.querySelector("#" + id);
  const editor = $("document");
  // The preset starts the document; the fields write into the editor's document (keeping what was
  // typed there) as long as it is JSON.
  function compose(fresh) {
    const preset = presets.find((p) => p.id === $("preset").value);
    let doc = structuredClone(preset.doc);
    if (!fresh) { try { doc = JSON.parse(editor.value); } catch { return; } }
    const kind = $("kind").value;
    // A benchmark runs no job document: its own fields only ("1-5" and "2,3,5" as lists).
    const list = (text) => text.split(",").flatMap((p) => { const [a, b] = p.split("-").map(Number); return b >= a ? Array.from({ length: b - a + 1 }, (_, i) => a + i) : [a]; }).filter(Number.isFinite);
    if (kind === "benchmark") doc = { kind, suite: "bbob", algorithms: [...view.querySelectorAll(".algos input:checked")].map((c) => c.value),
      dims: list($("bench-dims").value), instances: list($("bench-instances").value), budget_per_dim: +$("bench-budget").value };
    for (const [field, input] of [["name", "job-name-input"], ["description", "job-description"]]) {
      const v = $(input).value.trim();
      if (v) doc[field] = v; else delete doc[field];
    }
    if (kind === "benchmark") { editor.value = JSON.stringify(doc, null, 2); estimate(doc); return; }
    doc.optimizer = { ...(doc.optimizer || {}), population: +$("population").value, iterations: +$("iterations").value, seed: +$("seed").value };
    if (kind === "optimize") {
      doc.optimizer.algorithm = $("algorithm").value;
      $("early-stop").disabled = stopsEarly($("algorithm").value) === "none";
      if ($("early-stop").checked && !$("early-stop").disabled) doc.optimizer.early_stop = true; else delete doc.optimizer.early_stop;
      for (const k of ["kind", "algorithms", "seeds"]) delete doc[k];
    } else {
      delete doc.optimizer.algorithm;
      delete doc.optimizer.early_stop;
      doc.kind = "compare";
      doc.algorithms = [...view.querySelectorAll(".algos input:checked")].map((c) => c.value);
      doc.seeds = +$("seeds").value;
    }
    editor.value = JSON.stringify(doc, null, 2);
    estimate(doc);
  }
  // The budget in evaluations (and rollouts), and a time at the rate of the newest finished job.
  function estimate(doc) {
    if (doc.kind === "benchmark") {
      const runs = (doc.algorithms || []).length * (doc.functions || []).length || (doc.algorithms || []).length * 24;
      const evals = runs * (doc.instances || []).length * (doc.dims || []).reduce((s, d) => s + d, 0) * (doc.budget_per_dim || 0);
      $("budget").textContent = `Budget: ${evals.toLocaleString("en-US")} evaluations of bbob functions (microseconds each: the algorithms' own work dominates).`;
      return;
    }
    const o = doc.optimizer || {}, P = o.population ?? 100, I = o.iterations ?? 250;
    const runs = doc.kind === "compare" ? (doc.algorithms || []).length * (doc.seeds || 10) : 1;
    const evals = Math.min(o.max_evaluations ?? Infinity, P * I) * runs, scen = Array.isArray(doc.scenarios) ? doc.scenarios.length : 1;
    const time = rate ? ` · ≈ ${seconds(evals / rate.rate)} at the rate of job ${rate.from.id} (${rate.rate.toFixed(0)} evaluations/s; a longer simulation or more cables is slower)` : "";
    $("budget").textContent = `Budget: ${evals.toLocaleString("en-US")} evaluations (${(evals * scen).toLocaleString("en-US")} rollouts)${time}.`;
    const stop = stopsEarly($("algorithm").value);
    $("algorithm-about").textContent = describe($("algorithm").value) + (stop === "none" ? " · no early stop" : ` · early stop: ${stop}`);
  }
  // A preset with its own budget fills the fields with it.
  $("preset").addEventListener("change", () => {
    const o = presets.find((p) => p.id === $("preset").value).doc.optimizer || {};
    $("population").value = o.population ?? 100;
    $("iterations").value = o.iterations ?? 250;
    $("seed").value = o.seed ?? 1;
  });
  view.querySelectorAll("select, input, #job-description").forEach((i) => i.addEventListener("change", () => {
    view.querySelectorAll("[data-for]").forEach((x) => { x.hidden = !x.dataset.for.split(" ").includes($("kind").value); });
    compose(i.id === "preset" || i.id === "kind");  // (another kind starts from its own fields)
  }));
  compose(true);
  entered("Submit a job");
  $("submit").addEventListener("click", async () => {
    const button = $("submit"), error = $("submit-error");
    view.querySelectorAll(".invalid").forEach((x) => x.classList.remove("invalid"));
    error.innerHTML = "";
    const text = editor.value;
    try { JSON.parse(text); } catch (e) {
      error.innerHTML = `<div class="error" data-error-field="">${esc("the document is not JSON: " + e.message)}</div>`;
      editor.classList.add("invalid");
      return;
    }
    button.disabled = true;
    try {
      const r = await api("/v1/jobs", { method: "POST", body: text, headers: { "Idempotency-Key": idempotencyKey(text, nonce) } });
      location.hash = `#/jobs/${r.id}`;
    } catch (e) {
      const field = e instanceof ApiError ? e.field || "" : "";
      error.innerHTML = `<div class="error" data-error-field="${esc(field)}">${esc(e.message)}</div>`;  // the message names the field
      highlight(field);
    } finally {
      button.disabled = false;
    }
  });
  // The field the server's 400 names: its form input, else its key in the editor.
  function highlight(field) {
    if (!field) return;
    const input = view.querySelector(`[data-path="${CSS.escape(field.replace(/\[\d+\]$/, ""))}"]`);
    if (input) input.classList.add("invalid");
    const key = field.split(".").pop().replace(/\[\d+\]$/, "");
    const at = editor.value.indexOf(`"${key}"`);
    editor.classList.add("invalid");
    editor.dataset.invalidField = field;
    if (at >= 0) { editor.focus(); editor.setSelectionRange(at, at + key.length + 2); }
  }
}

// ---------- A job ----------
function matrixTable(name, m) {
  if (!Array.isArray(m)) return `<tr><th>${esc(name)}</th><td>${num(m, 6)}</td></tr>`;
  return `<tr><th>${esc(name)}</th><td><table class="matrix">${m.map((row) => `<tr>${row.map((v) => `<td>${num(v, 6)}</td>`).join("")}</tr>`).join("")}</table></td></tr>`;
}

// model.md §6's metrics (and §9's orientation ones) as a reader wants them: name, unit, meaning.
const METRICS = {
  itae: ["ITAE", "m·s²", "∫ t ‖e‖ dt"], iae: ["IAE", "m·s", "∫ ‖e‖ dt"], rmse: ["RMSE", "m", "root mean square of ‖e‖"], mae: ["MAE", "m", "largest ‖e‖"],
  itae_orientation: ["ITAE θ", "rad·s²", "∫ t θ dt"], rmse_orientation: ["RMSE θ", "rad", "root mean square of θ"], mae_orientation: ["MAE θ", "rad", "largest θ"],
  min_tension: ["min T", "N", "the smallest applied cable tension"], max_tension: ["max T", "N", "the largest applied cable tension"],
  infeasible_fraction: ["infeasible", "share of steps", "steps whose command was outside the wrench-feasible set"],
  max_tension_rate: ["max |dT/dt|", "N/s", "the fastest change of a cable's tension (chattering)"],
};
const metricHead = (k) => { const [n, u, what] = METRICS[k] || [k, "", ""]; return `<th class="num" title="${esc(what)}">${esc(n)}${u ? ` <span class="unit">[${esc(u)}]</span>` : ""}</th>`; };

function metricsTable(rows) {
  const keys = ["itae", "iae", "rmse", "mae", "min_tension", "max_tension", "infeasible_fraction", "max_tension_rate"];
  if (rows.some((r) => "itae_orientation" in r.metrics))  // a rigid platform (model.md §9): the orientation's too
    keys.splice(4, 0, "itae_orientation", "rmse_orientation", "mae_orientation");
  return `<div class="scroll" tabindex="0"><table class="metrics"><thead><tr><th>Scenario</th>${keys.map(metricHead).join("")}<th>diverged</th></tr></thead><tbody>
    ${rows.map((r) => `<tr><td>${esc(r.name)}</td>${keys.map((k) => `<td class="num">${num(r.metrics[k])}</td>`).join("")}<td>${r.metrics.diverged ? "yes" : "no"}</td></tr>`).join("")}</tbody></table></div>`;
}

async function jobView(id, gen) {
  view.innerHTML = `<p class="muted">Loading job ${esc(id)}…</p>`;
  const controller = new AbortController();
  let timer = null;
  leave = () => { controller.abort(); clearTimeout(timer); };
  let job = await api(`/v1/jobs/${encodeURIComponent(id)}`);
  if (stale(gen)) return;
  if (job.kind === "compare") return compareView(job, controller, gen);
  if (job.kind === "benchmark") return benchmarkView(job, controller, gen);
  view.innerHTML = `<h1>Job <code>${esc(id)}</code> <span id="job-status">${statusBadge(job.status)}</span></h1>
    <p class="muted" id="job-name">${job.name ? `<strong>${esc(job.name)}</strong> · ` : ""}${esc(job.kind)}: ${esc(jobName(job))}</p>
    ${job.description ? `<p id="job-description-text" class="description">${esc(job.description)}</p>` : ""}
    <div class="card"><span class="bar"><span id="job-bar"></span></span> <span id="job-progress" class="muted" role="status" aria-live="polite"></span>
      <button id="job-cancel" hidden>Cancel</button><div id="job-connection" role="alert"></div></div>
    <div class="card"><div id="convergence" class="plot"></div></div>
    <div role="tablist" class="tabs" aria-label="Job views">
      <button role="tab" id="tab-result" aria-controls="job-result" aria-selected="true">Result</button>
      <button role="tab" id="tab-candidates" aria-controls="job-candidates" aria-selected="false">Candidates</button>
      <button role="tab" id="tab-workspace" aria-controls="job-workspace" aria-selected="false">Workspace</button></div>
    <div id="job-result" role="tabpanel" aria-labelledby="tab-result"></div>
    <div id="job-candidates" role="tabpanel" aria-labelledby="tab-candidates" hidden></div>
    <div id="job-workspace" role="tabpanel" aria-labelledby="tab-workspace" hidden></div>`;
  entered(job.name ? `${job.name} (job ${id})` : `Job ${id}`);
  const label = costLabel(job.document);
  // Tabs: the candidates and the workspace are fetched when opened (they cost a request each).
  const tabs = { result: null, candidates: () => candidatesTab(job, gen), workspace: () => workspaceTab(job, gen) };
  loaded.candidates = loaded.workspace = false;  // each tab's data is fetched once per visit (a failure clears it)
  view.querySelectorAll("[role=tab]").forEach((t) => t.addEventListener("click", () => {
    const name = t.id.slice(4);
    view.querySelectorAll("[role=tab]").forEach((o) => o.setAttribute("aria-selected", String(o === t)));
    for (const k of Object.keys(tabs)) view.querySelector("#job-" + k).hidden = k !== name;
    if (tabs[name] && !loaded[name]) { loaded[name] = true; tabs[name](); }
  }));
  const curve = view.querySelector("#convergence");
  const points = [];
  let plot = null;
  function draw() {
    curve.dataset.points = String(points.length);
    const data = [points.map((p) => p.evaluations), points.map((p) => p.best_cost)];
    // Log once the curve spans a decade (re-made then), linear and tight before.
    const log = yScale(data[1], true).log;
    if (!plot || (curve.dataset.scale === "log") !== log)
      plot = linePlot(curve, { title: "best cost so far", x: data[0], series: [{ label: "best cost", values: data[1] }], xlabel: "evaluations", ylabel: label, log: true });
    else plot.setData(data);
  }
  function showProgress() {
    const p = job.progress;
    view.querySelector("#job-status").innerHTML = statusBadge(job.status);
    view.querySelector("#job-bar").style.width = `${(100 * (job.status === "succeeded" ? 1 : fraction(p))).toFixed(1)}%`;
    view.querySelector("#job-progress").textContent = p ? `iteration ${p.iteration}/${p.iterations} · ${p.evaluations} evaluations · best ${num(p.best_cost)} · ${p.elapsed_s.toFixed(1)} s elapsed · ETA ${seconds(p.eta_s)}` : "";
    const cancel = view.querySelector("#job-cancel");
    cancel.hidden = !(job.status === "queued" || job.status === "running");
  }
  view.querySelector("#job-cancel").addEventListener("click", () => api(`/v1/jobs/${encodeURIComponent(id)}:cancel`, { method: "POST", body: {} }));
  showProgress();
  const so_far = await api(`/v1/jobs/${encodeURIComponent(id)}/convergence`);
  if (stale(gen)) return;
  points.push(...so_far.points);
  draw();
  // The stream carries points; the job resource the budget and ETA: refreshed while it runs.
  const poll = async () => {
    try {
      const now = await api(`/v1/jobs/${encodeURIComponent(id)}`);
      if (stale(gen)) return;
      if (now.progress) job.progress = now.progress;
      showProgress();
      view.querySelector("#job-connection").textContent = "";
    } catch (e) {
      view.querySelector("#job-connection").innerHTML = `<div class="error">${esc(lost(e))}</div>`;  // the next poll retries
    }
    if (!stale(gen) && (job.status === "queued" || job.status === "running")) timer = setTimeout(poll, 2000);
  };
  timer = setTimeout(poll, 2000);
  // Live: the stream resumes after the last point we have (Last-Event-ID), so a reload loses nothing.
  const live = async () => {
    while (!controller.signal.aborted && (job.status === "queued" || job.status === "running")) {
      try {
        await streamEvents(id, points.length ? points[points.length - 1].iteration : 0, (name, data) => {
          if (name === "progress" && !stale(gen)) {
            points.push(data);
            const p = job.progress || {};
            // ETA from the elapsed time and the share of the budget done (the poll refines it).
            const eta = p.budget > data.evaluations && data.evaluations > 0 ? (data.elapsed_s * (p.budget - data.evaluations)) / data.evaluations : 0;
            job.progress = { ...p, ...data, eta_s: eta };
            view.querySelector("#job-connection").textContent = "";
            draw();
            showProgress();
          }
        }, controller.signal);
      } catch (e) {
        if (controller.signal.aborted) return;
        view.querySelector("#job-connection").innerHTML = `<div class="error">${esc(lost(e))}</div>`;
        await new Promise((r) => setTimeout(r, 1000));
      }
      try {
        job = await api(`/v1/jobs/${encodeURIComponent(id)}`);
      } catch {
        await new Promise((r) => setTimeout(r, 1000));
        continue;
      }
      if (stale(gen)) return;
      showProgress();
    }
    if (!stale(gen)) showResult(job);
  };
  live();

  async function showResult(j) {
    const box = view.querySelector("#job-result");
    if (j.status === "failed") { box.innerHTML = `<div class="error">${esc(j.error || "failed")}</div>`; return; }
    if (!j.result) { box.innerHTML = `<div class="card muted">${esc(j.status)}${j.note ? ": " + esc(j.note) : ""}</div>`; return; }
    const r = j.result;
    const check = r.checks && r.checks.workspace;
    const bounds = r.at_bounds || [];
    box.innerHTML = `${bounds.length ? `<div class="warning" id="at-bounds" role="note"><strong>${bounds.length} gain${bounds.length > 1 ? "s" : ""} on a bound of the search box:</strong>
        ${bounds.map((b) => `<code>${esc(b.parameter)}</code> = ${num(b.value, 6)} (${esc(b.bound)})`).join(", ")}. The optimum may lie outside the box: widen <code>optimizer.bounds</code> and run again before trusting these gains.</div>` : ""}
      <div class="grid2">
      <div class="card"><h2>Best gains</h2><div class="scroll" tabindex="0"><table id="gains">${r.gains ? Object.entries(r.gains).map(([k, v]) => matrixTable(k, v)).join("") : "<tr><td>none</td></tr>"}</table></div>
        <p class="muted">${r.gains && r.gains.v ? "v: the macro-variable's gains (σ = ė + v∘e, model.md eq. 10), 1/s; w: the rate at which σ is driven to 0 (σ̇ = −w∘σ), 1/s; diagonal, one per axis." : ""}</p>
        <p><button id="download-gains">Download gains (JSON)</button> <button id="download-result">Download result (JSON)</button></p></div>
      <div class="card"><h2>Run</h2><dl class="kv">
        <dt>algorithm</dt><dd>${esc(r.algorithm)}</dd><dt>best cost</dt><dd id="best-cost">${num(r.best_cost, 8)}</dd>
        <dt>evaluations</dt><dd>${r.evaluations}</dd><dt>iterations</dt><dd>${r.iterations}</dd>
        ${r.early_stopped ? `<dt>stopped early</dt><dd id="early-stopped">${r.early_stopped} (optimizer.early_stop: their rollouts were cut once their cost was proven too high; not in the candidates)</dd>` : ""}
        <dt>termination</dt><dd>${esc(r.termination)}</dd><dt>wall time</dt><dd>${seconds(r.wall_s)}</dd>
        ${(r.per_rank || []).length > 1 ? `<dt>MPI ranks</dt><dd id="ranks">${r.per_rank.map((w) => `rank ${w.rank}: ${w.term_evaluations} rollouts${w.alive === false ? " (lost)" : ""}`).map(esc).join("; ")}</dd>` : ""}
        <dt>workspace check</dt><dd>${check ? esc(check.status) + (check.min_margin !== undefined && check.min_margin !== null ? `, smallest margin ${num(check.min_margin)} N` : "") : "—"}</dd>
      </dl></div></div>
      <div class="card"><h2>Metrics at the best gains</h2>${metricsTable(r.metrics || [])}</div>
      <div class="card"><h2>The tuned loop over time</h2><p class="muted">Each scenario simulated at the best gains (<code>POST /v1/simulate</code> with the series).</p>
        <label>Scenario<select id="series-scenario">${(r.metrics || []).map((m, i) => `<option value="${i}">${esc(m.name)}</option>`).join("")}</select></label>
        <div id="series"></div></div>`;
    box.querySelector("#download-gains").addEventListener("click", () => download(`gains-${j.id}.json`,
      JSON.stringify({ controller: r.best_controller, gains: r.gains, best_cost: r.best_cost, at_bounds: r.at_bounds }, null, 2) + "\n", "application/json"));
    box.querySelector("#download-result").addEventListener("click", () => download(`result-${j.id}.json`, JSON.stringify(j, null, 2) + "\n", "application/json"));
    if (r.best_controller) {
      const pick = box.querySelector("#series-scenario");
      pick.addEventListener("change", () => series(j, r, +pick.value, gen));
      series(j, r, 0, gen);
    }
  }
}

const loaded = { candidates: false, workspace: false };  // the job view's tabs already fetched

// The Candidates tab: every stored candidate (explore.js), fetched when the tab opens.
async function candidatesTab(job, gen) {
  const box = view.querySelector("#job-candidates");
  box.innerHTML = `<p class="muted">Loading candidates…</p>`;
  let data;
  try { data = await loadCandidates(job.id); } catch (e) { loaded.candidates = false; if (!stale(gen)) box.innerHTML = `<div class="error" role="alert">${esc(lost(e, false))}</div>`; return; }
  if (stale(gen)) return;
  data.id = job.id;
  const fresh = await api(`/v1/jobs/${encodeURIComponent(job.id)}`).catch(() => job);
  if (stale(gen)) return;
  // A picked candidate: its rollouts run again by the service (GET /v1/jobs/{id}/candidates/{n}).
  const onPick = async (evaluation, out) => {
    out.innerHTML = `<p class="muted">Simulating candidate ${evaluation}…</p>`;
    try {
      const k = await api(`/v1/jobs/${encodeURIComponent(job.id)}/candidates/${evaluation}`);
      if (stale(gen)) return;
      out.innerHTML = `<h3 id="candidate-heading">Candidate ${k.evaluation} (iteration ${k.iteration}): cost ${num(k.cost, 8)}</h3>
        ${k.metrics.length ? metricsTable(k.metrics) : `<p class="muted">A test function: its cost is all there is.</p>`}
        ${k.controller ? `<p><button id="download-candidate">Download its gains (JSON)</button></p>` : ""}`;
      if (k.controller) out.querySelector("#download-candidate").addEventListener("click", () =>
        download(`gains-${job.id}-${k.evaluation}.json`, JSON.stringify({ controller: k.controller, cost: k.cost, evaluation: k.evaluation }, null, 2) + "\n", "application/json"));
    } catch (e) {
      if (!stale(gen)) out.innerHTML = `<div class="error" role="alert">${esc(lost(e, false))}</div>`;
    }
  };
  exploreView(box, data, { costLabel: costLabel(job.document), atBounds: (fresh.result && fresh.result.at_bounds) || [], onPick });
}

// The Workspace tab: the frame's wrench-feasible workspace (POST /v1/workspace) for the job's
// document: its horizontal slices as the service draws them, the feasible share and the margins.
async function workspaceTab(job, gen) {
  const box = view.querySelector("#job-workspace");
  const doc = structuredClone(job.document);
  for (const k of SERVICE_FIELDS) delete doc[k];
  if (doc.problem && doc.problem.type && doc.problem.type !== "tuning") { box.innerHTML = `<div class="card muted">A test function has no workspace.</div>`; return; }
  box.innerHTML = `<p class="muted">Mapping the workspace…</p>`;
  try {
    const [map, svg] = await Promise.all([api("/v1/workspace", { method: "POST", body: doc }), api("/v1/workspace", { method: "POST", body: doc, accept: "image/svg+xml" })]);
    if (stale(gen)) return;
    const url = "data:image/svg+xml;charset=utf-8," + encodeURIComponent(svg);  // (the page's CSP allows data: images, not blob:)
    const lo = map.margin_min, hi = map.margin_max;  // (not a spread of the margins: a map may hold 10⁶)
    box.innerHTML = `<div class="card"><h2>Wrench-feasible workspace</h2>
      <p id="workspace-summary">${(100 * map.feasible_fraction).toFixed(1)} % of ${map.margins ? map.margins.length.toLocaleString("en-US") : "the"} grid points can hold the forces the trajectory needs (grid ${num(map.grid && map.grid.step !== undefined ? map.grid.step : map.grid)} m)${Number.isFinite(lo) && Number.isFinite(hi) ? `; capacity margin from ${num(lo)} to ${num(hi)} N` : ""}. The trajectory's own check: ${esc((map.checks && map.checks.workspace && map.checks.workspace.status) || "—")}.</p>
      <img id="workspace-slices" src="${url}" alt="Horizontal slices of the workspace at several heights: feasible points coloured by their capacity margin, the anchors and the trajectory drawn over them" class="wide">
      <p><button id="download-workspace">Download the map (JSON)</button></p></div>`;
    box.querySelector("#download-workspace").addEventListener("click", () => download(`workspace-${job.id}.json`, JSON.stringify(map) + "\n", "application/json"));
  } catch (e) {
    loaded.workspace = false;
    if (!stale(gen)) box.innerHTML = `<div class="error" role="alert">${esc(lost(e, false))}</div>`;
  }
}

let stop3d = null;  // the 3-D view's renderer, disposed when the view is replaced
let seriesCall = 0;  // the latest scenario asked for: an earlier answer arriving later is dropped

// The job's document at its best gains, one scenario, with the time series.
async function series(job, result, index, gen) {
  const call = ++seriesCall;
  const late = () => stale(gen) || call !== seriesCall;
  const out = view.querySelector("#series");
  out.innerHTML = `<p class="muted">simulating…</p>`;
  const doc = structuredClone(job.document);
  for (const k of SERVICE_FIELDS) delete doc[k];
  doc.controller = result.best_controller;
  const scenarios = doc.scenarios || [{ name: "nominal" }];
  doc.scenarios = [scenarios[index]];
  doc.series = true;
  let sim;
  try { sim = await api("/v1/simulate", { method: "POST", body: doc }); } catch (e) { if (!late()) out.innerHTML = `<div class="error">${esc(e.message)}</div>`; return; }
  if (late()) return;
  const s = sim.series;
  const platform = Array.isArray(s.theta);  // a rigid platform (model.md §9): orientation and θ in the series
  out.innerHTML = `<p><button id="download-series">Download the time series (CSV)</button></p>
    <div class="grid3"><div id="plot-x"></div><div id="plot-y"></div><div id="plot-z"></div></div>
    <div class="grid2"><div id="plot-error"></div><div id="plot-tensions"></div></div>
    ${platform ? `<div class="grid2"><div id="plot-theta"></div></div>` : ""}
    <h2>The frame in 3-D</h2><div id="frame-3d"></div>`;
  out.querySelector("#download-series").addEventListener("click", () => {
    // t first, then every per-sample column, named as `simulate --series` names them where it can.
    const cols = ["t", ...Object.keys(s).filter((k) => k !== "t" && Array.isArray(s[k]) && s[k].length === s.t.length)];
    const names = { position: ["x", "y", "z"], reference: ["x_d", "y_d", "z_d"], orientation: ["qw", "qx", "qy", "qz"] };
    const head = cols.flatMap((k) => (Array.isArray(s[k][0]) ? s[k][0].map((_, i) => (names[k] && names[k][i]) || (k === "tensions" ? `T${i + 1}` : `${k}${i + 1}`)) : [k]));
    const lines = [head.join(",")];
    // (the last sample has no applied tensions: empty fields, as the CLI writes them)
    const widths = cols.map((k) => (Array.isArray(s[k][0]) ? s[k][0].length : 1));
    for (let i = 0; i < s.t.length; ++i)
      lines.push(cols.flatMap((k, c) => { const v = Array.isArray(s[k][i]) ? s[k][i] : [s[k][i]]; return Array.from({ length: widths[c] }, (_, j) => v[j] ?? ""); }).join(","));
    download(`series-${job.id}-${index}.csv`, lines.join("\n") + "\n", "text/csv");
  });
  const every = Math.max(1, Math.floor(s.t.length / 4000));  // at most 4 000 points a curve
  const pick = (a) => a.filter((_, k) => k % every === 0);
  const t = pick(s.t);
  ["x", "y", "z"].forEach((axis, a) => linePlot(out.querySelector("#plot-" + axis), {
    title: `${axis} and its reference`, x: t, xlabel: "t [s]", ylabel: `${axis} [m]`,
    series: [{ label: axis, values: pick(s.position).map((p) => p[a]) }, { label: `${axis}_d`, values: pick(s.reference).map((p) => p[a]), dash: [6, 4], color: "#444" }] }));
  linePlot(out.querySelector("#plot-error"), { title: "tracking error ‖P_d − P‖", x: t, xlabel: "t [s]", ylabel: "m", log: true,
    series: [{ label: "error", values: pick(s.error).map((v) => (v > 0 ? v : null)) }] });  // (0 at t = 0: no point on a log axis)
  if (platform)
    linePlot(out.querySelector("#plot-theta"), { title: "orientation error θ = ‖Log(R_d Rᵀ)‖", x: t, xlabel: "t [s]", ylabel: "rad", log: true,
      series: [{ label: "θ", values: pick(s.theta).map((v) => (v > 0 ? v : null)) }] });
  const presets = await api("/v1/presets").catch(() => ({ presets: [] }));
  if (late()) return;
  const plant = job.document.plant || {};
  const preset = plant.preset ? presets.presets.find((p) => p.name === plant.preset) : null;
  const anchors = plant.anchors || (preset ? preset.plant.anchors : [[0, 0, 3], [0, 4, 3], [4, 0, 3], [4, 4, 3]]);
  const attachments = platform ? (plant.platform?.attachments || preset?.plant.platform?.attachments) : null;
  if (stop3d) stop3d();
  stop3d = frameView(out.querySelector("#frame-3d"), { anchors, series: s, attachments });
  const tensions = pick(s.tensions).slice(0, -1), tt = t.slice(0, tensions.length);
  const cables = tensions.length ? tensions[0].length : 0;
  const box = out.querySelector("#plot-tensions");
  box.dataset.cables = String(cables);
  if (!cables) { box.innerHTML = `<p class="muted">ideal actuation: no cables</p>`; return; }
  const limits = plant.tension_limits || (preset ? preset.plant.tension_limits : [0, 10000]);
  const lines = Array.from({ length: cables }, (_, i) => ({ label: `T${i + 1}`, values: tensions.map((v) => v[i]) }));
  lines.push({ label: `T_min = ${limits[0]} N`, values: tt.map(() => limits[0]), dash: [4, 4], color: "#000000" });
  const peak = Math.max(...tensions.flat());
  if (limits[1] <= 3 * peak)  // T_max drawn where it does not flatten the curves to the floor
    lines.push({ label: `T_max = ${limits[1]} N`, values: tt.map(() => limits[1]), dash: [2, 6], color: "#667085" });
  linePlot(box, { title: "cable tensions", x: tt, xlabel: "t [s]", ylabel: "N", series: lines });
}

// A job of many runs (a comparison, a benchmark): its heading, then its progress polled until it
// finishes; returns the finished job (null: the view was left), with #job-result to fill.
async function manyRunsView(job, controller, gen, title) {
  const id = job.id;
  view.innerHTML = `<h1>${title} <code>${esc(id)}</code> <span id="job-status">${statusBadge(job.status)}</span></h1>
    <p class="muted" id="job-name">${job.name ? `<strong>${esc(job.name)}</strong> · ` : ""}${esc(jobName(job))}</p>
    ${job.description ? `<p id="job-description-text" class="description">${esc(job.description)}</p>` : ""}
    <div class="card"><span class="bar"><span id="job-bar"></span></span> <span id="job-progress" class="muted" role="status" aria-live="polite"></span><div id="job-connection" role="alert"></div></div><div id="job-result"></div>`;
  entered(`${title} ${id}`);
  while (!controller.signal.aborted && (job.status === "queued" || job.status === "running")) {
    view.querySelector("#job-bar").style.width = `${(100 * fraction(job.progress)).toFixed(1)}%`;
    view.querySelector("#job-progress").textContent = job.progress ? `${job.progress.evaluations} of ${job.progress.budget} evaluations · ETA ${seconds(job.progress.eta_s)}` : "queued";
    await new Promise((r) => setTimeout(r, 1500));
    if (stale(gen)) return;
    try {
      job = await api(`/v1/jobs/${encodeURIComponent(id)}`);
      view.querySelector("#job-connection").textContent = "";
    } catch (e) {
      view.querySelector("#job-connection").innerHTML = `<div class="error">${esc(lost(e))}</div>`;
      continue;
    }
    if (stale(gen)) return null;
  }
  if (stale(gen)) return null;
  view.querySelector("#job-status").innerHTML = statusBadge(job.status);
  view.querySelector("#job-bar").style.width = job.status === "succeeded" ? "100%" : view.querySelector("#job-bar").style.width;
  if (!job.result) { view.querySelector("#job-result").innerHTML = `<div class="error">${esc(job.error || job.status)}</div>`; return null; }
  return job;
}

// ---------- A benchmark (COCO's bbob suite) ----------
// Runtime ECDFs per dimension, for all functions or a group, one curve per algorithm, and the
// fraction of targets reached at the budget.
async function benchmarkView(job, controller, gen) {
  job = await manyRunsView(job, controller, gen, "Benchmark");
  if (!job) return;
  const r = job.result, box = view.querySelector("#job-result");
  const groups = ["all", ...new Set(r.ecdf.map((c) => c.group).filter((g) => g !== "all"))];
  view.querySelector("#job-progress").textContent = `${r.algorithms.length} algorithms × ${r.functions.length} functions × ${r.dims.length} dimensions × ${r.instances.length} instances, ${r.budget_per_dim} × d evaluations a run`;
  const at = (a, d, g) => { const c = r.ecdf.find((x) => x.algorithm === a && x.dim === d && x.group === g); return c ? c.y[c.y.length - 1] : null; };
  box.innerHTML = `<div class="card"><label>Functions<select id="ecdf-group">${groups.map((g) => `<option value="${esc(g)}">${esc(g)}</option>`).join("")}</select></label>
      <p class="muted">COCO's runtime ECDF: the fraction of (function, instance, target) triples solved within the evaluations, over COCO's 51 targets Δf = f − f_opt ≤ 10², …, 10⁻⁸.</p>
      <div id="ecdfs" class="slices"></div></div>
    <div class="card"><h2>Fraction of targets reached at the budget (all functions)</h2><div class="scroll" tabindex="0"><table id="benchmark-table"><thead><tr><th>Algorithm</th>${r.dims.map((d) => `<th class="num">${d}-D</th>`).join("")}</tr></thead><tbody>
      ${r.algorithms.slice().sort((a, b) => r.dims.reduce((s, d) => s + at(b, d, "all"), 0) - r.dims.reduce((s, d) => s + at(a, d, "all"), 0))
        .map((a) => `<tr data-algorithm="${esc(a)}"><td>${esc(a)}</td>${r.dims.map((d) => `<td class="num">${num(at(a, d, "all"), 3)}</td>`).join("")}</tr>`).join("")}</tbody></table></div>
      <p><button id="download-benchmark">Download the summary (JSON)</button> <span class="muted">COCO's data format for cocopp: <code>cdpr-tune benchmark --out</code>.</span></p></div>`;
  const draw = () => {
    const g = box.querySelector("#ecdf-group").value, el = box.querySelector("#ecdfs");
    el.innerHTML = r.dims.map((d) => `<div id="ecdf-${d}" data-dim="${d}"></div>`).join("");
    for (const d of r.dims) {
      const curves = r.algorithms.map((a) => r.ecdf.find((c) => c.algorithm === a && c.dim === d && c.group === g)).filter(Boolean);
      if (!curves.length) continue;
      linePlot(el.querySelector(`#ecdf-${d}`), { title: `${d}-D, ${g === "all" ? "all functions" : g}`, x: curves[0].x, xlabel: "log₁₀(evaluations / d)",
        ylabel: "fraction solved", series: curves.map((c) => ({ label: c.algorithm, values: c.y })), height: 280, yRange: [0, 1] });
    }
  };
  box.querySelector("#ecdf-group").addEventListener("change", draw);
  box.querySelector("#download-benchmark").addEventListener("click", () => download(`benchmark-${job.id}.json`, JSON.stringify(r) + "\n", "application/json"));
  draw();
}

// ---------- A comparison ----------
async function compareView(job, controller, gen) {
  job = await manyRunsView(job, controller, gen, "Comparison");
  if (!job) return;
  const id = job.id, box = view.querySelector("#job-result");
  const r = job.result;
  // Best median first (failures last); the winner marked, with the way to its gains.
  const rows = r.algorithms.slice().sort((a, b) => (a.median ?? Infinity) - (b.median ?? Infinity));
  const winner = rows.find((a) => a.median !== null);
  const bestSeed = winner ? r.seeds[winner.final_costs.reduce((bi, c, k, all) => (c !== null && (all[bi] === null || c < all[bi]) ? k : bi), 0)] : null;
  view.querySelector("#job-progress").textContent = `${rows.length} algorithms × ${r.seeds.length} seeds × ${r.budget} evaluations in ${seconds(r.wall_s)}`;
  box.innerHTML = `<div class="card"><div id="curves" data-groups="${rows.length}"></div><p class="muted">Median best cost over the seeds against evaluations; the band is the interquartile range.</p></div>
    <div class="card"><div id="boxes"></div></div>
    <div class="card"><h2>Final best costs, ${r.seeds.length} seeds, ${r.budget} evaluations each</h2>
    <div class="scroll" tabindex="0"><table id="compare-table"><thead><tr><th>Algorithm</th><th class="num">median</th><th class="num">IQR</th><th class="num">min</th><th class="num">max</th><th class="num">p vs DA</th><th>failures</th></tr></thead><tbody>
    ${rows.map((a) => `<tr data-algorithm="${esc(a.algorithm)}" class="${a === winner ? "winner" : ""}"><td>${esc(a.algorithm)}${a === winner ? ` <span class="badge" aria-label="lowest median">★ best median</span>` : ""}</td><td class="num">${num(a.median, 6)}</td><td class="num">${num(a.iqr)}</td><td class="num">${num(a.min, 6)}</td><td class="num">${num(a.max, 6)}</td><td class="num">${a.p_value_vs_da === null ? "—" : num(a.p_value_vs_da, 3)}</td><td>${a.failures.length}</td></tr>`).join("")}
    </tbody></table></div><p><button id="csv">Download CSV</button> <button id="download-improvements">Download each run's improvements (CSV)</button> <span class="muted">Sorted by median (${esc(costLabel(job.document))}); p: two-sided Mann–Whitney U against DA's final costs.</span></p>
    ${winner ? `<p><button class="primary" id="winner-gains">Gains of ${esc(winner.algorithm)}'s best run (seed ${bestSeed})</button> <span class="muted">runs it again as an optimize job: the same document, algorithm and seed give the same bits, and its page shows the gains.</span></p>` : ""}</div>`;
  bandPlot(box.querySelector("#curves"), { title: "median best cost (band: IQR)", xlabel: "evaluations", ylabel: costLabel(job.document),
    groups: rows.filter((a) => a.curve).map((a) => ({ label: a.algorithm, x: a.curve.evaluations, median: a.curve.median, q1: a.curve.q1, q3: a.curve.q3 })) });
  boxPlot(box.querySelector("#boxes"), { title: "final best cost per algorithm", ylabel: costLabel(job.document), groups: rows.map((a) => ({ label: a.algorithm, values: a.final_costs.filter((v) => v !== null) })) });
  if (winner) box.querySelector("#winner-gains").addEventListener("click", async (e) => {
    const doc = structuredClone(job.document);
    for (const k of SERVICE_FIELDS) delete doc[k];
    // (compare runs ignore target_cost: so must the rerun, to give the same bits)
    doc.optimizer = { ...(doc.optimizer || {}), algorithm: winner.algorithm, seed: bestSeed, target_cost: null };
    const text = JSON.stringify(doc);
    e.target.disabled = true;
    try {
      const made = await api("/v1/jobs", { method: "POST", body: text, headers: { "Idempotency-Key": idempotencyKey(text, "winner") } });
      location.hash = `#/jobs/${made.id}`;
    } catch (x) { alert(x.message); e.target.disabled = false; }
  });
  // Every candidate that improved a run's best, run by run (GET /v1/jobs/{id}/candidates).
  box.querySelector("#download-improvements").addEventListener("click", async () => {
    const data = await loadCandidates(id);
    const lines = [["algorithm", "seed", "evaluation", "cost", ...data.parameters.map((p) => p.name)].join(",")];
    for (const k of data.candidates) lines.push([k.run ? k.run.algorithm : "", k.run ? k.run.seed : "", k.evaluation, k.cost ?? "", ...k.x].join(","));
    download(`improvements-${id}.csv`, lines.join("\n") + "\n", "text/csv");
  });
  box.querySelector("#csv").addEventListener("click", () => {
    const lines = ["algorithm,seed,final_cost,evaluations,wall_s"];
    for (const a of rows) a.final_costs.forEach((c, k) => lines.push(`${a.algorithm},${r.seeds[k]},${c ?? ""},${a.evaluations[k] ?? ""},${a.wall_s[k] ?? ""}`));
    const link = document.createElement("a");
    link.href = URL.createObjectURL(new Blob([lines.join("\n") + "\n"], { type: "text/csv" }));
    link.download = `compare-${id}.csv`;
    link.click();
  });
}

// ---------- Routing ----------
async function route() {
  leave();
  leave = () => {};
  if (stop3d) { stop3d(); stop3d = null; }
  const gen = ++generation;
  const hash = location.hash || "#/";
  const section = hash.startsWith("#/submit") ? "submit" : hash.startsWith("#/reference") ? "reference" : "jobs";
  document.querySelectorAll("nav a").forEach((a) => {
    a.classList.toggle("active", a.dataset.nav === section);
    if (a.dataset.nav === section) a.setAttribute("aria-current", "page"); else a.removeAttribute("aria-current");
  });
  try {
    const m = hash.match(/^#\/jobs\/([^/?]+)/);
    if (m) await jobView(decodeURIComponent(m[1]), gen);
    else if (hash.startsWith("#/overlay")) await overlayView(gen);
    else if (hash.startsWith("#/reference")) await referenceView(gen);
    else if (hash.startsWith("#/submit")) await submitView(gen);
    else await jobsView();
  } catch (e) {
    if (!stale(gen)) { view.innerHTML = `<h1>Something went wrong</h1><div class="error" role="alert">${esc(lost(e, false))}</div>`; entered("Error"); }
  }
}
window.addEventListener("hashchange", route);
route();
watchService();
