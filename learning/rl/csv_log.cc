#include "learning/rl/csv_log.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "core/base/check.h"
#include "core/io/npy.h"

namespace evb::rl {

namespace {

std::string Join(const std::vector<std::string>& cells) {
  std::string line;
  for (size_t i = 0; i < cells.size(); ++i) {
    if (i > 0) line += ',';
    line += cells[i];
  }
  return line;
}

std::string ReadWholeFile(const std::string& path, bool* exists) {
  std::ifstream in(path, std::ios::binary);
  *exists = static_cast<bool>(in);
  if (!in) return {};
  std::ostringstream all;
  all << in.rdbuf();
  return all.str();
}

std::vector<std::string> SplitCells(const std::string& line) {
  std::vector<std::string> cells;
  size_t at = 0;
  for (;;) {
    const size_t comma = line.find(',', at);
    cells.push_back(line.substr(at, comma == std::string::npos ? std::string::npos : comma - at));
    if (comma == std::string::npos) return cells;
    at = comma + 1;
  }
}

}  // namespace

size_t CsvTable::Column(const std::string& name) const {
  for (size_t c = 0; c < header.size(); ++c)
    if (header[c] == name) return c;
  EVB_THROW_UNLESS(false, "the CSV log has no column '" << name << "' (columns: " << Join(header) << ")");
  return 0;
}

std::vector<double> CsvTable::Numbers(const std::string& name) const {
  const size_t c = Column(name);
  std::vector<double> values;
  values.reserve(rows.size());
  for (const auto& row : rows) {
    EVB_THROW_UNLESS(c < row.size(),
                     "a CSV row has " << row.size() << " cells, column '" << name << "' is number " << c + 1);
    const std::string& cell = row[c];
    if (cell == "nan") {
      values.push_back(std::nan(""));
      continue;
    }
    double v = 0;
    const auto res = std::from_chars(cell.data(), cell.data() + cell.size(), v);
    EVB_THROW_UNLESS(res.ec == std::errc() && res.ptr == cell.data() + cell.size(),
                     "CSV cell '" << cell << "' in column '" << name << "' is not a number");
    values.push_back(v);
  }
  return values;
}

CsvTable ReadCsvTable(const std::string& path) {
  bool exists = false;
  const std::string text = ReadWholeFile(path, &exists);
  CsvTable table;
  size_t at = 0;
  for (size_t nl = text.find('\n'); nl != std::string::npos; nl = text.find('\n', at)) {
    std::vector<std::string> cells = SplitCells(text.substr(at, nl - at));
    if (at == 0)
      table.header = std::move(cells);
    else
      table.rows.push_back(std::move(cells));
    at = nl + 1;
  }
  return table;
}

size_t TrimCsvLog(const std::string& path, int64_t last) {
  bool exists = false;
  const std::string text = ReadWholeFile(path, &exists);
  if (!exists || text.empty()) return 0;
  std::string kept;
  size_t dropped = 0, at = 0;
  for (size_t nl = text.find('\n'); nl != std::string::npos; nl = text.find('\n', at)) {
    const std::string line = text.substr(at, nl - at);
    const std::string first = line.substr(0, line.find(','));
    int64_t iteration = 0;
    const auto res = std::from_chars(first.data(), first.data() + first.size(), iteration);
    const bool is_row = at > 0;
    at = nl + 1;
    if (is_row && (res.ec != std::errc() || iteration > last)) {
      ++dropped;
      continue;
    }
    kept += line + "\n";
  }
  if (kept.size() != text.size()) WriteFileAtomically(path, kept);
  return dropped;
}

std::string CsvNumber(double value) {
  if (std::isnan(value)) return "nan";
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof(buf), value);
  return std::string(buf, res.ptr);
}

CsvLog::CsvLog(const std::string& path, const std::vector<std::string>& columns)
    : path_(path), columns_(columns.size()) {
  EVB_THROW_UNLESS(!columns.empty(), "a CSV log needs at least one column");
  const std::string header = Join(columns);
  // read what is there: the header line, and whether the last line is complete
  std::string existing;
  {
    std::ifstream in(path, std::ios::binary);
    if (in) {
      std::ostringstream all;
      all << in.rdbuf();
      existing = all.str();
    }
  }
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  EVB_THROW_UNLESS(fd_ >= 0, "cannot open the CSV log " << path << ": " << std::strerror(errno));
  if (!existing.empty()) {
    const size_t last_newline = existing.rfind('\n');
    // drop a half-written last line (a crash in the middle of a write)
    if (last_newline + 1 != existing.size()) {
      const size_t keep = last_newline == std::string::npos ? 0 : last_newline + 1;
      if (::ftruncate(fd_, static_cast<off_t>(keep)) != 0) {
        const std::string why = std::strerror(errno);
        ::close(fd_);
        fd_ = -1;
        EVB_THROW_UNLESS(false, "cannot repair the half line at the end of " << path << ": " << why);
      }
      existing.resize(keep);
    }
  }
  if (existing.empty()) {
    WriteLine(header);
    return;
  }
  const std::string first = existing.substr(0, existing.find('\n'));
  if (first != header) {
    ::close(fd_);
    fd_ = -1;
    EVB_THROW_UNLESS(false, "the CSV log " << path << " has the header '" << first << "', expected '"
                                           << header << "'; write to a new file");
  }
}

CsvLog::~CsvLog() {
  if (fd_ >= 0) ::close(fd_);
}

void CsvLog::Append(const std::vector<std::string>& cells) {
  EVB_THROW_UNLESS(cells.size() == columns_, "CSV row has " << cells.size() << " cells, the log " << path_
                                                            << " has " << columns_ << " columns");
  WriteLine(Join(cells));
}

void CsvLog::WriteLine(const std::string& line) {
  // one write of the whole line; O_APPEND puts it at the end
  const std::string data = line + "\n";
  const ssize_t written = ::write(fd_, data.data(), data.size());
  EVB_THROW_UNLESS(
      written == static_cast<ssize_t>(data.size()),
      "writing the CSV log " << path_ << " failed: " << (written < 0 ? std::strerror(errno) : "short write"));
}

}  // namespace evb::rl
