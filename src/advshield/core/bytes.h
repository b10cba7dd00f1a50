// A flat binary encoding of task results that cross process boundaries (core/cluster.h):
// scalars and arrays in the host's byte order, read back bit for bit by the same build.
#pragma once

#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "advshield/core/error.h"

namespace advshield {

/// Appends values to a byte string.
class ByteWriter {
 public:
  explicit ByteWriter(std::string& out) : out_(out) {}
  /// A trivially copyable value (int, double, bool, ...).
  template <class T>
  void Put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    out_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  /// A length-prefixed array of trivially copyable values.
  template <class T>
  void PutArray(std::span<const T> v) {
    Put<int64_t>(static_cast<int64_t>(v.size()));
    out_.append(reinterpret_cast<const char*>(v.data()), v.size_bytes());
  }
  /// A dense matrix (an Eigen matrix of doubles): rows, cols, then its storage.
  template <class M>
  void PutMatrix(const M& m) {
    Put<int64_t>(m.rows());
    Put<int64_t>(m.cols());
    PutArray(std::span<const double>(m.data(), static_cast<size_t>(m.size())));
  }

 private:
  std::string& out_;
};

/// Reads what a ByteWriter wrote, in the same order; a short buffer is an internal error.
class ByteReader {
 public:
  explicit ByteReader(std::string_view in) : in_(in) {}
  template <class T>
  T Get() {
    static_assert(std::is_trivially_copyable_v<T>);
    T v;
    Take(&v, sizeof(T));
    return v;
  }
  /// Reads an array written by PutArray into `out` (resized).
  template <class T>
  void GetArray(std::vector<T>& out) {
    const auto n = Get<int64_t>();
    ADVSHIELD_CHECK(n >= 0, "corrupt task result: negative array length");
    out.resize(static_cast<size_t>(n));
    Take(out.data(), static_cast<size_t>(n) * sizeof(T));
  }
  /// Reads an array written by PutArray into `out`, whose size must match.
  template <class T>
  void GetArrayInto(std::span<T> out) {
    const auto n = Get<int64_t>();
    ADVSHIELD_CHECK(n == static_cast<int64_t>(out.size()), "corrupt task result: array length differs");
    Take(out.data(), out.size_bytes());
  }
  /// Reads a matrix written by PutMatrix into `m` (resized; same storage order).
  template <class M>
  void GetMatrix(M& m) {
    const auto rows = Get<int64_t>(), cols = Get<int64_t>();
    ADVSHIELD_CHECK(rows >= 0 && cols >= 0, "corrupt task result: negative matrix size");
    m.resize(rows, cols);
    GetArrayInto(std::span<double>(m.data(), static_cast<size_t>(m.size())));
  }
  bool AtEnd() const { return pos_ == in_.size(); }

 private:
  void Take(void* dst, size_t bytes) {
    ADVSHIELD_CHECK(pos_ + bytes <= in_.size(), "corrupt task result: buffer too short");
    if (bytes > 0) std::memcpy(dst, in_.data() + pos_, bytes);
    pos_ += bytes;
  }
  std::string_view in_;
  size_t pos_ = 0;
};

}  // namespace advshield
