// The messages between rank 0 and the workers (distributed/wire.hpp): each decodes to what was
// encoded, field by field; a Result cut short past its head says so (the request fails, naming it)
// and one without its head throws; a length that runs past the end is refused, not read.
#include "distributed/wire.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

namespace cdpr::mpi::wire {
namespace {

TEST(Wire, EveryMessageDecodesToWhatWasEncoded) {
  const Hello h = decode_hello(encode(Hello{6, 4242, "node-7"}));
  EXPECT_EQ(h.threads, 6);
  EXPECT_EQ(h.pid, 4242);
  EXPECT_EQ(h.host, "node-7");
  const Publish p = decode_publish(encode(Publish{3, R"({"plant": {"preset": "cogiro"}})"}));
  EXPECT_EQ(p.problem, 3);
  EXPECT_EQ(p.description, R"({"plant": {"preset": "cogiro"}})");
  const Ready r = decode_ready(encode(Ready{3, "no such preset", {12, 1, 8, 1, 0.1, 100}}));
  EXPECT_EQ(r.problem, 3);
  EXPECT_EQ(r.error, "no such preset");
  EXPECT_EQ(r.fingerprint, (std::vector<double>{12, 1, 8, 1, 0.1, 100}));
  EXPECT_EQ(decode_retire(encode(Retire{9})).problem, 9);
  const std::vector<double> xs = {1.5, -2.25, 3e-300, 1e300};
  const Evaluate e = decode_evaluate(encode_evaluate(17, 3, 1, 4, 2, xs));
  EXPECT_EQ(e.request, 17);
  EXPECT_EQ(e.problem, 3);
  EXPECT_EQ(e.first_term, 1);
  EXPECT_EQ(e.last_term, 4);
  EXPECT_EQ(e.objectives, 2);
  EXPECT_EQ(e.xs, xs);
  EXPECT_TRUE(e.bounds.empty()) << "no bounds: none travel";
  const std::vector<double> bounds = {0.5, INFINITY};
  EXPECT_EQ(decode_evaluate(encode_evaluate(18, 3, 0, 1, 1, xs, bounds)).bounds, bounds);
  const std::vector<Failure> failures = {{0, 2, "diverged"}, {3, 1, ""}};
  const Result res = decode_result(encode_result(17, 0.125, 12, xs, failures));
  EXPECT_EQ(res.request, 17);
  EXPECT_EQ(res.seconds, 0.125);
  EXPECT_EQ(res.term_evaluations, 12);
  EXPECT_EQ(res.values, xs);
  ASSERT_EQ(res.failures.size(), 2u);
  EXPECT_EQ(res.failures[0].candidate, 0);
  EXPECT_EQ(res.failures[0].term, 2);
  EXPECT_EQ(res.failures[0].what, "diverged");
  EXPECT_EQ(res.failures[1].candidate, 3);
  EXPECT_EQ(res.failures[1].what, "");
  EXPECT_TRUE(res.malformed.empty());
}

TEST(Wire, ATruncatedMessageIsRefusedNotRead) {
  Bytes whole = encode_result(5, 1.0, 4, std::vector<double>{1, 2, 3, 4}, {});
  Bytes cut(whole.begin(), whole.end() - 9);  // into the values
  const Result r = decode_result(cut);
  EXPECT_EQ(r.request, 5) << "the head is read";
  EXPECT_NE(r.malformed.find("malformed message"), std::string::npos) << r.malformed;
  Bytes headless(whole.begin(), whole.begin() + 12);
  EXPECT_THROW(decode_result(headless), std::runtime_error);
  Bytes hello = encode(Hello{1, 2, "h"});
  hello[12] = 0x7f;  // the host's length, now past the end
  EXPECT_THROW(decode_hello(hello), std::runtime_error);
}

}  // namespace
}  // namespace cdpr::mpi::wire
