#include "advshield/report/transfer.h"

#include <fmt/format.h>

#include <filesystem>

#include "advshield/core/error.h"
#include "advshield/io/files.h"
#include "advshield/report/table.h"

namespace advshield::report {

TransferMatrix TransferFromJson(const nlohmann::json& j, const std::string& source) {
  if (!j.is_object())
    ThrowInput("{} is not a JSON object with \"victims\" and \"matrix\" (docs/run-directory.md)", source);
  const JsonView v(j, source);
  TransferMatrix t;
  t.env = v.String("env").value_or("");
  const auto* victims = v.Find("victims");
  if (!victims) ThrowInput("{} has no \"victims\" list (docs/run-directory.md \"Transferability\")", source);
  if (!victims->is_array()) v.Fail("victims", *victims, "a list of victim names");
  for (size_t i = 0; i < victims->size(); ++i) {
    if (!(*victims)[i].is_string()) v.Fail(fmt::format("victims[{}]", i), (*victims)[i], "a string");
    t.victims.push_back((*victims)[i].get<std::string>());
  }
  const auto* matrix = v.Find("matrix");
  if (!matrix) ThrowInput("{} has no \"matrix\" (docs/run-directory.md \"Transferability\")", source);
  const size_t n = t.victims.size();
  if (!matrix->is_array() || matrix->size() != n) {
    ThrowInput("{}: \"matrix\" must be a list of {} rows (one per victim), got {}", source, n,
               matrix->is_array() ? fmt::format("{} rows", matrix->size()) : matrix->type_name());
  }
  for (size_t i = 0; i < n; ++i) {
    const auto& row = (*matrix)[i];
    if (!row.is_array() || row.size() != n) {
      ThrowInput("{}: matrix[{}] must hold {} rate objects (one per victim), got {}", source, i, n,
                 row.is_array() ? fmt::format("{}", row.size()) : row.type_name());
    }
    t.matrix.emplace_back();
    for (size_t k = 0; k < n; ++k) {
      t.matrix.back().push_back(JsonView(row[k], source, fmt::format("matrix[{}][{}]", i, k)).AsRate());
    }
  }
  return t;
}

TransferMatrix ReadTransferFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) ThrowInput("{} not found; `advshield transfer RUN_DIR...` writes it", path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ReadFile(path));
  } catch (const nlohmann::json::parse_error& e) {
    std::string what = e.what();
    if (const auto p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
    ThrowInput("{} is not valid JSON: {}", path, what);
  }
  return TransferFromJson(j, path);
}

namespace {

std::string EscapeCell(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '|') out += '\\';
    out += c == '\n' ? ' ' : c;
  }
  return out;
}

}  // namespace

std::string TransferMarkdown(const TransferMatrix& t) {
  std::string out = "| adversarial states of \xE2\x86\x93 / unsafe under \xE2\x86\x92 |";
  for (const auto& v : t.victims) out += fmt::format(" {} |", EscapeCell(v));
  out += "\n|---|";
  for (size_t i = 0; i < t.victims.size(); ++i) out += "---|";
  out += "\n";
  for (size_t i = 0; i < t.victims.size(); ++i) {
    out += fmt::format("| {} |", EscapeCell(t.victims[i]));
    for (const auto& r : t.matrix[i]) out += fmt::format(" {} |", FormatRateCell(r));
    out += "\n";
  }
  return out;
}

}  // namespace advshield::report
