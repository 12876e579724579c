// Plots: uPlot for curves (fast with thousands of points, redraws as points stream in), a small
// hand-written SVG for box plots (uPlot has none).
import uPlot from "uplot";

const COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
  "#bcbd22", "#17becf", "#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173", "#000000"];
export const color = (i) => COLORS[i % COLORS.length];
const esc = (s) => String(s).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" })[c]);

// Tick labels, one format per axis: integers grouped ("10 000"), else fixed or exponential with
// just the digits the tick step needs ("1.5000, 1.5005, 1.5010", never "1.5, 1.5, 1.501").
export function formatTicks(splits) {
  const v = splits.filter((x) => x != null && Number.isFinite(x));
  if (!v.length) return splits.map(() => "");
  const big = Math.max(...v.map(Math.abs));
  const step = v.length > 1 ? Math.min(...v.slice(1).map((x, i) => Math.abs(x - v[i])).filter((d) => d > 0)) : big || 1;
  let f;
  if (v.every(Number.isInteger) && big < 1e9) f = (x) => Math.round(x).toLocaleString("en-US").replace(/,/g, "\u2009");
  else if (big >= 1e5 || big < 1e-2) {
    const digits = Math.min(6, Math.max(0, Math.ceil(Math.log10(big / step) - 1e-9)));
    f = (x) => (x === 0 ? "0" : x.toExponential(digits));
  } else {
    const digits = Math.min(8, Math.max(0, -Math.floor(Math.log10(step) + 1e-9)));
    f = (x) => x.toFixed(digits);
  }
  return splits.map((x) => (x == null || !Number.isFinite(x) ? "" : f(x)));
}
const ticks = (u, splits) => formatTicks(splits);
const logTicks = (u, splits) => {
  // A log axis over less than two decades gets its 1–9 × 10^k splits; one format for all.
  const v = splits.filter((x) => x != null && x > 0);
  const span = v.length ? Math.log10(Math.max(...v) / Math.min(...v)) : 0;
  const plain = v.every((x) => x >= 1e-2 && x < 1e5);
  return splits.map((x) => (x == null ? "" : plain ? String(+Number(x).toPrecision(2)) : Number(x).toExponential(span > 2 ? 0 : 1)));
};

/**
 * The y scale for these values: log where they are positive and span ≥ 10× (or `log` is "always"),
 * else linear; either way the range hugs the data (5 % margins), as it streams in.
 */
export function yScale(values, log) {
  const v = values.filter((x) => x != null && Number.isFinite(x) && (!log || x > 0));
  let lo = Infinity, hi = -Infinity;
  for (const x of v) { lo = Math.min(lo, x); hi = Math.max(hi, x); }
  if (log && v.length && (log === "always" || hi / lo >= 10))
    return { scale: { distr: 3, log: 10, range: (u, mn, mx) => { const p = Math.max(1.01, (mx / mn) ** 0.05); return [mn / p, mx * p]; } }, log: true };
  return { scale: { range: (u, mn, mx) => { const p = (mx - mn) * 0.05 || Math.abs(mx) * 0.01 || 1; return [mn - p, mx + p]; } }, log: false };
}

/**
 * A line plot in `el`: x values and series [{label, values, color?, dash?, points?}] (points: a
 * scatter, no line); log: a log y axis where the data spans a decade (yRange: a fixed y range). Hovering shows the values at
 * the cursor in the legend. Returns the uPlot (setData to update; rescale() after new data).
 */
export function linePlot(el, { title, x, series, xlabel, ylabel, log = false, height = 260, yRange = null }) {
  el.innerHTML = "";
  const width = Math.max(300, el.clientWidth || 600);
  // yRange: a fixed [lo, hi] (a share, 0 to 1), else the data's.
  const y = yRange ? { scale: { range: () => yRange }, log: false } : yScale(series.flatMap((s) => s.values), log);
  const opts = {
    title, width, height,
    scales: { x: { time: false }, y: y.scale },
    axes: [{ label: xlabel, values: ticks }, { label: ylabel, size: 74, values: y.log ? logTicks : ticks }],
    series: [{ label: xlabel, value: (u, v) => (v == null ? "—" : formatTicks([v])[0]) }, ...series.map((s, i) => ({
      label: s.label, stroke: s.color || color(i), width: s.points ? 0 : s.width || 1.5, dash: s.dash,
      value: (u, v) => (v == null ? "—" : Number(v).toPrecision(5)),
      ...(s.points ? { paths: () => null, points: { show: true, size: 4, width: 0, fill: (s.color || color(i)) + "99", stroke: (s.color || color(i)) + "99" } }
                   : { points: { show: false } }),
    }))],
    legend: { live: true },
  };
  const plot = new uPlot(opts, [x, ...series.map((s) => s.values)], el);
  el.dataset.scale = y.log ? "log" : "linear";
  el.plot = plot;  // (the browser tests read its scales)
  if (title) { el.setAttribute("role", "img"); el.setAttribute("aria-label", `${title}: ${ylabel} against ${xlabel}, ${x.length} points`); }
  return plot;
}

/**
 * Median curves with their interquartile bands, one per group [{label, x, median, q1, q3}] (null:
 * no value yet), on a log y axis.
 */
export function bandPlot(el, { title, groups, xlabel, ylabel, height = 340 }) {
  el.innerHTML = "";
  const width = Math.max(300, el.clientWidth || 700);
  const x = groups.length ? groups[0].x : [];
  const series = [{ label: xlabel }], data = [x], bands = [];
  groups.forEach((g, i) => {
    const c = color(i), base = series.length;
    series.push({ label: g.label, stroke: c, width: 1.8, points: { show: false } });
    series.push({ label: `${g.label} q1`, stroke: c + "55", width: 0.5, points: { show: false } });
    series.push({ label: `${g.label} q3`, stroke: c + "55", width: 0.5, points: { show: false } });
    data.push(g.median, g.q1, g.q3);
    bands.push({ series: [base + 2, base + 1], fill: c + "22" });
  });
  const y = yScale(groups.flatMap((g) => [...g.q1, ...g.q3, ...g.median]), true);
  const opts = {
    title, width, height, bands,
    scales: { x: { time: false }, y: y.scale },
    axes: [{ label: xlabel, values: ticks }, { label: ylabel, size: 74, values: y.log ? logTicks : ticks }],
    series,
    legend: { show: false },  // one entry per algorithm below, not three
  };
  const plot = new uPlot(opts, data, el);
  const legend = document.createElement("div");
  legend.className = "legend";
  legend.innerHTML = groups.map((g, i) => `<span><i style="background:${color(i)}"></i>${esc(g.label)}</span>`).join("");
  el.appendChild(legend);
  return plot;
}

/** Box plots, one per group [{label, values}] (whiskers: min and max; box: quartiles; line: median). */
export function boxPlot(el, { title, groups, ylabel, log = true }) {
  const W = Math.max(300, el.clientWidth || 720), H = 320, left = 80, right = 16, top = 30, bottom = 90;
  const pw = W - left - right, ph = H - top - bottom;
  const all = groups.flatMap((g) => g.values).filter((v) => Number.isFinite(v) && (!log || v > 0));
  if (all.length === 0) { el.textContent = "no finished runs"; return; }
  let lo = Math.min(...all), hi = Math.max(...all);
  const t = (v) => (log ? Math.log10(v) : v);
  let tlo = t(lo), thi = t(hi);
  if (thi - tlo < 1e-12) { tlo -= 0.5; thi += 0.5; }
  const pad = 0.05 * (thi - tlo);
  tlo -= pad; thi += pad;
  const Y = (v) => top + ph - ((t(v) - tlo) / (thi - tlo)) * ph;
  const q = (s, p) => { const i = (s.length - 1) * p, a = Math.floor(i), b = Math.ceil(i); return s[a] + (s[b] - s[a]) * (i - a); };
  const step = pw / groups.length;
  let svg = `<svg xmlns="http://www.w3.org/2000/svg" width="${W}" height="${H}" font-size="11" font-family="sans-serif">`;
  svg += `<text x="${left + pw / 2}" y="16" text-anchor="middle" font-size="13">${esc(title)}</text>`;
  svg += `<rect x="${left}" y="${top}" width="${pw}" height="${ph}" fill="none" stroke="#ccc"/>`;
  // Decades where the range spans one; else five ticks spread over it (costs that differ by percents).
  const decades = log && Math.floor(thi) - Math.ceil(tlo) >= 1;
  const ticks = decades ? Array.from({ length: Math.floor(thi) - Math.ceil(tlo) + 1 }, (_, i) => 10 ** (Math.ceil(tlo) + i))
                        : Array.from({ length: 5 }, (_, i) => (log ? 10 ** (tlo + ((thi - tlo) * (i + 0.5)) / 5) : lo + ((hi - lo) * i) / 4));
  for (const v of ticks) {
    const y = Y(v);
    svg += `<line x1="${left}" x2="${left + pw}" y1="${y}" y2="${y}" stroke="#eee"/><text x="${left - 6}" y="${y + 4}" text-anchor="end">${v.toExponential(decades ? 0 : 2)}</text>`;
  }
  svg += `<text x="14" y="${top + ph / 2}" transform="rotate(-90 14 ${top + ph / 2})" text-anchor="middle">${esc(ylabel)}</text>`;
  groups.forEach((g, i) => {
    const s = g.values.filter((v) => Number.isFinite(v) && (!log || v > 0)).sort((a, b) => a - b);
    const cx = left + step * (i + 0.5), bw = Math.min(40, step * 0.6);
    svg += `<g class="box" data-algorithm="${esc(g.label)}">`;
    if (s.length) {
      const [mn, q1, md, q3, mx] = [s[0], q(s, 0.25), q(s, 0.5), q(s, 0.75), s[s.length - 1]];
      svg += `<line x1="${cx}" x2="${cx}" y1="${Y(mn)}" y2="${Y(mx)}" stroke="#555"/>`;
      svg += `<rect x="${cx - bw / 2}" y="${Y(q3)}" width="${bw}" height="${Math.max(1, Y(q1) - Y(q3))}" fill="${color(i)}" fill-opacity="0.35" stroke="${color(i)}"/>`;
      svg += `<line x1="${cx - bw / 2}" x2="${cx + bw / 2}" y1="${Y(md)}" y2="${Y(md)}" stroke="#000" stroke-width="2"/>`;
      for (const v of s) svg += `<circle cx="${cx}" cy="${Y(v)}" r="2" fill="#000" fill-opacity="0.5"/>`;
    }
    svg += `<text x="${cx}" y="${top + ph + 14}" text-anchor="end" transform="rotate(-40 ${cx} ${top + ph + 14})">${esc(g.label)}</text></g>`;
  });
  el.innerHTML = svg + "</svg>";
  el.setAttribute("role", "img");
  el.setAttribute("aria-label", `${title}: ${groups.map((g) => g.label).join(", ")}`);
}
