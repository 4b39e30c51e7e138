// libFuzzer harness for study files (eval/study.h): StudyFromJson checks a
// sweep's scenes, seeds, axes, design and sampling; a study that reads is
// expanded into its sweep points (config hashes, --set assignments) when it
// has at most 20,000 of them (the reader itself refuses more than 10 million;
// a fuzzer's memory limit is smaller).
#include <cstdint>
#include <string>

#include "core/error.h"
#include "core/json_io.h"
#include "eval/study.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace hairlab;
  try {
    const Json j = ParseJson(std::string(fuzz::AsText(data, size)), "study.json");
    const Study study = StudyFromJson(j, "/fuzz/studies/study.json");
    (void)study.Describe();
    double points = static_cast<double>(study.scenes.size()) * study.seeds.size();
    if (study.design == "grid") {
      for (const StudyAxis& a : study.axes) points *= a.values.size();
    } else {
      double sum = 1;
      for (const StudyAxis& a : study.axes) sum += a.values.size();
      points *= sum;
    }
    if (!study.sampling.method.empty()) points *= study.sampling.count;
    if (points > 20000) return 0;
    for (const SweepPoint& p : ExpandStudy(study)) {
      (void)p.ReconSets(study);
      (void)p.SceneSets();
    }
  } catch (const Error&) {
  }
  return 0;
}
