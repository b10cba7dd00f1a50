// Transferability of adversarial states between the victims of one env (docs/pipeline.md
// "Transferability"): the transfer.json written by `advshield transfer` (schema at the end of
// docs/run-directory.md), read and shown as a Markdown matrix.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "advshield/report/metrics.h"

namespace advshield::report {

/// The transfer matrix: entry (i, j) is the fraction of victim i's unsafe BO states that are
/// unsafe under victim j (diagonal 100%). n x n with n = victims.size().
struct TransferMatrix {
  std::string env;                             ///< transfer.json "env" ("" when absent)
  std::vector<std::string> victims;            ///< row/column names
  std::vector<std::vector<RateValue>> matrix;  ///< [i][j]
};

/// Parses a transfer.json object. InputError naming `source` when "victims" or "matrix" is
/// missing, the matrix is not n x n rate objects, or a rate object is malformed.
TransferMatrix TransferFromJson(const nlohmann::json& j, const std::string& source);

/// Reads and parses the transfer.json at `path` (InputError when unreadable or not JSON).
TransferMatrix ReadTransferFile(const std::string& path);

/// A Markdown table: one row per source victim i, one column per target victim j, cells
/// "rate (count/total) [lo, hi]".
std::string TransferMarkdown(const TransferMatrix& t);

}  // namespace advshield::report
