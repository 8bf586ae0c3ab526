#include "tools/cli/flags.h"

#include <tbb/global_control.h>

#include <algorithm>
#include <set>

#include "core/base/check.h"

namespace evb::cli {

namespace {

// CLI11 names a missing option only by its flag; the project's message says what it is for
std::string MissingMessage(const CLI::App& app, const CLI::RequiredError& e) {
  for (const CLI::Option* o : app.get_options()) {
    if (!o->get_required() || o->count() > 0) continue;
    return "missing " + o->get_name() + (o->get_description().empty() ? "" : " (" + o->get_description() + ")");
  }
  return e.what();
}

}  // namespace

int RunTool(CLI::App& app, int argc, const char* const* argv, std::ostream& out, std::ostream& err,
            const std::function<int()>& body) {
  const std::string name = app.get_name();
  try {
    try {
      app.parse(argc, argv);
    } catch (const CLI::CallForHelp&) {
      out << app.help();
      return 0;
    } catch (const CLI::RequiredError& e) {
      throw InputError(MissingMessage(app, e));
    } catch (const CLI::ParseError& e) {
      throw InputError(std::string(e.what()) + " (run " + name + " --help)");
    }
    return body();
  } catch (const InputError& e) {
    err << name << ": error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    err << name << ": internal error: " << e.what() << "\n";
    return 1;
  }
}

CLI::Option* AddThreadsOption(CLI::App& app, long long* threads) {
  return app.add_option("--threads", *threads, "TBB worker threads (0: all cores)")->capture_default_str();
}

std::shared_ptr<void> LimitThreads(long long threads, const std::string& flag) {
  EVB_THROW_UNLESS(threads >= 0, flag << " must be >= 0 (0: all cores), got " << threads);
  if (threads == 0) return nullptr;
  return std::make_shared<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                               static_cast<size_t>(threads));
}

std::vector<std::pair<std::string, std::string>> ExtraOptions(const CLI::App& app) {
  const std::vector<std::string> tokens = app.remaining();
  std::vector<std::pair<std::string, std::string>> options;
  std::set<std::string> seen;
  for (size_t i = 0; i < tokens.size(); ++i) {
    const std::string& token = tokens[i];
    EVB_THROW_UNLESS(token.size() > 2 && token.rfind("--", 0) == 0,
                     "unexpected argument '" << token << "': options are --name value");
    std::string key = token.substr(2), value;
    if (const auto eq = key.find('='); eq != std::string::npos) {
      value = key.substr(eq + 1);
      key = key.substr(0, eq);
    } else if (i + 1 < tokens.size() && tokens[i + 1].rfind("--", 0) != 0) {
      value = tokens[++i];
    }
    EVB_THROW_UNLESS(seen.insert(key).second, "--" << key << " is given twice");
    options.emplace_back(key, value);
  }
  return options;
}

std::vector<std::string> ParsedArguments(const CLI::App& app, const std::vector<std::string>& drop) {
  std::vector<std::string> argv;
  for (const CLI::Option* o : app.get_options()) {
    const std::string name = o->get_name();
    if (o->count() == 0 || name == "--help" || std::find(drop.begin(), drop.end(), name) != drop.end())
      continue;
    if (o->get_expected_min() == 0) {  // a flag
      argv.push_back(name);
      continue;
    }
    for (const std::string& value : o->results()) argv.insert(argv.end(), {name, value});
  }
  for (const std::string& token : app.remaining()) argv.push_back(token);
  return argv;
}

}  // namespace evb::cli
