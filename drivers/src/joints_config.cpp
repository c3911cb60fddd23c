#include "armeye/drivers/joints_config.hpp"

#include <yaml-cpp/yaml.h>

#include "armeye/core/text.hpp"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <numbers>
#include <set>
#include <sstream>

namespace armeye {
namespace {

class Reader {
 public:
  Reader(std::vector<std::string>* problems) : problems_(problems) {}

  void Problem(const std::string& key, const std::string& what) {
    problems_->push_back(key + ": " + what);
  }

  /// Reports keys of a map section that are not in `known`.
  void CheckKeys(const YAML::Node& node, const std::string& key,
                 std::initializer_list<const char*> known) {
    if (!node.IsMap()) {
      Problem(key, "must be a mapping");
      return;
    }
    for (const auto& kv : node) {
      const std::string k = kv.first.as<std::string>("");
      bool ok = false;
      for (const char* n : known) ok = ok || k == n;
      if (!ok) Problem(key + "." + k, "unknown key");
    }
  }

  template <typename T>
  bool Get(const YAML::Node& node, const char* name, const std::string& prefix, T* out,
           bool required = false) {
    const YAML::Node v = node[name];
    const std::string key = prefix.empty() ? name : prefix + "." + name;
    if (!v) {
      if (required) Problem(key, "missing");
      return false;
    }
    try {
      *out = v.as<T>();
      return true;
    } catch (const YAML::Exception&) {
      Problem(key,
              std::string("is not a ") + TypeName<T>() + " (got '" + v.as<std::string>("?") + "')");
      return false;
    }
  }

  /// An angle (or angular rate) given as <base>_rad<unit> or <base>_deg<unit>, exactly one.
  void GetAngle(const YAML::Node& node, const std::string& base, const std::string& unit,
                const std::string& prefix, double* rad) {
    const std::string as_rad = base + "_rad" + unit, as_deg = base + "_deg" + unit;
    const bool has_rad = static_cast<bool>(node[as_rad]), has_deg = static_cast<bool>(node[as_deg]);
    if (has_rad && has_deg) {
      Problem(prefix + "." + as_rad, "give " + as_rad + " or " + as_deg + ", not both");
    } else if (has_deg) {
      double deg = 0;
      if (Get(node, as_deg.c_str(), prefix, &deg)) *rad = deg * std::numbers::pi / 180.0;
    } else {
      Get(node, as_rad.c_str(), prefix, rad, true);
    }
  }

 private:
  template <typename T>
  static const char* TypeName() {
    if constexpr (std::is_same_v<T, bool>) return "boolean";
    if constexpr (std::is_integral_v<T>) return "integer";
    if constexpr (std::is_floating_point_v<T>) return "number";
    return "string";
  }
  std::vector<std::string>* problems_;
};

std::string At(const char* list, std::size_t i) {
  return std::string(list) + "[" + std::to_string(i) + "]";
}

}  // namespace

double JointConfig::CountsPerRad() const {
  return counts_per_rev * gear_ratio / (2.0 * std::numbers::pi);
}

std::int32_t JointConfig::ToCounts(double position_rad) const {
  const double c = std::round(position_rad * CountsPerRad()) + double(zero_offset_counts);
  constexpr double lo = std::numeric_limits<std::int32_t>::min();
  constexpr double hi = std::numeric_limits<std::int32_t>::max();
  if (!(c >= lo)) return std::numeric_limits<std::int32_t>::min();
  if (c > hi) return std::numeric_limits<std::int32_t>::max();
  return static_cast<std::int32_t>(c);
}

double JointConfig::ToRad(std::int64_t counts) const {
  return double(counts - zero_offset_counts) / CountsPerRad();
}

double JointConfig::RateToCounts(double rate_rad) const {
  return std::abs(rate_rad * CountsPerRad());
}

bool ModbusConfig::SplitTcp(std::string* host, int* port) const {
  const auto colon = tcp.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 >= tcp.size()) return false;
  char* end = nullptr;
  const long p = std::strtol(tcp.c_str() + colon + 1, &end, 10);
  if (*end != '\0' || p < 0 || p > 65535) return false;
  *host = tcp.substr(0, colon);
  *port = static_cast<int>(p);
  return true;
}

const char* ToString(SimFault::Type t) {
  switch (t) {
    case SimFault::Type::kDropFrames:
      return "drop_frames";
    case SimFault::Type::kSilentHeartbeat:
      return "silent_heartbeat";
    case SimFault::Type::kEmcy:
      return "emcy";
    case SimFault::Type::kModbusTimeout:
      return "modbus_timeout";
    case SimFault::Type::kStuckEncoder:
      return "stuck_encoder";
    case SimFault::Type::kEstop:
      return "estop";
    case SimFault::Type::kCorruptFrames:
      return "corrupt_frames";
    case SimFault::Type::kBusOff:
      return "bus_off";
  }
  return "unknown";
}

bool ParseSimFaultType(const std::string& text, SimFault::Type* type) {
  for (SimFault::Type t :
       {SimFault::Type::kDropFrames, SimFault::Type::kSilentHeartbeat, SimFault::Type::kEmcy,
        SimFault::Type::kModbusTimeout, SimFault::Type::kStuckEncoder, SimFault::Type::kEstop,
        SimFault::Type::kCorruptFrames, SimFault::Type::kBusOff}) {
    if (text == ToString(t)) {
      *type = t;
      return true;
    }
  }
  return false;
}

ConfigError::ConfigError(const std::string& source, std::vector<std::string> problems)
    : std::runtime_error([&] {
        std::string s;
        for (const std::string& p : problems) {
          if (!s.empty()) s += '\n';
          s += OneLine(source + ": " + p);
        }
        return s;
      }()),
      problems_([&] {
        for (std::string& p : problems) p = OneLine(p);
        return std::move(problems);
      }()) {}

std::vector<std::size_t> BusConfig::JointsOn(JointConfig::Bus bus) const {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < joints.size(); ++i) {
    if (joints[i].bus == bus) out.push_back(i);
  }
  return out;
}

bool BusConfig::IsValid(std::string* error) const {
  const std::vector<std::string> p = Problems();
  if (!p.empty() && error) *error = p.front();
  return p.empty();
}

std::vector<std::string> BusConfig::Problems() const {
  std::vector<std::string> p;
  auto add = [&](const std::string& key, const std::string& what) {
    p.push_back(key + ": " + what);
  };
  if (joints.empty()) add("joints", "no joints configured");
  std::set<std::string> names;
  std::set<int> nodes, units;
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const JointConfig& j = joints[i];
    const std::string k = At("joints", i);
    if (j.name.empty()) add(k + ".name", "missing or empty");
    if (!names.insert(j.name).second) add(k + ".name", "'" + j.name + "' is used twice");
    if (j.bus == JointConfig::Bus::kCan) {
      if (j.node_id < 1 || j.node_id > 127) {
        add(k + ".node_id", "must be 1..127 (got " + std::to_string(j.node_id) + ")");
      } else if (!nodes.insert(j.node_id).second) {
        add(k + ".node_id", std::to_string(j.node_id) + " is used twice on the CAN bus");
      }
      if (!can) add("can", "missing, but joint '" + j.name + "' is on bus can");
    } else {
      if (j.unit_id < 1 || j.unit_id > 247) {
        add(k + ".unit_id", "must be 1..247 (got " + std::to_string(j.unit_id) + ")");
      } else if (!units.insert(j.unit_id).second) {
        add(k + ".unit_id", std::to_string(j.unit_id) + " is used twice on the Modbus");
      }
      if (!modbus) add("modbus", "missing, but joint '" + j.name + "' is on bus modbus");
    }
    if (!(j.counts_per_rev > 0) || !std::isfinite(j.counts_per_rev)) {
      add(k + ".counts_per_rev", "must be > 0");
    }
    if (!(j.gear_ratio != 0) || !std::isfinite(j.gear_ratio))
      add(k + ".gear_ratio", "must be non-zero");
    if (!std::isfinite(j.min_rad) || !std::isfinite(j.max_rad) || !(j.min_rad < j.max_rad)) {
      add(k + ".min_rad", "must be finite and below max_rad");
    } else if (j.counts_per_rev > 0 && std::isfinite(j.gear_ratio) && j.gear_ratio != 0) {
      const double lim =
          std::max(std::abs(j.min_rad), std::abs(j.max_rad)) * std::abs(j.CountsPerRad()) +
          std::abs(double(j.zero_offset_counts));
      if (lim > 2.0e9) add(k + ".max_rad", "range does not fit 32-bit encoder counts");
    }
    if (!(j.max_velocity_rad_s > 0) || !std::isfinite(j.max_velocity_rad_s)) {
      add(k + ".max_velocity_rad_s", "must be > 0");
    }
    if (!(j.max_acceleration_rad_s2 > 0) || !std::isfinite(j.max_acceleration_rad_s2)) {
      add(k + ".max_acceleration_rad_s2", "must be > 0");
    }
  }
  if (can) {
    if (can->interface.empty()) add("can.interface", "missing");
    if (can->interface.rfind("virtual:", 0) == 0 && can->interface.size() == 8) {
      add("can.interface", "virtual: needs a socket path");
    }
    if (can->sync_period_us < 500 || can->sync_period_us > 1000000) {
      add("can.sync_period_us", "must be 500..1000000");
    }
    if (can->heartbeat_period_ms < 1 || can->heartbeat_period_ms > 10000) {
      add("can.heartbeat_period_ms", "must be 1..10000");
    }
    if (can->heartbeat_timeout_ms <= can->heartbeat_period_ms) {
      add("can.heartbeat_timeout_ms",
          "must exceed heartbeat_period_ms (" + std::to_string(can->heartbeat_period_ms) + ")");
    }
    if (can->sdo_timeout_ms < 1 || can->sdo_timeout_ms > 10000)
      add("can.sdo_timeout_ms", "must be 1..10000");
    if (can->pdo_timeout_cycles < 1) add("can.pdo_timeout_cycles", "must be >= 1");
  }
  if (modbus) {
    std::string host;
    int port = 0;
    if (modbus->tcp.empty() == !modbus->rtu.has_value()) {
      add("modbus", "needs exactly one of tcp and rtu");
    } else if (!modbus->tcp.empty() && !modbus->SplitTcp(&host, &port)) {
      add("modbus.tcp", "'" + modbus->tcp + "' is not host:port");
    }
    if (modbus->rtu) {
      const ModbusRtuConfig& r = *modbus->rtu;
      if (r.device.empty()) add("modbus.rtu.device", "missing");
      if (r.baud <= 0) add("modbus.rtu.baud", "must be > 0");
      if (r.parity != 'N' && r.parity != 'E' && r.parity != 'O')
        add("modbus.rtu.parity", "must be N, E or O");
      if (r.data_bits < 5 || r.data_bits > 8) add("modbus.rtu.data_bits", "must be 5..8");
      if (r.stop_bits != 1 && r.stop_bits != 2) add("modbus.rtu.stop_bits", "must be 1 or 2");
    }
    if (modbus->timeout_ms < 1 || modbus->timeout_ms > 10000)
      add("modbus.timeout_ms", "must be 1..10000");
    if (modbus->retries < 0 || modbus->retries > 10) add("modbus.retries", "must be 0..10");
    std::string err;
    if (!modbus->registers.IsValid(&err)) p.push_back("modbus." + err);
    if (modbus->estop_discrete_input < -1 || modbus->estop_discrete_input > 65535) {
      add("modbus.estop_discrete_input", "must be -1 (none) or 0..65535");
    }
    if (modbus->estop_unit_id != -1 && !units.count(modbus->estop_unit_id)) {
      add("modbus.estop_unit_id", "is not the unit of a Modbus joint");
    }
  }
  for (std::size_t i = 0; i < simulation.faults.size(); ++i) {
    const SimFault& f = simulation.faults[i];
    const std::string k = "simulation.drives." + At("faults", i);
    if (!f.IsBusWide() && !names.count(f.joint)) {
      add(k + ".joint", "'" + f.joint + "' is not a configured joint");
    }
    if (f.type == SimFault::Type::kBusOff && !can) add(k + ".type", "bus_off needs a can section");
    if (f.after_s < 0 && !f.on_signal) add(k, "needs after_s >= 0 or on_signal: true");
    if (!(f.rate > 0 && f.rate <= 1)) add(k + ".rate", "must be in (0, 1]");
  }
  if (!(simulation.noise_counts >= 0)) add("simulation.drives.noise_counts", "must be >= 0");
  if (simulation.realtime_priority < 0 || simulation.realtime_priority > 99) {
    add("simulation.drives.realtime_priority", "must be 0 (off) or 1..99");
  }
  return p;
}

BusConfig ParseBusConfig(const YAML::Node& root, const std::string& source,
                         std::vector<std::string>* problems) {
  BusConfig c;
  c.source = source;
  Reader r(problems);
  if (!root.IsMap()) {
    r.Problem("<top level>", "must be a mapping");
    return c;
  }
  if (const YAML::Node robot = root["robot"]) {
    r.Get(robot, "name", "robot", &c.robot_name);
  }
  const YAML::Node joints = root["joints"];
  if (joints && !joints.IsSequence()) r.Problem("joints", "must be a list");
  if (joints && joints.IsSequence()) {
    for (std::size_t i = 0; i < joints.size(); ++i) {
      const YAML::Node j = joints[i];
      const std::string k = At("joints", i);
      r.CheckKeys(j, k,
                  {"name", "bus", "node_id", "unit_id", "counts_per_rev", "gear_ratio",
                   "zero_offset_counts", "min_rad", "max_rad", "max_velocity_rad_s",
                   "max_acceleration_rad_s2", "min_deg", "max_deg", "max_velocity_deg_s",
                   "max_acceleration_deg_s2"});
      if (!j.IsMap()) continue;
      JointConfig jc;
      r.Get(j, "name", k, &jc.name, true);
      std::string bus;
      if (r.Get(j, "bus", k, &bus, true)) {
        if (bus == "can") {
          jc.bus = JointConfig::Bus::kCan;
          r.Get(j, "node_id", k, &jc.node_id, true);
        } else if (bus == "modbus") {
          jc.bus = JointConfig::Bus::kModbus;
          r.Get(j, "unit_id", k, &jc.unit_id, true);
        } else {
          r.Problem(k + ".bus", "must be can or modbus (got '" + bus + "')");
        }
      }
      r.Get(j, "counts_per_rev", k, &jc.counts_per_rev, true);
      r.Get(j, "gear_ratio", k, &jc.gear_ratio);
      r.Get(j, "zero_offset_counts", k, &jc.zero_offset_counts);
      r.GetAngle(j, "min", "", k, &jc.min_rad);
      r.GetAngle(j, "max", "", k, &jc.max_rad);
      r.GetAngle(j, "max_velocity", "_s", k, &jc.max_velocity_rad_s);
      r.GetAngle(j, "max_acceleration", "_s2", k, &jc.max_acceleration_rad_s2);
      c.joints.push_back(jc);
    }
  }
  if (const YAML::Node can = root["can"]) {
    r.CheckKeys(can, "can",
                {"interface", "sync_period_us", "heartbeat_timeout_ms", "heartbeat_period_ms",
                 "sdo_timeout_ms", "pdo_timeout_cycles"});
    CanConfig cc;
    if (can.IsMap()) {
      r.Get(can, "interface", "can", &cc.interface, true);
      r.Get(can, "sync_period_us", "can", &cc.sync_period_us);
      r.Get(can, "heartbeat_timeout_ms", "can", &cc.heartbeat_timeout_ms);
      r.Get(can, "heartbeat_period_ms", "can", &cc.heartbeat_period_ms);
      r.Get(can, "sdo_timeout_ms", "can", &cc.sdo_timeout_ms);
      r.Get(can, "pdo_timeout_cycles", "can", &cc.pdo_timeout_cycles);
    }
    c.can = cc;
  }
  if (const YAML::Node mb = root["modbus"]) {
    r.CheckKeys(mb, "modbus",
                {"tcp", "rtu", "timeout_ms", "retries", "word_order", "registers",
                 "estop_discrete_input", "estop_unit_id"});
    ModbusConfig mc;
    if (mb.IsMap()) {
      r.Get(mb, "tcp", "modbus", &mc.tcp);
      if (const YAML::Node rtu = mb["rtu"]) {
        r.CheckKeys(rtu, "modbus.rtu", {"device", "baud", "parity", "data_bits", "stop_bits"});
        ModbusRtuConfig rc;
        if (rtu.IsMap()) {
          r.Get(rtu, "device", "modbus.rtu", &rc.device, true);
          r.Get(rtu, "baud", "modbus.rtu", &rc.baud);
          std::string parity;
          if (r.Get(rtu, "parity", "modbus.rtu", &parity)) {
            rc.parity = parity.size() == 1 ? parity[0] : '?';
          }
          r.Get(rtu, "data_bits", "modbus.rtu", &rc.data_bits);
          r.Get(rtu, "stop_bits", "modbus.rtu", &rc.stop_bits);
        }
        mc.rtu = rc;
      }
      r.Get(mb, "timeout_ms", "modbus", &mc.timeout_ms);
      r.Get(mb, "retries", "modbus", &mc.retries);
      std::string order;
      if (r.Get(mb, "word_order", "modbus", &order) &&
          !modbus::ParseWordOrder(order, &mc.registers.word_order)) {
        r.Problem("modbus.word_order", "must be big or little (got '" + order + "')");
      }
      if (const YAML::Node regs = mb["registers"]) {
        r.CheckKeys(regs, "modbus.registers",
                    {"control_word", "target", "status_word", "actual_position", "actual_velocity",
                     "fault_code"});
        if (regs.IsMap()) {
          const std::string k = "modbus.registers";
          r.Get(regs, "control_word", k, &mc.registers.control_word);
          r.Get(regs, "target", k, &mc.registers.target);
          r.Get(regs, "status_word", k, &mc.registers.status_word);
          r.Get(regs, "actual_position", k, &mc.registers.actual_position);
          r.Get(regs, "actual_velocity", k, &mc.registers.actual_velocity);
          r.Get(regs, "fault_code", k, &mc.registers.fault_code);
        }
      }
      r.Get(mb, "estop_discrete_input", "modbus", &mc.estop_discrete_input);
      r.Get(mb, "estop_unit_id", "modbus", &mc.estop_unit_id);
    }
    c.modbus = mc;
  }
  if (const YAML::Node sim = root["simulation"]) {
    // simulation is shared with other areas (scene, camera): only our keys are read here.
    if (!sim.IsMap()) {
      r.Problem("simulation", "must be a mapping");
    } else {
      r.Get(sim, "spawn_drives", "simulation", &c.simulation.spawn_drives);
      if (const YAML::Node drives = sim["drives"]) {
        r.CheckKeys(drives, "simulation.drives", {"noise_counts", "realtime_priority", "faults"});
        if (drives.IsMap()) {
          r.Get(drives, "noise_counts", "simulation.drives", &c.simulation.noise_counts);
          r.Get(drives, "realtime_priority", "simulation.drives", &c.simulation.realtime_priority);
          const YAML::Node faults = drives["faults"];
          if (faults && !faults.IsSequence())
            r.Problem("simulation.drives.faults", "must be a list");
          if (faults && faults.IsSequence()) {
            for (std::size_t i = 0; i < faults.size(); ++i) {
              const std::string k = "simulation.drives." + At("faults", i);
              const YAML::Node f = faults[i];
              r.CheckKeys(f, k, {"joint", "type", "after_s", "on_signal", "rate", "code"});
              if (!f.IsMap()) continue;
              SimFault sf;
              r.Get(f, "joint", k, &sf.joint);
              std::string type;
              if (r.Get(f, "type", k, &type, true) && !ParseSimFaultType(type, &sf.type)) {
                r.Problem(k + ".type",
                          "unknown fault '" + type +
                              "' (drop_frames, silent_heartbeat, emcy, modbus_timeout, "
                              "stuck_encoder, estop)");
              }
              r.Get(f, "after_s", k, &sf.after_s);
              r.Get(f, "on_signal", k, &sf.on_signal);
              r.Get(f, "rate", k, &sf.rate);
              int code = sf.code;
              if (r.Get(f, "code", k, &code)) sf.code = static_cast<std::uint16_t>(code);
              c.simulation.faults.push_back(sf);
            }
          }
        }
      }
    }
  }
  return c;
}

namespace {

BusConfig Finish(const YAML::Node& root, const std::string& source) {
  std::vector<std::string> problems;
  BusConfig c = ParseBusConfig(root, source, &problems);
  if (const char* env = std::getenv("ARMEYE_CAN_INTERFACE"); env && *env && c.can) {
    c.can->interface = env;
  }
  if (const char* env = std::getenv("ARMEYE_MODBUS_TCP");
      env && *env && c.modbus && !c.modbus->rtu) {
    c.modbus->tcp = env;
  }
  if (problems.empty()) problems = c.Problems();
  if (!problems.empty()) throw ConfigError(source, problems);
  return c;
}

}  // namespace

BusConfig LoadBusConfig(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw std::runtime_error(path + ": cannot read the configuration file");
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(path + ": YAML error at line " + std::to_string(e.mark.line + 1) +
                             ": " + OneLine(e.msg));
  }
  return Finish(root, path);
}

BusConfig LoadBusConfigFromString(const std::string& yaml, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(source + ": YAML error at line " + std::to_string(e.mark.line + 1) +
                             ": " + OneLine(e.msg));
  }
  return Finish(root, source);
}

}  // namespace armeye
