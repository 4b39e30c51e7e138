// Point-to-plane ICP (recon/icp.h): a 60k-point target and a 60k-point source
// (sampled at stride 2) of a sphere + two planes, 1 degree and 10 mm apart,
// the default capture's calibration error. Gauss-Newton and Ceres solvers;
// the counters give the remaining error.
//
//   bench_recon_icp --benchmark_min_time=0.5
#include <cmath>

#include <benchmark/benchmark.h>

#include "core/kd_tree.h"
#include "core/rng.h"
#include "recon/icp.h"

namespace hairlab {
namespace {

void Sample(uint64_t seed, int n, std::vector<Eigen::Vector3f>* pts, std::vector<Eigen::Vector3f>* nrm) {
  Rng rng(seed);
  for (int i = 0; i < n; ++i) {
    const double u = rng.Uniform();
    if (u < 0.5) {
      Eigen::Vector3d d(rng.Normal(), rng.Normal(), -std::abs(rng.Normal()));
      d.normalize();
      pts->push_back((Eigen::Vector3d(0, 0, 1) + 0.1 * d).cast<float>());
      nrm->push_back(d.cast<float>());
    } else if (u < 0.8) {
      pts->emplace_back(rng.Uniform(-0.25, 0.25), rng.Uniform(-0.25, 0.25), 1.2);
      nrm->emplace_back(0, 0, -1);
    } else {
      const Eigen::Vector3d n = Eigen::Vector3d(-1, 0.3, -1).normalized();
      const Eigen::Vector3d a = n.unitOrthogonal(), b = n.cross(a);
      pts->push_back((Eigen::Vector3d(0.2, 0, 1.0) + rng.Uniform(-0.1, 0.1) * a +
                      rng.Uniform(-0.1, 0.1) * b).cast<float>());
      nrm->push_back(n.cast<float>());
    }
  }
}

void BM_Icp(benchmark::State& state, const char* solver) {
  std::vector<Eigen::Vector3f> target, tn, source, sn;
  Sample(1, 60000, &target, &tn);
  Sample(2, 60000, &source, &sn);
  const Rigid3 error = Rigid3::FromAxisAngle(
      Eigen::Vector3d(0.3, -0.8, 0.5).normalized() * (M_PI / 180.0), Eigen::Vector3d(0.006, -0.005, 0.0062));
  for (size_t i = 0; i < source.size(); ++i) {
    source[i] = error * source[i];
    sn[i] = (error.rotation * sn[i].cast<double>()).cast<float>();
  }
  IcpOptions options;
  options.solver = solver;
  const CloudKdTree index(&target);
  IcpResult r;
  for (auto _ : state) {
    r = AlignPointToPlane(source, sn, target, tn, index, options);
    benchmark::DoNotOptimize(r);
  }
  const Rigid3 residual = r.target_from_source * error;
  state.counters["rot_err_deg"] = RotationDistance(residual, Rigid3()) * 180 / M_PI;
  state.counters["trans_err_mm"] = residual.translation.norm() * 1e3;
  state.counters["iterations"] = r.iterations;
}
BENCHMARK_CAPTURE(BM_Icp, gauss_newton, "gauss_newton")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Icp, ceres, "ceres")->Unit(benchmark::kMillisecond);

// ICP's correspondence search: the nearest target point of every source
// point, kept when within the gate (6 mm, the last iterations'). Half the
// queries lie 2-5 cm off the target, as the parts of a sensor's cloud the
// reference sensor does not see. Arg 0: an unbounded search (Nearest), then
// the gate; 1: the search bounded by the gate (NearestWithin). Counter: the
// matches (equal in both).
void BM_GatedNearest(benchmark::State& state) {
  std::vector<Eigen::Vector3f> target, tn, queries, qn;
  Sample(1, 100000, &target, &tn);
  Sample(3, 50000, &queries, &qn);
  Rng rng(4);
  for (size_t i = 0; i < queries.size(); i += 2)
    queries[i] += qn[i] * static_cast<float>(-rng.Uniform(0.02, 0.05));
  const CloudKdTree index(&target);
  const double gate = 0.006;
  const float bound = std::nextafter(static_cast<float>(gate * gate), 1.0f);
  int64_t matches = 0;
  for (auto _ : state) {
    matches = 0;
    for (const Eigen::Vector3f& q : queries) {
      float d2 = 0;
      const int j = state.range(0) == 0 ? index.Nearest(q, &d2) : index.NearestWithin(q, bound, &d2);
      if (j >= 0 && d2 <= gate * gate) ++matches;
    }
    benchmark::DoNotOptimize(matches);
  }
  state.counters["matches"] = static_cast<double>(matches);
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(queries.size()));
}
BENCHMARK(BM_GatedNearest)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_KdTreeBuild(benchmark::State& state) {
  std::vector<Eigen::Vector3f> target, tn;
  Sample(1, 100000, &target, &tn);
  for (auto _ : state) {
    CloudKdTree index(&target);
    benchmark::DoNotOptimize(index);
  }
}
BENCHMARK(BM_KdTreeBuild)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace hairlab
