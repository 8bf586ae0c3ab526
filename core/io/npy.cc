#include "core/io/npy.h"

#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "core/base/check.h"

namespace evb {

namespace {

[[noreturn]] void Fail(const std::string& path, const std::string& what) {
  throw InputError(path + ": " + what);
}

// value of 'key' in the header dict, e.g. "'<f8'" or "(4000, 11)"
std::string DictValue(const std::string& header, const std::string& key, const std::string& path) {
  const std::string quoted = "'" + key + "'";
  const auto k = header.find(quoted);
  if (k == std::string::npos) Fail(path, "npy header has no " + quoted + " entry");
  auto p = header.find(':', k + quoted.size());
  if (p == std::string::npos) Fail(path, "npy header is malformed near " + quoted);
  ++p;
  while (p < header.size() && header[p] == ' ') ++p;
  size_t end = p;
  if (p < header.size() && header[p] == '(') {
    end = header.find(')', p);
    if (end == std::string::npos) Fail(path, "npy header shape is not closed");
    return header.substr(p, end - p + 1);
  }
  if (p < header.size() && header[p] == '\'') {
    end = header.find('\'', p + 1);
    if (end == std::string::npos) Fail(path, "npy header string is not closed");
    return header.substr(p, end - p + 1);
  }
  end = header.find_first_of(",}", p);
  return header.substr(p, end - p);
}

std::vector<size_t> ParseShape(const std::string& s, const std::string& path) {
  std::vector<size_t> shape;
  std::string inner = s.substr(1, s.size() - 2);
  std::stringstream ss(inner);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto b = item.find_first_not_of(' ');
    if (b == std::string::npos) continue;
    item = item.substr(b);
    const auto e = item.find_last_not_of(' ');
    item = item.substr(0, e + 1);
    char* end = nullptr;
    const unsigned long long v = std::strtoull(item.c_str(), &end, 10);
    if (end == item.c_str() || *end != '\0') Fail(path, "npy shape entry '" + item + "' is not an integer");
    shape.push_back(static_cast<size_t>(v));
  }
  return shape;
}

}  // namespace

RowMatrix ReadNpy(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) Fail(path, std::string("cannot open: ") + std::strerror(errno));
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() < 10 || bytes.compare(0, 6, "\x93NUMPY") != 0)
    Fail(path, "not a .npy file (bad magic)");
  const int major = static_cast<unsigned char>(bytes[6]);
  size_t header_len = 0, header_start = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
    header_start = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) Fail(path, "truncated npy header");
    header_len = 0;
    for (int i = 0; i < 4; ++i) header_len |= static_cast<size_t>(static_cast<unsigned char>(bytes[8 + i])) << (8 * i);
    header_start = 12;
  } else {
    Fail(path, "unsupported npy format version " + std::to_string(major) + " (1.0, 2.0 and 3.0 are read)");
  }
  if (header_start + header_len > bytes.size()) Fail(path, "truncated npy header");
  const std::string header = bytes.substr(header_start, header_len);
  const std::string descr = DictValue(header, "descr", path);
  const std::string fortran = DictValue(header, "fortran_order", path);
  const std::vector<size_t> shape = ParseShape(DictValue(header, "shape", path), path);

  size_t item = 0;
  if (descr == "'<f8'") item = 8;
  else if (descr == "'<f4'") item = 4;
  else Fail(path, "dtype " + descr + " is not supported (little-endian float32 '<f4' or float64 '<f8' only)");
  if (fortran.find("False") == std::string::npos) Fail(path, "Fortran-order arrays are not supported (save with C order)");
  if (shape.empty() || shape.size() > 2)
    Fail(path, "array has " + std::to_string(shape.size()) + " dimensions; 1-D or 2-D expected");
  const size_t rows = shape[0];
  const size_t cols = shape.size() == 2 ? shape[1] : 1;
  const size_t payload = header_start + header_len;
  if (cols != 0 && rows > (bytes.size() - payload) / item / cols)
    Fail(path, "truncated: shape (" + std::to_string(rows) + ", " + std::to_string(cols) + ") needs " +
                   std::to_string(rows * cols * item) + " data bytes, file has " + std::to_string(bytes.size() - payload));
  if (bytes.size() - payload != rows * cols * item)
    Fail(path, "file size does not match shape: " + std::to_string(bytes.size() - payload - rows * cols * item) +
                   " trailing bytes");
  RowMatrix m(rows, cols);
  const char* src = bytes.data() + payload;
  for (size_t i = 0; i < rows * cols; ++i) {
    if (item == 8) {
      double v;
      std::memcpy(&v, src + 8 * i, 8);
      m.data()[i] = v;
    } else {
      float v;
      std::memcpy(&v, src + 4 * i, 4);
      m.data()[i] = v;
    }
  }
  return m;
}

void WriteFileAtomically(const std::string& path, const std::string& bytes) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) throw InputError(path + ": cannot write: " + std::strerror(errno));
    const size_t written = std::fwrite(bytes.data(), 1, bytes.size(), f);
    const bool ok = written == bytes.size() && std::fflush(f) == 0 && ::fsync(fileno(f)) == 0;
    std::fclose(f);
    if (!ok) {
      std::remove(tmp.c_str());
      throw InputError(path + ": write failed: " + std::strerror(errno));
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string err = std::strerror(errno);
    std::remove(tmp.c_str());
    throw InputError(path + ": cannot rename into place: " + err);
  }
}

void WriteNpy(const std::string& path, const RowMatrix& array) {
  std::string header = "{'descr': '<f8', 'fortran_order': False, 'shape': (" +
                       std::to_string(array.rows()) + ", " + std::to_string(array.cols()) + "), }";
  // pad so that magic + len + header + newline is a multiple of 64
  const size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header.push_back('\n');
  std::string out = "\x93NUMPY";
  out.push_back(1);
  out.push_back(0);
  out.push_back(static_cast<char>(header.size() & 0xff));
  out.push_back(static_cast<char>((header.size() >> 8) & 0xff));
  out += header;
  out.append(reinterpret_cast<const char*>(array.data()), array.size() * sizeof(double));
  WriteFileAtomically(path, out);
}

}  // namespace evb
