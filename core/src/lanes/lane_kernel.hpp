#pragma once
// The lanes' step kernel (lane_kernel.inc), compiled once per instruction set, and the block of
// lanes it works on: structure of arrays, one column per lane.

#include "lane_model.hpp"

namespace aga::lanes {

struct LaneAeroBlock {
    double altitude[width], density[width], airspeed[width], lift[width], drag[width], g_load[width],
        convective[width], radiative[width], leading_edge[width];
};

struct LaneBlock {
    // In: each lane's state, first stage, the step size the stages take and the one the
    // interpolant takes (the step's end time less its start, as Pass::step has it), the bank.
    double y[6][width], k1[6][width], h[width], h_dense[width], cos_bank[width], sin_bank[width];
    // Out: the propagated state, its error norm (Pass::accepted_step's), the derivative and the
    // aerodynamic state at the end, the interpolant's defect, the summary rule's interior states.
    double y_new[6][width], k_end[6][width], err[width], defect[width];
    LaneAeroBlock end, interior[2];
};

using StepKernel = void (*)(const LaneModel&, LaneBlock&);

namespace avx2 {
void step(const LaneModel& m, LaneBlock& b);
}
namespace baseline {
void step(const LaneModel& m, LaneBlock& b);
}

}  // namespace aga::lanes
