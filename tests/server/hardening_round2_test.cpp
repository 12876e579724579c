// Regression tests for the second hardening probe (issue 29), each against a real `cdpr-tune serve`
// process on loopback with the probe's own input. Before the fixes these were an aborted start, a
// 500 for a whole listing, a body read whole without a cap, a forged /metrics line, a POST refused
// or a half-closed client left without an answer.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <chrono>
#include <fstream>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <sqlite3.h>

#include "server/server_process.hpp"  // last: httplib's <resolv.h> macros must not meet Eigen

namespace {

using namespace cdpr::test;
using Clock = std::chrono::steady_clock;

// Runs SQL on a stopped service's store (what a disk error, a hand edit or an older build leaves).
void edit_store(const fs::path& dir, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((dir / "jobs.db").c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err), SQLITE_OK) << (err ? err : "");
  sqlite3_free(err);
  sqlite3_close(db);
}

// D4: one unreadable row fails alone. A running job's checkpoint x'ff00ff' aborted every start (exit
// 134); a bad status, request or progress made GET /v1/jobs a 500 for the whole list; an error or a
// note holding byte 0xFF made GET /v1/jobs/{id} a 500.
TEST(Hardening, AnUnreadableStoredRowFailsAloneAndIsListed) {
  const fs::path dir = fresh_dir("badrows");
  std::vector<std::string> ids;
  {
    Server s = Server::start(dir);
    auto c = s.client();
    const json small = {{"simulation", {{"duration", 0.05}}}, {"optimizer", {{"population", 8}, {"iterations", 2}}}};
    const json long_job = {{"simulation", {{"duration", 5.0}}}, {"optimizer", {{"population", 20}, {"iterations", 5000}}}};
    std::vector<std::string> small_ids;
    for (int i = 0; i < 4; ++i) small_ids.push_back(post(c, "/v1/jobs", small, 202)["id"]);
    for (const auto& id : small_ids) wait_finished(c, id);
    ids.push_back(post(c, "/v1/jobs", long_job, 202)["id"]);
    ids.insert(ids.end(), small_ids.begin(), small_ids.end());
    ASSERT_GE(wait_iteration(c, ids[0], 2), 2);  // running, with a checkpoint
    s.kill9();
  }
  edit_store(dir, "UPDATE jobs SET checkpoint = x'ff00ff' WHERE id = '" + ids[0] + "';"
                  "UPDATE jobs SET status = 'bogus' WHERE id = '" + ids[1] + "';"
                  "UPDATE jobs SET request = '{\"optimizer\":' WHERE id = '" + ids[2] + "';"
                  "UPDATE jobs SET progress = 'not json', error = x'6261642062797465ff' WHERE id = '" + ids[3] + "';"
                  "UPDATE jobs SET note = x'ff', error = x'ff', progress = '{\"iterations\": \"x\"}' WHERE id = '" + ids[4] + "';");
  Server again = Server::start(dir);
  ASSERT_GT(again.port, 0) << "the service did not start (exit " << -again.pid << ")";
  auto c = again.client();
  const json cp = wait_finished(c, ids[0]);
  EXPECT_EQ(cp["status"], "failed");
  EXPECT_NE(cp.value("error", "").find("stored checkpoint"), std::string::npos) << cp.dump();
  const json list = get(c, "/v1/jobs?page_size=100");
  ASSERT_EQ(list["jobs"].size(), 5u) << list.dump();
  const json failed = get(c, "/v1/jobs?status=failed&page_size=100");
  EXPECT_EQ(failed["jobs"].size(), 4u) << "the bogus status, the bad request, the bad progress and the checkpoint";
  const char* field[] = {"checkpoint", "status", "request", "progress"};
  for (int i = 0; i < 4; ++i) {
    const json j = get(c, "/v1/jobs/" + ids[i]);
    EXPECT_EQ(j["status"], "failed") << j.dump();
    EXPECT_NE(j.value("error", "").find(field[i]), std::string::npos) << field[i] << ": " << j.dump();
  }
  EXPECT_NE(get(c, "/v1/jobs/" + ids[3])["error"].get<std::string>().find("bad byte\\xff"), std::string::npos);
  const json five = get(c, "/v1/jobs/" + ids[4]);
  EXPECT_EQ(five["status"], "succeeded") << "text that is not UTF-8 is quoted, the job is otherwise readable";
  EXPECT_EQ(five["note"], "\\xff");
  // Its progress is an object whose iterations are not a number: its event stream ends, the
  // service stays (the stream's reader ran outside cpp-httplib's try, and the exception ended it).
  c.Get(("/v1/jobs/" + ids[4] + "/events").c_str());
  EXPECT_EQ(get(c, "/healthz")["status"], "ok") << "the service ended with the stream";
  auto m = c.Get("/metrics");
  ASSERT_TRUE(m);
  EXPECT_NE(m->body.find("cdpr_jobs{status=\"failed\"} 4"), std::string::npos) << m->body.substr(0, 400);
  // The service still runs jobs.
  const json ok = wait_finished(c, post(c, "/v1/jobs", kSmall, 202)["id"]);
  EXPECT_EQ(ok["status"], "succeeded");
}

std::string status_line(const std::string& answer) { return answer.substr(0, answer.find("\r\n")); }

// D2: --max-body holds on every route, before authentication and routing: a chunked body where no
// route reads one is refused unread (it was read whole: 128 MiB to :cancel or /healthz took RSS
// from 69 to 320 MB), and so is any body without the token.
TEST(Hardening, AChunkedBodyIsNeverReadWhereNoRouteTakesOne) {
  Server s = Server::with_token(fresh_dir("chunked"));
  const std::string chunk = "10000\r\n" + std::string(0x10000, 'x') + "\r\n";  // 64 KiB, then never the last chunk
  struct Case {
    std::string request;
    const char* status;
  } cases[] = {
      {"POST /v1/jobs/0123456789abcdef:cancel HTTP/1.1\r\nAuthorization: Bearer s3cret\r\n", "HTTP/1.1 413"},
      {"POST /healthz HTTP/1.1\r\nAuthorization: Bearer s3cret\r\n", "HTTP/1.1 405"},
      {"POST / HTTP/1.1\r\n", "HTTP/1.1 401"},  // only GET / is open
      {"POST /v1/jobs HTTP/1.1\r\n", "HTTP/1.1 401"},  // the route reads a body, but not without the token
      {"PUT /nowhere HTTP/1.1\r\nAuthorization: Bearer s3cret\r\n", "HTTP/1.1 404"},
  };
  for (const Case& c : cases) {
    Socket sock(s.port, c.request + "Host: x\r\nTransfer-Encoding: chunked\r\n\r\n" + chunk);
    const auto t0 = Clock::now();
    const std::string answer = sock.read_all(3);
    EXPECT_EQ(status_line(answer).substr(0, 12), c.status) << c.request << answer.substr(0, 200);
    EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 2.0) << c.request << ": waited for the body";
    EXPECT_NE(answer.find("Connection: close"), std::string::npos) << c.request;
  }
  // A GET's body is never read by cpp-httplib: it would be parsed as the next request.
  Socket get_body(s.port, "GET /healthz HTTP/1.1\r\nHost: x\r\nContent-Length: 30\r\n\r\nGET /smuggled HTTP/1.1\r\nX: y\r\n\r\n");
  const std::string got = get_body.read_all(3);
  EXPECT_EQ(status_line(got).substr(0, 12), "HTTP/1.1 413") << got.substr(0, 200);
  EXPECT_EQ(got.find("HTTP/1.1", 12), std::string::npos) << "a second answer: the body was read as a request";
  // A Content-Length over --max-body is a 413 before the token is asked for.
  Socket big(s.port, "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Length: 99999999\r\n\r\n");
  EXPECT_EQ(status_line(big.read_all(3)).substr(0, 12), "HTTP/1.1 413");
}

// D3: no label of /metrics comes from a request. A 401 for a path holding a forged line used to put
// that line into /metrics, and 2 000 unique paths doubled its size.
TEST(Hardening, MetricsLabelsComeFromTheRouteTable) {
  Server s = Server::with_token(fresh_dir("metrics"));
  auto c = s.client();
  EXPECT_EQ(c.Get("/zz%22%7D%201%0Acdpr_jobs%7Bstatus=%22pwned2%22%7D%207%0A%23")->status, 401);
  for (int i = 0; i < 300; ++i) c.Get(("/unique-" + std::to_string(i)).c_str());
  for (int i = 0; i < 20; ++i) Socket(s.port, "BOGUS" + std::to_string(i) + " /healthz HTTP/1.1\r\n\r\n").read_some(2);
  c.set_bearer_token_auth("s3cret");
  auto m = c.Get("/metrics");
  ASSERT_TRUE(m);
  ASSERT_EQ(m->status, 200);
  EXPECT_EQ(m->body.find("pwned2"), std::string::npos) << "a request's text reached /metrics";
  EXPECT_EQ(m->body.find("unique-"), std::string::npos);
  EXPECT_EQ(m->body.find("BOGUS"), std::string::npos) << "an unparsed request line's first word as a method label";
  EXPECT_NE(m->body.find("method=\"(other)\""), std::string::npos);
  int lines = 0;
  for (std::size_t at = 0; (at = m->body.find("route=\"(unmatched)\"", at)) != std::string::npos; ++at) ++lines;
  EXPECT_EQ(lines, 2) << "one line for the 401s of every unmatched path, one for the 400s of unparsed request lines";
  for (std::size_t at = 0; (at = m->body.find('\n', at)) != std::string::npos; ++at) {
    const std::size_t start = m->body.rfind('\n', at - 1) + 1;
    const std::string line = m->body.substr(start, at - start);
    EXPECT_TRUE(line.empty() || line[0] == '#' || line.rfind("cdpr_", 0) == 0) << line;
  }
}

// D5: the bearer scheme is case-insensitive (RFC 7235) and the token is compared whole.
TEST(Hardening, TheBearerSchemeIsCaseInsensitiveAndTheTokenWhole) {
  Server s = Server::with_token(fresh_dir("bearer"));
  auto c = s.client();
  const std::pair<const char*, int> cases[] = {{"Bearer s3cret", 200}, {"bearer s3cret", 200}, {"BEARER s3cret", 200},
                                               {"Bearer s3creT", 401}, {"Bearer s3cre", 401},  {"Bearer s3crets", 401},
                                               {"Basic s3cret", 401},  {"Bearers3cret", 401},  {"", 401}};
  for (const auto& [header, status] : cases) {
    auto r = c.Get("/v1/presets", {{"Authorization", header}});
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, status) << "Authorization: " << header;
  }
}

// D6: a POST without Content-Length has no body (RFC 9112 §6.3): `curl -X POST …:cancel` got a 400
// after waiting 5 s for a body that never came.
TEST(Hardening, ABodilessPostIsAnswered) {
  Server s = Server::start(fresh_dir("bodiless"));
  auto c = s.client();
  const json job = {{"simulation", {{"duration", 2.0}}}, {"optimizer", {{"population", 64}, {"iterations", 100000}}}};
  const std::string id = post(c, "/v1/jobs", job, 202)["id"];
  Socket sock(s.port, "POST /v1/jobs/" + id + ":cancel HTTP/1.1\r\nHost: x\r\n\r\n");
  const auto t0 = Clock::now();
  EXPECT_EQ(status_line(sock.read_some(3)), "HTTP/1.1 200 OK");
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 1.0);
  EXPECT_EQ(wait_finished(c, id)["status"], "cancelled");
}

// D7: a client that sends its request and shuts its write side (`nc -N`) is answered: 117 of 200
// got nothing, cpp-httplib taking the end of the input for a closed connection.
TEST(Hardening, AHalfClosedClientIsAnswered) {
  Server s = Server::start(fresh_dir("halfclosed"));
  int answered = 0;
  for (int i = 0; i < 200; ++i) {
    Socket sock(s.port, "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
    ::shutdown(sock.fd, SHUT_WR);
    if (status_line(sock.read_all(2)) == "HTTP/1.1 200 OK") ++answered;
  }
  EXPECT_EQ(answered, 200);
}

// Repeated query parameters are a 400 naming the parameter (the first used to win, the rest ignored);
// an empty status= is refused as an empty page_size= is; Accept is read as RFC 9110 says.
TEST(Hardening, QueryParametersOnceAndAcceptNegotiated) {
  Server s = Server::start(fresh_dir("repeats"));
  auto c = s.client();
  EXPECT_EQ(get(c, "/v1/jobs?page_size=5&page_size=abc", 400)["error"]["field"], "page_size");
  EXPECT_EQ(get(c, "/v1/jobs?status=succeeded&status=bogus", 400)["error"]["field"], "status");
  EXPECT_EQ(get(c, "/v1/jobs?page_token=1&page_token=2", 400)["error"]["field"], "page_token");
  EXPECT_EQ(get(c, "/v1/jobs?status=", 400)["error"]["field"], "status");
  EXPECT_EQ(get(c, "/v1/jobs?page_size=", 400)["error"]["field"], "page_size");
  const std::string message = get(c, "/v1/jobs/%FF", 404)["error"]["message"];
  EXPECT_EQ(message, "no job \\xff");
  const std::string id = post(c, "/v1/jobs", kSmall, 202)["id"];
  wait_finished(c, id);
  const std::pair<const char*, const char*> cases[] = {
      {"TEXT/CSV", "text/csv"}, {"text/csv;q=0, application/json", "application/json"},
      {"application/json;q=0.5, text/csv", "text/csv"}, {"text/*", "text/csv"}, {"*/*", "application/json"},
      {"", "application/json"}, {"text/csv;q=0.2, application/json;q=0.9", "application/json"}};
  for (const auto& [accept, type] : cases) {
    auto r = c.Get(("/v1/jobs/" + id + "/convergence").c_str(), {{"Accept", accept}});
    ASSERT_TRUE(r);
    EXPECT_EQ(r->get_header_value("Content-Type").rfind(type, 0), 0u) << "Accept: " << accept;
  }
  const std::string huge = post(c, "/v1/simulate", {{"simulation", {{"duration", 1e308}}}}, 400)["error"]["message"];
  EXPECT_EQ(huge.find("null"), std::string::npos) << huge;
}

// The route table (server/routes.cpp) is the one list: every route answers, POST /v1/ranks is a 405
// with Allow: GET (it was a 404 "no route": the list of methods had drifted from the handlers).
TEST(Hardening, EveryRouteOfTheTableAnswersAndOtherMethodsGet405) {
  Server s = Server::start(fresh_dir("table"));
  auto c = s.client();
  auto r = c.Post("/v1/ranks", "", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 405);
  EXPECT_EQ(r->get_header_value("Allow"), "GET");
  const json spec = get(c, "/openapi.json");
  std::set<std::string> documented;
  for (const auto& [path, methods] : spec["paths"].items())
    for (const auto& [method, op] : methods.items()) {
      std::string m = method;
      for (char& ch : m) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
      documented.insert(m + " " + path);
    }
  const std::string example_id = "0123456789abcdef";
  for (const auto& row : {"GET /healthz", "GET /metrics", "GET /openapi.json", "GET /v1/jobs", "POST /v1/jobs",
                          "GET /v1/jobs/{id}", "DELETE /v1/jobs/{id}", "POST /v1/jobs/{id}:cancel",
                          "GET /v1/jobs/{id}/convergence", "GET /v1/jobs/{id}/events", "POST /v1/simulate",
                          "POST /v1/workspace", "GET /v1/presets", "GET /v1/ranks", "GET /", "GET /assets/{file}"})
    EXPECT_TRUE(documented.count(row)) << row << " is served but not in openapi.json";
  // Each operation's security and refusals come from its row: open routes need no token, the others
  // answer 401 without one, and a route that reads a body answers 413 past --max-body.
  EXPECT_TRUE(spec["paths"]["/healthz"]["get"]["security"].empty());
  EXPECT_FALSE(spec["paths"]["/healthz"]["get"]["responses"].contains("401"));
  EXPECT_TRUE(spec["paths"]["/assets/{file}"]["get"]["security"].empty());
  EXPECT_FALSE(spec["paths"]["/v1/jobs"]["get"].contains("security"));
  EXPECT_TRUE(spec["paths"]["/v1/jobs"]["get"]["responses"].contains("401"));
  EXPECT_TRUE(spec["paths"]["/v1/jobs"]["post"]["responses"].contains("413"));
  EXPECT_FALSE(spec["paths"]["/v1/jobs"]["get"]["responses"].contains("413"));
  EXPECT_EQ(spec["paths"]["/v1/jobs/{id}"]["parameters"][0]["$ref"], "#/components/parameters/Id");
  EXPECT_EQ(spec["paths"]["/assets/{file}"]["parameters"][0]["name"], "file");
  for (const std::string& row : documented) {
    const std::string method = row.substr(0, row.find(' '));
    std::string path = row.substr(row.find(' ') + 1);
    if (const auto at = path.find("{id}"); at != std::string::npos) path.replace(at, 4, example_id);
    if (const auto at = path.find("{file}"); at != std::string::npos) path.replace(at, 6, "app.js");
    for (const char* other : {"GET", "POST", "DELETE", "PUT", "PATCH"}) {
      httplib::Request req;
      req.method = other;
      req.path = path;
      if (other != std::string("GET")) req.body = "{}", req.set_header("Content-Type", "application/json");
      auto res = c.send(req);
      ASSERT_TRUE(res) << other << " " << path;
      const bool served = documented.count(std::string(other) + " " + row.substr(row.find(' ') + 1)) > 0;
      if (served) {
        EXPECT_NE(res->status, 405) << other << " " << path;
        EXPECT_NE(res->status, 404 * (path.find(example_id) == std::string::npos)) << other << " " << path;
      } else {
        EXPECT_EQ(res->status, 405) << other << " " << path;
        EXPECT_FALSE(res->get_header_value("Allow").empty()) << other << " " << path;
      }
    }
  }
}

// Slow clients: a request's headers and body have --request-timeout in total (a byte every second
// used to hold a thread for ever), and past --max-connections the connection that has waited
// longest for a request is closed, so /healthz is answered at once whatever idle sockets hold.
TEST(Hardening, SlowAndIdleClientsCannotKeepOthersOut) {
  Server s = Server::start(fresh_dir("slow"), {"--request-timeout", "2", "--max-connections", "40", "--http-threads", "64"});
  {
    Socket slow(s.port, "GET /healthz HTTP/1.1\r\n");
    const auto t0 = Clock::now();
    bool closed = false;
    for (int i = 0; i < 8 && !closed; ++i) {  // a header line every half second, for ever
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      const bool sent = slow.send_all("X-Slow-" + std::to_string(i) + ": 1\r\n");
      closed = !sent || !slow.read_some(0.05).empty() || !slow.alive();  // answered (a 400) or closed
    }
    const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    EXPECT_TRUE(closed) << "a slow request was not cut at its deadline";
    EXPECT_LT(seconds, 3.2) << "the deadline is 2 s";
  }
  std::vector<Socket> idle;
  for (int i = 0; i < 100; ++i) idle.emplace_back(s.port, i % 2 ? "GET /healthz HTTP/1.1\r\n" : "");  // idle or half a request
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  double worst = 0;
  for (int i = 0; i < 20; ++i) worst = std::max(worst, healthz_seconds(s.port));
  EXPECT_LT(worst, 0.1) << "100 idle sockets against a cap of 40";
  auto c = s.client();
  auto m = c.Get("/metrics");
  ASSERT_TRUE(m);
  EXPECT_NE(m->body.find("cdpr_http_connections_evicted_total"), std::string::npos);
  EXPECT_EQ(m->body.find("cdpr_http_connections_evicted_total 0\n"), std::string::npos) << "none evicted";
}

// D1: the work caps count every algorithm's own cost. The probe's NSGA-II document (P = 10⁶) was
// accepted, passed 1.6 GB in 40 s and did not hear a cancel; within the caps a generation is short,
// so a cancel is heard within seconds.
TEST(Hardening, AnAlgorithmsOwnWorkIsCappedAndACancelIsHeard) {
  Server s = Server::start(fresh_dir("ownwork"));
  auto c = s.client();
  const json nsga2 = {{"simulation", {{"duration", 0.01}}},
                      {"optimizer", {{"algorithm", "nsga2"}, {"objectives", {"itae", "iae"}}, {"population", 1000000}, {"max_evaluations", 2000000}}}};
  EXPECT_EQ(post(c, "/v1/jobs", nsga2, 400)["error"]["field"], "optimizer.population");
  const json cmaes = {{"problem", {{"type", "function"}, {"name", "rastrigin"}, {"dim", 1000}}},
                      {"optimizer", {{"algorithm", "cmaes"}, {"population", 8}, {"max_evaluations", 400}}}};
  EXPECT_EQ(post(c, "/v1/jobs", cmaes, 400)["error"]["field"], "optimizer.population");
  json within = nsga2;
  within["optimizer"]["population"] = 1000;  // ≈ 0.1 s a generation
  within["optimizer"]["max_evaluations"] = 5000000;
  const auto [done, seconds] = cancel_running(c, post(c, "/v1/jobs", within, 202)["id"], 500);
  EXPECT_EQ(done["status"], "cancelled");
  EXPECT_LT(seconds, 2.0);
}

}  // namespace
