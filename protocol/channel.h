#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/base/check.h"
#include "protocol/auth.h"
#include "protocol/decoders.h"
#include "protocol/publisher.h"

namespace evb::protocol {

/// lcm-gen's encoding of a message, fingerprint included.
template <typename Message>
std::vector<uint8_t> Encode(const Message& message) {
  std::vector<uint8_t> bytes(static_cast<size_t>(message.getEncodedSize()));
  message.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

/// How a channel seals and checks, and the largest message it decodes.
struct ChannelOptions {
  /// With a key, everything published is sealed with it (afresh at every publication) and only
  /// messages sealed with it, within auth_window of this host's clock and not replayed, are
  /// decoded (docs/security.md). Without one, nothing is sealed and a sealed message is refused
  /// as sealed_but_no_key.
  std::shared_ptr<const AuthKey> auth_key;
  std::chrono::milliseconds auth_window{10000};
  int64_t max_bytes = kMaxMessageBytes;
};

/// Options with a key (null: none), its replay window and a cap.
inline ChannelOptions KeyedOptions(std::shared_ptr<const AuthKey> key, std::chrono::milliseconds window,
                                   int64_t max_bytes = kMaxMessageBytes) {
  ChannelOptions o;
  o.auth_key = std::move(key);
  o.auth_window = window;
  o.max_bytes = max_bytes;
  return o;
}

/// Why a received message did not reach the handler (or how the handler ended).
enum class RejectKind : uint8_t {
  kAuth,     ///< refused by authentication (Rejection::auth says why)
  kDecode,   ///< not a valid message of the channel's type (checked_decode.h)
  kHandler,  ///< the handler threw; the exception stopped at the channel
};
/// "auth", "decode", "handler".
const char* RejectKindName(RejectKind kind);

/// One refused message, for an endpoint's log line.
struct Rejection {
  RejectKind kind = RejectKind::kDecode;
  AuthError auth = AuthError::kNone;  ///< kAuth: why
  int64_t count = 0;                  ///< messages refused this way on this channel, this one included
  size_t bytes = 0;                   ///< the message's size as received
  /// kAuth: AuthErrorName + AuthErrorHint; kDecode: the decoder's reason; kHandler: what().
  std::string detail;
};

/// What a channel received (monotonic).
struct ChannelCounters {
  int64_t received = 0;           ///< messages on the channel, refused ones included
  int64_t delivered = 0;          ///< decoded and handed to the handler
  int64_t auth_rejected = 0;      ///< refused by authentication, any AuthError
  int64_t sealed_but_no_key = 0;  ///< of those: sealed while this end has no key
  int64_t decode_errors = 0;      ///< not a valid message
  int64_t handler_errors = 0;     ///< the handler threw
};

/// One typed, optionally authenticated LCM channel of Message, an lcm-gen type with a checked
/// decoder (decoders.h). Publishing encodes and, with a key, seals. Receiving, after Subscribe,
/// runs one path for every endpoint: open the envelope (OpenIfKeyed), decode checked, count, and
/// hand the message to the handler; a refused message goes to the reject hook instead (counted
/// by kind). Nothing thrown by the handler or the hook unwinds into LCM's C callback.
///
/// The channel owns no thread: whoever pumps the LCM instance (handle / handleTimeout) runs the
/// handler, so over memq:// a test pumps one instance from one thread; Receive feeds bytes to the
/// receive path directly.
///
/// Threading: Subscribe / Unsubscribe from the owner while nobody pumps; Publish and counters()
/// from any thread; the handler and hook on the pumping thread.
template <typename Message>
class Channel {
 public:
  using Handler = std::function<void(Message&&)>;
  using RejectHook = std::function<void(const Rejection&)>;

  /// A channel named `name` on lcm, which must outlive it (name may be empty when every
  /// publication names its channel and nothing subscribes).
  Channel(lcm::LCM& lcm, std::string name, ChannelOptions options = {})
      : lcm_(&lcm), name_(std::move(name)), options_(std::move(options)) {
    SetUpSealing();
  }
  /// A channel that only publishes, through publisher (which must outlive it); Subscribe on it
  /// is a bug. Receive still works (a receiver that reads its socket itself feeds it).
  Channel(Publisher& publisher, std::string name, ChannelOptions options = {})
      : publisher_(&publisher), name_(std::move(name)), options_(std::move(options)) {
    SetUpSealing();
  }
  ~Channel() { Unsubscribe(); }
  Channel(const Channel&) = delete;
  Channel& operator=(const Channel&) = delete;

  const std::string& name() const { return name_; }
  /// Whether publications are sealed (and only sealed messages accepted).
  bool keyed() const { return sealer_ != nullptr; }

  /// Publishes message on this channel (or on `channel`); returns the publish result (0: sent, as LCM's).
  int Publish(const Message& message) { return PublishEncoded(name_, Encode(message)); }
  int Publish(const std::string& channel, const Message& message) {
    return PublishEncoded(channel, Encode(message));
  }
  /// Publishes an encoding of a Message (e.g. a cached one), sealed now when keyed.
  int PublishEncoded(const std::vector<uint8_t>& encoded) { return PublishEncoded(name_, encoded); }
  int PublishEncoded(const std::string& channel, const std::vector<uint8_t>& encoded) {
    if (!sealer_) return Send(channel, encoded);
    return Send(channel, sealer_->Seal(encoded.data(), encoded.size(), AuthNowMicros()));
  }

  /// Starts receiving: every valid message goes to handler, every refused one to on_reject
  /// (optional). queue_capacity >= 0 sets LCM's queue for the subscription (0: unbounded, for
  /// endpoints that bound their work themselves rather than let LCM drop silently).
  void Subscribe(Handler handler, RejectHook on_reject = {}, int queue_capacity = -1) {
    EVB_DEMAND(lcm_ != nullptr);  // a publishing channel has nothing to subscribe on
    Unsubscribe();
    SetHandler(std::move(handler), std::move(on_reject));
    subscription_ = lcm_->subscribe(name_, &Channel::OnMessage, this);
    if (queue_capacity >= 0) subscription_->setQueueCapacity(queue_capacity);
  }
  /// Sets the handler (and reject hook) for messages fed to Receive without a subscription (a
  /// receiver that reads its socket itself: protocol/udpm_receiver.h).
  void SetHandler(Handler handler, RejectHook on_reject = {}) {
    handler_ = std::move(handler);
    on_reject_ = std::move(on_reject);
  }
  void Unsubscribe() {
    if (subscription_) lcm_->unsubscribe(subscription_);
    subscription_ = nullptr;
  }

  /// The receive path for one message as LCM delivers it; never throws.
  void Receive(const void* data, size_t size) noexcept {
    try {
      ReceiveUnguarded(data, size);
    } catch (const std::exception& e) {
      Reject(RejectKind::kHandler, AuthError::kNone, handler_errors_, size, e.what());
    } catch (...) {
      Reject(RejectKind::kHandler, AuthError::kNone, handler_errors_, size, "an exception of unknown type");
    }
  }

  ChannelCounters counters() const {
    ChannelCounters c;
    c.received = received_;
    c.delivered = delivered_;
    c.auth_rejected = auth_rejected_;
    c.sealed_but_no_key = sealed_but_no_key_;
    c.decode_errors = decode_errors_;
    c.handler_errors = handler_errors_;
    return c;
  }

 private:
  void SetUpSealing() {
    if (options_.auth_key) {
      sealer_ = std::make_unique<AuthSealer>(*options_.auth_key);
      verifier_ = std::make_unique<AuthVerifier>(*options_.auth_key, options_.auth_window);
    }
  }
  int Send(const std::string& channel, const std::vector<uint8_t>& bytes) {
    if (publisher_) return publisher_->Publish(channel, bytes.data(), bytes.size());
    return lcm_->publish(channel, bytes.data(), static_cast<unsigned>(bytes.size()));
  }

  void OnMessage(const lcm::ReceiveBuffer* buffer, const std::string& /*channel*/) {
    Receive(buffer->data, buffer->data_size);
  }

  void ReceiveUnguarded(const void* data, size_t size) {
    ++received_;
    const auto* bytes = static_cast<const uint8_t*>(data);
    size_t message_size = size;
    if (const AuthError a = OpenIfKeyed(verifier_.get(), &bytes, &message_size); a != AuthError::kNone) {
      if (a == AuthError::kNoKey) ++sealed_but_no_key_;
      Reject(RejectKind::kAuth, a, auth_rejected_, size, std::string(AuthErrorName(a)) + AuthErrorHint(a));
      return;
    }
    std::string error;
    std::optional<Message> message =
        Decode<Message>(bytes, static_cast<int64_t>(message_size), options_.max_bytes, &error);
    if (!message) {
      Reject(RejectKind::kDecode, AuthError::kNone, decode_errors_, size, error);
      return;
    }
    ++delivered_;
    if (handler_) handler_(std::move(*message));
  }

  // counts, then tells the hook; a throwing hook is dropped (it runs inside LCM's callback)
  void Reject(RejectKind kind, AuthError auth, std::atomic<int64_t>& counter, size_t bytes,
              std::string detail) noexcept {
    const int64_t count = ++counter;
    if (!on_reject_) return;
    try {
      Rejection r;
      r.kind = kind;
      r.auth = auth;
      r.count = count;
      r.bytes = bytes;
      r.detail = std::move(detail);
      on_reject_(r);
    } catch (...) {
    }
  }

  lcm::LCM* lcm_ = nullptr;         // publishes and subscribes, or
  Publisher* publisher_ = nullptr;  // only publishes
  std::string name_;
  ChannelOptions options_;
  std::unique_ptr<AuthSealer> sealer_;      // with options_.auth_key
  std::unique_ptr<AuthVerifier> verifier_;  // with options_.auth_key
  lcm::Subscription* subscription_ = nullptr;
  Handler handler_;
  RejectHook on_reject_;
  std::atomic<int64_t> received_{0}, delivered_{0}, auth_rejected_{0}, sealed_but_no_key_{0},
      decode_errors_{0}, handler_errors_{0};
};

}  // namespace evb::protocol
