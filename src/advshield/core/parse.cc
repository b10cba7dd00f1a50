#include "advshield/core/parse.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>

#include "advshield/core/error.h"

namespace advshield {

std::string Trim(std::string_view text) {
  size_t b = 0, e = text.size();
  while (b < e && (text[b] == ' ' || text[b] == '\t')) ++b;
  while (e > b && (text[e - 1] == ' ' || text[e - 1] == '\t')) --e;
  return std::string(text.substr(b, e - b));
}

std::vector<std::string> Split(std::string_view text, char sep) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t pos = text.find(sep, start);
    out.push_back(Trim(text.substr(start, pos == std::string_view::npos ? text.npos : pos - start)));
    if (pos == std::string_view::npos) break;
    start = pos + 1;
  }
  return out;
}

double ParseFinite(std::string_view text, std::string_view what) {
  const std::string s = Trim(text);
  if (s.empty()) ThrowInput("{}: empty value; expected a finite number such as 0.25", what);
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || errno == ERANGE) {
    ThrowInput("{}: '{}' is not a number; expected a finite number such as 0.25", what, s);
  }
  if (!std::isfinite(v)) ThrowInput("{}: '{}' is not finite; expected a finite number", what, s);
  return v;
}

std::vector<double> ParseFiniteList(std::string_view text, std::string_view what) {
  std::vector<double> out;
  for (const auto& item : Split(text, ',')) out.push_back(ParseFinite(item, what));
  return out;
}

}  // namespace advshield
