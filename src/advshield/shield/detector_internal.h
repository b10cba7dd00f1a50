// Access to the concrete detector kinds for the file writer (detector_io.cc); not public API.
#pragma once

#include "advshield/shield/detector.h"

namespace advshield::detail {

/// The network of an MLP detector, or nullptr if `d` is of another kind.
const MlpPolicyData* MlpDetectorData(const Detector& d);
/// The forest of a forest detector, or nullptr if `d` is of another kind.
const forest::RandomForest* ForestDetectorForest(const Detector& d);

}  // namespace advshield::detail
