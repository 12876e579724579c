// COCO's noiseless bbob suite, written from Hansen, Finck, Ros, Auger (2009), "Real-Parameter Black-Box
// Optimization Benchmarking 2009: Noiseless Functions Definitions" (INRIA RR-6829), and from COCO's own
// definitions (github.com/numbbo/coco, code-experiments/src: suite_bbob.c, suite_bbob_legacy_code.c,
// f_*.c and the transform_*.c they compose), which fix what the document leaves open: the order of the
// transformations, which seed feeds which rotation, and COCO's departures from the document (noted
// where they occur). Every instance constant comes from COCO's 2009 generator, so f(x) is COCO's value
// (tests/optimizer/data/bbob_coco_values.csv holds values COCO published).
//
// Notation: z = x − x_opt; R = rotation(rseed + 10⁶), Q = rotation(rseed) (COCO's rot1, rot2);
// Λ^α = diag(α^(½·i/(d−1))); f_pen(x) = Σ max(0, |x_i| − 5)².
#include "optimizer/bbob.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <stdexcept>
#include <string>

namespace cdpr::opt {

namespace {

using Vec = std::array<double, kBbobMaxDimension>;
using Matrix = std::vector<double>;  // d × d, row-major
constexpr double kPi = std::numbers::pi;

// ---- COCO's 2009 instance generator (suite_bbob_legacy_code.c) ----

// bbob2009_unif: n uniforms in (0, 1] from Park–Miller's minimal standard generator (16807 mod 2³¹ − 1,
// Schrage's factorisation) through a 32-entry Bays–Durham shuffle table filled by the last 32 of 40
// warm-up draws; |seed| is used, and at least 1.
std::vector<double> unif(std::size_t n, std::int64_t seed) {
  std::int64_t state = std::max<std::int64_t>(seed < 0 ? -seed : seed, 1);
  const auto step = [&state] {
    const std::int64_t hi = state / 127773;
    state = 16807 * (state - hi * 127773) - 2836 * hi;
    if (state < 0) state += 2147483647;
  };
  std::array<std::int64_t, 32> table{};
  for (int i = 39; i >= 0; --i) {
    step();
    if (i < 32) table[i] = state;
  }
  std::int64_t last = table[0];
  std::vector<double> r(n);
  for (double& v : r) {
    step();
    const std::int64_t slot = last / 67108865;
    last = table[slot];
    table[slot] = state;
    v = static_cast<double>(last) / 2.147483647e9;
    if (v == 0.0) v = 1e-99;
  }
  return r;
}

// bbob2009_gauss: Box–Muller on 2n uniforms, g_i from u_i and u_{n+i}; an exact 0 becomes 1e-99.
std::vector<double> gauss(std::size_t n, std::int64_t seed) {
  const std::vector<double> u = unif(2 * n, seed);
  std::vector<double> g(n);
  for (std::size_t i = 0; i < n; ++i) {
    g[i] = std::sqrt(-2 * std::log(u[i])) * std::cos(2 * kPi * u[n + i]);
    if (g[i] == 0.0) g[i] = 1e-99;
  }
  return g;
}

// bbob2009_compute_rotation: d² Gaussians laid out column by column (B[i][j] = g[j·d + i]), then
// Gram–Schmidt over the columns in order.
Matrix rotation(int d, std::int64_t seed) {
  const std::vector<double> g = gauss(static_cast<std::size_t>(d) * d, seed);
  Matrix B(static_cast<std::size_t>(d) * d);
  const auto at = [&B, d](int row, int col) -> double& { return B[static_cast<std::size_t>(row) * d + col]; };
  for (int i = 0; i < d; ++i)
    for (int j = 0; j < d; ++j) at(i, j) = g[static_cast<std::size_t>(j) * d + i];
  for (int i = 0; i < d; ++i) {
    for (int j = 0; j < i; ++j) {
      double prod = 0;
      for (int k = 0; k < d; ++k) prod += at(k, i) * at(k, j);
      for (int k = 0; k < d; ++k) at(k, i) -= prod * at(k, j);
    }
    double prod = 0;
    for (int k = 0; k < d; ++k) prod += at(k, i) * at(k, i);
    for (int k = 0; k < d; ++k) at(k, i) /= std::sqrt(prod);
  }
  return B;
}

// bbob2009_compute_xopt: x_opt,i = 8·⌊10⁴·u_i⌋/10⁴ − 4 on a 10⁻⁴ grid in [−4, 4); an exact 0 becomes −10⁻⁵.
std::vector<double> compute_xopt(int d, std::int64_t seed) {
  std::vector<double> x = unif(d, seed);
  for (double& v : x) {
    v = 8 * std::floor(1e4 * v) / 1e4 - 4;
    if (v == 0.0) v = -1e-5;
  }
  return x;
}

// bbob2009_compute_fopt: round(100·g₁/g₂)/100 clipped to [−1000, 1000], g₁, g₂ Gaussians from seeds
// s + 10⁴·instance and that + 1, s the function number except f4 → 3 and f18 → 17 (so f4 shares f3's
// f_opt and f18 f17's).
double compute_fopt(int function, int instance) {
  const std::int64_t s = function == 4 ? 3 : function == 18 ? 17 : function;
  const std::int64_t seed = s + 10000 * static_cast<std::int64_t>(instance);
  const double g1 = gauss(1, seed)[0], g2 = gauss(1, seed + 1)[0];
  return std::min(1000.0, std::max(-1000.0, std::floor(100.0 * 100.0 * g1 / g2 + 0.5) / 100.0));
}

// i/(d − 1), the position of coordinate i on the conditioning scale.
double position(int i, int d) { return static_cast<double>(i) / (static_cast<double>(d) - 1.0); }

// R diag(base^(k/(d−1))) Q (COCO builds f6, f13, f15, f16, f23's matrices so, term by term).
Matrix compose(const Matrix& R, double base, const Matrix& Q, int d) {
  Matrix M(static_cast<std::size_t>(d) * d, 0.0);
  for (int i = 0; i < d; ++i)
    for (int j = 0; j < d; ++j) {
      double sum = 0.0;
      for (int k = 0; k < d; ++k)
        sum += R[static_cast<std::size_t>(i) * d + k] * std::pow(base, position(k, d)) * Q[static_cast<std::size_t>(k) * d + j];
      M[static_cast<std::size_t>(i) * d + j] = sum;
    }
  return M;
}

// ---- the transformations (document §0; COCO's transform_vars_*.c, transform_obj_*.c) ----

// T_osz (oscillation, document §0; transform_vars_oscillate.c, also transform_obj_oscillate.c): x̂ = log|x|,
// sign(x)·exp(x̂ + 0.049(sin c₁x̂ + sin c₂x̂)), c = (10, 7.9) for x > 0, (5.5, 3.1) for x < 0; computed as
// COCO does, through log|x|/0.1 and a power 0.1.
double t_osz(double x) {
  if (x > 0.0) {
    const double t = std::log(x) / 0.1;
    return std::pow(std::exp(t + 0.49 * (std::sin(t) + std::sin(0.79 * t))), 0.1);
  }
  if (x < 0.0) {
    const double t = std::log(-x) / 0.1;
    return -std::pow(std::exp(t + 0.49 * (std::sin(0.55 * t) + std::sin(0.31 * t))), 0.1);
  }
  return 0.0;
}

// T_asy^β (document §0; transform_vars_asymmetric.c): x_i^(1 + β·i/(d−1)·√x_i) where x_i > 0, in place.
void t_asy(double beta, double* x, int d) {
  for (int i = 0; i < d; ++i)
    if (x[i] > 0.0) x[i] = std::pow(x[i], 1.0 + (beta * i) / (static_cast<double>(d) - 1.0) * std::sqrt(x[i]));
}

// f_pen (document §0; transform_obj_penalize.c with COCO's box [−5, 5]): Σ max(0, |x_i| − 5)².
double f_pen(std::span<const double> x) {
  double p = 0.0;
  for (double v : x) {
    const double out = std::abs(v) - 5.0;
    if (out > 0.0) p += out * out;
  }
  return p;
}

// out = M·in (transform_vars_affine.c with b = 0).
void mul(const Matrix& M, const double* in, double* out, int d) {
  for (int i = 0; i < d; ++i) {
    const double* row = M.data() + static_cast<std::size_t>(i) * d;
    double sum = 0.0;
    for (int j = 0; j < d; ++j) sum += in[j] * row[j];
    out[i] = sum;
  }
}

// out = x − x_opt (transform_vars_shift.c).
void shift(std::span<const double> x, const std::vector<double>& xopt, double* out) {
  for (std::size_t i = 0; i < x.size(); ++i) out[i] = x[i] - xopt[i];
}

// out = M (x − x_opt), the first step of every rotated function; `scratch` holds x − x_opt.
void shift_and_map(const Matrix& M, std::span<const double> x, const std::vector<double>& xopt, double* scratch,
                   double* out) {
  shift(x, xopt, scratch);
  mul(M, scratch, out, static_cast<int>(x.size()));
}

// ---- the raw functions (f_*_raw in COCO), on the transformed z ----

// Rastrigin (f3, f4, f15): 10(d − Σ cos 2πz_i) + Σ z_i².
double rastrigin(const double* z, int d) {
  double sum_cos = 0.0, sum_sq = 0.0;
  for (int i = 0; i < d; ++i) {
    sum_cos += std::cos(2 * kPi * z[i]);
    sum_sq += z[i] * z[i];
  }
  return 10.0 * (static_cast<double>(d) - sum_cos) + sum_sq;
}

// Σ w_i z_i² (the ellipsoids: f2, f10 with w_i = 10^(6·i/(d−1)), f7 with 10^(2·i/(d−1))).
double weighted_squares(const std::vector<double>& w, const double* z, int d) {
  double sum = 0.0;
  for (int i = 0; i < d; ++i) sum += w[i] * z[i] * z[i];
  return sum;
}

// Rosenbrock (f8, f9): Σ 100(z_i² − z_{i+1})² + (z_i − 1)².
double rosenbrock(const double* z, int d) {
  double s1 = 0.0, s2 = 0.0;
  for (int i = 0; i + 1 < d; ++i) {
    const double a = z[i] * z[i] - z[i + 1], b = z[i] - 1.0;
    s1 += a * a;
    s2 += b * b;
  }
  return 100.0 * s1 + s2;
}

// Schaffers F7 (f17, f18): (1/(d−1) Σ √s_i + √s_i·sin²(50 s_i^0.2))², s_i = √(z_i² + z_{i+1}²), as
// COCO: s^0.25 (1 + sin²(50 s^0.1)) with s = z_i² + z_{i+1}².
double schaffers(const double* z, int d) {
  double sum = 0.0;
  for (int i = 0; i + 1 < d; ++i) {
    const double s = z[i] * z[i] + z[i + 1] * z[i + 1];
    sum += std::pow(s, 0.25) * (1.0 + std::pow(std::sin(50.0 * std::pow(s, 0.1)), 2.0));
  }
  return std::pow(sum / (static_cast<double>(d) - 1.0), 2.0);
}


// v_i = value(i) for i = 0..d−1: a per-coordinate constant.
template <class Value>
std::vector<double> per_coordinate(int d, Value&& value) {
  std::vector<double> v(d);
  for (int i = 0; i < d; ++i) v[i] = value(i);
  return v;
}

// Rosenbrock's scale max(1, √d/8) (f8, f9, f19): 1 for d ≤ 64.
double rosenbrock_scale(int d) { return std::max(1.0, std::sqrt(static_cast<double>(d)) / 8.0); }

// The ellipsoid weights 10^(6·i/(d−1)) (f2, f10).
std::vector<double> ellipsoid_weights(int d) {
  return per_coordinate(d, [d](int i) { return std::pow(1.0e6, position(i, d)); });
}

// ---- Gallagher's peaks (f21, f22; f_gallagher.c) ----

// ranks[k] = index of the k-th smallest
std::vector<std::size_t> ranks(const std::vector<double>& values) {
  std::vector<std::size_t> order(values.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t z) { return values[a] < values[z]; });
  return order;
}

// The P peaks' weights w_p and diagonals Λ_p (P × d). Conditions α_p: α_1 = 1000 (f22) or √1000 (f21, as
// COCO and the 2009 code; the document's α_1 = 1000), the others 1000^(π(p)/(P−2)) for a random permutation π.
void gallagher_conditions(int P, int d, std::int64_t rseed, double* w, double* scales) {
  const std::vector<std::size_t> perm = ranks(unif(P - 1, rseed));
  for (int p = 0; p < P; ++p) {
    const double alpha = p == 0 ? (P == 101 ? std::sqrt(1000.0) : 1000.0)
                                : std::pow(1000.0, static_cast<double>(perm[p - 1]) / static_cast<double>(P - 2));
    w[p] = p == 0 ? 10.0 : static_cast<double>(p - 1) / static_cast<double>(P - 2) * (9.1 - 1.1) + 1.1;
    const std::vector<std::size_t> axes = ranks(unif(d, rseed + 1000 * static_cast<std::int64_t>(p)));
    for (int j = 0; j < d; ++j)
      scales[static_cast<std::size_t>(p) * d + j] =
          std::pow(alpha, static_cast<double>(axes[j]) / static_cast<double>(d - 1) - 0.5);
  }
}

// Peak locations: y_p = Q (b·u_p − c), y_1 scaled by 0.8, u from one draw of P·d uniforms of rseed.
void gallagher_locations(const Matrix& Q, const std::vector<double>& u, double b, double c, int P, int d, double* y) {
  for (int i = 0; i < d; ++i)
    for (int p = 0; p < P; ++p) {
      double sum = 0.0;
      for (int k = 0; k < d; ++k)
        sum += Q[static_cast<std::size_t>(i) * d + k] * (b * u[static_cast<std::size_t>(p) * d + k] - c);
      y[static_cast<std::size_t>(p) * d + i] = p == 0 ? sum * 0.8 : sum;
    }
}

}  // namespace

// ---- f1..f24 ----
// Each Definition<F> holds f_F's set-up (rseed: its seed, from the constructor; each draws or builds its
// own x_opt and fills only the constants it reads) next to its evaluation, which is const, allocates
// nothing (its scratch is Vec on the stack) and so is safe from many threads.

// One row of the table: COCO's name, the set-up and the evaluation.
struct BbobFunction::Entry {
  const char* name;
  void (*set_up)(BbobFunction& f, std::int64_t rseed);
  double (*evaluate)(const BbobFunction& f, std::span<const double> x);
};

// f1 sphere: ‖z‖²
template <>
struct BbobFunction::Definition<1> {
  static void set_up(BbobFunction& f, std::int64_t rseed) { f.xopt_ = compute_xopt(f.dim_, rseed); }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    Vec a{};
    shift(x, f.xopt_, a.data());
    double sum = 0.0;
    for (int i = 0; i < f.dim_; ++i) sum += a[i] * a[i];
    return sum + f.fopt_;
  }
};

// f2 ellipsoid: Σ 10^(6i/(d−1)) z_i², z = T_osz(x − x_opt)
template <>
struct BbobFunction::Definition<2> {
  static void set_up(BbobFunction& f, std::int64_t rseed) {
    f.xopt_ = compute_xopt(f.dim_, rseed);
    f.lambda_ = ellipsoid_weights(f.dim_);
  }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    Vec a{};
    shift(x, f.xopt_, a.data());
    for (int i = 0; i < d; ++i) a[i] = t_osz(a[i]);
    return weighted_squares(f.lambda_, a.data(), d) + f.fopt_;
  }
};

// f3 Rastrigin: z = Λ^10 T_asy^0.2(T_osz(x − x_opt))
template <>
struct BbobFunction::Definition<3> {
  static void set_up(BbobFunction& f, std::int64_t rseed) {
    const int d = f.dim_;
    f.xopt_ = compute_xopt(d, rseed);
    f.lambda_ = per_coordinate(d, [d](int i) { return std::pow(10.0, 0.5 * i / (static_cast<double>(d) - 1.0)); });  // Λ^10
  }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    Vec a{};
    shift(x, f.xopt_, a.data());
    for (int i = 0; i < d; ++i) a[i] = t_osz(a[i]);
    t_asy(0.2, a.data(), d);
    for (int i = 0; i < d; ++i) a[i] *= f.lambda_[i];
    return rastrigin(a.data(), d) + f.fopt_;
  }
};

// f4 Büche-Rastrigin: z_i = s_i T_osz(x_i − x_opt,i), s_i = 10^(i/(2(d−1))), ×10 at even i (0-based) where positive; + 100 f_pen
template <>
struct BbobFunction::Definition<4> {
  // x_opt with its odd coordinates (1-based) made positive (in COCO's and the 2009 code, not the document)
  static void set_up(BbobFunction& f, std::int64_t rseed) {
    const int d = f.dim_;
    f.xopt_ = compute_xopt(d, rseed);
    for (int i = 0; i < d; i += 2) f.xopt_[i] = std::abs(f.xopt_[i]);
    f.lambda_ = per_coordinate(d, [d](int i) { return std::pow(std::sqrt(10.0), position(i, d)); });
  }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    Vec a{};
    shift(x, f.xopt_, a.data());
    for (int i = 0; i < d; ++i) {
      a[i] = t_osz(a[i]);
      double s = f.lambda_[i];
      if (a[i] > 0.0 && i % 2 == 0) s *= 10.0;
      a[i] *= s;
    }
    return rastrigin(a.data(), d) + f.fopt_ + 100.0 * f_pen(x);
  }
};

// f5 linear slope: Σ 5|s_i| − s_i z_i, z_i = x_i where x_i·x_opt,i < 5², else x_opt,i (x_opt = ±5)
template <>
struct BbobFunction::Definition<5> {
  // s_i = sign(x_opt,i)·10^(i/(d−1)); the optimum is the corner 5·sign(x_opt)
  static void set_up(BbobFunction& f, std::int64_t rseed) {
    const int d = f.dim_;
    const std::vector<double> signs = compute_xopt(d, rseed);
    f.xopt_best_ = per_coordinate(d, [&](int i) { return signs[i] < 0.0 ? -5.0 : 5.0; });
    f.xopt_ = f.xopt_best_;
    f.lambda_ = per_coordinate(d, [&](int i) {
      const double s = std::pow(std::sqrt(100.0), position(i, d));
      return f.xopt_best_[i] > 0.0 ? s : -s;
    });
  }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    double sum = 0.0;
    for (int i = 0; i < f.dim_; ++i)
      sum += 5.0 * std::abs(f.lambda_[i]) - f.lambda_[i] * (x[i] * f.xopt_[i] < 25.0 ? x[i] : f.xopt_[i]);
    return sum + f.fopt_;
  }
};

// f6 attractive sector: T_osz(Σ (s_i z_i)²)^0.9, s_i = 100 where z_i x_opt,i > 0, z = R Λ^10 Q (x − x_opt)
template <>
struct BbobFunction::Definition<6> {
  static void set_up(BbobFunction& f, std::int64_t rseed) {
    const int d = f.dim_;
    f.xopt_ = compute_xopt(d, rseed);
    f.M_ = compose(rotation(d, rseed + 1000000), std::sqrt(10.0), rotation(d, rseed), d);
  }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    Vec a{}, b{};
    shift_and_map(f.M_, x, f.xopt_, b.data(), a.data());
    double sum = 0.0;
    for (int i = 0; i < d; ++i) sum += f.xopt_[i] * a[i] > 0.0 ? 100.0 * 100.0 * a[i] * a[i] : a[i] * a[i];
    return std::pow(t_osz(sum), 0.9) + f.fopt_;
  }
};

// f7 step ellipsoid: ẑ = Λ^10 Q (x − x_opt), z̃ rounded (to 0.1 where |ẑ| ≤ ½), z = R z̃; COCO's ẑ takes
// Q = rotation(rseed) and z the other, as the 2009 code; |ẑ_i| > ½ (the document: ẑ_i > ½)
template <>
struct BbobFunction::Definition<7> {
  // Λ^10 for ẑ, then the ellipsoid's weights 10^(2·i/(d−1))
  static void set_up(BbobFunction& f, std::int64_t rseed) {
    const int d = f.dim_;
    f.xopt_ = compute_xopt(d, rseed);
    f.R_ = rotation(d, rseed + 1000000);
    f.Q_ = rotation(d, rseed);
    f.lambda_ = per_coordinate(d, [d](int i) { return std::sqrt(std::pow(100.0 / 10.0, position(i, d))); });
    f.aux_ = per_coordinate(d, [d](int i) { return std::pow(100.0, position(i, d)); });
  }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    Vec a{}, b{};
    shift(x, f.xopt_, b.data());
    for (int i = 0; i < d; ++i) {
      double sum = 0.0;
      for (int j = 0; j < d; ++j) sum += f.lambda_[i] * f.Q_[static_cast<std::size_t>(i) * d + j] * b[j];
      a[i] = sum;
    }
    const double z1 = a[0];
    for (int i = 0; i < d; ++i)
      a[i] = std::abs(a[i]) > 0.5 ? std::floor(a[i] + 0.5) : std::floor(10.0 * a[i] + 0.5) / 10.0;
    mul(f.R_, a.data(), b.data(), d);
    const double sum = weighted_squares(f.aux_, b.data(), d);
    return 0.1 * std::max(std::abs(z1) * 1.0e-4, sum) + f_pen(x) + f.fopt_;
  }
};

// f8 Rosenbrock: z = max(1, √d/8)(x − x_opt) + 1, x_opt scaled by ¾
template <>
struct BbobFunction::Definition<8> {
  static void set_up(BbobFunction& f, std::int64_t rseed) {
    f.xopt_ = compute_xopt(f.dim_, rseed);
    for (double& v : f.xopt_) v *= 0.75;
  }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    const double scale = rosenbrock_scale(d);
    Vec a{};
    shift(x, f.xopt_, a.data());
    for (int i = 0; i < d; ++i) a[i] = scale * a[i] + 1.0;
    return rosenbrock(a.data(), d) + f.fopt_;
  }
};

// f9 rotated Rosenbrock: z = max(1, √d/8) Q x + ½
template <>
struct BbobFunction::Definition<9> {
  // z = max(1, √d/8)·Q x + ½; the optimum Qᵀ1/(2·max(1, √d/8)) (also f19's)
  static void set_up(BbobFunction& f, std::int64_t rseed) {
    const int d = f.dim_;
    const double scale = rosenbrock_scale(d);
    f.Q_ = rotation(d, rseed);
    f.M_ = f.Q_;
    for (double& v : f.M_) v *= scale;
    f.xopt_ = per_coordinate(d, [&](int j) {
      double sum = 0.0;
      for (int i = 0; i < d; ++i) sum += f.Q_[static_cast<std::size_t>(i) * d + j];
      return sum / (2.0 * scale);
    });
  }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    Vec a{};
    for (int i = 0; i < d; ++i) {
      const double* row = f.M_.data() + static_cast<std::size_t>(i) * d;
      double sum = 0.5;
      for (int j = 0; j < d; ++j) sum += x[j] * row[j];
      a[i] = sum;
    }
    return rosenbrock(a.data(), d) + f.fopt_;
  }
};

// f10 rotated ellipsoid: z = T_osz(R(x − x_opt))
template <>
struct BbobFunction::Definition<10> {
  static void set_up(BbobFunction& f, std::int64_t rseed) {
    const int d = f.dim_;
    f.xopt_ = compute_xopt(d, rseed);
    f.lambda_ = ellipsoid_weights(d);
    f.R_ = rotation(d, rseed + 1000000);
  }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    Vec a{}, b{};
    shift_and_map(f.R_, x, f.xopt_, b.data(), a.data());
    for (int i = 0; i < d; ++i) a[i] = t_osz(a[i]);
    return weighted_squares(f.lambda_, a.data(), d) + f.fopt_;
  }
};

// f11 discus: 10⁶ z_1² + Σ_{i>1} z_i², z = T_osz(R(x − x_opt))
template <>
struct BbobFunction::Definition<11> {
  static void set_up(BbobFunction& f, std::int64_t rseed) {
    f.xopt_ = compute_xopt(f.dim_, rseed);
    f.R_ = rotation(f.dim_, rseed + 1000000);
  }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    Vec a{}, b{};
    shift_and_map(f.R_, x, f.xopt_, b.data(), a.data());
    for (int i = 0; i < d; ++i) a[i] = t_osz(a[i]);
    double sum = 1.0e6 * a[0] * a[0];
    for (int i = 1; i < d; ++i) sum += a[i] * a[i];
    return sum + f.fopt_;
  }
};

// f12 bent cigar: z_1² + 10⁶ Σ_{i>1} z_i², z = R T_asy^0.5(R(x − x_opt))
template <>
struct BbobFunction::Definition<12> {
  // COCO draws f12's x_opt from seed rseed + 10⁶ (the rotation's seed), not rseed
  static void set_up(BbobFunction& f, std::int64_t rseed) {
    f.xopt_ = compute_xopt(f.dim_, rseed + 1000000);
    f.R_ = rotation(f.dim_, rseed + 1000000);
  }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    Vec a{}, b{};
    shift_and_map(f.R_, x, f.xopt_, b.data(), a.data());
    t_asy(0.5, a.data(), d);
    mul(f.R_, a.data(), b.data(), d);
    double sum = b[0] * b[0];
    for (int i = 1; i < d; ++i) sum += 1.0e6 * b[i] * b[i];
    return sum + f.fopt_;
  }
};

// f13 sharp ridge: z_1² + 100 √(Σ_{i>1} z_i²), z = R Λ^10 Q (x − x_opt)
template <>
struct BbobFunction::Definition<13> {
  static void set_up(BbobFunction& f, std::int64_t rseed) { Definition<6>::set_up(f, rseed); }  // the same x_opt and R Λ^10 Q
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    Vec a{}, b{};
    shift_and_map(f.M_, x, f.xopt_, b.data(), a.data());
    double sum = 0.0;
    for (int i = 1; i < d; ++i) sum += a[i] * a[i];
    return 100.0 * std::sqrt(sum) + a[0] * a[0] + f.fopt_;
  }
};

// f14 different powers: √(Σ |z_i|^(2 + 4i/(d−1))), z = R(x − x_opt)
template <>
struct BbobFunction::Definition<14> {
  static void set_up(BbobFunction& f, std::int64_t rseed) {
    const int d = f.dim_;
    f.xopt_ = compute_xopt(d, rseed);
    f.R_ = rotation(d, rseed + 1000000);
    f.lambda_ = per_coordinate(d, [d](int i) { return 2.0 + (4.0 * i) / (static_cast<double>(d) - 1.0); });
  }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    Vec a{}, b{};
    shift_and_map(f.R_, x, f.xopt_, b.data(), a.data());
    double sum = 0.0;
    for (int i = 0; i < d; ++i) sum += std::pow(std::abs(a[i]), f.lambda_[i]);
    return std::sqrt(sum) + f.fopt_;
  }
};

// f15 rotated Rastrigin: z = R Λ^10 Q T_asy^0.2(T_osz(R(x − x_opt))) (R twice, as the document)
template <>
struct BbobFunction::Definition<15> {
  static void set_up(BbobFunction& f, std::int64_t rseed) { set_up_rotated(f, rseed, std::sqrt(10.0)); }
  // x_opt, R and M = R Λ Q with Λ_ii = base^(i/(d−1)): f15's, f16's (base 1/10) and f23's (base 10) set-up.
  static void set_up_rotated(BbobFunction& f, std::int64_t rseed, double base) {
    const int d = f.dim_;
    f.xopt_ = compute_xopt(d, rseed);
    f.R_ = rotation(d, rseed + 1000000);
    f.M_ = compose(f.R_, base, rotation(d, rseed), d);
  }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    Vec a{}, b{};
    shift_and_map(f.R_, x, f.xopt_, b.data(), a.data());
    for (int i = 0; i < d; ++i) a[i] = t_osz(a[i]);
    t_asy(0.2, a.data(), d);
    mul(f.M_, a.data(), b.data(), d);
    return rastrigin(b.data(), d) + f.fopt_;
  }
};

// f16 Weierstrass: 10(1/d Σ_i Σ_k ½^k cos(2π3^k(z_i + ½)) − f₀)³ + 10/d f_pen, z = R Λ^(1/100) Q T_osz(R(x − x_opt))
template <>
struct BbobFunction::Definition<16> {
  static void set_up(BbobFunction& f, std::int64_t rseed) {
    Definition<15>::set_up_rotated(f, rseed, 1.0 / std::sqrt(100.0));
    f.lambda_.resize(12);  // a_k = ½^k, b_k = 3^k, k = 0..11
    f.aux_.resize(12);
    for (int k = 0; k < 12; ++k) f.lambda_[k] = std::pow(0.5, k), f.aux_[k] = std::pow(3.0, k);
  }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    Vec a{}, b{};
    shift_and_map(f.R_, x, f.xopt_, b.data(), a.data());
    for (int i = 0; i < d; ++i) a[i] = t_osz(a[i]);
    mul(f.M_, a.data(), b.data(), d);
    double f0 = 0.0, sum = 0.0;
    for (int k = 0; k < 12; ++k) f0 += f.lambda_[k] * std::cos(2 * kPi * f.aux_[k] * 0.5);
    for (int i = 0; i < d; ++i)
      for (int k = 0; k < 12; ++k) sum += std::cos(2 * kPi * (b[i] + 0.5) * f.aux_[k]) * f.lambda_[k];
    return 10.0 * std::pow(sum / static_cast<double>(d) - f0, 3.0) + f.fopt_ + 10.0 / static_cast<double>(d) * f_pen(x);
  }
};

// f17 Schaffers F7: z = Λ^10 Q T_asy^0.5(R(x − x_opt)); + 10 f_pen
template <>
struct BbobFunction::Definition<17> {
  static void set_up(BbobFunction& f, std::int64_t rseed) { set_up_conditioned(f, rseed, 10.0); }
  // M = Λ^10 Q (f17) or Λ^1000 Q (f18), row i scaled
  static void set_up_conditioned(BbobFunction& f, std::int64_t rseed, double conditioning) {
    const int d = f.dim_;
    f.xopt_ = compute_xopt(d, rseed);
    f.R_ = rotation(d, rseed + 1000000);
    f.Q_ = rotation(d, rseed);
    f.M_ = f.Q_;
    for (int i = 0; i < d; ++i)
      for (int j = 0; j < d; ++j) f.M_[static_cast<std::size_t>(i) * d + j] *= std::pow(std::sqrt(conditioning), position(i, d));
  }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    Vec a{}, b{};
    shift_and_map(f.R_, x, f.xopt_, b.data(), a.data());
    t_asy(0.5, a.data(), d);
    mul(f.M_, a.data(), b.data(), d);
    return schaffers(b.data(), d) + f.fopt_ + 10.0 * f_pen(x);
  }
};

// f18 Schaffers F7, ill-conditioned: f17 with Λ^1000 for Λ^10
template <>
struct BbobFunction::Definition<18> {
  static void set_up(BbobFunction& f, std::int64_t rseed) { Definition<17>::set_up_conditioned(f, rseed, 1000.0); }
  static constexpr auto evaluate = Definition<17>::evaluate;
};

// f19 Griewank-Rosenbrock: 10/(d−1) Σ (s_i/4000 − cos s_i) + 10, s_i Rosenbrock's terms of z = max(1, √d/8) Q x + ½
template <>
struct BbobFunction::Definition<19> {
  static constexpr auto set_up = Definition<9>::set_up;
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    Vec a{};
    mul(f.M_, x.data(), a.data(), d);
    for (int i = 0; i < d; ++i) a[i] += 0.5;
    double sum = 0.0;
    for (int i = 0; i + 1 < d; ++i) {
      const double c1 = a[i] * a[i] - a[i + 1], c2 = 1.0 - a[i];
      const double s = 100.0 * c1 * c1 + c2 * c2;
      sum += s / 4000.0 - std::cos(s);
    }
    return 10.0 + 10.0 * sum / static_cast<double>(d - 1) + f.fopt_;
  }
};

// f20 Schwefel: x̂ = 2·1±⊗x, ẑ_i = x̂_i + ¼(x̂_{i−1} − 2|x_opt,i−1|), z = 100(Λ^10(ẑ − 2|x_opt|) + 2|x_opt|);
// 0.01(418.9828872724339 − 1/d Σ z_i sin √|z_i| + Σ max(0, |z_i| − 500)²)
template <>
struct BbobFunction::Definition<20> {
  // x_opt = ½·4.2096874637·1±, the signs from the uniforms of rseed; Λ^10
  static void set_up(BbobFunction& f, std::int64_t rseed) {
    const int d = f.dim_;
    const std::vector<double> u = unif(d, rseed);
    f.xopt_ = per_coordinate(d, [&](int i) { return u[i] - 0.5 < 0.0 ? -0.5 * 4.2096874637 : 0.5 * 4.2096874637; });
    // COCO reports the optimum with 4.2096874633 (transform_vars_x_hat.c), not x_opt's …637.
    f.xopt_best_ = per_coordinate(d, [&](int i) { return u[i] - 0.5 < 0.0 ? -0.5 * 4.2096874633 : 0.5 * 4.2096874633; });
    f.lambda_ = per_coordinate(d, [d](int i) { return std::pow(std::sqrt(10.0), position(i, d)); });
  }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    const std::vector<double>& xopt = f.xopt_;
    Vec a{}, b{};
    for (int i = 0; i < d; ++i) a[i] = 2.0 * (xopt[i] < 0.0 ? -x[i] : x[i]);
    b[0] = a[0];
    for (int i = 1; i < d; ++i) b[i] = a[i] + 0.25 * (a[i - 1] - 2.0 * std::abs(xopt[i - 1]));
    for (int i = 0; i < d; ++i)
      a[i] = 100.0 * (f.lambda_[i] * (b[i] - 2.0 * std::abs(xopt[i])) - -2.0 * std::abs(xopt[i]));
    double penalty = 0.0, sum = 0.0;
    for (int i = 0; i < d; ++i) {
      const double out = std::abs(a[i]) - 500.0;
      if (out > 0.0) penalty += out * out;
      sum += a[i] * std::sin(std::sqrt(std::abs(a[i])));
    }
    return 0.01 * (penalty + 418.9828872724339 - sum / static_cast<double>(d)) + f.fopt_;
  }
};

// f21 Gallagher, 101 peaks: T_osz(10 − max_p w_p exp(−1/(2d) (Qx − y_p)ᵀ Λ_p (Qx − y_p)))² + f_pen
template <>
struct BbobFunction::Definition<21> {
  static void set_up(BbobFunction& f, std::int64_t rseed) { set_up_peaks(f, rseed, 101, 10.0, 5.0); }
  // Gallagher's peaks (f_gallagher.c): aux_ = [w (P) | Λ_p (P × d) | y_p (P × d)]
  static void set_up_peaks(BbobFunction& f, std::int64_t rseed, int P, double b, double c) {
    const int d = f.dim_;
    f.Q_ = rotation(d, rseed);
    f.aux_.assign(static_cast<std::size_t>(P) * (2 * d + 1), 0.0);
    double* w = f.aux_.data();
    double* scales = w + P;
    double* y = scales + static_cast<std::size_t>(P) * d;
    gallagher_conditions(P, d, rseed, w, scales);
    const std::vector<double> u = unif(static_cast<std::size_t>(P) * d, rseed);
    f.xopt_ = per_coordinate(d, [&](int i) { return 0.8 * (b * u[i] - c); });
    gallagher_locations(f.Q_, u, b, c, P, d, y);
  }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    const std::size_t P = f.aux_.size() / (2 * static_cast<std::size_t>(d) + 1);
    const double* w = f.aux_.data();
    const double* scales = w + P;
    const double* y = scales + P * d;
    Vec a{};
    mul(f.Q_, x.data(), a.data(), d);
    double best = 0.0;
    for (std::size_t p = 0; p < P; ++p) {
      double q = 0.0;
      for (int j = 0; j < d; ++j) {
        const double t = a[j] - y[p * d + j];
        q += scales[p * d + j] * t * t;
      }
      best = std::max(best, w[p] * std::exp(-0.5 / static_cast<double>(d) * q));
    }
    const double value = t_osz(10.0 - best);
    return value * value + f_pen(x) + f.fopt_;
  }
};

// f22 Gallagher, 21 peaks: f21's with P = 21, b = 9.8, c = 4.9
template <>
struct BbobFunction::Definition<22> {
  static void set_up(BbobFunction& f, std::int64_t rseed) { Definition<21>::set_up_peaks(f, rseed, 21, 9.8, 4.9); }
  static constexpr auto evaluate = Definition<21>::evaluate;
};

// f23 Katsuura: 10/d² Π_i (1 + i Σ_{j=1}^{32} |2^j z_i − [2^j z_i]|/2^j)^(10/d^1.2) − 10/d², z = R Λ^100 Q (x − x_opt); + f_pen
template <>
struct BbobFunction::Definition<23> {
  static void set_up(BbobFunction& f, std::int64_t rseed) { Definition<15>::set_up_rotated(f, rseed, std::sqrt(100.0)); }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    Vec a{}, b{};
    shift_and_map(f.M_, x, f.xopt_, b.data(), a.data());
    double prod = 1.0;
    for (int i = 0; i < d; ++i) {
      double sum = 0.0;
      for (int j = 1; j < 33; ++j) {
        const double p2 = std::ldexp(1.0, j);
        sum += std::abs(p2 * a[i] - std::floor(p2 * a[i] + 0.5)) / p2;
      }
      prod *= 1.0 + (static_cast<double>(i) + 1.0) * sum;
    }
    const double dd = static_cast<double>(d);
    return 10.0 / dd / dd * (-1.0 + std::pow(prod, 10.0 / std::pow(dd, 1.2))) + f.fopt_ + f_pen(x);
  }
};

// f24 Lunacek bi-Rastrigin: min(Σ(x̂_i − μ₀)², d + s Σ(x̂_i − μ₁)²) + 10(d − Σ cos 2πz_i) + 10⁴ f_pen,
// x̂ = 2 sign(x_opt)⊗x, z = R Λ^100 Q (x̂ − μ₀) (COCO's c_i inside the product, as the 2009 code)
template <>
struct BbobFunction::Definition<24> {
  // x_opt = ½μ₀·sign(g), g Gaussians of rseed; Λ^100
  static void set_up(BbobFunction& f, std::int64_t rseed) {
    const int d = f.dim_;
    const std::vector<double> g = gauss(d, rseed);
    f.xopt_ = per_coordinate(d, [&](int i) { return g[i] < 0.0 ? -1.25 : 1.25; });
    f.R_ = rotation(d, rseed + 1000000);
    f.Q_ = rotation(d, rseed);
    f.lambda_ = per_coordinate(d, [d](int i) { return std::pow(std::sqrt(100.0), position(i, d)); });
  }
  static double evaluate(const BbobFunction& f, std::span<const double> x) {
    const int d = f.dim_;
    const double dd = static_cast<double>(d);
    const double mu0 = 2.5, s = 1.0 - 0.5 / (std::sqrt(dd + 20.0) - 4.1), mu1 = -std::sqrt((mu0 * mu0 - 1.0) / s);
    Vec xhat{}, a{}, b{};
    for (int i = 0; i < d; ++i) xhat[i] = f.xopt_[i] < 0.0 ? -(2.0 * x[i]) : 2.0 * x[i];
    for (int i = 0; i < d; ++i) {
      double sum = 0.0;
      for (int j = 0; j < d; ++j) sum += f.lambda_[i] * f.Q_[static_cast<std::size_t>(i) * d + j] * (xhat[j] - mu0);
      b[i] = sum;
    }
    mul(f.R_, b.data(), a.data(), d);
    double s0 = 0.0, s1 = 0.0, sum_cos = 0.0;
    for (int i = 0; i < d; ++i) {
      s0 += (xhat[i] - mu0) * (xhat[i] - mu0);
      s1 += (xhat[i] - mu1) * (xhat[i] - mu1);
      sum_cos += std::cos(2 * kPi * a[i]);
    }
    return std::min(s0, 1.0 * dd + s * s1) + 10.0 * (dd - sum_cos) + 1e4 * f_pen(x) + f.fopt_;
  }
};

// ---- the suite ----

// The table of f1..f24, indexed by function − 1: COCO's short name, set-up and evaluation.
const BbobFunction::Entry& BbobFunction::entry(int function) {
  static constexpr std::array<Entry, kBbobFunctions> table = {{
      {"sphere", Definition<1>::set_up, Definition<1>::evaluate},
      {"ellipsoid", Definition<2>::set_up, Definition<2>::evaluate},
      {"rastrigin", Definition<3>::set_up, Definition<3>::evaluate},
      {"bueche_rastrigin", Definition<4>::set_up, Definition<4>::evaluate},
      {"linear_slope", Definition<5>::set_up, Definition<5>::evaluate},
      {"attractive_sector", Definition<6>::set_up, Definition<6>::evaluate},
      {"step_ellipsoid", Definition<7>::set_up, Definition<7>::evaluate},
      {"rosenbrock", Definition<8>::set_up, Definition<8>::evaluate},
      {"rosenbrock_rotated", Definition<9>::set_up, Definition<9>::evaluate},
      {"ellipsoid_rotated", Definition<10>::set_up, Definition<10>::evaluate},
      {"discus", Definition<11>::set_up, Definition<11>::evaluate},
      {"bent_cigar", Definition<12>::set_up, Definition<12>::evaluate},
      {"sharp_ridge", Definition<13>::set_up, Definition<13>::evaluate},
      {"different_powers", Definition<14>::set_up, Definition<14>::evaluate},
      {"rastrigin_rotated", Definition<15>::set_up, Definition<15>::evaluate},
      {"weierstrass", Definition<16>::set_up, Definition<16>::evaluate},
      {"schaffers_f7", Definition<17>::set_up, Definition<17>::evaluate},
      {"schaffers_f7_ill", Definition<18>::set_up, Definition<18>::evaluate},
      {"griewank_rosenbrock", Definition<19>::set_up, Definition<19>::evaluate},
      {"schwefel", Definition<20>::set_up, Definition<20>::evaluate},
      {"gallagher_101", Definition<21>::set_up, Definition<21>::evaluate},
      {"gallagher_21", Definition<22>::set_up, Definition<22>::evaluate},
      {"katsuura", Definition<23>::set_up, Definition<23>::evaluate},
      {"lunacek_bi_rastrigin", Definition<24>::set_up, Definition<24>::evaluate},
  }};
  return table[static_cast<std::size_t>(function - 1)];
}

const std::array<const char*, kBbobFunctions>& bbob_function_names() {
  static const std::array<const char*, kBbobFunctions> names = [] {
    std::array<const char*, kBbobFunctions> n{};
    for (int f = 1; f <= kBbobFunctions; ++f) n[static_cast<std::size_t>(f - 1)] = BbobFunction::entry(f).name;
    return n;
  }();
  return names;
}

BbobFunction::BbobFunction(int function, int instance, int dimension)
    : function_(function), instance_(instance), dim_(dimension) {
  if (function < 1 || function > kBbobFunctions)
    throw std::invalid_argument("bbob: function must be 1.." + std::to_string(kBbobFunctions) + ", found " +
                                std::to_string(function));
  if (dimension < 2 || dimension > kBbobMaxDimension)
    throw std::invalid_argument("bbob: dimension must be 2.." + std::to_string(kBbobMaxDimension) + ", found " +
                                std::to_string(dimension));
  if (instance < 1) throw std::invalid_argument("bbob: instance must be >= 1, found " + std::to_string(instance));

  // suite_bbob.c: rseed = function + 10⁴·instance, except f4 with f3's and f18 with f17's.
  const std::int64_t rseed = (function == 4 ? 3 : function == 18 ? 17 : function) + 10000 * static_cast<std::int64_t>(instance);
  fopt_ = compute_fopt(function, instance);
  entry(function).set_up(*this, rseed);
  if (xopt_best_.empty()) xopt_best_ = xopt_;
}

double BbobFunction::operator()(std::span<const double> x) const { return entry(function_).evaluate(*this, x); }

}  // namespace cdpr::opt
