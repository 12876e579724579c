// A job's parameter space (issue 28), from every candidate it evaluated (GET /v1/jobs/{id}/candidates):
// the history of every cost with the best so far, parameter importance, parallel coordinates, one
// slice per parameter and a sortable, filterable table; and the candidates as CSV.
import { api } from "./api.js";
import { importances } from "./importance.js";
import { color, linePlot } from "./plots.js";

const esc = (s) => String(s).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" })[c]);
const fmt = (v) => (v === null || v === undefined || !Number.isFinite(v) ? "—" : Math.abs(v) >= 1e4 || (Math.abs(v) < 1e-3 && v !== 0) ? v.toExponential(4) : v.toPrecision(5));

/** Every stored candidate of job `id`, page after page: {parameters, candidates, stored, evaluations}. */
export async function loadCandidates(id) {
  let after = 0, all = [], page;
  do {
    page = await api(`/v1/jobs/${encodeURIComponent(id)}/candidates?page_size=100000&after=${after}`);
    all = all.concat(page.candidates);
    after = page.next_after;
  } while (after !== null);
  return { parameters: page.parameters, candidates: all, stored: page.stored, evaluations: page.evaluations };
}

/** The candidates as CSV: JavaScript's shortest round-trip form of each double, so the values are exact. */
export function candidatesCsv({ parameters, candidates }) {
  const lines = [["evaluation", "iteration", "cost", ...parameters.map((p) => p.name)].join(",")];
  for (const k of candidates) lines.push([k.evaluation, k.iteration, k.cost ?? "", ...k.x].join(","));
  return lines.join("\n") + "\n";
}

export function download(name, text, type) {
  const link = document.createElement("a");
  link.href = URL.createObjectURL(new Blob([text], { type }));
  link.download = name;
  document.body.appendChild(link);
  link.click();
  link.remove();
}

// Colour by rank of cost: dark blue the best, light yellow the worst (viridis' ends).
function rankColour(r) {
  const a = [68, 1, 84], b = [49, 104, 142], c = [53, 183, 121], d = [253, 231, 37];
  const seg = r < 1 / 3 ? [a, b, r * 3] : r < 2 / 3 ? [b, c, (r - 1 / 3) * 3] : [c, d, (r - 2 / 3) * 3];
  const [p, q, t] = seg;
  return `rgb(${p.map((v, i) => Math.round(v + (q[i] - v) * t)).join(",")})`;
}

/**
 * The views in `box` for data = loadCandidates(); costLabel names the cost and its unit;
 * atBounds: the result's at_bounds (parameters the best ended on).
 */
export function exploreView(box, data, { costLabel, atBounds = [], onPick = null }) {
  const { candidates } = data;
  const rows = candidates.filter((k) => !k.corrupt && Number.isFinite(k.cost));
  // (a document this build no longer reads comes without names: x1, x2, …, and no box but the data's)
  const d = rows.length ? rows[0].x.length : 0;
  const parameters = Array.from({ length: d }, (_, j) => data.parameters[j] || {
    name: `x${j + 1}`, lower: rows.reduce((m, k) => Math.min(m, k.x[j]), Infinity), upper: rows.reduce((m, k) => Math.max(m, k.x[j]), -Infinity) });
  // Costs ≤ 0 (a bbob function's f includes f_opt, often negative): no log axis, and ranks for importance and the parallel axis.
  const positive = rows.every((k) => k.cost > 0);
  const scaled = (k) => (positive ? Math.log10(k.cost) : k.cost);
  const bounded = new Set(atBounds.map((b) => b.parameter));
  if (!rows.length) { box.innerHTML = `<div class="card muted">No candidates stored for this job.</div>`; return; }
  const partial = data.stored < data.evaluations;
  box.innerHTML = `<div class="card"><h2>Every candidate</h2>
      <p class="muted">${rows.length.toLocaleString("en-US")} candidates${partial ? ` of ${data.evaluations.toLocaleString("en-US")} evaluations (past <code>--max-candidates</code> only those that improved the best are kept)` : ""}.
      <label class="inline"><input type="checkbox" id="explore-log" ${positive ? "checked" : "disabled"}> log cost axis${positive ? "" : " (costs ≤ 0 here)"}</label>
      <button id="download-candidates">Download candidates (CSV)</button></p>
      <div id="history" class="plot"></div></div>
    <div class="grid2">
      <div class="card"><h2>Parameter importance</h2><div id="importance"></div>
        <p class="muted">The share of ${positive ? "log₁₀ cost" : "the cost"}'s variance each parameter alone explains (ω² of a one-way ANOVA over 10 equal-count bins: a first-order index). It describes the candidates the optimizer chose, which crowd near its optimum, and sees no interactions.</p></div>
      <div class="card"><h2>Parallel coordinates</h2><div class="scroll" tabindex="0"><canvas id="parallel" role="img"></canvas></div>
        <p class="muted">One line per candidate over each parameter's box (bottom: lower bound) and the cost (${positive ? "log, " : ""}bottom: best); colour by rank of cost, dark is best, drawn on top.</p></div>
    </div>
    <div class="card"><h2>Slices</h2><p class="muted">The cost against each parameter, every candidate a dot.</p><div id="slices" class="slices"></div></div>
    <div class="card"><h2>Candidates</h2>
      <label>Cost at most<input id="filter-cost" type="number" step="any" placeholder="any"></label>
      <label>From iteration<input id="filter-iteration" type="number" min="0" placeholder="any"></label>
      <div class="scroll" tabindex="0"><table id="candidate-table"><thead></thead><tbody></tbody></table></div>
      <p><button id="page-prev">Previous</button> <span id="page-info" class="muted" aria-live="polite"></span> <button id="page-next">Next</button>
      ${onPick ? `<span class="muted">Pick a candidate's evaluation number for its metrics and gains.</span>` : ""}</p>
      <div id="candidate-detail" aria-live="polite"></div></div>`;
  const $ = (id) => box.querySelector("#" + id);
  $("download-candidates").addEventListener("click", () => download(`candidates-${data.id || "job"}.csv`, candidatesCsv(data), "text/csv"));

  // History: every cost by evaluation, the best so far as a line.
  const history = () => {
    const log = $("explore-log").checked;
    const x = rows.map((k) => k.evaluation);
    let best = Infinity;
    const bestLine = rows.map((k) => (best = Math.min(best, k.cost)));
    linePlot($("history"), { title: "every candidate's cost and the best so far", x, xlabel: "evaluation", ylabel: costLabel, log: log ? "always" : false,
      series: [{ label: "candidate", values: rows.map((k) => (log && k.cost <= 0 ? null : k.cost)), points: true }, { label: "best so far", values: bestLine, color: "#d62728", width: 2 }] });
  };
  history();
  $("explore-log").addEventListener("change", () => { history(); slices(); });

  // Importance, as bars.
  const imp = importances(rows.map((k) => k.x), rows.map(scaled));
  const order = imp.slice().sort((a, b) => b.share - a.share);
  const W = 420, bar = 18, left = 70;
  $("importance").innerHTML = `<svg viewBox="0 0 ${W} ${order.length * (bar + 4) + 8}" width="100%" role="img" aria-label="Parameter importance: ${order.map((o) => `${esc(parameters[o.index].name)} ${(100 * o.share).toFixed(0)} %`).join(", ")}">
    ${order.map((o, i) => `<g class="importance" data-parameter="${esc(parameters[o.index].name)}" data-share="${o.share}"><text x="${left - 6}" y="${i * (bar + 4) + bar - 4}" text-anchor="end" font-size="12">${esc(parameters[o.index].name)}</text>
      <rect x="${left}" y="${i * (bar + 4) + 2}" width="${Math.max(1, (W - left - 60) * o.share)}" height="${bar}" fill="${color(0)}"><title>${esc(parameters[o.index].name)}: ω² = ${o.omega2.toFixed(3)}</title></rect>
      <text x="${left + Math.max(1, (W - left - 60) * o.share) + 4}" y="${i * (bar + 4) + bar - 4}" font-size="12">${(100 * o.share).toFixed(1)} %</text></g>`).join("")}</svg>`;

  // Parallel coordinates on a canvas (tens of thousands of lines).
  const canvas = $("parallel");
  const axes = parameters.length + 1, cw = Math.max(320, 70 * axes), ch = 300, top = 24, bottom = 30;
  canvas.width = cw; canvas.height = ch;
  canvas.setAttribute("aria-label", `Parallel coordinates of ${rows.length} candidates over ${parameters.map((p) => p.name).join(", ")} and the cost`);
  const g = canvas.getContext("2d");
  const ax = (j) => 30 + ((cw - 60) * j) / (axes - 1);
  const lc = rows.map(scaled);
  const cmin = lc.reduce((a, b) => Math.min(a, b)), cmax = lc.reduce((a, b) => Math.max(a, b));
  const ranked = rows.map((k, i) => i).sort((a, b) => rows[b].cost - rows[a].cost);  // worst first: the best on top
  const Y = (t) => top + (ch - top - bottom) * (1 - Math.min(1, Math.max(0, t)));
  g.lineWidth = 1;
  ranked.forEach((i, r) => {
    const k = rows[i];
    g.strokeStyle = rankColour(1 - r / Math.max(1, ranked.length - 1));
    g.globalAlpha = r > ranked.length * 0.9 ? 0.9 : 0.25;
    g.beginPath();
    parameters.forEach((p, j) => { const y = Y((k.x[j] - p.lower) / (p.upper - p.lower || 1)); if (j) g.lineTo(ax(j), y); else g.moveTo(ax(j), y); });
    g.lineTo(ax(axes - 1), Y(cmax > cmin ? (lc[i] - cmin) / (cmax - cmin) : 0.5));
    g.stroke();
  });
  g.globalAlpha = 1;
  g.fillStyle = "#1b1f24"; g.strokeStyle = "#555"; g.font = "12px sans-serif"; g.textAlign = "center";
  [...parameters.map((p) => p.name + (bounded.has(p.name) ? " ⚠" : "")), "cost"].forEach((name, j) => {
    g.beginPath(); g.moveTo(ax(j), top); g.lineTo(ax(j), ch - bottom); g.stroke();
    g.fillText(name, ax(j), ch - bottom + 16);
  });

  // Slices: cost against each parameter.
  const slices = () => {
    const log = $("explore-log").checked;
    const el = $("slices");
    el.innerHTML = parameters.map((p, j) => `<div id="slice-${j}" class="slice" data-parameter="${esc(p.name)}"></div>`).join("");
    parameters.forEach((p, j) => {
      const order = rows.map((k, i) => i).sort((a, b) => rows[a].x[j] - rows[b].x[j]);
      linePlot(el.querySelector(`#slice-${j}`), { title: `${p.name}${bounded.has(p.name) ? " (the best is on a bound)" : ""}`, height: 200,
        x: order.map((i) => rows[i].x[j]), xlabel: p.name, ylabel: costLabel, log: log ? "always" : false,
        series: [{ label: "candidate", values: order.map((i) => (log && rows[i].cost <= 0 ? null : rows[i].cost)), points: true, color: color(j) }] });
    });
  };
  slices();

  // The table: sort by any column (click its header), filter by cost and iteration, 50 rows a page.
  const columns = [{ key: "evaluation", label: "evaluation" }, { key: "iteration", label: "iteration" }, { key: "cost", label: costLabel },
    ...parameters.map((p, j) => ({ key: j, label: p.name + (bounded.has(p.name) ? " ⚠" : "") }))];
  const value = (k, c) => (typeof c.key === "number" ? k.x[c.key] : k[c.key]);
  let sortBy = 2, ascending = true, page = 0;
  const PAGE = 50;
  const table = () => {
    const most = parseFloat($("filter-cost").value), from = parseInt($("filter-iteration").value, 10);
    const shown = rows.filter((k) => (!Number.isFinite(most) || k.cost <= most) && (!Number.isFinite(from) || k.iteration >= from));
    const c = columns[sortBy];
    shown.sort((a, b) => (ascending ? 1 : -1) * (value(a, c) - value(b, c)));
    const pages = Math.max(1, Math.ceil(shown.length / PAGE));
    page = Math.min(page, pages - 1);
    $("candidate-table").querySelector("thead").innerHTML = `<tr>${columns.map((col, i) => `<th class="num" aria-sort="${i === sortBy ? (ascending ? "ascending" : "descending") : "none"}"><button class="sort" data-column="${i}">${esc(col.label)}${i === sortBy ? (ascending ? " ▲" : " ▼") : ""}</button></th>`).join("")}</tr>`;
    $("candidate-table").querySelector("tbody").innerHTML = shown.slice(page * PAGE, (page + 1) * PAGE).map((k) =>
      `<tr data-evaluation="${k.evaluation}">${columns.map((col) => `<td class="num">${col.key === "evaluation" && onPick ? `<button class="sort pick" data-pick="${k.evaluation}">${k.evaluation}</button>`
        : typeof col.key === "number" || col.key === "cost" ? fmt(value(k, col)) : value(k, col)}</td>`).join("")}</tr>`).join("");
    $("page-info").textContent = `${shown.length.toLocaleString("en-US")} candidates · page ${page + 1} of ${pages}`;
    $("page-prev").disabled = page === 0;
    $("page-next").disabled = page >= pages - 1;
  };
  $("candidate-table").addEventListener("click", (e) => {
    const pick = e.target.closest("button.pick");
    if (pick) { onPick(+pick.dataset.pick, $("candidate-detail")); return; }
    const b = e.target.closest("button.sort");
    if (!b) return;
    const i = +b.dataset.column;
    ascending = i === sortBy ? !ascending : true;
    sortBy = i; page = 0;
    table();
  });
  $("filter-cost").addEventListener("input", () => { page = 0; table(); });
  $("filter-iteration").addEventListener("input", () => { page = 0; table(); });
  $("page-prev").addEventListener("click", () => { --page; table(); });
  $("page-next").addEventListener("click", () => { ++page; table(); });
  table();
}
