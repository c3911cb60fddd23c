#include "armeye/daemon/daemon.hpp"

#include <malloc.h>

#include <cstdlib>
#include <stdexcept>

#include "armeye/drivers/arm_ideal_bus.hpp"
#include "armeye/drivers/joints_factory.hpp"
#include "armeye/io/json.hpp"
#include "armeye/io/scan_io.hpp"

namespace armeye::daemon {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

/// The file's CAN/Modbus joints (and the simulated drives process, when spawned) as one JointBus
/// that owns them: closing it stops the drives.
class ConfiguredJointBus : public JointBus {
 public:
  explicit ConfiguredJointBus(ArmBus arm) : arm_(std::move(arm)) {}
  std::size_t size() const override { return arm_.joints->size(); }
  const std::vector<std::string>& names() const override { return arm_.joints->names(); }
  Status Open() override { return arm_.joints->Open(); }
  Status Enable() override { return arm_.joints->Enable(); }
  Status Disable() override { return arm_.joints->Disable(); }
  Status ResetFaults() override { return arm_.joints->ResetFaults(); }
  Status Read(std::vector<JointState>* states) override { return arm_.joints->Read(states); }
  Status Write(const std::vector<double>& q) override { return arm_.joints->Write(q); }
  void Close() override { arm_.joints->Close(); }

 private:
  ArmBus arm_;
};

/// The armeye CLI that runs `armeye sim drives`: $ARMEYE_CLI, else next to armeyed (installed),
/// else ../tools/armeye (the build tree).
std::string FindArmeyeCli() {
  if (const char* env = std::getenv("ARMEYE_CLI"); env != nullptr && *env != '\0') return env;
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  for (const std::filesystem::path& p :
       {self.parent_path() / "armeye", self.parent_path().parent_path() / "tools" / "armeye"}) {
    if (std::filesystem::exists(p, ec)) return p.string();
  }
  return "armeye";
}

}  // namespace

DaemonParts MakeParts(const DaemonConfig& config) {
  DaemonParts parts;
  if (config.arm.driver == "ideal") {
    parts.arm = std::make_unique<IdealJointBus>(config.arm.joints,
                                                std::vector<JointLimits>(config.arm.joints.size()),
                                                config.arm.initial_rad);
  } else if (config.arm.driver == "buses") {
    BusConfig buses = LoadBusConfig(config.config_path.string());
    SimDrivesProcess::Options options;
    options.armeye_path = FindArmeyeCli();
    ArmBus arm;
    if (Status s = StartArmBus(config.config_path.string(), &buses, options, &arm); !s) {
      throw std::runtime_error("daemon.arm.driver buses: " + s.message());
    }
    parts.arm = std::make_unique<ConfiguredJointBus>(std::move(arm));
  } else if (config.arm.driver == "robot") {
    RobotParts robot = MakeRobotParts(config, FindArmeyeCli());
    parts.arm = std::move(robot.arm);
    parts.acquisition = std::move(robot.acquisition);
  } else if (config.arm.driver != "none") {
    throw std::runtime_error("daemon.arm.driver: '" + config.arm.driver + "' is not available");
  }
  if (!parts.acquisition) parts.acquisition = MakeAcquisition(config.acquisition);
  parts.processing = MakeProcessing(config.processing, config.frame_id);
  return parts;
}

Daemon::Daemon(DaemonConfig config, DaemonParts parts, DdsNode& dds, ServiceNotifier* notifier)
    : config_(std::move(config)),
      parts_(std::move(parts)),
      dds_(dds),
      notifier_(notifier),
      store_(config_.state_dir, config_.max_scans, config_.max_megabytes),
      started_(Clock::now()) {
  if (!parts_.acquisition || !parts_.processing) {
    throw std::invalid_argument("armeyed: an acquisition and a processing step are required");
  }
  last_status_ = last_joints_ = last_cycle_ = Clock::now();
}

Daemon::~Daemon() {
  if (state() != LifecycleState::kFinalized) Shutdown(2.0);
  if (worker_.joinable()) worker_.join();
  StopRecoverThread();
}

void Daemon::StopRecoverThread() {
  {
    std::lock_guard<std::mutex> lock(recover_mutex_);
    recover_stop_ = true;  // a recovery in progress finishes (it sees shutdown_ and gives up)
    recover_cv_.notify_one();
  }
  if (recover_thread_.joinable()) recover_thread_.join();
}

void Daemon::CountRejected() {
  std::lock_guard<std::mutex> lock(mutex_);
  ++report_.requests_rejected;
  ++version_;
}

LifecycleState Daemon::state() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return report_.state;
}

StatusReport Daemon::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  StatusReport s = report_;
  s.queue_length = static_cast<std::uint32_t>(queue_.size());
  s.uptime_s = Seconds(Clock::now() - started_);
  s.control_period_max_s = period_max_s_;
  s.stamp_ns = RealtimeNowNs();
  return s;
}

void Daemon::SetState(LifecycleState s, const std::string& fault) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (report_.state == s && report_.fault == fault) return;
    report_.state = s;
    report_.fault = fault;
    ++version_;
  }
  const std::string label = StateName(s) + (fault.empty() ? "" : ": " + fault);
  Log(s == LifecycleState::kError ? LogLevel::kError : LogLevel::kInfo, "state " + label,
      {{"ARMEYE_STATE", StateName(s)}, {"ARMEYE_FAULT", fault}});
  if (notifier_) notifier_->Status(label);
  PublishStatusNow();
}

void Daemon::PublishStatusNow() {
  const StatusReport s = status();
  if (Status st = dds_.PublishStatus(s); !st) Log(LogLevel::kWarning, st.message());
  std::lock_guard<std::mutex> lock(mutex_);
  published_version_ = version_;
}

Status Daemon::Start() {
  if (state() != LifecycleState::kUnconfigured) return Status::Error("armeyed: already started");
  if (parts_.arm) {
    std::lock_guard<std::mutex> lock(arm_mutex_);
    if (Status s = parts_.arm->Open(); !s) {
      SetState(LifecycleState::kError, s.message());
      return s;
    }
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    worker_stop_ = false;
    worker_done_ = false;
  }
  worker_ = std::thread([this] { WorkerLoop(); });
  SetState(LifecycleState::kInactive);
  if (config_.auto_activate) return Activate();
  return Status::Ok();
}

Status Daemon::Activate() {
  const LifecycleState s = state();
  if (s == LifecycleState::kActive) return Status::Ok();
  if (s != LifecycleState::kInactive) {
    return Status::Error("armeyed: cannot activate from " + StateName(s));
  }
  if (parts_.arm) {
    std::lock_guard<std::mutex> lock(arm_mutex_);
    if (Status st = parts_.arm->Enable(); !st) {
      parts_.arm->Disable();
      SetState(LifecycleState::kError, st.message());
      {
        std::lock_guard<std::mutex> l2(mutex_);
        ++report_.faults;
      }
      return st;
    }
  }
  SetState(LifecycleState::kActive);
  return Status::Ok();
}

Status Daemon::Deactivate() {
  if (state() != LifecycleState::kActive) return Status::Ok();
  job_cancel_ = true;
  if (parts_.arm) {
    std::lock_guard<std::mutex> lock(arm_mutex_);
    parts_.arm->Disable();
  }
  SetState(LifecycleState::kInactive);
  return Status::Ok();
}

void Daemon::Fault(const std::string& why) {
  job_cancel_ = true;
  if (parts_.arm) {
    std::lock_guard<std::mutex> lock(arm_mutex_);
    parts_.arm->Disable();
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (report_.state == LifecycleState::kError || report_.state == LifecycleState::kFinalized) {
      return;
    }
    ++report_.faults;
  }
  SetState(LifecycleState::kError, why);
}

Status Daemon::Recover() {
  const LifecycleState s = state();
  if (s == LifecycleState::kInactive) return Activate();
  if (s != LifecycleState::kError) return Status::Ok();
  if (parts_.arm) {
    std::lock_guard<std::mutex> lock(arm_mutex_);
    if (shutdown_) return Status::Error("armeyed is shutting down");
    if (Status st = parts_.arm->ResetFaults(); !st) return st;
    std::vector<JointState> joints;
    if (Status st = parts_.arm->Read(&joints); !st) return st;
    if (Status st = parts_.arm->Enable(); !st) {
      parts_.arm->Disable();
      return st;
    }
  }
  if (shutdown_) return Status::Error("armeyed is shutting down");
  job_cancel_ = false;
  SetState(LifecycleState::kActive);
  return Status::Ok();
}

void Daemon::RecoverInBackground(const ScanRequest& r) {
  if (recovering_) {
    CountRejected();
    return Respond(r, ResultStatus::kBusy, "recover: a recovery is already running");
  }
  recovering_ = true;
  std::lock_guard<std::mutex> lock(recover_mutex_);
  recover_pending_ = r;
  if (!recover_thread_.joinable()) recover_thread_ = std::thread([this] { RecoverLoop(); });
  recover_cv_.notify_one();
}

void Daemon::RecoverLoop() {
  for (;;) {
    ScanRequest r;
    {
      std::unique_lock<std::mutex> lock(recover_mutex_);
      recover_cv_.wait(lock, [&] { return recover_stop_ || recover_pending_.has_value(); });
      if (recover_stop_) return;
      r = *recover_pending_;
      recover_pending_.reset();
    }
    const Status s = Recover();
    if (s) {
      Respond(r, ResultStatus::kOk, "recovered: active");
    } else {
      CountRejected();
      Respond(r, ResultStatus::kFailed, "recover: " + s.message());
    }
    recovering_ = false;
  }
}

void Daemon::Respond(const ScanRequest& r, ResultStatus status, const std::string& message) {
  ScanResult result;
  result.request_id = r.request_id;
  result.mode = r.mode;
  result.status = status;
  result.message = message;
  result.stamp_ns = RealtimeNowNs();
  if (Status s = dds_.PublishResult(result); !s) Log(LogLevel::kWarning, s.message());
  Log(status == ResultStatus::kOk || status == ResultStatus::kAccepted ? LogLevel::kInfo
                                                                       : LogLevel::kWarning,
      "request " + r.request_id + " " + StatusName(static_cast<int>(status)) + ": " + message,
      {{"ARMEYE_REQUEST_ID", r.request_id},
       {"ARMEYE_RESULT", StatusName(static_cast<int>(status))}});
}

void Daemon::Answer(const ScanRequest& r) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++report_.requests_received;
    ++version_;
  }
  auto reject = [&](ResultStatus status, const std::string& why) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++report_.requests_rejected;
    }
    Respond(r, status, why);
  };
  const auto [w, h] = parts_.acquisition->ImageSize();
  std::string error;
  if (!ValidateRequest(r, w, h, &error)) return reject(ResultStatus::kRejected, error);
  if (r.mode == static_cast<int>(ScanMode::kRecover)) {
    if (parts_.arm && (recovering_ || state() == LifecycleState::kError)) {
      return RecoverInBackground(r);
    }
    const LifecycleState before = state();
    const Status s = Recover();
    if (!s) return reject(ResultStatus::kFailed, "recover: " + s.message());
    return Respond(
        r, ResultStatus::kOk,
        before == LifecycleState::kError ? "recovered: active" : "already " + StateName(state()));
  }
  ResultStatus status = ResultStatus::kAccepted;
  std::string message;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    bool duplicate = report_.busy && report_.current_request_id == r.request_id;
    for (const Job& j : queue_) duplicate = duplicate || j.request.request_id == r.request_id;
    // queue_capacity requests may wait behind the running one.
    const bool full =
        static_cast<int>(queue_.size()) >= config_.queue_capacity + (report_.busy ? 0 : 1);
    if (report_.state != LifecycleState::kActive) {
      status = ResultStatus::kBusy;
      message = "armeyed is " + StateName(report_.state);
      if (!report_.fault.empty()) message += " (" + report_.fault + "); send RECOVER";
    } else if (duplicate) {
      status = ResultStatus::kRejected;
      message = "request_id " + r.request_id + " is already queued or running";
    } else if (full) {
      status = ResultStatus::kBusy;
      message = "busy with " + report_.current_request_id + " and the queue is full (" +
                std::to_string(queue_.size()) + " waiting)";
    } else {
      queue_.push_back({r, Clock::now()});
      const std::size_t ahead = queue_.size() - 1 + (report_.busy ? 1 : 0);
      message = ahead == 0 ? "started" : "queued behind " + std::to_string(ahead) + " request(s)";
      work_cv_.notify_one();
    }
    if (status != ResultStatus::kAccepted) ++report_.requests_rejected;
    ++version_;
  }
  Respond(r, status, message);
}

void Daemon::WorkerLoop() {
  for (;;) {
    Job job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      work_cv_.wait(lock, [&] { return worker_stop_ || !queue_.empty(); });
      if (worker_stop_) break;
      job = queue_.front();
      queue_.pop_front();
      report_.busy = true;
      report_.current_request_id = job.request.request_id;
      ++version_;
    }
    job_cancel_ = false;
    RunJob(job);  // counts its outcome before publishing the result (see finish)
    // A request allocates and frees hundreds of MB (17 images, cost volumes, clouds); give the
    // freed pages back, so that armeyed's RSS between requests is what it holds, not the
    // high-water mark of the largest request so far (the soak checks RSS over 200 requests).
    malloc_trim(0);
  }
  std::lock_guard<std::mutex> lock(mutex_);
  worker_done_ = true;
  done_cv_.notify_all();
}

ScanResult Daemon::RunJob(const Job& job) {
  const ScanRequest& r = job.request;
  const auto t0 = Clock::now();
  ScanResult result;
  result.request_id = r.request_id;
  result.mode = r.mode;
  result.timings.queued_s = Seconds(t0 - job.received);
  const LogFields fields = {{"ARMEYE_REQUEST_ID", r.request_id}, {"ARMEYE_MODE", ModeName(r.mode)}};
  Log(LogLevel::kInfo, "request " + r.request_id + " " + ModeName(r.mode) + ": acquiring", fields);

  auto finish = [&](ResultStatus status, const std::string& message) {
    result.status = status;
    result.message = message;
    result.timings.total_s = Seconds(Clock::now() - job.received);
    if (result.stamp_ns == 0) result.stamp_ns = RealtimeNowNs();
    if (!result.scan_path.empty()) {
      try {
        WriteJsonFile(std::filesystem::path(result.scan_path) / "result.json", ToJson(result));
      } catch (const std::exception& e) {
        Log(LogLevel::kWarning, e.what(), fields);
      }
      const int pruned = store_.Prune(result.scan_path);
      std::lock_guard<std::mutex> lock(mutex_);
      report_.scans_pruned += static_cast<std::uint32_t>(pruned);
    }
    {
      // The outcome is counted before the result goes out, so a client that has the result
      // also sees it in the status counters.
      std::lock_guard<std::mutex> lock(mutex_);
      report_.busy = false;
      report_.current_request_id.clear();
      report_.last = result.timings;
      if (result.status == ResultStatus::kOk) {
        ++report_.requests_succeeded;
      } else {
        ++report_.requests_failed;
      }
      ++version_;
    }
    if (Status s = dds_.PublishResult(result); !s) Log(LogLevel::kWarning, s.message(), fields);
    Log(status == ResultStatus::kOk ? LogLevel::kInfo : LogLevel::kWarning,
        "request " + r.request_id + " " + StatusName(static_cast<int>(status)) + " in " +
            std::to_string(result.timings.total_s) + " s: " + message,
        fields);
    return result;
  };

  std::filesystem::path dir;
  if (Status s = store_.NewScanDir(r.request_id, &dir); !s) {
    return finish(ResultStatus::kAborted, s.message());
  }
  result.scan_path = dir.string();
  const auto ta = Clock::now();
  const Status acquired = parts_.acquisition->Acquire(r, dir, job_cancel_);
  result.timings.acquisition_s = Seconds(Clock::now() - ta);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (std::filesystem::exists(dir / "scan.yaml")) ++report_.scans_saved;
  }
  if (!acquired) return finish(ResultStatus::kAborted, acquired.message());

  Scan scan;
  try {
    scan = ReadScan(dir);
  } catch (const std::exception& e) {
    return finish(ResultStatus::kFailed, std::string("reading the scan: ") + e.what());
  }
  std::string error;
  if (!ValidateRequest(r, scan.camera.width, scan.camera.height, &error)) {
    return finish(ResultStatus::kRejected, error);
  }
  ProcessingOutput out;
  // A joint fault stops motion, not the processing of a scan already taken: only a shutdown
  // cancels it.
  const Status processed = parts_.processing->Process(scan, r, dir / "results", shutdown_, &out);
  result.timings.reconstruction_s = out.reconstruction_s;
  result.timings.processing_s = out.processing_s;
  if (!processed) return finish(ResultStatus::kFailed, processed.message());

  const auto tp = Clock::now();
  result.stamp_ns = RealtimeNowNs();
  DetectionSet handles{config_.frame_id, result.stamp_ns, out.handles};
  DetectionSet objects{config_.frame_id, result.stamp_ns, out.objects};
  Status published = Status::Ok();
  auto keep = [&](Status s) {
    if (!s && published) published = s;
  };
  if (r.mode == static_cast<int>(ScanMode::kDoorHandle)) {
    keep(dds_.PublishHandles(handles));
  } else {
    keep(dds_.PublishObjectBoxes(objects));
    keep(dds_.PublishObjects({config_.frame_id, result.stamp_ns, out.objects_cloud}));
  }
  keep(dds_.PublishMarkers(handles, objects));
  result.timings.publication_s = Seconds(Clock::now() - tp);
  result.handles = static_cast<std::uint32_t>(out.handles.size());
  result.objects = static_cast<std::uint32_t>(out.objects.size());
  if (!published) return finish(ResultStatus::kFailed, published.message());
  return finish(ResultStatus::kOk, out.summary);
}

void Daemon::Cycle() {
  const auto now = Clock::now();
  period_max_s_ = std::max(period_max_s_.load(), Seconds(now - last_cycle_));
  last_cycle_ = now;
  const LifecycleState s = state();
  if (parts_.arm && s != LifecycleState::kUnconfigured && s != LifecycleState::kFinalized) {
    Status read;
    bool have_read = false;
    {
      // A recovery in progress holds the joints: skip reading them this cycle.
      std::unique_lock<std::mutex> lock(arm_mutex_, std::try_to_lock);
      if (lock.owns_lock()) {
        read = parts_.arm->Read(&joint_buffer_);
        have_read = true;
      }
    }
    if (!read && s != LifecycleState::kError) Fault(read.message());
    if (have_read && Seconds(now - last_joints_) >= 1.0 / config_.joint_states_rate_hz - 1e-4 &&
        joint_buffer_.size() == parts_.arm->size()) {
      last_joints_ = now;
      JointStates j;
      j.stamp_ns = RealtimeNowNs();
      j.names = parts_.arm->names();
      for (const JointState& js : joint_buffer_) {
        j.position_rad.push_back(js.position_rad);
        j.velocity_rad_s.push_back(js.velocity_rad_s);
      }
      if (Status st = dds_.PublishJointStates(j); !st) Log(LogLevel::kWarning, st.message());
    }
  }
  for (const ScanRequest& r : dds_.TakeRequests()) Answer(r);
  bool changed;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    changed = version_ != published_version_;
  }
  if (changed || Seconds(now - last_status_) >= 1.0 / config_.status_rate_hz) {
    last_status_ = now;
    PublishStatusNow();
    period_max_s_ = 0.0;
  }
  if (notifier_) notifier_->Watchdog();
}

void Daemon::Run(const std::atomic<bool>& stop) {
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(1.0 / config_.control_rate_hz));
  auto next = Clock::now();
  while (!stop) {
    Cycle();
    next += period;
    const auto now = Clock::now();
    if (next < now) next = now;  // overrun: no catch-up burst
    // Sleep in short slices so a stop request is seen within ~20 ms.
    while (!stop && Clock::now() < next) {
      const auto left = next - Clock::now();
      std::this_thread::sleep_for(std::min<Clock::duration>(left, std::chrono::milliseconds(20)));
    }
  }
}

bool Daemon::Shutdown(double grace_s) {
  if (state() == LifecycleState::kFinalized) return true;
  if (notifier_) notifier_->Stopping("stopping: motion stopped, drives disabled");
  job_cancel_ = true;
  shutdown_ = true;
  StopRecoverThread();
  if (parts_.arm) {
    std::lock_guard<std::mutex> lock(arm_mutex_);
    parts_.arm->Disable();
  }
  bool finished;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    worker_stop_ = true;
    work_cv_.notify_all();
    report_.requests_failed += static_cast<std::uint32_t>(queue_.size());
    std::deque<Job> dropped;
    dropped.swap(queue_);
    lock.unlock();
    for (const Job& j : dropped)
      Respond(j.request, ResultStatus::kAborted, "armeyed is shutting down");
    lock.lock();
    finished = done_cv_.wait_for(lock, std::chrono::duration<double>(grace_s),
                                 [&] { return worker_done_; });
  }
  if (finished && worker_.joinable()) worker_.join();
  if (parts_.arm) {
    std::lock_guard<std::mutex> lock(arm_mutex_);
    parts_.arm->Close();
  }
  SetState(LifecycleState::kFinalized);
  return finished;
}

}  // namespace armeye::daemon
