// cdpr-tune: command-line front end. The product's I/O happens here, in server/ and in
// job/compare.cpp (write_compare_outputs writes the --out files).
#include <sys/resource.h>

#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <cstdio>

#include <algorithm>
#include <cmath>
#include <climits>
#include <atomic>
#include <csignal>
#include <pthread.h>
#include <memory>
#include <optional>
#include <chrono>
#include <thread>

#include "job/benchmark.hpp"
#include "job/compare.hpp"
#include "job/evaluate.hpp"
#include "server/lifecycle.hpp"
#include "server/service.hpp"
#include "job/optimize.hpp"
#include "job/presets.hpp"
#include "job/report.hpp"
#include "job/tuning_problem.hpp"
#include "job/workspace_map.hpp"
#ifdef CDPR_WITH_MPI
#include "distributed/mpi_ranks.hpp"
#endif

namespace {

// Under mpirun: the other ranks, which evaluate the batches of optimize, compare and serve with
// this process (rank 0). Null in a plain process.
cdpr::opt::RemoteEvaluator* other_ranks = nullptr;

constexpr const char* kUsage =
    "usage: cdpr-tune <command> [options]\n"
    "  simulate [FILE|-] [--series out.csv]   closed-loop rollouts of the document's gains\n"
    "  optimize [FILE|-] [--curve out.csv]    tune the gains (or minimise the test function)\n"
    "  compare FILE --algorithms a,b,... --seeds K [--concurrency C] [--out DIR]\n"
    "                                         every algorithm x seed on one budget, with statistics\n"
    "  evaluate FILE --point v1,v2,... [--point ...] [--points F.csv]\n"
    "                                         the cost of given candidates (tuning: optimizer.parameters' order)\n"
    "  benchmark --suite bbob --algorithms a,b,... [--dims 2,3,5,10,20] [--instances 1-15] [--functions 1-24]\n"
    "            [--budget-per-dim B] [--population P] [--threads N] [--out DIR]\n"
    "                                         COCO's bbob suite: runtimes to 51 targets, ERT and ECDFs\n"
    "  algorithms [--details]                 the optimizers compare and optimizer.algorithm accept\n"
    "  presets                                the frames plant.preset accepts, with their default trajectories\n"
    "  workspace [FILE|-] [--grid STEP] [--slices z1,z2,...] [--json F] [--csv F] [--svg F]\n"
    "                                         the frame's wrench-feasible workspace for the job's forces\n"
    "  serve [--listen HOST:PORT] [--data-dir DIR] [--workers N] [--threads N] [--token-file F]\n"
    "        [--max-body BYTES] [--max-queue N] [--max-evaluations N] [--max-steps N]\n"
    "        [--max-rollout-steps N] [--max-neighbour-pairs N] [--max-state-values N] [--max-table-bytes N]\n"
    "        [--max-series-samples N] [--max-workspace-points N] [--max-candidates N] [--max-streams N] [--http-threads N]\n"
    "        [--max-algorithm-seconds S] [--max-generation-seconds S] [--max-connections N] [--request-timeout S]\n"
    "                                         the HTTP job service (defaults: 127.0.0.1:8080, ./var, 1)\n";

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::string read_input(const std::string& file) {
  if (file == "-") return std::string(std::istreambuf_iterator<char>(std::cin), {});
  std::ifstream in(file, std::ios::binary);
  if (!in) throw UsageError("cannot read " + file);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// A command's "--flag value": what to do with the value (a flag may come more than once: --point).
struct Flag {
  const char* name;
  std::function<void(const std::string& value)> take;
};
// A flag whose value is kept as it is.
Flag text_flag(const char* name, std::string& into) {
  return {name, [&into](const std::string& v) { into = v; }};
}
enum class File { optional, required, none };  // [FILE|-] ("-" when absent), FILE|-, no file

// Every command's command line, the one parser: its flags, each with a value, and at most one FILE
// or "-" (as `file` says). Returns the file ("" for File::none). An unknown argument, a flag
// without its value, a second file or a missing one is a UsageError naming the command.
std::string parse_command_line(const char* command, const std::vector<std::string>& args, const std::vector<Flag>& flags,
                               File file = File::optional) {
  std::string path;
  const std::string where = std::string(command) + ": ";
  for (std::size_t i = 0; i < args.size(); ++i) {
    const auto flag = std::find_if(flags.begin(), flags.end(), [&](const Flag& f) { return args[i] == f.name; });
    if (flag != flags.end()) {
      if (i + 1 >= args.size()) throw UsageError(where + args[i] + " needs a value");
      flag->take(args[++i]);
    } else if (file != File::none && path.empty() && (args[i] == "-" || args[i].rfind("--", 0) != 0)) {
      path = args[i];
    } else {
      throw UsageError(where + "unexpected argument " + args[i]);
    }
  }
  if (path.empty() && file == File::required) throw UsageError(where + "which job document? (FILE or -)");
  return path.empty() && file == File::optional ? "-" : path;
}

// "a,b,c": the non-empty names listed.
std::vector<std::string> name_list(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream list(text);
  for (std::string a; std::getline(list, a, ',');)
    if (!a.empty()) out.push_back(a);
  return out;
}

// The whole of `text` as an integer >= `minimum`, else a JobError at `flag` saying `expected`.
int integer_flag(const std::string& flag, const std::string& text, int minimum, const std::string& expected) {
  std::size_t used = 0;
  int k = minimum - 1;
  try {
    k = std::stoi(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || k < minimum) throw cdpr::JobError(flag, "expected " + expected + ", found \"" + text + "\"");
  return k;
}

// The whole of `text` as a finite number, else a JobError at `flag`.
double number_flag(const std::string& flag, const std::string& text, const std::string& expected) {
  std::size_t used = 0;
  double v = NAN;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !std::isfinite(v)) throw cdpr::JobError(flag, "expected " + expected + ", found \"" + text + "\"");
  return v;
}

void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  if (!out || !(out << text)) throw UsageError("cannot write " + path);
}

int optimize(const std::vector<std::string>& args) {
  std::string curve_path;
  const std::string file = parse_command_line("optimize", args, {text_flag("--curve", curve_path)});
  const cdpr::JobDocument job = cdpr::parse_job_text(read_input(file));
  cdpr::OptimizeHooks hooks;
  hooks.remote = other_ranks;
  if (::isatty(STDERR_FILENO)) {
    const int iterations = job.optimizer.run.iterations;
    hooks.control.on_iteration = [iterations](const cdpr::opt::ConvergencePoint& p) {
      std::fprintf(stderr, "\riteration %d/%d  evaluations %lld  best %.6g  %.1f s   ", p.iteration, iterations,
                   p.evaluations, p.best_cost, p.elapsed_s);
      if (p.iteration == iterations) std::fputc('\n', stderr);
    };
  }
  cdpr::opt::Summary summary;  // the run's own convergence curve, for --curve
  const auto out = cdpr::run_optimize(job, hooks, &summary);
  if (!curve_path.empty()) {
    std::ofstream csv(curve_path);
    if (!csv) throw UsageError("cannot write " + curve_path);
    cdpr::write_curve_csv(csv, summary.convergence);
  }
  std::cout << out.dump(2) << '\n';
  return 0;
}

int compare(const std::vector<std::string>& args) {
  std::string out_dir;
  cdpr::CompareOptions options;
  const std::string file = parse_command_line(
      "compare", args,
      {{"--algorithms", [&](const std::string& v) { options.algorithms = name_list(v); }},
       {"--seeds", [&](const std::string& v) { options.seeds = integer_flag("--seeds", v, 1, "an integer >= 1"); }},
       {"--concurrency",
        [&](const std::string& v) { options.concurrency = integer_flag("--concurrency", v, 0, "an integer >= 0 (0: fill the lanes)"); }},
       text_flag("--out", out_dir)},
      File::required);
  // The rules are CompareOptions::validate's, named as the request's fields: here, as the flags.
  if (const auto e = options.validate())
    throw cdpr::JobError("--" + e->field.substr(0, e->field.find('[')),
                         "expected " + e->expected + ", found " +
                             (e->found_text.empty() ? std::to_string(static_cast<long long>(e->found.at(0))) : e->found_text));
  const cdpr::JobDocument job = cdpr::parse_job_text(read_input(file));
  if (const auto e = options.validate_early_stop(job.optimizer.run.stop.early_stop))
    throw cdpr::JobError("--algorithms", "expected " + e->expected + ", found " + e->found_text);
  std::vector<cdpr::CompareRun> runs;
  const bool tty = ::isatty(STDERR_FILENO);
  const auto result = cdpr::run_compare(
      job, options, &runs,
      [tty](const cdpr::CompareRun& r) {
        if (tty)
          std::fprintf(stderr, "%-9s seed %llu: %s\n", r.algorithm.c_str(), static_cast<unsigned long long>(r.seed),
                       r.ok ? std::to_string(r.summary.best_cost).c_str() : ("failed: " + r.reason).c_str());
      },
      nullptr, other_ranks);
  if (!out_dir.empty()) cdpr::write_compare_outputs(out_dir, result, runs);
  std::cout << result.dump(2) << '\n';
  return 0;
}

int evaluate(const std::vector<std::string>& args) {
  std::vector<std::vector<double>> points;
  std::vector<std::string> fields;  // each point's name in messages
  int flags = 0;                    // --point flags so far
  const std::string file = parse_command_line(
      "evaluate", args,
      {{"--point",
        [&](const std::string& text) {
          const std::string field = "--point[" + std::to_string(flags++) + "]";
          std::vector<double> x;
          std::stringstream list(text);
          for (std::string v; std::getline(list, v, ',');) x.push_back(number_flag(field, v, "a finite number"));
          points.push_back(std::move(x)), fields.push_back(field);
        }},
       {"--points",
        [&](const std::string& path) {
          for (auto& x : cdpr::read_points_csv(read_input(path), path, &fields)) points.push_back(std::move(x));
        }}},
      File::required);
  if (points.empty()) throw UsageError("evaluate: no points (--point v1,v2,... or --points F.csv)");
  const cdpr::JobDocument job = cdpr::parse_job_text(read_input(file));
  std::cout << cdpr::evaluate_points(job, points, fields).dump(2) << '\n';
  return 0;
}

// "1-15", "1,3,5-7": the integers listed, in order; a JobError at `flag` otherwise.
std::vector<int> integer_list(const std::string& flag, const std::string& text) {
  std::vector<int> out;
  std::stringstream list(text);
  for (std::string item; std::getline(list, item, ',');) {
    const auto dash = item.find('-', 1);
    const int first = integer_flag(flag, item.substr(0, dash), 0, "integers or ranges such as 1-15");
    const int last = dash == std::string::npos ? first : integer_flag(flag, item.substr(dash + 1), first, "a range first-last");
    for (long long v = first; v <= last && out.size() < 1'000'000; ++v) out.push_back(static_cast<int>(v));
  }
  if (out.empty()) throw cdpr::JobError(flag, "expected integers or ranges such as 1-15, found \"" + text + "\"");
  return out;
}

int benchmark(const std::vector<std::string>& args) {
  cdpr::BenchmarkOptions o;
  std::string suite, out_dir;
  parse_command_line(
      "benchmark", args,
      {text_flag("--suite", suite),
       {"--algorithms", [&](const std::string& v) { o.algorithms = name_list(v); }},
       {"--dims", [&](const std::string& v) { o.dims = integer_list("--dims", v); }},
       {"--instances", [&](const std::string& v) { o.instances = integer_list("--instances", v); }},
       {"--functions", [&](const std::string& v) { o.functions = integer_list("--functions", v); }},
       {"--budget-per-dim", [&](const std::string& v) { o.budget_per_dim = integer_flag("--budget-per-dim", v, 1, "an integer >= 1"); }},
       {"--population", [&](const std::string& v) { o.population = integer_flag("--population", v, 2, "an integer >= 2"); }},
       {"--threads", [&](const std::string& v) { o.threads = integer_flag("--threads", v, 0, "an integer >= 0 (0: all cores)"); }},
       text_flag("--out", out_dir)},
      File::none);
  if (suite != "bbob") throw cdpr::JobError("--suite", "expected \"bbob\", found \"" + suite + "\"");
  if (const auto e = o.validate()) throw cdpr::JobError(e->field, "expected " + e->message);
  const bool tty = ::isatty(STDERR_FILENO);
  const auto runs = cdpr::run_benchmark(o, [tty](const cdpr::BenchmarkRun& r, int done, int total) {
    if (tty)
      std::fprintf(stderr, "\r%d/%d runs (%s f%d %d-D instance %d)   ", done, total, r.algorithm.c_str(), r.function, r.dim,
                   r.instance);
    if (tty && done == total) std::fputc('\n', stderr);
  });
  const nlohmann::json summary = cdpr::benchmark_json(o, runs);
  if (!out_dir.empty()) cdpr::write_benchmark_outputs(out_dir, summary, runs);
  nlohmann::json brief = summary;
  brief.erase("ecdf");  // the curves: --out's summary.json and SVGs
  std::cout << brief.dump(2) << '\n';
  return 0;
}

int serve(const std::vector<std::string>& args) {
  // SIGINT and SIGTERM stop the service in order (server/lifecycle.hpp); blocked before any thread
  // exists (under mpirun main() did it before MPI started its threads).
  cdpr::server::prepare_for_signals();
  cdpr::server::ServiceOptions o;
  o.remote = other_ranks;
  auto number = [](const std::string& flag, const std::string& v) {
    std::size_t used = 0;
    long long x = -1;
    try {
      x = std::stoll(v, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != v.size() || x < 0) throw UsageError("serve: " + flag + " expects a whole number, found " + v);
    return x;
  };
  auto cap = [&](const char* flag, long long& into) { return Flag{flag, [&into, flag, &number](const std::string& v) { into = number(flag, v); }}; };
  auto bounded = [&](const char* flag, int& into, long long most) {
    return Flag{flag, [&into, flag, most, &number](const std::string& v) { into = static_cast<int>(std::min<long long>(number(flag, v), most)); }};
  };
  auto seconds = [&](const char* flag, long long& into) {
    return Flag{flag, [&into, flag, &number](const std::string& v) { into = cdpr::saturating_mul(number(flag, v), 1'000'000'000); }};
  };
  parse_command_line(
      "serve", args,
      {{"--listen",
        [&](const std::string& v) {
          const auto colon = v.rfind(':');
          if (colon == std::string::npos) throw UsageError("serve: --listen expects HOST:PORT, found " + v);
          o.host = v.substr(0, colon);
          o.port = static_cast<int>(number("--listen", v.substr(colon + 1)));
        }},
       text_flag("--data-dir", o.data_dir), bounded("--workers", o.workers, 1024), bounded("--threads", o.threads, 1024),
       {"--token-file",
        [&](const std::string& v) {
          std::ifstream t(v);
          if (!t) throw UsageError("serve: cannot read --token-file " + v);
          std::getline(t, o.token);
          while (!o.token.empty() && std::isspace(static_cast<unsigned char>(o.token.back()))) o.token.pop_back();
          if (o.token.empty()) throw UsageError("serve: --token-file " + v + " is empty");
        }},
       {"--max-body", [&](const std::string& v) { o.max_body = static_cast<std::size_t>(number("--max-body", v)); }},
       bounded("--max-queue", o.max_queue, INT_MAX), cap("--max-evaluations", o.caps.max_evaluations),
       cap("--max-steps", o.caps.max_steps), cap("--max-rollout-steps", o.caps.max_rollout_steps),
       cap("--max-neighbour-pairs", o.caps.max_neighbour_pairs), cap("--max-state-values", o.caps.max_state_values),
       seconds("--max-algorithm-seconds", o.caps.max_algorithm_ns), seconds("--max-generation-seconds", o.caps.max_generation_ns),
       cap("--max-table-bytes", o.caps.max_table_bytes), cap("--max-series-samples", o.max_series_samples),
       cap("--max-workspace-points", o.max_workspace_points),
       cap("--max-candidates", o.max_candidates), bounded("--max-streams", o.max_streams, INT_MAX),
       bounded("--http-threads", o.http_threads, 65536), bounded("--max-connections", o.max_connections, 65536),
       {"--request-timeout",
        [&](const std::string& v) {
          o.request_timeout_s = static_cast<double>(number("--request-timeout", v));
          if (o.request_timeout_s < 1 || o.request_timeout_s > 86400)
            throw UsageError("serve: --request-timeout expects whole seconds from 1 to 86400, found " + v);
        }}},
      File::none);
  // Connections beyond the cap are closed on a thread of their own: the pool needs a few spare.
  if (o.max_connections > std::max(1, o.http_threads - 16))
    throw UsageError("serve: --max-connections " + std::to_string(o.max_connections) + " needs --http-threads of at least " +
                     std::to_string(o.max_connections + 16) + " (found " + std::to_string(o.http_threads) + ")");
  // Every connection is a descriptor: the default soft limit (1 024) is below --max-connections plus
  // the store's and listener's, and past it accept() fails before a connection can be evicted.
  if (rlimit files{}; getrlimit(RLIMIT_NOFILE, &files) == 0 && files.rlim_cur < files.rlim_max) {
    files.rlim_cur = files.rlim_max;
    setrlimit(RLIMIT_NOFILE, &files);
  }
  std::unique_ptr<cdpr::server::Service> service;
  try {
    service = std::make_unique<cdpr::server::Service>(o);
  } catch (const cdpr::server::StoreError& e) {
    std::cerr << "cdpr-tune: " << e.what() << '\n';
    return 1;
  }
  int port = -1;
  try {
    port = service->bind();
  } catch (const std::exception& e) {
    std::cerr << "cdpr-tune: " << e.what() << '\n';
    return 1;
  }
  std::cout << "cdpr-tune serving on http://" << o.host << ":" << port << " (data in " << o.data_dir << ")" << std::endl;
  if (other_ranks)
    std::cerr << "cdpr-tune: jobs evaluate on " << other_ranks->rank_work().size() + 1 << " MPI ranks (" << other_ranks->threads()
              << " threads besides this rank's; GET /v1/ranks)" << std::endl;
  cdpr::server::serve_until_signalled(*service);
  return 0;
}

int simulate(const std::vector<std::string>& args) {
  std::string series_path;
  const std::string file = parse_command_line("simulate", args, {text_flag("--series", series_path)});
  const cdpr::JobDocument job = cdpr::parse_job_text(read_input(file));
  std::vector<cdpr::Sample> series;
  std::vector<cdpr::PlatformSample> platform_series;  // model.md §9
  const bool want = !series_path.empty();
  const auto out = cdpr::simulate_json(job, want ? &series : nullptr, want ? &platform_series : nullptr);
  if (want) {
    std::ofstream csv(series_path);
    if (!csv) throw UsageError("cannot write " + series_path);
    const int cables = job.model.frame.actuation == cdpr::Actuation::cables ? job.model.frame.cables() : 0;
    if (job.platform) cdpr::write_series_csv(csv, platform_series, cables);
    else cdpr::write_series_csv(csv, series, cables);
  }
  std::cout << out.dump(2) << '\n';
  return 0;
}

int workspace(const std::vector<std::string>& args) {
  std::string grid, slices, json_path, csv_path, svg_path;
  const std::string file = parse_command_line("workspace", args,
                                              {text_flag("--grid", grid), text_flag("--slices", slices), text_flag("--json", json_path),
                                               text_flag("--csv", csv_path), text_flag("--svg", svg_path)});
  const cdpr::JobDocument job = cdpr::parse_job_text(read_input(file));
  cdpr::WorkspaceMapOptions options;
  if (!grid.empty()) options.step = number_flag("--grid", grid, "a grid step > 0 (metres)");
  std::stringstream list(slices);
  for (std::string z; std::getline(list, z, ',');)
    if (!z.empty()) options.slices.push_back(number_flag("--slices", z, "heights z1,z2,... (metres)"));
  options.validate("--grid", "--slices");
  const cdpr::WorkspaceMap map = cdpr::workspace_map(job, options, "--grid");
  nlohmann::json out = cdpr::workspace_json(job, map);
  if (!json_path.empty()) write_file(json_path, out.dump(1));
  if (!csv_path.empty()) {
    std::ostringstream csv;
    cdpr::write_workspace_csv(csv, map);
    write_file(csv_path, csv.str());
  }
  if (!svg_path.empty()) write_file(svg_path, cdpr::workspace_svg(job, map));
  out.erase("margins");  // the summary; --json and --csv have every point
  std::cout << out.dump(2) << '\n';
  return 0;
}


int run(std::vector<std::string> args) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::cerr << kUsage;
    return args.empty() ? 2 : 0;
  }
  const std::string command = args[0];
  args.erase(args.begin());
  try {
    if (command == "simulate") return simulate(args);
    if (command == "optimize") return optimize(args);
    if (command == "compare") return compare(args);
    if (command == "evaluate") return evaluate(args);
    if (command == "benchmark") return benchmark(args);
    if (command == "serve") return serve(args);
    if (command == "workspace") return workspace(args);
    if (command == "algorithms") {  // the registry, one name a line: scripts and docs read it from here
      const bool details = args.size() == 1 && args[0] == "--details";
      if (!args.empty() && !details) throw UsageError("algorithms takes no arguments but --details");
      for (const auto& a : cdpr::opt::algorithm_registry()) {
        std::cout << a.name;
        if (details)  // name, library, checkpoints?, objectives, what it is, early stop (tab-separated)
          std::cout << '\t' << a.library << '\t' << (a.checkpoints ? "checkpoints" : "-") << '\t'
                    << (a.multi_objective ? "multi-objective" : "single-objective") << '\t' << a.description
                    << "\tearly-stop:" << cdpr::opt::to_string(a.early_stop);
        std::cout << '\n';
      }
      return 0;
    }
    if (command == "presets") {  // the frame presets plant.preset accepts, as JSON (GET /v1/presets gives the same)
      if (!args.empty()) throw UsageError("presets takes no arguments");
      nlohmann::json list = nlohmann::json::array();
      for (const auto& p : cdpr::frame_presets()) list.push_back(cdpr::preset_json(p));
      std::cout << nlohmann::json{{"presets", list}}.dump(2) << '\n';
      return 0;
    }
    throw UsageError("unknown command " + command);
  } catch (const cdpr::JobError& e) {
    std::cerr << "cdpr-tune: " << e.what() << '\n';
    return 2;
  } catch (const UsageError& e) {
    std::cerr << "cdpr-tune: " << e.what() << '\n' << kUsage;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "cdpr-tune: internal error: " << e.what() << '\n';
    return 1;
  }
}

#ifdef CDPR_WITH_MPI
// CDPR_RANK_TIMEOUT: seconds a rank may be silent while it holds work before it is lost.
cdpr::mpi::RanksOptions ranks_options() {
  cdpr::mpi::RanksOptions o;
  if (const char* t = std::getenv("CDPR_RANK_TIMEOUT")) {
    const double s = number_flag("CDPR_RANK_TIMEOUT", t, "seconds > 0");
    if (!(s > 0)) throw cdpr::JobError("CDPR_RANK_TIMEOUT", std::string("expected seconds > 0, found \"") + t + "\"");
    o.timeout = std::chrono::milliseconds(static_cast<long long>(s * 1000));
    o.heartbeat = std::min(o.heartbeat, o.timeout / 4);
  }
  return o;
}
#endif

}  // namespace

int main(int argc, char** argv) {
#ifdef CDPR_WITH_MPI
  if (cdpr::mpi::launched()) {
    // Under mpirun: rank 0 runs the command; every other rank evaluates for it until it ends.
    if (argc > 1 && std::string(argv[1]) == "serve") cdpr::server::prepare_for_signals();  // before MPI's threads start
    std::optional<cdpr::mpi::Session> session;
    try {
      session.emplace(argc, argv, ranks_options());
    } catch (const cdpr::JobError& e) {
      std::cerr << "cdpr-tune: " << e.what() << '\n';
      return 2;
    } catch (const std::exception& e) {
      std::cerr << "cdpr-tune: " << e.what() << '\n';
      return 1;
    }
    if (session->rank() != 0)
      return session->serve([](const std::string& document) { return cdpr::make_problem(cdpr::parse_job_text(document)); });
    other_ranks = session->ranks();
    const int code = run(std::vector<std::string>(argv + 1, argv + argc));
    other_ranks = nullptr;
    return session->end(code);  // the other ranks stop
  }
#endif
  return run(std::vector<std::string>(argv + 1, argv + argc));
}
