#include "advshield/io/hdf5.h"

#include <filesystem>
#include <limits>

#include "advshield/core/cluster.h"
#include "advshield/core/error.h"
#include "advshield/io/files.h"

namespace advshield::h5 {

namespace {

// HDF5 prints its own error stack by default; we report errors ourselves.
void SilenceHdf5() {
  static const bool once = [] {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return true;
  }();
  (void)once;
}

template <typename T>
hid_t NativeType();
template <>
hid_t NativeType<double>() {
  return H5T_NATIVE_DOUBLE;
}
template <>
hid_t NativeType<float>() {
  return H5T_NATIVE_FLOAT;
}
template <>
hid_t NativeType<int32_t>() {
  return H5T_NATIVE_INT32;
}
template <>
hid_t NativeType<uint8_t>() {
  return H5T_NATIVE_UINT8;
}

template <typename T>
void WriteImpl(const Node& node, const std::string& name, const std::vector<T>& data,
               const std::vector<uint64_t>& dims) {
  ADVSHIELD_CHECK(!dims.empty() && dims.size() <= 2);
  std::vector<hsize_t> hd(dims.begin(), dims.end());
  uint64_t total = 1;
  for (auto d : dims) total *= d;
  ADVSHIELD_CHECK(total == data.size(), "dataset size does not match its shape");
  const hid_t space = H5Screate_simple(static_cast<int>(hd.size()), hd.data(), nullptr);
  // No modification times in the object headers: the same content gives the same bytes.
  const hid_t plist = H5Pcreate(H5P_DATASET_CREATE);
  H5Pset_obj_track_times(plist, false);
  if (total >= 4096) {
    // Chunked + deflate for large arrays; chunk = up to 1 MiB of rows.
    std::vector<hsize_t> chunk = hd;
    const hsize_t row = hd.size() == 2 ? std::max<hsize_t>(hd[1], 1) : 1;
    chunk[0] = std::max<hsize_t>(1, std::min<hsize_t>(hd[0], (1u << 20) / (sizeof(T) * row)));
    H5Pset_chunk(plist, static_cast<int>(chunk.size()), chunk.data());
    H5Pset_deflate(plist, 4);
  }
  const hid_t ds = H5Dcreate2(node.Id(), name.c_str(), NativeType<T>(), space, H5P_DEFAULT, plist, H5P_DEFAULT);
  H5Pclose(plist);
  H5Sclose(space);
  if (ds < 0) ThrowInput("cannot create dataset '{}' in '{}'", name, node.File());
  const herr_t st = data.empty() ? 0 : H5Dwrite(ds, NativeType<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data());
  H5Dclose(ds);
  if (st < 0) ThrowInput("cannot write dataset '{}' in '{}' (disk full?)", name, node.File());
}

}  // namespace

uint64_t CheckedElementCount(hid_t ds, const std::vector<hsize_t>& dims, const std::string& name,
                             const std::string& file) {
  uint64_t total = 1;
  for (const hsize_t d : dims) {
    if (d != 0 && total > std::numeric_limits<uint64_t>::max() / d) {
      ThrowInput("dataset '{}' in '{}' claims more elements than can exist; the file is corrupt", name, file);
    }
    total *= d;
  }
  const hid_t plist = H5Dget_create_plist(ds);
  const H5D_layout_t layout = plist < 0 ? H5D_LAYOUT_ERROR : H5Pget_layout(plist);
  if (plist >= 0) H5Pclose(plist);
  const hid_t type = H5Dget_type(ds);
  const uint64_t elem = type < 0 ? 0 : H5Tget_size(type);
  if (type >= 0) H5Tclose(type);
  const bool stored = layout == H5D_CONTIGUOUS || layout == H5D_COMPACT;
  const uint64_t bytes = H5Dget_storage_size(ds);
  if (total > 0 && (elem == 0 || (stored && bytes / elem < total) || (!stored && total > (uint64_t{1} << 28)))) {
    ThrowInput("dataset '{}' in '{}' claims {} elements but stores {} bytes; the file is corrupt", name, file, total,
               bytes);
  }
  return total;
}

namespace {

template <typename T>
std::vector<T> ReadImpl(const Node& node, const std::string& name, std::vector<uint64_t>* dims) {
  if (!node.Has(name)) ThrowInput("'{}' has no dataset '{}'; is it a file of the expected kind?", node.File(), name);
  const hid_t ds = H5Dopen2(node.Id(), name.c_str(), H5P_DEFAULT);
  if (ds < 0) ThrowInput("cannot open dataset '{}' in '{}'", name, node.File());
  const hid_t space = H5Dget_space(ds);
  const int rank = H5Sget_simple_extent_ndims(space);
  std::vector<hsize_t> hd(static_cast<size_t>(std::max(rank, 0)));
  H5Sget_simple_extent_dims(space, hd.data(), nullptr);
  H5Sclose(space);
  uint64_t total = 0;
  try {
    total = CheckedElementCount(ds, hd, name, node.File());
  } catch (...) {
    H5Dclose(ds);
    throw;
  }
  const hid_t ftype = H5Dget_type(ds);
  const H5T_class_t cls = H5Tget_class(ftype);
  H5Tclose(ftype);
  const bool want_float = std::is_floating_point_v<T>;
  if ((cls == H5T_FLOAT) != want_float || (cls != H5T_FLOAT && cls != H5T_INTEGER)) {
    H5Dclose(ds);
    ThrowInput("dataset '{}' in '{}' has the wrong element type", name, node.File());
  }
  std::vector<T> out(total);
  const herr_t st = total == 0 ? 0 : H5Dread(ds, NativeType<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data());
  H5Dclose(ds);
  if (st < 0) ThrowInput("cannot read dataset '{}' in '{}'", name, node.File());
  if (dims) dims->assign(hd.begin(), hd.end());
  return out;
}

}  // namespace

Node::Node(hid_t id, std::string file, std::string path, bool is_file)
    : id_(id), file_(std::move(file)), path_(std::move(path)), is_file_(is_file) {}

Node::Node(Node&& o) noexcept : id_(o.id_), file_(std::move(o.file_)), path_(std::move(o.path_)), is_file_(o.is_file_) {
  o.id_ = -1;
}

Node& Node::operator=(Node&& o) noexcept {
  if (this != &o) {
    Close();
    id_ = o.id_;
    file_ = std::move(o.file_);
    path_ = std::move(o.path_);
    is_file_ = o.is_file_;
    o.id_ = -1;
  }
  return *this;
}

Node::~Node() { Close(); }

void Node::Close() {
  if (id_ < 0) return;
  if (is_file_) {
    H5Fclose(id_);
  } else {
    H5Gclose(id_);
  }
  id_ = -1;
}

Node Node::CreateGroup(const std::string& name) const {
  const hid_t gcpl = H5Pcreate(H5P_GROUP_CREATE);
  H5Pset_obj_track_times(gcpl, false);  // reproducible bytes, as for datasets
  const hid_t g = H5Gcreate2(id_, name.c_str(), H5P_DEFAULT, gcpl, H5P_DEFAULT);
  H5Pclose(gcpl);
  if (g < 0) ThrowInput("cannot create group '{}' in '{}'", name, file_);
  return Node(g, file_, path_ + "/" + name, false);
}

Node Node::OpenGroup(const std::string& name) const {
  if (!Has(name)) ThrowInput("'{}' has no group '{}'; is it a file of the expected kind?", file_, name);
  const hid_t g = H5Gopen2(id_, name.c_str(), H5P_DEFAULT);
  if (g < 0) ThrowInput("cannot open group '{}' in '{}'", name, file_);
  return Node(g, file_, path_ + "/" + name, false);
}

bool Node::Has(const std::string& name) const { return H5Lexists(id_, name.c_str(), H5P_DEFAULT) > 0; }

void Node::Write(const std::string& n, const std::vector<double>& d, const std::vector<uint64_t>& s) const {
  WriteImpl(*this, n, d, s);
}
void Node::Write(const std::string& n, const std::vector<int32_t>& d, const std::vector<uint64_t>& s) const {
  WriteImpl(*this, n, d, s);
}
void Node::Write(const std::string& n, const std::vector<uint8_t>& d, const std::vector<uint64_t>& s) const {
  WriteImpl(*this, n, d, s);
}
void Node::Write(const std::string& n, const std::vector<float>& d, const std::vector<uint64_t>& s) const {
  WriteImpl(*this, n, d, s);
}
std::vector<float> Node::ReadFloats(const std::string& n, std::vector<uint64_t>* d) const {
  return ReadImpl<float>(*this, n, d);
}
std::vector<double> Node::ReadDoubles(const std::string& n, std::vector<uint64_t>* d) const {
  return ReadImpl<double>(*this, n, d);
}
std::vector<int32_t> Node::ReadInts(const std::string& n, std::vector<uint64_t>* d) const {
  return ReadImpl<int32_t>(*this, n, d);
}
std::vector<uint8_t> Node::ReadBytes(const std::string& n, std::vector<uint64_t>* d) const {
  return ReadImpl<uint8_t>(*this, n, d);
}

bool Node::HasAttr(const std::string& name) const { return H5Aexists(id_, name.c_str()) > 0; }

void Node::SetAttr(const std::string& name, const std::string& value) const {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, std::max<size_t>(1, value.size()));
  H5Tset_strpad(type, H5T_STR_NULLPAD);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(id_, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  const herr_t st = a < 0 ? -1 : H5Awrite(a, type, value.empty() ? "" : value.data());
  if (a >= 0) H5Aclose(a);
  H5Sclose(space);
  H5Tclose(type);
  if (st < 0) ThrowInput("cannot write attribute '{}' in '{}'", name, file_);
}

void Node::SetAttr(const std::string& name, double value) const { WriteScalarAttr(name, H5T_NATIVE_DOUBLE, &value); }

void Node::SetAttr(const std::string& name, int64_t value) const { WriteScalarAttr(name, H5T_NATIVE_INT64, &value); }

void Node::WriteScalarAttr(const std::string& name, hid_t type, const void* value) const {
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(id_, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  const herr_t st = a < 0 ? -1 : H5Awrite(a, type, value);
  if (a >= 0) H5Aclose(a);
  H5Sclose(space);
  if (st < 0) ThrowInput("cannot write attribute '{}' in '{}'", name, file_);
}

void Node::CheckSingleValue(hid_t attr, const std::string& name) const {
  // A scalar attribute is read into one value: an array one would overrun it.
  const hid_t space = attr < 0 ? -1 : H5Aget_space(attr);
  const hssize_t n = space < 0 ? -1 : H5Sget_simple_extent_npoints(space);
  if (space >= 0) H5Sclose(space);
  if (n != 1) {
    if (attr >= 0) H5Aclose(attr);
    ThrowInput("attribute '{}' in '{}' holds {} values where one is expected; is it a file of the expected kind?", name,
               file_, n);
  }
}

std::string Node::GetString(const std::string& name) const {
  if (!HasAttr(name)) ThrowInput("'{}' has no attribute '{}'; is it a file of the expected kind?", file_, name);
  const hid_t a = H5Aopen(id_, name.c_str(), H5P_DEFAULT);
  CheckSingleValue(a, name);
  const hid_t type = H5Aget_type(a);
  if (H5Tget_class(type) != H5T_STRING) {
    H5Tclose(type);
    H5Aclose(a);
    ThrowInput("attribute '{}' in '{}' is not a string", name, file_);
  }
  std::string out;
  if (H5Tis_variable_str(type) > 0) {
    char* s = nullptr;
    const hid_t mem = H5Tcopy(H5T_C_S1);
    H5Tset_size(mem, H5T_VARIABLE);
    H5Aread(a, mem, &s);
    if (s) out = s;
    H5free_memory(s);
    H5Tclose(mem);
  } else {
    const size_t n = H5Tget_size(type);
    out.assign(n, '\0');
    H5Aread(a, type, out.data());
    while (!out.empty() && out.back() == '\0') out.pop_back();
  }
  H5Tclose(type);
  H5Aclose(a);
  return out;
}

void Node::ReadScalarAttr(const std::string& name, hid_t type, void* value, const char* kind) const {
  if (!HasAttr(name)) ThrowInput("'{}' has no attribute '{}'", file_, name);
  const hid_t a = H5Aopen(id_, name.c_str(), H5P_DEFAULT);
  CheckSingleValue(a, name);
  const herr_t st = H5Aread(a, type, value);
  H5Aclose(a);
  if (st < 0) ThrowInput("attribute '{}' in '{}' is not {}", name, file_, kind);
}

double Node::GetDouble(const std::string& name) const {
  double v = 0;
  ReadScalarAttr(name, H5T_NATIVE_DOUBLE, &v, "a number");
  return v;
}

int64_t Node::GetInt(const std::string& name) const {
  int64_t v = 0;
  ReadScalarAttr(name, H5T_NATIVE_INT64, &v, "an integer");
  return v;
}

Node CreateFile(const std::string& path) {
  SilenceHdf5();
  const hid_t fcpl = H5Pcreate(H5P_FILE_CREATE);
  H5Pset_obj_track_times(fcpl, false);  // the root group too: reproducible bytes
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, fcpl, H5P_DEFAULT);
  H5Pclose(fcpl);
  if (f < 0) ThrowInput("cannot create HDF5 file '{}'; check that the directory exists and is writable", path);
  return Node(f, path, "", true);
}

void WriteFileAtomic(const std::string& path, const std::function<void(const Node& root)>& write) {
  if (!cluster::IsRoot()) return;  // rank 0 alone writes a run's files (core/cluster.h)
  const std::string temp = TempPathFor(path);
  try {
    const Node f = CreateFile(temp);
    write(f);
  } catch (...) {  // the file is closed here: f was destroyed on the way out of the try block
    std::error_code ec;
    std::filesystem::remove(temp, ec);
    throw;
  }
  CommitTemp(temp, path);
}

Node OpenFile(const std::string& path) {
  SilenceHdf5();
  if (!std::filesystem::exists(path)) ThrowInput("file '{}' does not exist", path);
  if (H5Fis_hdf5(path.c_str()) <= 0) ThrowInput("'{}' is not an HDF5 file", path);
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) ThrowInput("cannot open HDF5 file '{}'", path);
  return Node(f, path, "", true);
}

}  // namespace advshield::h5
