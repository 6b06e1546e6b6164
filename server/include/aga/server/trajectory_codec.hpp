#pragma once
// Trajectories are stored as zlib-compressed binary tables: exact doubles, about a third of
// the size of CSV before compression, and decoded without parsing text.
#include <string>

#include "aga/api/job.hpp"

namespace aga::server {

std::string encode_trajectory(const aga::api::TrajectoryTable& table);
// Throws std::runtime_error on a corrupt blob.
aga::api::TrajectoryTable decode_trajectory(const std::string& blob);

// Keeps at most max_points rows, evenly spaced, always keeping the first and the last.
void decimate(aga::api::TrajectoryTable& table, std::size_t max_points);

}  // namespace aga::server
