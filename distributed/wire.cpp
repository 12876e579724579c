#include "distributed/wire.hpp"

#include <cstring>
#include <stdexcept>

namespace cdpr::mpi::wire {
namespace {

class Writer {
 public:
  template <class T>
  Writer& put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T> && !std::is_pointer_v<T>);
    const auto* p = reinterpret_cast<const char*>(&v);
    bytes.insert(bytes.end(), p, p + sizeof(T));
    return *this;
  }
  Writer& put(const std::string& s) {
    put(static_cast<long long>(s.size()));
    bytes.insert(bytes.end(), s.begin(), s.end());
    return *this;
  }
  Writer& put(std::span<const double> v) {
    put(static_cast<long long>(v.size()));
    const auto* p = reinterpret_cast<const char*>(v.data());
    bytes.insert(bytes.end(), p, p + v.size_bytes());
    return *this;
  }
  Bytes bytes;
};

// Reads what Writer wrote; std::runtime_error("malformed message: …") past the end.
class Reader {
 public:
  explicit Reader(const Bytes& b) : p_(b.data()), end_(b.data() + b.size()) {}
  template <class T>
  T get() {
    T v;
    std::memcpy(&v, take(sizeof(T)), sizeof(T));
    return v;
  }
  std::string string() {
    const auto n = count();
    return {take(n), n};
  }
  std::vector<double> doubles() {
    std::vector<double> v(count());
    const char* from = take(v.size() * sizeof(double));
    if (!v.empty()) std::memcpy(v.data(), from, v.size() * sizeof(double));  // (an empty vector's data() may be null)
    return v;
  }

 private:
  std::size_t count() {
    const auto n = get<long long>();
    if (n < 0 || n > end_ - p_) throw std::runtime_error("malformed message: length");
    return static_cast<std::size_t>(n);
  }
  const char* take(std::size_t n) {
    if (static_cast<std::size_t>(end_ - p_) < n) throw std::runtime_error("malformed message: short");
    const char* at = p_;
    p_ += n;
    return at;
  }
  const char* p_;
  const char* end_;
};

}  // namespace

Bytes encode(const Hello& m) { return Writer().put(m.threads).put(m.pid).put(m.host).bytes; }
Hello decode_hello(const Bytes& bytes) {
  Reader in(bytes);
  Hello m;
  m.threads = in.get<int>();
  m.pid = in.get<long long>();
  m.host = in.string();
  return m;
}

Bytes encode(const Publish& m) { return Writer().put(m.problem).put(m.description).bytes; }
Publish decode_publish(const Bytes& bytes) {
  Reader in(bytes);
  Publish m;
  m.problem = in.get<long long>();
  m.description = in.string();
  return m;
}

Bytes encode(const Ready& m) {
  return Writer().put(m.problem).put(m.error).put(std::span<const double>(m.fingerprint)).bytes;
}
Ready decode_ready(const Bytes& bytes) {
  Reader in(bytes);
  Ready m;
  m.problem = in.get<long long>();
  m.error = in.string();
  m.fingerprint = in.doubles();
  return m;
}

Bytes encode(const Retire& m) { return Writer().put(m.problem).bytes; }
Retire decode_retire(const Bytes& bytes) {
  Reader in(bytes);
  return Retire{in.get<long long>()};
}

Bytes encode_evaluate(long long request, long long problem, int first_term, int last_term, int objectives,
                      std::span<const double> xs, std::span<const double> bounds) {
  return Writer().put(request).put(problem).put(first_term).put(last_term).put(objectives).put(xs).put(bounds).bytes;
}
Evaluate decode_evaluate(const Bytes& bytes) {
  Reader in(bytes);
  Evaluate m;
  m.request = in.get<long long>();
  m.problem = in.get<long long>();
  m.first_term = in.get<int>();
  m.last_term = in.get<int>();
  m.objectives = in.get<int>();
  m.xs = in.doubles();
  m.bounds = in.doubles();
  return m;
}

Bytes encode_result(long long request, double seconds, long long term_evaluations, std::span<const double> values,
                    std::span<const Failure> failures) {
  Writer out;
  out.put(request).put(seconds).put(term_evaluations).put(values).put(static_cast<int>(failures.size()));
  for (const Failure& f : failures) out.put(f.candidate).put(f.term).put(f.what);
  return std::move(out.bytes);
}
Result decode_result(const Bytes& bytes) {
  Reader in(bytes);
  Result m;
  m.request = in.get<long long>();
  m.seconds = in.get<double>();
  m.term_evaluations = in.get<long long>();
  try {  // past the head: what is wrong is the request's failure, not the message's loss
    m.values = in.doubles();
    const auto failures = in.get<int>();
    for (int k = 0; k < failures; ++k) {
      Failure f;
      f.candidate = in.get<int>();
      f.term = in.get<int>();
      f.what = in.string();
      m.failures.push_back(std::move(f));
    }
  } catch (const std::exception& e) {
    m.malformed = e.what();
  }
  return m;
}

}  // namespace cdpr::mpi::wire
