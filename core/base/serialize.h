#pragma once

#include <bit>
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include "core/base/check.h"
#include "core/base/types.h"

namespace evb {

/// Appends little-endian scalars, strings and matrices to a byte buffer (model payloads).
class ByteWriter {
 public:
  template <typename T>
  void Put(T value) {
    static_assert(std::is_arithmetic_v<T>);
    static_assert(std::endian::native == std::endian::little, "EVB model files assume little-endian hosts");
    const size_t at = bytes_.size();
    bytes_.resize(at + sizeof(T));
    std::memcpy(bytes_.data() + at, &value, sizeof(T));
  }
  void PutString(const std::string& s);
  void PutBytes(const std::vector<uint8_t>& b);
  void PutVector(const Vector& v);
  void PutMatrix(const Matrix& m);
  void PutRowMatrix(const RowMatrix& m);
  void PutInts(const std::vector<int32_t>& v);
  void PutDoubles(const std::vector<double>& v);

  const std::vector<uint8_t>& bytes() const { return bytes_; }
  std::vector<uint8_t>& mutable_bytes() { return bytes_; }

 private:
  std::vector<uint8_t> bytes_;
};

/// Reads what ByteWriter wrote; every read is bounds-checked and throws FormatError when the
/// buffer is too short or a size is implausible.
class ByteReader {
 public:
  ByteReader(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  explicit ByteReader(const std::vector<uint8_t>& b) : ByteReader(b.data(), b.size()) {}

  template <typename T>
  T Get() {
    static_assert(std::is_arithmetic_v<T>);
    Need(sizeof(T));
    T value;
    std::memcpy(&value, data_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return value;
  }
  std::string GetString();
  std::vector<uint8_t> GetBytes();
  Vector GetVector();
  Matrix GetMatrix();
  RowMatrix GetRowMatrix();
  std::vector<int32_t> GetInts();
  std::vector<double> GetDoubles();

  size_t position() const { return pos_; }
  size_t remaining() const { return size_ - pos_; }
  /// Throws unless every byte was consumed.
  void ExpectEnd() const;

 private:
  void Need(size_t n) const;
  uint64_t GetCount(size_t element_size);
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
};

/// FNV-1a 64-bit hash, the model file checksum.
uint64_t Fnv1a64(const uint8_t* data, size_t size);

/// The file frame of model files and RL checkpoints: the 8-byte magic, a uint32 version, a
/// reserved uint32 zero, the uint64 payload length, the payload, then the FNV-1a 64 checksum of
/// everything before it.
/// `reserved_word` false leaves the reserved uint32 out (the actor files' older header).
std::vector<uint8_t> FrameWithChecksum(const char (&magic)[8], uint32_t version, const std::vector<uint8_t>& payload,
                                       bool reserved_word = true);

/// A frame's payload, checked: a view into the buffer given to ReadFrame.
struct FramePayload {
  const uint8_t* data = nullptr;
  size_t size = 0;
  uint32_t version = 0;  ///< the frame's format version (between oldest_version and version)
};

/// The reader of FrameWithChecksum's frames. Checks, each a FormatError naming the problem: the
/// magic ("not an EVB <what> (bad magic)"), the header, the version ("<what> format version V
/// is not supported (this build reads version W)" + version_hint; before the checksum, so a file
/// of another format version is named as such), the length against the buffer (truncated or
/// padded) and the checksum.
FramePayload ReadFrame(const std::vector<uint8_t>& bytes, const char (&magic)[8], const std::string& what,
                       uint32_t version, const std::string& version_hint = "", bool reserved_word = true,
                       uint32_t oldest_version = 0);

}  // namespace evb
