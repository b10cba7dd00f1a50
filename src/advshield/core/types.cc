#include "advshield/core/types.h"

namespace advshield {

bool Box::Contains(std::span<const double> x) const {
  if (static_cast<int>(x.size()) != Dim()) return false;
  for (int i = 0; i < Dim(); ++i) {
    if (!(x[i] >= low[i] && x[i] <= high[i])) return false;
  }
  return true;
}

Box Box::Uniform(int n, double lo, double hi) { return Box{Vec::Constant(n, lo), Vec::Constant(n, hi)}; }

int IndexOf(const Names& names, std::string_view name) {
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace advshield
