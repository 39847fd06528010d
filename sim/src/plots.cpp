// SPDX-License-Identifier: Apache-2.0
// The SVG plots of a run: one per episode, one overview per task.
#include "lisn/sim/plots.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <sstream>
#include <string_view>

namespace lisn::sim {
namespace {

constexpr const char* kOtherMethodColour = "#9467bd";  // a method registered by the user

// Text as SVG character data: a task or method name may hold '<' or '&'.
std::string xmlText(std::string_view text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '\'': out += "&apos;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

// The scene drawn as SVG at 20 px/m (map y up, SVG y down), below a title band and above a
// legend band: shared by the episode plots and the task overviews. Colours are the scene's own.
struct SvgMap {
  const Scene& s;
  double ppm = 20.0;
  double top = 26.0;  // the title band: no title under the top wall
  double W = (s.bounds_max.x() - s.bounds_min.x()) * ppm, H = (s.bounds_max.y() - s.bounds_min.y()) * ppm;
  [[nodiscard]] double X(double x) const { return (x - s.bounds_min.x()) * ppm; }
  [[nodiscard]] double Y(double y) const { return top + (s.bounds_max.y() - y) * ppm; }
  void points(std::ostream& o, std::span<const Vec2> ps) const {
    for (const Vec2& v : ps) o << X(v.x()) << "," << Y(v.y()) << " ";
  }
  void scene(std::ostream& o, const Task& task) const {
    o << "<rect x='0' y='" << top << "' width='" << W << "' height='" << H << "' fill='" << s.style.floor_color << "'/>\n";
    for (const NamedRegion& reg : s.regions) {
      const auto c = s.style.category_colors.find(reg.category);
      const bool forbidden = isForbidden(task.success, reg);
      o << "<polygon fill='" << (c != s.style.category_colors.end() ? c->second : s.style.floor_color) << "' stroke='"
        << (forbidden ? "#c92a2a" : "#999") << "' stroke-width='" << (forbidden ? 2 : 0.5) << "' points='";
      points(o, reg.polygon);
      o << "'/>\n";
    }
    for (const SceneObject& obj : s.objects) {
      o << "<polygon fill='" << obj.color << "' stroke='#333' stroke-width='0.5' points='";
      points(o, obj.polygon);
      o << "'/>\n";
    }
    for (const Wall& w : s.walls)
      o << "<line x1='" << X(w.a.x()) << "' y1='" << Y(w.a.y()) << "' x2='" << X(w.b.x()) << "' y2='" << Y(w.b.y())
        << "' stroke='#333' stroke-width='3'/>\n";
    for (const Sign& g : s.signs)
      o << "<line x1='" << X(g.from.x()) << "' y1='" << Y(g.from.y()) << "' x2='" << X(g.to.x()) << "' y2='" << Y(g.to.y())
        << "' stroke='" << g.color << "' stroke-width='4'/>\n";
  }
  // Region labels at their centres, each moved down a line while it would overlap one drawn.
  void labels(std::ostream& o) const {
    std::vector<std::array<double, 3>> boxes;  // centre x, y, width
    for (const NamedRegion& reg : s.regions) {
      const Vec2 c = vertexMean(reg.polygon);
      const double w = 6.2 * static_cast<double>(reg.label.size()) + 4;
      double x = std::clamp(X(c.x()), w / 2, W - w / 2), y = Y(c.y());
      for (int tries = 0; tries < 4; ++tries) {
        const bool clash = std::any_of(boxes.begin(), boxes.end(), [&](const auto& b) {
          return std::abs(b[0] - x) < (b[2] + w) / 2 && std::abs(b[1] - y) < 13;
        });
        if (!clash) break;
        y += 13;
      }
      boxes.push_back({x, y, w});
      o << "<text x='" << x << "' y='" << y + 4 << "' text-anchor='middle' font-family='DejaVu Sans, sans-serif' font-size='11' "
        << "fill='#222' stroke='#fff' stroke-width='3' paint-order='stroke'>" << xmlText(reg.label) << "</text>\n";
    }
  }
  // A 5 m scale in the legend band.
  void scale(std::ostream& o, double y) const {
    o << "<line x1='" << W - 20 - 5 * ppm << "' y1='" << y << "' x2='" << W - 20 << "' y2='" << y << "' stroke='#000' stroke-width='3'/>"
      << "<text x='" << W - 20 - 2.5 * ppm << "' y='" << y - 5 << "' text-anchor='middle' font-family='DejaVu Sans, sans-serif' "
      << "font-size='11'>5 m</text>\n";
  }
  // The task's success test, in green: the goal point and its radius, the goal object, the goal region.
  void success(std::ostream& o, const Task& task) const {
    if (!task.success.goal) return;
    const SuccessSpec::Goal& g = *task.success.goal;
    const char* style = "fill='none' stroke='#2f9e44' stroke-width='2.5' stroke-dasharray='6 3'";
    if (g.point)
      o << "<circle cx='" << X(g.point->x()) << "' cy='" << Y(g.point->y()) << "' r='" << g.radius * ppm << "' " << style << "/>\n";
    if (g.object_footprint.size() >= 3) {
      o << "<polygon " << style << " points='";
      points(o, g.object_footprint);
      o << "'/>\n";
    }
    for (const NamedRegion& reg : s.regions)
      if (isGoalRegion(task.success, reg)) {
        o << "<polygon " << style << " points='";
        points(o, reg.polygon);
        o << "'/>\n";
      }
  }
};

struct LegendItem {
  std::string swatch;  // an SVG element drawn at (0, 0), 16 px wide
  std::string text;
};

// The legend band under the map: items in rows, as wide as the map.
double legend(std::ostream& o, const SvgMap& map, const std::vector<LegendItem>& items) {
  double x = 6, y = map.top + map.H + 18;
  for (const LegendItem& it : items) {
    const double w = 26 + 6.2 * static_cast<double>(it.text.size()) + 14;
    if (x + w > map.W - 130 && x > 6) {
      x = 6;
      y += 18;
    }
    o << "<g transform='translate(" << x << "," << y << ")'>" << it.swatch << "<text x='22' y='4' font-family='DejaVu Sans, sans-serif' "
      << "font-size='11'>" << xmlText(it.text) << "</text></g>\n";
    x += w;
  }
  return y + 14;
}

std::string pathSwatch(const std::string& colour, double width, const char* dash = nullptr) {
  return "<line x1='0' y1='0' x2='16' y2='0' stroke='" + colour + "' stroke-width='" + std::to_string(width) + "'" +
         (dash ? std::string(" stroke-dasharray='") + dash + "'" : std::string()) + "/>";
}

void cross(std::ostream& o, double x, double y, const char* colour) {
  o << "<path d='M" << x - 5 << "," << y - 5 << " L" << x + 5 << "," << y + 5 << " M" << x + 5 << "," << y - 5 << " L" << x - 5 << "," << y + 5
    << "' stroke='" << colour << "' stroke-width='2.5'/>\n";
}

constexpr const char* kSuccessSwatch = "<circle cx='8' cy='0' r='6' fill='none' stroke='#2f9e44' stroke-width='2' stroke-dasharray='4 2'/>";

// The whole SVG: the title band, the map's `body`, the legend band with `items` and the scale.
std::string framedSvg(const SvgMap& map, const std::string& title, const std::string& body, const std::vector<LegendItem>& items) {
  std::ostringstream legend_band;
  legend_band.precision(5);
  const double bottom = legend(legend_band, map, items);
  map.scale(legend_band, map.top + map.H + 18);
  std::ostringstream o;
  o.precision(5);
  o << "<svg xmlns='http://www.w3.org/2000/svg' width='" << map.W << "' height='" << bottom << "' viewBox='0 0 " << map.W << " " << bottom << "'>\n";
  o << "<rect width='100%' height='100%' fill='#fafafa'/>\n";
  o << "<text x='6' y='18' font-family='DejaVu Sans, sans-serif' font-size='13'>" << xmlText(title) << "</text>\n";
  o << body << legend_band.str() << "</svg>\n";
  return o.str();
}

constexpr const char* kRobotColour = "#1c3d8f";    // the robot's path: dark blue, far from the subject's magenta
constexpr const char* kSubjectColour = "#d6336c";

}  // namespace

// One SVG per episode: the scene in its colours with its labels, the success test, the start
// and the scenario's goal, the people's paths (the follow subject's in magenta), the moving
// objects' paths, the robot's path with a dot every 10 s, collisions, a title, a legend and a scale.
std::string episodeSvg(const Task& task, const EpisodeResult& r) {
  const Scene& s = task.scene;
  const SvgMap map{s};
  auto X = [&](double x) { return map.X(x); };
  auto Y = [&](double y) { return map.Y(y); };
  std::ostringstream body;
  body.precision(5);
  map.scene(body, task);
  map.success(body, task);
  const Scenario& scenario = task.scenarios.at(static_cast<std::size_t>(r.scenario - 1));
  if (scenario.goal) cross(body, X(scenario.goal->position.x()), Y(scenario.goal->position.y()), "#2f9e44");
  bool has_subject = false, has_others = false;
  for (const PersonTrack& p : r.record.people) {
    const bool is_subject = isFollowSubject(task.success, p.name, p.type);
    (is_subject ? has_subject : has_others) = true;
    body << "<polyline fill='none' stroke='" << (is_subject ? kSubjectColour : "#7d8a99") << "' stroke-width='" << (is_subject ? 2 : 1)
         << "'" << (is_subject ? " stroke-dasharray='5 3'" : "") << " stroke-opacity='0.85' points='";
    for (std::size_t i = 0; i < p.positions.size(); i += 5) body << X(p.positions[i].x()) << "," << Y(p.positions[i].y()) << " ";
    body << "'/>\n";
  }
  for (const ObjectTrack& ob : r.record.objects) {  // a moving object: its path, and where it ended
    const auto spec = std::find_if(s.dynamic_objects.begin(), s.dynamic_objects.end(), [&](const DynamicObjectSpec& d) { return d.name == ob.name; });
    if (spec == s.dynamic_objects.end() || ob.poses.empty()) continue;
    body << "<polyline fill='none' stroke='" << spec->color << "' stroke-width='2' stroke-dasharray='2 3' points='";
    for (std::size_t i = 0; i < ob.poses.size(); i += 5) body << X(ob.poses[i].position.x()) << "," << Y(ob.poses[i].position.y()) << " ";
    body << "'/>\n<polygon fill='" << spec->color << "' stroke='#222' stroke-width='1' points='";
    const Pose2& end = ob.poses.back();
    for (const Vec2& v : spec->footprint) {
      const Vec2 w = end.position + rotate(v, end.yaw);
      body << X(w.x()) << "," << Y(w.y()) << " ";
    }
    body << "'/>\n";
  }
  const std::size_t n = r.record.t.size();
  body << "<polyline fill='none' stroke='" << kRobotColour << "' stroke-width='3' stroke-linejoin='round' points='";
  for (std::size_t i = 0; i < n; ++i) body << X(r.record.robot[i].position.x()) << "," << Y(r.record.robot[i].position.y()) << " ";
  body << "'/>\n";
  for (std::size_t i = 100; i < n; i += 100)  // every 10 s
    body << "<circle cx='" << X(r.record.robot[i].position.x()) << "' cy='" << Y(r.record.robot[i].position.y())
         << "' r='3.5' fill='#fff' stroke='" << kRobotColour << "' stroke-width='2'/>\n";
  if (n > 0)
    body << "<circle cx='" << X(r.record.robot[0].position.x()) << "' cy='" << Y(r.record.robot[0].position.y()) << "' r='6' fill='#fff' stroke='"
         << kRobotColour << "' stroke-width='2.5'/>\n";
  for (const CollisionEvent& c : r.record.collisions) {
    const auto i = std::min(n - 1, static_cast<std::size_t>(std::lround(c.t / 0.1)));
    cross(body, X(r.record.robot[i].position.x()), Y(r.record.robot[i].position.y()), "#e03131");
  }
  map.labels(body);
  std::vector<LegendItem> items{{pathSwatch(kRobotColour, 3), "robot (○ start, ◦ every 10 s)"}};
  if (has_subject) items.push_back({pathSwatch(kSubjectColour, 2, "5 3"), "follow subject"});
  if (has_others) items.push_back({pathSwatch("#7d8a99", 1), "other people"});
  for (const DynamicObjectSpec& d : s.dynamic_objects) items.push_back({pathSwatch(d.color, 2, "2 3"), d.name + " (moving)"});
  if (task.success.goal) items.push_back({kSuccessSwatch, "success test"});
  if (scenario.goal) items.push_back({"<path d='M3,-5 L13,5 M13,-5 L3,5' stroke='#2f9e44' stroke-width='2.5'/>", "scenario goal"});
  if (!task.success.forbidden.empty()) items.push_back({pathSwatch("#c92a2a", 2), "forbidden region"});
  if (!r.record.collisions.empty()) items.push_back({"<path d='M3,-5 L13,5 M13,-5 L3,5' stroke='#e03131' stroke-width='2.5'/>", "collision"});
  const std::string title = (task.title.empty() ? task.name : task.title) + ", scenario " + std::to_string(r.scenario) + ", repeat " +
                            std::to_string(r.repeat) + ": " + (r.metrics.success ? "success" : "failure") + ", " +
                            std::to_string(r.metrics.collisions) + " collisions, " + r.end_reason + " at " +
                            std::to_string(std::lround(r.sim_time_s)) + " s";
  return framedSvg(map, title, body.str(), items);
}

// One overview SVG per task: every episode's robot path, one colour per method.
std::vector<Vec2> plottedPath(const EpisodeRecord& record) {
  auto mm = [](double v) { return std::round(v * 1000.0) / 1000.0; };
  std::vector<Vec2> out;
  for (std::size_t i = 0; i < record.robot.size(); i += 3)
    out.emplace_back(mm(record.robot[i].position.x()), mm(record.robot[i].position.y()));
  return out;
}

std::string overviewSvg(const Task& task, std::span<const PlottedRun> runs) {
  const SvgMap map{task.scene};
  auto X = [&](double x) { return map.X(x); };
  auto Y = [&](double y) { return map.Y(y); };
  const std::map<std::string, std::string> colour{{"modulator", "#d62728"}, {"vlm_nav", "#1f77b4"}, {"vlm_social_nav", "#2ca02c"},
                                                  {"sfm", "#7f7f7f"}};
  auto colourOf = [&](const std::string& m) {
    const auto known = colour.find(m);
    return known != colour.end() ? known->second : std::string(kOtherMethodColour);
  };
  std::ostringstream body;
  body.precision(5);
  map.scene(body, task);
  map.success(body, task);
  for (const DynamicObjectSpec& d : task.scene.dynamic_objects) {  // where a moving object goes
    body << "<polyline fill='none' stroke='" << d.color << "' stroke-width='2' stroke-dasharray='2 3' points='" << X(d.start.position.x()) << ","
         << Y(d.start.position.y()) << " ";
    for (const Waypoint& w : d.route) body << X(w.position.x()) << "," << Y(w.position.y()) << " ";
    body << "'/>\n";
  }
  std::vector<std::string> methods;  // the methods that ran, in the order they first appear
  for (const PlottedRun& run : runs) {
    if (std::find(methods.begin(), methods.end(), run.method) == methods.end()) methods.push_back(run.method);
    body << "<polyline fill='none' stroke='" << colourOf(run.method) << "' stroke-width='1.5' stroke-opacity='0.6' points='";
    for (const Vec2& p : run.path) body << X(p.x()) << "," << Y(p.y()) << " ";
    body << "'/>\n";
  }
  map.labels(body);
  std::vector<LegendItem> items;
  for (const std::string& m : methods) items.push_back({pathSwatch(colourOf(m), 2), m});
  if (task.success.goal) items.push_back({kSuccessSwatch, "success test"});
  for (const DynamicObjectSpec& d : task.scene.dynamic_objects) items.push_back({pathSwatch(d.color, 2, "2 3"), d.name + "'s route"});
  const std::string title = (task.title.empty() ? task.name : task.title) + ": every episode's path, by method (" +
                            std::to_string(runs.size()) + (runs.size() == 1 ? " episode)" : " episodes)");
  return framedSvg(map, title, body.str(), items);
}

}  // namespace lisn::sim
