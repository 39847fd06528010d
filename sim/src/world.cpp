// SPDX-License-Identifier: Apache-2.0
// The Box2D world of one episode.
//
// Determinism: Box2D 2.4 is deterministic for the same sequence of calls on the same build.
// We create a fresh b2World per episode, create bodies in a fixed order (walls, objects,
// dynamic objects, robot, pedestrians), step with a fixed dt and fixed iteration counts, and
// compute every force in index order. Contact events are recorded from BeginContact in the
// order Box2D reports them, which is itself deterministic.
//
// Box2D works in float. Poses read back from it are converted to double once per step.
#include "lisn/sim/world.hpp"
#include "lisn/core/error.hpp"

#include <box2d/box2d.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "lisn/core/random.hpp"
#include "ray_index.hpp"

namespace lisn::sim {
namespace {

// Fixture user data: what a fixture belongs to.
enum class Tag : std::uintptr_t { kStatic = 1, kDynamicObject = 2, kRobot = 3, kPedestrian = 4 };
constexpr std::uintptr_t encode(Tag tag, std::size_t index) {
  return (static_cast<std::uintptr_t>(tag) << 24) | static_cast<std::uintptr_t>(index);
}
constexpr Tag tagOf(std::uintptr_t v) { return static_cast<Tag>(v >> 24); }
constexpr std::size_t indexOf(std::uintptr_t v) { return static_cast<std::size_t>(v & 0xFFFFFF); }

b2Vec2 toB2(const Vec2& v) { return {static_cast<float>(v.x()), static_cast<float>(v.y())}; }
Vec2 fromB2(const b2Vec2& v) { return {static_cast<double>(v.x), static_cast<double>(v.y)}; }

constexpr int kVelocityIterations = 8;
constexpr int kPositionIterations = 3;
constexpr double kRobotDensity = 17.0 / (kPi * 0.267 * 0.267);  // a 17 kg Jackal
constexpr double kPedestrianDensity = 70.0 / (kPi * 0.3 * 0.3);  // a 70 kg adult

Vec2 closestPointOnSegment(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  if (len2 <= 0.0) return a;
  const double s = std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
  return a + s * ab;
}

}  // namespace

struct World::Impl : public b2ContactListener {
  const Scene& scene;
  WorldConfig config;
  Rng rng;
  b2World world{b2Vec2(0.0f, 0.0f)};
  double time_s = 0.0;

  b2Body* robot_body = nullptr;
  double cmd_linear = 0.0, cmd_angular = 0.0;  // requested
  double linear = 0.0, angular = 0.0;          // achieved under the acceleration limits

  std::vector<PedestrianSpec> pedestrian_specs;
  std::vector<PedestrianState> pedestrians;
  std::vector<b2Body*> pedestrian_bodies;
  std::vector<DynamicObjectState> objects;
  std::vector<b2Body*> object_bodies;

  // Static segments (walls and object outlines) for the pedestrians' obstacle force.
  std::vector<std::pair<Vec2, Vec2>> segments;
  // Each segment's box grown by pedestrian_obstacle_range_m (and 1e-9 m for rounding): a
  // pedestrian outside it is farther than the range, so the segment can be skipped.
  std::vector<std::pair<Vec2, Vec2>> segment_reach;
  std::vector<std::string> static_names;  // by static index: wall or object name

  // Ray casts (LiDAR, castRay, lineOfSight): the static fixtures indexed once, the moving
  // ones (dynamic objects, pedestrians; never the robot) tested against their boxes.
  mutable detail::RayIndex static_rays;
  struct Moving {
    b2Fixture* fixture;
    b2AABB box;
    DirectionSpan span;
  };
  mutable std::vector<Moving> moving;
  // For a scan, the moving fixtures filed by the directions they cover from its origin (those
  // whose box holds the origin in every direction), as the fan files the static edges.
  mutable AngleBins<std::uint32_t> moving_bins;
  mutable std::vector<std::uint32_t> moving_everywhere;

  std::vector<CollisionEvent> collisions;
  std::vector<std::pair<std::uintptr_t, int>> touching;  // other fixture tag → contact count

  // The neighbour grid of a finite social range (reused: no allocation in steady state).
  Vec2 grid_origin = Vec2::Zero();
  int grid_nx = 1, grid_ny = 1;
  std::vector<std::uint32_t> grid_start, grid_fill, grid_items, grid_cell_of, near_index;
  std::vector<Vec2> grid_positions;  // agents' positions in grid_items' order, for a contiguous scan
  std::vector<SfmAgent> near_agents;

  // Scratch for the pedestrian step (reused: no allocation in steady state).
  std::vector<SfmAgent> agents;
  std::vector<Vec2> obstacle_points;

  Impl(const Scene& s, const WorldConfig& c, std::uint64_t seed) : scene(s), config(c), rng(seed) {}

  void BeginContact(b2Contact* contact) override { onContact(contact, +1); }
  void EndContact(b2Contact* contact) override { onContact(contact, -1); }

  void onContact(b2Contact* contact, int delta) {
    const std::uintptr_t a = contact->GetFixtureA()->GetUserData().pointer;
    const std::uintptr_t b = contact->GetFixtureB()->GetUserData().pointer;
    std::uintptr_t other;
    if (tagOf(a) == Tag::kRobot) other = b;
    else if (tagOf(b) == Tag::kRobot) other = a;
    else return;  // pedestrian–pedestrian, pedestrian–wall: not the robot's business
    // Contacts are per fixture pair; one "other" (a wall group, a person) may touch through
    // several fixtures at once. A rising edge is the first of them.
    auto it = std::find_if(touching.begin(), touching.end(), [&](const auto& t) { return t.first == other; });
    if (it == touching.end()) it = touching.insert(touching.end(), {other, 0});
    const int before = it->second;
    it->second += delta;
    if (before == 0 && it->second > 0) recordCollision(other);
    if (it->second <= 0) touching.erase(it);
  }

  void recordCollision(std::uintptr_t other) {
    CollisionEvent e;
    e.t = time_s;
    const std::size_t i = indexOf(other);
    switch (tagOf(other)) {
      case Tag::kPedestrian:
        e.kind = CollisionEvent::Kind::kPerson;
        e.other_id = pedestrians[i].id;
        e.other_name = pedestrian_specs[i].name;
        break;
      case Tag::kDynamicObject:
        e.kind = CollisionEvent::Kind::kObstacle;
        e.other_id = objects[i].id;
        e.other_name = objects[i].spec->name;
        break;
      default:
        e.kind = CollisionEvent::Kind::kObstacle;
        e.other_id = -1;
        e.other_name = static_names[i];
        break;
    }
    collisions.push_back(std::move(e));
  }

  void build(const Pose2& robot_start) {
    world.SetContactListener(this);
    world.SetAllowSleeping(false);
    // Walls: one static body, a two-sided edge per wall; objects: their outline edges.
    b2BodyDef static_def;
    b2Body* static_body = world.CreateBody(&static_def);
    auto addEdge = [&](const Vec2& a, const Vec2& b, std::size_t static_index) {
      if ((b - a).norm() < 1e-6) return;
      b2EdgeShape edge;
      edge.SetTwoSided(toB2(a), toB2(b));
      b2FixtureDef fd;
      fd.shape = &edge;
      fd.friction = 0.0f;
      fd.userData.pointer = encode(Tag::kStatic, static_index);
      static_body->CreateFixture(&fd);
      segments.emplace_back(a, b);
    };
    for (const Wall& w : scene.walls) {
      static_names.push_back("wall");
      addEdge(w.a, w.b, static_names.size() - 1);
    }
    for (const SceneObject& o : scene.objects) {
      static_names.push_back(o.name);
      for (std::size_t k = 0; k < o.polygon.size(); ++k)
        addEdge(o.polygon[k], o.polygon[(k + 1) % o.polygon.size()], static_names.size() - 1);
    }
    // Dynamic objects: kinematic bodies with a convex polygon.
    for (std::size_t i = 0; i < scene.dynamic_objects.size(); ++i) {
      const DynamicObjectSpec& spec = scene.dynamic_objects[i];
      b2BodyDef bd;
      bd.type = b2_kinematicBody;
      bd.position = toB2(spec.start.position);
      bd.angle = static_cast<float>(spec.start.yaw);
      b2Body* body = world.CreateBody(&bd);
      std::vector<b2Vec2> vertices;
      for (const Vec2& v : spec.footprint) vertices.push_back(toB2(v));
      b2PolygonShape shape;
      shape.Set(vertices.data(), static_cast<int32>(vertices.size()));
      b2FixtureDef fd;
      fd.shape = &shape;
      fd.userData.pointer = encode(Tag::kDynamicObject, i);
      body->CreateFixture(&fd);
      object_bodies.push_back(body);
      objects.push_back({static_cast<int>(1001 + i), &spec, spec.start, 0, false});
    }
    // The robot.
    {
      b2BodyDef bd;
      bd.type = b2_dynamicBody;
      bd.position = toB2(robot_start.position);
      bd.angle = static_cast<float>(robot_start.yaw);
      bd.bullet = true;  // continuous collision: it can be fast
      robot_body = world.CreateBody(&bd);
      b2CircleShape circle;
      circle.m_radius = static_cast<float>(config.robot.radius);
      b2FixtureDef fd;
      fd.shape = &circle;
      fd.density = static_cast<float>(kRobotDensity);
      fd.friction = 0.0f;
      fd.userData.pointer = encode(Tag::kRobot, 0);
      robot_body->CreateFixture(&fd);
    }
    // Pedestrians.
    for (std::size_t i = 0; i < pedestrian_specs.size(); ++i) {
      const PedestrianSpec& spec = pedestrian_specs[i];
      b2BodyDef bd;
      bd.type = b2_dynamicBody;
      bd.position = toB2(spec.start);
      bd.fixedRotation = true;
      b2Body* body = world.CreateBody(&bd);
      b2CircleShape circle;
      circle.m_radius = static_cast<float>(spec.radius);
      b2FixtureDef fd;
      fd.shape = &circle;
      fd.density = static_cast<float>(kPedestrianDensity);
      fd.friction = 0.0f;
      fd.userData.pointer = encode(Tag::kPedestrian, i);
      body->CreateFixture(&fd);
      pedestrian_bodies.push_back(body);
      PedestrianState st;
      st.id = static_cast<int>(i + 1);
      st.position = spec.start;
      st.yaw = spec.route.empty() ? 0.0 : angleOf(spec.route.front().position - spec.start);
      pedestrians.push_back(st);
    }
    for (std::size_t i = 0; i < pedestrians.size(); ++i) pedestrians[i].spec = &pedestrian_specs[i];
    agents.reserve(pedestrians.size() + 1);
    std::vector<b2Fixture*> statics;
    for (b2Fixture* f = static_body->GetFixtureList(); f; f = f->GetNext()) statics.push_back(f);
    static_rays.build(std::move(statics));
    const Vec2 reach = Vec2::Constant(config.pedestrian_obstacle_range_m + 1e-9);
    for (const auto& [a, b] : segments) segment_reach.emplace_back(a.cwiseMin(b) - reach, a.cwiseMax(b) + reach);
    for (b2Body* b : object_bodies) moving.push_back({b->GetFixtureList(), b2AABB{}, {}});
    for (b2Body* b : pedestrian_bodies) moving.push_back({b->GetFixtureList(), b2AABB{}, {}});
  }

  // The next waypoint index after `current` under `mode` (the state's flags updated).
  std::size_t nextWaypoint(const std::vector<Waypoint>& route, RouteMode mode, std::size_t current, bool& backwards,
                           bool& finished) {
    const std::size_t n = route.size();
    if (n <= 1) {
      finished = mode == RouteMode::kOnce;
      return current;
    }
    switch (mode) {
      case RouteMode::kLoop: return (current + 1) % n;
      case RouteMode::kOnce:
        if (current + 1 >= n) {
          finished = true;
          return current;
        }
        return current + 1;
      case RouteMode::kPingPong:
        if (!backwards && current + 1 >= n) backwards = true;
        else if (backwards && current == 0) backwards = false;
        return backwards ? current - 1 : current + 1;
      case RouteMode::kRandom: {
        const std::size_t pick = static_cast<std::size_t>(rng.below(n - 1));
        return pick >= current ? pick + 1 : pick;
      }
    }
    return current;
  }

  void stepPedestrians(double dt) {
    // Agents: every pedestrian, then the robot (as a person for those who see it so).
    agents.clear();
    for (const PedestrianState& p : pedestrians) {
      SfmAgent a;
      a.id = p.id;
      a.position = p.position;
      a.velocity = p.velocity;
      a.yaw = p.yaw;
      a.radius = p.spec->radius;
      a.group_id = p.spec->group;
      agents.push_back(a);
    }
    const RobotState robot_state = robotState();
    SfmAgent robot_agent;
    robot_agent.id = 0;
    robot_agent.position = robot_state.pose.position;
    robot_agent.velocity = robot_state.linear_velocity * robot_state.pose.heading();
    robot_agent.radius = config.robot.radius;
    const double range = config.pedestrian_obstacle_range_m;
    for (std::size_t i = 0; i < pedestrians.size(); ++i) {
      PedestrianState& p = pedestrians[i];
      const PedestrianSpec& spec = *p.spec;
      SfmAgent self = agents[i];
      self.desired_velocity = spec.speed;
      const bool waiting = p.waiting_s > 0.0;
      if (!spec.route.empty() && !p.finished && !waiting) {
        self.has_goal = true;
        self.goal = spec.route[p.waypoint].position;
        self.goal_radius = 0.0;  // the route's radius decides arrival, below
      }
      obstacle_points.clear();
      for (std::size_t k = 0; k < segments.size(); ++k) {
        const auto& [lo, hi] = segment_reach[k];
        if (p.position.x() < lo.x() || p.position.y() < lo.y() || p.position.x() > hi.x() || p.position.y() > hi.y()) continue;
        const auto& [a, b] = segments[k];
        const Vec2 q = closestPointOnSegment(p.position, a, b);
        if ((q - p.position).squaredNorm() < range * range) obstacle_points.push_back(q);
      }
      for (const DynamicObjectState& o : objects)
        for (std::size_t k = 0; k < o.spec->footprint.size(); ++k) {
          const Vec2 a = o.pose.toWorld(o.spec->footprint[k]);
          const Vec2 b = o.pose.toWorld(o.spec->footprint[(k + 1) % o.spec->footprint.size()]);
          const Vec2 q = closestPointOnSegment(p.position, a, b);
          if ((q - p.position).squaredNorm() < range * range) obstacle_points.push_back(q);
        }
      {  // The robot's body is an obstacle to everyone; those who see it as a person add its social force.
        const Vec2 d = p.position - robot_agent.position;
        const double n = d.norm();
        if (n - robot_agent.radius < range)
          obstacle_points.push_back(robot_agent.position + (n > 1e-9 ? Vec2(d / n) : Vec2(1, 0)) * robot_agent.radius);
      }
      SfmForces f = computeForces(self, neighbours(i), obstacle_points, config.pedestrian_sfm);
      if (spec.robot_as_person && (robot_agent.position - self.position).norm() <= config.pedestrian_social_range_m)
        f.total += socialForce(self, robot_agent, config.pedestrian_sfm);
      SfmAgent moved = self;
      stepAgent(moved, f.total, dt);  // velocity update (position comes from Box2D)
      p.velocity = moved.velocity;
      p.yaw = moved.yaw;
      pedestrian_bodies[i]->SetLinearVelocity(toB2(p.velocity));
    }
  }

  // The agents that act on pedestrian i: all of them, or with a finite social range, those
  // within it and i's group, in index order (so a range beyond every distance sums exactly
  // what all pairs sum). The grid is rebuilt when i == 0.
  std::span<const SfmAgent> neighbours(std::size_t i) {
    const double range = config.pedestrian_social_range_m;
    if (!std::isfinite(range)) return agents;
    const std::size_t n = pedestrians.size();
    if (i == 0) {
      Vec2 lo = agents[0].position, hi = lo;
      for (std::size_t k = 0; k < n; ++k) lo = lo.cwiseMin(agents[k].position), hi = hi.cwiseMax(agents[k].position);
      grid_origin = lo;
      grid_nx = static_cast<int>((hi.x() - lo.x()) / range) + 1;
      grid_ny = static_cast<int>((hi.y() - lo.y()) / range) + 1;
      grid_start.assign(static_cast<std::size_t>(grid_nx) * static_cast<std::size_t>(grid_ny) + 1, 0);
      grid_cell_of.resize(n);
      for (std::size_t k = 0; k < n; ++k) {
        const int cx = std::min(grid_nx - 1, static_cast<int>((agents[k].position.x() - lo.x()) / range));
        const int cy = std::min(grid_ny - 1, static_cast<int>((agents[k].position.y() - lo.y()) / range));
        grid_cell_of[k] = static_cast<std::uint32_t>(cy * grid_nx + cx);
        ++grid_start[grid_cell_of[k] + 1];
      }
      for (std::size_t c = 1; c < grid_start.size(); ++c) grid_start[c] += grid_start[c - 1];
      grid_items.resize(n);
      grid_fill.assign(grid_start.begin(), grid_start.end() - 1);
      for (std::size_t k = 0; k < n; ++k) grid_items[grid_fill[grid_cell_of[k]]++] = static_cast<std::uint32_t>(k);
      grid_positions.resize(n);
      for (std::size_t k = 0; k < n; ++k) grid_positions[k] = agents[grid_items[k]].position;
    }
    near_index.clear();
    const SfmAgent& self = agents[i];
    const int cx = static_cast<int>(grid_cell_of[i] % static_cast<std::uint32_t>(grid_nx));
    const int cy = static_cast<int>(grid_cell_of[i] / static_cast<std::uint32_t>(grid_nx));
    const int x0 = std::max(0, cx - 1), x1 = std::min(grid_nx - 1, cx + 1);
    for (int y = std::max(0, cy - 1); y <= std::min(grid_ny - 1, cy + 1); ++y) {
      // A row's three cells are adjacent in grid_items.
      const std::uint32_t begin = grid_start[static_cast<std::size_t>(y * grid_nx + x0)];
      const std::uint32_t end = grid_start[static_cast<std::size_t>(y * grid_nx + x1) + 1];
      for (std::uint32_t k = begin; k < end; ++k)
        if ((grid_positions[k] - self.position).squaredNorm() <= range * range) near_index.push_back(grid_items[k]);
    }
    if (self.group_id >= 0)  // the whole group, near or not
      for (std::size_t j = 0; j < n; ++j)
        if (agents[j].group_id == self.group_id && (agents[j].position - self.position).squaredNorm() > range * range)
          near_index.push_back(static_cast<std::uint32_t>(j));
    std::sort(near_index.begin(), near_index.end());
    near_agents.clear();
    for (const std::uint32_t j : near_index) near_agents.push_back(agents[j]);
    return near_agents;
  }

  void afterPedestrianStep(double dt) {
    for (std::size_t i = 0; i < pedestrians.size(); ++i) {
      PedestrianState& p = pedestrians[i];
      const PedestrianSpec& spec = *p.spec;
      p.position = fromB2(pedestrian_bodies[i]->GetPosition());
      if (p.waiting_s > 0.0) {
        p.waiting_s = std::max(0.0, p.waiting_s - dt);
        continue;
      }
      if (spec.route.empty() || p.finished) continue;
      const Waypoint& w = spec.route[p.waypoint];
      if ((w.position - p.position).norm() <= w.radius) {
        p.waiting_s = w.wait_s;
        bool backwards = p.waypoint_backwards;
        p.waypoint = nextWaypoint(spec.route, spec.mode, p.waypoint, backwards, p.finished);
        p.waypoint_backwards = backwards;
      }
    }
  }

  void stepObjects(double dt) {
    for (std::size_t i = 0; i < objects.size(); ++i) {
      DynamicObjectState& o = objects[i];
      const DynamicObjectSpec& spec = *o.spec;
      b2Body* body = object_bodies[i];
      if (spec.speed <= 0.0 || spec.route.empty()) {
        body->SetLinearVelocity(b2Vec2(0.0f, 0.0f));
        continue;
      }
      const Waypoint& w = spec.route[o.waypoint];
      const Vec2 to = w.position - o.pose.position;
      if (to.norm() <= w.radius) {
        bool finished = false;
        o.waypoint = nextWaypoint(spec.route, spec.mode, o.waypoint, o.backwards, finished);
        if (finished) {
          body->SetLinearVelocity(b2Vec2(0.0f, 0.0f));
          continue;
        }
      }
      const Vec2 dir = normalizedOr(spec.route[o.waypoint].position - o.pose.position, Vec2::Zero());
      body->SetLinearVelocity(toB2(dir * std::min(spec.speed, to.norm() / dt)));
      if (dir.squaredNorm() > 0.0) body->SetTransform(body->GetPosition(), static_cast<float>(angleOf(dir)));
    }
  }

  RobotState robotState() const {
    RobotState s;
    s.pose.position = fromB2(robot_body->GetPosition());
    s.pose.yaw = wrapAngle(static_cast<double>(robot_body->GetAngle()));
    // Odometry: the achieved forward speed along the heading, and the yaw rate.
    s.linear_velocity = fromB2(robot_body->GetLinearVelocity()).dot(s.pose.heading());
    s.angular_velocity = static_cast<double>(robot_body->GetAngularVelocity());
    return s;
  }

  void step() {
    const double dt = config.physics_dt_s;
    const RobotSpec& r = config.robot;
    linear = std::clamp(cmd_linear, linear - r.max_linear_acc * dt, linear + r.max_linear_acc * dt);
    angular = std::clamp(cmd_angular, angular - r.max_angular_acc * dt, angular + r.max_angular_acc * dt);
    const double yaw = static_cast<double>(robot_body->GetAngle());
    robot_body->SetLinearVelocity(toB2(linear * unitFromAngle(yaw)));
    robot_body->SetAngularVelocity(static_cast<float>(angular));
    stepPedestrians(dt);
    stepObjects(dt);
    world.Step(static_cast<float>(dt), kVelocityIterations, kPositionIterations);
    time_s += dt;
    afterPedestrianStep(dt);
    for (std::size_t i = 0; i < objects.size(); ++i) {
      objects[i].pose.position = fromB2(object_bodies[i]->GetPosition());
      objects[i].pose.yaw = wrapAngle(static_cast<double>(object_bodies[i]->GetAngle()));
    }
  }

  // The moving fixtures' boxes as they are now, and the directions in which each can be hit
  // from `origin` (once per scan, not per beam).
  void refreshMovingBoxes(const b2Vec2& origin) const {
    for (auto& [f, box, span] : moving) {
      box = detail::RayIndex::box(f);
      span = detail::RayIndex::spanOf(box, origin);
    }
  }
  void binMoving() const {
    moving_bins.clear();
    moving_everywhere.clear();
    for (std::uint32_t i = 0; i < moving.size(); ++i) {
      if (moving[i].span.all) moving_everywhere.push_back(i);
      else moving_bins.add(i, moving[i].span);
    }
    moving_bins.build();
  }

  // b2World::RayCast's closest hit, bit for bit (ray_index.hpp says why): the least fraction
  // over the static fixtures and the moving ones the ray may touch; 1 when nothing is hit.
  // The moving fixtures' spans must be from p1. (A scan does the same in two halves, with the
  // static edges binned for its origin: World::scan.)
  float closestFraction(const b2Vec2& p1, const b2Vec2& p2, bool include_people) const {
    return closestMoving(p1, p2, directionOf(p1, p2), include_people, false, static_rays.closestStatic(p1, p2));
  }
  static double directionOf(const b2Vec2& p1, const b2Vec2& p2) {
    return pseudoAngle(Vec2(static_cast<double>(p2.x) - static_cast<double>(p1.x), static_cast<double>(p2.y) - static_cast<double>(p1.y)));
  }
  // The least of `best` and the moving fixtures' fractions (the order they are tried in does
  // not matter). `binned`: binMoving's bins are for p1 (right after refreshMovingBoxes(p1)).
  float closestMoving(const b2Vec2& p1, const b2Vec2& p2, double direction, bool include_people, bool binned, float best) const {
    auto test = [&](const Moving& m) {
      if (!m.span.covers(direction)) return;
      if (!include_people && tagOf(m.fixture->GetUserData().pointer) == Tag::kPedestrian) return;
      if (!detail::RayIndex::mayHit(m.box, p1, p2)) return;
      b2RayCastInput in;
      in.p1 = p1;
      in.p2 = p2;
      in.maxFraction = 1.0f;
      b2RayCastOutput out;
      if (m.fixture->RayCast(&out, in, 0) && out.fraction < best) best = out.fraction;
    };
    if (binned) {
      for (const std::uint32_t i : moving_everywhere) test(moving[i]);
      for (const std::uint32_t i : moving_bins.row(AngleBins<std::uint32_t>::of(direction))) test(moving[i]);
    } else {
      for (const Moving& m : moving) test(m);
    }
    return best;
  }

  // The static half of the last scan, per beam: a scan from the same pose (a robot standing
  // still) has the same beams and the same static hits, so only the moving fixtures are cast.
  struct StaticScan {
    bool valid = false;
    Vec2 origin = Vec2::Zero();
    double first = 0.0, step = 0.0, range = 0.0;
    int beams = 0;
    bool fan = false;  // its static hits came through static_rays' fan (prepared for its origin)
    std::vector<Vec2> units;
    std::vector<double> directions;
    std::vector<float> fractions;
    [[nodiscard]] bool sameAs(const Vec2& o, double f, double s, double r, int n) const {
      return valid && o.x() == origin.x() && o.y() == origin.y() && f == first && s == step && r == range && n == beams;
    }
  };
  StaticScan static_scan;

  double castRay(const Vec2& from, double angle, double max_range, bool include_people) const {
    refreshMovingBoxes(toB2(from));  // closestFraction needs the spans from `from`
    const Vec2 to = from + max_range * unitFromAngle(angle);
    return static_cast<double>(closestFraction(toB2(from), toB2(to), include_people)) * max_range;
  }
};

World::World(const Scene& scene, const Pose2& robot_start, std::span<const PedestrianSpec> pedestrians,
             const WorldConfig& config, std::uint64_t seed)
    : impl_(std::make_unique<Impl>(scene, config, seed)) {
  if (!(config.physics_dt_s > 0.0)) throw Error("physics_dt_s must be > 0");
  if (config.lidar.beams < 1) throw Error("the LiDAR needs at least one beam");
  impl_->pedestrian_specs.assign(pedestrians.begin(), pedestrians.end());
  impl_->build(robot_start);
}

World::~World() = default;

void World::setCommand(double linear, double angular) {
  const RobotSpec& r = impl_->config.robot;
  impl_->cmd_linear = std::isfinite(linear) ? std::clamp(linear, -r.max_linear, r.max_linear) : 0.0;
  impl_->cmd_angular = std::isfinite(angular) ? std::clamp(angular, -r.max_angular, r.max_angular) : 0.0;
}

void World::step() { impl_->step(); }
double World::time() const { return impl_->time_s; }
RobotState World::robot() const { return impl_->robotState(); }
std::span<const PedestrianState> World::pedestrians() const { return impl_->pedestrians; }
std::span<const DynamicObjectState> World::dynamicObjects() const { return impl_->objects; }
std::span<const CollisionEvent> World::collisions() const { return impl_->collisions; }
int World::activeContacts() const { return static_cast<int>(impl_->touching.size()); }
const Scene& World::scene() const { return impl_->scene; }
const WorldConfig& World::config() const { return impl_->config; }

double World::castRay(const Vec2& from, double angle, double max_range, bool include_people) const {
  return impl_->castRay(from, angle, max_range, include_people);
}

bool World::lineOfSight(const Vec2& a, const Vec2& b) const {
  const double len = (b - a).norm();
  if (len < 1e-9) return true;
  return !impl_->static_rays.anyStatic(toB2(a), toB2(b));
}

void World::scan(LidarScan& out) {
  const LidarSpec& l = impl_->config.lidar;
  const RobotState r = robot();
  out.time_s = impl_->time_s;
  out.origin = r.pose;
  out.points.resize(static_cast<std::size_t>(l.beams));
  out.ranges.resize(static_cast<std::size_t>(l.beams));
  const double step = l.beams > 1 ? l.fov_rad / (l.beams - 1) : 0.0;
  const double first = r.pose.yaw - (l.beams > 1 ? l.fov_rad / 2.0 : 0.0);
  const b2Vec2 from = toB2(r.pose.position);
  impl_->refreshMovingBoxes(from);
  Impl::StaticScan& cache = impl_->static_scan;
  const bool reuse = cache.sameAs(r.pose.position, first, step, l.range_m, l.beams);
  if (!reuse) {
    cache.valid = false;
    cache.fan = impl_->static_rays.prepareFan(from, l.range_m);
    cache.origin = r.pose.position, cache.first = first, cache.step = step, cache.range = l.range_m, cache.beams = l.beams;
    cache.units.resize(static_cast<std::size_t>(l.beams));  // no allocation once sized
    cache.directions.resize(static_cast<std::size_t>(l.beams));
    cache.fractions.resize(static_cast<std::size_t>(l.beams));
  }
  impl_->binMoving();
  assert(reuse || !cache.fan || impl_->static_rays.fanReadyFor(from, l.range_m));
  for (int i = 0; i < l.beams; ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (!reuse) cache.units[k] = unitFromAngle(first + step * i);  // once per beam: the cast and the point share it
    const Vec2& unit = cache.units[k];
    const b2Vec2 to = toB2(r.pose.position + l.range_m * unit);
    if (!reuse) {
      cache.directions[k] = Impl::directionOf(from, to);
      cache.fractions[k] = cache.fan ? impl_->static_rays.closestStaticInFan(from, to, cache.directions[k]) : impl_->static_rays.closestStatic(from, to);
    }
    double range = static_cast<double>(impl_->closestMoving(from, to, cache.directions[k], true, true, cache.fractions[k])) * l.range_m;
    // Draws are made for every beam, hit or not, so the noise sequence never depends on the scene.
    const double noise = l.noise_sd_m > 0.0 ? impl_->rng.normal(0.0, l.noise_sd_m) : 0.0;
    const bool dropped = l.dropout > 0.0 && impl_->rng.bernoulli(l.dropout);
    if (range < l.range_m) range = std::clamp(range + noise, 0.0, l.range_m);
    if (dropped) range = l.range_m;
    out.ranges[k] = static_cast<float>(range);
    out.points[k] = r.pose.position + range * unit;
  }
  cache.valid = true;
}

}  // namespace lisn::sim
