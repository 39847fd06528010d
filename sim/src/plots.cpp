// SPDX-License-Identifier: Apache-2.0
// The SVG plots of a run: one per episode, one overview per task.
#include "lisn/sim/plots.hpp"

#include <algorithm>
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

// The scene drawn as SVG at 20 px/m (map y up, SVG y down): shared by the episode plots and
// the task overviews.
struct SvgMap {
  const Scene& s;
  double ppm = 20.0;
  double W = (s.bounds_max.x() - s.bounds_min.x()) * ppm, H = (s.bounds_max.y() - s.bounds_min.y()) * ppm;
  [[nodiscard]] double X(double x) const { return (x - s.bounds_min.x()) * ppm; }
  [[nodiscard]] double Y(double y) const { return (s.bounds_max.y() - y) * ppm; }
  void regions(std::ostream& o) const {
    for (const NamedRegion& reg : s.regions) {
      o << "<polygon fill='" << (reg.category == "patient" ? "#c4e2c8" : reg.category == "storage" ? "#f7e39a" : "#e6e0d2")
        << "' stroke='#aaa' stroke-width='0.5' points='";
      for (const Vec2& v : reg.polygon) o << X(v.x()) << "," << Y(v.y()) << " ";
      o << "'/>\n";
    }
  }
  void walls(std::ostream& o) const {
    for (const Wall& w : s.walls)
      o << "<line x1='" << X(w.a.x()) << "' y1='" << Y(w.a.y()) << "' x2='" << X(w.b.x()) << "' y2='" << Y(w.b.y())
        << "' stroke='#333' stroke-width='3'/>\n";
  }
};

}  // namespace

// One SVG per episode: regions, walls, the robot's path coloured by time, the pedestrians'
// paths, the follow subject, collisions.
std::string episodeSvg(const Task& task, const EpisodeResult& r) {
  const Scene& s = task.scene;
  const SvgMap map{s};
  const double W = map.W, H = map.H;
  auto X = [&](double x) { return map.X(x); };
  auto Y = [&](double y) { return map.Y(y); };
  std::ostringstream o;
  o.precision(5);
  o << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H << "' viewBox='0 0 " << W << " " << H << "'>\n";
  o << "<rect width='100%' height='100%' fill='#f4f1ea'/>\n";
  map.regions(o);
  for (const SceneObject& obj : s.objects) {
    o << "<polygon fill='" << obj.color << "' points='";
    for (const Vec2& v : obj.polygon) o << X(v.x()) << "," << Y(v.y()) << " ";
    o << "'/>\n";
  }
  map.walls(o);
  const std::string subject = task.success.follow ? task.success.follow->subject : "";
  for (const PersonTrack& p : r.record.people) {
    const bool is_subject = !subject.empty() && (p.name == subject || p.type == subject);
    o << "<polyline fill='none' stroke='" << (is_subject ? "#c0147a" : "#8899aa") << "' stroke-width='" << (is_subject ? 2 : 1)
      << "' stroke-opacity='0.8' points='";
    for (std::size_t i = 0; i < p.positions.size(); i += 5) o << X(p.positions[i].x()) << "," << Y(p.positions[i].y()) << " ";
    o << "'/>\n";
  }
  const std::size_t n = r.record.t.size();
  for (std::size_t i = 1; i < n; ++i) {  // the robot's path, blue (early) to red (late)
    const double f = static_cast<double>(i) / static_cast<double>(std::max<std::size_t>(1, n - 1));
    const int red = static_cast<int>(40 + 200 * f), blue = static_cast<int>(220 - 180 * f);
    o << "<line x1='" << X(r.record.robot[i - 1].position.x()) << "' y1='" << Y(r.record.robot[i - 1].position.y()) << "' x2='"
      << X(r.record.robot[i].position.x()) << "' y2='" << Y(r.record.robot[i].position.y()) << "' stroke='rgb(" << red << ",60,"
      << blue << ")' stroke-width='3'/>\n";
  }
  for (const CollisionEvent& c : r.record.collisions) {
    const auto i = std::min(n - 1, static_cast<std::size_t>(std::lround(c.t / 0.1)));
    o << "<circle cx='" << X(r.record.robot[i].position.x()) << "' cy='" << Y(r.record.robot[i].position.y())
      << "' r='7' fill='none' stroke='#e00' stroke-width='2'/>\n";
  }
  o << "<text x='6' y='16' font-family='sans-serif' font-size='13'>" << xmlText(task.name) << " scenario " << r.scenario << " repeat "
    << r.repeat << ": " << (r.metrics.success ? "success" : "failure") << ", " << r.metrics.collisions << " collisions</text>\n";
  o << "</svg>\n";
  return o.str();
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
  const double W = map.W, H = map.H;
  auto X = [&](double x) { return map.X(x); };
  auto Y = [&](double y) { return map.Y(y); };
  const std::map<std::string, std::string> colour{{"modulator", "#d62728"}, {"vlm_nav", "#1f77b4"}, {"vlm_social_nav", "#2ca02c"},
                                                  {"sfm", "#7f7f7f"}};
  std::ostringstream o;
  o.precision(5);
  o << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H + 24 << "'>\n";
  o << "<rect width='100%' height='100%' fill='#f4f1ea'/>\n";
  map.regions(o);
  map.walls(o);
  for (const PlottedRun& run : runs) {
    const auto known = colour.find(run.method);
    o << "<polyline fill='none' stroke='" << (known != colour.end() ? known->second : kOtherMethodColour)
      << "' stroke-width='1.5' stroke-opacity='0.6' points='";
    for (const Vec2& p : run.path) o << X(p.x()) << "," << Y(p.y()) << " ";
    o << "'/>\n";
  }
  double x = 6;
  for (const auto& [m, c] : colour) {
    o << "<text x='" << x << "' y='" << H + 17 << "' font-family='sans-serif' font-size='13' fill='" << c << "'>" << xmlText(m) << "</text>\n";
    x += 120;
  }
  o << "</svg>\n";
  return o.str();
}

}  // namespace lisn::sim
