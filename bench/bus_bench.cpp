// Bus benchmarks: one control cycle (Read + Write) of the CANopen, Modbus and composite JointBus
// against the simulated drives (in-process threads, virtual CAN hub, Modbus TCP on 127.0.0.1),
// to compare with the 4 ms (250 Hz) cycle budget; and the frame codecs.
//   build/release/bench/armeye_bench --benchmark_filter='bus_'
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cmath>

#include "armeye/drivers/joints_factory.hpp"
#include "armeye/drivers/joints_sim.hpp"
#include "armeye/protocols/canopen.hpp"
#include "armeye/protocols/modbus_registers.hpp"

namespace {

using namespace armeye;

BusConfig SimConfig(bool can, bool modbus) {
  BusConfig c = LoadBusConfig(std::string(ARMEYE_SOURCE_DIR) + "/configs/sim.yaml");
  c.can->interface = "virtual:/tmp/armeye-bench-" + std::to_string(getpid()) + ".sock";
  c.modbus->tcp = "127.0.0.1:0";
  std::vector<JointConfig> keep;
  for (const JointConfig& j : c.joints) {
    if ((j.bus == JointConfig::Bus::kCan && can) ||
        (j.bus == JointConfig::Bus::kModbus && modbus)) {
      keep.push_back(j);
    }
  }
  c.joints = keep;
  if (!can) c.can.reset();
  if (!modbus) c.modbus.reset();
  return c;
}

void Cycle(benchmark::State& state, bool can, bool modbus) {
  BusConfig c = SimConfig(can, modbus);
  std::unique_ptr<SimDrives> sim;
  if (Status s = SimDrives::Start(c, {}, &sim); !s) {
    state.SkipWithError(s.message().c_str());
    return;
  }
  if (modbus) c.modbus->tcp = sim->modbus_tcp();
  std::unique_ptr<JointBus> joints;
  Status s = CreateJointBus(c, &joints);
  if (s) s = joints->Open();
  if (s) s = joints->Enable();
  if (!s) {
    state.SkipWithError(s.message().c_str());
    return;
  }
  std::vector<JointState> st;
  std::vector<double> q(joints->size(), 0.0);
  double t = 0;
  for (auto _ : state) {
    if (Status r = joints->Read(&st); !r) {
      state.SkipWithError(r.message().c_str());
      break;
    }
    t += 0.004;
    for (double& x : q) x = 0.05 * std::sin(t);
    joints->Write(q);
  }
  joints->Disable();
  state.counters["joints"] = double(joints->size());
}

void bus_cycle_canopen_3_joints(benchmark::State& s) {
  Cycle(s, true, false);
}
void bus_cycle_modbus_2_joints(benchmark::State& s) {
  Cycle(s, false, true);
}
void bus_cycle_composite_5_joints(benchmark::State& s) {
  Cycle(s, true, true);
}
BENCHMARK(bus_cycle_canopen_3_joints)->Unit(benchmark::kMicrosecond)->UseRealTime()->MinTime(1.0);
BENCHMARK(bus_cycle_modbus_2_joints)->Unit(benchmark::kMicrosecond)->UseRealTime()->MinTime(1.0);
BENCHMARK(bus_cycle_composite_5_joints)->Unit(benchmark::kMicrosecond)->UseRealTime()->MinTime(1.0);

void bus_codec_tpdo1_roundtrip(benchmark::State& state) {
  std::int32_t p = 0;
  for (auto _ : state) {
    const can::Frame f = canopen::EncodeTpdo1(3, {0x1237, ++p});
    std::uint8_t node;
    canopen::DriveFeedback fb;
    benchmark::DoNotOptimize(canopen::DecodeTpdo1(f, &node, &fb, nullptr));
  }
}
BENCHMARK(bus_codec_tpdo1_roundtrip);

}  // namespace
