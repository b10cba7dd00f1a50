// A small RAII layer over the HDF5 C API for the project's datasets: numeric arrays of
// up to two dimensions and scalar/string attributes. Errors become InputError naming the
// file and the object.
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace advshield::h5 {

/// Elements of open dataset `ds` whose dims are `dims`, after checking that a file can really
/// hold them: the product does not overflow, a contiguous or compact dataset stores at least
/// that many elements, and a chunked one claims at most 2^28. InputError naming the dataset
/// (`name` in `file`) otherwise, so that a corrupted header never sizes an allocation.
uint64_t CheckedElementCount(hid_t ds, const std::vector<hsize_t>& dims, const std::string& name,
                             const std::string& file);

/// An open HDF5 file or group (closed on destruction).
class Node {
 public:
  Node() = default;
  Node(hid_t id, std::string file, std::string path, bool is_file);
  Node(Node&& other) noexcept;
  Node& operator=(Node&& other) noexcept;
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;
  ~Node();

  hid_t Id() const { return id_; }
  /// Creates a child group.
  Node CreateGroup(const std::string& name) const;
  /// Opens a child group; throws InputError naming the file if it is missing.
  Node OpenGroup(const std::string& name) const;
  bool Has(const std::string& name) const;

  /// Writes a dataset of shape `dims` (1 or 2 entries; row-major data).
  void Write(const std::string& name, const std::vector<double>& data, const std::vector<uint64_t>& dims) const;
  void Write(const std::string& name, const std::vector<int32_t>& data, const std::vector<uint64_t>& dims) const;
  void Write(const std::string& name, const std::vector<uint8_t>& data, const std::vector<uint64_t>& dims) const;
  void Write(const std::string& name, const std::vector<float>& data, const std::vector<uint64_t>& dims) const;
  /// Reads a dataset; `dims` receives its shape. Throws InputError if missing or of another type.
  std::vector<double> ReadDoubles(const std::string& name, std::vector<uint64_t>* dims = nullptr) const;
  std::vector<int32_t> ReadInts(const std::string& name, std::vector<uint64_t>* dims = nullptr) const;
  std::vector<uint8_t> ReadBytes(const std::string& name, std::vector<uint64_t>* dims = nullptr) const;
  /// Any floating-point dataset, converted to float (a policy's weights).
  std::vector<float> ReadFloats(const std::string& name, std::vector<uint64_t>* dims = nullptr) const;

  void SetAttr(const std::string& name, const std::string& value) const;
  void SetAttr(const std::string& name, double value) const;
  void SetAttr(const std::string& name, int64_t value) const;
  std::string GetString(const std::string& name) const;
  double GetDouble(const std::string& name) const;
  int64_t GetInt(const std::string& name) const;
  bool HasAttr(const std::string& name) const;

  const std::string& File() const { return file_; }

 private:
  void Close();
  // Scalar attribute of HDF5 memory type `type` at `value`.
  void WriteScalarAttr(const std::string& name, hid_t type, const void* value) const;
  void ReadScalarAttr(const std::string& name, hid_t type, void* value, const char* kind) const;
  /// InputError (closing `attr`) unless attribute `attr` (named `name`) holds exactly one value.
  void CheckSingleValue(hid_t attr, const std::string& name) const;
  hid_t id_ = -1;
  std::string file_;
  std::string path_;
  bool is_file_ = false;
};

/// Creates (truncates) an HDF5 file.
Node CreateFile(const std::string& path);
/// Writes the HDF5 file `path` atomically: `write` fills the root of a new file beside it
/// (TempPathFor), which is closed and renamed over `path`. If `write` throws, the temporary is
/// removed and the exception propagates; `path` is left as it was.
void WriteFileAtomic(const std::string& path, const std::function<void(const Node& root)>& write);
/// Opens an HDF5 file read-only; throws InputError naming the path if it is not HDF5.
Node OpenFile(const std::string& path);

}  // namespace advshield::h5
