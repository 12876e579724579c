// The strict JSON reader's defences (issue 17): nesting depth, and messages that stay UTF-8 and
// short however hostile the value.
#include <gtest/gtest.h>

#include "job/job_document.hpp"
#include "job/json_reader.hpp"

namespace {

using nlohmann::json;

TEST(JsonReader, NestingIsCappedAtItsDepthWithThePathWhereItHappened) {
  EXPECT_NO_THROW(cdpr::parse_json_strict(std::string(64, '[') + std::string(64, ']')));
  try {
    cdpr::parse_json_strict("{\"plant\": {\"anchors\": " + std::string(63, '[') + std::string(63, ']') + "}}");
    FAIL() << "65 levels were accepted";
  } catch (const cdpr::JobError& e) {
    EXPECT_EQ(e.path().rfind("plant.anchors[0][0]", 0), 0u) << e.path();
    EXPECT_NE(std::string(e.what()).find("nested at most 64 deep"), std::string::npos);
  }
  EXPECT_THROW(cdpr::parse_json_strict(std::string(1'000'000, '[') + std::string(1'000'000, ']')), cdpr::JobError);
}

TEST(JsonReader, DescribeIsShortWhateverTheValue) {
  // A value built in code can be as deep as memory allows: describe() must not walk it to the end.
  json deep = json::array();
  for (int i = 0; i < 200'000; ++i) deep = json::array({std::move(deep)});
  const std::string d = cdpr::describe(deep);
  EXPECT_EQ(d, std::string(57, '[') + "...");
  EXPECT_EQ(cdpr::describe(json{1, 2}), "[1,2]");
  EXPECT_EQ(cdpr::describe(json{{"a", "b"}}), "{\"a\":\"b\"}");
  EXPECT_EQ(cdpr::describe(json("cable")), "\"cable\"");
  EXPECT_EQ(cdpr::describe(json(nullptr)), "null");
  EXPECT_EQ(cdpr::describe(json(std::string(1'000'000, 'x'))), "\"" + std::string(56, 'x') + "...");
  // Never cut inside a character: 20 three-byte characters after the quote.
  std::string euros;
  for (int i = 0; i < 30; ++i) euros += "\xe2\x82\xac";
  const std::string e = cdpr::describe(json(euros));
  EXPECT_EQ(e, "\"" + euros.substr(0, 54) + "...");
  EXPECT_NO_THROW((void)json(e).dump());
}

TEST(JsonReader, PrintableUtf8EscapesEveryIllFormedByteAndControlAndKeepsTheRest) {
  EXPECT_EQ(cdpr::printable_utf8("plain"), "plain");
  EXPECT_EQ(cdpr::printable_utf8("\xc3\xa9\xe2\x82\xac\xf0\x9f\x99\x82"), "\xc3\xa9\xe2\x82\xac\xf0\x9f\x99\x82");
  EXPECT_EQ(cdpr::printable_utf8("a\xff" "b"), "a\\xffb");
  // Found by fuzz_job_document (results/reliability.md's run): a key holding a newline ("sc\narios")
  // made the unknown-field message two lines.
  EXPECT_EQ(cdpr::printable_utf8("sc\narios\t\x7f"), "sc\\x0aarios\\x09\\x7f");
  try {
    cdpr::parse_job_text("{\"sc\\narios\": 1}");
    ADD_FAILURE() << "accepted";
  } catch (const cdpr::JobError& e) {
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
    EXPECT_EQ(e.path(), "sc\\x0aarios");
  }
  EXPECT_EQ(cdpr::printable_utf8("\xc3"), "\\xc3");                 // truncated sequence
  EXPECT_EQ(cdpr::printable_utf8("\xc0\xaf"), "\\xc0\\xaf");        // overlong
  EXPECT_EQ(cdpr::printable_utf8("\xed\xa0\x80"), "\\xed\\xa0\\x80");  // a surrogate
  EXPECT_EQ(cdpr::printable_utf8("\xf4\x90\x80\x80"), "\\xf4\\x90\\x80\\x80");  // above U+10FFFF
  const cdpr::JobError error("a\xff", "found \xe2\x82");
  EXPECT_EQ(error.path(), "a\\xff");
  EXPECT_EQ(std::string(error.what()), "a\\xff: found \\xe2\\x82");
}

}  // namespace
