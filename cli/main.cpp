// cdpr-tune: command-line front end. All I/O of the product happens here and in server/.
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "job/report.hpp"

namespace {

constexpr const char* kUsage =
    "usage: cdpr-tune <command> [options]\n"
    "  simulate [FILE|-] [--series out.csv]   closed-loop rollouts of the document's gains\n";

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::string read_input(const std::string& file) {
  if (file == "-") return std::string(std::istreambuf_iterator<char>(std::cin), {});
  std::ifstream in(file, std::ios::binary);
  if (!in) throw UsageError("cannot read " + file);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

int simulate(const std::vector<std::string>& args) {
  std::string file = "-", series_path;
  bool have_file = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--series" && i + 1 < args.size()) series_path = args[++i];
    else if (!have_file && (args[i] == "-" || args[i].rfind("--", 0) != 0)) file = args[i], have_file = true;
    else throw UsageError("simulate: unexpected argument " + args[i]);
  }
  const cdpr::JobDocument job = cdpr::parse_job_text(read_input(file));
  std::vector<cdpr::Sample> series;
  const auto out = cdpr::simulate_json(job, series_path.empty() ? nullptr : &series);
  if (!series_path.empty()) {
    std::ofstream csv(series_path);
    if (!csv) throw UsageError("cannot write " + series_path);
    cdpr::write_series_csv(csv, series, job.model.frame.actuation == cdpr::Actuation::cables ? job.model.frame.cables() : 0);
  }
  std::cout << out.dump(2) << '\n';
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::cerr << kUsage;
    return args.empty() ? 2 : 0;
  }
  const std::string command = args[0];
  args.erase(args.begin());
  try {
    if (command == "simulate") return simulate(args);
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
