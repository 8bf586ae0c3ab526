#include "tools/cli/flags.h"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "core/base/check.h"
#include "tools/cli/json.h"

namespace evb::cli {
namespace {

struct ToolRun {
  int code;
  std::string out, err;
};

// parses args (after a program name) into app and runs body as a tool would
ToolRun Call(CLI::App& app, std::vector<std::string> args, const std::function<int()>& body) {
  args.insert(args.begin(), "tool");
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  std::ostringstream out, err;
  const int code = RunTool(app, static_cast<int>(argv.size()), argv.data(), out, err, body);
  return {code, out.str(), err.str()};
}

TEST(RunToolTest, ParsesValuesAndRunsTheBody) {
  CLI::App app("about", "demo");
  std::string name;
  long long n = 3;
  bool flag = false;
  app.add_option("--name", name, "a name")->required();
  app.add_option("--n", n, "a count");
  app.add_flag("--flag", flag, "a flag");
  const ToolRun r = Call(app, {"--name", "x", "--n=7", "--flag"}, [&] { return name == "x" && n == 7 && flag ? 0 : 5; });
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
}

TEST(RunToolTest, MapsFailuresToExitCodesAndNamesTheProblem) {
  const auto make = [](CLI::App& app, std::string* name, long long* n) {
    app.add_option("--name", *name, "what it is called")->required();
    app.add_option("--n", *n, "a count");
  };
  std::string name;
  long long n = 0;
  {
    CLI::App app("about", "demo");
    make(app, &name, &n);
    const ToolRun r = Call(app, {}, [] { return 0; });
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(r.err, "demo: error: missing --name (what it is called)\n");
  }
  {
    CLI::App app("about", "demo");
    make(app, &name, &n);
    const ToolRun r = Call(app, {"--name", "x", "--bogus", "1"}, [] { return 0; });
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("--bogus"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("(run demo --help)"), std::string::npos) << r.err;
  }
  {
    CLI::App app("about", "demo");
    make(app, &name, &n);
    const ToolRun r = Call(app, {"--name", "x", "--n", "seven"}, [] { return 0; });
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("--n"), std::string::npos) << r.err;
  }
  {
    CLI::App app("about", "demo");
    make(app, &name, &n);
    const ToolRun r = Call(app, {"--name", "x", "--n", "1", "--n", "2"}, [] { return 0; });
    EXPECT_EQ(r.code, 2) << "a value given twice is refused";
  }
  {
    CLI::App app("about", "demo");
    make(app, &name, &n);
    const ToolRun r = Call(app, {"--name", "x"}, []() -> int { throw InputError("the input is bad"); });
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(r.err, "demo: error: the input is bad\n");
  }
  {
    CLI::App app("about", "demo");
    make(app, &name, &n);
    const ToolRun r = Call(app, {"--name", "x"}, []() -> int { throw std::runtime_error("a bug"); });
    EXPECT_EQ(r.code, 1);
    EXPECT_EQ(r.err, "demo: internal error: a bug\n");
  }
  {
    CLI::App app("about", "demo");
    make(app, &name, &n);
    const ToolRun r = Call(app, {"--name", "x"}, [] { return 3; });
    EXPECT_EQ(r.code, 3) << "the body's own code";
  }
}

TEST(RunToolTest, HelpPrintsTheGeneratedUsageAndExitsZero) {
  CLI::App app("demo: does one thing", "demo");
  std::string name;
  app.add_option("--name", name, "what it is called")->required();
  bool ran = false;
  const ToolRun r = Call(app, {"--help"}, [&] {
    ran = true;
    return 0;
  });
  EXPECT_EQ(r.code, 0);
  EXPECT_FALSE(ran);
  EXPECT_NE(r.out.find("demo: does one thing"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--name"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("what it is called"), std::string::npos) << r.out;
}

TEST(ExtraOptionsTest, PairsKeysWithValuesFlagsAndEqualsForms) {
  CLI::App app("about", "demo");
  std::string known;
  app.add_option("--known", known);
  app.allow_extras();
  std::vector<std::pair<std::string, std::string>> extras;
  const ToolRun r = Call(app, {"--lambda", "0.5", "--whiten", "--known", "k", "--basis=rff", "--tol", "-1"}, [&] {
    extras = ExtraOptions(app);
    return 0;
  });
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(known, "k");
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"lambda", "0.5"}, {"whiten", ""}, {"basis", "rff"}, {"tol", "-1"}};
  EXPECT_EQ(extras, expected);
}

TEST(ExtraOptionsTest, RefusesAStrayTokenAndARepeatedKey) {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"stray"}, std::vector<std::string>{"--lambda", "1", "--lambda", "2"}}) {
    CLI::App app("about", "demo");
    app.allow_extras();
    const ToolRun r = Call(app, args, [&] {
      ExtraOptions(app);
      return 0;
    });
    EXPECT_EQ(r.code, 2);
  }
}

TEST(ParsedArgumentsTest, RebuildsTheCommandLineWithoutTheDroppedOptions) {
  CLI::App app("about", "demo");
  std::string model, label;
  long long n = 0;
  bool json = false;
  std::vector<std::string> many;
  app.add_option("--model", model);
  app.add_option("--label", label);
  app.add_option("--n", n);
  app.add_flag("--json", json);
  app.add_option("--many", many)->allow_extra_args(false);
  app.allow_extras();
  std::vector<std::string> argv;
  const ToolRun r =
      Call(app, {"--model", "m", "--label", "L", "--json", "--many", "a", "--many", "b", "--extra", "1"}, [&] {
        argv = ParsedArguments(app, {"--label"});
        return 0;
      });
  ASSERT_EQ(r.code, 0) << r.err;
  const std::vector<std::string> expected = {"--model", "m", "--json", "--many", "a", "--many", "b", "--extra", "1"};
  EXPECT_EQ(argv, expected) << "--n was not given, --label is dropped";
}

TEST(LimitThreadsTest, ZeroMeansAllCoresAndNegativeIsRefused) {
  EXPECT_EQ(LimitThreads(0), nullptr);
  EXPECT_NE(LimitThreads(1), nullptr);
  EXPECT_THROW(LimitThreads(-1, "--fit-threads"), InputError);
}

TEST(JsonLineTest, WritesTheToolsOneLineLayout) {
  Json j;
  j["name"] = "a \"quoted\"\n\tname";
  j["count"] = 3;
  j["seed"] = uint64_t{18446744073709551615ull};
  j["ratio"] = 0.1234567890123;
  j["whole"] = 5.0;
  j["missing"] = std::nan("");
  j["flag"] = true;
  j["values"] = std::vector<double>{1.5, -2.0};
  j["empty"] = std::vector<double>{};
  Json inner;
  inner["k"] = "v";
  j["inner"] = inner;
  EXPECT_EQ(JsonLine(j),
            "{\"name\": \"a \\\"quoted\\\"\\n\\tname\", \"count\": 3, \"seed\": 18446744073709551615, "
            "\"ratio\": 0.123456789, \"whole\": 5, \"missing\": null, \"flag\": true, \"values\": [1.5, -2], "
            "\"empty\": [], \"inner\": {\"k\": \"v\"}}");
  // and it is JSON: the library reads it back
  const Json back = Json::parse(JsonLine(j));
  EXPECT_EQ(back["name"], j["name"]);
  EXPECT_EQ(back["seed"].get<uint64_t>(), 18446744073709551615ull);
  EXPECT_TRUE(back["missing"].is_null());
}

TEST(JsonLineTest, BytesThatAreNotUtf8DoNotThrow) {
  Json j;
  j["path"] = std::string("caf\xe9");
  EXPECT_NO_THROW(JsonLine(j));
}

}  // namespace
}  // namespace evb::cli
