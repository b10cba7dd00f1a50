// Strict reading of YAML mappings for configs: every key read is marked, and Finish()
// rejects the keys nobody read (a typo must not be silently ignored), naming the file, the
// mapping and the accepted keys.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <set>
#include <string>
#include <vector>

namespace advshield {

class StrictMap {
 public:
  /// `node` must be a mapping or null/absent (treated as empty); `where` names it in
  /// errors, e.g. "configs/x.yaml: detector".
  StrictMap(const YAML::Node& node, std::string where);
  bool Has(const std::string& key) const;
  std::string String(const std::string& key, const std::string& fallback);
  double Double(const std::string& key, double fallback);
  int64_t Int(const std::string& key, int64_t fallback);
  bool Bool(const std::string& key, bool fallback);
  std::vector<std::string> Strings(const std::string& key, const std::vector<std::string>& fallback);
  std::vector<double> Doubles(const std::string& key, const std::vector<double>& fallback);
  /// A nested mapping (may be absent: an empty map).
  StrictMap Map(const std::string& key);
  /// The raw node (for pass-through sections); marks the key read.
  YAML::Node Raw(const std::string& key);
  /// Throws InputError naming the first unknown key and the accepted ones.
  void Finish() const;
  const std::string& Where() const { return where_; }

 private:
  YAML::Node Take(const std::string& key);
  YAML::Node node_;
  std::string where_;
  std::set<std::string> read_;
};

/// Parses YAML text; InputError naming `where` and the line on a syntax error.
YAML::Node ParseYaml(const std::string& text, const std::string& where);

/// The text of a scalar node (a mapping's key or value); InputError "`where`: `what` must be a
/// plain value, not a list or mapping" otherwise (YAML allows `? {a: 1}: x` as a key), and
/// when the text holds a control character other than newline and tab or is not UTF-8.
std::string ScalarText(const YAML::Node& node, const std::string& where, const std::string& what);

}  // namespace advshield
