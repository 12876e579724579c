// The importance estimator (web/src/importance.js) against first-order indices known in closed form.
// Run by ctest (Dashboard.Importance) or `node --test tests/importance.test.mjs` in web/.
import { test } from "node:test";
import assert from "node:assert/strict";
import { importances } from "../src/importance.js";

// A seeded generator (mulberry32): the test is the same on every run.
function random(seed) {
  return () => {
    seed = (seed + 0x6d2b79f5) | 0;
    let t = Math.imul(seed ^ (seed >>> 15), 1 | seed);
    t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

function sample(n, d, seed) {
  const r = random(seed);
  return Array.from({ length: n }, () => Array.from({ length: d }, r));
}

test("a linear function: the indices are a_i² / Σ a_j² (x uniform)", () => {
  const a = [3, 1, 0, 2];  // Var(a_i x_i) = a_i² / 12: indices 9/14, 1/14, 0, 4/14
  const xs = sample(20000, 4, 1);
  const ys = xs.map((x) => x.reduce((s, v, i) => s + a[i] * v, 0));
  const got = importances(xs, ys, { bins: 20 });
  const exact = a.map((v) => (v * v) / 14);
  for (let i = 0; i < 4; ++i) assert.ok(Math.abs(got[i].omega2 - exact[i]) < 0.01, `x${i + 1}: ${got[i].omega2} vs ${exact[i]}`);
  assert.ok(Math.abs(got.reduce((s, o) => s + o.share, 0) - 1) < 1e-12);
});

test("the Ishigami function: S1 = 0.3139, S2 = 0.4424, S3 = 0 (its x3 acts only with x1)", () => {
  // f = sin x1 + 7 sin² x2 + 0.1 x3⁴ sin x1 on [−π, π]³; first-order indices in closed form
  // (Ishigami & Homma 1990; Saltelli et al. 2008, a = 7, b = 0.1).
  const xs = sample(40000, 3, 7).map((x) => x.map((v) => Math.PI * (2 * v - 1)));
  const ys = xs.map(([x1, x2, x3]) => Math.sin(x1) + 7 * Math.sin(x2) ** 2 + 0.1 * x3 ** 4 * Math.sin(x1));
  const got = importances(xs, ys, { bins: 25 });
  const exact = [0.3139, 0.4424, 0];
  for (let i = 0; i < 3; ++i) assert.ok(Math.abs(got[i].omega2 - exact[i]) < 0.02, `x${i + 1}: ${got[i].omega2} vs ${exact[i]}`);
});

test("noise explains nothing; too few or no finite values give zeros, never NaN", () => {
  const xs = sample(5000, 2, 3), r = random(11);
  const ys = xs.map(() => r());
  for (const o of importances(xs, ys)) assert.ok(o.omega2 < 0.005, String(o.omega2));
  assert.deepEqual(importances(xs.slice(0, 5), ys.slice(0, 5)).map((o) => o.share), [0, 0]);
  assert.deepEqual(importances(xs, xs.map(() => NaN)).map((o) => o.omega2), [0, 0]);
  assert.deepEqual(importances(xs, xs.map(() => 1)).map((o) => o.omega2), [0, 0]);
});
