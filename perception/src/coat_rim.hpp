#pragma once
// A clear coat's rim as a silhouette edge shows it (CoatedRim, edge_search.hpp): the
// Fresnel equations' rim taken out of the target's pixels, the edge where the coat's model
// fits the row best. Called by edges.cpp's area method where the target's coat is known.
#include "enclose/perception/edge_search.hpp"

namespace enclose::perception::detail {

/// A coated rim's edge (CoatedRim) in the row `p[0..size)`, the target at higher indices
/// (`target_side` +1) or lower (-1), `background` the background's level beside it, from
/// the matte estimate `start`. NaN where no trial edge fits.
double coat_edge(const float* p, int size, double start, int target_side, double background, const CoatedRim& rim);

}  // namespace enclose::perception::detail
