#pragma once

#include <cstdint>

namespace evb::protocol {

/// Walks lcm-gen's big-endian encoding of a message without allocating, so a decoder can check
/// every length field against the bytes left before lcm-gen's decode sizes an array from it.
/// Each method returns false (and the walk should stop) when the field does not fit.
class LcmLayoutWalker {
 public:
  LcmLayoutWalker(const uint8_t* data, int64_t size) : data_(data), size_(size) {}
  /// n fixed bytes (scalars, the 8-byte type fingerprint).
  bool Skip(int64_t n) {
    if (n < 0 || n > size_ - pos_) return false;
    pos_ += n;
    return true;
  }
  /// An int32 field, read.
  bool Int32(int32_t* out) {
    if (size_ - pos_ < 4) return false;
    const uint8_t* p = data_ + pos_;
    *out =
        static_cast<int32_t>((uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3]);
    pos_ += 4;
    return true;
  }
  /// An lcm string: int32 length including the NUL, then the bytes.
  bool String() {
    int32_t len = 0;
    return Int32(&len) && len >= 1 && Skip(len);
  }
  /// An int32 size field directly followed by its array of element_bytes per element; the
  /// count is stored in *count when given.
  bool Array(int element_bytes, int32_t* count = nullptr) {
    int32_t n = 0;
    if (!Int32(&n) || n < 0 || !Skip(int64_t{n} * element_bytes)) return false;
    if (count) *count = n;
    return true;
  }
  /// Bytes walked so far.
  int64_t position() const { return pos_; }

 private:
  const uint8_t* data_;
  int64_t size_;
  int64_t pos_ = 0;
};

}  // namespace evb::protocol
