// Issue 5: status requests stay fast while a job computes. Starts the service in-process on a free
// loopback port with a fresh store, submits the paper's full DA job (all cores), then 200 concurrent
// clients each send 25 GET /v1/jobs/{id} on their own keep-alive connection. Prints p50/p99/max.
// Run: build/benchmarks/cdpr_status_latency
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <thread>
#include <vector>

#include "server/service.hpp"

#include <httplib.h>

int main() {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("cdpr-latency-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  cdpr::server::ServiceOptions o;
  o.port = 0;
  o.data_dir = dir.string();
  cdpr::server::Service service(o);
  const int port = service.bind();
  std::thread server([&] { service.run(); });
  httplib::Client submit("127.0.0.1", port);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const auto r = submit.Post("/v1/jobs", "{}", "application/json");  // the paper's job: 100 × 250
  if (!r || r->status != 202) {
    std::fprintf(stderr, "submit failed\n");
    return 1;
  }
  const std::string path = r->get_header_value("Location");
  std::this_thread::sleep_for(std::chrono::seconds(1));  // let it compute
  const int clients = 200, each = 25;
  std::vector<double> latencies, connects;
  std::mutex m;
  int errors = 0;
  std::vector<std::thread> threads;
  for (int i = 0; i < clients; ++i)
    threads.emplace_back([&] {
      httplib::Client c("127.0.0.1", port);
      c.set_keep_alive(true);
      c.set_tcp_nodelay(true);
      std::vector<double> mine;
      int bad = 0;
      {  // connect (and the first request) outside the measurement: its time is reported apart
        const auto t0 = std::chrono::steady_clock::now();
        if (!c.Get(path.c_str())) ++bad;
        const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        std::lock_guard lock(m);
        connects.push_back(ms);
      }
      for (int k = 0; k < each; ++k) {
        const auto t0 = std::chrono::steady_clock::now();
        const auto res = c.Get(path.c_str());
        mine.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        if (!res || res->status != 200) ++bad;
      }
      std::lock_guard lock(m);
      latencies.insert(latencies.end(), mine.begin(), mine.end());
      errors += bad;
    });
  for (auto& t : threads) t.join();
  std::sort(latencies.begin(), latencies.end());
  auto q = [&](double p) { return latencies[static_cast<std::size_t>(p * (latencies.size() - 1))]; };
  const auto status = submit.Get(path.c_str());
  std::printf("%zu GET %s from %d concurrent clients while the paper's DA job ran (status now: %s)\n", latencies.size(),
              path.c_str(), clients, status && status->body.find("\"running\"") != std::string::npos ? "running" : "not running");
  std::printf("latency p50 %.2f ms, p99 %.2f ms, max %.2f ms; errors %d\n", q(0.5), q(0.99), latencies.back(), errors);
  std::sort(connects.begin(), connects.end());
  std::printf("first request of each client (connect included): p50 %.2f ms, max %.2f ms\n",
              connects[connects.size() / 2], connects.back());
  service.stop();
  server.join();
  fs::remove_all(dir);
  return errors == 0 ? 0 : 1;
}
