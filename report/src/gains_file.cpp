// Reading gains.json: see report/include/fjtune/report/gains_file.hpp.
#include "fjtune/report/gains_file.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <fstream>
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
  const auto g = j.find("gains");
  if (g == j.end() || !g->is_object()) throw InputError(fmt::format("{}: \"gains\" must be an object {{name: value}}", path));
  for (const auto& [name, value] : g->items()) {
    bool known = false;
    for (const GainInfo& info : gains_of(out.controller)) known = known || info.name == name;
    if (!known) throw InputError(fmt::format("{}: gains.{} is not a gain of the {} controller", path, name, *c));
    if (!value.is_number() || !std::isfinite(value.get<double>()) || value.get<double>() < 0)
      throw InputError(fmt::format("{}: gains.{} must be a finite number >= 0", path, name));
  }
  for (const GainInfo& info : gains_of(out.controller)) {
    const auto v = g->find(std::string(info.name));
    if (v == g->end()) throw InputError(fmt::format("{}: gains.{} is missing", path, info.name));
    out.gains.emplace_back(std::string(info.name), v->get<double>());
  }
  if (const auto n = j.find("nominal"); n != j.end()) {
    if (!n->is_object()) throw InputError(fmt::format("{}: \"nominal\" must be an object {{parameter: value}}", path));
    for (const auto& [name, value] : n->items()) {
      if (param_index(name) == kParamInfo.size())
        throw InputError(fmt::format("{}: nominal.{} is not a plant parameter", path, name));
      if (!value.is_number() || !std::isfinite(value.get<double>()))
        throw InputError(fmt::format("{}: nominal.{} must be a finite number", path, name));
    }
    for (const ParamInfo& info : kParamInfo)
      if (const auto v = n->find(std::string(info.name)); v != n->end())
        out.nominal.emplace_back(std::string(info.name), v->get<double>());
  }
  return out;
}

std::vector<std::string> gains_as_sets(const GainsFile& g) {
  const std::string c = to_string(g.controller);
  std::vector<std::string> sets{"controller.type=\"" + c + "\""};
  for (const auto& [name, value] : g.gains) sets.push_back(fmt::format("controller.{}.{}={:.17g}", c, name, value));
  return sets;
}

}  // namespace fjtune::report

namespace fjtune::report {

std::vector<std::string> nominal_differences(const GainsFile& g, const PlantParams<double>& nominal) {
  std::vector<std::string> out;
  for (const auto& [name, tuned_on] : g.nominal) {
    const double here = nominal.*kParamInfo[param_index(name)].member;
    if (std::abs(here - tuned_on) > 1e-12 * std::max(std::abs(here), std::abs(tuned_on)))
      out.push_back(fmt::format("{} {:.6g} (tuned on {:.6g})", name, here, tuned_on));
  }
  return out;
}

}  // namespace fjtune::report
