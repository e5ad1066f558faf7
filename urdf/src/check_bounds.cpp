// Reading per-link distance bounds from a conversion's JSON report (safehull urdf --report).
// A small strict JSON reader: the report is ours, but the file is still untrusted input.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

#include "check_detail.hpp"
#include "safehull/error.hpp"

namespace safehull::check_detail {

namespace {

class Reader {
 public:
  Reader(const std::string& text, const std::string& file) : s_(text), file_(file) {}

  // Parses one value; objects with a link name and a bound are recorded on the way.
  void value(int depth) {
    if (depth > 64) fail("nested too deeply");
    skip();
    if (pos_ >= s_.size()) fail("unexpected end");
    char c = s_[pos_];
    if (c == '{') {
      object(depth);
    } else if (c == '[') {
      ++pos_;
      skip();
      if (peek(']')) return;
      for (;;) {
        value(depth + 1);
        skip();
        if (peek(']')) return;
        expect(',');
      }
    } else if (c == '"') {
      string();
    } else if (c == '-' || (c >= '0' && c <= '9')) {
      number();
    } else if (!word("true") && !word("false") && !word("null")) {
      fail("unexpected character");
    }
  }

  void finish() {
    skip();
    if (pos_ != s_.size()) fail("trailing characters");
  }

  std::map<std::string, double> bounds;
  std::vector<std::string> order;

 private:
  void object(int depth) {
    ++pos_;
    std::string link;
    bool has_bound = false;
    double bound = 0;
    skip();
    if (!peek('}')) {
      for (;;) {
        skip();
        std::string key = string();
        skip();
        expect(':');
        skip();
        bool is_string = pos_ < s_.size() && s_[pos_] == '"';
        bool is_number =
            pos_ < s_.size() && (s_[pos_] == '-' || (s_[pos_] >= '0' && s_[pos_] <= '9'));
        if (is_string && (key == "link" || (key == "name" && link.empty()))) {
          link = string();
        } else if (is_number && key.find("bound") != std::string::npos) {
          double v = number();
          bound = has_bound ? std::max(bound, v) : v;
          has_bound = true;
        } else {
          value(depth + 1);
        }
        skip();
        if (peek('}')) break;
        expect(',');
      }
    }
    if (!link.empty() && has_bound) {
      auto it = bounds.find(link);
      if (it == bounds.end()) {
        bounds[link] = bound;
        order.push_back(link);
      } else {
        it->second = std::max(it->second, bound);
      }
    }
  }

  std::string string() {
    expect('"');
    std::string out;
    while (pos_ < s_.size() && s_[pos_] != '"') {
      char c = s_[pos_++];
      if (c == '\\') {
        if (pos_ >= s_.size()) break;
        char e = s_[pos_++];
        if (e == 'u') {
          if (pos_ + 4 > s_.size()) fail("bad escape");
          unsigned code = unsigned(std::strtoul(s_.substr(pos_, 4).c_str(), nullptr, 16));
          pos_ += 4;
          // Link names are compared as bytes; non-ASCII escapes keep a placeholder.
          out += code < 0x80 ? char(code) : '?';
        } else {
          const char* from = "\"\\/bfnrt";
          const char* to = "\"\\/\b\f\n\r\t";
          const char* at = std::strchr(from, e);
          if (!at || !*at) fail("bad escape");
          out += to[at - from];
        }
      } else {
        out += c;
      }
    }
    expect('"');
    return out;
  }

  double number() {
    const char* begin = s_.c_str() + pos_;
    char* end = nullptr;
    double v = std::strtod(begin, &end);
    if (end == begin || !std::isfinite(v)) fail("bad number");
    pos_ += std::size_t(end - begin);
    return v;
  }

  bool word(const char* w) {
    std::size_t n = std::strlen(w);
    if (s_.compare(pos_, n, w) != 0) return false;
    pos_ += n;
    return true;
  }
  bool peek(char c) {
    if (pos_ < s_.size() && s_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  void expect(char c) {
    if (!peek(c)) fail(std::string("expected '") + c + "'");
  }
  void skip() {
    while (pos_ < s_.size() && std::isspace((unsigned char)s_[pos_])) ++pos_;
  }
  [[noreturn]] void fail(const std::string& what) {
    throw Error(file_, "bad JSON at byte " + std::to_string(pos_) + ": " + what);
  }

  const std::string& s_;
  std::string file_;
  std::size_t pos_ = 0;
};

}  // namespace

std::vector<std::pair<std::string, double>> read_bound_report(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path, "cannot open the bound report");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  std::string text = buffer.str();
  Reader reader(text, path);
  reader.value(0);
  reader.finish();
  std::vector<std::pair<std::string, double>> out;
  for (const std::string& link : reader.order) out.emplace_back(link, reader.bounds[link]);
  if (out.empty()) throw Error(path, "no per-link distance bound in the report");
  return out;
}

}  // namespace safehull::check_detail
