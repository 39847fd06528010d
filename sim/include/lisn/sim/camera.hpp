// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// What the robot sees: an egocentric pinhole camera rendered from the 2D scene (walls and
/// objects extruded to their heights, the floor with region colours and yellow markings, wall
/// signs with real text, people as upright figures dressed for their role), with a depth and
/// an instance id per pixel; annotation helpers; and a top-down view for people and plots.
/// docs/simulator.md ("The renderer") says how it is drawn and what it leaves out.

#include "lisn/core/costmap.hpp"
#include "lisn/modulation/baselines.hpp"
#include "lisn/modulation/modulator.hpp"
#include "lisn/sim/image.hpp"
#include "lisn/sim/world.hpp"

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace lisn::sim {

/// A pinhole camera on the robot, looking along its heading.
struct CameraSpec {
  double fov_rad = kPi / 2;  ///< horizontal field of view (90°)
  int width = 640;
  int height = 480;
  double height_m = 0.6;     ///< above the floor
  double pitch_rad = 0.0;    ///< positive looks down
  double max_depth_m = 40.0;
};

/// Instance ids in CameraFrame::instance: who or what each pixel shows.
namespace instance {
inline constexpr std::int32_t kNone = -1;       ///< ceiling, nothing
inline constexpr std::int32_t kWall = -2;
inline constexpr std::int32_t kFloor = -3;      ///< floor outside every region
// People: their PedestrianState::id (1 …); dynamic objects: their id (1001 …).
inline constexpr std::int32_t kObjectBase = 2001;  ///< static object i: 2001 + i
inline constexpr std::int32_t kRegionBase = 3001;  ///< region i's floor: 3001 + i
inline constexpr std::int32_t kSignBase = 4001;    ///< sign i: 4001 + i
}  // namespace instance

/// One rendered view.
struct CameraFrame {
  double time_s = 0.0;
  Pose2 pose{};                        ///< the robot's pose (the camera sits at its centre)
  CameraSpec spec{};
  Image image;
  std::vector<float> depth;            ///< forward distance per pixel, m; +inf where nothing
  std::vector<std::int32_t> instance;  ///< per pixel, see namespace instance

  [[nodiscard]] double focal() const { return 0.5 * spec.width / std::tan(0.5 * spec.fov_rad); }
  [[nodiscard]] double horizonRow() const { return 0.5 * spec.height - focal() * std::tan(spec.pitch_rad); }
  [[nodiscard]] std::size_t index(int u, int v) const {
    return static_cast<std::size_t>(v) * static_cast<std::size_t>(spec.width) + static_cast<std::size_t>(u);
  }
  /// Where a map point at height z appears: pixel (u, v) and forward depth; nothing when
  /// behind the camera.
  [[nodiscard]] std::optional<Vec2> project(const Vec2& world, double z, double* depth_out = nullptr) const;
  /// The floor point (map frame) that pixel (u, v) would see at `forward_depth`.
  [[nodiscard]] Vec2 pixelToWorld(double u, double forward_depth) const;
};

/// A numbered candidate action (VLM-Nav), as the modulation room defines it.
using CandidateMarker = ::lisn::CandidateAction;

/// VLM-Nav's candidate rays over the navigable floor of a view (Goetting et al.):
/// `rays.count` bearings evenly over the view's field of view (vlmNavBearing), numbered 1…
/// from left to right; each ray runs to the nearest wall, object or person its image column
/// shows, less `rays.clearance`, capped at `rays.max_range`. Rays shorter than
/// `rays.min_range` are not navigable and left out.
std::vector<CandidateMarker> navigableCandidates(const CameraFrame& frame, VlmNavCandidates rays);

/// Options of the top-down view.
struct TopDownOptions {
  double pixels_per_m = 20.0;
  bool labels = true;                          ///< region and people names
  std::span<const Vec2> path{};                ///< a planned path to draw
  const LayeredCostmap* costmap = nullptr;     ///< optional heat overlay
  std::optional<double> camera_fov_rad{};      ///< draw the robot's field of view
  std::optional<int> highlight_id{};           ///< ring a person (the follow subject)
};

/// Renders one scene. Built once per episode (it rasterises the floor and the signs);
/// read-only afterwards.
class Renderer {
 public:
  explicit Renderer(const Scene& scene);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// The scene it draws (by reference: the Scene must outlive the Renderer).
  [[nodiscard]] const Scene& scene() const;
  /// What a render fills: everything, or only the depth and instance buffers (perception
  /// reads nothing else; out.image is then left empty, 0 × 0).
  enum class Fill { kAll, kDepthAndInstance };
  /// Renders the robot's view in `world` into `out` (reusing its storage). Const and free of
  /// hidden state: one Renderer may serve many episodes and threads at once. The depth and
  /// instance buffers are the same whatever `fill` says.
  void renderCamera(const World& world, const CameraSpec& spec, CameraFrame& out, Fill fill = Fill::kAll) const;
  /// The map from above, the robot, people with names, optional path and costmap.
  [[nodiscard]] Image renderTopDown(const World& world, const TopDownOptions& options = {}) const;
  /// The floor colour and region (−1: none) at a map point, as the camera sees it.
  [[nodiscard]] Rgb floorColor(const Vec2& p, int* region = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Draws VLM-Nav's candidate actions on a copy of the view: a red line from the robot's
/// ground point (the bottom middle of the image) to the floor point of each candidate, ending
/// in a white circle with its number. Candidates whose floor point is out of view are skipped.
Image drawCandidateMarkers(const CameraFrame& frame, std::span<const CandidateMarker> markers);

}  // namespace lisn::sim
