// The CLI's one JSON string escape: every --json and --report text goes through it, and JSON
// must be valid UTF-8 while file paths and link names are arbitrary bytes.
#include <catch2/catch.hpp>
#include <string>

#include "cli.hpp"

using safehull::cli::json_escape;

TEST_CASE("json_escape: quote, backslash and control characters are escaped", "[cli][json]") {
  CHECK(json_escape("plain/path_0.obj") == "plain/path_0.obj");
  CHECK(json_escape("a\"b\\c") == "a\\\"b\\\\c");
  CHECK(json_escape("\n\t\r") == "\\n\\t\\r");
  CHECK(json_escape(std::string("\x01\x1f", 2)) == "\\u0001\\u001f");
  CHECK(json_escape(std::string("a\0b", 3)) == "a\\u0000b");
  CHECK(json_escape("") == "");
}

TEST_CASE("json_escape: well-formed UTF-8 passes through unchanged", "[cli][json]") {
  // 2, 3 and 4 byte sequences, including the edges of each range.
  for (const char* s : {"\xc3\xbc", "\xc2\x80", "\xdf\xbf", "\xe2\x82\xac", "\xe0\xa0\x80",
                        "\xed\x9f\xbf", "\xef\xbf\xbf", "\xf0\x9f\x98\x80", "\xf0\x90\x80\x80",
                        "\xf4\x8f\xbf\xbf", "robot_\xc3\xa4rm/\xe2\x82\xac.obj"})
    CHECK(json_escape(s) == s);
}

TEST_CASE("json_escape: each byte outside well-formed UTF-8 becomes \\ufffd", "[cli][json]") {
  const std::string r = "\\ufffd";
  CHECK(json_escape("a\xff"
                    "b") == "a" + r + "b");
  CHECK(json_escape("\x80") == r);                          // a lone continuation byte
  CHECK(json_escape("\xc0\xaf") == r + r);                  // overlong '/'
  CHECK(json_escape("\xe0\x80\xaf") == r + r + r);          // overlong, 3 bytes
  CHECK(json_escape("\xed\xa0\x80") == r + r + r);          // a surrogate, U+D800
  CHECK(json_escape("\xf4\x90\x80\x80") == r + r + r + r);  // above U+10FFFF
  CHECK(json_escape("\xf5") == r);
  // A truncated sequence: one replacement per byte, and the ASCII after it kept.
  CHECK(json_escape("\xe2\x82"
                    "A") == r + r + "A");
  CHECK(json_escape("x\xe2\x82") == "x" + r + r);
  // Invalid bytes beside valid ones and escapes: only the invalid byte changes.
  CHECK(json_escape("\xc3\xbc\xfe\"") == "\xc3\xbc" + r + "\\\"");
}
