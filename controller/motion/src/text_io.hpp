// Line-oriented reading of the library's text files (models and gait library),
// with errors that name the file, the line and the field.
#pragma once

#include <cmath>
#include <cstdlib>
#include <istream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace hexapod::motion::detail {

class TextReader {
 public:
  TextReader(std::istream& in, std::string context, int& line_number)
      : in_(in), context_(std::move(context)), line_(line_number) {}

  // The next non-blank, non-comment line, split on whitespace.
  std::vector<std::string> next(const std::string& expecting) {
    std::string text;
    while (std::getline(in_, text)) {
      ++line_;
      const auto hash = text.find('#');
      if (hash != std::string::npos) text.erase(hash);
      std::istringstream words(text);
      std::vector<std::string> tokens;
      for (std::string w; words >> w;) tokens.push_back(w);
      if (!tokens.empty()) return tokens;
    }
    fail("unexpected end of file, expected " + expecting);
  }

  // A line "key v1 .. vcount"; returns the values.
  std::vector<std::string> expect(const std::string& key, std::size_t count) {
    std::vector<std::string> tokens = next("'" + key + "'");
    if (tokens[0] != key) fail("expected '" + key + "', found '" + tokens[0] + "'");
    if (tokens.size() != count + 1) {
      fail("'" + key + "' needs " + std::to_string(count) + " value(s), found " +
           std::to_string(tokens.size() - 1));
    }
    tokens.erase(tokens.begin());
    return tokens;
  }

  double number(const std::string& key) { return toNumber(expect(key, 1)[0], key); }
  int integer(const std::string& key) { return toInteger(expect(key, 1)[0], key); }
  std::string word(const std::string& key) { return expect(key, 1)[0]; }

  double toNumber(const std::string& token, const std::string& field) const {
    char* end = nullptr;
    const double v = std::strtod(token.c_str(), &end);
    if (token.empty() || *end != '\0' || !std::isfinite(v)) {
      fail(field + ": '" + token + "' is not a finite number");
    }
    return v;
  }
  int toInteger(const std::string& token, const std::string& field) const {
    char* end = nullptr;
    const long v = std::strtol(token.c_str(), &end, 10);
    if (token.empty() || *end != '\0' || v < -1000000000L || v > 1000000000L) {
      fail(field + ": '" + token + "' is not an integer");
    }
    return static_cast<int>(v);
  }

  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error(context_ + ": line " + std::to_string(line_) + ": " + what);
  }

  int line() const { return line_; }
  const std::string& context() const { return context_; }

 private:
  std::istream& in_;
  std::string context_;
  int& line_;
};

}  // namespace hexapod::motion::detail
