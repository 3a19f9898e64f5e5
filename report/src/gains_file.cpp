// Reading gains.json: see report/include/fjtune/report/gains_file.hpp.
#include "fjtune/report/gains_file.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>
#include <nlohmann/json.hpp>

#include "fjtune/error.hpp"

namespace fjtune::report {

GainsFile read_gains_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(fmt::format("{}: cannot read the gains file", path));
  std::stringstream text;
  text << in.rdbuf();
  return read_gains_text(text.str(), path);
}

GainsFile read_gains_text(const std::string& text, const std::string& path) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(fmt::format("{}: not valid JSON (byte {}): {}", path, e.byte, e.what()));
  } catch (const nlohmann::json::exception& e) {  // e.g. a number out of range (found by fuzzing)
    throw InputError(fmt::format("{}: not valid JSON: {}", path, e.what()));
  }
  if (!j.is_object()) throw InputError(fmt::format("{}: expected a JSON object with \"controller\" and \"gains\"", path));
  const auto c = j.find("controller");
  const auto names = controller_names();
  if (c == j.end() || !c->is_string() || std::find(names.begin(), names.end(), c->get<std::string>()) == names.end())
    throw InputError(fmt::format("{}: \"controller\" must be one of \"{}\"", path, fmt::join(names, "\", \"")));
  GainsFile out;
  out.controller = controller_kind(c->get<std::string>());
  if (const auto s = j.find("status"); s != j.end()) {
    if (!s->is_string()) throw InputError(fmt::format("{}: \"status\" must be a string", path));
    out.status = s->get<std::string>();
    if (out.status == "failed")
      throw InputError(fmt::format("{}: the tuning that wrote it failed (\"status\": \"failed\"); its gains are not a "
                                   "result: tune again", path));
    if (out.status != "ok" && out.status != "interrupted" && out.status != "time_limit" && out.status != "infeasible")
      throw InputError(fmt::format("{}: \"status\" must be ok, interrupted, time_limit or infeasible, got \"{}\"", path,
                                   out.status.substr(0, 40)));
    if (out.status != "ok")
      fmt::print(stderr, "warning: {}: the tuning that wrote it did not finish (\"status\": \"{}\"): its gains are the "
                         "best it had found\n", path, out.status);
  }
  // A number per gain (one joint) or an array of n numbers (an arm of n joints), the same n for all.
  std::optional<int> joints;
  if (const auto n = j.find("joints"); n != j.end()) {
    if (!n->is_number_integer() || n->get<long long>() < 1 || n->get<long long>() > kMaxJoints)
      throw InputError(fmt::format("{}: \"joints\" must be an integer in [1, {}]", path, kMaxJoints));
    joints = static_cast<int>(n->get<long long>());
  }
  // The values of `key`.`name`: one number, or an array of the file's joints.
  const auto values = [&](const std::string& key, const std::string& name, const nlohmann::json& v, bool non_negative) {
    const auto valid = [&](const nlohmann::json& x) {
      return x.is_number() && std::isfinite(x.get<double>()) && !(non_negative && x.get<double>() < 0);
    };
    const std::string rule = non_negative ? "a finite number >= 0" : "a finite number";
    std::vector<double> out;
    if (v.is_array()) {
      if (v.size() < 2 || v.size() > static_cast<std::size_t>(kMaxJoints))
        throw InputError(fmt::format("{}: {}.{} must be {} or an array of one per joint (2 … {}), got {} values", path, key,
                                     name, rule, kMaxJoints, v.size()));
      for (const auto& x : v) {
        if (!valid(x)) throw InputError(fmt::format("{}: {}.{} must hold {} per joint", path, key, name, rule));
        out.push_back(x.get<double>());
      }
    } else {
      if (!valid(v)) throw InputError(fmt::format("{}: {}.{} must be {}", path, key, name, rule));
      out.push_back(v.get<double>());
    }
    const int n = static_cast<int>(out.size());
    if (!joints) joints = n;
    if (n != *joints)
      throw InputError(fmt::format("{}: {}.{} has {} value{}, but the file is for {} joint{} (one value per joint)", path, key,
                                   name, n, n == 1 ? "" : "s", *joints, *joints == 1 ? "" : "s"));
    return out;
  };
  const auto g = j.find("gains");
  if (g == j.end() || !g->is_object()) throw InputError(fmt::format("{}: \"gains\" must be an object {{name: value}}", path));
  for (const auto& [name, value] : g->items()) {
    bool known = false;
    for (const GainInfo& info : gains_of(out.controller)) known = known || info.name == name;
    if (!known) throw InputError(fmt::format("{}: gains.{} is not a gain of the {} controller", path, name, *c));
  }
  for (const GainInfo& info : gains_of(out.controller)) {
    const auto v = g->find(std::string(info.name));
    if (v == g->end()) throw InputError(fmt::format("{}: gains.{} is missing", path, info.name));
    out.gains.emplace_back(std::string(info.name), values("gains", std::string(info.name), *v, true));
  }
  if (const auto n = j.find("nominal"); n != j.end()) {
    if (!n->is_object()) throw InputError(fmt::format("{}: \"nominal\" must be an object {{parameter: value}}", path));
    for (const auto& [name, value] : n->items())
      if (param_index(name) == kParamInfo.size())
        throw InputError(fmt::format("{}: nominal.{} is not a plant parameter", path, name));
    for (const ParamInfo& info : kParamInfo)
      if (const auto v = n->find(std::string(info.name)); v != n->end())
        out.nominal.emplace_back(std::string(info.name), values("nominal", std::string(info.name), *v, false));
  }
  out.joints = joints.value_or(1);
  return out;
}

std::vector<std::string> gains_as_sets(const GainsFile& g) {
  const std::string c = to_string(g.controller);
  std::vector<std::string> sets{"controller.type=\"" + c + "\""};
  for (const auto& [name, values] : g.gains) {
    std::vector<std::string> v;
    for (double x : values) v.push_back(fmt::format("{:.17g}", x));
    sets.push_back(values.size() == 1 ? fmt::format("controller.{}.{}={}", c, name, v[0])
                                      : fmt::format("controller.{}.{}=[{}]", c, name, fmt::join(v, ", ")));
  }
  return sets;
}

void check_joints(const GainsFile& g, int joints, const std::string& path) {
  if (g.joints != joints)
    throw InputError(fmt::format("{}: holds the gains of {} joint{}, but the config has plant.joints = {}", path, g.joints,
                                 g.joints == 1 ? "" : "s", joints));
}

}  // namespace fjtune::report

namespace fjtune::report {

std::vector<std::string> nominal_differences(const GainsFile& g, const Scenario& scenario) {
  std::vector<std::string> out;
  for (const auto& [name, tuned_on] : g.nominal)
    for (std::size_t j = 0; j < tuned_on.size() && j < static_cast<std::size_t>(scenario.joints); ++j) {
      const double here = scenario.nominal[j].*kParamInfo[param_index(name)].member;
      if (std::abs(here - tuned_on[j]) > 1e-12 * std::max(std::abs(here), std::abs(tuned_on[j])))
        out.push_back(fmt::format("{}{} {:.6g} (tuned on {:.6g})", name, tuned_on.size() == 1 ? std::string() : fmt::format("_{}", j + 1),
                                  here, tuned_on[j]));
    }
  return out;
}

}  // namespace fjtune::report
