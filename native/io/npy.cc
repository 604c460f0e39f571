#include "io/npy.h"

#include <array>
#include <fstream>
#include <sstream>

#include "util/error.h"
#include "util/output_files.h"

namespace meshcap {

namespace fs = std::filesystem;

namespace {

size_t ItemSize(const std::string& dtype, const std::string& where) {
  if (dtype == "<f4" || dtype == "<i4") return 4;
  if (dtype == "<f8" || dtype == "<i8") return 8;
  if (dtype == "|b1" || dtype == "|u1") return 1;
  ThrowInvalid(where, ": unsupported dtype '", dtype, "'");
}

std::string Header(const NpyArray& array) {
  std::string shape;
  for (size_t i = 0; i < array.shape.size(); ++i)
    shape += (i ? ", " : "") + std::to_string(array.shape[i]);
  if (array.shape.size() == 1) shape += ",";  // a 1-tuple, as Python writes it
  std::string header = "{'descr': '" + array.dtype + "', 'fortran_order': False, 'shape': (" +
                       shape + "), }";
  // Magic (6) + version (2) + length (2) + header + '\n' is padded to a multiple of 64.
  const size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header += '\n';
  return header;
}

std::string Serialise(const NpyArray& array) {
  ItemSize(array.dtype, "npy");
  const std::string header = Header(array);
  std::string out = "\x93NUMPY";
  out += '\x01';
  out += '\x00';
  out += static_cast<char>(header.size() & 0xff);
  out += static_cast<char>(header.size() >> 8);
  out += header;
  out.append(reinterpret_cast<const char*>(array.bytes.data()), array.bytes.size());
  return out;
}

NpyArray Parse(const std::string& data, const std::string& where, bool header_only = false) {
  if (data.size() < 10 || data.compare(0, 6, "\x93NUMPY") != 0)
    ThrowInvalid(where, ": not a .npy file");
  const int major = static_cast<uint8_t>(data[6]);
  size_t header_len, offset;
  if (major == 1) {
    header_len = static_cast<uint8_t>(data[8]) | (static_cast<uint8_t>(data[9]) << 8);
    offset = 10;
  } else {
    if (data.size() < 12) ThrowInvalid(where, ": truncated .npy header");
    header_len = 0;
    for (int i = 0; i < 4; ++i) header_len |= static_cast<size_t>(static_cast<uint8_t>(data[8 + i])) << (8 * i);
    offset = 12;
  }
  if (data.size() < offset + header_len) ThrowInvalid(where, ": truncated .npy header");
  const std::string header = data.substr(offset, header_len);
  NpyArray array;
  array.source = where;
  auto value_of = [&](const std::string& key) {
    const size_t at = header.find("'" + key + "'");
    if (at == std::string::npos) ThrowInvalid(where, ": .npy header has no '", key, "'");
    return header.substr(header.find(':', at) + 1);
  };
  {
    const std::string rest = value_of("descr");
    const size_t a = rest.find('\''), b = rest.find('\'', a + 1);
    array.dtype = rest.substr(a + 1, b - a - 1);
  }
  if (value_of("fortran_order").find("True") < value_of("fortran_order").find(','))
    ThrowInvalid(where, ": Fortran-order arrays are not supported");
  {
    const std::string rest = value_of("shape");
    const size_t a = rest.find('('), b = rest.find(')');
    std::stringstream dims(rest.substr(a + 1, b - a - 1));
    std::string item;
    while (std::getline(dims, item, ','))
      if (item.find_first_not_of(" ") != std::string::npos) array.shape.push_back(std::stoull(item));
  }
  const size_t bytes = array.size() * ItemSize(array.dtype, where);
  if (header_only) return array;
  const size_t start = offset + header_len;
  if (data.size() < start + bytes)
    ThrowInvalid(where, ": truncated data (", data.size() - start, " of ", bytes, " bytes)");
  array.bytes.assign(data.begin() + start, data.begin() + start + bytes);
  return array;
}

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowInvalid(path.string(), ": cannot open");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

uint32_t Crc32(const std::string& data) {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t crc = 0xFFFFFFFFu;
  for (unsigned char byte : data) crc = table[(crc ^ byte) & 0xff] ^ (crc >> 8);
  return crc ^ 0xFFFFFFFFu;
}

void Put16(std::string& out, uint32_t v) {
  out += static_cast<char>(v & 0xff);
  out += static_cast<char>((v >> 8) & 0xff);
}
void Put32(std::string& out, uint32_t v) {
  Put16(out, v & 0xffff);
  Put16(out, v >> 16);
}
uint32_t Get16(const std::string& s, size_t at) {
  return static_cast<uint8_t>(s[at]) | (static_cast<uint8_t>(s[at + 1]) << 8);
}
uint32_t Get32(const std::string& s, size_t at) { return Get16(s, at) | (Get16(s, at + 2) << 16); }

}  // namespace

size_t NpyArray::size() const {
  size_t n = 1;
  for (size_t d : shape) n *= d;
  return n;
}

std::vector<float> NpyArray::ToFloat() const {
  std::vector<float> out(size());
  if (dtype == "<f4") {
    std::memcpy(out.data(), bytes.data(), out.size() * 4);
  } else if (dtype == "<f8") {
    for (size_t i = 0; i < out.size(); ++i) {
      double v;
      std::memcpy(&v, bytes.data() + 8 * i, 8);
      out[i] = static_cast<float>(v);
    }
  } else {
    ThrowInvalid(source.empty() ? "npy" : source, ": expected a float array, got dtype '", dtype,
                 "'");
  }
  return out;
}

template <typename T>
static NpyArray Make(const char* dtype, std::vector<size_t> shape, const T* data) {
  NpyArray array;
  array.dtype = dtype;
  array.shape = std::move(shape);
  array.bytes.resize(array.size() * sizeof(T));
  if (!array.bytes.empty()) std::memcpy(array.bytes.data(), data, array.bytes.size());
  return array;
}

NpyArray NpyArray::Float32(std::vector<size_t> shape, const float* data) {
  return Make("<f4", std::move(shape), data);
}
NpyArray NpyArray::Int32(std::vector<size_t> shape, const int32_t* data) {
  return Make("<i4", std::move(shape), data);
}
NpyArray NpyArray::Bool(std::vector<size_t> shape, const bool* data) {
  static_assert(sizeof(bool) == 1);
  return Make("|b1", std::move(shape), data);
}

NpyArray ReadNpy(const fs::path& path) { return Parse(ReadAll(path), path.string()); }

std::vector<size_t> ReadNpyShape(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowInvalid(path.string(), ": cannot open");
  std::string head(1 << 16, '\0');  // a header is a few hundred bytes
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<size_t>(in.gcount()));
  return Parse(head, path.string(), /*header_only=*/true).shape;
}

void WriteNpy(const fs::path& path, const NpyArray& array) {
  WriteFileAtomically(path, Serialise(array));
}

void WriteNpz(const fs::path& path, const std::vector<std::pair<std::string, NpyArray>>& arrays) {
  // A stored (uncompressed) zip archive: local headers + data, then the central directory.
  std::string zip, central;
  for (const auto& [name, array] : arrays) {
    const std::string file_name = name + ".npy";
    const std::string data = Serialise(array);
    const uint32_t crc = Crc32(data), offset = static_cast<uint32_t>(zip.size());
    if (zip.size() + data.size() > 0xFFFFFFF0u) ThrowInvalid(path.string(), ": over 4 GiB");
    auto common = [&](std::string& out) {
      Put16(out, 20);  // version needed
      Put16(out, 0);   // flags
      Put16(out, 0);   // method: stored
      Put16(out, 0);   // time
      Put16(out, 0x21);  // date: 1980-01-01
      Put32(out, crc);
      Put32(out, static_cast<uint32_t>(data.size()));
      Put32(out, static_cast<uint32_t>(data.size()));
      Put16(out, static_cast<uint32_t>(file_name.size()));
      Put16(out, 0);  // extra length
    };
    Put32(zip, 0x04034b50);
    common(zip);
    zip += file_name;
    zip += data;
    Put32(central, 0x02014b50);
    Put16(central, 20);  // version made by
    common(central);
    Put16(central, 0);  // comment length
    Put16(central, 0);  // disk
    Put16(central, 0);  // internal attributes
    Put32(central, 0);  // external attributes
    Put32(central, offset);
    central += file_name;
  }
  const uint32_t central_offset = static_cast<uint32_t>(zip.size());
  zip += central;
  Put32(zip, 0x06054b50);
  Put16(zip, 0);
  Put16(zip, 0);
  Put16(zip, static_cast<uint32_t>(arrays.size()));
  Put16(zip, static_cast<uint32_t>(arrays.size()));
  Put32(zip, static_cast<uint32_t>(central.size()));
  Put32(zip, central_offset);
  Put16(zip, 0);
  WriteFileAtomically(path, zip);
}

std::vector<std::pair<std::string, NpyArray>> ReadNpz(const fs::path& path) {
  const std::string zip = ReadAll(path);
  std::vector<std::pair<std::string, NpyArray>> arrays;
  size_t at = 0;
  while (at + 30 <= zip.size() && Get32(zip, at) == 0x04034b50) {
    const uint32_t method = Get16(zip, at + 8);
    const uint32_t flags = Get16(zip, at + 6);
    const uint32_t size = Get32(zip, at + 18);
    const uint32_t name_len = Get16(zip, at + 26), extra_len = Get16(zip, at + 28);
    std::string name = zip.substr(at + 30, name_len);
    if (method != 0 || (flags & 8))
      ThrowInvalid(path.string(), ": member '", name, "' is compressed (use numpy.savez)");
    const size_t start = at + 30 + name_len + extra_len;
    if (start + size > zip.size()) ThrowInvalid(path.string(), ": truncated member '", name, "'");
    if (name.size() > 4 && name.compare(name.size() - 4, 4, ".npy") == 0) name.resize(name.size() - 4);
    arrays.emplace_back(name, Parse(zip.substr(start, size), path.string() + ":" + name));
    at = start + size;
  }
  return arrays;
}

const NpyArray& NpzMember(const std::vector<std::pair<std::string, NpyArray>>& arrays,
                          const std::string& name, const std::filesystem::path& file) {
  for (const auto& [key, array] : arrays)
    if (key == name) return array;
  ThrowInvalid(file.string(), ": no array '", name, "'");
}

}  // namespace meshcap
