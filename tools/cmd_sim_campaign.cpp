// armeye sim campaign --config <file> --runs N --seed S [--json]: a fault campaign against the
// simulated robot (issue 10).
//
// It starts the simulated drives (its own `armeye sim drives`, so that it holds their control
// socket) and armeyed on them over DDS (whatever CYCLONEDDS_URI and ROS_DOMAIN_ID say), then runs
// N scan requests. Each run is one scenario chosen by the seed: a clean request, a drive fault
// injected mid-scan through the control socket (EMCY, silent heartbeat, all frames dropped or
// corrupted, CAN bus-off, Modbus timeouts or garbage replies, a stuck encoder, e-stop), the drive
// process killed mid-scan and restarted on the same endpoints, camera frames missing or late
// (simulation.camera.fault_file), malformed and out-of-range requests, or DDS readers joining
// and leaving during a request. For every fault it checks: reported on rt/armeye/status within 100
// ms of its effect (the effect comes after the configured detection time: heartbeat timeout, PDO
// timeout, Modbus timeout x attempts), joints at rest afterwards, the request answered (no hang),
// the scan folder readable with what was taken, armeyed alive, and the daemon active again after
// `clear` + RECOVER (a killed drive process is restarted first). A clean request at the end checks
// that it still serves.
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <sstream>
#include <thread>

#include <yaml-cpp/yaml.h>

#include "armeye/daemon/dds.hpp"
#include "armeye/daemon/interface.hpp"
#include "armeye/drivers/joints_config.hpp"
#include "armeye/drivers/joints_factory.hpp"
#include "armeye/io/scan_io.hpp"
#include "command.hpp"

namespace armeye::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using daemon::ResultStatus;
using daemon::ScanMode;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

struct CampaignOptions {
  std::string config;
  int runs = 20;
  std::uint64_t seed = 1;
  std::string mode = "door";
  std::string armeyed;
  std::string work_dir;
  double request_timeout_s = 120.0;
  std::vector<std::string> scenarios;  ///< empty = all
  std::vector<std::string> set;        ///< "key.path=value" overrides of the configuration
  bool json = false;
};

/// Every scenario a run may be.
const std::vector<std::string>& ScenarioNames() {
  static const std::vector<std::string> names = {
      "clean",          "malformed",          "dds_churn",       "estop",
      "emcy",           "silent_heartbeat",   "drop_frames_can", "kill_drives",
      "modbus_timeout", "drop_frames_modbus", "stuck_encoder",   "corrupt_frames_can",
      "bus_off",        "modbus_garbage",     "camera_missing",  "camera_late"};
  return names;
}

/// Applies "a.b.c=value" to the YAML document (maps are created as needed).
void SetKey(YAML::Node root, const std::string& assignment) {
  const std::size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw std::runtime_error("sim campaign: --set '" + assignment + "': expected key.path=value");
  }
  const std::string path = assignment.substr(0, eq);
  std::vector<std::string> keys;
  for (std::size_t at = 0; at <= path.size();) {
    const std::size_t end = std::min(path.find('.', at), path.size());
    keys.push_back(path.substr(at, end - at));
    at = end + 1;
  }
  std::vector<YAML::Node> chain = {root};
  for (std::size_t i = 0; i + 1 < keys.size(); ++i) chain.push_back(chain.back()[keys[i]]);
  chain.back()[keys.back()] = assignment.substr(eq + 1);
}

/// Makes every relative scalar that names an existing file or folder beside the configuration
/// absolute, so that the campaign's copy of the configuration may live elsewhere.
void AbsolutizePaths(YAML::Node node, const fs::path& base) {
  if (node.IsMap()) {
    for (auto it = node.begin(); it != node.end(); ++it) AbsolutizePaths(it->second, base);
  } else if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) AbsolutizePaths(node[i], base);
  } else if (node.IsScalar()) {
    const std::string v = node.Scalar();
    if (v.empty() || v.size() > 1024 || v.front() == '/' || v.find('\n') != std::string::npos) {
      return;
    }
    std::error_code ec;
    if (fs::exists(base / v, ec)) node = fs::weakly_canonical(base / v).string();
  }
}

/// armeyed as a child process with the drives' endpoints in its environment; output into a log.
class DaemonProcess {
 public:
  DaemonProcess(const std::string& exe, const std::vector<std::string>& args,
                const std::vector<std::pair<std::string, std::string>>& env, const fs::path& log) {
    const pid_t parent = ::getpid();
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("sim campaign: fork: " + std::string(strerror(errno)));
    if (pid_ == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (::getppid() != parent) ::_exit(127);
      if (std::FILE* f = std::fopen(log.c_str(), "w")) {
        ::dup2(::fileno(f), 1);
        ::dup2(::fileno(f), 2);
      }
      for (const auto& [k, v] : env) ::setenv(k.c_str(), v.c_str(), 1);
      std::vector<char*> argv;
      std::string arg0 = exe;
      argv.push_back(arg0.data());
      std::vector<std::string> copy = args;
      for (std::string& a : copy) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(exe.c_str(), argv.data());
      ::_exit(127);
    }
  }
  ~DaemonProcess() { Stop(2.0); }
  /// True while running; once it exited, false and *how says how.
  bool Alive(std::string* how) {
    if (pid_ <= 0) return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) != pid_) return true;
    pid_ = -1;
    if (how) {
      *how = WIFSIGNALED(status) ? "killed by signal " + std::to_string(WTERMSIG(status))
                                 : "exited with " + std::to_string(WEXITSTATUS(status));
    }
    return false;
  }
  /// SIGTERM, then SIGKILL after timeout_s. The exit status (128 + signal when killed).
  int Stop(double timeout_s) {
    if (pid_ <= 0) return exit_code_;
    ::kill(pid_, SIGTERM);
    const auto t0 = Clock::now();
    int status = 0;
    while (::waitpid(pid_, &status, WNOHANG) != pid_) {
      if (Since(t0) > timeout_s) {
        ::kill(pid_, SIGKILL);
        ::waitpid(pid_, &status, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    pid_ = -1;
    exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    return exit_code_;
  }

  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int exit_code_ = -1;
};

/// What a process holds, from /proc/<pid>: resident memory, open descriptors, threads.
struct ProcessUsage {
  double rss_mb = 0;
  int fds = 0;
  int threads = 0;
  bool valid = false;
};

ProcessUsage UsageOf(pid_t pid) {
  ProcessUsage u;
  if (pid <= 0) return u;
  const fs::path proc = "/proc/" + std::to_string(pid);
  std::ifstream status(proc / "status");
  std::string key;
  while (status >> key) {
    if (key == "VmRSS:") {
      double kb = 0;
      status >> kb;
      u.rss_mb = kb / 1024.0;
    } else if (key == "Threads:") {
      status >> u.threads;
    }
  }
  std::error_code ec;
  for (auto it = fs::directory_iterator(proc / "fd", ec); !ec && it != fs::directory_iterator();
       it.increment(ec)) {
    ++u.fds;
  }
  u.valid = u.rss_mb > 0 && u.threads > 0 && !ec;
  return u;
}

nlohmann::json ToJson(const ProcessUsage& u) {
  return {{"rss_mb", u.rss_mb}, {"fds", u.fds}, {"threads", u.threads}};
}

std::string FindArmeyed(const std::string& given) {
  if (!given.empty()) return given;
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  for (const fs::path& p :
       {self.parent_path() / "armeyed", self.parent_path() / "../daemon/armeyed"}) {
    if (!ec && ::access(p.c_str(), X_OK) == 0) return fs::weakly_canonical(p).string();
  }
  if (const char* path = std::getenv("PATH")) {
    std::string dirs = path;
    for (std::size_t at = 0; at <= dirs.size();) {
      const std::size_t end = std::min(dirs.find(':', at), dirs.size());
      const fs::path p = fs::path(dirs.substr(at, end - at)) / "armeyed";
      if (::access(p.c_str(), X_OK) == 0) return p.string();
      at = end + 1;
    }
  }
  throw std::runtime_error(
      "sim campaign: armeyed not found (beside armeye, in ../daemon or on PATH); give --armeyed");
}

/// One kind of run.
struct Scenario {
  std::string name;     ///< "clean", "emcy", "kill_drives", "malformed", ...
  std::string command;  ///< control-socket command for drive faults
  double effect_s = 0;  ///< when the fault takes effect after injection (detection time)
  /// stuck_encoder: the effect starts when the stuck joint next moves (observed at the drives).
  std::string wait_for_motion_of;
  /// camera_*: what is written to simulation.camera.fault_file instead of a drive command.
  std::string camera_fault;
};

Scenario Make(std::string name, std::string command, double effect_s,
              std::string wait_for_motion_of = {}, std::string camera_fault = {}) {
  Scenario s;
  s.name = std::move(name);
  s.command = std::move(command);
  s.effect_s = effect_s;
  s.wait_for_motion_of = std::move(wait_for_motion_of);
  s.camera_fault = std::move(camera_fault);
  return s;
}

struct FaultStats {
  int injected = 0, reported = 0, in_time = 0, recovered = 0;
  std::vector<double> latency_ms;  ///< from the effect to the status sample
};

class Campaign {
 public:
  Campaign(CampaignOptions o) : o_(std::move(o)), rng_(o_.seed) {}

  nlohmann::json Run() {
    Prepare();
    for (int i = 0; i < o_.runs; ++i) {
      const Scenario s = Pick();
      ++runs_;
      RunOne(i, s);
      if (!CheckAlive("run " + std::to_string(i) + " (" + s.name + ")")) break;
      if ((i + 1) % kSoakBaselineRuns == 0) {  // settled: after the worker's malloc_trim
        const ProcessUsage u = Settled();
        if (i + 1 == kSoakBaselineRuns) baseline_ = u;
        rss_series_mb_.push_back(u.rss_mb);
      }
    }
    // It still serves.
    if (daemon_alive_) {
      const ResultStatus st = CleanRequest("final");
      if (st != ResultStatus::kOk)
        Failure("final", "the clean request after the campaign did not succeed");
      final_ = Settled();
      CheckSoak();
    }
    return Report();
  }

 private:
  void Prepare() {
    work_ = o_.work_dir.empty()
                ? fs::temp_directory_path() / ("armeye-campaign-" + std::to_string(::getpid()))
                : fs::path(o_.work_dir);
    fs::create_directories(work_ / "drives");
    const fs::path source = fs::absolute(o_.config);
    YAML::Node root;
    try {
      root = YAML::LoadFile(source.string());
    } catch (const std::exception& e) {
      throw std::runtime_error(o_.config + ": " + e.what());
    }
    AbsolutizePaths(root, source.parent_path());
    for (const std::string& a : o_.set) SetKey(root, a);
    root["simulation"]["spawn_drives"] = false;  // the campaign holds the drives itself
    camera_fault_file_ = work_ / "camera-fault";
    fs::remove(camera_fault_file_);
    root["simulation"]["camera"]["fault_file"] = camera_fault_file_.string();
    capture_timeout_s_ = root["scanner"]["capture_timeout_s"]
                             ? root["scanner"]["capture_timeout_s"].as<double>()
                             : 2.0;
    config_ = work_ / "campaign.yaml";
    std::ofstream(config_) << YAML::Dump(root) << "\n";
    bus_ = LoadBusConfig(config_.string());
    for (const JointConfig& j : bus_.joints) {
      (j.bus == JointConfig::Bus::kCan ? can_joints_ : modbus_joints_).push_back(j.name);
    }
    StartDrives("127.0.0.1:0");
    daemon_ = std::make_unique<DaemonProcess>(
        FindArmeyed(o_.armeyed),
        std::vector<std::string>{"--config", config_.string(), "--state-dir",
                                 (work_ / "state").string()},
        std::vector<std::pair<std::string, std::string>>{
            {"ARMEYE_CAN_INTERFACE", drives_->can_interface()},
            {"ARMEYE_MODBUS_TCP", drives_->modbus_tcp()}},
        work_ / "armeyed.log");
    node_ = std::make_unique<daemon::DdsNode>(daemon::DomainIdFromEnvironment());
    client_ = std::make_unique<daemon::ClientEndpoint>(*node_);
    if (!client_->WaitForDaemon(30.0)) {
      throw std::runtime_error("sim campaign: armeyed did not appear on DDS within 30 s (log: " +
                               (work_ / "armeyed.log").string() + ")");
    }
    if (!WaitState(daemon::LifecycleState::kActive, 30.0)) {
      throw std::runtime_error("sim campaign: armeyed did not become active within 30 s (log: " +
                               (work_ / "armeyed.log").string() + ")");
    }
  }

  void StartDrives(const std::string& modbus_tcp) {
    SimDrivesProcess::Options so;
    so.run_dir = (work_ / "drives").string();
    so.modbus_tcp = modbus_tcp;
    so.seed = o_.seed;
    if (Status s = SimDrivesProcess::Start(config_.string(), so, &drives_); !s) {
      throw std::runtime_error(s.message());
    }
  }

  Scenario Pick() {
    std::vector<Scenario> all;
    const double hb = bus_.can ? bus_.can->heartbeat_timeout_ms / 1000.0 : 0.0;
    const double pdo =
        bus_.can ? bus_.can->pdo_timeout_cycles * bus_.can->sync_period_us / 1e6 : 0.0;
    const double mb =
        bus_.modbus ? bus_.modbus->timeout_ms * (bus_.modbus->retries + 1) / 1000.0 : 0.0;
    auto joint = [&](const std::vector<std::string>& names) {
      return names[std::uniform_int_distribution<std::size_t>(0, names.size() - 1)(rng_)];
    };
    all.push_back(Make("clean", "", 0));
    all.push_back(Make("malformed", "", 0));
    all.push_back(Make("dds_churn", "", 0));
    all.push_back(Make("estop", "fault estop", 0));
    if (!can_joints_.empty()) {
      const std::string j = joint(can_joints_);
      all.push_back(Make("emcy", "fault emcy " + j + " 0x2310", 0));
      all.push_back(Make("silent_heartbeat", "fault silent_heartbeat " + j, hb));
      all.push_back(Make("drop_frames_can", "fault drop_frames " + j + " 1.0", pdo));
      all.push_back(Make("kill_drives", "", std::min(hb, modbus_joints_.empty() ? hb : mb)));
    }
    if (!modbus_joints_.empty()) {
      const std::string j = joint(modbus_joints_);
      all.push_back(Make("modbus_timeout", "fault modbus_timeout " + j, mb));
      all.push_back(Make("drop_frames_modbus", "fault drop_frames " + j + " 1.0", mb));
      all.push_back(Make("modbus_garbage", "fault corrupt_frames " + j + " 1.0", mb));
    }
    if (!can_joints_.empty()) {
      const std::string j = joint(can_joints_);
      all.push_back(Make("corrupt_frames_can", "fault corrupt_frames " + j + " 1.0", pdo));
      all.push_back(Make("bus_off", "fault bus_off", 0));
    }
    {
      std::vector<std::string> any = can_joints_;
      any.insert(any.end(), modbus_joints_.begin(), modbus_joints_.end());
      const std::string j = joint(any);
      // Detected by the stuck-encoder check (250 ms) or the following error, on the next move.
      all.push_back(Make("stuck_encoder", "fault stuck_encoder " + j, 0.25, j));
    }
    // The next capture after the injection waits capture_timeout_s for its frame; the capture in
    // progress is not affected (a pose takes well under a second).
    all.push_back(Make("camera_missing", "", capture_timeout_s_ + 1.0, "", "missing"));
    all.push_back(
        {"camera_late", "", 0, "", "late " + std::to_string(int(100 * capture_timeout_s_))});
    if (!o_.scenarios.empty()) {
      std::erase_if(all, [&](const Scenario& s) {
        return std::find(o_.scenarios.begin(), o_.scenarios.end(), s.name) == o_.scenarios.end();
      });
      if (all.empty()) {
        throw std::runtime_error("sim campaign: none of --scenarios applies to this robot's buses");
      }
    }
    if (!o_.scenarios.empty()) return all[picked_++ % all.size()];  // each in turn
    return all[std::uniform_int_distribution<std::size_t>(0, all.size() - 1)(rng_)];
  }

  // ---- DDS --------------------------------------------------------------------------------
  void Pump(double seconds) {
    const auto t0 = Clock::now();
    do {
      for (daemon::ClientSample& s : client_->Poll(0.01)) {
        if (s.kind == daemon::ClientSample::Kind::kStatus) {
          status_ = s.status;
          const bool reported = watching_failed_requests_
                                    ? s.status.requests_failed > failed_before_
                                    : !s.status.fault.empty();
          if (reported && watching_fault_ && !fault_seen_) fault_seen_ = Clock::now();
        } else if (s.kind == daemon::ClientSample::Kind::kResult) {
          results_[s.result.request_id].push_back(s.result);
        }
      }
    } while (Since(t0) < seconds);
  }

  std::optional<daemon::ScanResult> WaitResult(const std::string& id, double timeout_s,
                                               bool final_only = true) {
    const auto t0 = Clock::now();
    while (Since(t0) < timeout_s) {
      for (const daemon::ScanResult& r : results_[id]) {
        if (!final_only || r.status != ResultStatus::kAccepted) return r;
      }
      Pump(0.02);
      if (!CheckAlive("waiting for " + id)) return std::nullopt;
    }
    return std::nullopt;
  }

  bool WaitState(daemon::LifecycleState s, double timeout_s) {
    const auto t0 = Clock::now();
    while (Since(t0) < timeout_s) {
      Pump(0.02);
      if (status_ && status_->state == s) return true;
    }
    return false;
  }

  Status Send(const std::string& id, int mode, int u = 0, int v = 0) {
    daemon::ScanRequest r;
    r.request_id = id;
    r.mode = mode;
    r.seed_u = u;
    r.seed_v = v;
    r.stamp_ns = daemon::RealtimeNowNs();
    return client_->Send(r);
  }

  int Mode() const {
    return static_cast<int>(o_.mode == "objects" ? ScanMode::kObjects : ScanMode::kDoorHandle);
  }

  // ---- checks -----------------------------------------------------------------------------
  bool CheckAlive(const std::string& where) {
    if (!daemon_alive_) return false;
    std::string how;
    if (!daemon_->Alive(&how)) {
      daemon_alive_ = false;
      ++crashes_;
      Failure(where, "armeyed " + how);
      return false;
    }
    return true;
  }

  void Failure(const std::string& run, const std::string& what) {
    failures_.push_back({{"run", run}, {"failure", what}});
  }

  /// The scan folder of a result is readable and holds what was taken.
  bool ScanKept(const daemon::ScanResult& r, std::string* why) {
    if (r.scan_path.empty()) {
      *why = "the result names no scan folder";
      return false;
    }
    try {
      ScanReadOptions ro;
      ro.load_gt_depth = false;
      const Scan scan = ReadScan(r.scan_path, ro);
      (void)scan;
      return true;
    } catch (const std::exception& e) {
      *why = e.what();
      return false;
    }
  }

  /// The drives' own (true) joint positions in rad, by joint name, from "status" on the control
  /// socket ("ok <joint>=<motor counts>[(stuck)] ... [estop]").
  std::map<std::string, double> DrivePositions() {
    std::string answer;
    std::map<std::string, double> out;
    if (!drives_->Command("status", &answer)) return out;
    std::istringstream in(answer);
    std::string word;
    while (in >> word) {
      const std::size_t eq = word.find('=');
      if (eq == std::string::npos) continue;
      const std::string name = word.substr(0, eq);
      const std::size_t k = JointIndex(name);
      if (k >= bus_.joints.size()) continue;
      out[name] = std::strtod(word.c_str() + eq + 1, nullptr) / bus_.joints[k].CountsPerRad();
    }
    return out;
  }

  /// The fastest joint over 200 ms in rad/s, measured at the drives (the daemon stops
  /// publishing joint states once it stopped the robot, so its topic cannot say).
  double MaxDriveSpeed() {
    const std::map<std::string, double> a = DrivePositions();
    Pump(0.2);
    const std::map<std::string, double> b = DrivePositions();
    double v = 0.0;
    for (const auto& [name, q] : b) {
      if (const auto it = a.find(name); it != a.end()) {
        v = std::max(v, std::abs(q - it->second) / 0.2);
      }
    }
    return v;
  }

  // ---- runs -------------------------------------------------------------------------------
  ResultStatus CleanRequest(const std::string& id) {
    if (Status s = Send(id, Mode()); !s) {
      Failure(id, s.message());
      return ResultStatus::kFailed;
    }
    const auto r = WaitResult(id, o_.request_timeout_s);
    if (!r) {
      if (daemon_alive_) {
        ++hangs_;
        Failure(id, "no result within " + std::to_string(o_.request_timeout_s) + " s");
      }
      return ResultStatus::kFailed;
    }
    if (r->status != ResultStatus::kOk) {
      Failure(id, "clean request " + daemon::StatusName(static_cast<int>(r->status)) + ": " +
                      r->message);
    }
    return r->status;
  }

  void RunOne(int i, const Scenario& s) {
    const std::string id = "c" + std::to_string(o_.seed) + "-" + std::to_string(i) + "-" + s.name;
    if (s.name == "clean") {
      if (CleanRequest(id) == ResultStatus::kOk) ++clean_ok_;
    } else if (s.name == "malformed") {
      Malformed(id);
    } else if (s.name == "dds_churn") {
      Churn(id);
    } else if (s.name == "camera_late") {
      LateFrames(id, s);
    } else {
      DriveFault(id, s);
    }
    Restore(id);
  }

  /// A run that left armeyed in error (a fault nobody injected, or a recovery that failed) is a
  /// failure of that run; the next run starts from an active daemon again (clear, RECOVER), so
  /// that one failure is counted once and not in every run after it.
  void Restore(const std::string& id) {
    Pump(0.05);
    if (!daemon_alive_ || !status_ || status_->state != daemon::LifecycleState::kError) return;
    ++unexpected_faults_;
    std::string drives;
    (void)drives_->Command("status", &drives);
    Failure(id, "armeyed left in error: " + status_->fault + " (drives: " + drives + ")");
    std::string answer;
    (void)drives_->Command("clear", &answer);
    for (int attempt = 0; attempt < 3 && daemon_alive_; ++attempt) {
      const std::string rid = id + "-restore" + std::to_string(attempt);
      if (!Send(rid, static_cast<int>(ScanMode::kRecover))) return;
      const auto rr = WaitResult(rid, 15.0);
      if (rr && rr->status == ResultStatus::kOk &&
          WaitState(daemon::LifecycleState::kActive, 5.0)) {
        return;
      }
      Pump(1.0);
    }
  }

  void Malformed(const std::string& id) {
    struct Bad {
      std::string id;
      int mode, u, v;
      std::string expect;
    };
    const std::vector<Bad> bad = {{"", Mode(), 0, 0, "request_id is empty"},
                                  {id + "-mode", 17, 0, 0, "mode 17"},
                                  {id + "-pixel", 2, -5, 100000, "outside the image"},
                                  {id + " space", Mode(), 0, 0, "printable"}};
    for (const Bad& b : bad) {
      ++malformed_sent_;
      if (Status st = Send(b.id, b.mode, b.u, b.v); !st) {
        Failure(id, st.message());
        continue;
      }
      const auto r = WaitResult(b.id, 10.0);
      if (!r) {
        if (daemon_alive_) {
          ++hangs_;
          Failure(id, "no answer to a malformed request (" + b.expect + ")");
        }
        return;
      }
      if (r->status == ResultStatus::kRejected && r->message.find(b.expect) != std::string::npos) {
        ++malformed_rejected_;
      } else {
        Failure(id, "malformed request answered " +
                        daemon::StatusName(static_cast<int>(r->status)) + ": '" + r->message +
                        "' (expected '" + b.expect + "')");
      }
      results_.erase(b.id);
    }
    if (CleanRequest(id) == ResultStatus::kOk) ++clean_ok_;
  }

  void Churn(const std::string& id) {
    if (Status st = Send(id, Mode()); !st) return Failure(id, st.message());
    const auto t0 = Clock::now();
    int joined = 0;
    std::optional<daemon::ScanResult> r;
    while (Since(t0) < o_.request_timeout_s) {
      {  // a reader of every topic joins, reads a little, leaves
        daemon::DdsNode other(node_->domain_id());
        daemon::TopicListener listener(other, daemon::Topics(), joined % 2 == 0);
        (void)listener.Poll(0.2);
        ++joined;
      }
      r = WaitResult(id, 0.3);
      if (r || !daemon_alive_) break;
    }
    readers_joined_ += joined;
    if (!r) {
      if (daemon_alive_) {
        ++hangs_;
        Failure(id, "no result while readers joined and left");
      }
      return;
    }
    if (r->status == ResultStatus::kOk) {
      ++clean_ok_;
    } else {
      Failure(id, "request with readers joining and leaving: " +
                      daemon::StatusName(static_cast<int>(r->status)) + ": " + r->message);
    }
  }

  std::size_t JointIndex(const std::string& name) const {
    for (std::size_t i = 0; i < bus_.joints.size(); ++i) {
      if (bus_.joints[i].name == name) return i;
    }
    return bus_.joints.size();
  }

  /// Frames late by a quarter of the capture timeout: tolerated, the request succeeds and the
  /// scan is whole (poses come from the encoders at each exposure, however late).
  void LateFrames(const std::string& id, const Scenario& s) {
    std::ofstream(camera_fault_file_) << s.camera_fault << "\n";
    const ResultStatus st = CleanRequest(id);
    fs::remove(camera_fault_file_);
    if (st == ResultStatus::kOk) ++late_tolerated_;
  }

  void DriveFault(const std::string& id, const Scenario& s) {
    FaultStats& stats = faults_[s.name];
    if (Status st = Send(id, Mode()); !st) return Failure(id, st.message());
    // Inject while the arm moves through the scan.
    const auto accepted = WaitResult(id, 10.0, false);
    if (!accepted || accepted->status != ResultStatus::kAccepted) {
      return Failure(id, "the request before the fault was not accepted");
    }
    const double delay_s = std::uniform_real_distribution<double>(0.3, 2.5)(rng_);
    Pump(delay_s);
    const bool camera = !s.camera_fault.empty();
    watching_failed_requests_ = camera;  // a camera fault fails the request, not the daemon
    failed_before_ = status_ ? status_->requests_failed : 0;
    const std::map<std::string, double> before =
        s.wait_for_motion_of.empty() ? std::map<std::string, double>() : DrivePositions();
    watching_fault_ = true;
    fault_seen_.reset();
    auto injected = Clock::now();
    ++stats.injected;
    ++faults_injected_;
    std::string modbus_endpoint;
    if (s.name == "kill_drives") {
      modbus_endpoint = drives_->modbus_tcp();
      ::kill(drives_->pid(), SIGKILL);
      (void)drives_->Stop();  // reaps it
    } else if (camera) {
      std::ofstream(camera_fault_file_) << s.camera_fault << "\n";
    } else {
      std::string answer;
      if (Status st = drives_->Command(s.command, &answer); !st || answer.rfind("ok", 0) != 0) {
        watching_fault_ = false;
        return Failure(id, "injecting '" + s.command + "': " + (st ? answer : st.message()));
      }
    }
    if (!s.wait_for_motion_of.empty()) {
      // The effect begins when the stuck joint's true axis (at the drives) is 1 mrad from
      // where its encoder froze: from then on the drivers' stuck check (1 mrad from the target,
      // no count of change for 250 ms) can see it.
      const std::string& j = s.wait_for_motion_of;
      const auto t0 = Clock::now();
      while (!fault_seen_ && Since(t0) < 10.0 && CheckAlive(id)) {
        const std::map<std::string, double> now = DrivePositions();
        if (now.count(j) && before.count(j) && std::abs(now.at(j) - before.at(j)) > 1e-3) {
          injected = Clock::now();
          break;
        }
        Pump(0.005);
      }
    }
    // Reported within 100 ms of the effect?
    const double allowed_s = s.effect_s + 0.1;
    while (!fault_seen_ && Since(injected) < allowed_s + 3.0 && CheckAlive(id)) Pump(0.005);
    watching_fault_ = false;
    if (fault_seen_) {
      ++stats.reported;
      ++faults_reported_;
      const double latency_s = std::chrono::duration<double>(*fault_seen_ - injected).count();
      stats.latency_ms.push_back(1000.0 * std::max(0.0, latency_s - s.effect_s));
      if (latency_s <= allowed_s) {
        ++stats.in_time;
      } else {
        Failure(id, s.name + " reported " + std::to_string(int(1000 * latency_s)) +
                        " ms after injection (allowed " + std::to_string(int(1000 * allowed_s)) +
                        " ms)");
      }
    } else {
      Failure(id, s.name + " not reported on rt/armeye/status");
    }
    // Motion stopped, measured at the drives (after a kill there are none: nothing moves). A
    // bus-off master cannot command the stop: the drives stop on their own SYNC watchdog
    // (150 ms of silence, then braking), so that is waited for first.
    Pump(s.name == "bus_off" ? 0.3 : 0.1);
    if (s.name != "kill_drives") {
      if (const double v = MaxDriveSpeed(); v > 1e-4) {
        Failure(id, "joints still moving at " + std::to_string(v) + " rad/s after " + s.name);
      }
    }
    // The request is answered and its scan is kept.
    const auto r = WaitResult(id, o_.request_timeout_s);
    if (!r) {
      if (daemon_alive_) {
        ++hangs_;
        Failure(id, "no result after " + s.name);
      }
      return;
    }
    if (camera && r->message.find("sim camera: no frame within") == std::string::npos) {
      Failure(id, "the request after " + s.name + " does not name the camera: " + r->message);
    }
    std::string why;
    const bool nothing_taken = r->message.find("(0 of ") != std::string::npos;
    if (!nothing_taken && !ScanKept(*r, &why)) {
      ++lost_scans_;
      Failure(id, "scan after " + s.name + " not kept: " + why);
    }
    // Recover: clear the fault (or restart the drives), RECOVER, active again. A camera fault
    // leaves the daemon active: the next request must simply succeed.
    if (camera) {
      fs::remove(camera_fault_file_);
      const ResultStatus next = WaitState(daemon::LifecycleState::kActive, 5.0)
                                    ? CleanRequest(id + "-next")
                                    : ResultStatus::kFailed;
      if (next == ResultStatus::kOk) {
        ++stats.recovered;
        ++recovered_;
      } else {
        Failure(id, "the request after " + s.name + " was cleared did not succeed");
      }
      return;
    }
    if (s.name == "kill_drives") {
      try {
        StartDrives(modbus_endpoint);
      } catch (const std::exception& e) {
        return Failure(id, std::string("restarting the drives: ") + e.what());
      }
    } else {
      std::string answer;
      (void)drives_->Command("clear", &answer);
    }
    bool ok = false;
    std::string recover_error;
    for (int attempt = 0; attempt < 3 && !ok && daemon_alive_; ++attempt) {
      const std::string rid = id + "-recover" + std::to_string(attempt);
      if (!Send(rid, static_cast<int>(ScanMode::kRecover))) break;
      const auto rr = WaitResult(rid, 15.0);
      ok = rr && rr->status == ResultStatus::kOk && WaitState(daemon::LifecycleState::kActive, 5.0);
      if (rr && !ok) recover_error = rr->message;
      if (!ok) Pump(1.0);
    }
    if (ok) {
      ++stats.recovered;
      ++recovered_;
    } else {
      Failure(id, "not active again after " + s.name + " + clear + RECOVER: " + recover_error);
    }
  }

  /// Soak (issue 10): armeyed's usage once idle after the first kSoakBaselineRuns runs and at
  /// the end. RSS may not grow by more than 10%; descriptors and threads may not grow at all
  /// beyond a small allowance for DDS discovery (a leak grows with every run).
  static constexpr int kSoakBaselineRuns = 10;
  ProcessUsage Settled() {
    Pump(1.0);  // let a stop or restart finish
    return UsageOf(daemon_->pid());
  }
  void CheckSoak() {
    if (!baseline_.valid || !final_.valid) return;
    if (final_.rss_mb > 1.10 * baseline_.rss_mb) {
      Failure("soak", "armeyed RSS grew from " + std::to_string(baseline_.rss_mb) + " MB after " +
                          std::to_string(kSoakBaselineRuns) + " runs to " +
                          std::to_string(final_.rss_mb) + " MB (> 10%)");
    }
    if (final_.fds > baseline_.fds + 2) {
      Failure("soak", "armeyed file descriptors grew from " + std::to_string(baseline_.fds) +
                          " to " + std::to_string(final_.fds));
    }
    if (final_.threads > baseline_.threads + 1) {
      Failure("soak", "armeyed threads grew from " + std::to_string(baseline_.threads) + " to " +
                          std::to_string(final_.threads));
    }
  }

  nlohmann::json Report() const {
    nlohmann::json by = nlohmann::json::object();
    for (const auto& [name, st] : faults_) {
      std::vector<double> l = st.latency_ms;
      std::sort(l.begin(), l.end());
      by[name] = {{"injected", st.injected},
                  {"reported", st.reported},
                  {"reported_in_time", st.in_time},
                  {"recovered", st.recovered},
                  {"latency_after_effect_ms_median", l.empty() ? 0.0 : l[l.size() / 2]},
                  {"latency_after_effect_ms_max", l.empty() ? 0.0 : l.back()}};
    }
    return {{"runs", runs_},
            {"faults_injected", faults_injected_},
            {"faults_reported", faults_reported_},
            {"recovered", recovered_},
            {"crashes", crashes_},
            {"hangs", hangs_},
            {"lost_scans", lost_scans_},
            {"clean_requests_ok", clean_ok_},
            {"late_frame_requests_ok", late_tolerated_},
            {"unexpected_faults", unexpected_faults_},
            {"malformed_sent", malformed_sent_},
            {"malformed_rejected", malformed_rejected_},
            {"dds_readers_joined", readers_joined_},
            {"by_fault", by},
            {"soak", baseline_.valid ? nlohmann::json{{"after_runs", kSoakBaselineRuns},
                                                      {"baseline", ToJson(baseline_)},
                                                      {"final", ToJson(final_)},
                                                      {"rss_mb_every_10_runs", rss_series_mb_}}
                                     : nlohmann::json(nullptr)},
            {"failures", failures_},
            {"work_dir", work_.string()}};
  }

  CampaignOptions o_;
  std::mt19937_64 rng_;
  std::size_t picked_ = 0;
  fs::path work_, config_;
  BusConfig bus_;
  std::vector<std::string> can_joints_, modbus_joints_;
  std::unique_ptr<SimDrivesProcess> drives_;
  std::unique_ptr<DaemonProcess> daemon_;
  bool daemon_alive_ = true;
  std::unique_ptr<daemon::DdsNode> node_;
  std::unique_ptr<daemon::ClientEndpoint> client_;
  std::optional<daemon::StatusReport> status_;
  fs::path camera_fault_file_;
  double capture_timeout_s_ = 2.0;
  bool watching_failed_requests_ = false;
  std::uint32_t failed_before_ = 0;
  int late_tolerated_ = 0;
  int unexpected_faults_ = 0;  ///< runs that left armeyed in error without an injected fault
  ProcessUsage baseline_, final_;
  std::vector<double> rss_series_mb_;
  std::map<std::string, std::vector<daemon::ScanResult>> results_;
  bool watching_fault_ = false;
  std::optional<Clock::time_point> fault_seen_;
  std::map<std::string, FaultStats> faults_;
  int runs_ = 0, faults_injected_ = 0, faults_reported_ = 0, recovered_ = 0, crashes_ = 0,
      hangs_ = 0, lost_scans_ = 0, clean_ok_ = 0, malformed_sent_ = 0, malformed_rejected_ = 0,
      readers_joined_ = 0;
  nlohmann::json failures_ = nlohmann::json::array();
};

void SetupSimCampaign(CLI::App& app, Run& run) {
  auto opt = std::make_shared<CampaignOptions>();
  app.add_option("--config", opt->config, "Robot + daemon configuration (configs/sim.yaml)")
      ->required();
  app.add_option("--runs", opt->runs, "Scan requests, each one scenario")
      ->check(CLI::Range(1, 100000));
  app.add_option("--seed", opt->seed, "Seed of the scenarios, their timing and the drives' noise");
  app.add_option("--mode", opt->mode, "Request mode of the runs: door or objects")
      ->check(CLI::IsMember({"door", "objects"}));
  app.add_option("--armeyed", opt->armeyed,
                 "The armeyed executable (default: found beside armeye)");
  app.add_option("--work-dir", opt->work_dir,
                 "Where the configuration copy, the state directory (scans) and armeyed.log go");
  app.add_option("--request-timeout", opt->request_timeout_s, "Seconds before a request is a hang");
  app.add_option("--scenarios", opt->scenarios,
                 "Only these scenarios, each in turn (default: all, chosen by the seed)")
      ->delimiter(',')
      ->check(CLI::IsMember(ScenarioNames()));
  app.add_option("--set", opt->set,
                 "Override a configuration key for the campaign, e.g. modbus.timeout_ms=100");
  app.add_flag("--json", opt->json, "Print the counts and the failures as one JSON object");
  app.footer(
      "DDS: uses CYCLONEDDS_URI and ROS_DOMAIN_ID (use configs/cyclonedds-loopback.xml and a "
      "domain "
      "of its own).\nExit status 0 when every check held, 2 when some failed.\n"
      "Example: armeye sim campaign --config configs/sim.yaml --runs 200 --seed 1 --json");
  run = [opt] {
    Campaign campaign(*opt);
    const nlohmann::json report = campaign.Run();
    if (opt->json) {
      PrintJson(report);
    } else {
      std::cout << "runs " << report["runs"] << ", faults injected " << report["faults_injected"]
                << ", reported " << report["faults_reported"] << ", recovered "
                << report["recovered"] << ", crashes " << report["crashes"] << ", hangs "
                << report["hangs"] << ", lost scans " << report["lost_scans"] << "\n";
      for (const auto& [name, st] : report["by_fault"].items()) {
        std::cout << "  " << name << ": " << st.dump() << "\n";
      }
      for (const auto& f : report["failures"]) {
        std::cout << "FAIL " << DumpJson(f) << "\n";
      }
    }
    return report["failures"].empty() ? 0 : 2;
  };
}

}  // namespace

ARMEYE_COMMAND("sim campaign",
               "Fault campaign: scan requests against the simulated robot with faults injected",
               SetupSimCampaign);

}  // namespace armeye::cli
