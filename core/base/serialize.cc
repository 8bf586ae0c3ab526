#include "core/base/serialize.h"


namespace evb {

void ByteWriter::PutString(const std::string& s) {
  Put<uint64_t>(s.size());
  bytes_.insert(bytes_.end(), s.begin(), s.end());
}

void ByteWriter::PutBytes(const std::vector<uint8_t>& b) {
  Put<uint64_t>(b.size());
  bytes_.insert(bytes_.end(), b.begin(), b.end());
}

void ByteWriter::PutVector(const Vector& v) {
  Put<uint64_t>(v.size());
  for (Eigen::Index i = 0; i < v.size(); ++i) Put<double>(v[i]);
}

void ByteWriter::PutMatrix(const Matrix& m) {
  Put<uint64_t>(m.rows());
  Put<uint64_t>(m.cols());
  for (Eigen::Index j = 0; j < m.cols(); ++j)
    for (Eigen::Index i = 0; i < m.rows(); ++i) Put<double>(m(i, j));
}

void ByteWriter::PutRowMatrix(const RowMatrix& m) {
  Put<uint64_t>(m.rows());
  Put<uint64_t>(m.cols());
  const double* p = m.data();
  for (Eigen::Index i = 0; i < m.size(); ++i) Put<double>(p[i]);
}

void ByteWriter::PutInts(const std::vector<int32_t>& v) {
  Put<uint64_t>(v.size());
  for (int32_t x : v) Put<int32_t>(x);
}

void ByteWriter::PutDoubles(const std::vector<double>& v) {
  Put<uint64_t>(v.size());
  for (double x : v) Put<double>(x);
}

void ByteReader::Need(size_t n) const {
  if (n > size_ - pos_) {
    throw FormatError("truncated: need " + std::to_string(n) + " bytes at offset " +
                      std::to_string(pos_) + " but only " + std::to_string(size_ - pos_) +
                      " remain");
  }
}

uint64_t ByteReader::GetCount(size_t element_size) {
  const auto n = Get<uint64_t>();
  if (element_size > 0 && n > remaining() / element_size) {
    throw FormatError("corrupt: a stored length of " + std::to_string(n) +
                      " elements exceeds the " + std::to_string(remaining()) + " bytes left");
  }
  return n;
}

std::string ByteReader::GetString() {
  const uint64_t n = GetCount(1);
  std::string s(reinterpret_cast<const char*>(data_ + pos_), n);
  pos_ += n;
  return s;
}

std::vector<uint8_t> ByteReader::GetBytes() {
  const uint64_t n = GetCount(1);
  std::vector<uint8_t> b(data_ + pos_, data_ + pos_ + n);
  pos_ += n;
  return b;
}

Vector ByteReader::GetVector() {
  const uint64_t n = GetCount(sizeof(double));
  Vector v(n);
  for (uint64_t i = 0; i < n; ++i) v[i] = Get<double>();
  return v;
}

Matrix ByteReader::GetMatrix() {
  const auto rows = Get<uint64_t>();
  const auto cols = Get<uint64_t>();
  if (cols != 0 && rows > remaining() / sizeof(double) / cols) {
    throw FormatError("corrupt: a stored " + std::to_string(rows) + " x " + std::to_string(cols) +
                      " matrix exceeds the bytes left");
  }
  Matrix m(rows, cols);
  for (uint64_t j = 0; j < cols; ++j)
    for (uint64_t i = 0; i < rows; ++i) m(i, j) = Get<double>();
  return m;
}

RowMatrix ByteReader::GetRowMatrix() {
  const auto rows = Get<uint64_t>();
  const auto cols = Get<uint64_t>();
  if (cols != 0 && rows > remaining() / sizeof(double) / cols) {
    throw FormatError("corrupt: a stored " + std::to_string(rows) + " x " + std::to_string(cols) +
                      " matrix exceeds the bytes left");
  }
  RowMatrix m(rows, cols);
  double* p = m.data();
  for (Eigen::Index i = 0; i < m.size(); ++i) p[i] = Get<double>();
  return m;
}

std::vector<int32_t> ByteReader::GetInts() {
  const uint64_t n = GetCount(sizeof(int32_t));
  std::vector<int32_t> v(n);
  for (auto& x : v) x = Get<int32_t>();
  return v;
}

std::vector<double> ByteReader::GetDoubles() {
  const uint64_t n = GetCount(sizeof(double));
  std::vector<double> v(n);
  for (auto& x : v) x = Get<double>();
  return v;
}

void ByteReader::ExpectEnd() const {
  if (pos_ != size_) {
    throw FormatError("corrupt: " + std::to_string(size_ - pos_) +
                      " unexpected trailing bytes at offset " + std::to_string(pos_));
  }
}

uint64_t Fnv1a64(const uint8_t* data, size_t size) {
  uint64_t h = 14695981039346656037ull;
  for (size_t i = 0; i < size; ++i) {
    h ^= data[i];
    h *= 1099511628211ull;
  }
  return h;
}

std::vector<uint8_t> FrameWithChecksum(const char (&magic)[8], uint32_t version, const std::vector<uint8_t>& payload,
                                       bool reserved_word) {
  ByteWriter file;
  for (char c : magic) file.Put<uint8_t>(static_cast<uint8_t>(c));
  file.Put<uint32_t>(version);
  if (reserved_word) file.Put<uint32_t>(0);
  file.Put<uint64_t>(payload.size());
  auto& bytes = file.mutable_bytes();
  bytes.insert(bytes.end(), payload.begin(), payload.end());
  file.Put<uint64_t>(Fnv1a64(bytes.data(), bytes.size()));
  return file.bytes();
}

FramePayload ReadFrame(const std::vector<uint8_t>& bytes, const char (&magic)[8], const std::string& what,
                       uint32_t version, const std::string& version_hint, bool reserved_word,
                       uint32_t oldest_version) {
  constexpr size_t kChecksumBytes = 8;
  const size_t header_bytes = reserved_word ? 8 + 4 + 4 + 8 : 8 + 4 + 8;  // magic, version, [reserved,] length
  if (bytes.size() < 8 || std::memcmp(bytes.data(), magic, 8) != 0) throw FormatError("not an EVB " + what + " (bad magic)");
  if (bytes.size() < header_bytes + kChecksumBytes)
    throw FormatError("truncated: " + std::to_string(bytes.size()) + " bytes is shorter than the header");
  ByteReader header(bytes.data(), header_bytes);
  header.Get<uint64_t>();  // magic
  const auto found = header.Get<uint32_t>();
  const uint32_t oldest = oldest_version == 0 ? version : oldest_version;
  if (found < oldest || found > version)
    throw FormatError(what + " format version " + std::to_string(found) + " is not supported (this build reads version " +
                      (oldest == version ? std::to_string(version)
                                         : std::to_string(oldest) + " to " + std::to_string(version)) +
                      ")" + version_hint);
  if (reserved_word) header.Get<uint32_t>();
  const auto length = header.Get<uint64_t>();
  // the length is checked against the buffer before any arithmetic with it can overflow
  if (length > bytes.size() - header_bytes - kChecksumBytes || bytes.size() != header_bytes + length + kChecksumBytes) {
    throw FormatError("truncated or padded: the header announces " + std::to_string(length) +
                      " payload bytes but the file holds " + std::to_string(bytes.size() - header_bytes) +
                      " after the header (payload plus 8 checksum bytes expected)");
  }
  const size_t body = header_bytes + static_cast<size_t>(length);
  uint64_t stored = 0;
  std::memcpy(&stored, bytes.data() + body, kChecksumBytes);
  if (stored != Fnv1a64(bytes.data(), body)) throw FormatError("corrupted: checksum mismatch");
  FramePayload frame;
  frame.data = bytes.data() + header_bytes;
  frame.size = static_cast<size_t>(length);
  frame.version = found;
  return frame;
}

}  // namespace evb
