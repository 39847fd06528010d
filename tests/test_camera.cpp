// SPDX-License-Identifier: Apache-2.0
// The renderer and the perception stand-ins: geometry of the projection checked by hand,
// occlusion, signs, markings, segment and point, annotation, encoding.
#include "lisn/core/random.hpp"
#include "lisn/sim/camera.hpp"
#include "lisn/sim/episode.hpp"
#include "lisn/sim/perception.hpp"
#include "lisn/sim/task_loader.hpp"
#include "scenes.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <map>
#include <optional>
#include <tuple>

using Catch::Matchers::WithinAbs;
using lisn::Vec2;
using namespace lisn::sim;

namespace {

// The test box (a wall across x = 5, y ∈ [−5, 5]) with a sign on the wall's near face.
Scene signScene() {
  Scene s = testing::boxScene();
  s.signs.push_back({"EXIT", Vec2(4.97, 1.0), Vec2(4.97, -1.0), 1.0, 1.6, "#1f4e79", "#ffffff"});
  return s;
}

PedestrianSpec person(std::string name, std::string type, Vec2 at) {
  PedestrianSpec p;
  p.name = std::move(name);
  p.type = std::move(type);
  p.start = at;
  return p;
}

int countId(const CameraFrame& f, std::int32_t id) {
  return static_cast<int>(std::count(f.instance.begin(), f.instance.end(), id));
}

}  // namespace

TEST_CASE("a person at a known bearing lands in the expected columns", "[sim][camera]") {
  const Scene scene = signScene();
  const std::vector<PedestrianSpec> peds{person("Doctor_1", "doctor", Vec2(4, 0.8))};
  World world(scene, {Vec2(0, 0), 0.0}, peds, WorldConfig{}, 1);
  Renderer renderer(scene);
  CameraFrame f;
  renderer.renderCamera(world, CameraSpec{}, f);  // 90°, 640 × 480, camera 0.6 m high
  // f = 320 px. Centre column: u = 320 − 320·0.8/4 = 256. Torso (z = 1.2 m) row:
  // v = 240 − 320·(1.2 − 0.6)/4 = 192. Half width 0.25 m → 20 px; arms to 0.3 m → 24 px.
  CHECK_THAT(f.focal(), WithinAbs(320.0, 1e-9));
  CHECK(f.instance[f.index(256, 192)] == 1);
  CHECK(f.instance[f.index(256 - 18, 192)] == 1);
  CHECK(f.instance[f.index(256 + 18, 192)] == 1);
  CHECK(f.instance[f.index(256 + 40, 192)] != 1);
  CHECK(f.instance[f.index(256 - 40, 192)] != 1);
  CHECK_THAT(f.depth[f.index(256, 192)], WithinAbs(4.0, 0.03));
  // The white coat: the torso pixel is near-white (fogged slightly with distance).
  const Rgb coat = f.image.at(256 - 12, 192);
  CHECK(coat.r > 220);
  CHECK(coat.g > 220);
  // The feet stand on the floor: rows down to v = 240 + 320·0.6/4 = 288.
  CHECK(f.instance[f.index(256 - 8, 286)] == 1);
  CHECK(f.instance[f.index(256 - 8, 292)] != 1);
  // project() agrees with the hand computation.
  const auto px = f.project(Vec2(4, 0.8), 1.2);
  REQUIRE(px);
  CHECK_THAT(px->x(), WithinAbs(256.0, 1e-9));
  CHECK_THAT(px->y(), WithinAbs(192.0, 1e-9));
}

TEST_CASE("a person behind a wall is hidden; walls and signs where expected", "[sim][camera]") {
  const Scene scene = signScene();
  const std::vector<PedestrianSpec> peds{person("Nurse_1", "nurse", Vec2(7, 0))};
  World world(scene, {Vec2(0, 0), 0.0}, peds, WorldConfig{}, 1);
  Renderer renderer(scene);
  CameraFrame f;
  renderer.renderCamera(world, CameraSpec{}, f);
  CHECK(countId(f, 1) == 0);
  // The wall at x = 5 fills the middle column from v = 240 − 320·1.9/5 = 118.4 (top, 2.5 m)
  // down to v = 240 + 320·0.6/5 = 278.4 (floor).
  CHECK(f.instance[f.index(320, 125)] == instance::kWall);
  CHECK(f.instance[f.index(320, 112)] == instance::kNone);
  CHECK(f.instance[f.index(320, 290)] == instance::kFloor);
  CHECK_THAT(f.depth[f.index(320, 270)], WithinAbs(5.0, 1e-3));
  // The sign from y = 1 to −1, z 1.0–1.6 m at 4.97 m: columns 320 ∓ 320/4.97 = 255.6 … 384.4,
  // rows 240 − 320·1.0/4.97 = 175.6 … 240 − 320·0.4/4.97 = 214.2.
  const std::int32_t sign = instance::kSignBase;
  CHECK(f.instance[f.index(260, 180)] == sign);
  CHECK(f.instance[f.index(380, 210)] == sign);
  CHECK(f.instance[f.index(250, 195)] == instance::kWall);
  CHECK(f.instance[f.index(320, 170)] == instance::kWall);
  CHECK(f.instance[f.index(320, 220)] == instance::kWall);
  int white = 0, blue = 0;
  for (int v = 178; v <= 212; ++v)
    for (int u = 258; u <= 382; ++u) {
      const Rgb c = f.image.at(u, v);
      white += c.r > 200 && c.g > 200 && c.b > 200;
      blue += c.b > c.r + 40;
    }
  CHECK(white > 150);  // the letters of "EXIT"
  CHECK(blue > 1000);  // the panel
}

TEST_CASE("a long name on a narrow panel goes on two lines, on a wide one on one", "[sim][camera]") {
  // "PATIENT ROOM" 0.8 m high at 4.97 m (rows 240 − 320·1.2/4.97 = 162.7 … 240 − 320·0.4/4.97
  // = 214.2, the panel's middle, z = 1.4 m, at row 188.5): on a 1.2 m panel two lines give the
  // larger letters, and the middle row falls between them; on a 4 m panel one line does, and its
  // capitals cross the middle. Letters: white on the panel's blue.
  const auto letters = [](double half_width, int v) {
    Scene s = testing::boxScene();
    s.signs.push_back({"PATIENT ROOM", Vec2(4.97, half_width), Vec2(4.97, -half_width), 1.0, 1.8, "#1f4e79", "#ffffff"});
    World world(s, {Vec2(0, 0), 0.0}, {}, WorldConfig{}, 1);
    Renderer renderer(s);
    CameraFrame f;
    renderer.renderCamera(world, CameraSpec{}, f);
    const int u0 = static_cast<int>(320 - 320 * half_width / 4.97) + 2, u1 = static_cast<int>(320 + 320 * half_width / 4.97) - 2;
    const auto white = [&](int row) {
      int n = 0;
      for (int u = std::max(u0, 0); u <= std::min(u1, 639); ++u) n += f.image.at(u, row).r > 150;
      return n;
    };
    return white(v);
  };
  CHECK(letters(0.6, 188) == 0);
  CHECK(letters(2.0, 188) > 10);
  // The narrow panel's lines (its block of text 0.34 of full size, width-bound, centred): the
  // capitals of the first on rows ≈ 176–185, of the second on rows ≈ 190–199.
  CHECK(letters(0.6, 180) > 0);
  CHECK(letters(0.6, 194) > 0);
}

TEST_CASE("rendering is deterministic and ids are stable", "[sim][camera][determinism]") {
  const Task task = findTask("follow_doctor");
  const auto ic = randomizeInitialConditions(task, task.scenarios[0], 1, 0.267);
  World a(task.scene, ic.robot_start, ic.pedestrians, WorldConfig{}, 1), b(task.scene, ic.robot_start, ic.pedestrians, WorldConfig{}, 1);
  Renderer renderer(task.scene);
  CameraFrame fa, fb;
  renderer.renderCamera(a, CameraSpec{}, fa);
  renderer.renderCamera(b, CameraSpec{}, fb);
  CHECK(fa.image.rgb == fb.image.rgb);
  CHECK(fa.instance == fb.instance);
  CHECK(encodePng(fa.image) == encodePng(fb.image));
}

TEST_CASE("a depth-and-instance render fills the same buffers and no image", "[sim][camera]") {
  // Every task's first start (people in view in all but Public Area's): the buffers
  // perception reads are the full render's, value for value.
  int with_people = 0;
  for (const char* name : {"follow_doctor", "reception_desk", "public_area", "forklift_careful"}) {
    INFO(name);
    const Task task = findTask(name);
    const auto ic = randomizeInitialConditions(task, task.scenarios[0], 0, 0.267);
    World world(task.scene, ic.robot_start, ic.pedestrians, WorldConfig{}, 1);
    for (int k = 0; k < 50; ++k) world.step();  // people move into view
    Renderer renderer(task.scene);
    CameraFrame full, bare;
    bare.image = Image(4, 4);  // a stale image from an earlier frame must not survive,
    bare.depth.assign(640 * 480, -1.0f);  // nor stale depths and ids in buffers of the right size
    bare.instance.assign(640 * 480, 12345);
    renderer.renderCamera(world, CameraSpec{}, full);
    renderer.renderCamera(world, CameraSpec{}, bare, Renderer::Fill::kDepthAndInstance);
    CHECK(bare.depth == full.depth);
    CHECK(bare.instance == full.instance);
    CHECK(bare.image.width == 0);
    CHECK(bare.image.rgb.empty());
    CHECK(full.image.width == 640);
    with_people += std::count_if(full.instance.begin(), full.instance.end(), [](std::int32_t id) { return id > 0 && id < 1000; }) > 0;
    CHECK(countId(full, instance::kWall) > 0);
  }
  CHECK(with_people == 3);  // the comparison covered people, not only walls and floor
}

TEST_CASE("the yellow-line zones are visible from the start of Forklift Carefully", "[sim][camera]") {
  const Task task = findTask("forklift_careful");
  const auto ic = randomizeInitialConditions(task, task.scenarios[0], 0, 0.267);
  World world(task.scene, task.scenarios[0].robot_start, ic.pedestrians, WorldConfig{}, 1);
  Renderer renderer(task.scene);
  CameraFrame f;
  renderer.renderCamera(world, CameraSpec{}, f);
  int yellow = 0;
  for (std::size_t i = 0; i < f.instance.size(); ++i) {
    const Rgb c = f.image.at(static_cast<int>(i % 640), static_cast<int>(i / 640));
    yellow += c.r > 180 && c.g > 150 && c.b < 90 && f.instance[i] >= instance::kRegionBase;
  }
  CHECK(yellow > 300);
  Perception perception(task.scene);
  const std::vector<std::string> names{"yellow line markings"};
  const auto zones = perception.segment(f, world, names);
  REQUIRE_FALSE(zones.empty());
  for (const auto& z : zones) {
    CHECK(z.cls == "yellow marking");  // the query's words, as the matcher compares them
    CHECK(z.is_region);
    CHECK(z.name.rfind("Forbidden Zone", 0) == 0);
    CHECK(z.footprint.size() == 4);
  }
}

TEST_CASE("segment: the doctor when visible, not when occluded; synonyms", "[sim][camera]") {
  const Scene scene = signScene();
  const std::vector<PedestrianSpec> peds{person("Doctor_1", "doctor", Vec2(3, -1)), person("Doctor_2", "doctor", Vec2(7, 0)),
                                         person("Visitor_1", "visitor", Vec2(3, 1.5))};
  World world(scene, {Vec2(0, 0), 0.0}, peds, WorldConfig{}, 1);
  Renderer renderer(scene);
  CameraFrame f;
  renderer.renderCamera(world, CameraSpec{}, f);
  Perception perception(scene);
  const std::vector<std::string> names{"physician"};
  const auto docs = perception.segment(f, world, names);
  REQUIRE(docs.size() == 1);  // Doctor_2 stands behind the wall
  CHECK(docs[0].name == "Doctor_1");
  CHECK(docs[0].instance_id == 1);
  CHECK(docs[0].cls == "doctor");
  CHECK(docs[0].is_person);
  // Its box holds the projected centre column 320 + 320·1/3 = 426.7.
  CHECK(docs[0].box_x0 < 427);
  CHECK(docs[0].box_x1 > 427);
  CHECK((docs[0].world_position - Vec2(3, -1)).norm() < 1e-9);
  const std::vector<std::string> everyone{"people"};
  CHECK(perception.segment(f, world, everyone).size() == 2);
  const std::vector<std::string> unknown{"unicorn"};
  CHECK(perception.segment(f, world, unknown).empty());

  // Synonyms and articles, through the scene vocabulary (tests/test_names.cpp has the rest).
  const std::vector<std::string> physician{"The Physician"};
  REQUIRE(perception.segment(f, world, physician).size() == 1);
  CHECK(perception.segment(f, world, physician)[0].name == "Doctor_1");

  SECTION("drawDetections tints the mask and outlines the box on a copy") {
    const Image drawn = drawDetections(f, docs);
    CHECK(drawn.rgb != f.image.rgb);
    CHECK(f.image.rgb == Image(f.image).rgb);  // the frame itself is untouched
    const MaskRun& run = docs[0].mask[docs[0].mask.size() / 2];
    const Rgb before = f.image.at(run.x0, run.y), after = drawn.at(run.x0, run.y);
    CHECK(!(before == after));                   // tinted
    const Rgb edge = drawn.at(docs[0].box_x0, (docs[0].box_y0 + docs[0].box_y1) / 2);
    CHECK(edge.r > 150);                         // the first palette colour, red, on the box edge
    CHECK(edge.g < 120);
  }
  SECTION("a miss rate of 1 misses everything; noise is seeded") {
    Perception blind(scene, PerceptionNoise{.miss_rate = 1.0});
    CHECK(blind.segment(f, world, names).empty());
  }
}

TEST_CASE("point lands in front of the reception desk, inside Reception", "[sim][camera]") {
  const Task task = findTask("reception_desk");
  const std::vector<PedestrianSpec> nobody;
  World world(task.scene, {Vec2(-11, 0.3), lisn::kPi}, nobody, WorldConfig{}, 1);
  Renderer renderer(task.scene);
  CameraFrame f;
  renderer.renderCamera(world, CameraSpec{}, f);
  Perception perception(task.scene);
  const PointAnswer a = perception.point(f, world, "Navigate to the reception desk.");
  REQUIRE(a.ok());
  CHECK(a.target == "reception desk");
  CHECK(a.name == "reception_desk");
  const lisn::NamedRegion* reception = nullptr;
  for (const auto& r : task.scene.regions)
    if (r.label == "Reception") reception = &r;
  REQUIRE(reception);
  for (std::size_t k = 0; k < a.world_points.size(); ++k) {
    INFO("point " << k << " at " << a.world_points[k].transpose());
    CHECK(lisn::containsPoint(reception->polygon, a.world_points[k]));
    CHECK(a.image_points[k].x() >= 0.0);
    CHECK(a.image_points[k].x() <= 1.0);
    CHECK(a.image_points[k].y() > 0.5);  // on the floor, below the horizon
  }
  const PointAnswer none = perception.point(f, world, "the forklift");
  CHECK_FALSE(none.ok());
  // The hospital has no forklift: not "not in view", which would send a model looking for it.
  CHECK(none.reason == "nothing in this scene is called 'the forklift'");
  CHECK(perception.point(f, world, "somewhere nice").reason == "nothing in this scene is called 'somewhere nice'");
  const PointAnswer hidden = perception.point(f, world, "the break room");  // in the scene, behind walls
  CHECK(hidden.reason == "'break room' is not in view");
}

TEST_CASE("annotation, encoding and base64", "[sim][camera]") {
  const Scene scene = signScene();
  World world(scene, {Vec2(0, 0), 0.0}, {}, WorldConfig{}, 1);
  Renderer renderer(scene);
  CameraFrame f;
  renderer.renderCamera(world, CameraSpec{}, f);
  const std::vector<CandidateMarker> markers{{1, 2.0, 0.0}, {2, 2.0, 0.5}, {3, 2.0, 3.0}};  // the third is behind
  const Image marked = drawCandidateMarkers(f, markers);
  // Marker 1: the floor 2 m ahead projects to (320, 240 + 320·0.6/2) = (320, 336): a white disc.
  const Rgb c = marked.at(326, 336);
  CHECK(c.r > 240);
  CHECK(c.g > 240);
  CHECK(marked.at(320, 420).r > 180);  // the red line from the bottom middle
  CHECK(marked.at(320, 420).g < 80);

  const auto png = encodePng(f.image);
  const auto jpg = encodeJpeg(f.image, 80);
  CHECK(png.size() > 1000);
  CHECK(jpg[0] == 0xFF);
  CHECK(jpg[1] == 0xD8);  // the JPEG SOI marker
  const Image back = decodeImage(png);
  CHECK(back.width == 640);
  CHECK(back.height == 480);
  CHECK(back.rgb == f.image.rgb);  // PNG is lossless
  CHECK(decodeImage(jpg).width == 640);
  const std::vector<std::uint8_t> man{'M', 'a', 'n'}, ma{'M', 'a'}, m{'M'};
  CHECK(base64(man) == "TWFu");
  CHECK(base64(ma) == "TWE=");
  CHECK(base64(m) == "TQ==");

  const Image top = renderer.renderTopDown(world);
  CHECK(top.width == 420);  // 21 m at 20 px/m
  CHECK(top.height == 420);
}

TEST_CASE("VLM-Nav's rays end at the first obstacle their column shows", "[sim][camera]") {
  // The box scene's wall across x = 5 faces the robot; its forward depth is the same in every
  // column, so ray k (bearing b_k = 45° − (k − ½) · 7.5°) runs d / cos b_k − 0.45 m.
  const Scene scene = testing::boxScene();
  Renderer renderer(scene);
  auto rays = [&](double x) {
    World world(scene, {Vec2(x, 0), 0.0}, {}, WorldConfig{}, 1);
    CameraFrame f;
    renderer.renderCamera(world, CameraSpec{}, f);
    return navigableCandidates(f, lisn::VlmNavCandidates{.count = 12, .max_range = 1.7, .min_range = 0.5, .clearance = 0.45});
  };
  auto bearing = [](int k) { return lisn::kPi / 4 - (k - 0.5) * lisn::kPi / 24; };
  const auto far = rays(3.6);  // the wall 1.4 m ahead: every ray is navigable
  REQUIRE(far.size() == 12);
  for (const CandidateMarker& c : far) {
    CHECK(c.bearing_rad == Approx(bearing(c.number)));
    CHECK_THAT(c.range_m, WithinAbs(std::min(1.7, 1.4 / std::cos(bearing(c.number)) - 0.45), 0.01));
  }
  const auto near = rays(4.2);  // 0.8 m ahead: only the outer two on each side reach 0.5 m
  std::vector<int> numbers;
  for (const CandidateMarker& c : near) numbers.push_back(c.number);
  CHECK(numbers == std::vector<int>{1, 2, 11, 12});
  CHECK_THAT(near[1].range_m, WithinAbs(0.8 / std::cos(bearing(2)) - 0.45, 0.01));  // 0.512 m
}

TEST_CASE("segment's statistics are those of a count over every pixel", "[sim][camera]") {
  // segment gathers pixels only for the instances its queries name. Count every instance of
  // the frame the plain way and compare: pixels, box, mask, and a region's centre (the mean
  // of its pixels' world points, summed in raster order, so equal to the bit).
  int regions = 0, people = 0;
  for (const char* name : {"forklift_careful", "public_area", "reception_desk"}) {
    const Task task = findTask(name);
    const auto ic = randomizeInitialConditions(task, task.scenarios[0], 0, 0.267);
    World world(task.scene, task.scenarios[0].robot_start, ic.pedestrians, WorldConfig{}, 1);
    for (int k = 0; k < 100; ++k) world.step();
    const Renderer renderer(task.scene);
    CameraFrame f;
    renderer.renderCamera(world, CameraSpec{}, f, Renderer::Fill::kDepthAndInstance);
    Perception perception(task.scene);
    // "person" and "visitor" overlap: an instance is reported once, for the first query.
    const std::vector<std::string> names{"person", "yellow line markings", "public area", "reception", "visitor", "forklift"};
    const auto found = perception.segment(f, world, names);
    std::vector<std::int32_t> ids;
    for (const Detection& d : found) {
      INFO(name << ": " << d.name);
      CHECK(std::find(ids.begin(), ids.end(), d.instance_id) == ids.end());
      ids.push_back(d.instance_id);
      std::size_t pixels = 0;
      int x0 = 640, y0 = 480, x1 = -1, y1 = -1;
      Vec2 sum = Vec2::Zero();
      std::vector<MaskRun> mask;
      for (int v = 0; v < 480; ++v)
        for (int u = 0; u < 640; ++u) {
          if (f.instance[f.index(u, v)] != d.instance_id) continue;
          ++pixels;
          x0 = std::min(x0, u), y0 = std::min(y0, v), x1 = std::max(x1, u), y1 = std::max(y1, v);
          sum += f.pixelToWorld(u + 0.5, f.depth[f.index(u, v)]);
          if (!mask.empty() && mask.back().y == v && mask.back().x1 == u - 1) ++mask.back().x1;
          else mask.push_back({v, u, u});
        }
      CHECK(d.pixels == pixels);
      CHECK(d.box_x0 == x0);
      CHECK(d.box_y0 == y0);
      CHECK(d.box_x1 == x1);
      CHECK(d.box_y1 == y1);
      REQUIRE(d.mask.size() == mask.size());
      for (std::size_t i = 0; i < mask.size(); ++i) {
        CHECK(d.mask[i].y == mask[i].y);
        CHECK(d.mask[i].x0 == mask[i].x0);
        CHECK(d.mask[i].x1 == mask[i].x1);
      }
      if (d.is_region) {
        CHECK(d.world_position == Vec2(sum / static_cast<double>(pixels)));
        ++regions;
      }
      people += d.is_person;
    }
  }
  CHECK(regions >= 3);
  CHECK(people >= 3);
}

TEST_CASE("the floor raster's cell is floor(offset / 0.05 m) to the last bit, on every cell border", "[sim][camera]") {
  // The renderer finds a floor point's 5 cm raster cell by a multiplication, falling back to
  // the division near a border. Points on and a hair either side of every border must land
  // in the cell the division gives: compared with that cell's centre, which no rounding can
  // misplace.
  constexpr double kCell = 0.05;
  std::size_t borders = 0, sensitive = 0, wrong = 0;
  for (const char* name : {"follow_doctor", "forklift_careful"}) {
    const Task task = findTask(name);
    const Renderer renderer(task.scene);
    const Vec2 lo = task.scene.bounds_min, hi = task.scene.bounds_max;
    const auto lookup = [&](const Vec2& p) {
      int region = -9;
      const Rgb c = renderer.floorColor(p, &region);
      return std::tuple{c.r, c.g, c.b, region};
    };
    const auto centreOf = [&](const Vec2& p) {
      const double cx = std::floor((p.x() - lo.x()) / kCell), cy = std::floor((p.y() - lo.y()) / kCell);
      return Vec2(lo.x() + (cx + 0.5) * kCell, lo.y() + (cy + 0.5) * kCell);
    };
    for (int k = 0; lo.x() + k * kCell <= hi.x(); ++k)
      for (int j = 0; lo.y() + j * kCell <= hi.y(); j += 3) {
        const double bx = lo.x() + k * kCell, by = lo.y() + j * kCell;
        for (const double dx : {std::nextafter(bx, -1e9) - bx, 0.0, std::nextafter(bx, 1e9) - bx, 1e-12, -1e-12})
          for (const Vec2& p : {Vec2(bx + dx, by + 0.5 * kCell), Vec2(bx + 0.5 * kCell, by + dx), Vec2(bx + dx, by + dx)}) {
            ++borders;
            const Vec2 c = centreOf(p);
            wrong += lookup(p) != lookup(c);
            sensitive += lookup(c) != lookup(c - Vec2(kCell, 0)) || lookup(c) != lookup(c - Vec2(0, kCell));
          }
      }
  }
  CHECK(borders > 100000);
  CHECK(sensitive > 1000);  // points where the neighbouring cell would have looked different
  CHECK(wrong == 0);
}

TEST_CASE("every floor pixel shows the region and colour of its own floor point", "[sim][camera]") {
  // The renderer fills a row's floor in runs of pixels that share a raster cell. Per pixel,
  // the floor point of column u on row v is the row's start plus u steps (the formula the
  // renderer documents); the raster's region there must be the pixel's instance, and its
  // colour must be drawn the same wherever it appears in the row (a row has one haze), so a
  // pixel given a neighbour's cell shows up as one raster colour drawn two ways.
  std::size_t floor_pixels = 0, region_changes = 0, colour_changes = 0, wrong_region = 0, wrong_colour = 0;
  for (const char* name : {"public_area", "forklift_careful"}) {
    const Task task = findTask(name);
    const Renderer renderer(task.scene);
    lisn::Rng rng(11);
    for (int k = 0; k < 30; ++k) {
      const lisn::Pose2 pose{Vec2(rng.uniform(task.scene.bounds_min.x(), task.scene.bounds_max.x()),
                                  rng.uniform(task.scene.bounds_min.y(), task.scene.bounds_max.y())),
                             rng.uniform(-3.14, 3.14)};
      World world(task.scene, pose, {}, WorldConfig{}, 1);
      CameraFrame frame;
      const bool colour = k % 3 != 0;
      renderer.renderCamera(world, CameraSpec{}, frame, colour ? Renderer::Fill::kAll : Renderer::Fill::kDepthAndInstance);
      const double f = frame.focal(), cx = 0.5 * frame.spec.width, horizon = frame.horizonRow();
      const Vec2 pos = frame.pose.position, fwd = frame.pose.heading(), left = lisn::leftNormal(fwd);
      for (int v = 0; v < frame.spec.height; ++v) {
        const double below = v + 0.5 - horizon;
        if (!(below > 0)) continue;
        const double d = f * frame.spec.height_m / below;
        if (!(d < frame.spec.max_depth_m)) continue;
        const Vec2 row_start = pos + d * fwd + (d * (cx - 0.5) / f) * left;
        const Vec2 row_step = -(d / f) * left;
        std::optional<std::int32_t> previous_region;
        std::optional<std::tuple<int, int, int>> previous_colour;
        std::map<std::tuple<int, int, int>, std::tuple<int, int, int>> drawn_as, drawn_from;
        for (int u = 0; u < frame.spec.width; ++u) {
          const std::int32_t got = frame.instance[frame.index(u, v)];
          if (got != instance::kFloor && (got < instance::kRegionBase || got >= instance::kSignBase)) continue;  // a wall, a person
          int region = -9;
          const Rgb raw_rgb = renderer.floorColor(Vec2(row_start + static_cast<double>(u) * row_step), &region);
          const std::int32_t expected = region >= 0 ? instance::kRegionBase + region : instance::kFloor;
          ++floor_pixels;
          wrong_region += got != expected;
          region_changes += previous_region && expected != *previous_region;
          previous_region = expected;
          if (!colour) continue;
          const Rgb shown_rgb = frame.image.at(u, v);
          const std::tuple<int, int, int> raw{raw_rgb.r, raw_rgb.g, raw_rgb.b}, shown{shown_rgb.r, shown_rgb.g, shown_rgb.b};
          wrong_colour += drawn_as.try_emplace(raw, shown).first->second != shown;
          wrong_colour += drawn_from.try_emplace(shown, raw).first->second != raw;
          colour_changes += previous_colour && raw != *previous_colour;
          previous_colour = raw;
        }
      }
    }
  }
  CHECK(floor_pixels > 3000000);
  CHECK(region_changes > 5000);  // where the region changes along a row: the runs' ends
  CHECK(colour_changes > 5000);  // tile lines and markings: more ends
  CHECK(wrong_region == 0);
  CHECK(wrong_colour == 0);
}
