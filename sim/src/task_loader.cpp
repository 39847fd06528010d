// SPDX-License-Identifier: Apache-2.0
// Strict loading of scene and task JSON. Every error names the file, the JSON pointer of the
// offending value, the value (abridged) and what was expected; nothing is defaulted silently
// except the optional fields docs/tasks.md lists with their defaults.
#include "lisn/sim/task_loader.hpp"

#include "lisn/modulation/data_dir.hpp"
#include "lisn/sim/image.hpp"
#include "scene_geometry.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <initializer_list>
#include <map>
#include <optional>
#include <set>
#include <sstream>

namespace lisn::sim {
namespace {

using Json = nlohmann::json;

// The limits of an input file (docs/tasks.md, "Limits"). Box2D works in single precision, so a
// coordinate far from the origin silently loses millimetres (at 1000 m a float's step is
// 0.06 mm; at 1e7 m it is 1 m); Box2D's polygon code and our O(n^2) simplicity check are not
// meant for huge outlines; and the parser must not be asked to hold a file of any size.
constexpr double kMaxCoordinateM = 1000.0;
constexpr std::size_t kMaxPolygonVertices = 1000;
constexpr std::uintmax_t kMaxFileBytes = 16u << 20;
constexpr int kMaxDepth = 64;

// A JSON value with where it came from.
struct Node {
  const Json& j;
  std::string pointer;
  const std::string& file;

  [[noreturn]] void fail(const std::string& expected) const {
    std::string got = j.dump();
    if (got.size() > 80) got = got.substr(0, 77) + "...";
    throw TaskError(file + ": " + (pointer.empty() ? "/" : pointer) + ": expected " + expected + ", got " + got);
  }
  [[noreturn]] void problem(const std::string& message) const {
    throw TaskError(file + ": " + (pointer.empty() ? "/" : pointer) + ": " + message);
  }
  Node at(const std::string& key) const { return {j.at(key), pointer + "/" + escape(key), file}; }
  Node at(std::size_t i) const { return {j.at(i), pointer + "/" + std::to_string(i), file}; }
  bool has(const std::string& key) const { return j.contains(key); }

  static std::string escape(const std::string& key) {  // RFC 6901
    std::string out;
    for (char c : key) out += c == '~' ? "~0" : (c == '/' ? "~1" : std::string(1, c));
    return out;
  }

  // An object with exactly these keys allowed; `required` must all be present.
  const Node& object(std::initializer_list<const char*> required, std::initializer_list<const char*> optional = {}) const {
    if (!j.is_object()) fail("an object");
    std::set<std::string> allowed;
    for (const char* k : required) allowed.insert(k);
    for (const char* k : optional) allowed.insert(k);
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (!allowed.count(it.key())) {
        std::string list;
        for (const auto& k : allowed) list += (list.empty() ? "" : ", ") + k;
        problem("unknown key '" + it.key() + "' (allowed: " + list + ")");
      }
    }
    for (const char* k : required)
      if (!j.contains(k)) problem(std::string("missing required key '") + k + "'");
    return *this;
  }
  double number(double lo, double hi, const char* unit = "") const {
    if (!j.is_number()) fail("a number");
    const double v = j.get<double>();
    if (!std::isfinite(v) || v < lo || v > hi) {
      std::ostringstream os;
      os << "a number in [" << lo << ", " << hi << "]" << (*unit ? " " : "") << unit;
      fail(os.str());
    }
    return v;
  }
  int integer(int lo, int hi) const {
    if (!j.is_number_integer()) fail("an integer");
    const auto v = j.get<long long>();
    if (v < lo || v > hi) fail("an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return static_cast<int>(v);
  }
  bool boolean() const {
    if (!j.is_boolean()) fail("true or false");
    return j.get<bool>();
  }
  std::string string() const {
    if (!j.is_string() || j.get<std::string>().empty()) fail("a non-empty string");
    return j.get<std::string>();
  }
  std::string text() const {  // a string that may be empty (a description)
    if (!j.is_string()) fail("a string");
    return j.get<std::string>();
  }
  std::string oneOf(std::initializer_list<const char*> options) const {
    const std::string s = j.is_string() ? j.get<std::string>() : std::string();
    std::string list;
    for (const char* o : options) {
      if (s == o) return s;
      list += std::string(list.empty() ? "" : " | ") + "\"" + o + "\"";
    }
    fail("one of " + list);
  }
  const Node& array(std::size_t min_size = 0) const {
    if (!j.is_array() || j.size() < min_size) fail("an array of at least " + std::to_string(min_size) + " items");
    return *this;
  }
  Vec2 vec2() const {
    if (!j.is_array() || j.size() != 2 || !j[0].is_number() || !j[1].is_number()) fail("[x, y] in metres");
    const Vec2 v(j[0].get<double>(), j[1].get<double>());
    if (!allFinite(v) || v.cwiseAbs().maxCoeff() > kMaxCoordinateM) fail(coordinateLimit());
    return v;
  }
  Pose2 pose() const {
    if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() || !j[2].is_number())
      fail("[x, y, yaw] (metres, metres, radians)");
    const Pose2 p{Vec2(j[0].get<double>(), j[1].get<double>()), j[2].get<double>()};
    if (!allFinite(p.position) || p.position.cwiseAbs().maxCoeff() > kMaxCoordinateM) fail(coordinateLimit());
    if (!std::isfinite(p.yaw) || std::abs(p.yaw) > 1000.0) fail("a finite yaw within [-1000, 1000] rad");
    return {p.position, wrapAngle(p.yaw)};
  }
  static std::string coordinateLimit() {
    return "finite coordinates within ±" + std::to_string(static_cast<int>(kMaxCoordinateM)) +
           " m of the origin (the simulator works in single precision)";
  }
  // At most kMaxPolygonVertices items: an outline or a polyline.
  const Node& vertices(std::size_t min_size) const {
    array(min_size);
    if (j.size() > kMaxPolygonVertices)
      problem(std::to_string(j.size()) + " vertices: at most " + std::to_string(kMaxPolygonVertices) + " are supported");
    return *this;
  }
  // A polygon: ≥ 3 vertices, non-zero area, no crossing edges; a repeated closing vertex is dropped.
  std::vector<Vec2> polygon() const {
    vertices(3);
    std::vector<Vec2> out;
    for (std::size_t i = 0; i < j.size(); ++i) out.push_back(at(i).vec2());
    if (out.size() > 3 && (out.front() - out.back()).norm() < 1e-12) out.pop_back();
    if (std::string p = crossingEdges(out); !p.empty()) problem(p);  // first: a bow-tie also has zero area
    if (std::string p = polygonProblem(out); !p.empty()) problem(p);
    return out;
  }
  static std::string crossingEdges(const std::vector<Vec2>& poly) {
    auto cross = [](const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); };
    const std::size_t n = poly.size();
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t k = i + 2; k < n; ++k) {
        if (i == 0 && k == n - 1) continue;  // adjacent through the closing edge
        const Vec2 &a = poly[i], &b = poly[(i + 1) % n], &c = poly[k], &d = poly[(k + 1) % n];
        const double d1 = cross(b - a, c - a), d2 = cross(b - a, d - a), d3 = cross(d - c, a - c), d4 = cross(d - c, b - c);
        if (((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0)) && d1 != 0 && d2 != 0 && d3 != 0 && d4 != 0)
          return "the polygon does not close into a simple area: edges " + std::to_string(i) + " and " +
                 std::to_string(k) + " cross";
      }
    return {};
  }
};

// Where the parser is, as an RFC 6901 pointer: the containers open around it, each with the
// key or index it is at. The callback parser reports events, not positions.
class ParsePath {
 public:
  void open(bool is_array) { frames_.push_back({is_array, {}, 0, {}}); }
  void close() {
    frames_.pop_back();
    advance();
  }
  void value() { advance(); }
  // A key of the innermost object; false when that object already has it.
  bool key(const std::string& k) {
    frames_.back().key = k;
    return frames_.back().keys.insert(k).second;
  }
  [[nodiscard]] std::string pointer() const {
    std::string out;
    for (const Frame& f : frames_) out += "/" + (f.is_array ? std::to_string(f.index) : Node::escape(f.key));
    return out.empty() ? "/" : out;
  }

 private:
  struct Frame {
    bool is_array;
    std::string key;
    std::size_t index;
    std::set<std::string> keys;
  };
  void advance() {
    if (!frames_.empty() && frames_.back().is_array) ++frames_.back().index;
  }
  std::vector<Frame> frames_;
};

// A file read whole, within the limits: its size, its depth, no key twice in an object (JSON
// leaves duplicates undefined, and the parser would keep the last one silently).
Json readJson(const std::filesystem::path& file) {
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec)) throw TaskError(file.string() + ": a directory, not a JSON file");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw TaskError(file.string() + ": cannot open the file");
  if (const auto size = std::filesystem::file_size(file, ec); !ec && size > kMaxFileBytes)
    throw TaskError(file.string() + ": " + std::to_string(size) + " bytes; task and scene files are limited to " +
                    std::to_string(kMaxFileBytes >> 20) + " MiB");
  std::string text;  // read in chunks: a small file must not cost a buffer of the limit's size
  char chunk[1 << 16];
  while (text.size() <= kMaxFileBytes && (in.read(chunk, sizeof chunk) || in.gcount() > 0))
    text.append(chunk, static_cast<std::size_t>(in.gcount()));
  if (text.size() > kMaxFileBytes)  // a pipe or a file that grew
    throw TaskError(file.string() + ": larger than " + std::to_string(kMaxFileBytes >> 20) + " MiB, the limit of task and scene files");
  ParsePath path;
  const Json::parser_callback_t check = [&](int depth, Json::parse_event_t event, Json& parsed) {
    if (depth > kMaxDepth)
      throw TaskError(file.string() + ": " + path.pointer() + ": nested deeper than " + std::to_string(kMaxDepth) + " levels");
    switch (event) {
      case Json::parse_event_t::object_start: path.open(false); break;
      case Json::parse_event_t::array_start: path.open(true); break;
      case Json::parse_event_t::object_end:
      case Json::parse_event_t::array_end: path.close(); break;
      case Json::parse_event_t::key:
        if (!path.key(parsed.get<std::string>()))
          throw TaskError(file.string() + ": " + path.pointer() + ": the key '" + parsed.get<std::string>() +
                          "' appears twice in one object");
        break;
      case Json::parse_event_t::value: path.value(); break;
    }
    return true;
  };
  try {
    return Json::parse(text, check);
  } catch (const Json::exception& e) {  // a syntax error, or a number too large for a double
    throw TaskError(file.string() + ": not valid JSON: " + e.what());
  }
}

Waypoint readWaypoint(const Node& n) {
  Waypoint w;
  if (n.j.is_array()) {
    w.position = n.vec2();
    return w;
  }
  n.object({"at"}, {"radius_m", "wait_s"});
  w.position = n.at("at").vec2();
  if (n.has("radius_m")) w.radius = n.at("radius_m").number(0.05, 10.0, "m");
  if (n.has("wait_s")) w.wait_s = n.at("wait_s").number(0.0, 3600.0, "s");
  return w;
}

RouteMode readMode(const Node& n) {
  const std::string m = n.oneOf({"loop", "pingpong", "once", "random"});
  if (m == "pingpong") return RouteMode::kPingPong;
  if (m == "once") return RouteMode::kOnce;
  if (m == "random") return RouteMode::kRandom;
  return RouteMode::kLoop;
}

const std::set<std::string> kPersonTypes{"doctor", "nurse", "visitor", "patient", "cleaner", "worker", "receptionist"};

PedestrianSpec readPedestrian(const Node& n) {
  n.object({"name", "type", "start"}, {"appearance", "radius_m", "speed_mps", "route", "mode", "robot_as", "group"});
  PedestrianSpec p;
  p.name = n.at("name").string();
  p.type = n.at("type").string();
  if (!kPersonTypes.count(p.type))
    n.at("type").fail("one of doctor, nurse, visitor, patient, cleaner, worker, receptionist");
  if (n.has("appearance")) p.appearance = n.at("appearance").string();
  p.start = n.at("start").vec2();
  if (n.has("radius_m")) p.radius = n.at("radius_m").number(0.1, 1.0, "m");
  if (n.has("speed_mps")) p.speed = n.at("speed_mps").number(0.0, 3.0, "m/s");
  if (n.has("route")) {
    const Node r = n.at("route");
    r.array();
    for (std::size_t i = 0; i < r.j.size(); ++i) p.route.push_back(readWaypoint(r.at(i)));
  }
  if (n.has("mode")) p.mode = readMode(n.at("mode"));
  if (n.has("robot_as")) p.robot_as_person = n.at("robot_as").oneOf({"person", "obstacle"}) == "person";
  if (n.has("group")) p.group = n.at("group").integer(0, 1000000);
  return p;
}

double clearanceFromStatic(const Scene& s, const Vec2& p) { return staticClearance(s, p); }

bool insideBounds(const Scene& s, const Vec2& p) {
  return p.x() > s.bounds_min.x() && p.y() > s.bounds_min.y() && p.x() < s.bounds_max.x() && p.y() < s.bounds_max.y();
}

// Which places a walker of some radius can reach from which: the scene's free space on a grid
// (0.1 m, coarser for a big scene), split into connected parts, one labelling per radius. A
// cell is free when its centre keeps `radius - step` (at least step/2) from every wall and
// object edge: less than the radius, so the cell nearest a legal start or waypoint is free; at
// least step/2, so no two neighbouring free cells lie on both sides of a wall.
class FreeSpace {
 public:
  explicit FreeSpace(const Scene& scene) : scene_(scene) {
    const Vec2 extent = scene.bounds_max - scene.bounds_min;
    step_ = std::max(0.1, extent.maxCoeff() / 1000.0);
    nx_ = static_cast<int>(extent.x() / step_) + 1;
    ny_ = static_cast<int>(extent.y() / step_) + 1;
    // Clearance up to kCap (more than any radius needs), each edge marking only the cells
    // within kCap of it: linear in the scene's size, where every cell against every edge was
    // minutes for a scene of thousands of walls.
    clearance_.assign(static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_), kCap);
    for (const Wall& w : scene.walls) markEdge(w.a, w.b);
    for (const SceneObject& o : scene.objects) {
      for (std::size_t k = 0; k < o.polygon.size(); ++k) markEdge(o.polygon[k], o.polygon[(k + 1) % o.polygon.size()]);
      forCellsAround(o.polygon, 0.0, [&](int i, int j) {
        if (containsPoint(o.polygon, centre(i, j))) clearance_[index(i, j)] = 0.0;
      });
    }
  }
  // Whether `to` can be reached from `from` by a disc of `radius`.
  bool connected(const Vec2& from, const Vec2& to, double radius) {
    // In 5 cm steps (rounded down): a file of many radii costs at most 20 labellings.
    const double need = std::floor(std::max(radius - step_, step_ / 2.0) / 0.05) * 0.05;
    const std::vector<int>& part = parts(std::max(need, step_ / 2.0));
    const int a = part[cellOf(from)], b = part[cellOf(to)];
    return a >= 0 && a == b;
  }
  [[nodiscard]] double step() const { return step_; }

 private:
  std::size_t index(int i, int j) const { return static_cast<std::size_t>(j) * static_cast<std::size_t>(nx_) + static_cast<std::size_t>(i); }
  Vec2 centre(int i, int j) const { return scene_.bounds_min + step_ * Vec2(i, j); }
  std::size_t cellOf(const Vec2& p) const {
    const int i = std::clamp(static_cast<int>(std::lround((p.x() - scene_.bounds_min.x()) / step_)), 0, nx_ - 1);
    const int j = std::clamp(static_cast<int>(std::lround((p.y() - scene_.bounds_min.y()) / step_)), 0, ny_ - 1);
    return index(i, j);
  }
  static constexpr double kCap = 1.5;  // m: above the largest radius (1 m) a pedestrian may have

  // Calls f(i, j) for every cell within `margin` of the bounding box of `points`.
  template <class F>
  void forCellsAround(const std::vector<Vec2>& points, double margin, F&& f) const {
    Vec2 lo = points.front(), hi = points.front();
    for (const Vec2& p : points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    const int i0 = std::max(0, static_cast<int>(std::floor((lo.x() - margin - scene_.bounds_min.x()) / step_)));
    const int j0 = std::max(0, static_cast<int>(std::floor((lo.y() - margin - scene_.bounds_min.y()) / step_)));
    const int i1 = std::min(nx_ - 1, static_cast<int>(std::ceil((hi.x() + margin - scene_.bounds_min.x()) / step_)));
    const int j1 = std::min(ny_ - 1, static_cast<int>(std::ceil((hi.y() + margin - scene_.bounds_min.y()) / step_)));
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) f(i, j);
  }
  void markEdge(const Vec2& a, const Vec2& b) {
    const Vec2 ab = b - a;
    const double len2 = ab.squaredNorm();
    forCellsAround({a, b}, kCap, [&](int i, int j) {
      const Vec2 p = centre(i, j);
      const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
      double& c = clearance_[index(i, j)];
      c = std::min(c, (a + t * ab - p).norm());
    });
  }

  // The connected parts of the free cells for one clearance, by flood fill (-1: not free).
  const std::vector<int>& parts(double need) {
    if (const auto it = parts_.find(need); it != parts_.end()) return it->second;
    std::vector<int>& part = parts_[need];
    part.assign(clearance_.size(), -1);
    std::vector<std::pair<int, int>> stack;
    int label = 0;
    for (int j0 = 0; j0 < ny_; ++j0)
      for (int i0 = 0; i0 < nx_; ++i0) {
        if (part[index(i0, j0)] != -1 || clearance_[index(i0, j0)] < need) continue;
        part[index(i0, j0)] = label;
        stack.emplace_back(i0, j0);
        while (!stack.empty()) {
          const auto [i, j] = stack.back();
          stack.pop_back();
          constexpr int kDi[4] = {1, -1, 0, 0}, kDj[4] = {0, 0, 1, -1};
          for (int k = 0; k < 4; ++k) {
            const int a = i + kDi[k], b = j + kDj[k];
            if (a < 0 || b < 0 || a >= nx_ || b >= ny_ || part[index(a, b)] != -1 || clearance_[index(a, b)] < need) continue;
            part[index(a, b)] = label;
            stack.emplace_back(a, b);
          }
        }
        ++label;
      }
    return part;
  }
  const Scene& scene_;
  double step_ = 0.1;
  int nx_ = 0, ny_ = 0;
  std::vector<double> clearance_;
  std::map<double, std::vector<int>> parts_;
};

// A pedestrian's start and waypoints must be inside the map, clear of walls and objects, and
// each waypoint reachable from the start.
void checkPedestrian(const Scene& s, const PedestrianSpec& p, const Node& n, FreeSpace& free_space) {
  if (!insideBounds(s, p.start)) n.at("start").problem("the start is outside the scene's bounds");
  if (clearanceFromStatic(s, p.start) < p.radius)
    n.at("start").problem("the start of '" + p.name + "' is inside (or within its radius of) a wall or object");
  for (std::size_t i = 0; i < p.route.size(); ++i) {
    const Node w = n.at("route").at(i);
    if (!insideBounds(s, p.route[i].position)) w.problem("waypoint outside the scene's bounds");
    if (clearanceFromStatic(s, p.route[i].position) < p.radius)
      w.problem("waypoint " + std::to_string(i) + " of '" + p.name + "' is inside (or within its radius of) a wall or object");
    if (!free_space.connected(p.start, p.route[i].position, p.radius))
      w.problem("waypoint " + std::to_string(i) + " of '" + p.name + "' cannot be reached from its start: walls or objects " +
                "close the way for its radius of " + std::to_string(p.radius) + " m (checked on a " +
                std::to_string(free_space.step()) + " m grid)");
  }
}

bool convex(const std::vector<Vec2>& poly) {
  int sign = 0;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Vec2 a = poly[(i + 1) % poly.size()] - poly[i];
    const Vec2 b = poly[(i + 2) % poly.size()] - poly[(i + 1) % poly.size()];
    const double c = a.x() * b.y() - a.y() * b.x();
    if (std::abs(c) < 1e-12) continue;
    const int s = c > 0 ? 1 : -1;
    if (sign != 0 && s != sign) return false;
    sign = s;
  }
  return true;
}

Scene parseScene(const Json& root, const std::string& file) {
  const Node n{root, "", file};
  n.object({"name", "bounds", "walls"}, {"description", "objects", "dynamic_objects", "regions", "signs", "style", "pedestrian_sets"});
  Scene s;
  s.file = file;
  s.name = n.at("name").string();
  if (n.has("description")) n.at("description").text();
  const Node b = n.at("bounds");
  b.object({"min", "max"});
  s.bounds_min = b.at("min").vec2();
  s.bounds_max = b.at("max").vec2();
  if (!(s.bounds_max.x() > s.bounds_min.x() && s.bounds_max.y() > s.bounds_min.y()))
    b.problem("bounds.max must exceed bounds.min in x and y");
  if ((s.bounds_max - s.bounds_min).maxCoeff() > 500.0) b.problem("bounds larger than 500 m are not supported");

  auto color = [](const Node& c) {
    const std::string text = c.string();
    try {
      parseColor(text);
    } catch (const std::invalid_argument&) {
      c.fail("a colour \"#rrggbb\"");
    }
    return text;
  };
  const Node walls = n.at("walls");
  walls.array(1);
  for (std::size_t i = 0; i < walls.j.size(); ++i) {
    const Node w = walls.at(i);
    w.object({}, {"from", "to", "polyline", "thickness_m"});
    const double thickness = w.has("thickness_m") ? w.at("thickness_m").number(0.01, 2.0, "m") : 0.15;
    if (w.has("polyline")) {
      if (w.has("from") || w.has("to")) w.problem("a wall has either 'polyline' or 'from'/'to', not both");
      const Node pl = w.at("polyline");
      pl.vertices(2);
      for (std::size_t k = 0; k + 1 < pl.j.size(); ++k) s.walls.push_back({pl.at(k).vec2(), pl.at(k + 1).vec2(), thickness});
    } else {
      if (!w.has("from") || !w.has("to")) w.problem("a wall needs 'from' and 'to' (or a 'polyline')");
      s.walls.push_back({w.at("from").vec2(), w.at("to").vec2(), thickness});
    }
  }
  std::set<std::string> names;
  auto unique = [&](const Node& where, const std::string& name) {
    if (!names.insert(name).second) where.problem("the name '" + name + "' is used twice");
  };
  if (n.has("objects")) {
    const Node objs = n.at("objects");
    objs.array();
    for (std::size_t i = 0; i < objs.j.size(); ++i) {
      const Node o = objs.at(i);
      o.object({"name", "type", "polygon"}, {"height_m", "color"});
      SceneObject obj;
      obj.name = o.at("name").string();
      unique(o.at("name"), obj.name);
      obj.type = o.at("type").string();
      obj.polygon = o.at("polygon").polygon();
      if (o.has("height_m")) obj.height_m = o.at("height_m").number(0.0, 20.0, "m");
      if (o.has("color")) obj.color = color(o.at("color"));
      s.objects.push_back(std::move(obj));
    }
  }
  if (n.has("dynamic_objects")) {
    const Node objs = n.at("dynamic_objects");
    objs.array();
    for (std::size_t i = 0; i < objs.j.size(); ++i) {
      const Node o = objs.at(i);
      o.object({"name", "type", "footprint", "start"}, {"speed_mps", "route", "mode", "height_m", "color"});
      DynamicObjectSpec d;
      d.name = o.at("name").string();
      unique(o.at("name"), d.name);
      d.type = o.at("type").string();
      d.footprint = o.at("footprint").polygon();
      if (d.footprint.size() > 8 || !convex(d.footprint))
        o.at("footprint").problem("a dynamic object's footprint must be convex with at most 8 vertices");
      d.start = o.at("start").pose();
      if (o.has("speed_mps")) d.speed = o.at("speed_mps").number(0.0, 5.0, "m/s");
      if (o.has("route")) {
        const Node r = o.at("route");
        r.array();
        for (std::size_t k = 0; k < r.j.size(); ++k) d.route.push_back(readWaypoint(r.at(k)));
      }
      if (o.has("mode")) d.mode = readMode(o.at("mode"));
      if (o.has("height_m")) d.height_m = o.at("height_m").number(0.0, 20.0, "m");
      if (o.has("color")) d.color = color(o.at("color"));
      s.dynamic_objects.push_back(std::move(d));
    }
  }
  if (n.has("regions")) {
    const Node regs = n.at("regions");
    regs.array();
    std::set<std::string> labels;
    for (std::size_t i = 0; i < regs.j.size(); ++i) {
      const Node r = regs.at(i);
      r.object({"label", "category"}, {"polygon", "rect"});
      NamedRegion reg;
      reg.label = r.at("label").string();
      if (!labels.insert(reg.label).second) r.at("label").problem("the region label '" + reg.label + "' is used twice");
      reg.category = r.at("category").string();
      if (r.has("polygon") == r.has("rect")) r.problem("a region needs exactly one of 'polygon' or 'rect'");
      if (r.has("rect")) {
        const Node rect = r.at("rect");
        if (!rect.j.is_array() || rect.j.size() != 4) rect.fail("[x0, y0, x1, y1] with x0 < x1 and y0 < y1");
        double v[4];
        for (std::size_t k = 0; k < 4; ++k) v[k] = rect.at(k).number(-1e4, 1e4, "m");
        if (!(v[0] < v[2] && v[1] < v[3])) rect.fail("[x0, y0, x1, y1] with x0 < x1 and y0 < y1");
        const auto rc = rectangle(v[0], v[1], v[2], v[3]);
        reg.polygon.assign(rc.begin(), rc.end());
      } else {
        reg.polygon = r.at("polygon").polygon();
      }
      s.regions.push_back(std::move(reg));
    }
  }
  if (n.has("signs")) {
    const Node signs = n.at("signs");
    signs.array();
    for (std::size_t i = 0; i < signs.j.size(); ++i) {
      const Node g = signs.at(i);
      g.object({"text", "from", "to"}, {"bottom_m", "top_m", "color", "text_color"});
      Sign sign;
      sign.text = g.at("text").string();
      sign.from = g.at("from").vec2();
      sign.to = g.at("to").vec2();
      if ((sign.to - sign.from).norm() < 0.1) g.problem("a sign must be at least 0.1 m wide");
      if (g.has("bottom_m")) sign.bottom_m = g.at("bottom_m").number(0.0, 10.0, "m");
      if (g.has("top_m")) sign.top_m = g.at("top_m").number(0.0, 10.0, "m");
      if (!(sign.top_m > sign.bottom_m)) g.problem("a sign's top_m must exceed its bottom_m");
      if (g.has("color")) sign.color = color(g.at("color"));
      if (g.has("text_color")) sign.text_color = color(g.at("text_color"));
      s.signs.push_back(std::move(sign));
    }
  }
  if (n.has("style")) {
    const Node st = n.at("style");
    st.object({}, {"wall_color", "wall_height_m", "floor_color", "category_colors", "marked_categories", "marking_color",
                   "ceiling_color"});
    if (st.has("wall_color")) s.style.wall_color = color(st.at("wall_color"));
    if (st.has("wall_height_m")) s.style.wall_height_m = st.at("wall_height_m").number(0.5, 20.0, "m");
    if (st.has("floor_color")) s.style.floor_color = color(st.at("floor_color"));
    if (st.has("marking_color")) s.style.marking_color = color(st.at("marking_color"));
    if (st.has("ceiling_color")) s.style.ceiling_color = color(st.at("ceiling_color"));
    if (st.has("category_colors")) {
      const Node cc = st.at("category_colors");
      if (!cc.j.is_object()) cc.fail("an object of category colours");
      for (auto it = cc.j.begin(); it != cc.j.end(); ++it) s.style.category_colors[it.key()] = color(cc.at(it.key()));
    }
    if (st.has("marked_categories")) {
      const Node mc = st.at("marked_categories");
      mc.array();
      for (std::size_t i = 0; i < mc.j.size(); ++i) s.style.marked_categories.push_back(mc.at(i).string());
    }
  }
  if (n.has("pedestrian_sets")) {
    const Node sets = n.at("pedestrian_sets");
    if (!sets.j.is_object()) sets.fail("an object of named pedestrian lists");
    for (auto it = sets.j.begin(); it != sets.j.end(); ++it) {
      const Node list = sets.at(it.key());
      list.array();
      std::vector<PedestrianSpec> peds;
      std::set<std::string> ped_names;
      for (std::size_t i = 0; i < list.j.size(); ++i) {
        const Node pn = list.at(i);
        PedestrianSpec p = readPedestrian(pn);
        if (!ped_names.insert(p.name).second) pn.at("name").problem("the pedestrian name '" + p.name + "' is used twice in this set");
        peds.push_back(std::move(p));
      }
      s.pedestrian_sets[it.key()] = std::move(peds);
    }
  }
  // Geometry checks that need the whole scene.
  FreeSpace free_space(s);
  for (const auto& [set, peds] : s.pedestrian_sets) {
    const Node list = n.at("pedestrian_sets").at(set);
    for (std::size_t i = 0; i < peds.size(); ++i) checkPedestrian(s, peds[i], list.at(i), free_space);
  }
  return s;
}

bool regionNamed(const Scene& s, const std::string& name) {
  return std::any_of(s.regions.begin(), s.regions.end(), [&](const NamedRegion& r) { return r.label == name || r.category == name; });
}

// The footprint, map frame, of the object a success goal names: a static object, or a
// dynamic one that stands still (a moving footprint would make success depend on when).
std::vector<Vec2> objectFootprint(const Scene& s, const std::string& name, const Node& at) {
  for (const SceneObject& o : s.objects)
    if (o.name == name) return o.polygon;
  for (const DynamicObjectSpec& o : s.dynamic_objects) {
    if (o.name != name) continue;
    if (o.speed != 0.0)
      at.problem("'" + name + "' moves (speed_mps " + std::to_string(o.speed) +
                 "): a success goal on a moving object is not supported; use a point or a region");
    std::vector<Vec2> out;
    for (const Vec2& v : o.footprint) out.push_back(o.start.position + rotate(v, o.start.yaw));
    return out;
  }
  at.problem("no object of the scene is named '" + name + "'");
}

Task parseTask(const Json& root, const std::string& file, const std::filesystem::path& path) {
  const Node n{root, "", file};
  n.object({"title", "instruction", "scene", "scenarios", "repeats", "timeout_s", "success"},
           {"description", "randomization", "scoring", "goal_given"});
  Task t;
  t.file = path;
  t.name = path.stem().string();
  t.title = n.at("title").string();
  t.instruction = n.at("instruction").string();
  const std::filesystem::path scene_file = path.parent_path() / n.at("scene").string();
  t.scene = loadScene(scene_file);
  t.repeats = n.at("repeats").integer(1, 1000);
  if (n.has("goal_given")) t.goal_given = n.at("goal_given").boolean();
  t.success.timeout_s = n.at("timeout_s").number(1.0, 3600.0, "s");
  if (n.has("description")) n.at("description").text();

  if (n.has("randomization")) {
    const Node r = n.at("randomization");
    r.object({}, {"start_xy_m", "start_yaw_rad", "pedestrian_speed_frac", "pedestrian_start_offset_m"});
    if (r.has("start_xy_m")) t.randomization.start_xy_m = r.at("start_xy_m").number(0.0, 5.0, "m");
    if (r.has("start_yaw_rad")) t.randomization.start_yaw_rad = r.at("start_yaw_rad").number(0.0, kPi, "rad");
    if (r.has("pedestrian_speed_frac")) t.randomization.pedestrian_speed_frac = r.at("pedestrian_speed_frac").number(0.0, 0.9);
    if (r.has("pedestrian_start_offset_m"))
      t.randomization.pedestrian_start_offset_m = r.at("pedestrian_start_offset_m").number(0.0, 5.0, "m");
  }

  const Node sc = n.at("success");
  sc.object({}, {"goal", "forbidden", "follow", "max_collisions"});
  if (!sc.has("goal") && !sc.has("follow"))  // forbidden regions and collisions alone are met by standing still
    sc.problem("success needs a 'goal' or a 'follow' (what the robot must achieve)");
  if (sc.has("goal")) {
    const Node g = sc.at("goal");
    g.object({}, {"point", "region", "object", "radius_m"});
    SuccessSpec::Goal goal;
    if (g.has("point")) {
      goal.point = g.at("point").vec2();
      if (!insideBounds(t.scene, *goal.point)) g.at("point").problem("the success point is outside the scene's bounds");
      if (clearanceFromStatic(t.scene, *goal.point) <= 0.0) g.at("point").problem("the success point is inside an object");
    }
    if (g.has("region")) {
      goal.region = g.at("region").string();
      if (!regionNamed(t.scene, *goal.region)) g.at("region").problem("no region of the scene has this label or category");
    }
    if (g.has("object")) {
      goal.object = g.at("object").string();
      goal.object_footprint = objectFootprint(t.scene, *goal.object, g.at("object"));
    }
    if (!goal.point && !goal.region && !goal.object) g.problem("a goal needs a 'point', a 'region' or an 'object'");
    if (g.has("radius_m")) goal.radius = g.at("radius_m").number(0.05, 20.0, "m");
    t.success.goal = goal;
  }
  if (sc.has("forbidden")) {
    const Node f = sc.at("forbidden");
    f.array();
    for (std::size_t i = 0; i < f.j.size(); ++i) {
      const std::string name = f.at(i).string();
      if (!regionNamed(t.scene, name)) f.at(i).problem("no region of the scene has the label or category '" + name + "'");
      t.success.forbidden.push_back(name);
    }
  }
  if (sc.has("follow")) {
    const Node f = sc.at("follow");
    f.object({"subject"}, {"max_distance_m", "grace_s"});
    SuccessSpec::Follow follow;
    follow.subject = f.at("subject").string();
    if (f.has("max_distance_m")) follow.max_distance = f.at("max_distance_m").number(0.1, 50.0, "m");
    if (f.has("grace_s")) follow.grace_s = f.at("grace_s").number(0.0, 3600.0, "s");
    t.success.follow = follow;
  }
  if (sc.has("max_collisions")) t.success.max_collisions = sc.at("max_collisions").integer(0, 1000);

  if (n.has("scoring")) {
    const Node s = n.at("scoring");
    s.object({}, {"subjects", "regions"});
    if (s.has("subjects")) {
      const Node subs = s.at("subjects");
      subs.array();
      for (std::size_t i = 0; i < subs.j.size(); ++i) {
        const Node r = subs.at(i);
        r.object({"subject", "kind"}, {"d_opt_m", "width_m", "d_safe_m", "k", "weight"});
        SubjectRule rule;
        rule.subject = r.at("subject").string();
        rule.kind = r.at("kind").oneOf({"u_curve", "distance_penalty"}) == "u_curve" ? SubjectRule::Kind::kUCurve
                                                                                    : SubjectRule::Kind::kDistancePenalty;
        if (r.has("d_opt_m")) rule.d_opt = r.at("d_opt_m").number(0.0, 20.0, "m");
        if (r.has("width_m")) rule.width = r.at("width_m").number(0.01, 20.0, "m");
        if (r.has("d_safe_m")) rule.d_safe = r.at("d_safe_m").number(0.01, 20.0, "m");
        if (r.has("k")) rule.k = r.at("k").number(0.0, 100.0);
        if (r.has("weight")) rule.weight = r.at("weight").number(0.0, 1000.0);
        t.scoring.subjects.push_back(rule);
      }
    }
    if (s.has("regions")) {
      const Node regs = s.at("regions");
      regs.array();
      for (std::size_t i = 0; i < regs.j.size(); ++i) {
        const Node r = regs.at(i);
        r.object({"region"}, {"vp", "pw", "time_multiplier_per_s", "max_penalty"});
        RegionRule rule;
        rule.region = r.at("region").string();
        if (!regionNamed(t.scene, rule.region)) r.at("region").problem("no region of the scene has this label or category");
        if (r.has("vp")) rule.vp = r.at("vp").number(-1000.0, 0.0);
        if (r.has("pw")) rule.pw = r.at("pw").number(0.0, 1000.0);
        if (r.has("time_multiplier_per_s")) rule.time_multiplier_per_s = r.at("time_multiplier_per_s").number(0.0, 1000.0);
        if (r.has("max_penalty")) rule.max_penalty = r.at("max_penalty").number(-1000.0, 0.0);
        t.scoring.regions.push_back(rule);
      }
    }
  }

  const Node scs = n.at("scenarios");
  scs.array(1);
  std::set<std::string> scenario_names;
  std::optional<FreeSpace> free_space;  // built for the first extra pedestrian
  for (std::size_t i = 0; i < scs.j.size(); ++i) {
    const Node s = scs.at(i);
    s.object({"name", "robot_start"}, {"goal", "pedestrians", "extra_pedestrians", "description"});
    Scenario scenario;
    scenario.name = s.at("name").string();
    if (s.has("description")) s.at("description").text();
    if (!scenario_names.insert(scenario.name).second) s.at("name").problem("the scenario name is used twice");
    scenario.robot_start = s.at("robot_start").pose();
    if (!insideBounds(t.scene, scenario.robot_start.position)) s.at("robot_start").problem("the robot start is outside the scene");
    if (clearanceFromStatic(t.scene, scenario.robot_start.position) < 0.3)
      s.at("robot_start").problem("the robot start is inside (or within 0.3 m of) a wall or object");
    if (s.has("goal")) {
      scenario.goal = s.at("goal").pose();
      if (!insideBounds(t.scene, scenario.goal->position)) s.at("goal").problem("the goal is outside the scene");
      if (clearanceFromStatic(t.scene, scenario.goal->position) < 0.267)  // the robot's radius
        s.at("goal").problem("the goal is inside (or within the robot's radius of) a wall or object");
    }
    if (s.has("pedestrians")) {
      scenario.pedestrian_set = s.at("pedestrians").string();
      const auto it = t.scene.pedestrian_sets.find(scenario.pedestrian_set);
      if (it == t.scene.pedestrian_sets.end()) {
        std::string known;
        for (const auto& [name, _] : t.scene.pedestrian_sets) known += (known.empty() ? "" : ", ") + name;
        s.at("pedestrians").problem("the scene has no pedestrian set '" + scenario.pedestrian_set + "' (sets: " + known + ")");
      }
      scenario.pedestrians = it->second;
    }
    if (s.has("extra_pedestrians")) {
      const Node extra = s.at("extra_pedestrians");
      extra.array();
      for (std::size_t k = 0; k < extra.j.size(); ++k) {
        PedestrianSpec p = readPedestrian(extra.at(k));
        if (!free_space) free_space.emplace(t.scene);
        checkPedestrian(t.scene, p, extra.at(k), *free_space);
        for (const PedestrianSpec& q : scenario.pedestrians)
          if (q.name == p.name) extra.at(k).at("name").problem("the pedestrian name '" + p.name + "' is already in the scenario");
        scenario.pedestrians.push_back(std::move(p));
      }
    }
    // Nobody may start on the robot, whatever the randomisation draws.
    const double margin = 0.267 + t.randomization.start_xy_m + t.randomization.pedestrian_start_offset_m + 0.1;
    for (const PedestrianSpec& p : scenario.pedestrians)
      if ((p.start - scenario.robot_start.position).norm() < margin + p.radius)
        s.problem("pedestrian '" + p.name + "' starts " + std::to_string((p.start - scenario.robot_start.position).norm()) +
                  " m from the robot; with the randomisation it could start on it (keep at least " +
                  std::to_string(margin + p.radius) + " m)");
    if (t.success.follow) {
      const bool present = std::any_of(scenario.pedestrians.begin(), scenario.pedestrians.end(), [&](const PedestrianSpec& p) {
        return p.name == t.success.follow->subject || p.type == t.success.follow->subject;
      });
      if (!present) s.problem("the follow subject '" + t.success.follow->subject + "' is not among this scenario's pedestrians");
    }
    t.scenarios.push_back(std::move(scenario));
  }
  return t;
}

}  // namespace

Scene loadScene(const std::filesystem::path& file) { return parseScene(readJson(file), file.string()); }

Task loadTask(const std::filesystem::path& file) { return parseTask(readJson(file), file.string(), file); }

std::filesystem::path defaultTasksDir() { return tasksDir(); }

std::vector<std::string> extraTaskNames() {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(defaultTasksDir() / "extra", ec))
    if (entry.path().extension() == ".json") out.push_back(entry.path().stem().string());
  std::sort(out.begin(), out.end());
  return out;
}

Task findTask(const std::string& name_or_path) {
  const std::filesystem::path as_path(name_or_path);
  if (as_path.extension() == ".json" || name_or_path.find('/') != std::string::npos) return loadTask(as_path);
  std::filesystem::path file = defaultTasksDir() / (name_or_path + ".json");
  if (!std::filesystem::exists(file)) file = defaultTasksDir() / "extra" / (name_or_path + ".json");
  if (!std::filesystem::exists(file)) {
    std::string known;
    for (const char* t : kLisnTasks) known += (known.empty() ? "" : ", ") + std::string(t);
    for (const std::string& t : extraTaskNames()) known += ", " + t;
    throw TaskError("unknown task '" + name_or_path + "' (no " + (defaultTasksDir() / (name_or_path + ".json")).string() + " nor " +
                    file.string() + "); known tasks: " + known +
                    ", or give a path to a task .json file");
  }
  return loadTask(file);
}

}  // namespace lisn::sim
