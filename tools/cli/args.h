#pragma once

#include <functional>
#include <map>
#include <memory>
#include <ostream>
#include <set>
#include <string>
#include <vector>

#include "core/estimator.h"
#include "tools/cli/json.h"

namespace evb::tools {

/// Command-line arguments as `--name value` pairs and `--flag`s. A token after `--name` that
/// does not start with `--` is its value; otherwise `--name` is a flag (empty value).
///
/// Each tool takes its own options out with Take*; whatever is left is either handed on (the
/// estimator's options) or rejected by RejectRest with a message naming it.
class Args {
 public:
  /// Throws InputError for a stray positional argument or a repeated option.
  Args(int argc, const char* const* argv);

  bool Has(const std::string& name) const { return values_.count(name) > 0; }
  /// Required option: throws InputError "missing --name (what)".
  std::string TakeRequired(const std::string& name, const std::string& what);
  std::string TakeString(const std::string& name, const std::string& fallback);
  double TakeDouble(const std::string& name, double fallback);
  long long TakeInt(const std::string& name, long long fallback);
  bool TakeFlag(const std::string& name);
  /// Takes --threads N (0 or absent: all cores) and returns the TBB limit to hold while working.
  std::shared_ptr<void> TakeThreadLimit();
  /// Moves the remaining options into estimator options.
  EstimatorOptions TakeRestAsEstimatorOptions();
  /// Throws InputError listing every option not taken.
  void RejectRest(const std::string& tool) const;

 private:
  std::map<std::string, std::string> values_;
};

/// The frame of every tool: parses argv, answers --help with the usage (exit 0), runs body, and
/// turns InputError into exit 2 ("NAME: error: ...") and any other exception into exit 1
/// ("NAME: internal error: ..."). body returns the exit code.
int RunTool(const std::string& name, const std::string& usage, int argc, const char* const* argv,
            std::ostream& out, std::ostream& err, const std::function<int(Args&)>& body);

/// Minimal JSON object writer for the tools' --json output.
class JsonObject {
 public:
  JsonObject& Add(const std::string& key, const std::string& value);
  JsonObject& Add(const std::string& key, const char* value) { return Add(key, std::string(value)); }
  JsonObject& Add(const std::string& key, double value);
  JsonObject& Add(const std::string& key, long long value);
  JsonObject& Add(const std::string& key, int value) { return Add(key, static_cast<long long>(value)); }
  JsonObject& Add(const std::string& key, const std::vector<double>& values);
  JsonObject& Add(const std::string& key, const Description& description);
  JsonObject& AddRaw(const std::string& key, const std::string& json);
  std::string str() const { return "{" + body_ + "}"; }

 private:
  void Key(const std::string& key);
  std::string body_;
};

std::string JsonQuote(const std::string& s);
using cli::FormatNumber;

}  // namespace evb::tools
