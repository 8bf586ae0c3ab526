#pragma once

#include <nlohmann/json.hpp>

#include <string>

namespace evb::cli {

/// The tools' JSON documents (nlohmann-json), members in the order they were added.
using Json = nlohmann::ordered_json;

/// j on one line in the layout the tools write (--json output, fit.json, final.json): `"key":
/// value` members separated by ", ", numbers to 10 significant digits, NaN and infinities as null.
/// Scripts read these lines, and a result regenerated with the same inputs gives the same bytes.
std::string JsonLine(const Json& j);

/// A number as JsonLine writes it ("%.10g"; "null" when not finite).
std::string FormatNumber(double v);

}  // namespace evb::cli
