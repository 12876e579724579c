#include "server/job_store.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <limits>
#include <span>

#include "job/json_reader.hpp"

namespace cdpr::server {

std::string now_utc() {
  const auto t = std::chrono::system_clock::now();
  const std::time_t s = std::chrono::system_clock::to_time_t(t);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&s, &tm);
  char b[96];
  std::snprintf(b, sizeof b, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday, tm.tm_hour,
                tm.tm_min, tm.tm_sec, static_cast<int>(ms));
  return b;
}

const char* to_string(JobStatus status) {
  switch (status) {
    case JobStatus::queued: return "queued";
    case JobStatus::running: return "running";
    case JobStatus::succeeded: return "succeeded";
    case JobStatus::failed: return "failed";
    case JobStatus::cancelled: return "cancelled";
  }
  return "queued";
}

std::optional<JobStatus> parse_status(std::string_view name) {
  for (JobStatus s : kJobStatuses)
    if (name == to_string(s)) return s;
  return std::nullopt;
}

std::string status_list() {
  std::string out;
  for (JobStatus s : kJobStatuses) out += (out.empty() ? "" : ", ") + std::string(to_string(s));
  return out;
}

bool finished(JobStatus status) {
  return status == JobStatus::succeeded || status == JobStatus::failed || status == JobStatus::cancelled;
}

using nlohmann::json;

namespace {

constexpr int kSchemaVersion = 1;

// A prepared statement that finalises itself; bind/step/column helpers.
class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &s_, nullptr) != SQLITE_OK) throw StoreError(std::string("SQL: ") + sqlite3_errmsg(db));
  }
  ~Statement() { sqlite3_finalize(s_); }
  Statement& bind(int i, const std::string& v) {
    sqlite3_bind_text(s_, i, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Statement& bind(int i, long long v) {
    sqlite3_bind_int64(s_, i, v);
    return *this;
  }
  Statement& bind(int i, double v) {
    sqlite3_bind_double(s_, i, v);
    return *this;
  }
  Statement& null(int i) {
    sqlite3_bind_null(s_, i);
    return *this;
  }
  bool step() {
    const int rc = sqlite3_step(s_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw StoreError(std::string("SQL: ") + sqlite3_errmsg(db_));
  }
  std::string text(int c) const {
    const auto* t = sqlite3_column_text(s_, c);
    return t ? reinterpret_cast<const char*>(t) : "";
  }
  long long integer(int c) const { return sqlite3_column_int64(s_, c); }
  double real(int c) const { return sqlite3_column_double(s_, c); }
  Statement& blob(int i, const void* data, std::size_t bytes) {
    sqlite3_bind_blob(s_, i, data, static_cast<int>(bytes), SQLITE_TRANSIENT);
    return *this;
  }
  std::span<const unsigned char> blob(int c) const {
    const auto* p = static_cast<const unsigned char*>(sqlite3_column_blob(s_, c));
    return {p, p ? static_cast<std::size_t>(sqlite3_column_bytes(s_, c)) : 0};
  }
  int type(int c) const { return sqlite3_column_type(s_, c); }
  void reset() {
    sqlite3_reset(s_);
    sqlite3_clear_bindings(s_);
  }
  bool is_null(int c) const { return sqlite3_column_type(s_, c) == SQLITE_NULL; }

 private:
  sqlite3* db_;
  sqlite3_stmt* s_ = nullptr;
};

constexpr const char* kColumns =
    "seq, id, kind, status, created_at, started_at, finished_at, note, error, request, progress, result";

// Every field of a stored row goes through a checked decoder: a row that a disk error, a hand edit
// or another build left unreadable becomes a failed job whose error names the field, never an
// exception that stops the service's start, a listing or a worker (issue 29, D4). Text is made
// printable UTF-8 (a byte 0xFF in an error would make every answer that carries it throw).
class RowDecoder {
 public:
  explicit RowDecoder(const Statement& st) : st_(st) {}
  std::string text(int column) const { return printable_utf8(st_.text(column)); }
  /// The JSON in `column` (null if SQL NULL or empty); an unreadable one is null and noted.
  json document(int column, const char* field, json::value_t expected) {
    const std::string raw = st_.text(column);
    if (raw.empty()) return nullptr;
    try {
      json j = parse_json_strict(raw);
      if (j.type() == expected || j.is_null()) return j;
      note(field, std::string("is JSON but not ") + (expected == json::value_t::object ? "an object" : "the expected type"));
    } catch (const std::exception& e) {
      note(field, "is not JSON (" + std::string(e.what()) + ")");
    }
    return nullptr;
  }
  void note(const std::string& field, const std::string& what) {
    problems_ += (problems_.empty() ? "" : "; ") + field + " " + what;
  }
  const std::string& problems() const { return problems_; }

 private:
  const Statement& st_;
  std::string problems_;
};

JobRecord read(const Statement& st) {
  RowDecoder row(st);
  JobRecord r;
  r.seq = st.integer(0);
  r.id = row.text(1), r.kind = row.text(2), r.created_at = row.text(4);
  r.started_at = row.text(5), r.finished_at = row.text(6), r.note = row.text(7), r.error = row.text(8);
  if (const auto status = parse_status(st.text(3))) r.status = *status;
  else row.note("status", "is \"" + printable_utf8(st.text(3).substr(0, 40)) + "\", not one of " + status_list());
  if (r.kind != "optimize" && r.kind != "compare" && r.kind != "benchmark")
    row.note("kind", "is \"" + r.kind.substr(0, 40) + "\", not optimize, compare or benchmark");
  r.request = row.document(9, "request", json::value_t::object);
  if (r.request.is_null()) row.note("request", "is missing");
  r.progress = row.document(10, "progress", json::value_t::object);
  r.result = row.document(11, "result", json::value_t::object);
  if (!row.problems().empty()) {
    r.corrupt = "the stored job is unreadable: " + row.problems();
    r.status = JobStatus::failed;
    if (r.error.find(r.corrupt) == std::string::npos) r.error = r.error.empty() ? r.corrupt : r.error + "; " + r.corrupt;
  }
  return r;
}

}  // namespace

JobStore::JobStore(const std::string& data_dir) {
  std::error_code ec;
  std::filesystem::create_directories(data_dir, ec);
  path_ = (std::filesystem::path(data_dir) / "jobs.db").string();
  // A store this service made is never empty (the WAL switch writes its header at once): an empty
  // file is a truncated store, and opening it would start an empty one over the jobs it lost.
  if (std::filesystem::is_regular_file(path_, ec) && std::filesystem::file_size(path_, ec) == 0 && !ec)
    throw StoreError("the job store " + path_ + " is an empty file (0 bytes), so it was truncated: restore it from a "
                     "backup, or remove it to start an empty store");
  if (sqlite3_open_v2(path_.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX, nullptr) !=
      SQLITE_OK)
    throw StoreError("cannot open the job store " + path_ + ": " + (db_ ? sqlite3_errmsg(db_) : "out of memory"));
  sqlite3_busy_timeout(db_, 5000);
  try {
    {
      Statement check(db_, "PRAGMA quick_check");
      if (!check.step() || check.text(0) != "ok") {
        std::string report = check.text(0);  // SQLite's report is several lines: keep the message one
        for (char& ch : report)
          if (ch == '\n') ch = ';';
        throw StoreError("integrity check failed: " + report);
      }
    }
    exec("PRAGMA journal_mode=WAL");
    exec("PRAGMA synchronous=NORMAL");  // WAL + NORMAL: durable across a crash of the process
    exec("CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT NOT NULL)");
    {
      Statement v(db_, "SELECT value FROM meta WHERE key = 'schema'");
      if (v.step()) {
        if (v.text(0) != std::to_string(kSchemaVersion))
          throw StoreError("schema version " + v.text(0) + ", this build reads version " + std::to_string(kSchemaVersion));
      } else {
        Statement t(db_, "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name <> 'meta'");
        if (t.step() && t.integer(0) > 0) throw StoreError("not a cdpr-tune job store (tables without a schema version)");
      }
    }
    exec("CREATE TABLE IF NOT EXISTS jobs(seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT UNIQUE NOT NULL, "
         "kind TEXT NOT NULL, status TEXT NOT NULL, created_at TEXT NOT NULL, started_at TEXT, finished_at TEXT, "
         "note TEXT, error TEXT, request TEXT NOT NULL, idempotency_key TEXT UNIQUE, request_hash TEXT, "
         "progress TEXT, checkpoint TEXT, result TEXT)");
    exec("CREATE TABLE IF NOT EXISTS convergence(job_id TEXT NOT NULL, iteration INTEGER NOT NULL, "
         "evaluations INTEGER NOT NULL, best_cost REAL NOT NULL, elapsed_s REAL NOT NULL, PRIMARY KEY(job_id, iteration))");
    // Every candidate of an optimize job (issue 28); x: the parameters as IEEE doubles in the
    // machine's byte order. A store of an earlier build gains the table empty (same schema version).
    exec("CREATE TABLE IF NOT EXISTS candidates(job_id TEXT NOT NULL, evaluation INTEGER NOT NULL, "
         "iteration INTEGER NOT NULL, cost REAL, x BLOB NOT NULL, PRIMARY KEY(job_id, evaluation)) WITHOUT ROWID");
    exec("CREATE INDEX IF NOT EXISTS jobs_status ON jobs(status, seq)");
    exec(("INSERT OR IGNORE INTO meta(key, value) VALUES('schema', '" + std::to_string(kSchemaVersion) + "')").c_str());
    fail_unreadable_rows();
  } catch (const StoreError& e) {
    const std::string message = e.what();
    sqlite3_close(db_);
    db_ = nullptr;
    throw StoreError("the job store " + path_ + " is unusable: " + message);
  }
}

// Rows that do not decode are stored as failed with read()'s error, once, at the start: listings,
// the status filter and the metrics' counts then agree with what GET /v1/jobs/{id} shows. (One pass
// over the table: the JSON of every job is parsed once, ≈ 1 s for 100 MB of results.)
void JobStore::fail_unreadable_rows() {
  std::vector<std::pair<long long, std::string>> bad;
  {
    Statement st(db_, (std::string("SELECT ") + kColumns + " FROM jobs").c_str());
    while (st.step())
      if (JobRecord r = read(st); !r.corrupt.empty()) bad.emplace_back(r.seq, r.error);
  }
  for (const auto& [seq, error] : bad) {
    Statement u(db_, "UPDATE jobs SET status = 'failed', error = ?, checkpoint = NULL, "
                     "finished_at = coalesce(finished_at, ?) WHERE seq = ?");
    u.bind(1, error).bind(2, now_utc()).bind(3, seq);
    u.step();
  }
}

JobStore::~JobStore() {
  if (db_) sqlite3_close(db_);
}

void JobStore::exec(const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string message = err ? err : sqlite3_errmsg(db_);
    sqlite3_free(err);
    throw StoreError(message);
  }
}

std::optional<JobRecord> JobStore::find_by_idempotency_key(const std::string& key, std::string* hash) {
  std::lock_guard lock(mutex_);
  Statement st(db_, (std::string("SELECT ") + kColumns + ", request_hash FROM jobs WHERE idempotency_key = ?").c_str());
  st.bind(1, key);
  if (!st.step()) return std::nullopt;
  if (hash) *hash = st.text(12);
  return read(st);
}

JobRecord JobStore::insert(const std::string& id, const std::string& kind, const json& request, const std::string& key,
                           const std::string& hash, const std::string& now) {
  {
    std::lock_guard lock(mutex_);
    Statement st(db_, "INSERT INTO jobs(id, kind, status, created_at, request, idempotency_key, request_hash) "
                      "VALUES(?, ?, 'queued', ?, ?, ?, ?)");
    st.bind(1, id).bind(2, kind).bind(3, now).bind(4, request.dump());
    if (key.empty()) st.null(5); else st.bind(5, key);
    st.bind(6, hash);
    st.step();
  }
  return *get(id);
}

std::optional<JobRecord> JobStore::get(const std::string& id) {
  std::lock_guard lock(mutex_);
  Statement st(db_, (std::string("SELECT ") + kColumns + " FROM jobs WHERE id = ?").c_str());
  st.bind(1, id);
  if (!st.step()) return std::nullopt;
  return read(st);
}

std::vector<JobRecord> JobStore::list(std::optional<JobStatus> filter, long long before, int limit) {
  const std::string status = filter ? to_string(*filter) : "";
  std::lock_guard lock(mutex_);
  Statement st(db_, (std::string("SELECT ") + kColumns +
                     " FROM jobs WHERE (? = '' OR status = ? OR (? = 'failed' AND status NOT IN "
                     "('queued', 'running', 'succeeded', 'failed', 'cancelled'))) AND (? = 0 OR seq < ?) "
                     "ORDER BY seq DESC LIMIT ?")
                        .c_str());
  // (a row whose status is unreadable is listed as failed, as read() shows it)
  st.bind(1, status).bind(2, status).bind(3, status).bind(4, before).bind(5, before).bind(6, static_cast<long long>(limit));
  std::vector<JobRecord> out;
  while (st.step()) out.push_back(read(st));
  return out;
}

void JobStore::mark_running(const std::string& id, const std::string& now, const json& progress) {
  std::lock_guard lock(mutex_);
  Statement st(db_, "UPDATE jobs SET status = 'running', started_at = coalesce(started_at, ?), progress = ? WHERE id = ?");
  st.bind(1, now).bind(2, progress.dump()).bind(3, id);
  st.step();
}

void JobStore::save_iteration(const std::string& id, const opt::ConvergencePoint& p, const json& progress,
                              const json& checkpoint, const std::vector<StoredCandidate>& candidates) {
  const std::string progress_text = progress.dump();  // serialise outside the lock: readers wait less
  const std::string checkpoint_text = checkpoint.is_null() ? std::string() : checkpoint.dump();
  std::lock_guard lock(mutex_);
  exec("BEGIN IMMEDIATE");
  try {
    Statement c(db_, "INSERT OR REPLACE INTO convergence(job_id, iteration, evaluations, best_cost, elapsed_s) "
                     "VALUES(?, ?, ?, ?, ?)");
    c.bind(1, id).bind(2, static_cast<long long>(p.iteration)).bind(3, p.evaluations).bind(4, p.best_cost).bind(5, p.elapsed_s);
    c.step();
    Statement u(db_, checkpoint.is_null() ? "UPDATE jobs SET progress = ? WHERE id = ?"
                                          : "UPDATE jobs SET progress = ?, checkpoint = ? WHERE id = ?");
    u.bind(1, progress_text);
    if (checkpoint.is_null()) u.bind(2, id);
    else u.bind(2, checkpoint_text).bind(3, id);
    u.step();
    insert_candidates(id, candidates);
    exec("COMMIT");
  } catch (...) {
    exec("ROLLBACK");
    throw;
  }
}

// (the caller holds the lock, inside a transaction) Replacing: a candidate evaluated again after a
// resume is the same candidate, bit for bit.
void JobStore::insert_candidates(const std::string& id, const std::vector<StoredCandidate>& candidates) {
  if (candidates.empty()) return;
  Statement c(db_, "INSERT OR REPLACE INTO candidates(job_id, evaluation, iteration, cost, x) VALUES(?, ?, ?, ?, ?)");
  for (const StoredCandidate& k : candidates) {
    c.reset();
    c.bind(1, id).bind(2, k.evaluation).bind(3, static_cast<long long>(k.iteration));
    if (std::isfinite(k.cost)) c.bind(4, k.cost); else c.null(4);  // (SQLite keeps ±inf; JSON cannot: null either way)
    c.blob(5, k.x.data(), k.x.size() * sizeof(double));
    c.step();
  }
}

void JobStore::save_candidates(const std::string& id, const std::vector<StoredCandidate>& candidates) {
  std::lock_guard lock(mutex_);
  exec("BEGIN IMMEDIATE");
  try {
    insert_candidates(id, candidates);
    exec("COMMIT");
  } catch (...) {
    exec("ROLLBACK");
    throw;
  }
}

std::vector<StoredCandidate> JobStore::candidates(const std::string& id, long long after, int limit) {
  std::lock_guard lock(mutex_);
  Statement st(db_, "SELECT evaluation, iteration, cost, x FROM candidates WHERE job_id = ? AND evaluation > ? "
                    "ORDER BY evaluation LIMIT ?");
  st.bind(1, id).bind(2, after).bind(3, static_cast<long long>(limit));
  std::vector<StoredCandidate> out;
  while (st.step()) {
    // A row whose cost is not a number or NULL (±inf), or whose x is not a whole number of doubles,
    // is shown as corrupt, never guessed at. (Types first: reading a value may convert it.)
    const int cost_type = st.type(2), x_type = st.type(3);
    StoredCandidate k{st.integer(0), static_cast<int>(st.integer(1)), std::numeric_limits<double>::infinity(), {}, false};
    if (cost_type == SQLITE_FLOAT || cost_type == SQLITE_INTEGER) k.cost = st.real(2);
    else if (cost_type != SQLITE_NULL) k.corrupt = true;
    const auto bytes = x_type == SQLITE_BLOB ? st.blob(3) : std::span<const unsigned char>{};
    if (k.corrupt || bytes.empty() || bytes.size() % sizeof(double) != 0) {
      k.corrupt = true;
    } else {
      k.x.resize(bytes.size() / sizeof(double));
      std::memcpy(k.x.data(), bytes.data(), bytes.size());
    }
    out.push_back(std::move(k));
  }
  return out;
}

long long JobStore::candidate_count(const std::string& id) {
  std::lock_guard lock(mutex_);
  Statement st(db_, "SELECT count(*) FROM candidates WHERE job_id = ?");
  st.bind(1, id);
  return st.step() ? st.integer(0) : 0;
}

void JobStore::forget_candidates_after(const std::string& id, long long evaluations) {
  std::lock_guard lock(mutex_);
  Statement d(db_, "DELETE FROM candidates WHERE job_id = ? AND evaluation > ?");
  d.bind(1, id).bind(2, evaluations);
  d.step();
}

void JobStore::save_progress(const std::string& id, const json& progress) {
  std::lock_guard lock(mutex_);
  Statement st(db_, "UPDATE jobs SET progress = ? WHERE id = ?");
  st.bind(1, progress.dump()).bind(2, id);
  st.step();
}

void JobStore::finish(const std::string& id, JobStatus status, const json& result, const std::string& error,
                      const std::string& now) {
  if (!cdpr::server::finished(status)) throw std::logic_error("JobStore::finish with an unfinished status");
  std::lock_guard lock(mutex_);
  Statement st(db_, "UPDATE jobs SET status = ?, result = ?, error = ?, finished_at = ?, checkpoint = NULL WHERE id = ?");
  st.bind(1, std::string(to_string(status)));
  if (result.is_null()) st.null(2); else st.bind(2, result.dump());
  if (error.empty()) st.null(3); else st.bind(3, printable_utf8(error));  // (an exception's text may hold any byte)
  st.bind(4, now).bind(5, id);
  st.step();
}

void JobStore::restart(const std::string& id, const std::string& note) {
  std::lock_guard lock(mutex_);
  exec("BEGIN IMMEDIATE");
  try {
    Statement d(db_, "DELETE FROM convergence WHERE job_id = ?");
    d.bind(1, id);
    d.step();
    Statement k(db_, "DELETE FROM candidates WHERE job_id = ?");
    k.bind(1, id);
    k.step();
    Statement u(db_, "UPDATE jobs SET status = 'queued', checkpoint = NULL, progress = NULL, note = ? WHERE id = ?");
    u.bind(1, note).bind(2, id);
    u.step();
    exec("COMMIT");
  } catch (...) {
    exec("ROLLBACK");
    throw;
  }
}

void JobStore::requeue(const std::string& id) {
  std::lock_guard lock(mutex_);
  Statement u(db_, "UPDATE jobs SET status = 'queued' WHERE id = ?");
  u.bind(1, id);
  u.step();
}

bool JobStore::remove(const std::string& id) {
  std::lock_guard lock(mutex_);
  exec("BEGIN IMMEDIATE");
  Statement j(db_, "DELETE FROM jobs WHERE id = ? AND status IN ('succeeded', 'failed', 'cancelled')");
  j.bind(1, id);
  j.step();
  const bool removed = sqlite3_changes(db_) > 0;
  if (removed)
    for (const char* sql : {"DELETE FROM convergence WHERE job_id = ?", "DELETE FROM candidates WHERE job_id = ?"}) {
      Statement d(db_, sql);
      d.bind(1, id);
      d.step();
    }
  exec(removed ? "COMMIT" : "ROLLBACK");
  return removed;
}

std::vector<opt::ConvergencePoint> JobStore::convergence(const std::string& id, int after) {
  std::lock_guard lock(mutex_);
  Statement st(db_, "SELECT iteration, evaluations, best_cost, elapsed_s FROM convergence WHERE job_id = ? AND iteration > ? "
                    "ORDER BY iteration");
  st.bind(1, id).bind(2, static_cast<long long>(after));
  std::vector<opt::ConvergencePoint> out;
  while (st.step()) out.push_back({static_cast<int>(st.integer(0)), st.integer(1), st.real(2), st.real(3)});
  return out;
}

std::optional<json> JobStore::checkpoint(const std::string& id) {
  std::lock_guard lock(mutex_);
  Statement st(db_, "SELECT checkpoint FROM jobs WHERE id = ?");
  st.bind(1, id);
  if (!st.step() || st.is_null(0)) return std::nullopt;
  try {
    return parse_json_strict(st.text(0));
  } catch (const std::exception& e) {  // the job fails with this; the service goes on
    throw StoreError("the stored checkpoint of job " + printable_utf8(id) + " is unreadable (not JSON: " + e.what() + ")");
  }
}

std::vector<JobRecord> JobStore::unfinished() {
  std::lock_guard lock(mutex_);
  Statement st(db_, (std::string("SELECT ") + kColumns + " FROM jobs WHERE status IN ('queued', 'running') ORDER BY seq").c_str());
  std::vector<JobRecord> out;
  while (st.step()) out.push_back(read(st));
  return out;
}

std::map<JobStatus, long long> JobStore::count_by_status() {
  std::lock_guard lock(mutex_);
  std::map<JobStatus, long long> out;
  for (JobStatus s : kJobStatuses) out[s] = 0;
  Statement st(db_, "SELECT status, count(*) FROM jobs GROUP BY status");
  while (st.step()) out[parse_status(st.text(0)).value_or(JobStatus::failed)] += st.integer(1);  // unreadable: failed (read())
  return out;
}

}  // namespace cdpr::server
