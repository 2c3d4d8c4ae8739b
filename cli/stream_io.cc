#include "stream_io.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "json_io.h"
#include "team_cli.h"

namespace rangepose {
namespace cli {
namespace {

using nlohmann::json;

const char* TypeName(const json& j) { return j.type_name(); }

Status TypeError(const std::string& path, const char* expected,
                 const json& got) {
  return Status::InvalidArgument(path + ": expected " + expected + ", got " +
                                 TypeName(got));
}

// Unknown keys are errors (a misspelt optional field would otherwise be
// silently replaced by its default).
Status CheckKeys(const std::string& path, const json& object,
                 const std::vector<const char*>& known) {
  for (const auto& [key, value] : object.items()) {
    bool found = false;
    for (const char* k : known) found = found || key == k;
    if (!found) {
      std::string list;
      for (const char* k : known)
        list += (list.empty() ? "" : ", ") + std::string(k);
      return Status::InvalidArgument((path.empty() ? "" : path + ".") + key +
                                     ": unknown field (known: " + list + ")");
    }
  }
  return Status::Ok();
}

Status GetNumber(const std::string& path, const json& j, double* out) {
  if (!j.is_number()) return TypeError(path, "a number", j);
  *out = j.get<double>();
  return Status::Ok();
}

Status GetString(const std::string& path, const json& j, std::string* out) {
  if (!j.is_string()) return TypeError(path, "a string", j);
  *out = j.get<std::string>();
  return Status::Ok();
}

Status GetNumbers(const std::string& path, const json& j,
                  std::vector<double>* out) {
  if (!j.is_array()) return TypeError(path, "an array of numbers", j);
  out->clear();
  out->reserve(j.size());
  for (size_t k = 0; k < j.size(); ++k) {
    double x = 0.0;
    const Status s = GetNumber(path + "[" + std::to_string(k) + "]", j[k], &x);
    if (!s.ok()) return s;
    out->push_back(x);
  }
  return Status::Ok();
}

// `required`: a missing field is an error; else it is left as it is.
Status Field(const std::string& path, const json& object, const char* key,
             bool required, const json** out) {
  *out = nullptr;
  const auto it = object.find(key);
  if (it == object.end()) {
    if (!required) return Status::Ok();
    return Status::InvalidArgument((path.empty() ? "" : path + ".") + key +
                                   ": missing");
  }
  *out = &*it;
  return Status::Ok();
}

#define RETURN_IF_ERROR(expr) \
  do {                        \
    const Status _s = (expr); \
    if (!_s.ok()) return _s;  \
  } while (false)

Status ParseRobot(const std::string& path, const json& j,
                  const std::string& csv_directory, StreamRobot* robot) {
  if (!j.is_object()) return TypeError(path, "an object", j);
  RETURN_IF_ERROR(CheckKeys(
      path, j,
      {"id", "odometry", "odometry_csv", "odometry_noise", "antennas"}));
  const json* f = nullptr;
  RETURN_IF_ERROR(Field(path, j, "id", true, &f));
  RETURN_IF_ERROR(GetString(path + ".id", *f, &robot->id));
  const json* csv = nullptr;
  RETURN_IF_ERROR(Field(path, j, "odometry_csv", false, &csv));
  RETURN_IF_ERROR(Field(path, j, "odometry", false, &f));
  if (csv != nullptr && f != nullptr) {
    return Status::InvalidArgument(
        path + ": has both odometry and odometry_csv; give one of them");
  }
  if (csv != nullptr) {
    std::string file;
    RETURN_IF_ERROR(GetString(path + ".odometry_csv", *csv, &file));
    if (file.empty()) {
      return Status::InvalidArgument(path +
                                     ".odometry_csv is empty; give the path "
                                     "of a CSV file with columns t,x,y,theta");
    }
    if (file[0] != '/' && !csv_directory.empty()) {
      file = csv_directory + "/" + file;
    }
    const Status s = ReadOdometryCsv(file, &robot->odometry);
    if (!s.ok()) {
      return Status::InvalidArgument(path + ".odometry_csv: " + s.message());
    }
  } else {
    if (f == nullptr) {
      return Status::InvalidArgument(
          path +
          ".odometry: missing (give \"odometry\": {\"t\": [..], ..} "
          "or \"odometry_csv\": \"file.csv\")");
    }
    const std::string odo = path + ".odometry";
    if (!f->is_object()) return TypeError(odo, "an object", *f);
    RETURN_IF_ERROR(CheckKeys(odo, *f, {"t", "x", "y", "theta"}));
    const std::pair<const char*, std::vector<double>*> arrays[] = {
        {"t", &robot->odometry.t},
        {"x", &robot->odometry.x},
        {"y", &robot->odometry.y},
        {"theta", &robot->odometry.theta}};
    for (const auto& [key, values] : arrays) {
      const json* a = nullptr;
      RETURN_IF_ERROR(Field(odo, *f, key, true, &a));
      RETURN_IF_ERROR(GetNumbers(odo + "." + key, *a, values));
    }
  }
  RETURN_IF_ERROR(Field(path, j, "odometry_noise", false, &f));
  if (f != nullptr) {
    const std::string noise = path + ".odometry_noise";
    if (!f->is_object()) return TypeError(noise, "an object", *f);
    RETURN_IF_ERROR(CheckKeys(
        noise, *f,
        {"along_per_m", "cross_per_m", "heading_per_rad", "heading_per_m"}));
    const std::pair<const char*, double*> fields[] = {
        {"along_per_m", &robot->noise.along_per_m},
        {"cross_per_m", &robot->noise.cross_per_m},
        {"heading_per_rad", &robot->noise.heading_per_rad},
        {"heading_per_m", &robot->noise.heading_per_m}};
    for (const auto& [key, value] : fields) {
      const json* v = nullptr;
      RETURN_IF_ERROR(Field(noise, *f, key, false, &v));
      if (v != nullptr)
        RETURN_IF_ERROR(GetNumber(noise + "." + key, *v, value));
    }
  }
  RETURN_IF_ERROR(Field(path, j, "antennas", false, &f));
  if (f != nullptr) {
    const std::string antennas = path + ".antennas";
    if (!f->is_object()) return TypeError(antennas, "an object", *f);
    for (const auto& [name, value] : f->items()) {
      std::vector<double> xy;
      RETURN_IF_ERROR(GetNumbers(antennas + "." + name, value, &xy));
      if (xy.size() != 2) {
        return Status::InvalidArgument(
            antennas + "." + name + ": expected [x, y] (m, body frame), got " +
            std::to_string(xy.size()) + " numbers");
      }
      robot->antennas[name] = Eigen::Vector2d(xy[0], xy[1]);
    }
  }
  return Status::Ok();
}

Status ParseRange(const std::string& path, const json& j, StreamRange* range) {
  if (!j.is_object()) return TypeError(path, "an object", j);
  RETURN_IF_ERROR(CheckKeys(
      path, j,
      {"t", "from", "to", "from_antenna", "to_antenna", "range", "sigma"}));
  const json* f = nullptr;
  const std::pair<const char*, double*> numbers[] = {
      {"t", &range->t}, {"range", &range->range}, {"sigma", &range->sigma}};
  for (const auto& [key, value] : numbers) {
    RETURN_IF_ERROR(Field(path, j, key, true, &f));
    RETURN_IF_ERROR(GetNumber(path + "." + key, *f, value));
  }
  const std::pair<const char*, std::string*> strings[] = {
      {"from", &range->from},
      {"to", &range->to},
      {"from_antenna", &range->from_antenna},
      {"to_antenna", &range->to_antenna}};
  for (const auto& [key, value] : strings) {
    const bool required =
        std::strcmp(key, "from") == 0 || std::strcmp(key, "to") == 0;
    RETURN_IF_ERROR(Field(path, j, key, required, &f));
    if (f != nullptr) RETURN_IF_ERROR(GetString(path + "." + key, *f, value));
  }
  return Status::Ok();
}

json NumberOrNull(double x) {
  return std::isfinite(x) ? json(x) : json(nullptr);
}

json DroppedJson(const std::vector<DroppedRange>& dropped) {
  json list = json::array();
  for (const DroppedRange& d : dropped) {
    list.push_back(json{{"index", d.index}, {"reason", d.reason}});
  }
  return list;
}

std::string InputPath(int argc, char** argv) {
  std::string value;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    for (const char* prefix : {"--input=", "-input="}) {
      if (arg.rfind(prefix, 0) == 0) value = arg.substr(std::strlen(prefix));
    }
    if ((arg == "--input" || arg == "-input") && i + 1 < argc) {
      value = argv[i + 1];
    }
  }
  return value;
}

const char kStreamUsage[] =
    "rangepose --input=STREAM.json|- [--output=FILE|-] [--reference=ID]\n"
    "          [--max_odometry_gap=SECONDS] [--no_covariance]\n"
    "Stream mode: robots' raw odometry and ranges (docs/streams.md); writes\n"
    "the team output plus dropped_ranges (and range_bias when estimated).\n"
    "Exit status: 0 all ok, 4 some ambiguous, 3 some unobservable (the\n"
    "others answered), 2 bad input, 1 internal.\n";

// One CSV cell: surrounding blanks dropped.
std::string Trim(const std::string& cell) {
  const size_t begin = cell.find_first_not_of(" \t");
  if (begin == std::string::npos) return "";
  const size_t end = cell.find_last_not_of(" \t");
  return cell.substr(begin, end - begin + 1);
}

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) cells.push_back(Trim(cell));
  if (!line.empty() && line.back() == ',') cells.push_back("");
  return cells;
}

}  // namespace

Status ReadInputText(const std::string& path, std::string* text) {
  constexpr size_t kMaxBytes = size_t{256} << 20;  // as the two-robot mode
  if (path != "-") {
    std::ifstream in(path, std::ios::binary);
    if (!in) {
      return Status::InvalidArgument("cannot open input file \"" + path +
                                     "\": " + std::strerror(errno));
    }
    std::ostringstream buffer;
    buffer << in.rdbuf();
    if (!in && !in.eof()) {
      return Status::InvalidArgument("cannot read input file \"" + path + "\"");
    }
    *text = buffer.str();
    return Status::Ok();
  }
  // Read once for the whole process: the mode detection reads it before the
  // mode does.
  static bool read = false;
  static Status status;
  static std::string kept;
  if (!read) {
    read = true;
    std::vector<char> buffer(1 << 16);
    while (true) {
      const size_t got = std::fread(buffer.data(), 1, buffer.size(), stdin);
      if (got == 0) break;
      if (kept.size() + got > kMaxBytes) {
        status = Status::InvalidArgument(
            "input standard input is larger than the limit of 256 MiB");
        break;
      }
      kept.append(buffer.data(), got);
    }
    if (status.ok() && std::ferror(stdin) != 0) {
      status = Status::InvalidArgument(
          std::string("cannot read input standard input: ") +
          std::strerror(errno));
    }
  }
  if (!status.ok()) return status;
  *text = kept;
  return Status::Ok();
}

Status ReadOdometryCsv(const std::string& path, OdometryStream* odometry) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return Status::InvalidArgument("cannot open \"" + path +
                                   "\": " + std::strerror(errno) +
                                   " (a relative path is relative to the "
                                   "stream document's folder)");
  }
  const char* const names[4] = {"t", "x", "y", "theta"};
  std::vector<double>* const columns[4] = {&odometry->t, &odometry->x,
                                           &odometry->y, &odometry->theta};
  for (std::vector<double>* c : columns) c->clear();
  int index[4] = {-1, -1, -1, -1};
  size_t header_cells = 0;
  bool header = false;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string where = path + ":" + std::to_string(number);
    if (Trim(line).empty()) continue;
    const std::vector<std::string> cells = SplitCsvLine(line);
    if (!header) {
      header = true;
      header_cells = cells.size();
      for (size_t c = 0; c < cells.size(); ++c) {
        for (int k = 0; k < 4; ++k) {
          if (cells[c] != names[k]) continue;
          if (index[k] >= 0) {
            return Status::InvalidArgument(
                where + ": the header names column '" + cells[c] + "' twice");
          }
          index[k] = static_cast<int>(c);
        }
      }
      for (int k = 0; k < 4; ++k) {
        if (index[k] < 0) {
          return Status::InvalidArgument(
              where + ": the header has no column '" + names[k] +
              "' (it needs t,x,y,theta: time in s, pose in m, m, rad; got \"" +
              line + "\")");
        }
      }
      continue;
    }
    if (cells.size() != header_cells) {
      return Status::InvalidArgument(
          where + ": " + std::to_string(cells.size()) +
          " cells, but the header has " + std::to_string(header_cells));
    }
    for (int k = 0; k < 4; ++k) {
      const std::string& cell = cells[index[k]];
      char* end = nullptr;
      errno = 0;
      const double value = std::strtod(cell.c_str(), &end);
      if (cell.empty() || end != cell.c_str() + cell.size()) {
        return Status::InvalidArgument(where + ": " + names[k] + " = '" + cell +
                                       "' is not a number");
      }
      if (!std::isfinite(value)) {
        return Status::InvalidArgument(where + ": " + names[k] + " = '" + cell +
                                       "' is not finite");
      }
      if (k == 0 && !odometry->t.empty() && !(value > odometry->t.back())) {
        std::ostringstream msg;
        msg.precision(17);
        msg << where << ": t = " << value
            << " is not after the previous row's t = " << odometry->t.back()
            << " (times must be strictly increasing)";
        return Status::InvalidArgument(msg.str());
      }
      columns[k]->push_back(value);
    }
  }
  if (in.bad()) return Status::InvalidArgument("cannot read \"" + path + "\"");
  if (!header) {
    return Status::InvalidArgument(
        path +
        ": empty; it needs a header line t,x,y,theta "
        "and one row per odometry sample");
  }
  if (odometry->t.empty()) {
    return Status::InvalidArgument(path +
                                   ": no rows after the header; give one row "
                                   "per odometry sample");
  }
  return Status::Ok();
}

bool IsStreamDocument(const std::string& text) {
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return false;
  const auto robots = j.find("robots");
  if (robots == j.end() || !robots->is_array()) return false;
  for (const json& robot : *robots) {
    if (!robot.is_object()) continue;
    if (robot.contains("odometry") && robot["odometry"].is_object()) {
      return true;
    }
    if (robot.contains("odometry_csv") && robot["odometry_csv"].is_string()) {
      return true;
    }
  }
  return false;
}

std::string InputName(const std::string& path) {
  return path == "-" ? "standard input" : path;
}

std::string InputDirectory(const std::string& path) {
  if (path == "-") return "";
  const size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

Status ReadStreamInput(const std::string& path, StreamProblem* problem,
                       StreamDocumentOptions* options) {
  std::string text;
  const Status read = ReadInputText(path, &text);
  if (!read.ok()) return read;
  const Status parsed =
      ParseStreamJson(text, problem, options, InputDirectory(path));
  if (!parsed.ok()) {
    return Status::InvalidArgument(InputName(path) + ": " + parsed.message());
  }
  return Status::Ok();
}

Status ParseStreamJson(const std::string& text, StreamProblem* problem,
                       StreamDocumentOptions* options,
                       const std::string& csv_directory) {
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded()) {
    std::string detail;
    try {
      const json again = json::parse(text);
      detail = again.dump();  // not reached: the first parse failed
    } catch (const json::exception& e) {
      detail = std::string(": ") + e.what();
    }
    return Status::InvalidArgument("the stream document is not valid JSON" +
                                   detail);
  }
  if (!j.is_object()) return TypeError("the stream document", "an object", j);
  RETURN_IF_ERROR(
      CheckKeys("", j,
                {"robots", "ranges", "estimate_range_bias", "max_odometry_gap",
                 "increment_variance_floor", "reference"}));
  StreamProblem p;
  StreamDocumentOptions o;
  const json* f = nullptr;
  RETURN_IF_ERROR(Field("", j, "robots", true, &f));
  if (!f->is_array()) return TypeError("robots", "an array", *f);
  p.robots.resize(f->size());
  for (size_t r = 0; r < f->size(); ++r) {
    RETURN_IF_ERROR(ParseRobot("robots[" + std::to_string(r) + "]", (*f)[r],
                               csv_directory, &p.robots[r]));
  }
  RETURN_IF_ERROR(Field("", j, "ranges", true, &f));
  if (!f->is_array()) return TypeError("ranges", "an array", *f);
  p.ranges.resize(f->size());
  for (size_t i = 0; i < f->size(); ++i) {
    RETURN_IF_ERROR(
        ParseRange("ranges[" + std::to_string(i) + "]", (*f)[i], &p.ranges[i]));
  }
  RETURN_IF_ERROR(Field("", j, "estimate_range_bias", false, &f));
  if (f != nullptr) {
    if (!f->is_boolean()) {
      return TypeError("estimate_range_bias", "true or false", *f);
    }
    p.estimate_range_bias = f->get<bool>();
  }
  RETURN_IF_ERROR(Field("", j, "max_odometry_gap", false, &f));
  if (f != nullptr) {
    RETURN_IF_ERROR(
        GetNumber("max_odometry_gap", *f, &o.stream.max_odometry_gap));
  }
  RETURN_IF_ERROR(Field("", j, "increment_variance_floor", false, &f));
  if (f != nullptr) {
    RETURN_IF_ERROR(GetNumber("increment_variance_floor", *f,
                              &o.stream.increment_variance_floor));
  }
  RETURN_IF_ERROR(Field("", j, "reference", false, &f));
  if (f != nullptr) RETURN_IF_ERROR(GetString("reference", *f, &o.reference));
  *problem = std::move(p);
  *options = std::move(o);
  return Status::Ok();
}

std::string StreamDocumentJson(const StreamProblem& problem,
                               const StreamDocumentOptions* options,
                               int decimals) {
  const double scale = std::pow(10.0, decimals);
  auto round = [scale](double x) {
    return NumberOrNull(std::round(x * scale) / scale);
  };
  auto array = [&](const std::vector<double>& values) {
    json a = json::array();
    for (const double x : values) a.push_back(round(x));
    return a;
  };
  json robots = json::array();
  for (const StreamRobot& robot : problem.robots) {
    json r{{"id", robot.id},
           {"odometry",
            {{"t", array(robot.odometry.t)},
             {"x", array(robot.odometry.x)},
             {"y", array(robot.odometry.y)},
             {"theta", array(robot.odometry.theta)}}},
           {"odometry_noise",
            {{"along_per_m", robot.noise.along_per_m},
             {"cross_per_m", robot.noise.cross_per_m},
             {"heading_per_rad", robot.noise.heading_per_rad},
             {"heading_per_m", robot.noise.heading_per_m}}}};
    if (!robot.antennas.empty()) {
      json antennas = json::object();
      for (const auto& [name, p] : robot.antennas) {
        antennas[name] = json::array({round(p.x()), round(p.y())});
      }
      r["antennas"] = antennas;
    }
    robots.push_back(r);
  }
  json ranges = json::array();
  for (const StreamRange& range : problem.ranges) {
    json r{{"t", round(range.t)},
           {"from", range.from},
           {"to", range.to},
           {"range", round(range.range)},
           {"sigma", round(range.sigma)}};
    if (!range.from_antenna.empty()) r["from_antenna"] = range.from_antenna;
    if (!range.to_antenna.empty()) r["to_antenna"] = range.to_antenna;
    ranges.push_back(r);
  }
  json j{{"robots", robots},
         {"ranges", ranges},
         {"estimate_range_bias", problem.estimate_range_bias}};
  if (options != nullptr) {
    const StreamOptions defaults;
    if (options->stream.max_odometry_gap != defaults.max_odometry_gap) {
      j["max_odometry_gap"] = options->stream.max_odometry_gap;
    }
    if (options->stream.increment_variance_floor !=
        defaults.increment_variance_floor) {
      j["increment_variance_floor"] = options->stream.increment_variance_floor;
    }
    if (!options->reference.empty()) j["reference"] = options->reference;
  }
  return j.dump(-1, ' ', false, json::error_handler_t::replace) + "\n";
}

json RangeBiasJson(const TeamResult& team) {
  json biases = json::array();
  for (const TeamRangeBias& b : team.range_biases) {
    json bj{{"from", team.robots[b.robot_a].id},
            {"to", team.robots[b.robot_b].id},
            {"value", NumberOrNull(b.value)},
            {"sigma", NumberOrNull(b.sigma)},
            {"observable", b.observable},
            {"known_geometry_sigma", NumberOrNull(b.known_geometry_sigma)},
            // null when infinite (a shift of the frames matches a bias
            // exactly) or when the bias was not estimated
            {"motion_inflation", NumberOrNull(b.motion_inflation)}};
    if (!b.message.empty()) bj["message"] = b.message;
    biases.push_back(bj);
  }
  return biases;
}

std::string StreamReportJson(const StreamResult& result) {
  json j = TeamReport(result.team);
  j["dropped_ranges"] = DroppedJson(result.dropped_ranges);
  if (!result.team.range_biases.empty()) {
    j["range_bias"] = RangeBiasJson(result.team);
  }
  return DumpReport(j);
}

bool IsStreamInput(int argc, char** argv) {
  const std::string path = InputPath(argc, argv);
  if (path.empty()) return false;
  std::string text;
  if (!ReadInputText(path, &text).ok()) return false;
  if (IsStreamDocument(text)) return true;
  // Not valid JSON but written as a stream: let the stream reader say where.
  return json::parse(text, nullptr, false).is_discarded() &&
         (text.find("\"odometry\"") != std::string::npos ||
          text.find("\"odometry_csv\"") != std::string::npos);
}

Status StreamOptionsFromFlags(const TeamFlags& flags,
                              const StreamDocumentOptions& document,
                              const StreamProblem& problem,
                              StreamOptions* options) {
  *options = document.stream;
  if (!flags.max_odometry_gap.empty()) {
    char* end = nullptr;
    options->max_odometry_gap =
        std::strtod(flags.max_odometry_gap.c_str(), &end);
    if (end == flags.max_odometry_gap.c_str() || *end != '\0') {
      return Status::InvalidArgument(
          "--max_odometry_gap=" + flags.max_odometry_gap +
          ": give a number of seconds");
    }
  }
  const std::string reference =
      flags.reference.empty() ? document.reference : flags.reference;
  if (!reference.empty()) {
    options->team.reference = -1;
    for (size_t r = 0; r < problem.robots.size(); ++r) {
      if (problem.robots[r].id == reference) {
        options->team.reference = static_cast<int>(r);
      }
    }
    if (options->team.reference < 0) {
      return Status::InvalidArgument(
          (flags.reference.empty() ? "\"reference\": " : "--reference=") +
          reference + ": no robot of that id in " + flags.input);
    }
  }
  options->team.compute_covariance = !flags.no_covariance;
  return Status::Ok();
}

int RunStreamCli(int argc, char** argv) {
  TeamFlags flags;
  Status s = ParseTeamFlags(argc, argv, TeamMode::kStream, &flags);
  if (flags.help) {
    std::printf("%s", kStreamUsage);
    return 0;
  }
  if (!s.ok()) return FailReport(s, flags.output);
  StreamProblem problem;
  StreamDocumentOptions document;
  s = ReadStreamInput(flags.input, &problem, &document);
  if (!s.ok()) return FailReport(s, flags.output);
  StreamOptions options;
  s = StreamOptionsFromFlags(flags, document, problem, &options);
  if (!s.ok()) return FailReport(s, flags.output);
  const StreamResult result = EstimateStream(problem, options);
  if (result.team.robots.empty()) {
    json extra = json::object();
    if (!result.dropped_ranges.empty()) {
      extra["dropped_ranges"] = DroppedJson(result.dropped_ranges);
    }
    Status failure = result.status;
    if (failure.code() == StatusCode::kInvalidArgument) {
      failure = Status::InvalidArgument(InputName(flags.input) + ": " +
                                        failure.message());
    }
    return FailReport(failure, flags.output, extra);
  }
  if (!result.status.ok()) {
    std::fprintf(stderr, "rangepose: %s\n", result.status.ToString().c_str());
  }
  s = WriteOutput(flags.output, StreamReportJson(result));
  if (!s.ok()) return FailReport(s, "-");
  return ExitCode(result.status);
}

}  // namespace cli
}  // namespace rangepose
