#include "tools/cli/args.h"

#include <tbb/global_control.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "core/base/check.h"

namespace evb::tools {

Args::Args(int argc, const char* const* argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string token = argv[i];
    EVB_THROW_UNLESS(token.size() > 2 && token.rfind("--", 0) == 0,
                     "unexpected argument '" << token << "': options are --name value");
    std::string name = token.substr(2), value;
    const auto eq = name.find('=');
    if (eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
    } else if (i + 1 < argc && std::string(argv[i + 1]).rfind("--", 0) != 0) {
      value = argv[++i];
    }
    EVB_THROW_UNLESS(values_.count(name) == 0, "--" << name << " is given twice");
    values_[name] = value;
  }
}

std::string Args::TakeRequired(const std::string& name, const std::string& what) {
  auto it = values_.find(name);
  EVB_THROW_UNLESS(it != values_.end() && !it->second.empty(), "missing --" << name << " (" << what << ")");
  std::string v = it->second;
  values_.erase(it);
  return v;
}

std::string Args::TakeString(const std::string& name, const std::string& fallback) {
  auto it = values_.find(name);
  if (it == values_.end()) return fallback;
  EVB_THROW_UNLESS(!it->second.empty(), "--" << name << " needs a value");
  std::string v = it->second;
  values_.erase(it);
  return v;
}

double Args::TakeDouble(const std::string& name, double fallback) {
  if (!Has(name)) return fallback;
  const std::string s = TakeString(name, "");
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  EVB_THROW_UNLESS(end != s.c_str() && *end == '\0' && errno == 0 && std::isfinite(v),
                   "--" << name << " expects a number, got '" << s << "'");
  return v;
}

long long Args::TakeInt(const std::string& name, long long fallback) {
  if (!Has(name)) return fallback;
  const std::string s = TakeString(name, "");
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  EVB_THROW_UNLESS(end != s.c_str() && *end == '\0' && errno == 0,
                   "--" << name << " expects an integer, got '" << s << "'");
  return v;
}

bool Args::TakeFlag(const std::string& name) {
  auto it = values_.find(name);
  if (it == values_.end()) return false;
  EVB_THROW_UNLESS(it->second.empty(),
                   "--" << name << " is a flag and takes no value, got '" << it->second << "'");
  values_.erase(it);
  return true;
}

std::shared_ptr<void> Args::TakeThreadLimit() {
  const long long threads = TakeInt("threads", 0);
  EVB_THROW_UNLESS(threads >= 0, "--threads must be >= 0 (0: all cores), got " << threads);
  if (threads == 0) return nullptr;
  return std::make_shared<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                               static_cast<size_t>(threads));
}

EstimatorOptions Args::TakeRestAsEstimatorOptions() {
  EstimatorOptions o;
  for (const auto& [k, v] : values_) o.Set(k, v);
  values_.clear();
  return o;
}

void Args::RejectRest(const std::string& tool) const {
  if (values_.empty()) return;
  std::ostringstream msg;
  msg << "unknown option" << (values_.size() > 1 ? "s" : "") << " for " << tool << ":";
  for (const auto& [k, v] : values_) msg << " --" << k;
  msg << " (run " << tool << " --help)";
  throw InputError(msg.str());
}

std::string JsonQuote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

void JsonObject::Key(const std::string& key) {
  if (!body_.empty()) body_ += ", ";
  body_ += JsonQuote(key) + ": ";
}

JsonObject& JsonObject::Add(const std::string& key, const std::string& value) {
  Key(key);
  body_ += JsonQuote(value);
  return *this;
}

JsonObject& JsonObject::Add(const std::string& key, double value) {
  Key(key);
  body_ += FormatNumber(value);
  return *this;
}

JsonObject& JsonObject::Add(const std::string& key, long long value) {
  Key(key);
  body_ += std::to_string(value);
  return *this;
}

JsonObject& JsonObject::Add(const std::string& key, const std::vector<double>& values) {
  Key(key);
  body_ += "[";
  for (size_t i = 0; i < values.size(); ++i) body_ += (i ? ", " : "") + FormatNumber(values[i]);
  body_ += "]";
  return *this;
}

JsonObject& JsonObject::Add(const std::string& key, const Description& description) {
  JsonObject inner;
  for (const auto& [k, v] : description) {
    if (const auto* i = std::get_if<int64_t>(&v))
      inner.Add(k, static_cast<long long>(*i));
    else if (const auto* d = std::get_if<double>(&v))
      inner.Add(k, *d);
    else
      inner.Add(k, std::get<std::string>(v));
  }
  return AddRaw(key, inner.str());
}

JsonObject& JsonObject::AddRaw(const std::string& key, const std::string& json) {
  Key(key);
  body_ += json;
  return *this;
}

int RunTool(const std::string& name, const std::string& usage, int argc, const char* const* argv,
            std::ostream& out, std::ostream& err, const std::function<int(Args&)>& body) {
  try {
    Args args(argc, argv);
    if (args.TakeFlag("help")) {
      out << usage;
      return 0;
    }
    return body(args);
  } catch (const InputError& e) {
    err << name << ": error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    err << name << ": internal error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace evb::tools
