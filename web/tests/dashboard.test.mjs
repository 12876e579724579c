// The dashboard in a real browser: Debian's chromium driven by playwright-core, against a real
// `cdpr-tune serve` on loopback. Run by ctest (Dashboard.Browser) or `npm test` in web/.
// CDPR_TUNE_BINARY: the binary (default ../build/cdpr-tune); CHROMIUM: the browser (/usr/bin/chromium);
// CDPR_DASHBOARD_SCREENSHOTS: a folder for a screenshot of each view (results/dashboard/).
import { after, before, test } from "node:test";
import assert from "node:assert/strict";
import { spawn } from "node:child_process";
import { mkdirSync, mkdtempSync, readFileSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import path from "node:path";
import { chromium } from "playwright-core";

const binary = process.env.CDPR_TUNE_BINARY || path.resolve("../build/cdpr-tune");
const shots = process.env.CDPR_DASHBOARD_SCREENSHOTS || "";
let server, base, browser, page, token = "";

async function startServer(extra = []) {
  const dir = mkdtempSync(path.join(tmpdir(), "cdpr-dashboard-"));
  const child = spawn(binary, ["serve", "--listen", "127.0.0.1:0", "--data-dir", dir, ...extra], { stdio: ["ignore", "pipe", "inherit"] });
  const url = await new Promise((resolve, reject) => {
    let out = "";
    child.stdout.on("data", (d) => {
      out += d;
      const m = out.match(/serving on (http:\/\/\S+)/);
      if (m) resolve(m[1]);
    });
    child.on("exit", (code) => reject(new Error(`cdpr-tune serve exited with ${code}`)));
  });
  return { child, url, dir };
}

async function apiGet(url, p) {
  const r = await fetch(url + p, { headers: token ? { Authorization: "Bearer " + token } : {} });
  assert.ok(r.ok, `${p}: ${r.status}`);
  return r.json();
}

async function shot(name, p = page) {
  if (!shots) return;
  mkdirSync(shots, { recursive: true });
  await p.screenshot({ path: path.join(shots, name + ".png"), fullPage: true });
}

// axe-core (from npm) on the page as it is: no violation of the serious or critical kinds.
const axeSource = readFileSync(path.resolve("node_modules/axe-core/axe.min.js"), "utf8");
async function accessible(what, p = page) {
  // (evaluated, not a script tag: the page's Content-Security-Policy rightly refuses inline scripts)
  if (!(await p.evaluate(() => typeof window.axe !== "undefined"))) await p.evaluate(axeSource);
  const violations = await p.evaluate(async () => (await window.axe.run(document, { resultTypes: ["violations"] })).violations
    .filter((v) => v.impact === "serious" || v.impact === "critical")
    .map((v) => `${v.id} (${v.impact}): ${v.nodes.slice(0, 3).map((n) => n.target.join(" ")).join("; ")}`));
  assert.deepEqual(violations, [], `${what}: axe-core finds ${violations.join(" | ")}`);
}

// What a download holds (the page builds it in the browser or fetches it).
async function downloaded(selector) {
  const [d] = await Promise.all([page.waitForEvent("download"), page.click(selector)]);
  const file = await d.path();
  return { name: d.suggestedFilename(), text: readFileSync(file, "utf8") };
}

// The form's algorithm boxes: exactly these ticked.
async function pickAlgorithms(names) {
  for (const box of await page.$$(".algos input")) {
    const name = await box.getAttribute("value");
    if ((await box.isChecked()) !== names.includes(name)) await box.click();
  }
}

// The page fits its width: nothing scrolls sideways but what sits in a scroll box.
async function fitsWidth(what, p = page) {
  const width = await p.evaluate(() => document.documentElement.scrollWidth);
  const viewport = p.viewportSize().width;
  assert.ok(width <= viewport, `${what}: the page is ${width} px wide at ${viewport} px`);
}

// A fresh submit form (a reload: the form keeps what was typed into its editor while the page lives).
async function openSubmit() {
  await page.goto(base + "/#/submit");
  await page.reload();
  await page.waitForSelector("#document");
}

// A small job through the form: the population and iterations fields, and a 2 s simulation typed
// into the JSON editor.
async function fillSmallJob({ population = 8, iterations = 12, seconds = 2 } = {}) {
  await page.fill("#population", String(population));
  await page.dispatchEvent("#population", "change");
  await page.fill("#iterations", String(iterations));
  await page.dispatchEvent("#iterations", "change");
  const doc = JSON.parse(await page.inputValue("#document"));
  doc.simulation = { duration: seconds };
  await page.fill("#document", JSON.stringify(doc, null, 2));
}

before(async () => {
  ({ child: server, url: base } = await startServer(["--threads", "2"]));
  // SwiftShader: WebGL for the 3-D view without a GPU.
  browser = await chromium.launch({ executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
    args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"] });
  page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
});

after(async () => {
  await browser?.close();
  server?.kill("SIGTERM");
});

test("the landing page lists jobs, offline, in under 1 MB", async () => {
  const external = [];
  page.on("request", (r) => { if (!r.url().startsWith(base) && !r.url().startsWith("data:")) external.push(r.url()); });
  await page.goto(base + "/");
  await page.waitForSelector("h1:text('Jobs')");
  await page.waitForSelector("#jobs-empty:not([hidden])");
  // Every byte the page loaded (the page, its script and stylesheet), as the browser counted them.
  const bytes = await page.evaluate(() => [...performance.getEntriesByType("navigation"), ...performance.getEntriesByType("resource")]
    .reduce((sum, e) => sum + e.decodedBodySize, 0));
  assert.deepEqual(external, [], "nothing is loaded from another origin");
  assert.ok(bytes > 100_000 && bytes < 1_000_000, `first load ${bytes} bytes`);
  page.removeAllListeners("request");
  await shot("jobs-empty");
});

test("a job submitted from the form converges live and shows its gains and tensions", async () => {
  await openSubmit();
  await fillSmallJob();
  await page.click("#submit");
  await page.waitForURL(/#\/jobs\/[^/]+$/);
  await page.waitForSelector("[data-status='succeeded']", { timeout: 120_000 });
  await page.waitForSelector("#convergence[data-points='12'] canvas");
  await page.waitForSelector("#best-cost");
  const groups = await page.$$eval("#gains > tbody > tr > th", (ths) => ths.map((t) => t.textContent));
  assert.deepEqual(groups, ["v", "w"]);
  assert.equal((await page.$$("#gains table.matrix tr")).length, 6, "two 3 × 3 matrices");
  await page.waitForSelector("#plot-tensions[data-cables='4'] canvas", { timeout: 60_000 });
  await page.waitForSelector("#plot-x canvas");
  await page.waitForSelector("#frame-3d[data-ready='1'] canvas", { timeout: 30_000 });
  await shot("job");
  const id = page.url().split("/").pop();
  const job = await apiGet(base, "/v1/jobs/" + id);
  // Its own title, its heading focused; the convergence plot names its quantity and unit and hugs the data.
  assert.equal(await page.title(), `Job ${id} · cdpr-tune`);
  assert.equal(await page.evaluate(() => document.activeElement.tagName), "H1");
  assert.deepEqual(await page.evaluate(() => document.querySelector("#convergence").plot.axes.map((a) => a.label)), ["evaluations", "ITAE [m·s²]"]);
  const [lo, hi, first, last] = await page.evaluate(() => { const u = document.querySelector("#convergence").plot; const y = u.data[1]; return [u.scales.y.min, u.scales.y.max, y[0], y[y.length - 1]]; });
  assert.ok(lo <= last && hi >= first && lo > last - (first - last) * 0.2 && hi < first + (first - last) * 0.2, `y from ${lo} to ${hi} for data ${last}..${first}`);
  assert.equal(await page.$eval("#plot-x .u-legend th", (t) => getComputedStyle(t).textTransform), "none", "legends as written, not upper-cased");
  // Hover: the legend shows the value under the cursor.
  const box = await page.$eval("#convergence .u-over", (o) => { const r = o.getBoundingClientRect(); return [r.x, r.y, r.width, r.height]; });
  await page.mouse.move(box[0] + box[2] * 0.5, box[1] + box[3] * 0.5);
  const hovered = await page.$$eval("#convergence .u-legend .u-value", (vs) => vs.map((v) => v.textContent));
  assert.ok(hovered.every((v) => v !== "—" && v !== ""), hovered.join(", "));
  // A gain on its bound is flagged exactly when the result says so.
  assert.equal(!!(await page.$("#at-bounds")), job.result.at_bounds.length > 0);
  // Downloads: the gains, the whole result, the time series.
  const gains = await downloaded("#download-gains");
  assert.deepEqual(JSON.parse(gains.text).controller, job.result.best_controller);
  const result = await downloaded("#download-result");
  assert.equal(JSON.parse(result.text).result.best_cost, job.result.best_cost);
  const series = await downloaded("#download-series");
  assert.match(series.text.split("\n")[0], /^t,.*\bx,y,z,x_d,y_d,z_d,T1,T2,T3,T4$/);
  const lines = series.text.trim().split("\n"), width = lines[0].split(",").length;
  assert.ok(lines.length > 100 && lines.every((l) => l.split(",").length === width), "one full row per sample");
  await accessible("a job");
  // Candidates: every one stored, in every view, sortable, filterable, downloadable.
  await page.click("#tab-candidates");
  await page.waitForSelector("#candidate-table tbody tr");
  assert.equal(await page.$$eval("#importance g.importance", (g) => g.length), 6);
  const shares = await page.$$eval("#importance g.importance", (g) => g.map((x) => +x.dataset.share));
  assert.ok(Math.abs(shares.reduce((a, b) => a + b, 0) - 1) < 1e-9 || shares.every((x) => x === 0));
  assert.equal(await page.$$eval("#slices .slice canvas", (c) => c.length), 6);
  assert.ok(await page.$("#parallel"));
  assert.equal(await page.$eval("#history", (h) => h.plot.data[0].length), 8 * 12);
  assert.match(await page.textContent("#page-info"), /^96 candidates · page 1 of 2$/);
  const costs = await page.$$eval("#candidate-table tbody tr td:nth-child(3)", (tds) => tds.map((t) => +t.textContent));
  assert.deepEqual(costs, [...costs].sort((a, b) => a - b), "sorted by cost");
  assert.equal(costs[0], +job.result.best_cost.toPrecision(5));
  await page.click("#candidate-table button.sort[data-column='0']");
  assert.equal(await page.textContent("#candidate-table tbody tr:first-child td:first-child"), "1");
  await page.fill("#filter-iteration", "12");
  assert.match(await page.textContent("#page-info"), /^8 candidates/);
  await page.fill("#filter-iteration", "");
  // A candidate picked: its metrics, simulated again by the service (the best: the result's).
  await page.click("#candidate-table button.sort[data-column='2']");  // by cost again
  await page.click("#candidate-table tbody tr:first-child button.pick");
  await page.waitForSelector("#candidate-detail table.metrics");
  const shown = (v, digits = 4) => (Math.abs(v) >= 1e4 || Math.abs(v) < 1e-3 ? v.toExponential(digits - 1) : v.toPrecision(digits));  // the page's num()
  assert.match(await page.textContent("#candidate-heading"), new RegExp(`cost ${shown(job.result.best_cost, 8)}$`));
  assert.equal(await page.textContent("#candidate-detail table.metrics tbody td:nth-child(2)"), shown(job.result.metrics[0].metrics.itae));
  const csv = await downloaded("#download-candidates");
  const rows = csv.text.trim().split("\n");
  assert.equal(rows[0], "evaluation,iteration,cost,v1,v2,v3,w1,w2,w3");
  assert.equal(rows.length, 97);
  const stored = await apiGet(base, `/v1/jobs/${id}/candidates?page_size=1`);
  assert.deepEqual(rows[1].split(",").map(Number), [1, 1, stored.candidates[0].cost, ...stored.candidates[0].x], "exact values");
  await shot("job-candidates");
  await accessible("the candidates");
  // The workspace of its frame, as the service maps it.
  await page.click("#tab-workspace");
  await page.waitForFunction(() => { const i = document.querySelector("#workspace-slices"); return i && i.complete && i.naturalWidth > 0; }, null, { timeout: 60_000 });
  assert.match(await page.textContent("#workspace-summary"), /% of [\d,]+ grid points/);
  await shot("job-workspace");
  await accessible("the workspace");
  // The jobs list has it, finished, with a full bar, named by what it runs.
  await page.goto(base + "/#/");
  await page.waitForSelector("#jobs tbody tr [data-status='succeeded']");
  assert.match(await page.textContent(`#jobs tr[data-id='${id}'] td:nth-child(2)`), /^optimize: da · paper frame · 8 × 12$/);
  await shot("jobs");
  await accessible("the jobs list");
});

// A rigid platform (model.md §9) from the form's preset list: 12 gains as two 6 × 6 matrices, the
// orientation's metrics and error plot, the platform drawn in 3-D on its 8 cables.
test("a rigid-platform preset tunes 12 gains and shows its orientation", async () => {
  await openSubmit();
  const option = await page.$$eval("#preset option", (os) => os.map((o) => [o.value, o.textContent]).find(([, t]) => t.startsWith("Rigid platform cogiro")));
  assert.ok(option, "the form offers the CoGiRo platform preset");
  await page.selectOption("#preset", option[0]);
  await page.dispatchEvent("#preset", "change");
  await fillSmallJob({ population: 6, iterations: 3, seconds: 1 });
  await page.click("#submit");
  await page.waitForURL(/#\/jobs\/[^/]+$/);
  await page.waitForSelector("[data-status='succeeded']", { timeout: 120_000 });
  assert.equal((await page.$$("#gains table.matrix tr")).length, 12, "two 6 × 6 matrices");
  const heads = await page.$$eval("table.metrics th", (ths) => ths.map((t) => t.textContent));
  assert.ok(heads.includes("ITAE θ [rad·s²]"), heads.join(", "));
  await page.waitForSelector("#plot-theta canvas", { timeout: 60_000 });
  await page.waitForSelector("#plot-tensions[data-cables='8'] canvas");
  await page.waitForSelector("#frame-3d[data-ready='1'] canvas", { timeout: 30_000 });
  await shot("platform-job");
});

// The paper's job as a new user submits it (the form's defaults: DA 100 × 250, scenario one): the
// page stays responsive while its 250 iterations stream in, a reload halfway resumes the curve
// (Last-Event-ID) without losing or repeating a point, and it ends with the gains.
test("the paper's job streams 250 iterations into a responsive page, across a reload", async () => {
  await openSubmit();
  await page.click("#submit");
  await page.waitForURL(/#\/jobs\/[^/]+$/);
  let worst = 0, samples = 0, reloaded = false;
  const deadline = Date.now() + 180_000;
  for (;;) {
    const lag = await page.evaluate(() => new Promise((r) => { const t0 = performance.now(); setTimeout(() => r(performance.now() - t0), 0); }));
    worst = Math.max(worst, lag);
    ++samples;
    if (await page.$("[data-status='succeeded'], [data-status='failed'], [data-status='cancelled']")) break;
    const shown = +(await page.getAttribute("#convergence", "data-points").catch(() => "0"));
    if (!reloaded && shown >= 60) {
      await page.reload();
      await page.waitForSelector("#convergence[data-points]");
      reloaded = true;
    }
    assert.ok(Date.now() < deadline, "the job did not finish in 3 minutes");
    await new Promise((r) => setTimeout(r, 100));
  }
  await page.waitForSelector("[data-status='succeeded']");
  await page.waitForSelector("#convergence[data-points='250']");
  await page.waitForSelector("#best-cost");
  assert.ok(reloaded, "the page was reloaded while the job ran");
  assert.ok(samples > 5, "the job ran long enough to be watched");
  // Two cores run the job and the browser: a generous bound, still far from a frozen page.
  assert.ok(worst < 500, `the page's event loop waited ${worst.toFixed(0)} ms at worst`);
});

test("two clicks on submit start one job (Idempotency-Key)", async () => {
  const before = (await apiGet(base, "/v1/jobs")).jobs.length;
  await openSubmit();
  await fillSmallJob({ population: 6, iterations: 3, seconds: 1 });
  const answers = [];
  page.on("response", (r) => { if (r.url().endsWith("/v1/jobs") && r.request().method() === "POST") answers.push(r.status()); });
  await page.evaluate(() => { const b = document.getElementById("submit"); b.click(); b.disabled = false; b.click(); });
  await page.waitForURL(/#\/jobs\/[^/]+$/);
  await page.waitForSelector("[data-status='succeeded']", { timeout: 120_000 });
  page.removeAllListeners("response");
  assert.equal((await apiGet(base, "/v1/jobs")).jobs.length, before + 1);
  assert.equal(answers.length, 2, "both clicks reached the service");
  assert.deepEqual(answers.sort(), [200, 202], "the second got the first one's job");
});

test("a 400 is shown at the field it names", async () => {
  await openSubmit();
  await page.fill("#population", "1");
  await page.dispatchEvent("#population", "change");
  await page.click("#submit");
  await page.waitForSelector(".error[data-error-field='optimizer.population']");
  assert.ok(await page.$eval("#population", (e) => e.classList.contains("invalid")));
  // A field only the editor has: its key is selected in the editor.
  await page.fill("#population", "8");
  await page.dispatchEvent("#population", "change");
  const doc = JSON.parse(await page.inputValue("#document"));
  doc.plant = { mass: -1 };
  await page.fill("#document", JSON.stringify(doc, null, 2));
  await page.click("#submit");
  await page.waitForSelector(".error[data-error-field='plant.mass']");
  assert.equal(await page.$eval("#document", (e) => e.dataset.invalidField), "plant.mass");
  const selected = await page.$eval("#document", (e) => e.value.slice(e.selectionStart, e.selectionEnd));
  assert.equal(selected, '"mass"');
  await shot("submit-error");
});

test("a small compare shows one box per algorithm, the table and the CSV", async () => {
  await openSubmit();
  await page.selectOption("#kind", "compare");
  await page.dispatchEvent("#kind", "change");
  await pickAlgorithms(["da", "pso", "random"]);
  await page.fill("#seeds", "2");
  await page.dispatchEvent("#seeds", "change");
  await fillSmallJob({ population: 6, iterations: 4, seconds: 1 });
  await page.click("#submit");
  await page.waitForURL(/#\/jobs\/[^/]+$/);
  await page.waitForSelector("[data-status='succeeded']", { timeout: 120_000 });
  await page.waitForSelector("#boxes svg");
  assert.equal((await page.$$("#boxes g.box")).length, 3);
  assert.equal((await page.$$("#compare-table tbody tr")).length, 3);
  const [download] = await Promise.all([page.waitForEvent("download"), page.click("#csv")]);
  assert.match(download.suggestedFilename(), /^compare-.*\.csv$/);
  // Sorted by median, the winner marked; its best run's gains one click away (the same bits again).
  const id = page.url().split("/").pop();
  const result = (await apiGet(base, "/v1/jobs/" + id)).result;
  const medians = result.algorithms.map((a) => a.median).sort((a, b) => a - b);
  const shown = await page.$$eval("#compare-table tbody tr", (trs) => trs.map((t) => t.dataset.algorithm));
  assert.deepEqual(shown, result.algorithms.slice().sort((a, b) => a.median - b.median).map((a) => a.algorithm));
  assert.equal(await page.$eval("#compare-table tbody tr.winner", (t) => t.dataset.algorithm), shown[0]);
  assert.equal(result.algorithms.find((a) => a.algorithm === shown[0]).median, medians[0]);
  await shot("compare");
  await accessible("a comparison");
  // Each run's improvements of its best, as stored.
  const improvements = (await downloaded("#download-improvements")).text.trim().split("\n");
  assert.match(improvements[0], /^algorithm,seed,evaluation,cost,v1,v2,v3,w1,w2,w3$/);
  assert.equal(improvements.length - 1, (await apiGet(base, `/v1/jobs/${id}/candidates`)).stored);
  assert.ok(["da", "pso", "random"].every((a) => improvements.some((l) => l.startsWith(a + ","))));
  const winner = result.algorithms.find((a) => a.algorithm === shown[0]);
  await page.click("#winner-gains");
  await page.waitForURL((u) => !u.href.endsWith(id));
  await page.waitForSelector("[data-status='succeeded']", { timeout: 120_000 });
  await page.waitForSelector("#best-cost");
  const rerun = (await apiGet(base, "/v1/jobs/" + page.url().split("/").pop())).result;
  assert.equal(rerun.algorithm, winner.algorithm);
  assert.equal(rerun.best_cost, Math.min(...winner.final_costs), "the winner's best run, bit for bit");
});

test("a benchmark job from the form draws its runtime ECDFs", async () => {
  await openSubmit();
  await page.selectOption("#kind", "benchmark");
  await page.dispatchEvent("#kind", "change");
  await pickAlgorithms(["da", "random"]);
  for (const [id, value] of [["#bench-dims", "2,3"], ["#bench-instances", "1-2"], ["#bench-budget", "30"]]) {
    await page.fill(id, value);
    await page.dispatchEvent(id, "change");
  }
  const doc = JSON.parse(await page.inputValue("#document"));
  assert.deepEqual(doc, { kind: "benchmark", suite: "bbob", algorithms: ["da", "random"], dims: [2, 3], instances: [1, 2], budget_per_dim: 30 });
  assert.match(await page.textContent("#budget"), /^Budget: 14,400 evaluations/);  // 2 × 24 × 2 × (2 + 3) × 30
  await page.click("#submit");
  await page.waitForURL(/#\/jobs\/[^/]+$/);
  await page.waitForSelector("[data-status='succeeded']", { timeout: 120_000 });
  await page.waitForSelector("#ecdf-3 canvas");
  assert.equal(await page.$$eval("#ecdfs canvas", (c) => c.length) >= 2, true);
  assert.equal(await page.$$eval("#benchmark-table tbody tr", (r) => r.length), 2);
  const result = (await apiGet(base, "/v1/jobs/" + page.url().split("/").pop())).result;
  const da2 = result.ecdf.find((c) => c.algorithm === "da" && c.dim === 2 && c.group === "all");
  assert.equal(await page.textContent("#benchmark-table tr[data-algorithm='da'] td:nth-child(2)"), da2.y[da2.y.length - 1].toPrecision(3));
  await page.selectOption("#ecdf-group", "multi-modal");
  await page.dispatchEvent("#ecdf-group", "change");
  assert.equal(await page.evaluate(() => document.querySelector("#ecdf-2").plot.series.length), 3);
  assert.deepEqual(await page.evaluate(() => { const u = document.querySelector("#ecdf-2").plot; return [u.scales.y.min, u.scales.y.max]; }), [0, 1], "a share: 0 to 1");
  await shot("benchmark");
  await accessible("a benchmark");
});

test("the submit form describes each algorithm and estimates the budget", async () => {
  await openSubmit();
  assert.equal(await page.title(), "Submit a job · cdpr-tune");
  assert.equal(await page.evaluate(() => document.activeElement.tagName), "H1");
  assert.match(await page.textContent("#algorithm-about"), /dragonfly/i);
  await page.selectOption("#algorithm", "pso");
  await page.dispatchEvent("#algorithm", "change");
  assert.match(await page.textContent("#algorithm-about"), /swarm/i);
  assert.match(await page.textContent("#algorithm-about"), /early stop: exact/);
  // Early stop (optimizer.early_stop) writes into the document, only for an algorithm that takes it.
  await page.check("#early-stop");
  await page.dispatchEvent("#early-stop", "change");
  assert.equal(JSON.parse(await page.inputValue("#document")).optimizer.early_stop, true);
  await page.selectOption("#algorithm", "cmaes");
  await page.dispatchEvent("#algorithm", "change");
  assert.ok(await page.isDisabled("#early-stop"), "cmaes supplies no bound");
  assert.equal(JSON.parse(await page.inputValue("#document")).optimizer.early_stop, undefined);
  await page.selectOption("#algorithm", "pso");
  await page.dispatchEvent("#algorithm", "change");
  // The estimate uses the newest finished optimize job that ran over half a second (the paper's job, earlier).
  const timed = (await apiGet(base, "/v1/jobs?status=succeeded&page_size=20")).jobs.find((j) => j.kind === "optimize" && j.progress.elapsed_s > 0.5);
  assert.ok(timed, "an earlier test ran a timed job");
  assert.match(await page.textContent("#budget"), new RegExp(`^Budget: 25,000 evaluations \\(25,000 rollouts\\) · ≈ .* at the rate of job ${timed.id} `));
  await accessible("the submit form");
});

test("a job's name and description are kept with it and shown", async () => {
  await openSubmit();
  await fillSmallJob({ population: 6, iterations: 3, seconds: 1 });
  await page.fill("#job-name-input", "new pulleys");
  await page.dispatchEvent("#job-name-input", "change");
  await page.fill("#job-description", "frame B after the\npulley swap");
  await page.dispatchEvent("#job-description", "change");
  const doc = JSON.parse(await page.inputValue("#document"));
  assert.equal(doc.name, "new pulleys");
  await page.click("#submit");
  await page.waitForURL(/#\/jobs\/[^/]+$/);
  await page.waitForSelector("[data-status='succeeded']", { timeout: 120_000 });
  assert.match(await page.textContent("#job-name"), /^new pulleys · optimize: da/);
  assert.equal(await page.textContent("#job-description-text"), "frame B after the\npulley swap");
  assert.match(await page.title(), /^new pulleys \(job .+\) · cdpr-tune$/);
  // The series still simulates: the service fields stay out of /v1/simulate's document.
  await page.waitForSelector("#plot-tensions canvas", { timeout: 60_000 });
  await page.goto(base + "/#/");
  await page.fill("#search", "pulleys");
  await page.waitForFunction(() => document.querySelectorAll("#jobs tbody tr").length === 1);
  assert.match(await page.textContent("#jobs tbody tr td:nth-child(2)"), /^new pulleys/);
});

test("two jobs' curves overlay on one axis", async () => {
  await page.goto(base + "/#/");
  await page.reload();  // (a fresh list: the last test left a search in it)
  await page.waitForSelector("#jobs tbody tr [data-status='succeeded']");
  const boxes = page.locator("#jobs tbody input[data-select]");  // (locators: a poll may rebuild the rows)
  assert.ok((await boxes.count()) >= 2);
  assert.ok(await page.$("#overlay[disabled]"));
  await boxes.nth(0).check();
  await boxes.nth(1).check();
  await page.click("#overlay");
  await page.waitForSelector("#overlay-plot[data-jobs='2'] canvas");
  assert.equal(await page.evaluate(() => document.querySelector("#overlay-plot").plot.series.length), 3);
  await accessible("the overlay");
});

test("the job-document reference is served and linked", async () => {
  await openSubmit();
  assert.equal(await page.getAttribute("#document-about a", "href"), "#/reference");
  await page.goto(base + "/#/reference");
  await page.waitForSelector("#reference h2");
  assert.equal(await page.textContent("#reference h2"), "The job document");
  assert.ok((await page.$$("#reference pre code")).length >= 1);
  await accessible("the reference");
});

test("the jobs list names, sorts, searches and deletes (after a confirmation)", async () => {
  await page.goto(base + "/#/");
  await page.waitForSelector("#jobs tbody tr [data-status='succeeded']");
  const names = await page.$$eval("#jobs tbody tr td:nth-child(2)", (tds) => tds.map((t) => t.textContent));
  assert.ok(names.some((n) => n.startsWith("compare: 3 algorithms × 2 seeds")), names.join(" | "));
  await page.fill("#search", "compare");
  assert.ok((await page.$$eval("#jobs tbody tr td:nth-child(2)", (tds) => tds.map((t) => t.textContent))).every((n) => n.startsWith("compare")));
  await page.fill("#search", "no such job anywhere");
  await page.waitForSelector("#jobs-nomatch:not([hidden])");
  assert.ok(await page.$("#jobs-empty[hidden]"), "not 'no jobs yet' when a filter matches nothing");
  await page.fill("#search", "");
  await page.click("#jobs button.sort[data-key='best']");
  const best = await page.$$eval("#jobs tbody tr td:nth-child(5)", (tds) => tds.map((t) => t.textContent).filter((t) => t !== "—").map(Number));
  assert.deepEqual(best, [...best].sort((a, b) => a - b));
  const before = await page.$$eval("#jobs tbody tr", (r) => r.length);
  const victim = await page.$eval("#jobs tbody [data-delete]", (b) => b.dataset.delete);
  const dismissed = new Promise((resolve) => page.once("dialog", (d) => d.dismiss().then(resolve)));
  await page.click(`[data-delete='${victim}']`);
  await dismissed;
  await apiGet(base, "/v1/jobs/" + victim);  // dismissed: still there (a 404 fails here)
  assert.equal(await page.$$eval("#jobs tbody tr", (r) => r.length), before);
  page.once("dialog", (d) => d.accept());
  await page.click(`[data-delete='${victim}']`);
  await page.waitForSelector(`#jobs tr[data-id='${victim}']`, { state: "detached" });
});

test("every view fits a phone (390 px) and a desktop (1400 px), axe-core clean", async () => {
  const jobs = (await apiGet(base, "/v1/jobs?status=succeeded&page_size=100")).jobs;
  const optimize = jobs.find((j) => j.kind === "optimize").id, compare = jobs.find((j) => j.kind === "compare").id;
  const views = [["jobs", "#/", "#jobs tbody tr"], ["submit", "#/submit", "#document"], ["job", `#/jobs/${optimize}`, "#plot-tensions canvas"],
    ["compare", `#/jobs/${compare}`, "#boxes svg"]];
  for (const width of [390, 1400]) {
    const context = await browser.newContext({ viewport: { width, height: 900 } });
    const p = await context.newPage();
    for (const [name, hash, ready] of views) {
      await p.goto(base + "/" + hash);
      await p.waitForSelector(ready, { timeout: 60_000 });
      await p.waitForTimeout(300);
      await fitsWidth(`${name} at ${width} px`, p);
      await accessible(`${name} at ${width} px`, p);
      await shot(`${name}-${width}`, p);
      if (name === "job") {
        await p.click("#tab-candidates");
        await p.waitForSelector("#candidate-table tbody tr");
        await fitsWidth(`candidates at ${width} px`, p);
        await accessible(`candidates at ${width} px`, p);
        await shot(`candidates-${width}`, p);
      }
    }
    await context.close();
  }
});

test("without JavaScript the page says so", async () => {
  const context = await browser.newContext({ javaScriptEnabled: false });
  const p = await context.newPage();
  await p.goto(base + "/");
  assert.match(await p.textContent("main"), /needs JavaScript/);
  assert.equal(await p.isVisible("#loading"), false);
  await context.close();
});

test("the header tells up from down and a view recovers when the service is back", async () => {
  const first = await startServer(["--threads", "1"]);
  const port = new URL(first.url).port;
  const context = await browser.newContext();
  const p = await context.newPage();
  try {
    await p.goto(first.url + "/");
    await p.waitForSelector("#service-status[data-state='up']");
    first.child.kill("SIGKILL");
    await p.waitForSelector("#service-status[data-state='down']", { timeout: 15_000 });
    await p.waitForSelector("#jobs-error .error", { timeout: 15_000 });
    assert.match(await p.textContent("#jobs-error"), /connection lost — retrying/);
    const again = spawn(binary, ["serve", "--listen", `127.0.0.1:${port}`, "--data-dir", first.dir, "--threads", "1"], { stdio: "ignore" });
    try {
      await p.waitForSelector("#service-status[data-state='up']", { timeout: 20_000 });
      await p.waitForFunction(() => document.querySelector("#jobs-error").textContent === "", null, { timeout: 10_000 });
    } finally {
      again.kill("SIGTERM");
    }
  } finally {
    await context.close();
    first.child.kill("SIGKILL");
  }
});

test("with --token-file the page asks for the token once", async () => {
  const dir = mkdtempSync(path.join(tmpdir(), "cdpr-token-"));
  writeFileSync(path.join(dir, "token"), "s3cret\n");
  const guarded = await startServer(["--token-file", path.join(dir, "token")]);
  try {
    const context = await browser.newContext();
    const p = await context.newPage();
    await p.goto(guarded.url + "/");
    await p.waitForSelector("#token-dialog[open]");
    await p.fill("#token-input", "s3cret");
    await p.click("#token-ok");
    await p.waitForSelector("#jobs-empty:not([hidden])");
    await p.reload();  // the same session: no second question
    await p.waitForSelector("#jobs-empty:not([hidden])");
    assert.equal(await p.$("#token-dialog[open]"), null);
    await context.close();
  } finally {
    guarded.child.kill("SIGTERM");
  }
});
