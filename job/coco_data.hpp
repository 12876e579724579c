#pragma once
// The benchmark's runs in the data format COCO's bbob observer writes (logger "bbob", data format
// "bbob-new2", code-experiments/src/logger_bbob.c), so that COCO's post-processing (cocopp) reads
// them as it reads the runs of the algorithms in COCO's data archive. One folder per algorithm:
//
//   <alg>/bbobexp_f<F>_i<I>.info             per function: one block of three lines per dimension
//   <alg>/data_f<F>/bbobexp_f<F>_DIM<D>_i<I>.dat    every run's target hits (one run after another)
//   <alg>/data_f<F>/bbobexp_f<F>_DIM<D>_i<I>.tdat   every run's best value at fixed evaluation counts
//
// (I: the first instance of the function.) The .info block: the header line (suite, funcId, DIM,
// Precision 1e-8, algId, coco_version, logger, data_format), a "%" comment line, then the data file and,
// per run, "instance:evaluations|final Δf". A data file's run opens with the header line giving f_opt,
// then lines "evaluations 0 Δf_best f f_best" (no constraints, so no g evaluations):
// - .dat: at evaluation 1 and at every improvement that reaches a new one of 100 logarithmic target
//   levels per decade (COCO's default number_target_triggers; Δf below 1e-8 counts as 1e-8);
// - .tdat: at every evaluation count floor(10^(k/20)) and d·{1, 2, 5}·10^k, and at the run's last
//   evaluation.
// Two departures, both in columns cocopp does not read for its runtimes: the runs keep only their
// improvements, so the "measured fitness" of a .tdat line is the best value so far (a .dat line is an
// improvement, where the two are equal), and the lines carry no x (COCO's own logger leaves x out from
// 22 variables on).
#include <string>
#include <vector>

#include "job/benchmark.hpp"

namespace cdpr {

/// COCO's evaluation counts for .tdat lines up to `evaluations` in dimension `dim`, ascending: the
/// union of floor(10^(k/20)) and dim·{1, 2, 5}·10^k, k ≥ 0 (coco_observer_evaluations_trigger).
std::vector<long long> coco_evaluation_triggers(int dim, long long evaluations);

/// Whether Δf ≥ 0 reaches a new level of COCO's logarithmic targets (`per_decade` per decade, COCO's
/// default 100; precision 1e-8) after `level` (the last level reached, updated; start from INT_MAX):
/// level = ceil(per_decade · log10(max(Δf, 1e-8))), 1e-9 for Δf = 0 (coco_observer_log_targets_trigger).
bool coco_target_trigger(double precision, int& level, int per_decade = 100);

/// Writes the runs that ran to their end (failure empty) under DIR, one folder per algorithm, as above.
/// Throws JobError("--out", …) when a file cannot be written.
void write_coco_data(const std::string& dir, const std::vector<BenchmarkRun>& runs);

}  // namespace cdpr
