// RewardClient and status: scoring through a running reward_server from Python, and its status.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <chrono>
#include <future>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <optional>
#include <string>

#include "client/reward_client.h"
#include "client/status_json.h"
#include "core/base/check.h"
#include "evblcm/server_status.hpp"
#include "protocol/auth.h"
#include "protocol/channel.h"
#include "protocol/endpoints.h"
#include "python/bindings/arrays.h"
#include "python/bindings/bindings.h"

namespace py = pybind11;

namespace evb::python {

namespace {
// waits are cut into slices this long so Ctrl-C (a pending signal) is seen between them
constexpr std::chrono::milliseconds kWaitSlice{50};

// true on the client's reply thread while it completes a score_async future: the future's done
// callbacks run there, and a blocking score or close from one would wait for that very thread
thread_local bool completing_future = false;

void RefuseOnReplyThread(const char* what) {
  EVB_THROW_UNLESS(!completing_future, what << " from a score_async future's callback would wait for the thread "
                                               "running it; do it outside the callback");
}

std::shared_ptr<const protocol::AuthKey> KeyFrom(const std::optional<std::string>& auth_key_file) {
  if (!auth_key_file || auth_key_file->empty()) return nullptr;
  return std::make_shared<const protocol::AuthKey>(protocol::AuthKey::FromFile(*auth_key_file));
}

// the Python exception for a failed request, with the client's message (as reward_client prints
// it after "error: batch k of n: ")
[[noreturn]] void RaiseFor(const client::ScoreResult& r) {
  const std::string message = std::string(client::ScoreStatusName(r.status)) + ": " + r.error;
  switch (r.status) {
    case client::ScoreStatus::kDeadlineExceeded:
      PyErr_SetString(PyExc_TimeoutError, message.c_str());
      break;
    case client::ScoreStatus::kBadRequest:
    case client::ScoreStatus::kTooLarge:
    case client::ScoreStatus::kInvalidArgument:
      PyErr_SetString(PyExc_ValueError, message.c_str());
      break;
    case client::ScoreStatus::kUnknownModel:
      PyErr_SetString(PyExc_LookupError, message.c_str());
      break;
    default:
      PyErr_SetString(PyExc_RuntimeError, message.c_str());
  }
  throw py::error_already_set();
}

// the exception object for a failed request (for a Future's set_exception)
py::object ExceptionFor(const client::ScoreResult& r) {
  try {
    RaiseFor(r);
  } catch (py::error_already_set& e) {
    return e.value();
  }
}

// waits on a future with the GIL released, in slices; a pending signal's exception (Ctrl-C:
// KeyboardInterrupt) is raised between slices
template <typename T>
T WaitInterruptibly(std::future<T>& future) {
  for (;;) {
    std::future_status state;
    {
      py::gil_scoped_release unlocked;
      state = future.wait_for(kWaitSlice);
    }
    if (state == std::future_status::ready) return future.get();
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();
  }
}

std::optional<std::chrono::milliseconds> DeadlineOf(const std::optional<long long>& deadline_ms) {
  if (!deadline_ms) return std::nullopt;
  EVB_THROW_UNLESS(*deadline_ms > 0, "deadline_ms must be positive, got " << *deadline_ms);
  return std::chrono::milliseconds(*deadline_ms);
}

// one RewardClient owned by Python; closed (its thread joined) without the GIL, because its
// thread may be waiting for the GIL to complete a score_async future
class PythonClient {
 public:
  explicit PythonClient(client::ClientConfig config) {
    py::gil_scoped_release unlocked;
    client_ = std::make_unique<client::RewardClient>(std::move(config));
  }
  ~PythonClient() {
    // the last reference dropped inside a future's callback, on the client's own reply thread:
    // that thread cannot join itself, so the client is left running rather than crash the process
    if (completing_future) {
      (void)client_.release();
      return;
    }
    Close();
  }

  void Close() {
    if (!client_) return;
    RefuseOnReplyThread("close()");
    std::unique_ptr<client::RewardClient> closing = std::move(client_);
    if (PyGILState_Check()) {
      py::gil_scoped_release unlocked;
      closing.reset();
    } else {
      closing.reset();
    }
  }

  client::RewardClient& get() {
    EVB_THROW_UNLESS(client_ != nullptr, "the RewardClient is closed");
    return *client_;
  }

  py::tuple Score(const std::string& model, const py::handle& obs, const py::handle& act,
                  const std::optional<long long>& deadline_ms) {
    RefuseOnReplyThread("score()");
    const RowsView obs_rows(obs, "obs"), act_rows(act, "act");
    const auto deadline = DeadlineOf(deadline_ms);
    client::RewardClient& c = get();
    std::future<client::ScoreResult> future;
    {
      // may wait for an in-flight slot (within the deadline); the rows are encoded before it returns
      py::gil_scoped_release unlocked;
      future = c.ScoreAsync(model, obs_rows.rows(), act_rows.rows(), deadline);
    }
    const client::ScoreResult r = WaitInterruptibly(future);
    if (!r.ok()) RaiseFor(r);
    return py::make_tuple(ToNumpy(r.omega), ToNumpy(r.reward));
  }

  // a concurrent.futures.Future completed from the client's thread
  py::object ScoreAsync(const std::string& model, const py::handle& obs, const py::handle& act,
                        const std::optional<long long>& deadline_ms) {
    const RowsView obs_rows(obs, "obs"), act_rows(act, "act");
    const auto deadline = DeadlineOf(deadline_ms);
    client::RewardClient& c = get();
    py::object future = py::module_::import("concurrent.futures").attr("Future")();
    // owned by the callback, which runs exactly once; freed there under the GIL
    auto* held = new py::object(future);
    auto done = [held](client::ScoreResult r) {
      py::gil_scoped_acquire locked;
      completing_future = true;
      try {
        if (r.ok())
          held->attr("set_result")(py::make_tuple(ToNumpy(r.omega), ToNumpy(r.reward)));
        else
          held->attr("set_exception")(ExceptionFor(r));
      } catch (py::error_already_set&) {
        // the future was cancelled by its owner: nobody waits for the result
      }
      completing_future = false;
      delete held;
    };
    py::gil_scoped_release unlocked;
    c.ScoreAsync(model, obs_rows.rows(), act_rows.rows(), std::move(done), deadline);
    return future;
  }

  py::dict Stats() {
    const client::ClientStats s = get().stats();
    py::dict d;
    d["sent"] = s.sent;
    d["resent"] = s.resent;
    d["replies"] = s.replies;
    d["stale_replies"] = s.stale_replies;
    d["malformed_replies"] = s.malformed_replies;
    d["overloaded"] = s.overloaded;
    d["deadline_exceeded"] = s.deadline_exceeded;
    d["auth_rejected"] = s.auth_rejected;
    d["rto_ms"] = s.rto_ms;
    return d;
  }

 private:
  std::unique_ptr<client::RewardClient> client_;
};

std::unique_ptr<PythonClient> MakeClient(const std::optional<std::string>& lcm_url,
                                         const std::optional<std::string>& reply_lcm_url, long long deadline_ms,
                                         const std::optional<std::string>& auth_key_file,
                                         const std::optional<std::string>& client_id, int max_in_flight,
                                         long long retry_ms, const std::string& request_channel,
                                         const std::string& reply_prefix, long long auth_window_ms, int reply_port,
                                         const std::string& reply_group, bool float32_rows) {
  EVB_THROW_UNLESS(deadline_ms > 0, "deadline_ms must be positive, got " << deadline_ms);
  EVB_THROW_UNLESS(retry_ms > 0, "retry_ms must be positive, got " << retry_ms);
  EVB_THROW_UNLESS(auth_window_ms > 0, "--auth-window-ms must be positive");
  client::ClientConfig config;
  config.lcm_url = lcm_url.value_or("");
  config.reply_lcm_url = reply_lcm_url.value_or("");
  config.request_channel = request_channel;
  config.reply_prefix = reply_prefix;
  config.client_id = client_id.value_or("");
  config.max_in_flight = max_in_flight;
  config.deadline = std::chrono::milliseconds(deadline_ms);
  config.retry_interval = std::chrono::milliseconds(retry_ms);
  if (config.max_retry_interval < config.retry_interval) config.max_retry_interval = config.retry_interval;
  config.auth_window = std::chrono::milliseconds(auth_window_ms);
  config.auth_key = KeyFrom(auth_key_file);
  config.reply_port = reply_port;
  config.reply_group = reply_group;
  config.float32_rows = float32_rows;
  return std::make_unique<PythonClient>(std::move(config));
}

// a JSON value as Python objects (doubles exact: no text in between)
py::object ToPython(const cli::Json& j) {
  if (j.is_object()) {
    py::dict d;
    for (const auto& [key, value] : j.items()) d[py::str(key)] = ToPython(value);
    return d;
  }
  if (j.is_array()) {
    py::list l;
    for (const auto& value : j) l.append(ToPython(value));
    return l;
  }
  if (j.is_string()) return py::str(j.get<std::string>());
  if (j.is_boolean()) return py::bool_(j.get<bool>());
  if (j.is_number_integer()) return py::int_(j.get<int64_t>());
  if (j.is_number_float()) return py::float_(j.get<double>());
  return py::none();
}

// reward_status --json's object, the same fields (client/status_json.h)
py::dict StatusDict(const evblcm::server_status& s) { return ToPython(client::StatusObject(s)).cast<py::dict>(); }

py::dict Status(const std::optional<std::string>& lcm_url, const std::optional<std::string>& reply_lcm_url,
                long long timeout_ms, const std::string& channel, const std::optional<std::string>& auth_key_file) {
  EVB_THROW_UNLESS(timeout_ms > 0, "--timeout-ms must be positive, got " << timeout_ms);
  const std::string url = protocol::ResolveLcmUrl(lcm_url.value_or(""));
  const std::string reply_url = reply_lcm_url.value_or(protocol::ReplyUrlFor(url));
  lcm::LCM lcm(reply_url);
  EVB_THROW_UNLESS(lcm.good(), protocol::LcmOpenError(reply_url));
  protocol::ChannelOptions options;
  options.auth_key = KeyFrom(auth_key_file);
  protocol::Channel<evblcm::server_status> status(lcm, channel, options);
  std::optional<evblcm::server_status> latest;
  int malformed = 0;
  std::string last_problem;
  status.Subscribe([&](evblcm::server_status&& s) { latest = std::move(s); },
                   [&](const protocol::Rejection& r) {
                     ++malformed;
                     last_problem = r.detail;
                   });
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (!latest && std::chrono::steady_clock::now() < give_up) {
    {
      py::gil_scoped_release unlocked;
      lcm.handleTimeout(static_cast<int>(kWaitSlice.count()));
    }
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();
  }
  if (!latest) {
    std::string message = "no server_status on " + channel + " at " + reply_url + " within " +
                          std::to_string(timeout_ms) +
                          " ms (is reward_server running with the same --lcm-url and --status-channel?)";
    if (malformed > 0)
      message += "; " + std::to_string(malformed) + " malformed message(s) on that channel; last: " + last_problem;
    PyErr_SetString(PyExc_TimeoutError, message.c_str());
    throw py::error_already_set();
  }
  return StatusDict(*latest);
}
}  // namespace

void BindClient(py::module_& m) {
  py::class_<PythonClient>(m, "RewardClient",
                           "A client of reward_server (the C++ RewardClient: deadlines, retries, bounded "
                           "in-flight requests).")
      .def(py::init(&MakeClient), py::arg("lcm_url") = py::none(), py::arg("reply_lcm_url") = py::none(),
           py::kw_only(), py::arg("deadline_ms") = 30000, py::arg("auth_key_file") = py::none(),
           py::arg("client_id") = py::none(), py::arg("max_in_flight") = 8, py::arg("retry_ms") = 250,
           py::arg("request_channel") = protocol::kDefaultRequestChannel,
           py::arg("reply_prefix") = protocol::kDefaultReplyPrefix, py::arg("auth_window_ms") = 10000,
           py::arg("reply_port") = client::ClientConfig::kAutoReplyPort, py::arg("reply_group") = "",
           py::arg("float32_rows") = false)
      .def("score", &PythonClient::Score, py::arg("model"), py::arg("obs"), py::arg("act"), py::kw_only(),
           py::arg("deadline_ms") = py::none(),
           "(omega, reward) for the rows [obs, act] scored by the named model; waits (Ctrl-C interrupts).\n"
           "TimeoutError: no reply within the deadline; ValueError: refused rows; LookupError: unknown model.")
      .def("score_async", &PythonClient::ScoreAsync, py::arg("model"), py::arg("obs"), py::arg("act"),
           py::kw_only(), py::arg("deadline_ms") = py::none(),
           "Sends the request and returns a concurrent.futures.Future of (omega, reward).")
      .def("stats", &PythonClient::Stats, "The client's counters.")
      .def("close", &PythonClient::Close, "Ends the client; pending requests fail with RuntimeError (closed).")
      .def_property_readonly("client_id", [](PythonClient& c) { return c.get().client_id(); })
      .def_property_readonly("reply_port", [](PythonClient& c) { return c.get().reply_port(); },
                             "where the server sends this client's replies (0: the reply URL)")
      .def("__enter__", [](py::object self) { return self; })
      .def("__exit__", [](PythonClient& c, const py::args&) { c.Close(); });

  m.def("status", &Status, py::arg("lcm_url") = py::none(), py::kw_only(), py::arg("reply_lcm_url") = py::none(),
        py::arg("timeout_ms") = 3000, py::arg("status_channel") = protocol::kDefaultStatusChannel,
        py::arg("auth_key_file") = py::none(),
        "The server's next status message as a dict (reward_status --json's fields). TimeoutError if none "
        "arrives within timeout_ms.");
}

}  // namespace evb::python
