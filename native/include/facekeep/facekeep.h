// FaceKeep native core: every stage of the face-weight pipeline.
#pragma once

#include "facekeep/blazeface.h"
#include "facekeep/detector.h"
#include "facekeep/groups.h"
#include "facekeep/mesh.h"
#include "facekeep/morphology.h"
#include "facekeep/occluders.h"
#include "facekeep/sampling.h"
#include "facekeep/scoring.h"
#include "facekeep/simplify.h"
#include "facekeep/weights.h"
