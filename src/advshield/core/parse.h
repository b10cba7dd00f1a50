// Strict parsing of numbers and lists from user text (CLI flags, configs).
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace advshield {

/// Parses a finite double; throws InputError naming `what` and the text otherwise.
double ParseFinite(std::string_view text, std::string_view what);
/// Parses a comma-separated list of finite doubles ("0.1,-2,3e-4").
std::vector<double> ParseFiniteList(std::string_view text, std::string_view what);
/// Splits on `sep`, trimming spaces; empty items are kept.
std::vector<std::string> Split(std::string_view text, char sep);
/// Removes leading and trailing white space.
std::string Trim(std::string_view text);

}  // namespace advshield
