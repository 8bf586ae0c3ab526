#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

namespace evb::protocol {

/// Walks lcm-gen's big-endian encoding of a message without allocating, so a decoder can check
/// every length field against the bytes left before lcm-gen's decode sizes an array from it.
/// Each method returns false (and the walk should stop) when the field does not fit.
class LcmLayoutWalker {
 public:
  LcmLayoutWalker(const uint8_t* data, int64_t size) : data_(data), size_(size) {}
  /// n fixed bytes (scalars, the 8-byte type fingerprint).
  bool Skip(int64_t n) { return Take(n) != nullptr; }
  /// The next n bytes, or null when fewer are left (or n is negative).
  const uint8_t* Take(int64_t n) {
    if (n < 0 || n > size_ - pos_) return nullptr;
    const uint8_t* p = data_ + pos_;
    pos_ += n;
    return p;
  }
  /// An lcm string: int32 length including the NUL, then the bytes.
  bool String() {
    const uint8_t* p = Take(4);
    if (p == nullptr) return false;
    const auto len =
        static_cast<int32_t>((uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3]);
    return len >= 1 && Skip(len);
  }
  /// Bytes walked so far.
  int64_t position() const { return pos_; }

 private:
  const uint8_t* data_;
  int64_t size_;
  int64_t pos_ = 0;
};

/// One field of an lcm-gen message, in the order of its .lcm file: how to walk it (checked, into a
/// scratch message that keeps the scalars read so far, so an array finds its size field) and how
/// to encode it. Built by EVB_LCM_SCALAR / EVB_LCM_STRING / EVB_LCM_ARRAY / EVB_LCM_STRUCTS, which
/// take each field's wire size from its member's C++ type; a message's list is its
/// LcmLayoutOf specialisation (protocol/message_layouts.h).
template <typename Message>
struct LcmField {
  const char* name;
  const void* id;  ///< &kLcmFieldId<member pointer>: names the member for LcmFieldOffset
  bool (*walk)(LcmLayoutWalker& walker, Message& scratch);
  void (*encode)(const Message& message, std::vector<uint8_t>* out);
};

/// The fields of Message, specialised per message type with `static constexpr LcmField<Message>
/// kFields[]`.
template <typename Message>
struct LcmLayoutOf;

/// A unique address per member pointer (an inline variable has one definition program-wide).
template <auto Member>
inline constexpr char kLcmFieldId = 0;

namespace lcm_layout_detail {

template <typename T>
struct MemberPointer;
template <typename C, typename T>
struct MemberPointer<T C::*> {
  using Class = C;
  using Type = T;
};
template <auto Member>
using ClassOf = typename MemberPointer<decltype(Member)>::Class;
template <auto Member>
using TypeOf = typename MemberPointer<decltype(Member)>::Type;

// lcm's primitives: big-endian, as many bytes as the C++ type (boolean and byte are one)
template <typename T>
T GetBig(const uint8_t* p) {
  static_assert(std::is_arithmetic_v<T>);
  uint64_t bits = 0;
  for (size_t k = 0; k < sizeof(T); ++k) bits = (bits << 8) | p[k];
  if constexpr (std::is_same_v<T, bool>) {
    return bits != 0;
  } else if constexpr (std::is_floating_point_v<T>) {
    T v;
    if constexpr (sizeof(T) == 8) {
      std::memcpy(&v, &bits, 8);
    } else {
      const auto b32 = static_cast<uint32_t>(bits);
      std::memcpy(&v, &b32, 4);
    }
    return v;
  } else {
    return static_cast<T>(bits);
  }
}

template <typename T>
void PutBig(T v, std::vector<uint8_t>* out) {
  static_assert(std::is_arithmetic_v<T>);
  uint64_t bits = 0;
  if constexpr (std::is_floating_point_v<T> && sizeof(T) == 8) {
    std::memcpy(&bits, &v, 8);
  } else if constexpr (std::is_floating_point_v<T>) {
    uint32_t b32;
    std::memcpy(&b32, &v, 4);
    bits = b32;
  } else {
    bits = static_cast<uint64_t>(v);
  }
  for (size_t k = 0; k < sizeof(T); ++k)
    out->push_back(static_cast<uint8_t>(bits >> (8 * (sizeof(T) - 1 - k))));
}

inline void PutString(const std::string& s, std::vector<uint8_t>* out) {
  PutBig(static_cast<int32_t>(s.size() + 1), out);
  out->insert(out->end(), s.begin(), s.end());
  out->push_back(0);
}

}  // namespace lcm_layout_detail

/// Walks every field of Message (after the fingerprint) into scratch; on failure returns false
/// and names the field that does not fit in *failed.
template <typename Message>
bool LcmWalk(LcmLayoutWalker& walker, Message& scratch, const char** failed = nullptr) {
  for (const LcmField<Message>& f : LcmLayoutOf<Message>::kFields)
    if (!f.walk(walker, scratch)) {
      if (failed) *failed = f.name;
      return false;
    }
  return true;
}

/// Message encoded from its layout, fingerprint included: equal to lcm-gen's encode exactly when
/// the layout lists the fields in the .lcm order with their types (the tests hold it to that).
template <typename Message>
std::vector<uint8_t> LcmLayoutEncode(const Message& message) {
  std::vector<uint8_t> out;
  lcm_layout_detail::PutBig(static_cast<int64_t>(Message::getHash()), &out);
  for (const LcmField<Message>& f : LcmLayoutOf<Message>::kFields) f.encode(message, &out);
  return out;
}

/// Where the top-level field Member starts in an encoding of its message (fingerprint
/// included), found by walking the fields before it; nullopt if they do not fit.
template <auto Member>
std::optional<size_t> LcmFieldOffset(const uint8_t* bytes, size_t size) {
  using Message = lcm_layout_detail::ClassOf<Member>;
  LcmLayoutWalker w(bytes, static_cast<int64_t>(size));
  if (!w.Skip(8)) return std::nullopt;
  Message scratch{};
  for (const LcmField<Message>& f : LcmLayoutOf<Message>::kFields) {
    if (f.id == &kLcmFieldId<Member>) return static_cast<size_t>(w.position());
    if (!f.walk(w, scratch)) return std::nullopt;
  }
  return std::nullopt;
}

/// Overwrites the scalar field Member in an encoding of its message with value (e.g. a resend's
/// new send time). Returns false when the encoding is too short to hold it.
template <auto Member>
bool LcmPatchScalar(std::vector<uint8_t>* bytes, lcm_layout_detail::TypeOf<Member> value) {
  const std::optional<size_t> at = LcmFieldOffset<Member>(bytes->data(), bytes->size());
  using T = lcm_layout_detail::TypeOf<Member>;
  if (!at || *at + sizeof(T) > bytes->size()) return false;
  std::vector<uint8_t> encoded;
  lcm_layout_detail::PutBig(value, &encoded);
  std::memcpy(bytes->data() + *at, encoded.data(), sizeof(T));
  return true;
}

/// A scalar field (int8_t .. int64_t, float, double, bool).
template <auto Member>
constexpr LcmField<lcm_layout_detail::ClassOf<Member>> LcmScalar(const char* name) {
  using M = lcm_layout_detail::ClassOf<Member>;
  using T = lcm_layout_detail::TypeOf<Member>;
  static_assert(std::is_arithmetic_v<T>, "LcmScalar needs a primitive member");
  return {name, &kLcmFieldId<Member>,
          [](LcmLayoutWalker& w, M& s) {
            const uint8_t* p = w.Take(sizeof(T));
            if (p == nullptr) return false;
            s.*Member = lcm_layout_detail::GetBig<T>(p);
            return true;
          },
          [](const M& m, std::vector<uint8_t>* out) { lcm_layout_detail::PutBig(m.*Member, out); }};
}

/// A string field (skipped by the walk: nothing is allocated).
template <auto Member>
constexpr LcmField<lcm_layout_detail::ClassOf<Member>> LcmString(const char* name) {
  using M = lcm_layout_detail::ClassOf<Member>;
  static_assert(std::is_same_v<lcm_layout_detail::TypeOf<Member>, std::string>);
  return {name, &kLcmFieldId<Member>, [](LcmLayoutWalker& w, M&) { return w.String(); },
          [](const M& m, std::vector<uint8_t>* out) { lcm_layout_detail::PutString(m.*Member, out); }};
}

/// An array of primitives whose length is the earlier int32 field Count: the walk checks that
/// the length is non-negative and the elements fit in the bytes left.
template <auto Member, auto Count>
constexpr LcmField<lcm_layout_detail::ClassOf<Member>> LcmArray(const char* name) {
  using M = lcm_layout_detail::ClassOf<Member>;
  using E = typename lcm_layout_detail::TypeOf<Member>::value_type;
  static_assert(std::is_arithmetic_v<E>, "LcmArray needs an array of primitives");
  static_assert(std::is_same_v<lcm_layout_detail::ClassOf<Count>, M>);
  return {name, &kLcmFieldId<Member>,
          [](LcmLayoutWalker& w, M& s) {
            const int64_t n = s.*Count;
            return n >= 0 && w.Skip(n * static_cast<int64_t>(sizeof(E)));
          },
          [](const M& m, std::vector<uint8_t>* out) {
            for (int64_t i = 0; i < static_cast<int64_t>(m.*Count); ++i)
              lcm_layout_detail::PutBig((m.*Member).at(static_cast<size_t>(i)), out);
          }};
}

/// An array of nested lcm structs (each walked by its own layout) whose length is the earlier
/// int32 field Count.
template <auto Member, auto Count>
constexpr LcmField<lcm_layout_detail::ClassOf<Member>> LcmStructs(const char* name) {
  using M = lcm_layout_detail::ClassOf<Member>;
  using E = typename lcm_layout_detail::TypeOf<Member>::value_type;
  static_assert(std::is_same_v<lcm_layout_detail::ClassOf<Count>, M>);
  return {name, &kLcmFieldId<Member>,
          [](LcmLayoutWalker& w, M& s) {
            const int64_t n = s.*Count;
            if (n < 0) return false;
            E element{};
            for (int64_t i = 0; i < n; ++i)
              if (!LcmWalk(w, element)) return false;
            return true;
          },
          [](const M& m, std::vector<uint8_t>* out) {
            for (int64_t i = 0; i < static_cast<int64_t>(m.*Count); ++i)
              for (const auto& f : LcmLayoutOf<E>::kFields)
                f.encode((m.*Member).at(static_cast<size_t>(i)), out);
          }};
}

}  // namespace evb::protocol

/// Layout entries named after their member (Message is the enclosing message type).
#define EVB_LCM_SCALAR(Message, field) ::evb::protocol::LcmScalar<&Message::field>(#field)
#define EVB_LCM_STRING(Message, field) ::evb::protocol::LcmString<&Message::field>(#field)
#define EVB_LCM_ARRAY(Message, field, count) \
  ::evb::protocol::LcmArray<&Message::field, &Message::count>(#field)
#define EVB_LCM_STRUCTS(Message, field, count) \
  ::evb::protocol::LcmStructs<&Message::field, &Message::count>(#field)
