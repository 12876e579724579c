// Parameter importance from a job's candidates (issue 28): for each parameter, the share of the
// cost's variance that its value alone explains, estimated by a one-way analysis of variance over
// equal-count bins of the parameter (ω², Hays 1963):
//
//   ω²_i = (SS_between − (B − 1) · MS_within) / (SS_total + MS_within),  clamped at 0,
//
// an estimate of the first-order (Sobol) index Var(E[y | x_i]) / Var(y) that corrects the positive
// bias of the plain between-bin share (η²) for finite samples. The dashboard passes log10(cost) as y
// (costs span decades). Unlike Optuna's fANOVA (a random forest's functional ANOVA) it sees no
// interactions, and like it, it describes the candidates an optimizer chose to evaluate, which crowd
// near its optimum, not the box as a whole. Pure: tested in web/tests/importance.test.mjs on
// functions whose first-order indices are known in closed form.

/**
 * xs: candidates (arrays of d values), ys: their values (finite numbers; others are skipped).
 * Returns [{index, omega2, share}] in parameter order; share = ω² over the sum of all ω² (0 when none explains anything).
 */
export function importances(xs, ys, { bins = 10 } = {}) {
  const rows = [];
  for (let k = 0; k < xs.length; ++k) if (Number.isFinite(ys[k]) && xs[k] && xs[k].every(Number.isFinite)) rows.push(k);
  const n = rows.length, d = xs.length && xs[0] ? xs[0].length : 0;
  const out = Array.from({ length: d }, (_, index) => ({ index, omega2: 0, share: 0 }));
  if (n < 2 * bins) return out;  // too few to bin
  let mean = 0;
  for (const k of rows) mean += ys[k];
  mean /= n;
  let total = 0;
  for (const k of rows) total += (ys[k] - mean) ** 2;
  if (!(total > 0)) return out;
  for (let i = 0; i < d; ++i) {
    // Equal-count bins of x_i; ties stay in one bin (a parameter that barely moves is one bin).
    const order = rows.slice().sort((a, b) => xs[a][i] - xs[b][i]);
    const groups = [];
    let start = 0;
    for (let b = 1; b <= bins && start < n; ++b) {
      let end = Math.max(start + 1, Math.round((b * n) / bins));
      while (end < n && xs[order[end]][i] === xs[order[end - 1]][i]) ++end;
      if (b === bins) end = n;
      groups.push(order.slice(start, end));
      start = end;
    }
    const B = groups.length;
    if (B < 2) continue;
    let between = 0;
    for (const g of groups) {
      let m = 0;
      for (const k of g) m += ys[k];
      m /= g.length;
      between += g.length * (m - mean) ** 2;
    }
    const within = (total - between) / (n - B);
    out[i].omega2 = Math.max(0, (between - (B - 1) * within) / (total + within));
  }
  const sum = out.reduce((s, o) => s + o.omega2, 0);
  for (const o of out) o.share = sum > 0 ? o.omega2 / sum : 0;
  return out;
}
