// Load and soak (issue 17): a real `cdpr-tune serve --workers 2` on loopback computes two long DA
// jobs while `--clients` concurrent clients (default 200) poll job status, list jobs and follow
// event streams (reconnecting with Last-Event-ID) for `--seconds` (default 600). Every request is
// bounded in time and the loop stops by itself. Prints p50/p99/max latency, errors, and the
// server's RSS and open file descriptors sampled every second; fails (exit 1) on any error, on
// RSS growth after the first tenth of the run beyond --max-rss-growth-mb (default 64), or on more
// descriptors than clients + 64.
//   ctest's Soak.Short: cdpr_soak --seconds 20;  results/reliability.md: cdpr_soak --seconds 600
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "server/server_process.hpp"  // last: httplib's <resolv.h> macros must not meet Eigen

namespace {

using namespace cdpr::test;
using Clock = std::chrono::steady_clock;

long rss_kb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

long open_fds(pid_t pid) {
  long n = 0;
  std::error_code ec;
  for (auto it = fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec); !ec && it != fs::directory_iterator();
       it.increment(ec))
    ++n;
  return n;
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 600, max_growth_mb = 64;
  int clients = 200;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--seconds") seconds = std::stod(argv[i + 1]);
    else if (a == "--clients") clients = std::stoi(argv[i + 1]);
    else if (a == "--max-rss-growth-mb") max_growth_mb = std::stod(argv[i + 1]);
    else return std::fprintf(stderr, "usage: cdpr_soak [--seconds S] [--clients N] [--max-rss-growth-mb M]\n"), 2;
  }
  Server s = Server::start(fresh_dir("soak"), {"--workers", "2", "--max-streams", std::to_string(clients)});
  if (s.port <= 0) return std::fprintf(stderr, "soak: the service did not start\n"), 1;
  // Two jobs that outlast the soak: DA on the paper's problem, long enough, one thread each.
  std::vector<std::string> ids;
  {
    auto c = s.client();
    for (int k = 0; k < 2; ++k) {
      const json doc = {{"optimizer", {{"population", 40}, {"iterations", 100000}, {"seed", k + 1}, {"threads", 1}}},
                        {"simulation", {{"duration", 2.0}}}};
      auto r = c.Post("/v1/jobs", doc.dump(), "application/json");
      if (!r || r->status != 202) return std::fprintf(stderr, "soak: submit failed\n"), 1;
      ids.push_back(json::parse(r->body)["id"]);
    }
  }
  const Clock::time_point start = Clock::now();
  const Clock::time_point end = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  std::atomic<long> errors{0}, requests{0}, events{0};
  std::mutex m;
  std::vector<double> latencies;
  std::vector<std::thread> threads;
  for (int i = 0; i < clients; ++i)
    threads.emplace_back([&, i] {
      httplib::Client c("127.0.0.1", s.port);
      c.set_keep_alive(true);
      c.set_read_timeout(10, 0);
      c.set_connection_timeout(5, 0);
      std::vector<double> mine;
      const std::string& id = ids[static_cast<std::size_t>(i) % ids.size()];
      int last_event = 0;
      while (Clock::now() < end) {
        const auto t0 = Clock::now();
        bool ok = false;
        if (i % 4 == 3) {  // a quarter follow the event stream for up to 2 s, then reconnect where they were
          const Clock::time_point until = std::min<Clock::time_point>(end, Clock::now() + std::chrono::seconds(2));
          std::string buffer;
          auto r = c.Get(("/v1/jobs/" + id + "/events").c_str(), httplib::Headers{{"Last-Event-ID", std::to_string(last_event)}},
                         [&](const char* data, std::size_t n) {
                           buffer.append(data, n);
                           for (std::size_t at; (at = buffer.find("\n\n")) != std::string::npos; buffer.erase(0, at + 2))
                             if (buffer.rfind("id: ", 0) == 0) last_event = std::stoi(buffer.substr(4)), ++events;
                           return Clock::now() < until;
                         });
          ok = r || r.error() == httplib::Error::Canceled;  // we hung up ourselves
          ++requests;
          if (!ok) ++errors;
          continue;  // streams are not latency samples
        }
        auto r = i % 8 == 0 ? c.Get("/v1/jobs?page_size=20") : c.Get(("/v1/jobs/" + id).c_str());
        ok = r && r->status == 200;
        mine.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
        ++requests;
        if (!ok) ++errors;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      std::lock_guard lock(m);
      latencies.insert(latencies.end(), mine.begin(), mine.end());
    });
  // Sample the server once a second.
  long rss_warm = -1, rss_max = 0, rss_end = 0, fds_max = 0;
  while (Clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::seconds(1));
    const long rss = rss_kb(s.pid), fds = open_fds(s.pid);
    if (rss_warm < 0 && Clock::now() - start >= std::chrono::duration<double>(seconds / 10)) rss_warm = rss;
    rss_max = std::max(rss_max, rss), fds_max = std::max(fds_max, fds), rss_end = rss;
  }
  for (auto& t : threads) t.join();
  bool healthy = false;
  {
    auto c = s.client();
    auto h = c.Get("/healthz");
    healthy = h && h->status == 200;
    for (const auto& id : ids) c.Post(("/v1/jobs/" + id + ":cancel").c_str(), "{}", "application/json");
  }
  const int status = s.terminate();
  std::sort(latencies.begin(), latencies.end());
  const auto q = [&](double p) { return latencies.empty() ? 0.0 : latencies[static_cast<std::size_t>(p * (latencies.size() - 1))]; };
  const double growth_mb = (rss_max - std::max(rss_warm, 0L)) / 1024.0;
  std::printf("soak: %.0f s, %d clients, 2 jobs computing: %ld requests (%zu timed), %ld stream events\n", seconds, clients,
              requests.load(), latencies.size(), events.load());
  std::printf("soak: latency p50 %.2f ms, p99 %.2f ms, max %.2f ms; errors %ld\n", q(0.5), q(0.99), latencies.empty() ? 0 : latencies.back(),
              errors.load());
  std::printf("soak: server RSS %.1f MB after warm-up, %.1f MB max, %.1f MB at the end (growth %.1f MB); fds max %ld\n",
              rss_warm / 1024.0, rss_max / 1024.0, rss_end / 1024.0, growth_mb, fds_max);
  const bool exit_ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  std::printf("soak: /healthz after %s, clean exit %s\n", healthy ? "ok" : "FAILED", exit_ok ? "ok" : "FAILED");
  const bool ok = errors == 0 && healthy && exit_ok && growth_mb <= max_growth_mb && fds_max <= clients + 64;
  return ok ? 0 : 1;
}
