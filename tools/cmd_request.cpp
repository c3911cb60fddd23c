// armeye request door|objects|pixel U V|recover [--timeout S] [--id ID] [--cloud PLY] [--json]:
// sends a scan request to armeyed over DDS, waits for its result and for what it published.
#include <unistd.h>

#include <chrono>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <optional>

#include "armeye/daemon/dds.hpp"
#include "armeye/io/ply.hpp"
#include "command.hpp"

namespace armeye::cli {
namespace {

using Clock = std::chrono::steady_clock;

struct RequestOptions {
  std::vector<std::string> what;
  double timeout_s = 60.0;
  std::string id;
  std::string cloud;
  bool json = false;
};

daemon::ScanRequest ParseRequest(const RequestOptions& opt) {
  daemon::ScanRequest r;
  const std::string& m = opt.what.at(0);
  auto args = [&](std::size_t n) {
    if (opt.what.size() != n + 1) {
      throw std::runtime_error("request " + m + ": takes " + std::to_string(n) + " argument(s)");
    }
  };
  if (m == "door") {
    args(0);
    r.mode = static_cast<int>(daemon::ScanMode::kDoorHandle);
  } else if (m == "objects") {
    args(0);
    r.mode = static_cast<int>(daemon::ScanMode::kObjects);
  } else if (m == "recover") {
    args(0);
    r.mode = static_cast<int>(daemon::ScanMode::kRecover);
  } else if (m == "pixel") {
    args(2);
    r.mode = static_cast<int>(daemon::ScanMode::kObjectAtPixel);
    try {
      r.seed_u = std::stoi(opt.what[1]);
      r.seed_v = std::stoi(opt.what[2]);
    } catch (const std::exception&) {
      throw std::runtime_error("request pixel: U and V must be integers, got '" + opt.what[1] +
                               "' '" + opt.what[2] + "'");
    }
  } else if (m == "mode") {
    // Raw mode number, for testing the daemon's handling of unknown modes.
    args(1);
    r.mode = std::stoi(opt.what[1]);
  } else {
    throw std::runtime_error("request: '" + m + "' is not door, objects, pixel U V or recover");
  }
  char host[64] = "host";
  gethostname(host, sizeof(host) - 1);
  r.request_id = !opt.id.empty()
                     ? opt.id
                     : std::string(host) + "-" + std::to_string(getpid()) + "-" +
                           std::to_string(daemon::RealtimeNowNs() / 1000000 % 100000000);
  r.stamp_ns = daemon::RealtimeNowNs();
  return r;
}

void SetupRequest(CLI::App& app, Run& run) {
  auto opt = std::make_shared<RequestOptions>();
  app.add_option("what", opt->what, "door | objects | pixel U V | recover")
      ->required()
      ->expected(1, 3);
  app.add_option("--timeout", opt->timeout_s, "Seconds to wait for the result")
      ->check(CLI::PositiveNumber);
  app.add_option("--id", opt->id, "Request id (default: <host>-<pid>-<time>)");
  app.add_option("--cloud", opt->cloud,
                 "Write the object cloud received from rt/armeye/objects (base frame, rgb, label) "
                 "to this PLY");
  app.add_flag("--json", opt->json,
               "Print {request_id, status, seconds, scan_dir, handles, objects} as one object");
  app.footer(
      "Exit status: 0 when the result is OK, 3 when armeyed answered otherwise (REJECTED, BUSY, "
      "FAILED, ABORTED), 1 on errors (no daemon, timeout).\n"
      "Example: CYCLONEDDS_URI=file://$PWD/configs/cyclonedds-loopback.xml armeye request door "
      "--json\n"
      "Example: armeye request objects --cloud /tmp/objects.ply");
  run = [opt] {
    const daemon::ScanRequest request = ParseRequest(*opt);
    const auto t0 = Clock::now();
    const Clock::time_point deadline = t0 + std::chrono::duration_cast<Clock::duration>(
                                                std::chrono::duration<double>(opt->timeout_s));
    daemon::DdsNode node(daemon::DomainIdFromEnvironment());
    daemon::ClientEndpoint client(node);
    if (!client.WaitForDaemon(std::min(opt->timeout_s, 15.0))) {
      throw std::runtime_error("no armeyed on DDS domain " + std::to_string(node.domain_id()) +
                               " (check ROS_DOMAIN_ID and CYCLONEDDS_URI)");
    }
    if (Status s = client.Send(request); !s) throw std::runtime_error(s.message());

    std::optional<daemon::ScanResult> result;
    std::vector<daemon::DetectionSet> handle_sets, box_sets;
    std::vector<daemon::LabelledCloud> clouds;
    auto have_outputs = [&] {
      if (!result || result->status != daemon::ResultStatus::kOk) return true;
      auto stamped = [&](const auto& v) {
        for (const auto& x : v) {
          if (x.stamp_ns == result->stamp_ns) return true;
        }
        return false;
      };
      if (result->mode == static_cast<int>(daemon::ScanMode::kDoorHandle)) {
        return stamped(handle_sets);
      }
      if (result->mode == static_cast<int>(daemon::ScanMode::kRecover)) return true;
      return stamped(box_sets) && stamped(clouds);
    };
    Clock::time_point outputs_deadline = deadline;
    while (Clock::now() < outputs_deadline && !(result && have_outputs())) {
      for (daemon::ClientSample& s : client.Poll(0.1)) {
        switch (s.kind) {
          case daemon::ClientSample::Kind::kResult:
            if (s.result.request_id == request.request_id &&
                s.result.status != daemon::ResultStatus::kAccepted) {
              result = s.result;
              // The detections are published just before the result: allow 2 s more.
              outputs_deadline = std::min(deadline + std::chrono::seconds(2),
                                          Clock::now() + std::chrono::seconds(2));
            }
            break;
          case daemon::ClientSample::Kind::kHandles:
            handle_sets.push_back(std::move(s.detections));
            break;
          case daemon::ClientSample::Kind::kObjectBoxes:
            box_sets.push_back(std::move(s.detections));
            break;
          case daemon::ClientSample::Kind::kObjects:
            clouds.push_back(std::move(s.cloud));
            break;
          case daemon::ClientSample::Kind::kStatus:
            break;
        }
      }
    }
    if (!result) {
      throw std::runtime_error("no result for request " + request.request_id + " within " +
                               std::to_string(opt->timeout_s) + " s");
    }
    const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    nlohmann::json handles = nlohmann::json::array();
    nlohmann::json objects = nlohmann::json::array();
    for (const auto& set : handle_sets) {
      if (set.stamp_ns != result->stamp_ns) continue;
      for (const auto& d : set.detections) {
        nlohmann::json j = daemon::BoxToJson(d.box);
        j["score"] = d.score;
        handles.push_back(j);
      }
    }
    std::map<std::uint32_t, std::size_t> points;
    bool cloud_written = false;
    for (const auto& c : clouds) {
      if (c.stamp_ns != result->stamp_ns) continue;
      for (std::uint32_t l : c.cloud.label) ++points[l];
      if (!opt->cloud.empty() && !cloud_written) {
        WritePly(opt->cloud, c.cloud);
        cloud_written = true;
      }
    }
    for (const auto& set : box_sets) {
      if (set.stamp_ns != result->stamp_ns) continue;
      for (const auto& d : set.detections) {
        nlohmann::json j = daemon::BoxToJson(d.box);
        j["label"] = d.label;
        j["points"] = points[d.label];
        objects.push_back(j);
      }
    }
    const nlohmann::json out = {{"request_id", request.request_id},
                                {"mode", daemon::ModeName(request.mode)},
                                {"status", daemon::StatusName(static_cast<int>(result->status))},
                                {"message", result->message},
                                {"seconds", seconds},
                                {"scan_dir", result->scan_path},
                                {"timings", daemon::ToJson(*result)["timings"]},
                                {"handles", handles},
                                {"objects", objects},
                                {"cloud", cloud_written ? nlohmann::json(opt->cloud) : nullptr}};
    if (opt->json) {
      PrintJson(out);
    } else {
      std::cout << std::fixed << std::setprecision(3) << request.request_id << ": "
                << out["status"].get<std::string>() << " in " << seconds
                << " s: " << result->message << "\n";
      if (!result->scan_path.empty()) std::cout << "scan     " << result->scan_path << "\n";
      for (const auto& h : handles) std::cout << "handle   " << DumpJson(h) << "\n";
      for (const auto& o : objects) std::cout << "object   " << DumpJson(o) << "\n";
      if (cloud_written) std::cout << "cloud    " << opt->cloud << "\n";
    }
    return result->status == daemon::ResultStatus::kOk ? 0 : 3;
  };
}

}  // namespace

ARMEYE_COMMAND("request", "Send a scan request to armeyed over DDS and print the result",
               SetupRequest);

}  // namespace armeye::cli
