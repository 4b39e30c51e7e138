#include "calib/calibration_report.h"

#include <cmath>
#include <iomanip>
#include <sstream>

namespace hairlab {
namespace calib_internal {

void ReportCornerResiduals(const std::vector<Observation>& obs, CalibrationSummary* sum) {
  const int n = static_cast<int>(sum->sensors.size());
  const PooledCornerRms rms = PoolCornerRms(obs, n);
  sum->used = rms.used;
  sum->rms_px = rms.all_px;
  for (int s = 0; s < n; ++s) {
    SensorCalibrationReport& r = sum->sensors[s];
    r.ir_views = rms.ir_views[s];
    r.color_views = rms.color_views[s];
    r.ir_rms_px = rms.ir_px[s];
    r.color_rms_px = rms.color_px[s];
  }
}

void ReportObservations(const std::vector<Observation>& obs,
                        const std::vector<CalibrationView>& views, const CaptureInfo& rig,
                        CalibrationSummary* sum) {
  for (const Observation& o : obs) {
    ObservationReport r;
    r.view = views[o.view].name;
    r.sensor = rig.sensors[o.sensor].name;
    r.camera = CameraName(o.cam);
    r.detected = o.detection.found;
    r.detector = o.detection.detector;
    r.grid_rms_px = o.detection.grid_rms_px;
    r.used = o.used;
    r.turned = o.labeling.turned;
    r.mirrored = o.labeling.mirrored;
    r.dropped_because = o.dropped;
    r.rms_px = o.rms_px;
    r.max_px = o.max_px;
    sum->observations_report.push_back(r);
  }
}

}  // namespace calib_internal

std::string CalibrationSummary::FullReport() const {
  std::ostringstream os;
  os << hairlab::FullReport(*this);
  if (!enabled) return os.str();
  for (const auto& t : spanning_tree) os << "  tree: " << t << "\n";
  if (!depth_plane_note.empty()) os << "  " << depth_plane_note << "\n";
  os << "  sensor      ir views  ir rms px  color views  color rms px  depth offset mm (capture)"
        "  color_from_depth change deg / mm\n";
  for (const auto& s : sensors) {
    os << "  " << std::left << std::setw(12) << s.name << std::right << std::setw(8) << s.ir_views
       << std::setw(11) << std::setprecision(3) << s.ir_rms_px << std::setw(13) << s.color_views
       << std::setw(14) << s.color_rms_px << std::setw(11) << std::setprecision(2)
       << s.depth_offset_mm << " (" << s.capture_depth_offset_mm << ")"
       << (s.depth_offset_measured ? "" : " not measured") << std::setw(14) << std::setprecision(3)
       << s.color_from_depth_change_deg << " / " << std::setprecision(2)
       << s.color_from_depth_change_mm << (s.color_from_depth_refined ? "" : " (kept)") << "\n";
  }
  os << "  per view rms px (sensor/camera):";
  std::string last_view;
  for (const auto& o : observations_report) {
    if (o.view != last_view) {
      os << "\n    " << o.view << ":";
      last_view = o.view;
    }
    os << " " << o.sensor << "/" << o.camera << "=";
    if (!o.detected) {
      os << "missed";
    } else {
      os << std::setprecision(3) << o.rms_px << (o.used ? "" : " (dropped)");
    }
  }
  os << "\n";
  return os.str();
}

Json CalibrationSummary::ToJson() const {
  Json j = SummaryJson(*this);
  if (!depth_plane_note.empty()) j["depth_plane_note"] = depth_plane_note;
  j["spanning_tree"] = spanning_tree;
  Json js = Json::object();
  for (const auto& s : sensors) {
    Json e = SummaryJson(s);
    Json pv = Json::array();
    for (double v : s.depth_offset_per_view_mm)
      pv.push_back(std::isfinite(v) ? Json(v) : Json(nullptr));
    e["depth_offset_per_view_mm"] = pv;
    js[s.name] = e;
  }
  j["sensors"] = js;
  Json jo = Json::array();
  for (const auto& o : observations_report) {
    Json e = Json::object();
    e["view"] = o.view;
    e["sensor"] = o.sensor;
    e["camera"] = o.camera;
    e["detected"] = o.detected;
    if (o.detected) {
      e["detector"] = o.detector;
      e["grid_rms_px"] = o.grid_rms_px;
      e["used"] = o.used;
      e["turned"] = o.turned;
      e["mirrored"] = o.mirrored;
      e["rms_px"] = o.rms_px;
      e["max_px"] = o.max_px;
      if (!o.dropped_because.empty()) e["dropped_because"] = o.dropped_because;
    }
    jo.push_back(e);
  }
  j["per_view"] = jo;
  return j;
}

}  // namespace hairlab
