// perch-twin's campaign writer: a launcher campaign from a calibration design.
#include "campaign.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "rng.h"

namespace twin {
namespace {

std::string Where(const std::string& path, const YAML::Node& n) {
  return path + ":" + std::to_string(n.Mark().line + 1);
}

std::string DirectoryOf(const std::string& path) {
  const auto slash = path.rfind('/');
  return slash == std::string::npos ? "" : path.substr(0, slash + 1);
}

bool ToDouble(const YAML::Node& n, double* v) {
  if (!n.IsScalar()) return false;
  try {
    *v = n.as<double>();
  } catch (const YAML::Exception&) {
    return false;
  }
  return std::isfinite(*v);
}

}  // namespace

std::string ApplySetting(const std::string& key, const std::string& text, Params* p) {
  if (key == "gripper.preset") {
    return GripperPreset(text, &p->gripper)
               ? ""
               : "unknown gripper preset '" + text + "' (dry-adhesive or microspine)";
  }
  const std::string suffix = ".enabled";
  if (key.rfind("effects.", 0) == 0 && key.size() > suffix.size() &&
      key.compare(key.size() - suffix.size(), suffix.size(), suffix) == 0) {
    const std::string name = key.substr(8, key.size() - 8 - suffix.size());
    for (const EffectParam& e : EffectLibrary()) {
      if (name != e.effect) continue;
      if (text != "true" && text != "false") return key + ": expected true or false";
      p->effects.*(e.enabled) = text == "true";
      return "";
    }
    return key + ": unknown effect '" + name + "'";
  }
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0') return key + ": '" + text + "' is not a number";
  if (key.rfind("effects.", 0) == 0) {
    // A parameter in a model file does not switch its effect on by itself (enabled does).
    Effects probe = p->effects;
    const std::string err = SetParam(key, v, p);
    if (err.empty()) {
      for (const EffectParam& e : EffectLibrary()) {
        if (!(probe.*(e.enabled)) && key.rfind(std::string("effects.") + e.effect + ".", 0) == 0) {
          p->effects.*(e.enabled) = false;
        }
      }
    }
    return err;
  }
  return SetParam(key, v, p);
}

namespace {

void Flatten(const YAML::Node& n, const std::string& prefix,
             std::vector<std::pair<std::string, YAML::Node>>* out) {
  if (n.IsMap()) {
    for (const auto& kv : n) {
      Flatten(
          kv.second,
          prefix.empty() ? kv.first.as<std::string>() : prefix + "." + kv.first.as<std::string>(),
          out);
    }
  } else {
    out->push_back({prefix, n});
  }
}

std::string ReadAxis(const std::string& path, const YAML::Node& n, const std::string& what,
                     std::vector<double>* values) {
  if (!n || !n.IsMap())
    return Where(path, n) + ": " + what + " must be {min, max, count} or {values: [...]}";
  for (const auto& kv : n) {
    const std::string k = kv.first.as<std::string>();
    if (k != "min" && k != "max" && k != "count" && k != "values") {
      return Where(path, kv.first) + ": unknown key '" + k + "' in " + what +
             " (min, max, count or values)";
    }
  }
  if (n["values"]) {
    if (!n["values"].IsSequence() || n["values"].size() == 0) {
      return Where(path, n["values"]) + ": " + what + ".values must be a non-empty list";
    }
    for (const auto& v : n["values"]) {
      double x;
      if (!ToDouble(v, &x)) return Where(path, v) + ": " + what + ".values: not a number";
      values->push_back(x);
    }
    return "";
  }
  double lo, hi, count;
  if (!ToDouble(n["min"], &lo) || !ToDouble(n["max"], &hi) || !ToDouble(n["count"], &count) ||
      count < 1 || count != std::floor(count) || hi < lo) {
    return Where(path, n) + ": " + what + " needs numbers min <= max and an integer count >= 1";
  }
  const int k = static_cast<int>(count);
  for (int i = 0; i < k; ++i) values->push_back(k == 1 ? lo : lo + (hi - lo) * i / (k - 1));
  return "";
}

}  // namespace

std::string LoadDesign(const std::string& path, Design* d) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    return path + ": cannot read the design file";
  } catch (const YAML::Exception& e) {
    return path + ":" + std::to_string(e.mark.line + 1) + ": YAML error: " + e.msg;
  }
  if (!root.IsMap()) return path + ": a design is a YAML map (calibration.proto)";
  Params probe;  // settings are checked once here, applied per configuration later
  for (const auto& kv : root) {
    const std::string k = kv.first.as<std::string>();
    const YAML::Node& v = kv.second;
    if (k == "name") {
      d->name = v.as<std::string>();
    } else if (k == "trials_per_condition") {
      double n;
      if (!ToDouble(v, &n) || n < 1 || n > 100000 || n != std::floor(n)) {
        return Where(path, v) + ": trials_per_condition must be an integer in [1, 100000]";
      }
      d->trials_per_condition = static_cast<int>(n);
    } else if (k == "scatter") {
      if (!v.IsMap()) return Where(path, v) + ": scatter must be a map";
      for (const auto& s : v) {
        const std::string sk = s.first.as<std::string>();
        double x;
        if (!ToDouble(s.second, &x) || x < 0) {
          return Where(path, s.second) + ": scatter." + sk + " must be a number >= 0";
        }
        if (sk == "normal_velocity") {
          d->scatter_vn = x;
        } else if (sk == "tangential_velocity") {
          d->scatter_vt = x;
        } else if (sk == "pitch") {
          d->scatter_pitch = x;
        } else {
          return Where(path, s.first) + ": unknown scatter key '" + sk +
                 "' (normal_velocity, tangential_velocity, pitch)";
        }
      }
    } else if (k == "lapse") {
      if (!ToDouble(v, &d->lapse) || d->lapse < 0 || d->lapse > 0.5) {
        return Where(path, v) + ": lapse must be a probability in [0, 0.5]";
      }
    } else if (k == "sensor_noise") {
      double x;  // traces only: the twin writes none, but the value must still be valid
      if (!ToDouble(v, &x) || x < 0 || x > 10)
        return Where(path, v) + ": sensor_noise must be in [0, 10] N";
    } else if (k == "set") {
      if (!v.IsSequence()) return Where(path, v) + ": set must be a list of \"key=value\"";
      for (const auto& s : v) {
        const std::string text = s.as<std::string>();
        const auto eq = text.find('=');
        if (eq == std::string::npos)
          return Where(path, s) + ": set entry '" + text + "' is not key=value";
        const std::string err = ApplySetting(text.substr(0, eq), text.substr(eq + 1), &probe);
        if (!err.empty()) return Where(path, s) + ": " + err;
        d->set.push_back({text.substr(0, eq), text.substr(eq + 1)});
      }
    } else if (k == "model_file") {
      const std::string file = DirectoryOf(path) + v.as<std::string>();
      YAML::Node model;
      try {
        model = YAML::LoadFile(file);
      } catch (const YAML::Exception&) {
        return Where(path, v) + ": cannot read model_file '" + file + "'";
      }
      std::vector<std::pair<std::string, YAML::Node>> flat;
      Flatten(model, "", &flat);
      for (const auto& [key, node] : flat) {
        const std::string err = ApplySetting(key, node.as<std::string>(), &probe);
        if (!err.empty()) return Where(file, node) + ": " + err;
        d->set.push_back({key, node.as<std::string>()});
      }
    } else if (k == "configurations") {
      if (!v.IsSequence() || v.size() == 0)
        return Where(path, v) + ": configurations must be a non-empty list";
      for (const auto& c : v) {
        if (!c.IsMap()) return Where(path, c) + ": a configuration is a map with name and axes";
        DesignConfiguration dc;
        bool has_angle = false, has_pitch = false;
        for (const auto& ckv : c) {
          const std::string ck = ckv.first.as<std::string>();
          if (ck == "name") {
            dc.name = ckv.second.as<std::string>();
          } else if (ck == "surface_angle") {
            if (!ToDouble(ckv.second, &dc.surface_deg) || dc.surface_deg < 0 ||
                dc.surface_deg > 180) {
              return Where(path, ckv.second) + ": surface_angle must be in [0, 180] deg";
            }
            has_angle = true;
          } else if (ck == "pitch") {
            if (!ToDouble(ckv.second, &dc.pitch_deg) || std::fabs(dc.pitch_deg) > 80) {
              return Where(path, ckv.second) + ": pitch must be in [-80, 80] deg";
            }
            has_pitch = true;
          } else if (ck == "gripper") {
            dc.gripper = ckv.second.as<std::string>();
            Gripper g;
            if (!GripperPreset(dc.gripper, &g)) {
              return Where(path, ckv.second) + ": unknown gripper '" + dc.gripper +
                     "' (dry-adhesive or microspine)";
            }
          } else if (ck == "normal_velocity") {
            const std::string err = ReadAxis(path, ckv.second, "normal_velocity", &dc.vn);
            if (!err.empty()) return err;
          } else if (ck == "tangential_velocity") {
            const std::string err = ReadAxis(path, ckv.second, "tangential_velocity", &dc.vt);
            if (!err.empty()) return err;
          } else {
            return Where(path, ckv.first) + ": unknown configuration key '" + ck +
                   "' (name, surface_angle, pitch, gripper, normal_velocity, tangential_velocity)";
          }
        }
        if (dc.name.empty()) return Where(path, c) + ": a configuration needs a name";
        double angle, pitch;
        if (BuiltinConfiguration(dc.name, &angle, &pitch)) {
          if (!has_angle) dc.surface_deg = angle;
          if (!has_pitch) dc.pitch_deg = pitch;
        } else if (!has_angle) {
          return Where(path, c) + ": configuration '" + dc.name +
                 "' is not built in (vertical, vertical-20deg, inverted): give surface_angle";
        }
        if (dc.vn.empty())
          return Where(path, c) + ": configuration '" + dc.name + "' needs normal_velocity";
        if (dc.vt.empty()) dc.vt = {0.0};
        for (double x : dc.vn) {
          if (x <= 0)
            return Where(path, c) + ": normal velocities must be > 0 (towards the surface)";
        }
        d->configurations.push_back(dc);
      }
    } else {
      return Where(path, kv.first) + ": unknown key '" + k +
             "' (name, trials_per_condition, scatter, lapse, sensor_noise, model_file, set, "
             "configurations)";
    }
  }
  if (d->configurations.empty()) return path + ": the design has no configurations";
  return "";
}

// ---------------------------------------------------------------------------------------
Perturbation DrawPerturbation(uint64_t seed) {
  // A second lab's uncertainty about its own gear (1 sigma, truncated at 2.5 sigma): foam
  // from batch to batch, damping the least certain; the truss and rebound spring from a
  // spring tester; stroke and mass measured; inertia from a pendulum test; pads' size.
  Rng rng(seed, Stream::kPerturb, 0);
  auto draw = [&](double sd) {
    double z = rng.Normal();
    z = std::max(-2.5, std::min(2.5, z));
    return 1.0 + sd * z;
  };
  Perturbation d;
  d.foam_k = draw(0.12);
  d.foam_b = draw(0.20);
  d.collapse_k = draw(0.08);
  d.stroke = draw(0.05);
  d.inertia = draw(0.12);
  d.mass = draw(0.02);
  d.limit_size = draw(0.10);
  d.rebound_k = draw(0.08);
  return d;
}

std::string Perturbation::Describe() const {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "foam.stiffness x%.4f, foam.normal_damping x%.4f, "
                "gripper.truss.collapse_stiffness x%.4f, gripper.truss.stroke x%.4f, "
                "body.inertia x%.4f, body.mass x%.4f, limit-surface size x%.4f, "
                "rebound.stiffness x%.4f",
                foam_k, foam_b, collapse_k, stroke, inertia, mass, limit_size, rebound_k);
  return buf;
}

void ApplyPerturbation(const Perturbation& d, Params* p) {
  p->foam_k *= d.foam_k;
  p->foam_b *= d.foam_b;
  p->gripper.collapse_stiffness *= d.collapse_k;
  p->gripper.stroke *= d.stroke;
  p->inertia *= d.inertia;
  p->mass *= d.mass;
  p->gripper.limit_size *= d.limit_size;
  p->rebound_k *= d.rebound_k;
}

// ---------------------------------------------------------------------------------------
std::string RunCampaign(const Design& design, const SynthOptions& o, std::vector<TrialRow>* rows,
                        CampaignStats* stats) {
  const int trials = o.trials > 0 ? o.trials : design.trials_per_condition;
  const double lapse = o.lapse >= 0 ? o.lapse : design.lapse;
  const Perturbation perturbation = o.perturb ? DrawPerturbation(o.perturb_seed) : Perturbation{};
  rows->clear();
  uint64_t index = 0;  // global trial index: keys every draw of the trial
  for (const DesignConfiguration& dc : design.configurations) {
    // The configuration's preset, else the design model's, then the model's other settings.
    std::string gripper = dc.gripper.empty() ? "dry-adhesive" : dc.gripper;
    for (const auto& [key, text] : design.set) {
      if (key == "gripper.preset" && dc.gripper.empty()) gripper = text;
    }
    Params p = DefaultParams(gripper);
    for (const auto& [key, text] : design.set) {
      if (key == "gripper.preset") continue;
      const std::string err = ApplySetting(key, text, &p);
      if (!err.empty()) return err;
    }
    for (const auto& [key, text] : o.set) {
      const std::string err = ApplySetting(key, text, &p);
      if (!err.empty()) return "--set " + key + "=" + text + ": " + err;
    }
    for (const EffectParam& e : EffectLibrary()) {
      if (o.effects.*(e.enabled)) {
        p.effects.*(e.enabled) = true;
        p.effects.*(e.value) = o.effects.*(e.value);
      }
    }
    if (o.perturb) ApplyPerturbation(perturbation, &p);
    for (double vn : dc.vn) {
      for (double vt : dc.vt) {
        for (int k = 0; k < trials; ++k, ++index) {
          Rng scatter(o.seed, Stream::kScatter, index);
          Scenario sc;
          sc.surface_deg = dc.surface_deg;
          sc.vn = std::max(0.01, vn + o.scatter_scale * design.scatter_vn * scatter.Normal());
          sc.vt = vt + o.scatter_scale * design.scatter_vt * scatter.Normal();
          sc.pitch_deg = dc.pitch_deg + o.scatter_scale * design.scatter_pitch * scatter.Normal();
          Params trial = p;
          if (p.effects.spine_engagement) {
            Rng spines(o.seed, Stream::kSpines, index);
            double u[12];
            for (double& x : u) x = spines.Uniform();
            trial.spine_fraction =
                DrawSpines(p.gripper.slide, p.effects.spine_engagement_engage_length, u).Fraction();
          }
          const Result r = Simulate(trial, sc);
          ++stats->simulated;
          ++stats->counts[static_cast<int>(r.outcome)];
          TrialRow row;
          row.configuration = dc.name;
          row.gripper = p.gripper.name;
          row.surface_deg = dc.surface_deg;
          row.pitch_deg = dc.pitch_deg;
          row.vn = vn;
          row.vt = vt;
          row.outcome = OutcomeName(r.outcome);
          if (r.outcome == Outcome::kSolverError) row.outcome = "unknown_failure";
          if (Rng(o.seed, Stream::kLapse, index).Uniform() < lapse) {
            row.outcome = "unknown_failure";  // a misfire or miss: outside the model
            ++stats->lapses;
          }
          // Success/failure only: a lab that does not record modes cannot tell a misfire
          // from a failure either (trials format: `failure`).
          if (o.modeless && row.outcome != "success") row.outcome = "failure";
          if (Rng(o.seed, Stream::kMissing, index).Uniform() < o.missing) {
            ++stats->dropped;
            continue;
          }
          rows->push_back(row);
        }
      }
    }
  }
  // Flight order: a random permutation (Fisher-Yates), numbered 1..N.
  Rng order(o.seed, Stream::kOrder, 0);
  for (size_t i = rows->size(); i > 1; --i) {
    const size_t j = std::min(i - 1, static_cast<size_t>(order.Uniform() * i));
    std::swap((*rows)[i - 1], (*rows)[j]);
  }
  for (size_t i = 0; i < rows->size(); ++i) (*rows)[i].trial = static_cast<int>(i + 1);
  stats->written = static_cast<int>(rows->size());
  return "";
}

void WriteTrials(const std::vector<TrialRow>& rows, const std::string& comment, std::ostream& out) {
  if (!comment.empty()) out << "# " << comment << "\n";
  out << "trial,configuration,surface_angle_deg,pitch_deg,gripper,normal_velocity_m_s,"
         "tangential_velocity_m_s,outcome,trace\n";
  char buf[64];
  auto num = [&](double x) {
    std::snprintf(buf, sizeof buf, "%.6g", x);
    return std::string(buf);
  };
  for (const TrialRow& r : rows) {
    out << r.trial << "," << r.configuration << "," << num(r.surface_deg) << "," << num(r.pitch_deg)
        << "," << r.gripper << "," << num(r.vn) << "," << num(r.vt) << "," << r.outcome << ",\n";
  }
}

}  // namespace twin
