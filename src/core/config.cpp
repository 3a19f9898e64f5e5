// TOML configuration: one schema of keys drives reading, checking, writing and documenting.
#include "fjtune/config.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <toml++/toml.h>

#include "fjtune/error.hpp"

namespace fjtune {
namespace {

enum class FieldType { Real, Integer, Boolean, Choice, Waypoints };

struct Field {
  std::string key;  // dotted, e.g. "plant.Jm"
  FieldType type;
  std::string unit;
  std::string meaning;
  std::function<double&(Scenario&)> real = nullptr;
  std::function<long long&(Scenario&)> integer = nullptr;
  std::function<bool&(Scenario&)> boolean = nullptr;
  std::vector<std::string> choices = {};
  std::function<void(Scenario&, int)> set_choice = nullptr;   // index into choices
  std::function<int(const Scenario&)> get_choice = nullptr;
};

Field real(std::string key, std::string unit, std::string meaning,
           std::function<double&(Scenario&)> ref) {
  return {std::move(key), FieldType::Real, std::move(unit), std::move(meaning), std::move(ref)};
}
Field boolean(std::string key, std::string meaning, std::function<bool&(Scenario&)> ref) {
  Field f{std::move(key), FieldType::Boolean, "", std::move(meaning)};
  f.boolean = std::move(ref);
  return f;
}
Field choice(std::string key, std::string meaning, std::vector<std::string> choices,
             std::function<void(Scenario&, int)> set, std::function<int(const Scenario&)> get) {
  Field f{std::move(key), FieldType::Choice, "", std::move(meaning)};
  f.choices = std::move(choices);
  f.set_choice = std::move(set);
  f.get_choice = std::move(get);
  return f;
}

const std::vector<Field>& schema() {
  static const std::vector<Field> fields = [] {
    std::vector<Field> v;
    for (const char* section : {"plant", "nominal"}) {
      const bool is_plant = std::string(section) == "plant";
      for (const ParamInfo& info : kParamInfo) {
        if (!is_plant && info.name == "N") continue;  // shared: plant.N only
        auto member = info.member;
        v.push_back(real(std::string(section) + "." + std::string(info.name), std::string(info.unit),
                         info.name == "N" ? std::string(info.meaning) : std::string(is_plant ? "true " : "nominal ") + std::string(info.meaning),
                         is_plant ? std::function<double&(Scenario&)>([member](Scenario& s) -> double& { return s.plant.*member; })
                                  : std::function<double&(Scenario&)>([member](Scenario& s) -> double& { return s.nominal.*member; })));
      }
    }
    v.push_back(real("drive.Vdc", "V", "voltage limit, |V| <= Vdc", [](Scenario& s) -> double& { return s.drive.Vdc; }));
    v.push_back(real("drive.Imax", "A", "current limit; torque command limited to Kt_nom Imax", [](Scenario& s) -> double& { return s.drive.Imax; }));

    v.push_back(choice("trajectory.type", "reference shape", {"cubic", "quintic", "waypoints"},
                       [](Scenario& s, int i) { s.trajectory.type = static_cast<TrajectoryType>(i); },
                       [](const Scenario& s) { return static_cast<int>(s.trajectory.type); }));
    v.push_back(real("trajectory.qi", "rad", "initial link angle (start at rest in equilibrium)", [](Scenario& s) -> double& { return s.trajectory.qi; }));
    v.push_back(real("trajectory.qf", "rad", "final link angle (cubic, quintic)", [](Scenario& s) -> double& { return s.trajectory.qf; }));
    v.push_back(real("trajectory.tf", "s", "duration of the move (cubic, quintic)", [](Scenario& s) -> double& { return s.trajectory.tf; }));
    v.push_back(choice("trajectory.waypoint_shape", "shape of each waypoint move", {"cubic", "quintic"},
                       [](Scenario& s, int i) { s.trajectory.waypoint_shape = static_cast<MoveShape>(i); },
                       [](const Scenario& s) { return static_cast<int>(s.trajectory.waypoint_shape); }));
    {
      Field f{"trajectory.waypoints", FieldType::Waypoints, "rad, s, s",
              "moves from qi: [{ q = angle, move = duration, hold = time held after }, ...] (waypoints)"};
      v.push_back(f);
    }

    v.push_back(real("simulation.Ts", "s", "control sample period", [](Scenario& s) -> double& { return s.simulation.Ts; }));
    v.push_back(real("simulation.t_end", "s", "simulated time", [](Scenario& s) -> double& { return s.simulation.t_end; }));
    v.push_back(choice("simulation.integrator", "plant integrator: rk4 (fast) or cvode (reference)", {"rk4", "cvode"},
                       [](Scenario& s, int i) { s.simulation.integrator = static_cast<IntegratorKind>(i); },
                       [](const Scenario& s) { return static_cast<int>(s.simulation.integrator); }));
    {
      Field f{"simulation.n_sub", FieldType::Integer, "1", "RK4 substeps per sample"};
      v.push_back(f);
    }
    v.push_back(real("current_loop.bandwidth_hz", "Hz", "current-loop bandwidth fc (Kp = L_nom wc, Ki = R_nom wc)", [](Scenario& s) -> double& { return s.current_loop.bandwidth_hz; }));

    v.push_back(choice("controller.type", "position controller (--controller overrides)", {"pi", "smc"},
                       [](Scenario& s, int i) { s.controller = static_cast<ControllerKind>(i); },
                       [](const Scenario& s) { return static_cast<int>(s.controller); }));
    v.push_back(real("controller.pi.kp_theta", "1/s", "position gain", [](Scenario& s) -> double& { return s.pi.kp_theta; }));
    v.push_back(real("controller.pi.kp_omega", "N m s/rad", "speed proportional gain", [](Scenario& s) -> double& { return s.pi.kp_omega; }));
    v.push_back(real("controller.pi.ki_omega", "N m/rad", "speed integral gain", [](Scenario& s) -> double& { return s.pi.ki_omega; }));
    v.push_back(boolean("controller.pi.deflection_comp", "add the nominal static spring deflection to theta_ref", [](Scenario& s) -> bool& { return s.pi.deflection_comp; }));
    v.push_back(real("controller.smc.K1", "1/s", "sliding-surface slope, S = K1 e_theta + e_Omega", [](Scenario& s) -> double& { return s.smc.K1; }));
    v.push_back(real("controller.smc.Ks", "N m", "switching gain", [](Scenario& s) -> double& { return s.smc.Ks; }));
    v.push_back(real("controller.smc.phi", "rad/s", "boundary-layer width (0: pure sign)", [](Scenario& s) -> double& { return s.smc.phi; }));
    v.push_back(boolean("controller.smc.load_comp", "rigid-joint gravity load estimate in u_eq", [](Scenario& s) -> bool& { return s.smc.load_comp; }));
    v.push_back(boolean("controller.smc.deflection_comp", "add the nominal static spring deflection to theta_ref", [](Scenario& s) -> bool& { return s.smc.deflection_comp; }));

    v.push_back(real("sensors.motor_counts", "counts/rev", "motor encoder counts per motor revolution (0: ideal)", [](Scenario& s) -> double& { return s.sensors.motor_counts; }));
    v.push_back(real("sensors.link_counts", "counts/rev", "link encoder counts per link revolution (0: ideal)", [](Scenario& s) -> double& { return s.sensors.link_counts; }));
    v.push_back(choice("sensors.speed", "motor speed measurement: ideal, or encoder_difference (filtered)", {"ideal", "encoder_difference"},
                       [](Scenario& s, int i) { s.sensors.speed = static_cast<SpeedSensing>(i); },
                       [](const Scenario& s) { return static_cast<int>(s.sensors.speed); }));
    v.push_back(real("sensors.speed_filter_hz", "Hz", "first-order filter cut-off of the encoder-difference speed", [](Scenario& s) -> double& { return s.sensors.speed_filter_hz; }));
    v.push_back(real("sensors.current_noise_std", "A", "Gaussian current-measurement noise, standard deviation", [](Scenario& s) -> double& { return s.sensors.current_noise_std; }));
    v.push_back(real("sensors.speed_noise_std", "rad/s", "Gaussian speed-measurement noise, standard deviation", [](Scenario& s) -> double& { return s.sensors.speed_noise_std; }));
    {
      Field f{"sensors.seed", FieldType::Integer, "1", "seed of the measurement noise"};
      v.push_back(f);
    }
    return v;
  }();
  return fields;
}

// Integer keys are few; they are read and written here rather than through references.
void set_integer(Scenario& s, const std::string& key, long long value) {
  if (key == "simulation.n_sub") s.simulation.n_sub = static_cast<int>(value);
  else if (key == "sensors.seed") s.sensors.seed = static_cast<std::uint64_t>(value);
}
long long get_integer(const Scenario& s, const std::string& key) {
  if (key == "simulation.n_sub") return s.simulation.n_sub;
  return static_cast<long long>(s.sensors.seed);
}
// The rule an integer key obeys before it reaches the scenario: n_sub in [1, 1e6], seed >= 0.
std::pair<long long, long long> integer_range(const std::string& key) {
  if (key == "simulation.n_sub") return {1, 1000000};
  return {0, std::numeric_limits<long long>::max()};
}

const Field* find_field(const std::string& key) {
  for (const Field& f : schema())
    if (f.key == key) return &f;
  return nullptr;
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1])});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string suggestion(const std::string& key) {
  if (key == "nominal.N") return " (N is known exactly and shared: set plant.N)";
  const Field* best = nullptr;
  std::size_t best_d = 4;
  for (const Field& f : schema()) {
    const std::size_t d = edit_distance(key, f.key);
    if (d < best_d) best_d = d, best = &f;
  }
  return best ? fmt::format(" (did you mean {}?)", best->key) : std::string();
}

std::string format_real(double v) {
  std::string s = fmt::format("{}", v);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";  // keep it a TOML float
  return s;
}

// Where each key came from: a line of the file, or a --set argument.
class Origins {
 public:
  explicit Origins(std::string file) : file_(std::move(file)) {}
  void from_file(const std::string& key, const toml::source_region& region) {
    origin_[key] = fmt::format("{}:{}: ", file_, region.begin.line);
  }
  void from_set(const std::string& key, const std::string& argument) {
    origin_[key] = fmt::format("--set {}: ", argument);
  }
  std::string operator()(const std::string& key) const {
    // A waypoint's own key "trajectory.waypoints[2].q" has its list's origin.
    auto it = origin_.find(key.substr(0, key.find('[')));
    if (it == origin_.end()) it = origin_.find(key);
    return it == origin_.end() ? std::string() : it->second;
  }

 private:
  std::string file_;
  std::map<std::string, std::string> origin_;
};

std::string type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::array: return "an array";
    case toml::node_type::table: return "a table";
    default: return "a date or time";
  }
}

std::vector<Waypoint> read_waypoints(const toml::node& node, const std::string& where) {
  const toml::array* list = node.as_array();
  if (!list) throw InputError(fmt::format("{}trajectory.waypoints must be an array of tables {{ q, move, hold }}, got {}", where, type_name(node)));
  std::vector<Waypoint> out;
  for (std::size_t i = 0; i < list->size(); ++i) {
    const std::string key = fmt::format("trajectory.waypoints[{}]", i);
    const toml::table* t = (*list)[i].as_table();
    if (!t) throw InputError(fmt::format("{}{} must be a table {{ q = rad, move = s, hold = s }}, got {}", where, key, type_name((*list)[i])));
    Waypoint wp;
    bool has_q = false, has_move = false;
    for (const auto& [name, value] : *t) {
      const std::string n(name.str());
      const std::optional<double> x = value.value<double>();
      if (!x || value.is_boolean()) throw InputError(fmt::format("{}{}.{} must be a number, got {}", where, key, n, type_name(value)));
      if (n == "q") wp.q = *x, has_q = true;
      else if (n == "move") wp.move = *x, has_move = true;
      else if (n == "hold") wp.hold = *x;
      else throw InputError(fmt::format("{}{}: unknown key {} (a waypoint has q, move, hold)", where, key, n));
    }
    if (!has_q || !has_move) throw InputError(fmt::format("{}{} needs q (rad) and move (s)", where, key));
    out.push_back(wp);
  }
  return out;
}

void apply(Scenario& s, const Field& f, const toml::node& node, const std::string& where) {
  switch (f.type) {
    case FieldType::Real: {
      if (!node.is_number()) throw InputError(fmt::format("{}{} must be a number ({}), got {}", where, f.key, f.unit, type_name(node)));
      const double v = *node.value<double>();
      f.real(s) = v;
      if (f.key == "plant.N") s.nominal.N = v;
      break;
    }
    case FieldType::Integer: {
      if (!node.is_integer()) throw InputError(fmt::format("{}{} must be an integer, got {}", where, f.key, type_name(node)));
      const long long v = *node.value<long long>();
      const auto [lo, hi] = integer_range(f.key);
      if (v < lo || v > hi) throw InputError(fmt::format("{}{} must be in [{}, {}], got {}", where, f.key, lo, hi, v));
      set_integer(s, f.key, v);
      break;
    }
    case FieldType::Boolean:
      if (!node.is_boolean()) throw InputError(fmt::format("{}{} must be true or false, got {}", where, f.key, type_name(node)));
      f.boolean(s) = *node.value<bool>();
      break;
    case FieldType::Choice: {
      const std::optional<std::string> v = node.is_string() ? node.value<std::string>() : std::nullopt;
      const auto it = v ? std::find(f.choices.begin(), f.choices.end(), *v) : f.choices.end();
      if (it == f.choices.end())
        throw InputError(fmt::format("{}{} must be one of {}, got {}", where, f.key, fmt::join(f.choices, ", "),
                                     v ? "\"" + *v + "\"" : type_name(node)));
      f.set_choice(s, static_cast<int>(it - f.choices.begin()));
      break;
    }
    case FieldType::Waypoints:
      s.trajectory.waypoints = read_waypoints(node, where);
      break;
  }
}

// Walks the table; every leaf must be a key of the schema.
void apply_table(Scenario& s, const toml::table& table, const std::string& prefix, Origins& origins,
                 const std::map<std::string, std::string>& set_arguments) {
  for (const auto& [name, node] : table) {
    const std::string key = prefix.empty() ? std::string(name.str()) : prefix + "." + std::string(name.str());
    const Field* f = find_field(key);
    if (auto it = set_arguments.find(key); it != set_arguments.end()) origins.from_set(key, it->second);
    else origins.from_file(key, node.source());
    if (!f && node.is_table()) {
      apply_table(s, *node.as_table(), key, origins, set_arguments);
      continue;
    }
    if (!f) throw InputError(fmt::format("{}unknown key {}{}", origins(key), key, suggestion(key)));
    apply(s, *f, node, origins(key));
  }
}

// Parses "KEY=VALUE": VALUE as a TOML value, or, when it is not one, as a bare string
// (so `--set simulation.integrator=cvode` needs no quotes).
std::pair<std::string, std::unique_ptr<toml::node>> parse_set(const std::string& argument) {
  const auto eq = argument.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError(fmt::format("--set {}: expected KEY=VALUE", argument));
  std::string key = argument.substr(0, eq);
  const std::string text = argument.substr(eq + 1);
  key.erase(key.find_last_not_of(" \t") + 1);
  try {
    toml::table t = toml::parse("v = " + text);
    if (t.size() == 1 && t.contains("v")) {
      std::unique_ptr<toml::node> node;
      t["v"].visit([&](auto& n) { node = std::make_unique<std::remove_cvref_t<decltype(n)>>(n); });
      return {key, std::move(node)};
    }
  } catch (const toml::parse_error&) {
  }
  const bool bare = !text.empty() && std::all_of(text.begin(), text.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
  if (!bare) throw InputError(fmt::format("--set {}: {} is not a TOML value", argument, text));
  return {key, std::make_unique<toml::value<std::string>>(text)};
}

void insert_at(toml::table& root, const std::string& key, std::unique_ptr<toml::node> node,
               const std::string& argument) {
  toml::table* t = &root;
  std::size_t start = 0;
  for (std::size_t dot; (dot = key.find('.', start)) != std::string::npos; start = dot + 1) {
    const std::string part = key.substr(start, dot - start);
    toml::node* child = t->get(part);
    if (!child) child = &t->insert_or_assign(part, toml::table{}).first->second;
    if (!child->is_table())
      throw InputError(fmt::format("--set {}: {} is a value, not a table", argument, key.substr(0, dot)));
    t = child->as_table();
  }
  node->visit([&](auto& n) { t->insert_or_assign(key.substr(start), std::move(n)); });
}

toml::table parse_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(fmt::format("{}: cannot read the file", path));
  std::stringstream buffer;
  buffer << in.rdbuf();
  try {
    return toml::parse(buffer.str(), path);
  } catch (const toml::parse_error& e) {
    throw InputError(fmt::format("{}:{}:{}: TOML syntax error: {}", path, e.source().begin.line,
                                 e.source().begin.column, e.description()));
  }
}

std::string value_text(const Scenario& s, const Field& f) {
  Scenario copy = s;
  switch (f.type) {
    case FieldType::Real: return format_real(f.real(copy));
    case FieldType::Integer: return fmt::format("{}", get_integer(s, f.key));
    case FieldType::Boolean: return f.boolean(copy) ? "true" : "false";
    case FieldType::Choice: return fmt::format("\"{}\"", f.choices[static_cast<std::size_t>(f.get_choice(s))]);
    case FieldType::Waypoints: {
      std::vector<std::string> items;
      for (const Waypoint& w : s.trajectory.waypoints)
        items.push_back(fmt::format("{{ q = {}, move = {}, hold = {} }}", format_real(w.q), format_real(w.move), format_real(w.hold)));
      return fmt::format("[{}]", fmt::join(items, ", "));
    }
  }
  return "";
}

std::string type_text(const Field& f) {
  switch (f.type) {
    case FieldType::Real: return "real";
    case FieldType::Integer: return "integer";
    case FieldType::Boolean: return "boolean";
    case FieldType::Choice: return fmt::format("{}", fmt::join(f.choices, " | "));
    case FieldType::Waypoints: return "array of tables";
  }
  return "";
}

}  // namespace

Scenario load_scenario(const std::optional<std::string>& path, const std::vector<std::string>& sets) {
  toml::table root = path ? parse_file(*path) : toml::table{};
  std::map<std::string, std::string> set_arguments;
  for (const std::string& argument : sets) {
    auto [key, node] = parse_set(argument);
    insert_at(root, key, std::move(node), argument);
    set_arguments[key] = argument;
  }
  Scenario s;
  Origins origins(path.value_or("(defaults)"));
  apply_table(s, root, "", origins, set_arguments);
  validate(s, std::cref(origins));
  return s;
}

std::string to_toml(const Scenario& s, const std::vector<std::string>& header, bool with_comments) {
  std::string out;
  for (const std::string& line : header) out += "# " + line + "\n";
  std::string section;
  for (const Field& f : schema()) {
    const auto dot = f.key.rfind('.');
    const std::string table = f.key.substr(0, dot);
    if (table != section) {
      out += fmt::format("{}[{}]\n", out.empty() ? "" : "\n", table);
      section = table;
    }
    const std::string line = fmt::format("{} = {}", f.key.substr(dot + 1), value_text(s, f));
    if (with_comments) {
      const std::string unit = f.unit.empty() || f.unit == "1" ? "" : "[" + f.unit + "] ";
      out += fmt::format("{:<28} # {}{}\n", line, unit, f.meaning);
    } else {
      out += line + "\n";
    }
  }
  return out;
}

std::vector<KeyDoc> config_keys() {
  std::vector<KeyDoc> out;
  const Scenario defaults;
  for (const Field& f : schema()) out.push_back({f.key, type_text(f), f.unit, value_text(defaults, f), f.meaning});
  return out;
}

}  // namespace fjtune
