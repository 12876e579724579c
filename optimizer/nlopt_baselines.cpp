#include <nlopt.h>

#include <cmath>
#include <exception>
#include <map>
#include <memory>
#include <stdexcept>

#include "optimizer/baselines.hpp"
#include "optimizer/tracker.hpp"

namespace cdpr::opt {

namespace {

const std::map<std::string, nlopt_algorithm>& nlopt_table() {
  static const std::map<std::string, nlopt_algorithm> table = {
      {"crs2", NLOPT_GN_CRS2_LM}, {"direct", NLOPT_GN_DIRECT}, {"direct_l", NLOPT_GN_DIRECT_L},
      {"isres", NLOPT_GN_ISRES},  {"esch", NLOPT_GN_ESCH},     {"mlsl", NLOPT_GN_MLSL_LDS},
      {"sbplx", NLOPT_LN_SBPLX},  {"bobyqa", NLOPT_LN_BOBYQA}};
  return table;
}

struct Context {
  Tracker* tracker;
  nlopt_opt opt;
  bool stopped = false;
  Termination reason = Termination::max_evaluations;
  std::exception_ptr failure;
};

// The C callback: nothing may escape it.
double objective(unsigned n, const double* x, double*, void* data) {
  auto* ctx = static_cast<Context*>(data);
  try {
    return ctx->tracker->evaluate_one(std::span<const double>(x, n));
  } catch (const StopRun& stop) {
    ctx->stopped = true;
    ctx->reason = stop.reason;
  } catch (...) {
    ctx->failure = std::current_exception();
  }
  nlopt_force_stop(ctx->opt);
  return HUGE_VAL;
}

struct OptDeleter {
  void operator()(nlopt_opt o) const { nlopt_destroy(o); }
};

}  // namespace

Summary run_nlopt(const Problem& problem, Evaluator& evaluator, const AlgorithmOptions& o, const RunControl& control) {
  const unsigned d = static_cast<unsigned>(problem.dimension());
  const long long budget = o.run.budget();
  Tracker tracker(problem, evaluator, budget, o.run.stop, control, o.run.population);
  std::unique_ptr<nlopt_opt_s, OptDeleter> opt(nlopt_create(nlopt_table().at(o.algorithm), d));
  std::unique_ptr<nlopt_opt_s, OptDeleter> local;
  const auto lb = problem.lower_bounds(), ub = problem.upper_bounds();
  nlopt_srand(o.run.seed);
  nlopt_set_lower_bounds(opt.get(), lb.data());
  nlopt_set_upper_bounds(opt.get(), ub.data());
  // One more than the budget: our tracker, not NLopt, ends the run at exactly the budget.
  nlopt_set_maxeval(opt.get(), static_cast<int>(std::min<long long>(budget + 1, 2'000'000'000)));
  if (o.algorithm == "mlsl") {
    local.reset(nlopt_create(NLOPT_LN_SBPLX, d));
    nlopt_set_ftol_rel(local.get(), 1e-8);
    nlopt_set_xtol_rel(local.get(), 1e-8);
    nlopt_set_local_optimizer(opt.get(), local.get());
  }
  if (o.algorithm == "sbplx" || o.algorithm == "bobyqa") nlopt_set_xtol_rel(opt.get(), 1e-12);
  Context ctx{&tracker, opt.get(), false, Termination::max_evaluations, nullptr};
  nlopt_set_min_objective(opt.get(), objective, &ctx);
  std::vector<double> x(d);
  for (unsigned j = 0; j < d; ++j) x[j] = 0.5 * (lb[j] + ub[j]);  // local methods start at the box centre
  double f = 0;
  const nlopt_result result = nlopt_optimize(opt.get(), x.data(), &f);
  if (ctx.failure) std::rethrow_exception(ctx.failure);
  Termination t = Termination::converged;
  if (ctx.stopped) t = ctx.reason;
  else if (result == NLOPT_MAXEVAL_REACHED) t = Termination::max_evaluations;
  else if (result < 0 && result != NLOPT_ROUNDOFF_LIMITED && result != NLOPT_FORCED_STOP)
    throw std::runtime_error(std::string("NLopt failed: ") + nlopt_result_to_string(result));
  Summary s = tracker.summary(t, o.algorithm);
  s.message += std::string(" (NLopt: ") + nlopt_result_to_string(result) + ")";
  return s;
}

}  // namespace cdpr::opt
