// Render time of the simulated camera: one 656x491 frame of a 20-primitive tabletop scene
// (projector on, two lights, one with shadows), on 1 and 2 threads (the peer ratio), with fresh
// output buffers per frame (Render) and with reused ones (RenderInto).
//
//   build/release/bench/armeye_bench --benchmark_filter=Sim
#include <string>

#include <benchmark/benchmark.h>

#include "armeye/sim/render.hpp"
#include "armeye/sim/scene.hpp"

namespace {

// 2 supports + 18 object primitives = 20 primitives.
const char* const kScene20 = R"(
name: bench-20
seed: 11
materials:
  table: {texture: wood, color: [0.6, 0.43, 0.27], color2: [0.42, 0.28, 0.16], scale_m: 0.01, contrast: 0.7}
  floor: {texture: noise, color: 0.5, color2: 0.4, scale_m: 0.02}
  card: {texture: noise, color: [0.72, 0.56, 0.38], color2: [0.58, 0.43, 0.28], scale_m: 0.006}
  print: {texture: checker, color: [0.2, 0.35, 0.75], color2: 0.85, scale_m: 0.012}
  metal: {texture: flat, color: 0.7, specular: 0.9, shininess: 60, reflectivity: 0.3}
  plastic: {texture: flat, color: [0.9, 0.78, 0.2], specular: 0.3, shininess: 30}
lights:
  ambient: 0.25
  points:
    - {position_m: [0.5, 0.2, 1.9], intensity: 0.6}
    - {position_m: [-0.2, -0.5, 2.2], intensity: 0.2, shadows: false}
projector: {position_m: [0.1, 0.06, 1.4], look_at_m: [0.6, 0, 0.74], fov_deg: 30, resolution_px: 512}
objects:
  - {name: table, role: support, shape: box, size_m: [1.2, 0.9, 0.04], position_m: [0.6, 0, 0.7], material: table}
  - {name: floor, role: support, shape: plane, material: floor}
  - {shape: box, size_m: [0.05, 0.04, 0.06], position_m: [0.55, -0.06, 0.75], rpy_deg: [0, 0, 20], material: card}
  - {shape: box, size_m: [0.04, 0.04, 0.03], position_m: [0.62, -0.08, 0.735], material: print}
  - {shape: box, size_m: [0.08, 0.05, 0.02], position_m: [0.66, 0.05, 0.73], rpy_deg: [0, 0, -30], material: print}
  - {shape: box, size_m: [0.03, 0.03, 0.07], position_m: [0.52, 0.07, 0.755], material: card}
  - {shape: box, size_m: [0.05, 0.02, 0.04], position_m: [0.7, -0.02, 0.74], material: card}
  - {shape: box, size_m: [0.02, 0.06, 0.02], position_m: [0.58, 0.02, 0.73], material: print}
  - {shape: cylinder, radius_m: 0.025, length_m: 0.09, position_m: [0.6, 0.1, 0.765], material: metal}
  - {shape: cylinder, radius_m: 0.02, length_m: 0.05, position_m: [0.5, -0.01, 0.745], material: metal}
  - {shape: cylinder, radius_m: 0.03, length_m: 0.01, position_m: [0.68, 0.11, 0.725], material: plastic}
  - {shape: cylinder, radius_m: 0.01, length_m: 0.1, position_m: [0.64, -0.12, 0.73], axis: [1, 0.3, 0], material: plastic}
  - {shape: sphere, radius_m: 0.025, position_m: [0.56, -0.12, 0.745], material: plastic}
  - {shape: sphere, radius_m: 0.02, position_m: [0.72, 0.07, 0.74], material: metal}
  - {shape: sphere, radius_m: 0.015, position_m: [0.49, 0.12, 0.735], material: plastic}
  - {shape: sphere, radius_m: 0.03, position_m: [0.75, -0.09, 0.75], material: card}
  - {shape: ellipsoid, radii_m: [0.03, 0.02, 0.015], position_m: [0.62, 0.0, 0.735], material: card}
  - {shape: ellipsoid, radii_m: [0.02, 0.035, 0.02], position_m: [0.47, -0.08, 0.74], material: plastic}
  - {shape: capsule, radius_m: 0.008, length_m: 0.08, position_m: [0.7, 0.0, 0.728], axis: [0, 1, 0], material: metal}
  - {shape: capsule, radius_m: 0.012, length_m: 0.05, position_m: [0.54, 0.04, 0.732], axis: [1, 0, 0], material: print}
trajectory: {position_m: [0.05, 0, 1.3], look_at_m: [0.6, 0, 0.74]}
)";

const armeye::sim::Scene& Scene20() {
  static const armeye::sim::Scene scene = armeye::sim::ParseScene(kScene20, "bench-20");
  return scene;
}

void BM_SimRenderFrame(benchmark::State& state) {
  const armeye::sim::Scene& scene = Scene20();
  armeye::sim::RenderOptions options;
  options.threads = static_cast<int>(state.range(0));
  int frame = 0;
  for (auto _ : state) {
    options.noise_seed = static_cast<std::uint64_t>(frame);
    const auto view = armeye::sim::Render(scene, scene.sensor.camera,
                                          scene.trajectory.Pose(frame++ % 17), options);
    benchmark::DoNotOptimize(view.image.data);
  }
  state.counters["primitives"] = scene.PrimitiveCount();
  state.counters["px"] = scene.sensor.camera.width * scene.sensor.camera.height;
}
BENCHMARK(BM_SimRenderFrame)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same frames rendered as a stream (a simulated camera): RenderInto reuses the previous
// frame's buffers, so no fresh memory is touched (page faults are expensive on a VM).
void BM_SimRenderFrameReuse(benchmark::State& state) {
  const armeye::sim::Scene& scene = Scene20();
  armeye::sim::RenderOptions options;
  options.threads = static_cast<int>(state.range(0));
  armeye::sim::RenderedView view;
  armeye::sim::RenderScratch scratch;
  int frame = 0;
  for (auto _ : state) {
    options.noise_seed = static_cast<std::uint64_t>(frame);
    armeye::sim::RenderInto(scene, scene.sensor.camera, scene.trajectory.Pose(frame++ % 17),
                            options, &view, &scratch);
    benchmark::DoNotOptimize(view.image.data);
  }
}
BENCHMARK(BM_SimRenderFrameReuse)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// Peer of BM_SimRenderFrame/1 in the same run: the same scene with the projector and the
// shadows switched off (what the shadow rays and the dot pattern cost).
void BM_SimRenderFrameNoShadowsNoProjector(benchmark::State& state) {
  armeye::sim::Scene scene = Scene20();
  scene.projector.enabled = false;
  for (armeye::sim::PointLight& l : scene.lights) l.shadows = false;
  armeye::sim::RenderOptions options;
  options.threads = 1;
  int frame = 0;
  for (auto _ : state) {
    const auto view = armeye::sim::Render(scene, scene.sensor.camera,
                                          scene.trajectory.Pose(frame++ % 17), options);
    benchmark::DoNotOptimize(view.image.data);
  }
}
BENCHMARK(BM_SimRenderFrameNoShadowsNoProjector)->Unit(benchmark::kMillisecond)->UseRealTime();

// A whole 17-frame scan with ground truth (labels, appearance image, handle-free).
void BM_SimRenderScan(benchmark::State& state) {
  const armeye::sim::Scene& scene = Scene20();
  for (auto _ : state) {
    const armeye::Scan scan = armeye::sim::RenderScan(scene);
    benchmark::DoNotOptimize(scan.frames.data());
  }
}
BENCHMARK(BM_SimRenderScan)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

}  // namespace
