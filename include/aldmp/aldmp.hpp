#pragma once
// Umbrella header of the aldmp library.
#include "aldmp/basis.hpp"
#include "aldmp/demonstration.hpp"
#include "aldmp/error.hpp"
#include "aldmp/fit.hpp"
#include "aldmp/generalize.hpp"
#include "aldmp/path.hpp"
#include "aldmp/primitive.hpp"
#include "aldmp/primitive_io.hpp"
#include "aldmp/rollout.hpp"
#include "aldmp/stepper.hpp"
