// Checks a command's --help against an option schema's defaults (core/schema.h).
#pragma once

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "cli_test_util.h"

namespace advshield::testing {

/// Checks that `command --help` has a flag --PREFIX-NAME for every field of `defaults` (a
/// schema's ToJson) and shows that default; a bool that defaults to false is a plain switch.
inline void ExpectHelpShowsDefaults(const std::string& command, const nlohmann::json& defaults,
                                    const std::string& prefix) {
  const auto help = RunCli(command + " --help");
  ASSERT_EQ(help.exit_code, 0) << help.err;
  for (const auto& [name, value] : defaults.items()) {
    std::string flag = "--" + prefix + name;
    for (char& ch : flag) ch = ch == '_' ? '-' : ch;
    if (value.is_boolean() && !value.get<bool>()) {
      EXPECT_TRUE(std::regex_search(help.out, std::regex(flag + " +(?![A-Z]+=)\\S")))
          << flag << " is not a switch in " << command;
      continue;
    }
    const std::regex line(flag + " [A-Z]+=([^ \\n]+)");
    std::smatch m;
    ASSERT_TRUE(std::regex_search(help.out, m, line)) << flag << " missing from " << command << " --help";
    const std::string shown = m[1].str();
    if (value.is_boolean()) {
      EXPECT_EQ(shown, "1") << flag;
    } else if (value.is_array()) {
      std::vector<double> parsed;
      std::stringstream items(shown.substr(1, shown.size() - 2));
      for (std::string item; std::getline(items, item, ',');) parsed.push_back(std::stod(item));
      EXPECT_EQ(parsed, value.get<std::vector<double>>()) << flag;
    } else if (value.is_string()) {
      EXPECT_EQ(shown, value.get<std::string>()) << flag;
    } else {
      EXPECT_DOUBLE_EQ(std::stod(shown), value.get<double>()) << flag;
    }
  }
}

}  // namespace advshield::testing
