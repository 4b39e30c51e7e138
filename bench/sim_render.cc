// bench_sim_render: the depth (ToF) and color renders of the default scene's
// reference sensor next to raw Embree closest-hit throughput on the same scene,
// in one run, and the truth visibility pass. The render
// benchmarks run on one thread; times are process CPU time (so load on the
// machine changes them little). Counters:
//   cpu_ms           CPU time of one render (nothing timed inside it): the
//                    median over the rounds below
//   rays_per_s       the render's rays (primary, shadow, truth) per CPU second
//   raw_rays_per_s   raw Embree closest-hit (rtcIntersect16, no hit record) on
//                    the same camera with the same rays per pixel (wall time)
//   traversal_share  time in Embree / render time, measured without a clock in
//                    the render: the render runs once more recording every
//                    Embree call it makes (bench/embree_calls.h); those
//                    exact calls are replayed, and the CPU time of the replay
//                    minus that of a replay that only fills the same packets
//                    is the Embree time. Packet filling, hit records (FillHit)
//                    and everything else count as render overhead. The replay
//                    runs with warmer caches than the render did, so if
//                    anything this undercounts traversal. Rounds of {render,
//                    replay, fill-only replay} (7 for depth, 3 for color) each
//                    give a share; this is their median, share_cv their spread
//                    (sd / mean), replay_ms and fill_ms the two replays' medians.
//   other_share      1 - traversal_share: sampling, shading, the ToF model
//   traversal_share_clock  the older measure: steady_clock around every
//                    rtcIntersect/rtcOccluded call / render time, both in a
//                    third render with that clock on
//                    (wall / wall: under load both include waiting)
//   clock_overhead   that render's CPU time / the plain render's - 1: what the
//                    two clock reads per call cost (noisy under load)
//   clock_read_ns    CPU cost of one steady_clock read; clock_reads_share =
//                    2 x that x Embree calls per render / render CPU time
// Also raw throughput of the curve types (flat_linear, round_linear) on the
// same wig, for the choice in scene.h.
//
// BM_VisibilitySubset runs the visibility pass on one thread over every 20th
// strand, for quick comparisons; BM_VisibilityCpu over every 5th, timed in
// process CPU time (steadier on a shared machine) without the Embree clock.
// BM_ColorRenderPlain/N renders sensor N (0 back, 1 left, 2 right).
// HAIRLAB_BENCH_SCENE=FILE benchmarks another scene file than
// scenes/default.json (e.g. a frozen copy for before/after).
//
//   build/bench/bench_sim_render --benchmark_min_time=0.1
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <map>
#include <string>
#include <memory>
#include <vector>

#include <benchmark/benchmark.h>

#include "bench/embree_calls.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "sim/color_render.h"
#include "sim/embree_scene.h"
#include "sim/head.h"
#include "sim/scene.h"
#include "sim/tof_depth.h"
#include "sim/truth_render.h"
#include "sim/wig.h"

namespace hairlab {
namespace {

struct World {
  Scene scene;
  std::unique_ptr<Head> head;
  Wig wig;
  std::vector<SimSensor> rig;
};

const World& GetWorld() {
  static const World* world = [] {
    auto* w = new World;
    SetProgressEnabled(false);
    // HAIRLAB_BENCH_SCENE: another scene file (e.g. a frozen copy for before/after runs).
    const char* scene_file = std::getenv("HAIRLAB_BENCH_SCENE");
    w->scene = LoadScene(scene_file != nullptr && *scene_file
                             ? std::filesystem::path(scene_file)
                             : std::filesystem::path(HAIRLAB_SOURCE_DIR) / "scenes" / "default.json");
    w->head = std::make_unique<Head>(Head::Build(w->scene.options.head, w->scene.base_dir));
    w->wig = GenerateWig(w->scene.options.wig, *w->head, w->scene.options.seed, w->scene.base_dir);
    w->rig = BuildRig(w->scene.options);
    return w;
  }();
  return *world;
}

const EmbreeScene& GetScene(const std::string& curve) {
  static std::map<std::string, std::unique_ptr<EmbreeScene>> scenes;
  auto& s = scenes[curve];
  if (!s) {
    const World& w = GetWorld();
    SceneOptions o = w.scene.options;
    o.render.hair_curve = curve;
    s = std::make_unique<EmbreeScene>(MakeSceneGeometry(o, &w.head->mesh(), &w.wig.strands, -1), o);
  }
  return *s;
}

// The rays of a camera: `per_pixel` stratified rays in every pixel, no jitter.
double TraceRawSeconds(const EmbreeScene& scene, const CameraModel& cam, const Rigid3& world_from_cam,
                       int per_pixel, int64_t* rays) {
  const CameraRays table(cam, world_from_cam);
  const int cols = static_cast<int>(std::ceil(std::sqrt(per_pixel)));
  const auto start = std::chrono::steady_clock::now();
  std::atomic<int64_t> total{0};
  ParallelFor(0, cam.height, [&](int64_t y) {
    Eigen::Vector3f orgs[16], dirs[16];
    int m = 0;
    int64_t local = 0;
    for (int x = 0; x < cam.width; ++x)
      for (int s = 0; s < per_pixel; ++s) {
        orgs[m] = table.origin();
        dirs[m] = table.WorldDirection(x + ((s % cols) + 0.5f) / cols - 0.5f,
                                       y + ((s / cols) + 0.5f) / cols - 0.5f);
        if (++m == 16) {
          scene.TraceRaw16(m, orgs, dirs);
          local += m;
          m = 0;
        }
      }
    if (m) scene.TraceRaw16(m, orgs, dirs);
    total += local + m;
  });
  *rays = total;
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void BM_RawClosestHit(benchmark::State& state, const std::string& curve) {
  const World& w = GetWorld();
  const EmbreeScene& scene = GetScene(curve);
  const Sensor& s = w.rig[0].truth;
  int64_t rays = 0, per = 0;
  for (auto _ : state) {
    TraceRawSeconds(scene, s.depth_camera, s.world_from_depth, 16, &per);
    rays += per;
  }
  state.counters["rays_per_s"] = benchmark::Counter(static_cast<double>(rays), benchmark::Counter::kIsRate);
  state.counters["segments"] = static_cast<double>(scene.num_curve_segments());
}
BENCHMARK_CAPTURE(BM_RawClosestHit, flat_linear, std::string("flat_linear"))->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_RawClosestHit, round_linear, std::string("round_linear"))->Unit(benchmark::kMillisecond)->UseRealTime();

double CpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n == 0 ? 0.0 : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Runs `render` (which returns its rays) on one thread: once recording its rays
// (bench::EmbreeRecording), then `rounds` rounds of {plain render (the render time),
// replay of the recording with Embree, replay filling the packets only}, each
// round giving a share (replay - fill) / render; the counters are the medians
// over the rounds (a round's three timings lie within a few seconds of each
// other, so load that comes and goes shifts them together), and share_cv is
// the spread of the rounds' shares (standard deviation / mean). Then one render
// with the per-call clock on. Sets the counters of the file comment.
template <class Render>
void RenderCounters(benchmark::State& state, const EmbreeScene& scene, const CameraModel& cam,
                    const Rigid3& world_from_cam, int raw_per_pixel, int rounds, Render&& render) {
  const int threads = ThreadCount();
  SetThreadCount(1);
  int64_t rays = 0, calls = 0;
  std::vector<double> cpus, replays, fills, shares;
  double cpu_clocked = 0, wall_clocked = 0, traversal_clock = 0, cpu_total = 0;
  for (auto _ : state) {
    bench::EmbreeRecording rec;
    bench::SetEmbreeRecording(&rec);
    render();
    bench::SetEmbreeRecording(nullptr);
    state.counters["recorded_rays"] = static_cast<double>(rec.rays());
    calls += static_cast<int64_t>(rec.batches.size());
    for (int r = 0; r < rounds; ++r) {
      double t0 = CpuSeconds();
      rays += render();
      const double cpu = CpuSeconds() - t0;
      t0 = CpuSeconds();
      benchmark::DoNotOptimize(bench::ReplayEmbreeCalls(rec, true));
      const double replay = CpuSeconds() - t0;
      t0 = CpuSeconds();
      benchmark::DoNotOptimize(bench::ReplayEmbreeCalls(rec, false));
      const double fill = CpuSeconds() - t0;
      cpus.push_back(cpu);
      replays.push_back(replay);
      fills.push_back(fill);
      shares.push_back((replay - fill) / cpu);
      cpu_total += cpu;
    }

    bench::ResetEmbreeSeconds();
    bench::SetEmbreeTiming(true);
    const double t0 = CpuSeconds();
    const auto w0 = std::chrono::steady_clock::now();
    render();
    wall_clocked += std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    cpu_clocked += CpuSeconds() - t0;
    bench::SetEmbreeTiming(false);
    traversal_clock += bench::EmbreeSeconds();
  }
  // The cost of one steady_clock read (CPU time over a million reads).
  double t0 = CpuSeconds();
  int64_t sink = 0;
  for (int i = 0; i < 1000000; ++i)
    sink += std::chrono::steady_clock::now().time_since_epoch().count() & 1;
  benchmark::DoNotOptimize(sink);
  const double per_read = (CpuSeconds() - t0) * 1e-6;
  int64_t raw_rays = 0;
  const double raw = TraceRawSeconds(scene, cam, world_from_cam, raw_per_pixel, &raw_rays);
  SetThreadCount(threads);
  const double n = static_cast<double>(state.iterations());
  const double cpu = Median(cpus);
  const double share = Median(shares);
  double mean = 0, var = 0;
  for (double x : shares) mean += x / shares.size();
  for (double x : shares) var += (x - mean) * (x - mean) / std::max<size_t>(1, shares.size() - 1);
  state.counters["cpu_ms"] = 1e3 * cpu;
  state.counters["replay_ms"] = 1e3 * Median(replays);
  state.counters["fill_ms"] = 1e3 * Median(fills);
  state.counters["rays_per_s"] = rays / cpu_total;
  state.counters["raw_rays_per_s"] = raw_rays / raw;
  state.counters["traversal_share"] = share;
  state.counters["other_share"] = 1.0 - share;
  state.counters["share_cv"] = mean > 0 ? std::sqrt(var) / mean : 0.0;
  state.counters["rounds"] = static_cast<double>(shares.size());
  state.counters["traversal_share_clock"] = traversal_clock / wall_clocked;
  state.counters["clock_overhead"] = cpu_clocked / (cpu * n) - 1.0;
  state.counters["clock_read_ns"] = per_read * 1e9;
  state.counters["clock_reads_share"] = 2 * per_read * calls / (cpu * n);
}

// The views of a sensor with their ray tables built here, outside the timing
// (a fixed sensor's table serves all its frames: Simulate builds it once too).
DepthView DepthViewWithTable(const SimSensor& s) {
  return DepthView{s.truth.depth_camera, s.truth.world_from_depth, s.true_offset_mm, 0,
                   std::make_shared<const CameraRays>(s.truth.depth_camera,
                                                      s.truth.world_from_depth)};
}
ColorView ColorViewWithTable(const SimSensor& s) {
  return ColorView{s.truth.color_camera, s.truth.world_from_color(), 0,
                   std::make_shared<const CameraRays>(s.truth.color_camera,
                                                      s.truth.world_from_color())};
}

// Rounds of render + replays per benchmark iteration (RenderCounters).
constexpr int kDepthRounds = 7;
constexpr int kColorRounds = 3;

void BM_DepthRender(benchmark::State& state) {
  const World& w = GetWorld();
  const EmbreeScene& scene = GetScene(w.scene.options.render.hair_curve);
  const SimSensor& s = w.rig[0];
  const DepthView view = DepthViewWithTable(s);
  RenderCounters(state, scene, view.camera, view.world_from_depth, w.scene.options.depth.sub_rays,
                 kDepthRounds, [&] {
                   const DepthFrame f = RenderDepth(scene, view, w.scene.options.depth, 1);
                   return f.rays;
                 });
}
BENCHMARK(BM_DepthRender)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

void BM_ColorRender(benchmark::State& state) {
  const World& w = GetWorld();
  const EmbreeScene& scene = GetScene(w.scene.options.render.hair_curve);
  const SimSensor& s = w.rig[0];
  const ColorView view = ColorViewWithTable(s);
  // Raw closest-hit on the color camera with the first pass's rays per pixel.
  const ColorModelOptions& color = w.scene.options.color;
  RenderCounters(state, scene, view.camera, view.world_from_color,
                 color.adaptive ? color.initial_samples : color.samples_per_pixel, kColorRounds,
                 [&] {
                   const ColorFrame f = RenderColor(scene, view, color, 1);
                   state.counters["refined_px"] = static_cast<double>(f.refined_pixels);
                   return f.rays();
                 });
}
BENCHMARK(BM_ColorRender)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

// The renders alone on one thread, nothing else, for profiles: `perf record -D 30000
// bench_sim_render --benchmark_filter=DepthRenderPlain --benchmark_min_time=30` (the
// delay skips building the scene).
void BM_DepthRenderPlain(benchmark::State& state) {
  const World& w = GetWorld();
  const EmbreeScene& scene = GetScene(w.scene.options.render.hair_curve);
  const SimSensor& s = w.rig[0];
  const DepthView view = DepthViewWithTable(s);
  const int threads = ThreadCount();
  SetThreadCount(1);
  for (auto _ : state)
    benchmark::DoNotOptimize(RenderDepth(scene, view, w.scene.options.depth, 1).rays);
  SetThreadCount(threads);
}
BENCHMARK(BM_DepthRenderPlain)->Unit(benchmark::kMillisecond);

void BM_ColorRenderPlain(benchmark::State& state) {
  const World& w = GetWorld();
  const EmbreeScene& scene = GetScene(w.scene.options.render.hair_curve);
  const SimSensor& s = w.rig[state.range(0)];
  const ColorView view = ColorViewWithTable(s);
  const int threads = ThreadCount();
  SetThreadCount(1);
  for (auto _ : state)
    benchmark::DoNotOptimize(RenderColor(scene, view, w.scene.options.color, 1).rays());
  SetThreadCount(threads);
}
// Argument: the sensor (0 back, 1 left, 2 right in the default rig).
BENCHMARK(BM_ColorRenderPlain)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

// Building a sensor's ray table (CameraRays) on one thread: what a render
// paid per frame before the table was built once per sensor (DepthView::rays,
// ColorView::rays). Argument 0: the depth camera, 1: the color camera.
void BM_CameraRaysTable(benchmark::State& state) {
  const World& w = GetWorld();
  const Sensor& s = w.rig[0].truth;
  const bool color = state.range(0) == 1;
  const int threads = ThreadCount();
  SetThreadCount(1);
  for (auto _ : state) {
    const CameraRays table(color ? s.color_camera : s.depth_camera,
                           color ? s.world_from_color() : s.world_from_depth);
    benchmark::DoNotOptimize(table.origin());
  }
  SetThreadCount(threads);
}
BENCHMARK(BM_CameraRaysTable)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// The truth visibility pass of the three sensors (all threads).
void BM_Visibility(benchmark::State& state) {
  const World& w = GetWorld();
  const EmbreeScene& scene = GetScene(w.scene.options.render.hair_curve);
  std::vector<std::string> names;
  std::vector<ColorView> views;
  for (const SimSensor& s : w.rig) {
    names.push_back(s.truth.name);
    views.push_back({s.truth.color_camera, s.truth.world_from_color(), s.index});
  }
  int64_t rays = 0, culled = 0;
  double seconds = 0;
  for (auto _ : state) {
    VisibilitySummary vs;
    ComputeVisibility(scene, w.wig.strands, names, views,
                      w.scene.options.truth.visibility_tolerance_m, &vs);
    rays += vs.rays;
    culled += vs.culled_by_solids;
    seconds += vs.seconds;
  }
  state.counters["rays_per_s"] = rays / seconds;
  state.counters["settled_by_solids"] = static_cast<double>(culled) / state.iterations();
}
BENCHMARK(BM_Visibility)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

// What the visibility pass reads for every `every`-th strand of the wig.
struct VisibilityInputs {
  HairModel strands;
  std::vector<std::string> names;
  std::vector<ColorView> views;
};
VisibilityInputs VisibilitySubsetInputs(const World& w, int every) {
  VisibilityInputs in;
  for (int64_t i = 0; i < w.wig.strands.NumStrands(); i += every) {
    std::vector<Eigen::Vector3f> pts(w.wig.strands.points.begin() + w.wig.strands.offsets[i],
                                     w.wig.strands.points.begin() + w.wig.strands.offsets[i + 1]);
    in.strands.AddStrand(pts);
  }
  for (const SimSensor& s : w.rig) {
    in.names.push_back(s.truth.name);
    in.views.push_back({s.truth.color_camera, s.truth.world_from_color(), s.index});
  }
  return in;
}

// The visibility pass on one thread over every 20th strand (quick comparisons).
void BM_VisibilitySubset(benchmark::State& state) {
  const World& w = GetWorld();
  const EmbreeScene& scene = GetScene(w.scene.options.render.hair_curve);
  const VisibilityInputs in = VisibilitySubsetInputs(w, 20);
  const HairModel& subset = in.strands;
  const std::vector<std::string>& names = in.names;
  const std::vector<ColorView>& views = in.views;
  const int threads = ThreadCount();
  SetThreadCount(1);
  int64_t rays = 0, visible = 0;
  double seconds = 0;
  bench::ResetEmbreeSeconds();
  bench::SetEmbreeTiming(true);
  for (auto _ : state) {
    VisibilitySummary vs;
    ComputeVisibility(scene, subset, names, views, w.scene.options.truth.visibility_tolerance_m,
                      &vs);
    rays += vs.rays;
    seconds += vs.seconds;
    for (int64_t v : vs.visible_per_sensor) visible += v;
  }
  bench::SetEmbreeTiming(false);
  SetThreadCount(threads);
  state.counters["rays_per_s"] = rays / seconds;
  state.counters["visible"] = static_cast<double>(visible) / state.iterations();
  state.counters["traversal_share"] = bench::EmbreeSeconds() / seconds;
}
BENCHMARK(BM_VisibilitySubset)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

// The visibility pass on one thread over every 5th strand, process CPU time
// (manual time: load on the machine changes it little), no Embree clock.
void BM_VisibilityCpu(benchmark::State& state) {
  const World& w = GetWorld();
  const EmbreeScene& scene = GetScene(w.scene.options.render.hair_curve);
  const VisibilityInputs in = VisibilitySubsetInputs(w, 5);
  const int threads = ThreadCount();
  SetThreadCount(1);
  int64_t rays = 0;
  for (auto _ : state) {
    const double t0 = CpuSeconds();
    VisibilitySummary vs;
    ComputeVisibility(scene, in.strands, in.names, in.views,
                      w.scene.options.truth.visibility_tolerance_m, &vs);
    state.SetIterationTime(CpuSeconds() - t0);
    rays += vs.rays;
  }
  SetThreadCount(threads);
  state.counters["rays"] = static_cast<double>(rays) / state.iterations();
}
BENCHMARK(BM_VisibilityCpu)->Unit(benchmark::kMillisecond)->UseManualTime()->Iterations(3);
}  // namespace
}  // namespace hairlab
