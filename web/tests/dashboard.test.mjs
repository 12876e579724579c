// The dashboard in a real browser: Debian's chromium driven by playwright-core, against a real
// `cdpr-tune serve` on loopback. Run by ctest (Dashboard.Browser) or `npm test` in web/.
// CDPR_TUNE_BINARY: the binary (default ../build/cdpr-tune); CHROMIUM: the browser (/usr/bin/chromium);
// CDPR_DASHBOARD_SCREENSHOTS: a folder for a screenshot of each view (results/dashboard/).
import { after, before, test } from "node:test";
import assert from "node:assert/strict";
import { spawn } from "node:child_process";
import { mkdirSync, mkdtempSync, writeFileSync } from "node:fs";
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

async function shot(name) {
  if (!shots) return;
  mkdirSync(shots, { recursive: true });
  await page.screenshot({ path: path.join(shots, name + ".png"), fullPage: true });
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
  // The jobs list has it, finished, with a full bar.
  await page.goto(base + "/#/");
  await page.waitForSelector("#jobs tbody tr [data-status='succeeded']");
  await shot("jobs");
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
  assert.ok(heads.includes("itae_orientation"), heads.join(", "));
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
  for (const box of await page.$$(".algos input")) {
    const name = await box.getAttribute("value");
    if ((await box.isChecked()) !== ["da", "pso", "random"].includes(name)) await box.click();
  }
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
  await shot("compare");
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
