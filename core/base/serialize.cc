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

std::vector<uint8_t> FrameWithChecksum(const char (&magic)[8], uint32_t version, const std::vector<uint8_t>& payload) {
  ByteWriter file;
  for (char c : magic) file.Put<uint8_t>(static_cast<uint8_t>(c));
  file.Put<uint32_t>(version);
  file.Put<uint32_t>(0);
  file.Put<uint64_t>(payload.size());
  auto& bytes = file.mutable_bytes();
  bytes.insert(bytes.end(), payload.begin(), payload.end());
  file.Put<uint64_t>(Fnv1a64(bytes.data(), bytes.size()));
  return file.bytes();
}

}  // namespace evb
