#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace evb::rl {

/// An append-only CSV file written one whole line at a time: each row is one write(2) of the
/// complete line on a file opened with O_APPEND, so a crash leaves either the row or nothing
/// (a half line from a write cut short is removed when the log is reopened). The header is
/// written once, when the file is new or empty; reopening a log with another header throws.
///
/// Threading: not thread-safe.
class CsvLog {
 public:
  /// Opens (creating if needed) path for appending; throws InputError naming the file when it
  /// cannot be opened or its first line is not `columns` joined by commas.
  CsvLog(const std::string& path, const std::vector<std::string>& columns);
  ~CsvLog();
  CsvLog(const CsvLog&) = delete;
  CsvLog& operator=(const CsvLog&) = delete;

  /// Appends one row (as many cells as columns; InputError otherwise, or when the write fails).
  void Append(const std::vector<std::string>& cells);
  /// The file appended to.
  const std::string& path() const { return path_; }

 private:
  void WriteLine(const std::string& line);
  std::string path_;
  size_t columns_ = 0;
  int fd_ = -1;
};

/// A number as a CSV cell: shortest round-trip text ("nan" for NaN).
std::string CsvNumber(double value);

/// A CSV log read back: the header and the complete rows (a half line at the end is left out).
struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  /// Index of the named column; throws InputError naming the file's columns when it has none.
  size_t Column(const std::string& name) const;
  /// The named column's cells as numbers ("nan" is NaN); throws InputError on a cell that is not one.
  std::vector<double> Numbers(const std::string& name) const;
};

/// Reads a CsvLog's file (an empty table when the file does not exist).
CsvTable ReadCsvTable(const std::string& path);

/// Cuts a log back to its header and the rows whose first cell (an iteration number) is <= last,
/// rewriting the file atomically when anything goes. A resumed run calls it with its checkpoint's
/// iteration, so the iterations it redoes do not appear twice. Returns how many rows were dropped.
size_t TrimCsvLog(const std::string& path, int64_t last);

}  // namespace evb::rl
