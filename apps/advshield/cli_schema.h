// CLI flags from an option schema (core/schema.h): one flag per field, named --PREFIX-NAME
// with underscores as dashes, the schema's help, the struct's default shown, and the rule
// checked after parsing with the flag's name in the error.
#pragma once

#include <CLI/CLI.hpp>

#include <algorithm>
#include <functional>
#include <string>
#include <vector>

#include "advshield/core/schema.h"

namespace advshield::cli {

/// The flag of field `name` under `prefix` (e.g. "mpc-", "init_std" -> "--mpc-init-std").
inline std::string FlagName(const std::string& prefix, const char* name) {
  std::string flag = "--" + prefix + name;
  for (char& c : flag) c = c == '_' ? '-' : c;
  return flag;
}

/// Spells each field of a schema as its flag under `prefix`, for the modules' check functions
/// that take a `name_of` (rules between fields).
inline schema::NameOf FlagSpelling(const std::string& prefix) {
  return [prefix](const char* name) { return FlagName(prefix, name); };
}

/// Adds a flag for every field of `options` (which must outlive parsing), each line of help
/// starting with `help_prefix` (e.g. "sampling mpc: "). A bool that defaults to false is a
/// plain switch (`--avoid-duplicates`); one that defaults to true takes a value
/// (`--mpc-warm-start false`). Lists take comma-separated values (`--hidden 64,64`). The
/// fields named in `skip` get no flag (the command spells them its own way).
template <class Options>
void AddSchemaFlags(CLI::App& app, Options& options, const std::string& prefix, const std::string& help_prefix,
                    const std::vector<std::string>& skip = {}) {
  auto add = [&](const char* name, auto& value, const char* help, const schema::Rule& = {}) {
    using T = std::remove_cvref_t<decltype(value)>;
    if (std::find(skip.begin(), skip.end(), name) != skip.end()) return;
    if constexpr (std::is_same_v<T, bool>) {
      if (!value) {
        app.add_flag(FlagName(prefix, name), value, help_prefix + help);
        return;
      }
    }
    CLI::Option* option = app.add_option(FlagName(prefix, name), value, help_prefix + help)->capture_default_str();
    if constexpr (schema::IsList<T>::value) option->delimiter(',');
  };
  VisitFields(add, options);
}

/// Checks the parsed values against the schema's rules; InputError naming the flag.
template <class Options>
void ValidateFlags(const Options& options, const std::string& prefix) {
  schema::Validate(options, "flags", FlagSpelling(prefix));
}

}  // namespace advshield::cli
