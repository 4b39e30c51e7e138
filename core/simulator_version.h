// The version of the simulator's output model (sim/): bump it whenever the
// simulator writes a different capture for the same scene file and seed (a
// new noise realisation, a changed sensor model, another wig), and not for
// changes that keep captures byte-identical (speedups of the same arithmetic).
// The sweep engine puts it in its capture-cache key (eval/study.cc), so a
// study never scores a cached capture that the current simulator would not
// write.
#pragma once

namespace hairlab {

//  1  sessions 1-3 (up to the ribbon-wisp scenes of 244a042 and the
//     byte-identical speedups after it)
//  2  session 4: SinCos polynomial and paired 24-bit sub-ray uniforms in the
//     ToF model (a new noise realisation, statistically the same)
inline constexpr int kSimulatorModelVersion = 2;

}  // namespace hairlab
