#pragma once

#include <string>

#include "core/base/types.h"

namespace evb {

/// Reads a 1-D or 2-D .npy array (format 1.0, 2.0 or 3.0; little-endian float32 or float64;
/// C order) as float64 rows. A 1-D array of n becomes n x 1. Throws InputError naming the file
/// and the problem for anything else (Fortran order, big-endian, integer dtype, 3-D, truncation).
RowMatrix ReadNpy(const std::string& path);

/// Writes a float64 C-order .npy (format 1.0). The file appears whole or not at all: it is
/// written to a temporary name beside the target and renamed.
void WriteNpy(const std::string& path, const RowMatrix& array);

/// Writes bytes to path atomically (temporary file in the same directory, fsync, rename).
void WriteFileAtomically(const std::string& path, const std::string& bytes);

}  // namespace evb
