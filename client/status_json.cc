#include "client/status_json.h"

#include "protocol/server_counters.h"

namespace evb::client {

cli::Json StatusObject(const evblcm::server_status& s) {
  cli::Json o;
  o["server_id"] = s.server_id;
  o["utime"] = s.utime;
  o["uptime_s"] = static_cast<double>(s.utime - s.start_utime) * 1e-6;
  o["stopping"] = int{s.stopping};
  o["models"] = cli::Json::array();
  for (const auto& m : s.models) {
    cli::Json mo;
    mo["name"] = m.name;
    mo["estimator"] = m.estimator;
    mo["obs_dim"] = m.obs_dim;
    mo["act_dim"] = m.act_dim;
    mo["tau"] = m.tau;
    mo["power"] = m.power;
    mo["loads"] = m.loads;
    mo["precision"] = m.precision;
    o["models"].push_back(mo);
  }
  for (const protocol::ServerCounterField& f : protocol::kServerCounterFields) o[f.name] = s.*f.status;
  o["queue_depth"] = s.queue_depth;
  o["in_flight"] = s.in_flight;
  o["max_in_flight"] = s.max_in_flight;
  o["latency_window"] = s.latency_window;
  o["latency_p50_us"] = s.latency_p50_us;
  o["latency_p90_us"] = s.latency_p90_us;
  o["latency_p99_us"] = s.latency_p99_us;
  o["latency_max_us"] = s.latency_max_us;
  o["mean_batch_rows"] = s.mean_batch_rows;
  o["protocol_version"] = s.protocol_version;
  o["recv_buf_bytes"] = s.recv_buf_bytes;
  o["max_request_bytes"] = s.max_request_bytes;
  o["auth_key_id"] = s.auth_key_id;
  o["clients"] = cli::Json::array();
  for (const auto& c : s.tenants) {
    cli::Json co;
    co["name"] = c.name;
    co["requests"] = c.requests;
    co["rows"] = c.rows;
    co["rejected"] = c.rejected;
    co["deadline_expired"] = c.deadline_expired;
    co["in_flight"] = c.in_flight;
    co["latency_p50_us"] = c.latency_p50_us;
    co["latency_p99_us"] = c.latency_p99_us;
    o["clients"].push_back(co);
  }
  return o;
}

std::string StatusJson(const evblcm::server_status& s) { return cli::JsonLine(StatusObject(s)); }

}  // namespace evb::client
