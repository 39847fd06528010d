// SPDX-License-Identifier: Apache-2.0
// The Box2D world of one episode: building it, contacts and collisions, the robot, the step,
// and World's public methods other than the ray casts (those are in lidar.cpp; the
// pedestrians and the dynamic objects' motion in pedestrians.cpp; World::Impl in
// world_impl.hpp).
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
#include <cmath>
#include <memory>
#include <utility>
#include <vector>

#include "world_impl.hpp"

namespace lisn::sim {
namespace {

using detail::encode;
using detail::fromB2;
using detail::indexOf;
using detail::Tag;
using detail::tagOf;
using detail::toB2;

constexpr int kVelocityIterations = 8;
constexpr int kPositionIterations = 3;
constexpr double kRobotDensity = 17.0 / (kPi * 0.267 * 0.267);  // a 17 kg Jackal
constexpr double kPedestrianDensity = 70.0 / (kPi * 0.3 * 0.3);  // a 70 kg adult

}  // namespace

void World::Impl::onContact(b2Contact* contact, int delta) {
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

void World::Impl::recordCollision(std::uintptr_t other) {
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

void World::Impl::build(const Pose2& robot_start) {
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

RobotState World::Impl::robotState() const {
  RobotState s;
  s.pose.position = fromB2(robot_body->GetPosition());
  s.pose.yaw = wrapAngle(static_cast<double>(robot_body->GetAngle()));
  // Odometry: the achieved forward speed along the heading, and the yaw rate.
  s.linear_velocity = fromB2(robot_body->GetLinearVelocity()).dot(s.pose.heading());
  s.angular_velocity = static_cast<double>(robot_body->GetAngularVelocity());
  return s;
}

void World::Impl::step() {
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

void World::placeAt(const EpisodeRecord& record, std::size_t k) {
  Impl& w = *impl_;
  if (k >= record.t.size() || record.robot.size() != record.t.size())
    throw Error("placeAt: sample " + std::to_string(k) + " of a record of " + std::to_string(record.t.size()) + " samples");
  if (record.people.size() != w.pedestrians.size())
    throw Error("placeAt: the record tracks " + std::to_string(record.people.size()) + " people, the world has " +
                std::to_string(w.pedestrians.size()) + " (a record of another scenario?)");
  const Pose2& robot = record.robot[k];
  w.robot_body->SetTransform(detail::toB2(robot.position), static_cast<float>(robot.yaw));
  const double v = k < record.linear_velocity.size() ? record.linear_velocity[k] : 0.0;
  w.robot_body->SetLinearVelocity(detail::toB2(v * robot.heading()));
  w.robot_body->SetAngularVelocity(0.0f);
  w.linear = v;
  w.angular = 0.0;
  for (const PersonTrack& track : record.people) {
    const auto it = std::find_if(w.pedestrians.begin(), w.pedestrians.end(),
                                 [&](const PedestrianState& p) { return p.spec->name == track.name; });
    if (it == w.pedestrians.end()) throw Error("placeAt: the record tracks '" + track.name + "', who is not in this world's scenario");
    if (track.positions.size() != record.t.size()) throw Error("placeAt: the track of '" + track.name + "' is not one position a sample");
    PedestrianState& p = *it;
    p.position = track.positions[k];
    // Facing the way it walks: towards the next sample, or from the previous one at the end.
    Vec2 step = Vec2::Zero();
    if (k + 1 < track.positions.size()) step = track.positions[k + 1] - track.positions[k];
    else if (k > 0) step = track.positions[k] - track.positions[k - 1];
    const double dt = k + 1 < record.t.size() ? record.t[k + 1] - record.t[k] : k > 0 ? record.t[k] - record.t[k - 1] : 0.0;
    if (step.norm() > 1e-3) p.yaw = std::atan2(step.y(), step.x());
    p.velocity = dt > 0.0 ? Vec2(step / dt) : Vec2::Zero();
    b2Body* body = w.pedestrian_bodies[static_cast<std::size_t>(it - w.pedestrians.begin())];
    body->SetTransform(detail::toB2(p.position), 0.0f);
    body->SetLinearVelocity(detail::toB2(p.velocity));
  }
  for (const ObjectTrack& track : record.objects) {
    const auto it = std::find_if(w.objects.begin(), w.objects.end(), [&](const DynamicObjectState& o) { return o.spec->name == track.name; });
    if (it == w.objects.end()) throw Error("placeAt: the record tracks the object '" + track.name + "', which this scene does not move");
    if (track.poses.size() != record.t.size()) throw Error("placeAt: the track of '" + track.name + "' is not one pose a sample");
    it->pose = track.poses[k];
    b2Body* body = w.object_bodies[static_cast<std::size_t>(it - w.objects.begin())];
    body->SetTransform(detail::toB2(it->pose.position), static_cast<float>(it->pose.yaw));
    body->SetLinearVelocity(b2Vec2(0.0f, 0.0f));
  }
  w.time_s = record.t[k];
  w.static_scan.valid = false;  // the robot moved: the next scan casts every beam
}
double World::time() const { return impl_->time_s; }
RobotState World::robot() const { return impl_->robotState(); }
std::span<const PedestrianState> World::pedestrians() const { return impl_->pedestrians; }
std::span<const DynamicObjectState> World::dynamicObjects() const { return impl_->objects; }
std::span<const CollisionEvent> World::collisions() const { return impl_->collisions; }
int World::activeContacts() const { return static_cast<int>(impl_->touching.size()); }
const Scene& World::scene() const { return impl_->scene; }
const WorldConfig& World::config() const { return impl_->config; }

}  // namespace lisn::sim
