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
#include "lisn/sim/scene_vocabulary.hpp"

#include <cstdint>
#include <memory>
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

  /// The visible instances that any of `names` denotes (the scene vocabulary's match(): name,
  /// type, label, appearance, with the lexicon's synonyms; lisn/modulation/names.hpp), in order
  /// of the names, then by instance id; an instance two names denote is reported once, for the
  /// first specific one ("patient" before "person"). A name that denotes nothing in the scene
  /// yields nothing.
  std::vector<Detection> segment(const CameraFrame& frame, const World& world, std::span<const std::string> names);
  /// Points on the visible target named in `text` ("the reception desk", "go to the forklift").
  PointAnswer point(const CameraFrame& frame, const World& world, std::string_view text);
  /// The same on a snapshot of the world's people and objects (for a worker thread).
  std::vector<Detection> segment(const CameraFrame& frame, std::span<const PedestrianState> pedestrians,
                                 std::span<const DynamicObjectState> objects, std::span<const std::string> names);
  PointAnswer point(const CameraFrame& frame, std::span<const PedestrianState> pedestrians,
                    std::span<const DynamicObjectState> objects, std::string_view text);

  /// What the scene calls its things (lisn/sim/scene_vocabulary.hpp), with the people
  /// knowPeople() added that no pedestrian set of the scene names.
  [[nodiscard]] const SceneVocabulary& vocabulary() const { return *vocabulary_; }
  [[nodiscard]] std::shared_ptr<const SceneVocabulary> sharedVocabulary() const { return vocabulary_; }
  /// Adds to the vocabulary the people among `pedestrians` it does not name yet. Call it
  /// before the perception is used from another thread (segment() itself only adds the
  /// people it is given for its own call, and changes nothing).
  void knowPeople(std::span<const PedestrianState> pedestrians);

 private:
  const Scene& scene_;
  std::shared_ptr<const SceneVocabulary> vocabulary_;
  PerceptionNoise noise_;
  std::uint64_t seed_;
  std::uint64_t calls_ = 0;
};

}  // namespace lisn::sim
