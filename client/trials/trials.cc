#include "client/trials/trials.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <tuple>

#include "worker/runner/sweep.h"

namespace perch::trials {
namespace {

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false;
  for (char ch : line) {
    if (ch == '"') {
      quoted = !quoted;
    } else if (ch == ',' && !quoted) {
      out.push_back(cur);
      cur.clear();
    } else if (ch != '\r') {
      cur += ch;
    }
  }
  out.push_back(cur);
  for (auto& s : out) {
    while (!s.empty() && s.front() == ' ') s.erase(s.begin());
    while (!s.empty() && s.back() == ' ') s.pop_back();
  }
  return out;
}

bool ParseNumber(const std::string& text, double* v) {
  if (text.empty()) return false;
  char* end = nullptr;
  *v = std::strtod(text.c_str(), &end);
  return end != text.c_str() && *end == '\0' && std::isfinite(*v);
}

bool ParseObserved(const std::string& s, Observed* o) {
  static const std::pair<const char*, Observed> kNames[] = {
      {"success", Observed::kSuccess}, {"no_latch", Observed::kNoLatch},
      {"jam", Observed::kJam},         {"pad_failure", Observed::kPadFailure},
      {"slip", Observed::kSlip},       {"unknown_failure", Observed::kUnknownFailure},
      {"failure", Observed::kFailure}};
  for (const auto& [name, value] : kNames) {
    if (s == name) {
      *o = value;
      return true;
    }
  }
  return false;
}

}  // namespace

const char* ObservedName(Observed o) {
  switch (o) {
    case Observed::kSuccess:
      return "success";
    case Observed::kNoLatch:
      return "no_latch";
    case Observed::kJam:
      return "jam";
    case Observed::kPadFailure:
      return "pad_failure";
    case Observed::kSlip:
      return "slip";
    case Observed::kUnknownFailure:
      return "unknown_failure";
    case Observed::kFailure:
      return "failure";
  }
  return "?";
}

StatusOr<std::vector<Trial>> ReadTrials(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status::NotFound(path + ": cannot open the trials file");
  std::string line;
  int line_no = 0;
  std::vector<std::string> header;
  std::map<std::string, int> col;
  std::vector<Trial> trials;
  std::vector<std::string> problems;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    const auto fields = SplitCsv(line);
    if (header.empty()) {
      header = fields;
      for (size_t i = 0; i < header.size(); ++i) col[header[i]] = static_cast<int>(i);
      for (const char* required :
           {"configuration", "normal_velocity_m_s", "tangential_velocity_m_s", "outcome"}) {
        if (!col.count(required)) {
          return Status::InvalidArgument(path + ":" + std::to_string(line_no) +
                                         ": the header lacks the column '" + required +
                                         "' (see TRIALS_FORMAT.md)");
        }
      }
      continue;
    }
    auto get = [&](const char* name) -> std::string {
      auto it = col.find(name);
      if (it == col.end() || it->second >= static_cast<int>(fields.size())) return "";
      return fields[static_cast<size_t>(it->second)];
    };
    const std::string where = path + ":" + std::to_string(line_no) + ": ";
    if (fields.size() != header.size()) {
      problems.push_back(where + std::to_string(fields.size()) + " fields, the header has " +
                         std::to_string(header.size()));
      continue;
    }
    Trial t;
    t.line = line_no;
    t.id = get("trial");
    t.configuration = get("configuration");
    t.gripper = get("gripper");
    t.trace = get("trace");
    std::string bad;
    if (t.configuration.empty()) bad += " configuration is empty;";
    double fixed_surface = 90, fixed_pitch = 0;
    const bool built_in =
        runner::BuiltInConfiguration(t.configuration, &fixed_surface, &fixed_pitch);
    t.surface_angle = fixed_surface;
    t.pitch = fixed_pitch;
    if (const std::string s = get("surface_angle_deg"); !s.empty()) {
      if (!ParseNumber(s, &t.surface_angle) || t.surface_angle < 0 || t.surface_angle > 180) {
        bad += " surface_angle_deg '" + s + "' is not in [0, 180];";
      }
    } else if (!built_in && !t.configuration.empty()) {
      bad += " surface_angle_deg is empty and '" + t.configuration +
             "' is not a built-in configuration;";
    }
    if (const std::string s = get("pitch_deg"); !s.empty()) {
      if (!ParseNumber(s, &t.pitch) || std::fabs(t.pitch) > 80) {
        bad += " pitch_deg '" + s + "' is not in [-80, 80];";
      }
    }
    const std::string vn = get("normal_velocity_m_s"), vt = get("tangential_velocity_m_s");
    if (!ParseNumber(vn, &t.normal_velocity) || !(t.normal_velocity > 0) ||
        t.normal_velocity > 50) {
      bad += " normal_velocity_m_s '" + vn + "' must be a speed towards the surface in (0, 50];";
    }
    if (!ParseNumber(vt, &t.tangential_velocity) || std::fabs(t.tangential_velocity) > 50) {
      bad += " tangential_velocity_m_s '" + vt + "' must be a number in [-50, 50];";
    }
    const std::string outcome = get("outcome");
    if (!ParseObserved(outcome, &t.outcome)) {
      bad += " outcome '" + outcome +
             "' is not one of success, no_latch, jam, pad_failure, slip, unknown_failure;";
    }
    if (!bad.empty()) {
      bad.pop_back();
      problems.push_back(where + bad.substr(1));
      continue;
    }
    trials.push_back(std::move(t));
  }
  if (header.empty()) return Status::InvalidArgument(path + ": no header line");
  if (!problems.empty()) {
    std::string msg = path + ": " + std::to_string(problems.size()) +
                      " row(s) with missing or impossible values (fix or remove them):";
    for (const auto& p : problems) msg += "\n  " + p;
    return Status::InvalidArgument(msg);
  }
  return trials;
}

std::vector<envelope::MeasuredPoint> Summarise(const std::vector<Trial>& trials) {
  std::map<std::tuple<std::string, double, double>, envelope::MeasuredPoint> groups;
  for (const Trial& t : trials) {
    auto& p = groups[{t.configuration, t.normal_velocity, t.tangential_velocity}];
    p.configuration = t.configuration;
    p.normal_velocity = t.normal_velocity;
    p.tangential_velocity = t.tangential_velocity;
    ++p.n;
    p.k += t.outcome == Observed::kSuccess;
  }
  std::vector<envelope::MeasuredPoint> out;
  for (auto& [key, p] : groups) out.push_back(p);
  return out;
}

}  // namespace perch::trials
