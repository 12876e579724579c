#pragma once
// A real `cdpr-tune serve` process on an ephemeral loopback port and a real HTTP client, shared by
// the service tests.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include <httplib.h>  // last: its <resolv.h> macros must not meet Eigen

namespace cdpr::test {

using nlohmann::json;
namespace fs = std::filesystem;

struct Server {
  pid_t pid = -1;
  int port = 0;
  fs::path dir;

  static Server start(const fs::path& dir, const std::vector<std::string>& extra = {}) {
    std::signal(SIGPIPE, SIG_IGN);  // a request the server cut short is the test's to judge, not a signal
    int out[2];
    if (pipe(out) != 0) throw std::runtime_error("pipe");
    Server s;
    s.dir = dir;
    s.pid = fork();
    if (s.pid == 0) {
      dup2(out[1], STDOUT_FILENO);
      close(out[0]);
      std::vector<std::string> args = {CDPR_TUNE_BINARY, "serve", "--listen", "127.0.0.1:0", "--data-dir", dir.string()};
      args.insert(args.end(), extra.begin(), extra.end());
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      _exit(127);
    }
    close(out[1]);
    FILE* f = fdopen(out[0], "r");
    char line[512] = {0};
    if (!fgets(line, sizeof line, f)) {
      fclose(f);
      int status = 0;
      waitpid(s.pid, &status, 0);
      s.pid = -WEXITSTATUS(status);  // negative: exited at start-up with this code
      return s;
    }
    fclose(f);
    const std::string l = line;
    s.port = std::stoi(l.substr(l.rfind(':') + 1));
    return s;
  }
  /// A server whose every non-open route needs "Authorization: Bearer s3cret" (--token-file).
  static Server with_token(const fs::path& dir, std::vector<std::string> extra = {}) {
    fs::create_directories(dir);
    std::ofstream(dir / "token") << "s3cret\n";
    extra.insert(extra.begin(), {"--token-file", (dir / "token").string()});
    return start(dir / "data", extra);
  }
  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port);
    c.set_read_timeout(30, 0);
    return c;
  }
  void kill9() {
    if (pid > 0) {
      ::kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
      pid = -1;
    }
  }
  /// SIGTERM and wait: the exit status (waitpid's), or -1 when not running.
  int terminate() {
    if (pid <= 0) return -1;
    ::kill(pid, SIGTERM);
    int status = 0;
    waitpid(pid, &status, 0);
    pid = -1;
    return status;
  }
  ~Server() { terminate(); }
};

// A raw TCP connection to the server: idle (sends nothing) or with one request written.
struct Socket {
  int fd = -1;
  explicit Socket(int port, const std::string& request = "") {
    fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(fd);
      fd = -1;
    }
    if (fd >= 0 && !request.empty()) (void)!::write(fd, request.data(), request.size());
  }
  // The first bytes the server sent (waits up to `seconds`).
  std::string read_some(double seconds) const {
    timeval tv{static_cast<time_t>(seconds), static_cast<suseconds_t>((seconds - static_cast<long>(seconds)) * 1e6)};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    char b[512];
    const ssize_t n = ::recv(fd, b, sizeof b, 0);
    return n > 0 ? std::string(b, static_cast<std::size_t>(n)) : std::string();
  }
  bool send_all(const std::string& bytes) const {
    for (std::size_t at = 0; at < bytes.size();) {
      const ssize_t n = ::send(fd, bytes.data() + at, bytes.size() - at, MSG_NOSIGNAL);
      if (n <= 0) return false;
      at += static_cast<std::size_t>(n);
    }
    return true;
  }
  // Everything the server sends until it closes or `seconds` pass.
  std::string read_all(double seconds) const {
    std::string out;
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < until) {
      const std::string part = read_some(0.2);
      if (part.empty() && !alive()) break;  // closed by the server
      out += part;
    }
    return out;
  }
  // Whether the server has not closed its side (a non-blocking peek).
  bool alive() const {
    char c;
    const ssize_t n = ::recv(fd, &c, 1, MSG_PEEK | MSG_DONTWAIT);
    return n > 0 || (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK));
  }
  Socket(Socket&& o) noexcept : fd(o.fd) { o.fd = -1; }
  ~Socket() {
    if (fd >= 0) ::close(fd);
  }
};

// Seconds a fresh connection takes to get /healthz answered.
inline double healthz_seconds(int port) {
  httplib::Client c("127.0.0.1", port);
  c.set_read_timeout(20, 0);
  const auto t0 = std::chrono::steady_clock::now();
  auto r = c.Get("/healthz");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_TRUE(r && r->status == 200);
  return s;
}

inline fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("cdpr-serve-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

inline json post(httplib::Client& c, const std::string& path, const json& body, int expect, httplib::Headers h = {}) {
  auto r = c.Post(path.c_str(), h, body.dump(), "application/json");
  EXPECT_TRUE(r) << path;
  if (!r) return json();
  EXPECT_EQ(r->status, expect) << r->body;
  return r->body.empty() ? json() : json::parse(r->body);
}

inline json get(httplib::Client& c, const std::string& path, int expect = 200) {
  auto r = c.Get(path.c_str());
  EXPECT_TRUE(r) << path;
  if (!r) return json();
  EXPECT_EQ(r->status, expect) << r->body;
  return json::parse(r->body);
}

inline json wait_finished(httplib::Client& c, const std::string& id, double seconds = 120) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < until) {
    const json j = get(c, "/v1/jobs/" + id);
    const std::string s = j.value("status", "");
    if (s == "succeeded" || s == "failed" || s == "cancelled") return j;
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
  }
  ADD_FAILURE() << "job " << id << " did not finish";
  return json();
}

// Polls until the job has done at least `n` iterations (or 10 s pass); returns the iteration reached.
inline int wait_iteration(httplib::Client& c, const std::string& id, int n) {
  int iteration = 0;
  for (int i = 0; i < 2000 && iteration < n; ++i) {
    const json j = get(c, "/v1/jobs/" + id);
    if (j["progress"].is_object()) iteration = j["progress"]["iteration"];
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return iteration;
}

// Waits until job `id` runs, lets it run `settle_ms` more, cancels it (200) and waits for it to end:
// the finished job and the seconds from the cancel to its end.
inline std::pair<json, double> cancel_running(httplib::Client& c, const std::string& id, int settle_ms) {
  for (int i = 0; i < 500 && get(c, "/v1/jobs/" + id)["status"] != "running"; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::this_thread::sleep_for(std::chrono::milliseconds(settle_ms));
  const auto t0 = std::chrono::steady_clock::now();
  post(c, "/v1/jobs/" + id + ":cancel", json::object(), 200);
  json done = wait_finished(c, id, 10);
  return {done, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()};
}

// The parts of a result that must not depend on timing.
inline json timeless(json r) {
  r.erase("wall_s");
  r.erase("per_thread");
  r.erase("per_rank");
  r.erase("threads");
  r.erase("lanes");  // how the broker happened to share chunks: timing, like wall_s
  r.erase("message");
  for (auto& p : r["convergence"]) p.erase("elapsed_s");
  return r;
}

inline const json kSmall = {{"simulation", {{"duration", 1.0}}}, {"optimizer", {{"population", 8}, {"iterations", 6}}}};

}  // namespace cdpr::test
