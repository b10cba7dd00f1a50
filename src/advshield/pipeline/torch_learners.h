// The pipeline's libtorch trainers (learn/), for PipelineOptions::learners. Only libtorch
// builds have this (library advshield_learn); ADVSHIELD_HAVE_TORCH tells the callers.
#pragma once

#include "advshield/pipeline/pipeline.h"

namespace advshield {

/// MLP detector search, RL trainers and DAgger from learn/, and libtorch's version.
PipelineLearners TorchLearners();

}  // namespace advshield
