#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

namespace evb::cli {

/// The frame of every tool, around a CLI11 app that holds the tool's options: parses argv,
/// answers --help (-h) with the generated help on out (exit 0), runs body, and maps failures to
/// exit codes: a bad command line (unknown option, missing or malformed value) or an InputError
/// exits 2 with "NAME: error: ..." on err; any other exception exits 1 with "NAME: internal
/// error: ...". body returns the exit code. A required option that is missing is named with its
/// description ("missing --obs (expert observations .npy)").
int RunTool(CLI::App& app, int argc, const char* const* argv, std::ostream& out, std::ostream& err,
            const std::function<int()>& body);

/// Adds --threads N to app (0, the default: all cores); *threads gets the value.
CLI::Option* AddThreadsOption(CLI::App& app, long long* threads);
/// The TBB limit to hold while working: nullptr for 0 (all cores). Throws InputError for N < 0.
std::shared_ptr<void> LimitThreads(long long threads, const std::string& flag = "--threads");

/// The options app passed on as `--key value` pairs (app.allow_extras()): a token after `--key`
/// that does not start with `--` is its value, `--key=value` works too, a lone `--key` is a flag
/// (empty value). Throws InputError for a stray positional token or a key given twice.
std::vector<std::pair<std::string, std::string>> ExtraOptions(const CLI::App& app);

/// The command line that reproduces what app parsed, with every option named in `drop` left out:
/// `--name value...` per option given (flags without a value), extras as given. For a tool that
/// starts copies of itself with a few options changed.
std::vector<std::string> ParsedArguments(const CLI::App& app, const std::vector<std::string>& drop);

}  // namespace evb::cli
