#include "tools/cli/json.h"

#include <cmath>
#include <cstdio>

namespace evb::cli {

namespace {

// strings and integers as the library writes them; bytes that are not UTF-8 become U+FFFD
// rather than an exception in the middle of a report
std::string Dump(const Json& j) { return j.dump(-1, ' ', false, Json::error_handler_t::replace); }

void Write(const Json& j, std::string* out) {
  if (j.is_object()) {
    *out += '{';
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (it != j.begin()) *out += ", ";
      *out += Dump(it.key()) + ": ";
      Write(it.value(), out);
    }
    *out += '}';
  } else if (j.is_array()) {
    *out += '[';
    for (size_t i = 0; i < j.size(); ++i) {
      if (i > 0) *out += ", ";
      Write(j[i], out);
    }
    *out += ']';
  } else if (j.is_number_float()) {
    *out += FormatNumber(j.get<double>());
  } else {
    *out += Dump(j);
  }
}

}  // namespace

std::string FormatNumber(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

std::string JsonLine(const Json& j) {
  std::string out;
  Write(j, &out);
  return out;
}

}  // namespace evb::cli
