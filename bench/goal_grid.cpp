// Issue 25's measurements (docs/benchmarks.md, "New goals"): demonstrations fitted with each
// spatial scaling and rolled out to a grid of new goals (0.1x to 3x the demonstrated offset,
// turned -180..180 degrees in the plane of the motion and out of it). A report, not a speed
// benchmark. Usage: aldmp_goal_grid [DATA_DIR]
#include <algorithm>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "aldmp/error.hpp"
#include "aldmp/fit.hpp"
#include "aldmp/rollout.hpp"
#include "aldmp/spatial_scaling.hpp"
#include "goal_grid.hpp"

namespace {

using namespace aldmp;

struct Cell {
  bool refused = false;
  std::string note;
  double worst_backwards = 0.0;  // % of the new offset
  double worst_rms = 0.0;        // from the similarity-transformed own rollout, % of its length
  int goals = 0;
};

Trajectory rollout_to(const Primitive& p, const Eigen::VectorXd& goal) {
  RolloutOptions options;
  options.goal = goal;
  return rollout(p, options);
}

Cell measure(const Demonstration& demo, Kind kind, ForcingScaling scaling) {
  Cell cell;
  FitOptions options;
  options.kind = kind;
  options.scaling = scaling;
  std::optional<Primitive> fitted;
  try {
    fitted.emplace(fit(demo, options));
  } catch (const Error&) {
    cell.refused = true;
    return cell;
  }
  const Primitive& p = *fitted;
  const Trajectory own = rollout(p);
  const goal_grid::Frame frame = goal_grid::frame_of(own.position);
  for (const goal_grid::Goal& g :
       goal_grid::goals(p.data().start, p.data().goal, frame, goal_grid::default_ratios())) {
    const Trajectory run = rollout_to(p, g.goal);
    const Eigen::MatrixXd expected = goal_grid::transformed(p, own, p.data().start, g.goal);
    cell.worst_backwards = std::max(
        cell.worst_backwards, 100.0 * goal_grid::backwards(run.position, p.data().start, g.goal));
    cell.worst_rms =
        std::max(cell.worst_rms, 100.0 * goal_grid::rms_difference(run.position, expected) /
                                     goal_grid::path_length(expected));
    if (run.scaling_note != ScalingNote::kExact && run.scaling_note != ScalingNote::kOpposite) {
      cell.note = std::string(to_string(run.scaling_note));
    }
    ++cell.goals;
  }
  return cell;
}

std::string percent(double value) {
  char text[32];
  std::snprintf(text, sizeof text, value < 0.01 ? "%.1e" : "%.3g", value);
  return text;
}

void grid_table(const std::vector<Demonstration>& demos) {
  std::printf(
      "| demonstration | kind | goals | fixed: backwards / RMS | goal-offset: backwards / RMS "
      "| similarity: backwards / RMS |\n|---|---|---|---|---|---|\n");
  for (const Demonstration& demo : demos) {
    for (const Kind kind : {Kind::kAlDmp, Kind::kDmp}) {
      std::string row = "| " + demo.source + " | " + std::string(to_string(kind)) + " | ";
      int goals = 0;
      std::string cells;
      for (const ForcingScaling scaling :
           {ForcingScaling::kFixed, ForcingScaling::kGoalOffset, ForcingScaling::kSimilarity}) {
        const Cell c = measure(demo, kind, scaling);
        goals = std::max(goals, c.goals);
        cells += c.refused ? " refused |"
                           : " " + percent(c.worst_backwards) + " % / " + percent(c.worst_rms) +
                                 " %" + (c.note.empty() ? "" : " (" + c.note + ")") + " |";
      }
      std::printf("%s%d |%s\n", row.c_str(), goals, cells.c_str());
      std::fflush(stdout);
    }
  }
}

// The issue's table: the 2-D reach to four goals; backwards and RMS from the turned
// demonstration, in % of the new offset.
void issue_table() {
  const Demonstration demo = goal_grid::bump_reach(2);
  std::printf(
      "| new goal | kind | fixed: backwards / RMS | similarity: backwards / RMS |\n"
      "|---|---|---|---|\n");
  const std::vector<Eigen::Vector2d> goals{{0.3, 0.0}, {-0.2, 0.0}, {0.0, 1.0}, {0.7, 0.7}};
  for (const Eigen::Vector2d& goal : goals) {
    for (const Kind kind : {Kind::kAlDmp, Kind::kDmp}) {
      char where[48];
      std::snprintf(where, sizeof where, "(%g, %g)", goal.x(), goal.y());
      std::string row = "| " + std::string(where) + " | " + std::string(to_string(kind)) + " |";
      for (const ForcingScaling scaling : {ForcingScaling::kFixed, ForcingScaling::kSimilarity}) {
        FitOptions options;
        options.kind = kind;
        options.scaling = scaling;
        const Primitive p = fit(demo, options);
        const Trajectory own = rollout(p);
        const Trajectory run = rollout_to(p, goal);
        const Eigen::MatrixXd turned = goal_grid::transformed(p, own, p.data().start, goal);
        const double offset = (goal - p.data().start).norm();
        row += " " + percent(100.0 * goal_grid::backwards(run.position, p.data().start, goal)) +
               " % / " + percent(100.0 * goal_grid::rms_difference(run.position, turned) / offset) +
               " % |";
      }
      std::printf("%s\n", row.c_str());
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  const std::string data = argc > 1 ? argv[1] : "data";
  try {
    issue_table();
    std::printf("\n");
    std::vector<Demonstration> demos{goal_grid::bump_reach(2), goal_grid::bump_reach(3)};
    for (const char* name : {"curve2d", "pause2d", "fig1_slow", "viapoint3d", "arm7"}) {
      Demonstration demo = read_csv(data + "/" + name + ".csv");
      demo.source = std::string(name) + ".csv";
      demos.push_back(demo);
    }
    for (const Demonstration& demo : goal_grid::lasa_like()) demos.push_back(demo);
    grid_table(demos);
  } catch (const Error& e) {
    std::fprintf(stderr, "aldmp_goal_grid: %s\n", e.what());
    return 1;
  }
  return 0;
}
