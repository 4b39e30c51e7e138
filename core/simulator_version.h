// The version of the simulator's output model (sim/): bump it whenever the
// simulator writes a different capture for the same scene file and seed (a
// new noise realisation, a changed sensor model, another wig), and not for
// changes that keep captures byte-identical (speedups of the same arithmetic).
// The sweep engine puts it in its capture-cache key (eval/study.cc), so a
// study never scores a cached capture that the current simulator would not
// write.
#pragma once

namespace hairlab {

//  1  the ribbon-wisp scenes of 244a042 and the byte-identical speedups after it
//  2  SinCos polynomial and paired 24-bit sub-ray uniforms in the ToF model
//     (a new noise realisation, statistically the same)
//  3  the ToF model lane-wise in float (float phasors and sincos, float
//     Box-Muller normals, one 64-bit draw per sub-ray), the color sensor
//     noise as float Box-Muller, the light-disc sincos in float and the
//     truth orientation by the projection's analytic derivative (new noise
//     realisations, statistically the same); then the written depth
//     offset's error sigma 1 -> 0.3 mm (sim/scene.h; capture.json only)
//  4  bodies (head.body: shoulders, torso and clothing, on in every bundled
//     hair scene), interpolated children for strand-file wigs (wig.children,
//     ~90k fibres by default), strand-file points pushed out of the head,
//     quads split along the shorter diagonal and n-gons ear-clipped in OBJ heads
//  5  procedural styles (sim/wig_style.h): strays in every style, side_swept's
//     wisps each on their own sweep, the ponytail's strands led through their
//     slots in the tie and its tail's wisps turned again below it
//  6  sensor realism: the closed room with furniture (room.closed), libfreenect2's
//     joint bilateral phasor filter and max-edge test as an option
//     (depth.bilateral_filter, off by default), a depth footprint option, the
//     color camera's lens distortion (rig.color_distortion), written intrinsics
//     and color_from_depth errors (calibration.*_error*, off by default); truth/head.obj holds
//     the body as rendered
//  7  the color camera's rays on the inner branch of its distortion where the
//     model folds in the corners (CameraModel::Undistort, CameraRays): rows
//     of the color image and its truth no longer look along the outer branch
//  8  the edge filter's least mean amplitude sum is libfreenect2's 50 in the
//     model's amplitude units (it was 50 / ir_output_scale): fewer edge
//     pixels of dim surfaces dropped
//  9  capture.json's scene options list the fibres' near-infrared
//     transmission (depth.fibre_transmission, off by default, and
//     depth.max_fibre_passes); images and truth are byte-identical to 8
inline constexpr int kSimulatorModelVersion = 9;

}  // namespace hairlab
