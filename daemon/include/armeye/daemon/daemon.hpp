// armeyed's core: the lifecycle (as ros2_control's hardware components), the control loop, the
// request queue and the worker that runs one scan request at a time.
//
//   unconfigured --Start--> inactive (arm open, joint states read and published)
//   inactive --Activate--> active (drives enabled, scans allowed) --Deactivate--> inactive
//   any --Fault--> error (motion stopped, drives disabled, fault published) --Recover--> active
//   any --Shutdown--> finalized
//
// Inputs: requests from rt/armeye/scan_request (taken in Cycle). Outputs: rt/armeye/status,
// joint_states, scan_result, handles, objects, object_boxes, markers; a folder per scan under the
// state directory (also when acquisition or processing fails), pruned to the scan budget.
//
// Thread safety: Start, Cycle, Run, Activate, Deactivate, Recover and Shutdown are called from
// one thread (the control thread); status() from any thread. The worker thread is internal, and
// so is the recovery a RECOVER request starts from the error state: resetting and re-enabling
// the drives (restarting the robot and its simulated drives) takes seconds, during which the
// control loop keeps publishing its status and feeding the systemd watchdog (it skips reading
// the joints while the recovery holds them).
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "armeye/daemon/config.hpp"
#include "armeye/daemon/dds.hpp"
#include "armeye/daemon/pipeline.hpp"
#include "armeye/daemon/state_store.hpp"
#include "armeye/daemon/systemd.hpp"
#include "armeye/drivers/joints.hpp"

namespace armeye::daemon {

/// The replaceable parts of a daemon, built from the configuration (MakeParts) or by a test.
struct DaemonParts {
  std::unique_ptr<JointBus> arm;  ///< null: no arm (a replay-only daemon)
  std::unique_ptr<AcquisitionStep> acquisition;
  std::unique_ptr<ProcessingStep> processing;
};

/// The parts a valid configuration names. Throws std::runtime_error naming the key.
DaemonParts MakeParts(const DaemonConfig& config);

class Daemon {
 public:
  /// `config` must be valid (DaemonConfig::Problems empty) with state_dir set. `notifier` may be
  /// null. Throws std::runtime_error naming the state directory or a DDS topic on failure.
  Daemon(DaemonConfig config, DaemonParts parts, DdsNode& dds, ServiceNotifier* notifier);
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  /// unconfigured -> inactive: opens the arm, starts the worker; then Activate when
  /// daemon.auto_activate. A failure to open leaves the daemon in error with the fault.
  Status Start();
  /// inactive -> active: enables the drives.
  Status Activate();
  /// active -> inactive: safe stop, drives disabled.
  Status Deactivate();
  /// error -> active: resets drive faults and re-enables. Ok (and nothing done) when not in error.
  Status Recover();
  /// Records a fault: cancels the running acquisition, disables the drives, enters error and
  /// publishes the fault. Safe to call from any thread.
  void Fault(const std::string& why);

  /// One control cycle: reads the joints (a fault -> error), publishes joint states and status
  /// when due, takes and answers requests, feeds the systemd watchdog.
  void Cycle();
  /// Cycles at daemon.control_rate_hz until `stop` is true, then Shutdown.
  void Run(const std::atomic<bool>& stop);
  /// Stops motion, disables the drives, publishes finalized, waits up to grace_s for the worker.
  /// Returns false when the worker did not finish in time (the caller should exit the process).
  bool Shutdown(double grace_s);

  StatusReport status() const;
  LifecycleState state() const;

 private:
  struct Job {
    ScanRequest request;
    std::chrono::steady_clock::time_point received;
  };
  void Answer(const ScanRequest& request);
  void Respond(const ScanRequest& r, ResultStatus status, const std::string& message);
  void SetState(LifecycleState s, const std::string& fault = "");
  void PublishStatusNow();
  void WorkerLoop();
  /// A RECOVER request in the error state: Recover() on recover_thread_, answered when done.
  void RecoverInBackground(const ScanRequest& r);
  void RecoverLoop();
  void StopRecoverThread();  ///< ends recover_thread_ (after the recovery it runs, if any)
  void CountRejected();      ///< one more rejected request in the status
  ScanResult RunJob(const Job& job);

  DaemonConfig config_;
  DaemonParts parts_;
  DaemonEndpoint dds_;
  ServiceNotifier* notifier_;
  ScanStore store_;
  std::chrono::steady_clock::time_point started_;

  mutable std::mutex mutex_;  // guards everything below
  std::condition_variable work_cv_;
  std::deque<Job> queue_;
  StatusReport report_;
  bool worker_stop_ = false;
  bool worker_done_ = true;
  std::condition_variable done_cv_;
  std::uint64_t version_ = 0;  // bumped on every change worth publishing

  std::mutex arm_mutex_;  // JointBus is not thread-safe: the control loop and faults share it
  std::atomic<bool> job_cancel_{false};  // stops the running acquisition (fault, shutdown)
  std::atomic<bool> shutdown_{false};    // stops processing too
  std::thread worker_;
  /// Lives from the first RECOVER to Shutdown: simulated drives a recovery spawns are children
  /// of this thread, and PR_SET_PDEATHSIG would stop them if it exited.
  std::thread recover_thread_;
  std::mutex recover_mutex_;  // guards recover_pending_, recover_stop_
  std::condition_variable recover_cv_;
  std::optional<ScanRequest> recover_pending_;
  bool recover_stop_ = false;
  std::atomic<bool> recovering_{false};

  std::uint64_t published_version_ = ~0ull;
  std::chrono::steady_clock::time_point last_status_, last_joints_, last_cycle_;
  /// Longest control period since the last status; written by the control loop, read by
  /// status() from any thread (found by TSan: it was a plain double).
  std::atomic<double> period_max_s_{0.0};
  std::vector<JointState> joint_buffer_;
};

}  // namespace armeye::daemon
