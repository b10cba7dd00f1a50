#pragma once

namespace advshield {

/// Row-major 28 x 28 closed-loop matrix A of the SpaceEx helicopter (see the .cc).
extern const double kHelicopterA[28 * 28];

}  // namespace advshield
