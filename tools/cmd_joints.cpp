// armeye joints --config <file> [--move j1,j2,...] [--json]: read (and move) the arm's joints.
#include <algorithm>
#include <cmath>
#include <ctime>
#include <iomanip>
#include <iostream>
#include <memory>
#include <numbers>
#include <sstream>

#include "armeye/drivers/can_bus.hpp"
#include "armeye/drivers/joints_factory.hpp"
#include "command.hpp"

namespace armeye::cli {
namespace {

struct JointsCliOptions {
  std::string config;
  std::string move;
  double settle_tolerance_rad = 5e-4;
  double timeout_s = 20.0;
  bool json = false;
};

std::vector<double> ParseMove(const std::string& text, const BusConfig& c) {
  std::vector<double> q;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || !std::isfinite(v)) {
      throw std::runtime_error("--move: '" + item + "' is not a number (radians)");
    }
    q.push_back(v);
  }
  if (q.size() != c.joints.size()) {
    throw std::runtime_error("--move: " + std::to_string(q.size()) + " values for " +
                             std::to_string(c.joints.size()) + " joints");
  }
  for (std::size_t i = 0; i < q.size(); ++i) {
    const JointConfig& j = c.joints[i];
    if (q[i] < j.min_rad || q[i] > j.max_rad) {
      std::ostringstream s;
      s << "--move: joint " << j.name << " target " << q[i] << " rad is outside joints[" << i
        << "] min_rad/max_rad [" << j.min_rad << ", " << j.max_rad << "]";
      throw std::runtime_error(s.str());
    }
  }
  return q;
}

nlohmann::json StatesJson(const std::vector<std::string>& names, const std::vector<JointState>& s) {
  nlohmann::json a = nlohmann::json::array();
  for (std::size_t i = 0; i < s.size(); ++i) {
    a.push_back({{"name", names[i]},
                 {"position_rad", s[i].position_rad},
                 {"velocity_rad_s", s[i].velocity_rad_s},
                 {"enabled", s[i].enabled},
                 {"fault", s[i].fault},
                 {"fault_text", s[i].fault_text},
                 {"stamp_ns", s[i].stamp_ns}});
  }
  return a;
}

void SleepUntil(std::int64_t t_ns) {
  timespec ts{t_ns / 1000000000, t_ns % 1000000000};
  clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
}

void SetupJoints(CLI::App& app, Run& run) {
  auto opt = std::make_shared<JointsCliOptions>();
  app.add_option("--config", opt->config, "Robot configuration")->required();
  app.add_option("--move", opt->move,
                 "Move to these joint angles (rad, comma-separated, one per joint), then disable");
  app.add_option("--tolerance", opt->settle_tolerance_rad,
                 "Settled when every error is below (rad)");
  app.add_option("--timeout", opt->timeout_s, "Give up the move after this many seconds");
  app.add_flag("--json", opt->json, "Print one JSON object");
  app.footer("Example: armeye joints --config configs/sim.yaml --move 0.3,-0.2,0.5,0,0.1 --json");
  run = [opt] {
    BusConfig config;
    try {
      config = LoadBusConfig(opt->config);
    } catch (const ConfigError& e) {
      for (const std::string& p : e.problems())
        std::cerr << "armeye: error: " << opt->config << ": " << p << "\n";
      return 1;
    }
    std::vector<double> goal;
    if (!opt->move.empty()) goal = ParseMove(opt->move, config);
    ArmBus arm;
    if (Status s = StartArmBus(opt->config, &config, {}, &arm); !s)
      throw std::runtime_error(s.message());
    JointBus& joints = *arm.joints;
    if (Status s = joints.Open(); !s) throw std::runtime_error(s.message());
    std::vector<JointState> states;
    if (Status s = joints.Read(&states); !s) throw std::runtime_error(s.message());
    nlohmann::json out = {{"robot", config.robot_name}, {"simulated", arm.sim != nullptr}};
    out["initial"] = StatesJson(joints.names(), states);
    const int period_us = config.can ? config.can->sync_period_us : 4000;
    if (!goal.empty()) {
      if (Status s = joints.Enable(); !s) {
        joints.Disable();
        throw std::runtime_error(s.message());
      }
      // Cosine profile, synchronised over the joints, within each joint's velocity and
      // acceleration limits: peak v = pi d / 2T, peak a = pi^2 d / 2T^2.
      std::vector<double> start(states.size());
      double T = 0.0;
      for (std::size_t i = 0; i < states.size(); ++i) {
        start[i] = states[i].position_rad;
        const double d = std::abs(goal[i] - start[i]);
        const JointConfig& j = config.joints[i];
        T = std::max({T, std::numbers::pi * d / (2.0 * j.max_velocity_rad_s),
                      std::numbers::pi * std::sqrt(d / (2.0 * j.max_acceleration_rad_s2))});
      }
      const std::int64_t t0 = MonotonicNowNs();
      std::int64_t next = t0;
      const std::int64_t deadline = t0 + static_cast<std::int64_t>(opt->timeout_s * 1e9);
      std::vector<double> target(states.size());
      int cycles = 0, late = 0;
      bool settled = false;
      std::string failure;
      while (MonotonicNowNs() < deadline) {
        if (Status s = joints.Read(&states); !s) {
          failure = s.message();
          break;
        }
        const double t = double(MonotonicNowNs() - t0) * 1e-9;
        const double u = T > 0 ? std::min(t / T, 1.0) : 1.0;
        for (std::size_t i = 0; i < target.size(); ++i) {
          target[i] =
              start[i] + (goal[i] - start[i]) * 0.5 * (1.0 - std::cos(std::numbers::pi * u));
        }
        if (Status s = joints.Write(target); !s) {
          failure = s.message();
          break;
        }
        ++cycles;
        if (u >= 1.0) {
          settled = true;
          for (std::size_t i = 0; i < states.size(); ++i) {
            settled = settled &&
                      std::abs(states[i].position_rad - goal[i]) < opt->settle_tolerance_rad &&
                      std::abs(states[i].velocity_rad_s) < 10 * opt->settle_tolerance_rad;
          }
          if (settled) break;
        }
        next += period_us * 1000LL;
        if (MonotonicNowNs() > next) {
          ++late;
          next = MonotonicNowNs();
        }
        SleepUntil(next);
      }
      const double move_s = double(MonotonicNowNs() - t0) * 1e-9;
      const Status disabled = joints.Disable();
      if (!failure.empty()) throw std::runtime_error("joints: move stopped: " + failure);
      if (!settled) {
        throw std::runtime_error("joints: not settled within " + std::to_string(opt->timeout_s) +
                                 " s");
      }
      if (!disabled) throw std::runtime_error(disabled.message());
      double max_err = 0.0;
      for (std::size_t i = 0; i < states.size(); ++i) {
        max_err = std::max(max_err, std::abs(states[i].position_rad - goal[i]));
      }
      out["target_rad"] = goal;
      out["move_s"] = move_s;
      out["planned_s"] = T;
      out["cycles"] = cycles;
      out["late_cycles"] = late;
      out["max_error_rad"] = max_err;
      joints.Read(&states);
    }
    out["joints"] = StatesJson(joints.names(), states);
    if (opt->json) {
      PrintJson(out);
    } else {
      std::cout << std::fixed << std::setprecision(5);
      for (std::size_t i = 0; i < states.size(); ++i) {
        std::cout << std::left << std::setw(8) << joints.names()[i] << std::right << std::setw(11)
                  << states[i].position_rad << " rad " << std::setw(10) << states[i].velocity_rad_s
                  << " rad/s" << (states[i].enabled ? "  enabled" : "")
                  << (states[i].fault ? "  FAULT " + states[i].fault_text : "") << "\n";
      }
      if (out.contains("move_s")) {
        std::cout << "moved in " << out["move_s"].get<double>() << " s, max error "
                  << out["max_error_rad"].get<double>() << " rad\n";
      }
    }
    return 0;
  };
}

}  // namespace

ARMEYE_COMMAND("joints", "Read (and move) the arm's joints over CAN and Modbus", SetupJoints);

}  // namespace armeye::cli
