// Crash consistency (issue 17): `kill -9` the service at 24 seeded-random moments while a client
// submits, runs, checkpoints, finishes and deletes jobs. After each restart every accepted job is
// listed exactly once (unless its deletion was confirmed), an Idempotency-Key still names its one
// job, and at the end DA jobs finish with exactly the uninterrupted result while the others say
// they restarted. A truncated or corrupted store is a clear start-up error naming the file.
#include <algorithm>
#include <cstdlib>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "job/optimize.hpp"

#include "server/server_process.hpp"  // last: httplib's <resolv.h> macros must not meet Eigen

namespace {

using namespace cdpr::test;

// The kinds of job a round submits: DA (resumes from its checkpoint), another algorithm and a
// compare job (both restart from scratch). Small, so that each finishes within about a second.
json job_document(int kind, int seed) {
  const json sim = {{"duration", 1.0}};
  switch (kind) {
    case 0: return {{"simulation", sim}, {"optimizer", {{"population", 12}, {"iterations", 60}, {"seed", seed}}}};
    case 1: return {{"simulation", sim}, {"optimizer", {{"algorithm", "random"}, {"population", 12}, {"iterations", 30}, {"seed", seed}}}};
    default:
      return {{"kind", "compare"}, {"algorithms", {"da", "random"}}, {"seeds", 2},
              {"problem", {{"type", "function"}, {"name", "rastrigin"}, {"dim", 3}}},
              {"optimizer", {{"population", 10}, {"iterations", 40}, {"seed", seed}}}};
  }
}

struct Accepted {
  json document;
  std::string key;  // Idempotency-Key it was submitted with
  bool deleted = false;
};

TEST(Crash, KillNineAtRandomMomentsLosesAndDuplicatesNoJob) {
  const fs::path dir = fresh_dir("crash");
  std::mt19937_64 rng(20261215);  // seeded: the same moments on every run
  std::map<std::string, Accepted> accepted;  // id → what the client was told was accepted
  int kills = 0, submitted = 0;
  // CDPR_CRASH_ROUNDS: more kills for results/reliability.md's long run (scripts/reliability.sh).
  const int rounds = std::getenv("CDPR_CRASH_ROUNDS") ? std::atoi(std::getenv("CDPR_CRASH_ROUNDS")) : 24;
  for (int round = 0; round < rounds; ++round) {
    Server s = Server::start(dir);
    ASSERT_GT(s.port, 0) << "round " << round << ": the service did not start after a kill -9";
    auto c = s.client();
    c.set_read_timeout(2, 0);
    // What the previous kill left: every accepted job listed once, keys still bound to their job.
    std::multiset<std::string> listed;
    for (std::string next = "/v1/jobs?page_size=1000"; !next.empty();) {
      const json page = get(c, next);
      for (const auto& j : page["jobs"]) listed.insert(j["id"].get<std::string>());
      next = page.value("next", "");
    }
    for (const auto& id : listed) EXPECT_EQ(listed.count(id), 1u) << "job " << id << " is listed twice";
    for (const auto& [id, a] : accepted) {
      if (!a.deleted) EXPECT_EQ(listed.count(id), 1u) << "round " << round << ": accepted job " << id << " was lost";
      else EXPECT_EQ(listed.count(id), 0u) << "round " << round << ": deleted job " << id << " came back";
    }
    // Work, then a kill at a random moment: during a submit, a run, a checkpoint, a finish or a delete.
    const auto kill_at = std::chrono::steady_clock::now() + std::chrono::milliseconds(rng() % 700);
    std::thread killer([&] {
      std::this_thread::sleep_until(kill_at);
      s.kill9();
    });
    while (std::chrono::steady_clock::now() < kill_at) {
      const int op = static_cast<int>(rng() % 4);
      if (op < 3) {  // submit one of the three kinds (a key per submission: retried after the kill)
        const json doc = job_document(op, static_cast<int>(rng() % 1000));
        std::string key = std::to_string(submitted++);
        key.insert(0, 1, 'k');  // (not "k" + …: GCC 12 warns falsely, -Wrestrict)
        auto r = c.Post("/v1/jobs", {{"Idempotency-Key", key}}, doc.dump(), "application/json");
        if (r && r->status == 202) accepted[json::parse(r->body)["id"]] = Accepted{doc, key};
      } else {  // delete a finished job
        for (auto& [id, a] : accepted) {
          if (a.deleted) continue;
          auto r = c.Delete(("/v1/jobs/" + id).c_str());
          if (r && r->status == 204) a.deleted = true;
          if (r && (r->status == 204 || r->status == 409)) break;
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(40 + rng() % 120));
    }
    killer.join();
    ++kills;
  }
  EXPECT_GE(kills, std::min(rounds, 20));
  ASSERT_GE(accepted.size(), static_cast<std::size_t>(rounds) * 3 / 4) << "too few jobs to say anything";
  // Last start: every surviving job finishes, and its key still names it.
  Server s = Server::start(dir);
  ASSERT_GT(s.port, 0);
  auto c = s.client();
  int resumed_da = 0, restarted = 0;
  for (const auto& [id, a] : accepted) {
    if (a.deleted) continue;
    auto again = c.Post("/v1/jobs", {{"Idempotency-Key", a.key}}, a.document.dump(), "application/json");
    ASSERT_TRUE(again);
    EXPECT_EQ(again->status, 200) << "the key of job " << id << " no longer names it";
    EXPECT_EQ(json::parse(again->body)["id"], id);
    const json done = wait_finished(c, id, 300);
    ASSERT_EQ(done["status"], "succeeded") << done.dump();
    const bool da = !a.document.contains("kind") && a.document["optimizer"].value("algorithm", "da") == "da";
    if (da) {
      EXPECT_EQ(timeless(done["result"]), timeless(cdpr::run_optimize(cdpr::parse_job_document(a.document)))) << id;
      ++resumed_da;
    } else if (done.contains("note")) {
      EXPECT_NE(done["note"].get<std::string>().find("restarted from scratch"), std::string::npos);
      ++restarted;
    }
  }
  EXPECT_GT(resumed_da, 0);
  std::printf("crash: %d kills, %zu jobs accepted, %d DA results checked bit for bit, %d restarts noted\n", kills,
              accepted.size(), resumed_da, restarted);
}

// Exit code and stderr of a `serve` that must refuse to start.
std::pair<int, std::string> refused_start(const fs::path& dir) {
  const fs::path err = dir.parent_path() / (dir.filename().string() + ".err");
  const std::string cmd = "timeout 20 " + std::string(CDPR_TUNE_BINARY) + " serve --listen 127.0.0.1:0 --data-dir " +
                          dir.string() + " > /dev/null 2> " + err.string();
  const int status = std::system(cmd.c_str());
  std::ifstream in(err);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, text};
}

TEST(Crash, ATruncatedOrCorruptedStoreIsAStartUpErrorNamingTheFile) {
  for (const char* damage : {"truncated", "corrupted", "empty"}) {
    const fs::path dir = fresh_dir(std::string("damaged-") + damage);
    {
      Server s = Server::start(dir);
      auto c = s.client();
      for (int i = 0; i < 30; ++i) post(c, "/v1/jobs", job_document(1, i), 202);
    }  // SIGTERM: WAL checkpointed into jobs.db
    const fs::path db = dir / "jobs.db";
    const auto size = fs::file_size(db);
    ASSERT_GT(size, 8192u);
    if (std::string(damage) == "truncated") fs::resize_file(db, size / 2);
    else if (std::string(damage) == "empty") fs::resize_file(db, 0);
    else {
      std::fstream f(db, std::ios::in | std::ios::out | std::ios::binary);
      f.seekp(static_cast<std::streamoff>(size / 2));
      f << std::string(4096, '\x5a');
    }
    const auto [code, err] = refused_start(dir);
    EXPECT_EQ(code, 1) << damage << ": " << err;
    EXPECT_NE(err.find(db.string()), std::string::npos) << damage << ": the message names the file: " << err;
    EXPECT_EQ(err.find('\n'), err.size() - 1) << "one line: " << err;
  }
}

}  // namespace
