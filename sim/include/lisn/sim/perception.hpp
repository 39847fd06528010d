// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// Perception stand-ins for the slow loop's tools, computed from the renderer's ground truth
/// (its instance and depth buffers) with optional seeded noise and misses:
///   segment(names) — Grounded-SAM 2's role: the visible instances matching the names, with
///                    box, mask, confidence and world footprint;
///   point(text)    — RoboPoint's role: a few image points on (or in front of) the named
///                    visible target, with their world positions from depth.
/// Instance ids are the world's (a person keeps hers while tracked), so a social-costmap
/// entity made from a detection moves with the person without asking again.
/// docs/simulator.md ("Perception stand-ins") compares them with the real models.

#include "lisn/modulation/modulator.hpp"
#include "lisn/sim/camera.hpp"

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace lisn::sim {

class Perception;

struct PerceptionNoise {
  double miss_rate = 0.0;        ///< probability that a visible instance is not reported
  double confidence_sd = 0.0;    ///< Gaussian noise on the confidence (base 0.9)
  double box_jitter_px = 0.0;    ///< Gaussian noise on each box edge
  double point_jitter_px = 0.0;  ///< Gaussian noise on each point
  int min_pixels = 20;           ///< fewer visible pixels: not seen
};

/// A horizontal run of mask pixels on row y, columns [x0, x1].
struct MaskRun {
  int y = 0, x0 = 0, x1 = 0;
};

struct Detection {
  std::int32_t instance_id = instance::kNone;  ///< see namespace instance
  std::string query;         ///< the name asked for ("physician")
  std::string cls;           ///< its canonical class ("doctor", "forklift", "forbidden zone")
  std::string name;          ///< the instance's own name ("Doctor_1", "pallet_jack", "Forbidden Zone 4")
  bool is_person = false;
  bool is_region = false;
  double confidence = 0.9;
  int box_x0 = 0, box_y0 = 0, box_x1 = 0, box_y1 = 0;  ///< inclusive pixel box
  std::size_t pixels = 0;
  std::vector<MaskRun> mask;
  std::vector<Vec2> footprint;  ///< map frame: a person's disc (12-gon), an object's or region's polygon
  Vec2 world_position = Vec2::Zero();  ///< a person's or object's centre; a region's visible part's centroid
};

struct PointAnswer {
  std::string target;              ///< the canonical class understood, or empty
  std::int32_t instance_id = instance::kNone;
  std::string name;
  std::vector<Vec2> image_points;  ///< normalised (u, v) ∈ [0, 1]²
  std::vector<Vec2> world_points;  ///< map frame, from depth
  std::string reason;              ///< why there are no points
  [[nodiscard]] bool ok() const { return !image_points.empty(); }
};

/// The perception tools of one slow-loop request: a snapshot of the view and of the world's
/// people and objects at request time, so a worker thread may call them while the sim moves on.
class SnapshotPerceptionTools final : public PerceptionTools {
 public:
  SnapshotPerceptionTools(Perception& perception, CameraFrame frame, std::span<const PedestrianState> pedestrians,
                          std::span<const DynamicObjectState> objects)
      : perception_(perception), frame_(std::move(frame)), pedestrians_(pedestrians.begin(), pedestrians.end()),
        objects_(objects.begin(), objects.end()) {}
  std::vector<PerceivedInstance> segment(std::span<const std::string> names) override;
  PerceivedPoints point(std::string_view text) override;
  [[nodiscard]] const CameraFrame& frame() const { return frame_; }
  /// Hands the frame back (its buffers to reuse); the tools see an empty frame after.
  CameraFrame releaseFrame() { return std::exchange(frame_, CameraFrame{}); }

 private:
  Perception& perception_;
  CameraFrame frame_;
  std::vector<PedestrianState> pedestrians_;
  std::vector<DynamicObjectState> objects_;
};

/// Draws `segment`'s detections on a copy of the view: each mask tinted, its box outlined,
/// its name and confidence written above it (for people to check what the slow loop saw).
Image drawDetections(const CameraFrame& frame, std::span<const Detection> detections);

class Perception {
 public:
  explicit Perception(const Scene& scene, PerceptionNoise noise = {}, std::uint64_t seed = 0);

  /// The visible instances matching any of `names` (case-insensitive, with synonyms), in
  /// order of the names, then by instance id; a name that matches nothing known yields
  /// nothing (see canonicalClass).
  std::vector<Detection> segment(const CameraFrame& frame, const World& world, std::span<const std::string> names);
  /// Points on the visible target named in `text` ("the reception desk", "go to the forklift").
  PointAnswer point(const CameraFrame& frame, const World& world, std::string_view text);
  /// The same on a snapshot of the world's people and objects (for a worker thread).
  std::vector<Detection> segment(const CameraFrame& frame, std::span<const PedestrianState> pedestrians,
                                 std::span<const DynamicObjectState> objects, std::span<const std::string> names);
  PointAnswer point(const CameraFrame& frame, std::span<const PedestrianState> pedestrians,
                    std::span<const DynamicObjectState> objects, std::string_view text);

  /// The canonical class of a name ("physician" → "doctor", "pallet jack" → "forklift",
  /// "front desk" → "reception desk", "ward" → "patient room", "yellow line" → "forbidden
  /// zone", "people" → "person"), or the normalised name itself when it is a region label,
  /// an object or a person of `scene`; empty when unknown.
  static std::string canonicalClass(std::string_view name, const Scene& scene);
  /// The longest known name contained in free text, as canonicalClass would resolve it.
  static std::string findClassInText(std::string_view text, const Scene& scene);

 private:
  const Scene& scene_;
  PerceptionNoise noise_;
  std::uint64_t seed_;
  std::uint64_t calls_ = 0;
};

}  // namespace lisn::sim
