#pragma once
// The lanes' model (lane_model.hpp) of a pass's settings and built models (batch.cpp).

#include <vector>

#include "aga/simulator.hpp"
#include "lane_model.hpp"

namespace aga::lanes {

// The model with the tabulated atmosphere's columns it points into (not copyable: the pointers
// are into this object's own vectors, which a move keeps).
struct LaneSetup {
    LaneModel model;
    std::vector<double> altitude, log_rho;
    LaneSetup() = default;
    LaneSetup(const LaneSetup&) = delete;
    LaneSetup& operator=(const LaneSetup&) = delete;
    LaneSetup(LaneSetup&&) = default;
    LaneSetup& operator=(LaneSetup&&) = default;
};

// The model of settings the lanes support (lane_support in aga/batch.hpp).
LaneSetup lane_setup(const SimulationSettings& settings, const PassModels& models);

}  // namespace aga::lanes
