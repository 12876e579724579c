// Regression tests for the defects a hostile-but-fair probe found (issue 17, "Defects already
// known"), each against a real `cdpr-tune serve` process on loopback, with the probe's own input:
// before the fixes these were a crash, a 500, a 202 for unbounded work, or a starved /healthz.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <algorithm>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include <sqlite3.h>

#include "server/server_process.hpp"  // last: httplib's <resolv.h> macros must not meet Eigen

namespace {

using namespace cdpr::test;
using Clock = std::chrono::steady_clock;

// POSTs raw bytes; the answer must be JSON (an error object for a 4xx) whatever the bytes were.
json post_raw(httplib::Client& c, const std::string& path, const std::string& body, int expect) {
  auto r = c.Post(path.c_str(), body, "application/json");
  EXPECT_TRUE(r) << path;
  if (!r) return json();
  EXPECT_EQ(r->status, expect) << r->body;
  json j;
  EXPECT_NO_THROW(j = json::parse(r->body)) << r->body;
  return j;
}

void expect_alive(httplib::Client& c) {
  auto r = c.Get("/healthz");
  ASSERT_TRUE(r) << "the server no longer answers";
  EXPECT_EQ(r->status, 200);
}


// Defect 1: a 120 KB body of nested brackets overflowed the stack in the error path (SIGSEGV).
TEST(Hardening, DeeplyNestedBodiesAreA400NotACrash) {
  Server s = Server::start(fresh_dir("deep"));
  auto c = s.client();
  for (const std::size_t depth : {65ul, 10'000ul, 60'000ul}) {
    const std::string arrays = std::string(depth, '[') + std::string(depth, ']');
    const std::string objects = [&] {
      std::string t;
      for (std::size_t i = 0; i < depth; ++i) t += "{\"a\":";
      return t + "1" + std::string(depth, '}');
    }();
    for (const char* path : {"/v1/simulate", "/v1/jobs"}) {
      for (const auto& body : {arrays, objects}) {
        const json e = post_raw(c, path, body, 400);
        EXPECT_NE(e["error"]["message"].get<std::string>().find("nested at most 64 deep"), std::string::npos) << e.dump();
      }
    }
    expect_alive(c);
  }
  // 64 levels is still JSON we read (and refuse for what it is, not for its depth).
  const json e = post_raw(c, "/v1/simulate", std::string(63, '[') + std::string(63, ']'), 400);
  EXPECT_EQ(e["error"]["message"], "document: expected an object, found " + std::string(57, '[') + "...");
}

// Defect 2: algorithms × seeds × population × iterations wrapped to 0 and the job was accepted.
TEST(Hardening, TheEvaluationCapDoesNotWrap) {
  Server s = Server::start(fresh_dir("wrap"));
  auto c = s.client();
  json doc = {{"kind", "compare"}, {"algorithms", json::array()}, {"seeds", 512},
              {"problem", {{"type", "function"}, {"name", "sphere"}, {"dim", 1}}},
              {"optimizer", {{"population", 524288}, {"iterations", 67108864}}}};
  for (int i = 0; i < 1024; ++i) doc["algorithms"].push_back("da");
  const json e = post(c, "/v1/jobs", doc, 400);
  EXPECT_EQ(e["error"]["field"], "seeds");
  EXPECT_NE(e["error"]["message"].get<std::string>().find("more than 9223372036854775807"), std::string::npos) << e.dump();
  EXPECT_EQ(get(c, "/v1/jobs")["jobs"].size(), 0u);  // nothing was queued
}

// Defect 3: work no cap bounded — DA's O(P²) neighbour search, population × dimension memory,
// chunked bodies past --max-body, huge time series and trajectory tables.
TEST(Hardening, EveryKindOfWorkIsCapped) {
  Server s = Server::start(fresh_dir("work"), {"--max-body", "4096"});
  auto c = s.client();
  // 10^6 dragonflies × 10 iterations: 10^7 evaluations (at the cap) but 10^13 neighbour pairs.
  json e = post(c, "/v1/jobs", {{"optimizer", {{"population", 1000000}, {"iterations", 10}}}}, 400);
  EXPECT_EQ(e["error"]["field"], "optimizer.population");
  EXPECT_NE(e["error"]["message"].get<std::string>().find("--max-neighbour-pairs"), std::string::npos) << e.dump();
  // dim 1000 × population 10^6 is 10^9 values to hold (≈ 16 GB with DA's arrays).
  e = post(c, "/v1/jobs",
           {{"problem", {{"type", "function"}, {"name", "sphere"}, {"dim", 1000}}},
            {"optimizer", {{"population", 1000000}, {"iterations", 1}}}},
           400);
  EXPECT_EQ(e["error"]["field"], "optimizer.population");
  EXPECT_NE(e["error"]["message"].get<std::string>().find("--max-state-values"), std::string::npos) << e.dump();
  // A rollout of 10^7 steps holds 720 MB of reference table: over --max-table-bytes.
  e = post(c, "/v1/jobs", {{"simulation", {{"duration", 10000.0}}}, {"optimizer", {{"population", 2}, {"iterations", 1}}}}, 400);
  EXPECT_EQ(e["error"]["field"], "simulation");
  EXPECT_NE(e["error"]["message"].get<std::string>().find("--max-table-bytes"), std::string::npos) << e.dump();
  // A chunked body is held to --max-body like one with a Content-Length. The client counts what it
  // handed to the kernel; loopback buffers absorb several MB before a slow server has read its
  // first 4 KB (a 1 MB body once passed into them whole under load), so send 8192 × the cap: no
  // buffer holds that, only a server that reads it all.
  constexpr std::size_t kBody = std::size_t{32} << 20;
  std::size_t sent = 0;
  auto r = c.Post(
      "/v1/simulate",
      [&](std::size_t, httplib::DataSink& sink) {
        const std::string piece(1024, ' ');
        if (sent >= kBody) return sink.done(), true;
        sent += piece.size();
        return sink.write(piece.data(), piece.size());
      },
      "application/json");
  if (r) {
    EXPECT_EQ(r->status, 413) << r->body;  // (or the connection was closed on the client mid-body)
  }
  EXPECT_LT(sent, kBody) << "the server read the whole chunked body";
  auto c2 = s.client();
  expect_alive(c2);
  // A time series beyond --max-series-samples (default 10^5) is refused, naming "series".
  e = post(c2, "/v1/simulate", {{"simulation", {{"duration", 200.0}}}, {"series", true}}, 400);
  EXPECT_EQ(e["error"]["field"], "series");
  // The same duration without the series is within the synchronous cap.
  EXPECT_EQ(post(c2, "/v1/simulate", {{"simulation", {{"duration", 200.0}}}}, 200)["scenarios"].size(), 1u);
}

// The series is written as text now, not as a JSON tree: it must still be the same JSON.
TEST(Hardening, TheSeriesTextIsTheSeriesJson) {
  Server s = Server::start(fresh_dir("series"));
  auto c = s.client();
  const json doc = {{"simulation", {{"duration", 0.05}}}, {"scenarios", {{{"name", "a"}}, {{"name", "b"}, {"mass_scale", 1.1}}}}};
  json with = doc;
  with["series"] = true;
  const json out = post(c, "/v1/simulate", with, 200);
  EXPECT_EQ(out["scenarios"], post(c, "/v1/simulate", doc, 200)["scenarios"]);
  const json& series = out["series"];
  ASSERT_EQ(series["t"].size(), 51u);
  for (const char* key : {"error", "position", "reference", "tensions"}) EXPECT_EQ(series[key].size(), 51u) << key;
  EXPECT_EQ(series["position"][0].size(), 3u);
  EXPECT_EQ(series["tensions"][0].size(), 4u);
  EXPECT_EQ(series["t"][1], 0.001);
  EXPECT_EQ(series["tensions"][50].size(), 0u);  // none applied after the last sample
}

// Defect 4: bytes that are not UTF-8 (or a message cut inside a character) became a 500.
TEST(Hardening, InputThatIsNotUtf8IsA400WithValidJson) {
  Server s = Server::start(fresh_dir("utf8"));
  auto c = s.client();
  const std::string cut = "{\"plant\":{\"actuation\":\"" + std::string(55, 'a') + "\xe2\x82\xac\xe2\x82\xac\"}}";
  for (const std::string& body : {std::string("\xc3\xa9"), std::string("\xff"), std::string("{\"plant\":{\"mass\":\xc3\xa9}}"),
                                  std::string("{\"plant\":{\"mass\":\xff}}"), std::string("{\"a\xff\":1}"), cut}) {
    for (const char* path : {"/v1/simulate", "/v1/jobs"}) {
      const json e = post_raw(c, path, body, 400);
      EXPECT_TRUE(e["error"]["message"].is_string()) << e.dump();
    }
  }
  const json e = post_raw(c, "/v1/simulate", cut, 400);
  EXPECT_EQ(e["error"]["field"], "plant.actuation");
  const std::string message = e["error"]["message"];
  EXPECT_EQ(message.substr(message.size() - 58), std::string(55, 'a') + "...")
      << "the cut falls before the character it would split: " << e.dump();
  EXPECT_EQ(post_raw(c, "/v1/simulate", "\xff", 400)["error"]["message"].get<std::string>().find("last read: '\\xff'") !=
                std::string::npos,
            true);
}

// Defect 5: connections alone used up the HTTP threads and starved /healthz.
TEST(Hardening, IdleConnectionsAndOpenStreamsDoNotStarveHealthz) {
  Server s = Server::start(fresh_dir("conns"), {"--max-streams", "40"});
  auto c = s.client();
  std::vector<Socket> idle;
  for (int i = 0; i < 300; ++i) idle.emplace_back(s.port);
  EXPECT_LT(healthz_seconds(s.port), 1.0) << "300 idle connections";
  idle.clear();
  // A job that stays running while the streams are open.
  const json job = {{"simulation", {{"duration", 2.0}}}, {"optimizer", {{"population", 64}, {"iterations", 100000}}}};
  const std::string id = post(c, "/v1/jobs", job, 202)["id"];
  const std::string request = "GET /v1/jobs/" + id + "/events HTTP/1.1\r\nHost: x\r\n\r\n";
  std::vector<Socket> streams;
  int accepted = 0, refused = 0;
  for (int i = 0; i < 60; ++i) {
    streams.emplace_back(s.port, request);
    const std::string head = streams.back().read_some(5);
    if (head.rfind("HTTP/1.1 200", 0) == 0) ++accepted;
    else if (head.rfind("HTTP/1.1 503", 0) == 0) ++refused;
  }
  EXPECT_EQ(accepted, 40);
  EXPECT_EQ(refused, 20);
  EXPECT_LT(healthz_seconds(s.port), 1.0) << "with every stream slot taken";
  // Closed streams give their slots back within a keep-alive interval (≈ 1 s), not 30 s.
  streams.clear();
  bool again = false;
  for (int i = 0; i < 50 && !again; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    Socket probe(s.port, request);
    again = probe.read_some(5).rfind("HTTP/1.1 200", 0) == 0;
  }
  EXPECT_TRUE(again) << "the slots of closed streams did not come back";
  post(c, "/v1/jobs/" + id + ":cancel", json::object(), 200);
}

// Item 5: a long synchronous simulation (at POST /v1/simulate's cap) does not hold up /healthz.
TEST(Hardening, ALongSimulateDoesNotBlockHealthz) {
  Server s = Server::start(fresh_dir("longsim"));
  std::thread simulate([&] {
    auto c = s.client();
    post(c, "/v1/simulate", {{"simulation", {{"duration", 999.0}}}}, 200);  // 999 000 steps, ≈ 1 s
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  double worst = 0;
  for (int i = 0; i < 10; ++i) worst = std::max(worst, healthz_seconds(s.port));
  simulate.join();
  EXPECT_LT(worst, 0.5);
}

// Defect 6: std::regex route matching recursed once per character of the path.
TEST(Hardening, LongPathsAreRefusedBeforeRouting) {
  Server s = Server::start(fresh_dir("path"));
  auto c = s.client();
  for (const std::size_t n : {300ul, 4000ul, 8100ul}) {
    const std::string path = "/v1/jobs/" + std::string(n, 'a');
    auto r = c.Get(path.c_str());
    ASSERT_TRUE(r) << n;
    EXPECT_EQ(r->status, 414) << n;
    EXPECT_TRUE(json::accept(r->body)) << r->body;
    auto c2 = s.client();
    expect_alive(c2);
  }
  get(c, "/v1/jobs/" + std::string(200, 'a'), 404);  // under the cap: routed, no such job
}

// Defect 7: cancelling a compare job waited for the run in progress to end.
TEST(Hardening, CancellingACompareJobStopsTheRunInProgress) {
  Server s = Server::start(fresh_dir("cmpcancel"));
  auto c = s.client();
  const json doc = {{"kind", "compare"}, {"algorithms", {"da", "random"}}, {"seeds", 2},
                    {"simulation", {{"duration", 2.0}}}, {"optimizer", {{"population", 16}, {"iterations", 20000}}}};
  const auto [done, seconds] = cancel_running(c, post(c, "/v1/jobs", doc, 202)["id"], 200);
  EXPECT_EQ(done["status"], "cancelled");
  EXPECT_LT(seconds, 2.0);
  EXPECT_EQ(done["progress"]["iteration"], 0) << "no run of 20 000 iterations finished";
}

// Defect 8: loose query parsing and 404 for a known route's other methods.
TEST(Hardening, QueriesAreParsedWholeAndOtherMethodsGet405) {
  Server s = Server::start(fresh_dir("query"));
  auto c = s.client();
  for (const char* q : {"page_size=5abc", "page_size=1e3", "page_size=-1", "page_size=", "page_token=-1",
                        "page_token=zz", "page_token=0", "page_size=99999999999999999999"}) {
    const json e = get(c, std::string("/v1/jobs?") + q, 400);
    EXPECT_EQ(e["error"]["field"], std::string(q).substr(0, std::string(q).find('='))) << q;
  }
  get(c, "/v1/jobs?page_size=5");
  get(c, "/v1/jobs?page_token=ff");
  auto r = c.Put("/v1/jobs", "{}", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 405);
  EXPECT_EQ(r->get_header_value("Allow"), "GET, POST");
  r = c.Patch("/v1/jobs/0123456789abcdef", "{}", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 405);
  EXPECT_EQ(r->get_header_value("Allow"), "GET, DELETE");
  r = c.Get("/v1/simulate");
  EXPECT_EQ(r->status, 405);
  EXPECT_EQ(r->get_header_value("Allow"), "POST");
  EXPECT_EQ(c.Get("/v1/nothing")->status, 404);
}

// A zero-length jobs.db (a truncated store) used to start an empty store silently.
TEST(Hardening, AnEmptyStoreFileIsAStartUpError) {
  const fs::path dir = fresh_dir("empty");
  fs::create_directories(dir);
  std::ofstream(dir / "jobs.db").close();
  Server s = Server::start(dir);
  EXPECT_EQ(s.pid, -1) << "the server must refuse to start (exit 1)";
}

// A stored job that no longer parses (here: `"optimizer": null`, which an older build accepted as
// "the default" and once made every restart fail with "cannot use value() with null") fails that
// job, never the service's start (issue 11).
TEST(Hardening, AStoredJobNeverStopsTheServiceFromStarting) {
  const fs::path dir = fresh_dir("nullopt");
  std::string id;
  {
    Server s = Server::start(dir);
    auto c = s.client();
    EXPECT_EQ(post(c, "/v1/jobs", json{{"optimizer", nullptr}}, 400)["error"]["field"], "optimizer");
    id = post(c, "/v1/jobs", json{{"simulation", {{"duration", 2.0}}}}, 202)["id"];
    ASSERT_GE(wait_iteration(c, id, 2), 2);
    s.kill9();
  }
  {  // what an older build stored
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((dir / "jobs.db").c_str(), &db), SQLITE_OK);
    const std::string sql = "UPDATE jobs SET request = '{\"optimizer\": null}' WHERE id = '" + id + "'";
    EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
  }
  Server again = Server::start(dir);
  ASSERT_GT(again.port, 0) << "the service did not start";
  auto c = again.client();
  const json job = get(c, "/v1/jobs/" + id, 200);
  EXPECT_EQ(job["status"], "failed");
  EXPECT_NE(job["error"].get<std::string>().find("cannot resume: optimizer"), std::string::npos) << job.dump();
}

}  // namespace
