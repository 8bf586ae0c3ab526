#pragma once

#include <string_view>
#include <vector>

namespace evb::sim::internal {

/// One model file compiled into the library (sim/embed_models.cmake generates the table).
struct EmbeddedFile {
  std::string_view name;  ///< file name without directory, e.g. "hopper.xml"
  std::string_view text;
};

const std::vector<EmbeddedFile>& EmbeddedModelFiles();

}  // namespace evb::sim::internal
