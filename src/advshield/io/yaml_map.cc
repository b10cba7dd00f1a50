#include "advshield/io/yaml_map.h"

#include <cmath>

#include "advshield/core/error.h"

namespace advshield {

StrictMap::StrictMap(const YAML::Node& node, std::string where) : node_(node), where_(std::move(where)) {
  if (node_ && !node_.IsNull() && !node_.IsMap()) ThrowInput("{}: expected a mapping of keys to values", where_);
}

bool StrictMap::Has(const std::string& key) const { return node_ && node_.IsMap() && node_[key]; }

YAML::Node StrictMap::Take(const std::string& key) {
  read_.insert(key);
  if (!Has(key)) return YAML::Node();
  return node_[key];
}

std::string StrictMap::String(const std::string& key, const std::string& fallback) {
  const YAML::Node n = Take(key);
  if (!n || n.IsNull()) return fallback;
  if (!n.IsScalar()) ThrowInput("{}: '{}' must be a string", where_, key);
  return ScalarText(n, where_, "'" + key + "'");
}

double StrictMap::Double(const std::string& key, double fallback) {
  const YAML::Node n = Take(key);
  if (!n || n.IsNull()) return fallback;
  double v = 0.0;
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    ThrowInput("{}: '{}' must be a number, got '{}'", where_, key, n.IsScalar() ? n.as<std::string>() : "a list/map");
  }
  if (!std::isfinite(v)) ThrowInput("{}: '{}' must be finite", where_, key);
  return v;
}

int64_t StrictMap::Int(const std::string& key, int64_t fallback) {
  const YAML::Node n = Take(key);
  if (!n || n.IsNull()) return fallback;
  try {
    return n.as<int64_t>();
  } catch (const YAML::Exception&) {
    ThrowInput("{}: '{}' must be an integer, got '{}'", where_, key, n.IsScalar() ? n.as<std::string>() : "a list/map");
  }
}

bool StrictMap::Bool(const std::string& key, bool fallback) {
  const YAML::Node n = Take(key);
  if (!n || n.IsNull()) return fallback;
  try {
    return n.as<bool>();
  } catch (const YAML::Exception&) {
    ThrowInput("{}: '{}' must be true or false, got '{}'", where_, key,
               n.IsScalar() ? n.as<std::string>() : "a list/map");
  }
}

std::vector<std::string> StrictMap::Strings(const std::string& key, const std::vector<std::string>& fallback) {
  const YAML::Node n = Take(key);
  if (!n || n.IsNull()) return fallback;
  if (!n.IsSequence()) ThrowInput("{}: '{}' must be a list, e.g. [a, b]", where_, key);
  std::vector<std::string> out;
  for (const auto& item : n) {
    if (!item.IsScalar()) ThrowInput("{}: '{}' must be a list of strings", where_, key);
    out.push_back(ScalarText(item, where_, "'" + key + "'"));
  }
  return out;
}

std::vector<double> StrictMap::Doubles(const std::string& key, const std::vector<double>& fallback) {
  const YAML::Node n = Take(key);
  if (!n || n.IsNull()) return fallback;
  if (!n.IsSequence()) ThrowInput("{}: '{}' must be a list of numbers, e.g. [0.1, 0.2]", where_, key);
  std::vector<double> out;
  for (const auto& item : n) {
    double v = 0.0;
    try {
      v = item.as<double>();
    } catch (const YAML::Exception&) {
      ThrowInput("{}: '{}' must be a list of numbers", where_, key);
    }
    if (!std::isfinite(v)) ThrowInput("{}: '{}' must hold finite numbers", where_, key);
    out.push_back(v);
  }
  return out;
}

StrictMap StrictMap::Map(const std::string& key) { return StrictMap(Take(key), where_ + ": " + key); }

YAML::Node StrictMap::Raw(const std::string& key) { return Take(key); }

namespace {

/// Offset of the first byte of `s` that is not part of a well-formed UTF-8 sequence (shortest
/// form, no surrogates, at most U+10FFFF), or npos.
size_t FirstInvalidUtf8(const std::string& s) {
  size_t i = 0;
  while (i < s.size()) {
    const auto b = static_cast<unsigned char>(s[i]);
    int extra = 0;
    uint32_t cp = 0;
    if (b < 0x80) {
      ++i;
      continue;
    } else if ((b & 0xe0) == 0xc0) {
      extra = 1, cp = b & 0x1f;
    } else if ((b & 0xf0) == 0xe0) {
      extra = 2, cp = b & 0x0f;
    } else if ((b & 0xf8) == 0xf0) {
      extra = 3, cp = b & 0x07;
    } else {
      return i;
    }
    if (i + static_cast<size_t>(extra) >= s.size()) return i;  // cut short
    for (int k = 1; k <= extra; ++k) {
      const auto c = static_cast<unsigned char>(s[i + static_cast<size_t>(k)]);
      if ((c & 0xc0) != 0x80) return i;
      cp = (cp << 6) | (c & 0x3f);
    }
    static constexpr uint32_t kMin[] = {0, 0x80, 0x800, 0x10000};
    if (cp < kMin[extra] || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff)) return i;
    i += static_cast<size_t>(extra) + 1;
  }
  return std::string::npos;
}

}  // namespace

std::string ScalarText(const YAML::Node& node, const std::string& where, const std::string& what) {
  if (!node.IsScalar()) ThrowInput("{}: {} must be a plain value, not a list or mapping", where, what);
  std::string s = node.as<std::string>();
  // A control character (a carriage return, say) does not survive the effective config's
  // round trip and names no file, env or policy (found by config_fuzz).
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if ((u < 0x20 && c != '\n' && c != '\t') || u == 0x7f) {
      ThrowInput("{}: {} holds a control character (byte 0x{:02x}); remove it", where, what, u);
    }
  }
  // Nor does text that is not UTF-8: YAML's emitter replaces such bytes (found by config_fuzz).
  if (const size_t bad = FirstInvalidUtf8(s); bad != std::string::npos) {
    ThrowInput("{}: {} is not UTF-8 text (byte 0x{:02x} at offset {}); save the file as UTF-8", where, what,
               static_cast<unsigned char>(s[bad]), bad);
  }
  return s;
}

void StrictMap::Finish() const {
  if (!node_ || !node_.IsMap()) return;
  for (const auto& kv : node_) {
    const std::string key = ScalarText(kv.first, where_, "every key");
    if (!read_.count(key)) {
      std::string accepted;
      for (const auto& k : read_) accepted += (accepted.empty() ? "" : ", ") + k;
      ThrowInput("{}: unknown key '{}'; accepted: {}", where_, key, accepted);
    }
  }
}

YAML::Node ParseYaml(const std::string& text, const std::string& where) {
  try {
    return YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    ThrowInput("{}: YAML syntax error at line {}, column {}: {}", where, e.mark.line + 1, e.mark.column + 1, e.msg);
  }
}

}  // namespace advshield
