// armeye listen [topic...] [--json] [--count N] [--duration S]: a DDS subscriber to armeyed's
// topics that prints what is published (what `ros2 topic echo` shows, without ROS).
#include <chrono>
#include <csignal>
#include <iostream>
#include <memory>

#include "armeye/daemon/dds.hpp"
#include "command.hpp"

namespace armeye::cli {
namespace {

volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) {
  g_stop = 1;
}

struct ListenOptions {
  std::vector<std::string> topics;
  bool json = false;
  int count = 0;
  double duration_s = 0.0;
  bool volatile_only = false;
};

std::string Summary(const std::string& topic, const nlohmann::json& j) {
  if (topic == daemon::kTopicStatus) {
    std::string s = j["state"].get<std::string>();
    if (!j["fault"].get<std::string>().empty()) s += " fault: " + j["fault"].get<std::string>();
    s += " queue " + std::to_string(j["queue_length"].get<int>()) + " received " +
         std::to_string(j["requests"]["received"].get<int>());
    if (j["busy"].get<bool>()) s += " busy with " + j["current_request_id"].get<std::string>();
    return s;
  }
  if (topic == daemon::kTopicScanResult) {
    return j["request_id"].get<std::string>() + " " + j["status"].get<std::string>() + " " +
           j["message"].get<std::string>() + " (" + j["scan_dir"].get<std::string>() + ")";
  }
  return DumpJson(j);
}

void SetupListen(CLI::App& app, Run& run) {
  auto opt = std::make_shared<ListenOptions>();
  app.add_option("topics", opt->topics,
                 "Topics (handles, objects, object_boxes, markers, joint_states, status, "
                 "scan_request, scan_result; default: all but joint_states)");
  app.add_flag("--json", opt->json,
               "JSON: with --count or --duration one object {domain, samples} at the end; "
               "otherwise one compact object per sample per line");
  app.add_option("--count", opt->count, "Stop after this many samples")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--duration", opt->duration_s, "Stop after this many seconds")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--volatile", opt->volatile_only,
               "Only samples published from now on (no latched latest sample)");
  app.footer(
      "DDS domain from ROS_DOMAIN_ID, network from CYCLONEDDS_URI.\n"
      "Example: CYCLONEDDS_URI=file://$PWD/configs/cyclonedds-loopback.xml armeye listen status "
      "scan_result --count 2 --json");
  run = [opt] {
    std::vector<daemon::TopicInfo> topics;
    if (opt->topics.empty()) {
      for (const daemon::TopicInfo& t : daemon::Topics()) {
        if (t.dds_name != daemon::kTopicJointStates) topics.push_back(t);
      }
    }
    for (const std::string& name : opt->topics) {
      const auto t = daemon::FindTopic(name);
      if (!t) throw std::runtime_error("topic '" + name + "': not one of armeye's topics");
      topics.push_back(*t);
    }
    daemon::DdsNode node(daemon::DomainIdFromEnvironment());
    daemon::TopicListener listener(node, topics, !opt->volatile_only);
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    const bool collect = opt->json && (opt->count > 0 || opt->duration_s > 0);
    nlohmann::json samples = nlohmann::json::array();
    const auto start = std::chrono::steady_clock::now();
    int n = 0;
    while (!g_stop) {
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (opt->duration_s > 0 && elapsed >= opt->duration_s) break;
      for (auto& [topic, j] : listener.Poll(0.1)) {
        if (opt->count > 0 && n >= opt->count) break;
        ++n;
        if (collect) {
          samples.push_back({{"topic", topic}, {"data", j}});
        } else if (opt->json) {
          std::cout << DumpJson(nlohmann::json{{"topic", topic}, {"data", j}}) << std::endl;
        } else {
          std::cout << topic << ": " << Summary(topic, j) << std::endl;
        }
      }
      if (opt->count > 0 && n >= opt->count) break;
    }
    if (collect) PrintJson({{"domain", node.domain_id()}, {"samples", samples}});
    return 0;
  };
}

}  // namespace

ARMEYE_COMMAND("listen", "Print what armeyed publishes over DDS (status, results, detections)",
               SetupListen);

}  // namespace armeye::cli
