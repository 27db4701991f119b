// aldmp plot: the demonstration against the rollout of its primitive (the panels of the
// paper's Fig. 1). This side reads, fits nothing, rolls out and computes the curves; the drawing
// is tools/aldmp_plot.py (matplotlib), run with the project's Python.
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>

#include "aldmp/error.hpp"
#include "aldmp/fit.hpp"
#include "aldmp/pose_io.hpp"
#include "aldmp/primitive_io.hpp"
#include "aldmp/rollout.hpp"
#include "cli_common.hpp"
#include "commands.hpp"
#include "pose_commands.hpp"

extern char** environ;

namespace aldmp::cli {
namespace {

// A private temporary folder, removed with everything in it.
class TemporaryFolder {
 public:
  TemporaryFolder() {
    const char* base = std::getenv("TMPDIR");
    std::string pattern = std::string(base && *base ? base : "/tmp") + "/aldmp-plot.XXXXXX";
    if (::mkdtemp(pattern.data()) == nullptr) {
      throw Error(pattern + ": cannot create a temporary folder (" + std::strerror(errno) + ")");
    }
    path_ = pattern;
  }
  ~TemporaryFolder() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  TemporaryFolder(const TemporaryFolder&) = delete;
  TemporaryFolder& operator=(const TemporaryFolder&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// Columns t, s/L, speed, pos_1..pos_d: what the drawing script reads.
std::string curves_csv(const Eigen::VectorXd& time, const Eigen::VectorXd& normalized_arc,
                       const Eigen::VectorXd& speed, const Eigen::MatrixXd& position) {
  std::string out = "t,s_over_L,speed";
  for (Eigen::Index j = 1; j <= position.cols(); ++j) out += ",pos_" + std::to_string(j);
  out += "\n";
  for (Eigen::Index k = 0; k < time.size(); ++k) {
    append_number(out, time[k]);
    out += ',';
    append_number(out, normalized_arc[k]);
    out += ',';
    append_number(out, speed[k]);
    for (Eigen::Index j = 0; j < position.cols(); ++j) {
      out += ',';
      append_number(out, position(k, j));
    }
    out += '\n';
  }
  return out;
}

std::string python_program() {
  const char* chosen = std::getenv("ALDMP_PYTHON");
  return chosen && *chosen ? chosen : ALDMP_DEFAULT_PYTHON;
}

// The drawing script: $ALDMP_PLOT_SCRIPT, else the source tree's, else the installed one
// (<prefix>/share/aldmp beside <prefix>/bin/aldmp, wherever the prefix was moved).
std::string plot_script() {
  const char* chosen = std::getenv("ALDMP_PLOT_SCRIPT");
  if (chosen && *chosen) return chosen;
  std::error_code ignored;
  if (std::filesystem::exists(ALDMP_SOURCE_PLOT_SCRIPT, ignored)) return ALDMP_SOURCE_PLOT_SCRIPT;
  const std::filesystem::path program = std::filesystem::read_symlink("/proc/self/exe", ignored);
  const std::filesystem::path installed =
      program.parent_path().parent_path() / ALDMP_INSTALLED_PLOT_SCRIPT;
  return installed.string();
}

void run_program(const std::vector<std::string>& command) {
  std::vector<char*> argv;
  for (const auto& word : command) argv.push_back(const_cast<char*>(word.c_str()));
  argv.push_back(nullptr);
  pid_t child = 0;
  const int spawned = ::posix_spawn(&child, argv[0], nullptr, nullptr, argv.data(), environ);
  if (spawned != 0) {
    throw Error("cannot run '" + command[0] + "' (" + std::strerror(spawned) +
                "); set ALDMP_PYTHON to a Python with matplotlib");
  }
  int status = 0;
  while (::waitpid(child, &status, 0) < 0) {
    if (errno != EINTR) throw Error("waiting for '" + command[0] + "' failed");
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw Error("'" + command[0] + " " + command[1] + "' failed (" +
                (WIFEXITED(status) ? "exit status " + std::to_string(WEXITSTATUS(status))
                                   : "signal " + std::to_string(WTERMSIG(status))) +
                "); no figure written");
  }
}

}  // namespace

const CommandSpec& plot_command() {
  static const CommandSpec spec = [] {
    CommandSpec c;
    c.name = "plot";
    c.synopsis = "DEMO.csv PRIM.yaml -o FIG.png [options]";
    c.summary = "Draw a demonstration against the rollout of a primitive (PNG, or PDF/SVG).";
    c.details =
        "Three panels: each degree of freedom over time, the path in the plane of the first two\n"
        "degrees of freedom, and the speed over normalized arc length s/L (in the primitive's\n"
        "metric). A pose primitive (its demonstration t,x,y,z,qw,qx,qy,qz): the 3-D path, the\n"
        "position and the orientation (quaternion components, angle to the goal) over time.\n"
        "Drawn by tools/aldmp_plot.py with the project's Python (env ALDMP_PYTHON\n"
        "overrides it, ALDMP_PLOT_SCRIPT the script).";
    c.options = {{"--output", "-o", "FIG.png", "output image (required; format from extension)"},
                 {"--title", "", "TEXT", "figure title (default: the primitive's name and kind)"},
                 {"--quiet", "-q", "", "print nothing on stdout"}};
    append(c.options, csv_option_specs());
    append(c.options, rollout_option_specs());
    c.min_positional = 2;
    c.max_positional = 2;
    return c;
  }();
  return spec;
}

namespace {

void draw(const std::vector<std::string>& arguments, const std::string& output, bool quiet) {
  std::vector<std::string> command{python_program(), plot_script()};
  command.insert(command.end(), arguments.begin(), arguments.end());
  run_program(command);
  std::error_code ignored;
  const auto size = std::filesystem::file_size(output, ignored);
  if (ignored || size == 0) throw Error(output + ": the plot script wrote no figure");
  if (!quiet) std::cout << output << ": " << size << " bytes\n";
}

std::string default_title(const std::string& name, const std::string& path, Kind kind,
                          int basis_count) {
  return (name.empty() ? file_stem(path) : name) + " (" + std::string(to_string(kind)) +
         ", N = " + std::to_string(basis_count) + ")";
}

int plot_pose(const Arguments& args, const PosePrimitive& primitive, const std::string& output) {
  const std::string& demo_path = args.positional()[0];
  const std::string& primitive_path = args.positional()[1];
  const PoseDemonstration demo = read_pose_input(demo_path, args);
  const PoseRollout run =
      checked_pose_rollout(primitive, pose_rollout_options(args), primitive_path);
  const TemporaryFolder folder;
  const std::string demo_curves = folder.path() + "/demonstration.csv";
  const std::string run_curves = folder.path() + "/rollout.csv";
  write_file_atomically(demo_curves, pose_demonstration_csv(demo));
  write_file_atomically(run_curves, pose_trajectory_csv(run));
  const std::string title = args.text("--title").value_or(
      default_title(primitive.name(), primitive_path, primitive.kind(), primitive.basis_count()) +
      ", pose");
  draw({"--pose", "--demonstration", demo_curves, "--rollout", run_curves, "--output", output,
        "--title=" + title},
       output, args.has("--quiet"));
  return 0;
}

}  // namespace

int run_plot(const Arguments& args) {
  const auto output = args.text("--output");
  if (!output) throw UsageError("no output: give -o FIG.png");
  const RolloutOptions options = rollout_options(args);  // usage errors before any file is read
  const std::string& demo_path = args.positional()[0];
  const std::string& primitive_path = args.positional()[1];
  AnyPrimitive loaded = load_any_primitive(primitive_path);
  if (const auto* pose = std::get_if<PosePrimitive>(&loaded))
    return plot_pose(args, *pose, *output);
  const Demonstration demo = read_csv(demo_path, csv_options(args));
  const Primitive primitive = std::get<Primitive>(std::move(loaded));
  check_rollout_dofs(options, primitive);
  if (demo.dofs() != primitive.dofs()) {
    throw Error(demo_path + ": " + std::to_string(demo.dofs()) + " degrees of freedom, but " +
                primitive_path + " has " + std::to_string(primitive.dofs()));
  }
  const Eigen::VectorXd metric = primitive.data().metric.size()
                                     ? primitive.data().metric
                                     : Eigen::VectorXd::Ones(primitive.dofs());
  FitOptions arc_options;
  arc_options.kind = primitive.kind();
  arc_options.metric = metric;
  const ArcLengthSamples arc = arc_length_samples(demo, arc_options);
  const Trajectory run = checked_rollout(primitive, options, primitive_path);

  // The executed speed |ydot| in the same metric, and its arc length by the trapezoidal rule.
  const Eigen::VectorXd run_speed =
      (run.velocity.array().square().rowwise() * metric.transpose().array())
          .rowwise()
          .sum()
          .sqrt()
          .matrix();
  Eigen::VectorXd run_arc = Eigen::VectorXd::Zero(run.samples());
  for (int k = 1; k < run.samples(); ++k) {
    run_arc[k] =
        run_arc[k - 1] + 0.5 * (run_speed[k] + run_speed[k - 1]) * (run.time[k] - run.time[k - 1]);
  }
  const Eigen::VectorXd demo_time = demo.time.array() - demo.time[0];

  const TemporaryFolder folder;
  const std::string demo_curves = folder.path() + "/demonstration.csv";
  const std::string run_curves = folder.path() + "/rollout.csv";
  write_file_atomically(
      demo_curves, curves_csv(demo_time, arc.arc_length / arc.length, arc.speed, demo.positions));
  write_file_atomically(run_curves,
                        curves_csv(run.time, run_arc / arc.length, run_speed, run.position));
  std::string names;
  for (const auto& name : demo.names) names += (names.empty() ? "" : ",") + name;
  const std::string title = args.text("--title").value_or(
      default_title(primitive.name(), primitive_path, primitive.kind(), primitive.basis_count()));
  draw({"--demonstration", demo_curves, "--rollout", run_curves, "--output", *output,
        "--names=" + names, "--title=" + title},
       *output, args.has("--quiet"));
  return 0;
}

}  // namespace aldmp::cli
