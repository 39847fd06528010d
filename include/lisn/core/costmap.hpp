// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// \file
/// The layered costmap of the fast loop (after Nav2's costmap_2d, with LISN's SocialLayer),
/// one concept per file under lisn/core/costmap/: cost values, the layer interface, the social
/// layer, the region layer, the layered costmap with its static, obstacle and inflation parts.
///
/// Costs follow Nav2: 0 free … 252 increasingly costly, 253 inscribed (the robot's centre
/// here means contact), 254 lethal, 255 unknown. (LISN's ROS stack used a variant where free
/// space was 100; docs/costmap.md gives the mapping.)
///
/// Layers, each on its own grid, combine into the master grid by maximum, so the result does
/// not depend on layer order and no semantic layer can lower an obstacle:
///   static     walls and objects of the scene, rasterised once, with their inflation;
///   obstacle   LiDAR returns marked lethal, cleared along each beam (a person who walked
///              away leaves no ghost), inflated like the static layer;
///   social     entities (people, objects) with cost round(C·e^{−λd}) within R, and the follow
///              entity's band costs; the fast loop moves them every tick;
///   region     semantic polygons to avoid (their cells get a cost, lethal by default) or to
///              prefer (cells outside every preferred polygon get a cost);
///   custom     any number of user SemanticLayer objects.
///
/// Updates touch only what changed: each layer reports boxes of cells that changed, and only
/// those boxes of the master grid are recomputed (Nav2's "bounds").
///
/// Invariant for determinism: every layer's cost is a pure function of its current inputs
/// (never of the order they arrived in), and layers combine by max, which is commutative.

#include "lisn/core/costmap/cost_values.hpp"
#include "lisn/core/costmap/layer.hpp"
#include "lisn/core/costmap/layered_costmap.hpp"
#include "lisn/core/costmap/region_layer.hpp"
#include "lisn/core/costmap/social_layer.hpp"
