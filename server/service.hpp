#pragma once
// `cdpr-tune serve`: the HTTP job service (cpp-httplib): middleware and routes. Handlers validate,
// store and answer; they never optimise. The parts that know no HTTP are beside it: the job runner
// (job_runner.hpp: queue, workers, checkpoints, resume), request decoding and the job resource
// (job_request.hpp), the store (job_store.hpp), events (events.hpp), metrics (metrics.hpp); the
// HTTP plumbing that knows no jobs is http_support.hpp.
#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "job/work.hpp"
#include "server/job_runner.hpp"
#include "server/job_store.hpp"
#include "server/metrics.hpp"

#include <string_view>


namespace httplib {
struct Request;
struct Response;
}  // namespace httplib

namespace cdpr::server {
class HttpServer;  // cpp-httplib's Server with the service's connection loop (http_support.hpp)
struct Route;      // a row of the route table (routes.hpp)
}

namespace cdpr::server {

struct ServiceOptions {
  std::string host = "127.0.0.1";   // loopback by default
  int port = 8080;                  // 0: any free port
  std::string data_dir = "./var";
  int workers = 1;                  // jobs at a time, all evaluated by one broker on `threads` threads
  /// Other processes that evaluate too (MPI ranks under mpirun; distributed/mpi_ranks.hpp), not
  /// owned; null: this process alone.
  opt::RemoteEvaluator* remote = nullptr;
  int threads = 0;                  // the evaluation broker's threads (0 = all cores); a job's
                                    // optimizer.threads applies to the CLI only (the bits are the same)
  std::string token;                // non-empty: every request but /healthz needs "Authorization: Bearer <token>"
  std::size_t max_body = 1 << 20;   // bytes; larger bodies get 413
  int max_queue = 100;              // queued jobs; more get 429 + Retry-After
  WorkCaps caps;                    // what one job may ask for (job/work.hpp); more get 400 naming the field
  long long max_simulate_steps = 1'000'000;  // POST /v1/simulate: steps × substeps × scenarios
  long long max_series_samples = 100'000;    // POST /v1/simulate with "series": samples (≈ 250 B of JSON each)
  long long max_workspace_points = 1'000'000;  // POST /v1/workspace: grid points (≈ 1 µs each with 4 cables, 5 µs with 16)
  long long max_candidates = 250'000;  // an optimize job's candidates stored whole (10 × the paper's job; ≈ 200 B each
                                       // at 18 parameters); after them, only those that improve the best cost
  int http_threads = 1024;          // most connection threads; the pool grows to this as connections arrive
                                    // (an idle keep-alive client holds one for up to 5 s)
  int max_streams = 128;            // open /events streams; more get 503 + Retry-After
  double request_timeout_s = 30;    // a request's headers and body in total; then closed (400 or 408)
  int max_connections = 0;          // open connections (0: connection_cap()); one more closes the
                                    // connection that has waited longest for a request
  /// The connection cap in force: max_connections, or http_threads - 16 (half of them below 32).
  int connection_cap() const {
    return max_connections > 0 ? max_connections : http_threads >= 32 ? http_threads - 16 : std::max(1, http_threads / 2);
  }
};

class Service {
 public:
  /// Opens the store (StoreError on a corrupt or foreign one) and re-queues unfinished jobs.
  explicit Service(ServiceOptions options);
  ~Service();

  /// Binds the listening socket; returns the port (useful with port 0).
  int bind();
  /// Serves until stop(); starts the workers.
  void run();
  void stop();

  /// Answers one raw HTTP/1.1 request (bytes as a client sends them) as a connection thread would,
  /// without a socket: the answer's bytes. For the fuzz target of the request path (tests/fuzz/).
  /// A streamed answer is cut after its first chunk.
  std::string handle_raw(std::string_view request);

 private:
  friend const std::vector<Route>& route_table();  // the table names the handlers below

  void configure();  // the server's limits, middleware, errors and logger
  void routes();     // every row of the route table (routes.hpp) registered with its handler
  /// The checks before a body is read or a handler runs; true: answered (a refusal).
  bool admit(const httplib::Request& req, httplib::Response& res);
  void invalidate(const std::string& id);  // the writer re-reads and re-caches: readers never stampede

  // The route table's handlers (RouteHandler), one file per resource.
  using Req = httplib::Request;
  using Res = httplib::Response;
  using Body = std::string;
  // server/handlers/jobs.cpp
  void submit_job(const Req& req, Res& res, const Body& body);
  void list_jobs(const Req& req, Res& res, const Body& body);
  void get_job(const Req& req, Res& res, const Body& body);
  void delete_job(const Req& req, Res& res, const Body& body);
  void cancel_job(const Req& req, Res& res, const Body& body);
  void job_convergence(const Req& req, Res& res, const Body& body);
  void job_candidates(const Req& req, Res& res, const Body& body);
  void job_candidate(const Req& req, Res& res, const Body& body);
  void job_events(const Req& req, Res& res, const Body& body);
  // server/handlers/simulate.cpp
  void simulate(const Req& req, Res& res, const Body& body);
  // server/handlers/workspace.cpp
  void workspace(const Req& req, Res& res, const Body& body);
  // server/handlers/catalog.cpp
  void presets(const Req& req, Res& res, const Body& body);
  // server/handlers/ranks.cpp
  void ranks(const Req& req, Res& res, const Body& body);
  // server/handlers/dashboard.cpp
  void dashboard_page(const Req& req, Res& res, const Body& body);
  void dashboard_file(const Req& req, Res& res, const Body& body);
  // server/handlers/operations.cpp
  void healthz(const Req& req, Res& res, const Body& body);
  void metrics(const Req& req, Res& res, const Body& body);
  void openapi(const Req& req, Res& res, const Body& body);

  ServiceOptions options_;
  JobStore store_;
  std::mutex submit_mutex_;  // an Idempotency-Key's look-up and its job's insert, as one step
  std::unique_ptr<HttpServer> http_;
  // Every job's evaluations go through this one broker (optimizer/broker.hpp): two jobs at once
  // share its lanes and cores instead of each starting threads for all cores.
  opt::EvaluationBroker broker_;
  JobRunner runner_;
  std::atomic<bool> stopping_{false};
  std::atomic<int> streams_{0};  // open /events streams
  // GET /v1/jobs/{id} answers from here: the serialised resource, dropped whenever the job changes.
  std::mutex cache_mutex_;
  struct Cached {
    unsigned long long generation = 0;  // bumped by every invalidate()
    std::string body;                   // empty: not cached
  };
  std::map<std::string, Cached> resources_;
  int listen_socket_ = -1;
  RequestCounter requests_;
};

/// The OpenAPI 3.1 description of every route, body and error.
std::string openapi_document();

}  // namespace cdpr::server
