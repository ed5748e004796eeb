#include "pipeline/batch/batch_jobs.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "io/core/error.h"

namespace reenact::pipeline {
namespace {

namespace fs = std::filesystem;

// Column -> the option it becomes (empty: handled by hand).
const std::map<std::string, std::string>& option_columns() {
  static const std::map<std::string, std::string> kColumns = {
      {"at", "--at"},
      {"fps", "--fps"},
      {"seed", "--seed"},
      {"appearance_model", "--appearance-model"},
      {"behavior_model", "--behavior-model"},
      {"fit_appearance", "--fit-appearance"},
  };
  return kColumns;
}

const std::set<std::string>& known_columns() {
  static const std::set<std::string> kKnown = [] {
    std::set<std::string> k = {"id", "command", "output", "source", "target", "video",
                               "poses", "appearance", "model", "options"};
    for (const auto& [c, o] : option_columns()) k.insert(c);
    return k;
  }();
  return kKnown;
}

bool valid_id(const std::string& id) {
  return !id.empty() && id.size() <= 100 && id != "." && id != ".." &&
         std::all_of(id.begin(), id.end(), [](unsigned char c) { return std::isalnum(c) || c == '.' || c == '_' || c == '-'; });
}

std::string trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(" \t\r") - a + 1);
}

// Splits an options cell at spaces; "double quotes" keep spaces inside one option.
std::vector<std::string> split_options(const std::string& text) {
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false, any = false;
  for (char c : text) {
    if (c == '"') quoted = !quoted, any = true;
    else if (c == ' ' && !quoted) {
      if (any || !cur.empty()) out.push_back(cur);
      cur.clear(), any = false;
    } else cur += c, any = true;
  }
  if (quoted) throw std::invalid_argument("unbalanced quote in options '" + text + "'");
  if (any || !cur.empty()) out.push_back(cur);
  return out;
}

}  // namespace

std::vector<std::vector<std::string>> parse_csv(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> row;
  std::string field;
  bool quoted = false, field_started = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') field += '"', ++i;
      else if (c == '"') quoted = false;
      else field += c;
    } else if (c == '"' && trim(field).empty()) {
      quoted = true, field.clear(), field_started = true;
    } else if (c == ',') {
      row.push_back(trim(field)), field.clear(), field_started = true;
    } else if (c == '\n' || c == '\r') {
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      if (field_started || !trim(field).empty()) row.push_back(trim(field));
      if (!row.empty()) rows.push_back(row);
      row.clear(), field.clear(), field_started = false;
    } else {
      field += c, field_started = true;
    }
  }
  if (quoted) throw Error(ErrorCode::kInput, "a quoted cell is not closed before the end of the file");
  if (field_started || !trim(field).empty()) row.push_back(trim(field));
  if (!row.empty()) rows.push_back(row);
  return rows;
}

namespace {

// What decides the appearance model a transfer/sample job fits: its target and the fit's options;
// "" when it fits none (a model given) or shares none (--no-cache).
std::string fit_key(const BatchJob& job) {
  const std::string& target = job.args.at(job.command == "transfer" ? 2 : 1);
  std::string minutes, base;
  for (size_t k = 0; k < job.args.size(); ++k) {
    const std::string& a = job.args[k];
    const std::string next = k + 1 < job.args.size() ? job.args[k + 1] : "";
    auto value = [&](const std::string& name, std::string& into) {
      if (a == name) into = next;
      else if (a.rfind(name + "=", 0) == 0) into = a.substr(name.size() + 1);
    };
    if (a == "--no-cache" || a == "--appearance-model" || a.rfind("--appearance-model=", 0) == 0) return "";
    value("--fit-appearance", minutes);
    value("--base-appearance-model", base);
  }
  return target + "|" + minutes + "|" + base;
}

}  // namespace

std::vector<BatchJob> read_batch_csv(const std::string& csv_path, const std::string& out_dir) {
  std::ifstream in(csv_path, std::ios::binary);
  if (!in) throw Error(ErrorCode::kInput, "cannot open the job list '" + csv_path + "': no such file or not readable");
  std::stringstream buffer;
  buffer << in.rdbuf();
  std::vector<std::vector<std::string>> rows;
  try {
    rows = parse_csv(buffer.str());
  } catch (const Error& e) {
    throw Error(ErrorCode::kInput, "'" + csv_path + "': " + e.what());
  }
  // Lines starting with '#' are comments.
  rows.erase(std::remove_if(rows.begin(), rows.end(), [](const auto& r) { return !r.empty() && !r[0].empty() && r[0][0] == '#'; }),
             rows.end());
  if (rows.empty()) throw Error(ErrorCode::kInput, "'" + csv_path + "' is empty: it needs a header row (id,command,...)");
  const std::vector<std::string>& header = rows[0];
  std::map<std::string, size_t> column;
  for (size_t c = 0; c < header.size(); ++c) {
    if (!known_columns().count(header[c])) {
      std::string known;
      for (const auto& k : known_columns()) known += (known.empty() ? "" : ", ") + k;
      throw Error(ErrorCode::kInput, "'" + csv_path + "': unknown column '" + header[c] + "' in the header; known: " + known);
    }
    if (column.count(header[c])) throw Error(ErrorCode::kInput, "'" + csv_path + "': column '" + header[c] + "' appears twice");
    column[header[c]] = c;
  }
  for (const char* required : {"id", "command"})
    if (!column.count(required))
      throw Error(ErrorCode::kInput, "'" + csv_path + "': the header has no '" + std::string(required) +
                                         "' column (the first row must name the columns: id,command,...)");

  const fs::path base = fs::absolute(fs::path(csv_path)).parent_path();
  const fs::path out = fs::absolute(out_dir);
  std::vector<BatchJob> jobs;
  std::set<std::string> ids;
  for (size_t r = 1; r < rows.size(); ++r) {
    const std::vector<std::string>& cells = rows[r];
    auto cell = [&](const std::string& name) {
      auto it = column.find(name);
      return it != column.end() && it->second < cells.size() ? cells[it->second] : std::string();
    };
    BatchJob job;
    job.row = static_cast<int>(r);
    job.id = cell("id");
    job.command = cell("command");
    if (!valid_id(job.id))
      throw Error(ErrorCode::kInput, "'" + csv_path + "' row " + std::to_string(r) + ": id '" + job.id +
                                         "' must be letters, digits, '.', '_' or '-'");
    if (!ids.insert(job.id).second)
      throw Error(ErrorCode::kInput, "'" + csv_path + "' row " + std::to_string(r) + ": id '" + job.id + "' repeats");
    if (cells.size() > header.size()) {
      job.error = "row has " + std::to_string(cells.size()) + " cells, the header " + std::to_string(header.size());
      jobs.push_back(job);
      continue;
    }
    auto input = [&](const std::string& name) {
      const std::string v = cell(name);
      if (v.empty()) {
        if (job.error.empty()) job.error = "'" + job.command + "' needs the '" + name + "' column";
        return std::string();
      }
      // VIDEO[:FRAME]: the file is the part before a trailing :digits.
      std::string file = v, suffix;
      const size_t colon = v.rfind(':');
      if (name == "appearance" && colon != std::string::npos && colon + 1 < v.size() &&
          std::all_of(v.begin() + colon + 1, v.end(), [](unsigned char ch) { return std::isdigit(ch); }))
        file = v.substr(0, colon), suffix = v.substr(colon);
      const fs::path p = fs::path(file).is_absolute() ? fs::path(file) : base / file;
      job.inputs.push_back(p.lexically_normal().string());
      return p.lexically_normal().string() + suffix;
    };
    std::string default_ext = ".mp4";
    if (job.command == "transfer") {
      job.args = {"transfer", input("source"), input("target")};
    } else if (job.command == "sample") {
      job.args = {"sample", input("target")};
    } else if (job.command == "pose") {
      job.args = {"pose", input("video")};
      if (!cell("model").empty()) job.args.insert(job.args.end(), {"--model", cell("model")});
      default_ext = ".npz";
    } else if (job.command == "appearance render") {
      const std::string model = input("model");
      job.args = {"appearance", "render", "--model", model, "--poses", input("poses"), "--appearance", input("appearance")};
    } else {
      job.error = "unknown command '" + job.command + "': use transfer, sample, pose or appearance render";
    }
    if (job.command == "transfer" || job.command == "sample") {
      for (const auto& [col, option] : option_columns()) {
        const std::string v = cell(col);
        if (v.empty()) continue;
        if (col == "seed" && job.command != "sample") {
          if (job.error.empty()) job.error = "'seed' is an option of sample, not " + job.command;
          continue;
        }
        const bool is_file = col == "appearance_model" || col == "behavior_model";
        job.args.insert(job.args.end(), {option, is_file ? input(col) : v});
      }
    } else {
      for (const auto& [col, option] : option_columns())
        if (!cell(col).empty() && job.error.empty())
          job.error = "'" + col + "' is an option of transfer and sample, not " + job.command;
    }
    const std::string output = cell("output").empty() ? job.id + default_ext : cell("output");
    const fs::path rel = fs::path(output).lexically_normal();
    if (rel.is_absolute() || rel.empty() || *rel.begin() == "..") {
      if (job.error.empty()) job.error = "output '" + output + "' must be a path inside OUTDIR";
    }
    job.output = (out / rel).string();
    try {
      const std::vector<std::string> extra = split_options(cell("options"));
      job.args.insert(job.args.end(), extra.begin(), extra.end());
    } catch (const std::invalid_argument& e) {
      if (job.error.empty()) job.error = e.what();
    }
    job.args.insert(job.args.end(), {"-o", job.output});
    if (job.error.empty() && (job.command == "transfer" || job.command == "sample")) job.fit_key = fit_key(job);
    jobs.push_back(job);
  }
  return jobs;
}

}  // namespace reenact::pipeline
