// End-to-end tests of the `aldmp` program: the real binary, spawned in a fresh folder per
// test, its exit code, stdout, stderr and files checked.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "aldmp/generalize.hpp"
#include "aldmp/pose_io.hpp"
#include "aldmp/primitive_io.hpp"
#include "aldmp/rollout.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;

const std::string kData = ALDMP_DATA_DIR;

struct Result {
  int code = -1;
  std::string out;
  std::string err;
};

std::string slurp(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  std::stringstream buffer;
  buffer << file.rdbuf();
  return buffer.str();
}

std::vector<std::string> split(const std::string& text, char separator) {
  std::vector<std::string> items;
  std::string item;
  std::istringstream stream(text);
  while (std::getline(stream, item, separator)) items.push_back(item);
  return items;
}

std::vector<std::vector<double>> read_table(const fs::path& path, std::string* header) {
  std::istringstream lines(slurp(path));
  std::string line;
  std::getline(lines, *header);
  std::vector<std::vector<double>> rows;
  while (std::getline(lines, line)) {
    std::vector<double> row;
    for (const auto& cell : split(line, ',')) row.push_back(std::strtod(cell.c_str(), nullptr));
    rows.push_back(std::move(row));
  }
  return rows;
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "aldmp-cli-test.XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    root_ = pattern;
    work_ = root_ / "work";
    fs::create_directory(work_);
  }
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(root_, ignored);
  }

  fs::path at(const std::string& name) const { return work_ / name; }
  std::string file(const std::string& name) const { return at(name).string(); }

  void write(const std::string& name, const std::string& contents) const {
    std::ofstream(at(name), std::ios::binary) << contents;
  }

  // The names in the work folder (to check that nothing else was left behind).
  std::set<std::string> listing() const {
    std::set<std::string> names;
    for (const auto& entry : fs::directory_iterator(work_)) {
      names.insert(entry.path().filename().string());
    }
    return names;
  }

  // Runs the aldmp binary in the work folder; `environment` entries ("NAME=value") are added to
  // ours.
  Result run(const std::vector<std::string>& arguments,
             const std::vector<std::string>& environment = {}) const {
    std::vector<std::string> words = {ALDMP_CLI};
    words.insert(words.end(), arguments.begin(), arguments.end());
    std::vector<char*> argv;
    for (auto& word : words) argv.push_back(word.data());
    argv.push_back(nullptr);
    std::vector<std::string> variables = environment;
    for (char** entry = environ; *entry != nullptr; ++entry) variables.emplace_back(*entry);
    std::vector<char*> envp;
    for (auto& variable : variables) envp.push_back(variable.data());
    envp.push_back(nullptr);

    const std::string out = (root_ / "stdout.txt").string();
    const std::string err = (root_ / "stderr.txt").string();
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    // Relative paths in the arguments are in the work folder.
    posix_spawn_file_actions_addchdir_np(&actions, work_.c_str());
    pid_t child = 0;
    Result result;
    const int spawned = ::posix_spawn(&child, argv[0], &actions, nullptr, argv.data(), envp.data());
    posix_spawn_file_actions_destroy(&actions);
    if (spawned != 0) {
      ADD_FAILURE() << "cannot spawn " << argv[0];
      return result;
    }
    int status = 0;
    ::waitpid(child, &status, 0);
    result.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    result.out = slurp(out);
    result.err = slurp(err);
    return result;
  }

  fs::path root_;
  fs::path work_;
};

// The number after `key` in `text` (e.g. the percentage in "spatial 1e-05 (0.0006% of L)").
double number_after(const std::string& text, const std::string& key) {
  const auto at = text.find(key);
  if (at == std::string::npos) return NAN;
  return std::strtod(text.c_str() + at + key.size(), nullptr);
}

TEST_F(Cli, FitWritesALoadablePrimitiveAndSummarizesTheReproduction) {
  const Result r = run({"fit", kData + "/curve2d.csv", "-o", file("curve2d.yaml")});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_NE(r.out.find("al-dmp, 2001 samples, 2 dofs, N = 30"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("T = 2 s"), std::string::npos) << r.out;
  // A clean synthetic demonstration: reproduced within 0.1 % of L in space, 1 % in time.
  const double spatial_percent = number_after(r.out, "spatial ");
  EXPECT_GT(spatial_percent, 0.0);
  EXPECT_LT(number_after(r.out.substr(r.out.find("spatial")), "("), 0.1) << r.out;
  EXPECT_LT(number_after(r.out.substr(r.out.find("temporal")), "("), 1.0) << r.out;

  const aldmp::Primitive primitive = aldmp::load_primitive(file("curve2d.yaml"));
  EXPECT_EQ(primitive.name(), "curve2d");
  EXPECT_EQ(primitive.kind(), aldmp::Kind::kAlDmp);
  EXPECT_EQ(primitive.dofs(), 2);
  EXPECT_EQ(primitive.basis_count(), 30);
  EXPECT_EQ(listing(), std::set<std::string>{"curve2d.yaml"});  // no temporary left
}

TEST_F(Cli, FitOptionsReachThePrimitive) {
  const Result r =
      run({"fit", kData + "/viapoint3d.csv", "-o", file("v.yaml"), "--kind", "dmp", "--basis=12",
           "--alpha-z", "40", "--beta-z", "10", "--alpha-x", "3", "--name", "via", "--no-assess"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.find("RMS"), std::string::npos) << "--no-assess still assessed: " << r.out;
  const aldmp::Primitive primitive = aldmp::load_primitive(file("v.yaml"));
  EXPECT_EQ(primitive.kind(), aldmp::Kind::kDmp);
  EXPECT_EQ(primitive.basis_count(), 12);
  EXPECT_EQ(primitive.name(), "via");
  EXPECT_EQ(primitive.gains(), (aldmp::Gains{40.0, 10.0, 3.0}));

  const Result picked = run({"fit", kData + "/viapoint3d.csv", "-o", file("xz.yaml"), "--columns",
                             "x,z", "--metric", "1,4", "--smooth", "0.02", "-q"});
  ASSERT_EQ(picked.code, 0) << picked.err;
  EXPECT_EQ(picked.out, "");
  const aldmp::Primitive xz = aldmp::load_primitive(file("xz.yaml"));
  EXPECT_EQ(xz.dofs(), 2);
  EXPECT_EQ(xz.data().metric, Eigen::Vector2d(1.0, 4.0));
}

TEST_F(Cli, FitReadsOtherCsvLayouts) {
  // Time in milliseconds in the last column.
  std::string csv = "# a comment\nx,y,stamp_ms\n";
  for (int k = 0; k <= 100; ++k) {
    const double u = k / 100.0;
    csv += std::to_string(u) + "," + std::to_string(u * u) + "," + std::to_string(10 * k) + "\n";
  }
  write("ms.csv", csv);
  const Result r = run({"fit", file("ms.csv"), "-o", file("ms.yaml"), "--time-column", "2",
                        "--time-scale", "1e-3", "--no-assess"});
  ASSERT_EQ(r.code, 0) << r.err;
  const aldmp::Primitive primitive = aldmp::load_primitive(file("ms.yaml"));
  EXPECT_EQ(primitive.dofs(), 2);
  EXPECT_NEAR(primitive.duration(), 1.0, 1e-12);
}

TEST_F(Cli, RolloutWritesTheStepperSetpointsAndReachesTheGoal) {
  ASSERT_EQ(run({"fit", kData + "/curve2d.csv", "-o", file("p.yaml"), "--no-assess"}).code, 0);
  const Result r = run({"rollout", file("p.yaml"), "-o", file("run.csv")});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("finished"), std::string::npos) << r.out;
  std::string header;
  const auto rows = read_table(at("run.csv"), &header);
  EXPECT_EQ(header, "t,phase,s,sdot,pos_1,pos_2,vel_1,vel_2,acc_1,acc_2");
  ASSERT_GT(rows.size(), 2000u);
  for (const auto& row : rows) ASSERT_EQ(row.size(), 10u);

  const aldmp::Primitive primitive = aldmp::load_primitive(file("p.yaml"));
  const double length = primitive.length();
  EXPECT_DOUBLE_EQ(rows[0][0], 0.0);
  EXPECT_DOUBLE_EQ(rows[0][4], primitive.data().start[0]);
  EXPECT_NEAR(rows[1][0], 1e-3, 1e-15);  // 1 kHz
  const auto& last = rows.back();
  EXPECT_LT(std::hypot(last[4] - primitive.data().goal[0], last[5] - primitive.data().goal[1]),
            1e-3 * length);

  // The same numbers as the library's rollout (17 digits read back exactly).
  const aldmp::Trajectory reference = aldmp::rollout(primitive);
  ASSERT_EQ(static_cast<int>(rows.size()), reference.samples());
  const int k = reference.samples() / 2;
  EXPECT_EQ(rows[k][1], reference.phase[k]);
  EXPECT_EQ(rows[k][5], reference.position(k, 1));
  EXPECT_EQ(rows[k][7], reference.velocity(k, 1));
  EXPECT_EQ(rows[k][9], reference.acceleration(k, 1));
}

TEST_F(Cli, RolloutTakesANewGoalRateAndSpeed) {
  ASSERT_EQ(run({"fit", kData + "/fig1_slow.csv", "-o", file("p.yaml"), "--no-assess"}).code, 0);
  const Result r = run({"rollout", file("p.yaml"), "-o", file("run.csv"), "--rate", "500", "--goal",
                        "-2.5,1.5", "--speed-scale", "2", "--integrator", "cvode"});
  ASSERT_EQ(r.code, 0) << r.err;
  std::string header;
  const auto rows = read_table(at("run.csv"), &header);
  ASSERT_GT(rows.size(), 10u);
  EXPECT_NEAR(rows[1][0], 2e-3, 1e-15);  // 500 Hz
  const double length = aldmp::load_primitive(file("p.yaml")).length();
  EXPECT_LT(std::hypot(rows.back()[4] + 2.5, rows.back()[5] - 1.5), 1e-3 * length);
  // Twice the speed: the demonstrated path (T = 1.06 s) ends well before T.
  EXPECT_LT(number_after(r.out, "path end at t = "), 0.75) << r.out;
}

TEST_F(Cli, FeaturesAreTheYamlWeightsOneRowPerPrimitive) {
  const Result fitted = run({"fit", kData + "/fig1_slow.csv", kData + "/fig1_fast.csv",
                             kData + "/pause2d.csv", "--out-dir", file("prims"), "--basis", "20"});
  ASSERT_EQ(fitted.code, 0) << fitted.err;
  const std::vector<std::string> names = {"fig1_slow", "fig1_fast", "pause2d"};
  std::vector<std::string> inputs = {"features"};
  for (const auto& name : names) inputs.push_back(file("prims/" + name + ".yaml"));
  inputs.insert(inputs.end(), {"-o", file("features.csv")});
  const Result r = run(inputs);
  ASSERT_EQ(r.code, 0) << r.err;

  std::istringstream lines(slurp(at("features.csv")));
  std::string line;
  std::getline(lines, line);
  const auto header = split(line, ',');
  ASSERT_EQ(header.size(), 1u + 2 * 20);
  EXPECT_EQ(header[0], "name");
  EXPECT_EQ(header[1], "w_1_1");
  EXPECT_EQ(header[20], "w_1_20");
  EXPECT_EQ(header[21], "w_2_1");
  std::size_t row = 0;
  for (; std::getline(lines, line); ++row) {
    ASSERT_LT(row, names.size());
    const auto cells = split(line, ',');
    ASSERT_EQ(cells.size(), header.size());
    EXPECT_EQ(cells[0], names[row]);
    const aldmp::Primitive p = aldmp::load_primitive(file("prims/" + names[row] + ".yaml"));
    for (int j = 0; j < 2; ++j) {
      for (int i = 0; i < 20; ++i) {
        EXPECT_EQ(std::strtod(cells[1 + 20 * j + i].c_str(), nullptr), p.data().weights(j, i))
            << names[row] << " w_" << j + 1 << "_" << i + 1;
      }
    }
  }
  EXPECT_EQ(row, names.size());
}

TEST_F(Cli, FeaturesRejectPrimitivesOfAnotherShape) {
  ASSERT_EQ(run({"fit", kData + "/fig1_fast.csv", "-o", file("a.yaml"), "--no-assess"}).code, 0);
  ASSERT_EQ(
      run({"fit", kData + "/fig1_fast.csv", "-o", file("b.yaml"), "--no-assess", "--basis", "25"})
          .code,
      0);
  const Result r = run({"features", file("a.yaml"), file("b.yaml"), "-o", file("f.csv")});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err.rfind("aldmp features: " + file("b.yaml") + ": 2 dofs and 25 basis", 0), 0u)
      << r.err;
  EXPECT_EQ(listing(), (std::set<std::string>{"a.yaml", "b.yaml"}));
}

TEST_F(Cli, InspectSummarizesAValidFileAndRejectsAnInvalidOne) {
  ASSERT_EQ(run({"fit", kData + "/arm7.csv", "-o", file("arm.yaml"), "--no-assess"}).code, 0);
  const Result r = run({"inspect", file("arm.yaml")});
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* expected : {"name:      arm7", "kind:      al-dmp", "dofs:      7", "N = 30",
                               "alpha_z = 48", "scaling:   similarity", "T = 3 s"}) {
    EXPECT_NE(r.out.find(expected), std::string::npos) << expected << " not in\n" << r.out;
  }
  std::string text = slurp(at("arm.yaml"));
  const auto gain = text.find("alpha_z: 48");
  ASSERT_NE(gain, std::string::npos);
  write("bad.yaml", text.replace(gain, 11, "alpha_z: -4"));
  const Result bad = run({"inspect", file("bad.yaml")});
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.err.find("bad.yaml"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("alpha_z"), std::string::npos) << bad.err;
  EXPECT_EQ(bad.out, "");
}

// issue 9: a primitive whose own rollout is absurd is refused like an invalid file.
TEST_F(Cli, InspectPrintsTheEnvelopeAndRefusesAnImplausiblePrimitive) {
  ASSERT_EQ(run({"fit", kData + "/curve2d.csv", "-o", file("curve.yaml"), "--no-assess"}).code, 0);
  const Result r = run({"inspect", file("curve.yaml")});
  ASSERT_EQ(r.code, 0) << r.err;
  // curve2d runs from (0.6, 0) to (-0.4, -0.3) through y = 0.66 (data/generate.py).
  for (const char* expected : {"envelope:  rollout at speed 1", "  dof 0: position [-0.40",
                               "  dof 1: position [-0.30", "peak |v| ", "peak |a| "}) {
    EXPECT_NE(r.out.find(expected), std::string::npos) << expected << " not in\n" << r.out;
  }
  const std::string text = slurp(at("curve.yaml"));
  const auto weights = text.find("weights:\n  - [");
  ASSERT_NE(weights, std::string::npos);
  const auto first = weights + std::string("weights:\n  - [").size();
  const auto comma = text.find(',', first);
  for (const char* weight : {"1e308", "1e6"}) {
    std::string absurd = text;
    absurd.replace(first, comma - first, weight);
    write("absurd.yaml", absurd);
    const Result bad = run({"inspect", file("absurd.yaml")});
    EXPECT_EQ(bad.code, 1) << weight;
    EXPECT_EQ(bad.out, "") << weight;
    EXPECT_EQ(bad.err.rfind("aldmp inspect: " + file("absurd.yaml") + ": ", 0), 0u) << bad.err;
    EXPECT_NE(bad.err.find("'curve2d'"), std::string::npos) << bad.err;
    if (std::string(weight) == "1e6") {
      EXPECT_NE(bad.err.find("position of DOF 0 reaches"), std::string::npos) << bad.err;
    } else {  // the state overflows: a non-finite value, or a step the Stepper reports failed
      EXPECT_TRUE(bad.err.find(" is inf at t = ") != std::string::npos ||
                  bad.err.find("step failed at t = ") != std::string::npos)
          << bad.err;
    }
  }
  std::string slow = text;
  const auto duration = slow.find("duration: 2");
  ASSERT_NE(duration, std::string::npos);
  slow.replace(duration, 11, "duration: 1e300");
  write("slow.yaml", slow);
  const Result bad = run({"inspect", file("slow.yaml")});
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.err.find("slow.yaml:14: duration: 1e300 s is outside [0.001, 100000] s"),
            std::string::npos)
      << bad.err;
}

TEST_F(Cli, PlotWritesAPng) {
  ASSERT_EQ(run({"fit", kData + "/fig1_fast.csv", "-o", file("p.yaml"), "--no-assess"}).code, 0);
  const Result r = run({"plot", kData + "/fig1_fast.csv", file("p.yaml"), "-o", file("fig.png")});
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string png = slurp(at("fig.png"));
  ASSERT_GT(png.size(), 10000u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(listing(), (std::set<std::string>{"p.yaml", "fig.png"}));
}

TEST_F(Cli, PlotFailureLeavesNoFigure) {
  ASSERT_EQ(run({"fit", kData + "/fig1_fast.csv", "-o", file("p.yaml"), "--no-assess"}).code, 0);
  const Result r = run({"plot", kData + "/fig1_fast.csv", file("p.yaml"), "-o", file("fig.png")},
                       {"ALDMP_PYTHON=/bin/false"});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("aldmp plot: '/bin/false"), std::string::npos) << r.err;
  EXPECT_EQ(listing(), std::set<std::string>{"p.yaml"});
  const Result wrong = run({"plot", kData + "/arm7.csv", file("p.yaml"), "-o", file("fig.png")});
  EXPECT_EQ(wrong.code, 1);
  EXPECT_NE(wrong.err.find("7 degrees of freedom"), std::string::npos) << wrong.err;
}

// Bad demonstrations: exit 1, one line naming the file, line and column, no output.
struct BadInput {
  const char* label;
  const char* csv;    // nullptr: the file does not exist
  const char* where;  // right after "aldmp fit: <path>": ":line: column N (name)" or ":"
  const char* what;   // in the rest of the message
};

void PrintTo(const BadInput& bad, std::ostream* out) { *out << bad.label; }

class CliBadInput : public Cli, public ::testing::WithParamInterface<BadInput> {};

TEST_P(CliBadInput, FitFailsWithFileLineAndColumnAndWritesNothing) {
  const BadInput& bad = GetParam();
  if (bad.csv) write("demo.csv", bad.csv);
  write("old.yaml", "untouched");
  const std::set<std::string> before = listing();
  const Result r = run({"fit", file("demo.csv"), "-o", file("out.yaml")});
  EXPECT_EQ(r.code, 1) << r.err;
  const std::string prefix = "aldmp fit: " + file("demo.csv") + bad.where;
  EXPECT_EQ(r.err.rfind(prefix, 0), 0u) << r.err << "does not start with " << prefix;
  EXPECT_NE(r.err.find(bad.what, prefix.size()), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "one line: " << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(listing(), before);

  // Over an existing file: the old contents stay.
  const Result over = run({"fit", file("demo.csv"), "-o", file("old.yaml")});
  EXPECT_EQ(over.code, 1);
  EXPECT_EQ(slurp(at("old.yaml")), "untouched");
  EXPECT_EQ(listing(), before);
}

INSTANTIATE_TEST_SUITE_P(
    Csv, CliBadInput,
    ::testing::Values(BadInput{"missing", nullptr, ": cannot open", "No such file or directory"},
                      BadInput{"empty", "# only a comment\n\n", ":", "no header row"},
                      BadInput{"no_header", "0,1,2\n0.1,1,2\n0.2,1,2\n0.3,1,3\n", ":1:", "header"},
                      BadInput{"non_numeric", "t,a,b\n0,0,0\n0.1,x,1\n0.2,1,2\n",
                               ":3: column 2 (a)", "'x' is not a number"},
                      BadInput{"nan", "t,a,b\n# c\n0,0,0\n0.1,0.5,1\n0.2,nan,2\n0.3,1,3\n",
                               ":5: column 2 (a)", "'nan' is not finite"},
                      BadInput{"time_not_increasing", "t,a,b\n0,0,0\n0.1,1,1\n0.1,2,2\n0.3,3,3\n",
                               ":4: column 1 (t)", "does not increase"},
                      BadInput{"too_few_rows", "t,a,b\n0,0,0\n0.1,1,1\n", ":", "at least 3"},
                      BadInput{"ragged", "t,a,b\n0,0,0\n0.1,1,1\n0.2,2\n0.3,3,3\n",
                               ":4:", "2 columns, the header has 3"},
                      BadInput{"not_moving", "t,a,b\n0,1,1\n0.1,1,1\n0.2,1,1\n", ":",
                               "the demonstration does not move"}),
    [](const ::testing::TestParamInfo<BadInput>& case_info) {
      return std::string(case_info.param.label);
    });

TEST_F(Cli, FitIntoAMissingFolderLeavesNothing) {
  const Result r = run({"fit", kData + "/fig1_fast.csv", "-o", file("no/such/dir/p.yaml")});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err.rfind("aldmp fit: " + file("no/such/dir/p.yaml") + ": cannot create", 0), 0u)
      << r.err;
  EXPECT_TRUE(listing().empty());
}

TEST_F(Cli, BatchWritesTheGoodFilesAndNamesTheBrokenOne) {
  write("broken.csv", "t,a,b\n0,0,0\n0.1,1,1\n0.2,oops,2\n0.3,3,3\n");
  const std::vector<std::string> good = {"fig1_fast", "viapoint3d", "pause2d", "curve2d"};
  std::vector<std::string> args = {"fit"};
  for (const auto& name : good) args.push_back(kData + "/" + name + ".csv");
  args.insert(args.begin() + 3, file("broken.csv"));
  args.insert(args.end(), {"--out-dir", file("out"), "--jobs", "2"});
  const Result r = run(args);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("aldmp fit: " + file("broken.csv") + ":4: column 2 (a): 'oops'"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("1 of 5 files failed: " + file("broken.csv")), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("fitted 4 of 5 files"), std::string::npos) << r.out;
  std::set<std::string> written;
  for (const auto& entry : fs::directory_iterator(at("out"))) {
    written.insert(entry.path().filename().string());
  }
  EXPECT_EQ(written, (std::set<std::string>{"fig1_fast.yaml", "viapoint3d.yaml", "pause2d.yaml",
                                            "curve2d.yaml"}));
  // A batch fits exactly what a single call fits.
  ASSERT_EQ(run({"fit", kData + "/pause2d.csv", "-o", file("single.yaml"), "-q"}).code, 0);
  EXPECT_EQ(slurp(at("out/pause2d.yaml")), slurp(at("single.yaml")));
}

TEST_F(Cli, QuietBatchOnAPipePrintsNothingAndVerbosePrintsEveryFile) {
  const Result quiet = run(
      {"fit", kData + "/fig1_fast.csv", kData + "/fig1_slow.csv", "--out-dir", file("out"), "-q"});
  EXPECT_EQ(quiet.code, 0) << quiet.err;
  EXPECT_EQ(quiet.out, "");
  EXPECT_EQ(quiet.err, "");  // no progress bar: stderr is not a terminal
  const Result verbose = run({"fit", kData + "/fig1_fast.csv", kData + "/fig1_slow.csv",
                              "--out-dir", file("out"), "-v", "--assess"});
  EXPECT_EQ(verbose.code, 0) << verbose.err;
  EXPECT_NE(verbose.out.find("fig1_fast.yaml: al-dmp, 535 samples"), std::string::npos);
  EXPECT_NE(verbose.out.find("fig1_slow.yaml: al-dmp, 1059 samples"), std::string::npos);
  EXPECT_NE(verbose.out.find("largest spatial RMS error"), std::string::npos) << verbose.out;
  EXPECT_EQ(verbose.err, "");
}

struct Usage {
  const char* label;
  std::vector<std::string> args;
  const char* expected;  // in stderr
};

void PrintTo(const Usage& usage, std::ostream* out) { *out << usage.label; }

class CliUsage : public Cli, public ::testing::WithParamInterface<Usage> {};

TEST_P(CliUsage, ExitsTwoWithTheReason) {
  std::vector<std::string> args;
  for (const auto& word : GetParam().args) {
    args.push_back(word.rfind("@", 0) == 0 ? kData + "/" + word.substr(1) : word);
  }
  const Result r = run(args);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find(GetParam().expected), std::string::npos) << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_TRUE(listing().empty());
}

INSTANTIATE_TEST_SUITE_P(
    Args, CliUsage,
    ::testing::Values(
        Usage{"no_command", {}, "usage: aldmp <command>"},
        Usage{"unknown_command", {"frobnicate"}, "aldmp: unknown command 'frobnicate'"},
        Usage{"unknown_option",
              {"fit", "@curve2d.csv", "-o", "x.yaml", "--bases", "3"},
              "aldmp fit: unknown option '--bases'"},
        Usage{"no_output", {"fit", "@curve2d.csv"}, "no output: give -o PRIM.yaml"},
        Usage{"no_input", {"fit", "-o", "x.yaml"}, "expected at least 1 input"},
        Usage{"missing_value", {"fit", "@curve2d.csv", "-o"}, "option --output needs a value"},
        Usage{"two_inputs_one_output",
              {"fit", "@curve2d.csv", "@arm7.csv", "-o", "x.yaml"},
              "-o takes one input, got 2"},
        Usage{"both_outputs",
              {"fit", "@curve2d.csv", "-o", "x.yaml", "--out-dir", "d"},
              "either -o FILE or --out-dir DIR"},
        Usage{"same_stem",
              {"fit", "@curve2d.csv", "@../data/curve2d.csv", "--out-dir", "d"},
              "would both write d/curve2d.yaml"},
        Usage{"bad_integer",
              {"fit", "@curve2d.csv", "-o", "x.yaml", "--basis", "ten"},
              "option --basis: 'ten' is not an integer"},
        Usage{"small_basis",
              {"fit", "@curve2d.csv", "-o", "x.yaml", "--basis", "1"},
              "option --basis: '1' is not an integer in [2, 500]"},
        Usage{"bad_kind",
              {"fit", "@curve2d.csv", "-o", "x.yaml", "--kind", "promp"},
              "option --kind: 'promp' is not al-dmp or dmp"},
        Usage{"bad_scaling",
              {"fit", "@curve2d.csv", "-o", "x.yaml", "--scaling", "auto"},
              "option --scaling: 'auto' is not fixed, goal-offset or similarity"},
        Usage{"negative_gain",
              {"fit", "@curve2d.csv", "-o", "x.yaml", "--alpha-z", "-1"},
              "option --alpha-z: must be positive, got '-1'"},
        Usage{"bad_list",
              {"fit", "@curve2d.csv", "-o", "x.yaml", "--metric", "1,x"},
              "option --metric: item 2 'x' of '1,x' is not a finite number"},
        Usage{"flag_with_value",
              {"fit", "@curve2d.csv", "-o", "x.yaml", "--quiet=yes"},
              "option --quiet takes no value"},
        Usage{"jobs_zero",
              {"fit", "@curve2d.csv", "--out-dir", "d", "--jobs", "0"},
              "option --jobs: '0' is not an integer in [1, 256]"},
        Usage{"name_in_batch",
              {"fit", "@curve2d.csv", "@arm7.csv", "--out-dir", "d", "--name", "n"},
              "option --name needs a single input"},
        Usage{"rollout_rate",
              {"rollout", "@x.yaml", "-o", "r.csv", "--rate", "0"},
              "option --rate: must be in [1, 10000], got '0'"},
        // The bounds of docs/cli.md ("Bounds"), refused before any file is read.
        Usage{"basis_huge",
              {"fit", "@curve2d.csv", "-o", "x.yaml", "--basis", "20000"},
              "option --basis: '20000' is not an integer in [2, 500]"},
        Usage{"rate_huge",
              {"rollout", "@x.yaml", "-o", "r.csv", "--rate", "1e6"},
              "option --rate: must be in [1, 10000], got '1e6'"},
        Usage{"speed_scale_tiny",
              {"rollout", "@x.yaml", "-o", "r.csv", "--speed-scale", "1e-300"},
              "option --speed-scale: must be in [0.001, 1000], got '1e-300'"},
        Usage{"max_time_huge",
              {"rollout", "@x.yaml", "-o", "r.csv", "--max-time", "1e300"},
              "option --max-time: must be in (0, 100000], got '1e300'"},
        Usage{"goal_huge",
              {"rollout", "@x.yaml", "-o", "r.csv", "--goal", "1e300,0"},
              "option --goal: item 1 of '1e300,0' exceeds 1e+06 in magnitude"},
        Usage{"smooth_word",
              {"fit", "@curve2d.csv", "-o", "x.yaml", "--smooth", "strong"},
              "option --smooth: 'strong' is not a finite number"},
        Usage{"smooth_huge",
              {"fit", "@curve2d.csv", "-o", "x.yaml", "--smooth", "1e9"},
              "option --smooth: must be in [0, 60], got '1e9'"},
        Usage{"gain_huge",
              {"fit", "@curve2d.csv", "-o", "x.yaml", "--alpha-z", "1e300"},
              "option --alpha-z: must be in (0, 10000], got '1e300'"},
        Usage{"phase_gain_huge",
              {"fit", "@curve2d.csv", "-o", "x.yaml", "--alpha-x", "1e3"},
              "option --alpha-x: must be in (0, 100], got '1e3'"},
        Usage{"time_scale_tiny",
              {"fit", "@curve2d.csv", "-o", "x.yaml", "--time-scale", "1e-300"},
              "option --time-scale: must be in [1e-09, 1000], got '1e-300'"},
        Usage{"rollout_integrator",
              {"rollout", "@x.yaml", "-o", "r.csv", "--integrator", "rk4"},
              "option --integrator: 'rk4' is not erk or cvode"},
        Usage{"inspect_two", {"inspect", "a.yaml", "b.yaml"}, "expected 1 input file(s), got 2"},
        Usage{"plot_one", {"plot", "@curve2d.csv", "-o", "f.png"}, "expected at least 2 input"},
        Usage{"features_no_output", {"features", "a.yaml"}, "no output: give -o FEATURES.csv"}),
    [](const ::testing::TestParamInfo<Usage>& case_info) {
      return std::string(case_info.param.label);
    });

TEST_F(Cli, EveryCommandHasHelp) {
  const Result top = run({"--help"});
  EXPECT_EQ(top.code, 0);
  for (const char* command :
       {"fit", "features", "rollout", "inspect", "plot", "library", "generalize"}) {
    EXPECT_NE(top.out.find(std::string("  ") + command + " "), std::string::npos) << command;
    const Result r = run({command, "--help"});
    EXPECT_EQ(r.code, 0) << command;
    EXPECT_EQ(r.out.rfind(std::string("usage: aldmp ") + command, 0), 0u) << r.out;
    EXPECT_NE(r.out.find("-h, --help"), std::string::npos) << r.out;
  }
}

TEST_F(Cli, RolloutRejectsAGoalOfTheWrongSize) {
  ASSERT_EQ(run({"fit", kData + "/fig1_fast.csv", "-o", file("p.yaml"), "--no-assess"}).code, 0);
  const Result r = run({"rollout", file("p.yaml"), "-o", file("r.csv"), "--goal", "1,2,3"});
  EXPECT_EQ(r.code, 2) << "a usage error";
  EXPECT_EQ(
      r.err.rfind(
          "aldmp rollout: option --goal: 3 values, the primitive has 2 degrees of freedom\n", 0),
      0u)
      << r.err;
  EXPECT_EQ(listing(), std::set<std::string>{"p.yaml"});
}

TEST_F(Cli, NegativeNumbersAreValuesNotOptions) {
  ASSERT_EQ(run({"fit", kData + "/curve2d.csv", "-o", file("p.yaml"), "--no-assess"}).code, 0);
  const Result r = run({"rollout", file("p.yaml"), "-o", file("r.csv"), "--goal", "-0.3,-0.2"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("final |y - g| = "), std::string::npos) << r.out;
  std::string header;
  const auto rows = read_table(file("r.csv"), &header);
  EXPECT_NEAR(rows.back()[4], -0.3, 1e-4);
  EXPECT_NEAR(rows.back()[5], -0.2, 1e-4);
  const Result basis = run({"fit", kData + "/curve2d.csv", "-o", file("q.yaml"), "--basis", "-3"});
  EXPECT_EQ(basis.code, 2);
  EXPECT_NE(basis.err.find("option --basis: '-3' is not an integer"), std::string::npos)
      << basis.err;
#if ALDMP_CLI_HAS_LCM
  const Result sent = run({"send", "goal", "-0.3,-0.2", "--no-wait", "--lcm-url", "memq://"});
  EXPECT_EQ(sent.code, 0) << sent.err;
  EXPECT_EQ(sent.out, "sent #1 goal\n");
  const Result seek = run({"send", "seek", "-0.5", "--no-wait", "--lcm-url", "memq://"});
  EXPECT_EQ(seek.code, 0) << "a negative phase is sent (the daemon refuses it)" << seek.err;
#endif
}

#if ALDMP_CLI_HAS_LCM
// `aldmp send --pose` checks a pose as aldmpd does before it opens LCM (tests/daemon/
// test_pose_cli.cpp shows that nothing reaches the channel); a good one is sent.
TEST_F(Cli, SendPoseChecksTheSevenValuesBeforeSending) {
  const std::vector<std::pair<std::vector<std::string>, std::string>> bad{
      {{"goal", "0,0,0,1,0.1,0,0"},
       "goal: '0,0,0,1,0.1,0,0': the quaternion qw,qx,qy,qz has |q| = 1.004987562"},
      {{"goal", "--goal=0,0,0,1,0,0"},
       "--goal: '0,0,0,1,0,0' has 6 value(s); a pose is 7: x,y,z,qw,qx,qy,qz"},
      {{"start", "reach", "--start=0,0,0,0,0,0,0"},
       "--start: '0,0,0,0,0,0,0': the quaternion qw,qx,qy,qz has |q| = 0"},
      {{"start", "reach", "--goal=0,0,inf,1,0,0,0"}, "--goal: 'inf' is not a finite number"},
      {{"goal", "1,2,3,x,0,0,0"}, "goal: 'x' is not a finite number"},
      {{"start", "reach", "--query=1"}, "--query does not apply with --pose"},
  };
  for (const auto& [words, expected] : bad) {
    std::vector<std::string> args{"send"};
    args.insert(args.end(), words.begin(), words.end());
    for (const char* word : {"--pose", "--no-wait", "--lcm-url", "memq://"})
      args.emplace_back(word);
    const Result r = run(args);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_EQ(r.err.rfind("aldmp send: " + expected, 0), 0u) << r.err;
    EXPECT_EQ(r.out, "") << "nothing sent";
  }
  // Within 1e-3 of unit is sent (aldmpd normalizes it), negative values too.
  const Result goal = run({"send", "goal", "-0.1,0.2,-0.3,0.9995,0,0,0", "--pose", "--no-wait",
                           "--lcm-url", "memq://"});
  EXPECT_EQ(goal.code, 0) << goal.err;
  EXPECT_EQ(goal.out, "sent #1 goal (pose)\n");
  const Result start = run({"send", "start", "reach", "--pose", "--goal", "-0.1,0.2,-0.3,0,0,0,-1",
                            "--no-wait", "--lcm-url", "memq://"});
  EXPECT_EQ(start.code, 0) << start.err;
  EXPECT_EQ(start.out, "sent #1 start reach (pose)\n");
}
#endif

TEST_F(Cli, AFileThatCannotBeOpenedSaysWhy) {
  const Result r = run({"library", file("missing.csv"), "-o", file("library.yaml")});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("missing.csv: cannot open (No such file or directory)"), std::string::npos)
      << r.err;
}

// A family of 2-DOF reaches whose shape depends on a query (a, b), as CSV text.
std::string family_csv(double a, double b) {
  std::string text = "t,x,y\n";
  for (int k = 0; k <= 300; ++k) {
    const double t = k / 200.0;
    const double v = t / 1.5;
    const double u = v * v * v * (10 - 15 * v + 6 * v * v);
    text += std::to_string(t) + "," + std::to_string(u + a * std::sin(M_PI * u)) + "," +
            std::to_string(b * std::sin(2 * M_PI * u) + 0.3 * u * u) + "\n";
  }
  return text;
}

class CliGeneralize : public Cli {
 protected:
  // Four primitives at the corners of [0.1, 0.3] x [0, 0.2] and their library.
  void make_library(const std::string& kind) {
    std::vector<std::string> fit_args = {"fit"};
    std::string queries = "primitive,a,b\n";
    int i = 0;
    for (double a : {0.1, 0.3}) {
      for (double b : {0.0, 0.2}) {
        const std::string name = "d" + std::to_string(i++);
        write(name + ".csv", family_csv(a, b));
        fit_args.push_back(name + ".csv");
        queries += "prims/" + name + ".yaml," + std::to_string(a) + "," + std::to_string(b) + "\n";
      }
    }
    for (const char* extra : {"--out-dir", "prims", "--kind", kind.c_str(), "-q"})
      fit_args.push_back(extra);
    ASSERT_EQ(run(fit_args).code, 0);
    write("queries.csv", queries);
    const Result library = run({"library", "queries.csv", "-o", "prims/library.yaml"});
    ASSERT_EQ(library.code, 0) << library.err;
    EXPECT_NE(library.out.find("4 primitives, queries of dimension 2"), std::string::npos)
        << library.out;
  }
};

TEST_F(CliGeneralize, GeneralizesLikeTheLibraryAndRefusesExtrapolation) {
  make_library("al-dmp");
  const Result r = run({"generalize", "--library", "prims/library.yaml", "--query", "0.2,0.1", "-o",
                        "new.yaml", "--speed-from", "1"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("al-dmp for query 0.2, 0.1 from 4 primitives"), std::string::npos) << r.out;
  // The same as the library's Generalizer in-process, bit for bit.
  aldmp::GeneralizerOptions options;
  options.speed_from = 1;
  const aldmp::Generalizer generalizer(aldmp::load_library(file("prims/library.yaml")), options);
  EXPECT_TRUE(aldmp::load_primitive(file("new.yaml")) ==
              generalizer.generalize(Eigen::Vector2d(0.2, 0.1), "new"));

  const Result outside = run(
      {"generalize", "--library", "prims/library.yaml", "--query", "0.6,0.1", "-o", "far.yaml"});
  EXPECT_EQ(outside.code, 1);
  EXPECT_NE(outside.err.find("outside the library's span"), std::string::npos) << outside.err;
  EXPECT_FALSE(fs::exists(at("far.yaml")));
  EXPECT_EQ(run({"generalize", "--library", "prims/library.yaml", "--query", "0.35,0.1", "-o",
                 "far.yaml", "--allow-extrapolation"})
                .code,
            0);
  const Result wrong =
      run({"generalize", "--library", "prims/library.yaml", "--query", "0.2", "-o", "w.yaml"});
  EXPECT_EQ(wrong.code, 1);
  EXPECT_NE(wrong.err.find("the query has 1 values, the library's 2"), std::string::npos)
      << wrong.err;
  EXPECT_EQ(run({"generalize", "--library", "prims/library.yaml", "-o", "w.yaml"}).code, 2);
  EXPECT_FALSE(fs::exists(at("w.yaml")));
}

TEST_F(CliGeneralize, RefusesMixedLibrariesAndBadTables) {
  make_library("dmp");
  EXPECT_EQ(run({"generalize", "--library", "prims/library.yaml", "--query", "0.2,0.1", "-o",
                 "n.yaml", "--speed-from", "0"})
                .code,
            2);  // a DMP has no speed profile
  ASSERT_EQ(run({"fit", kData + "/viapoint3d.csv", "-o", "prims/three.yaml", "--kind", "dmp",
                 "--no-assess"})
                .code,
            0);
  write("mixed.csv", "primitive,a,b\nprims/d0.yaml,0.1,0\nprims/three.yaml,0.3,0.2\n");
  const Result mixed = run({"library", "mixed.csv", "-o", "mixed.yaml"});
  EXPECT_EQ(mixed.code, 1);
  EXPECT_NE(mixed.err.find("prims/three.yaml: 3 degrees of freedom"), std::string::npos)
      << mixed.err;
  EXPECT_FALSE(fs::exists(at("mixed.yaml")));
  write("bad.csv", "primitive,a,b\nprims/d0.yaml,0.1,zero\n");
  const Result bad = run({"library", "bad.csv", "-o", "bad.yaml"});
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.err.find("bad.csv:2: column 3 (b): 'zero' is not a finite number"),
            std::string::npos)
      << bad.err;
  EXPECT_FALSE(fs::exists(at("bad.yaml")));
}

}  // namespace

namespace {

TEST_F(Cli, FeaturesRejectPrimitivesOfAnotherKind) {
  ASSERT_EQ(run({"fit", kData + "/fig1_fast.csv", "-o", file("a.yaml"), "--no-assess"}).code, 0);
  ASSERT_EQ(
      run({"fit", kData + "/fig1_fast.csv", "-o", file("b.yaml"), "--no-assess", "--kind", "dmp"})
          .code,
      0);
  const Result r = run({"features", file("a.yaml"), file("b.yaml"), "-o", file("f.csv")});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("kind, basis, gains or scaling differ"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(at("f.csv")));
}

TEST_F(Cli, BundledShortFlagsAreRefusedNotHalfRead) {
  const Result r = run({"fit", kData + "/curve2d.csv", "-o", file("p.yaml"), "-vq"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown option '-vq'"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(at("p.yaml")));
}

// With a metric the summary reports L as the primitive defines it.
TEST_F(Cli, FitSummaryReportsLInTheMetric) {
  const Result r = run({"fit", kData + "/curve2d.csv", "-o", file("p.yaml"), "--metric", "1,100"});
  ASSERT_EQ(r.code, 0) << r.err;
  const double length = aldmp::load_primitive(file("p.yaml")).length();
  EXPECT_NEAR(number_after(r.out, "L = "), length, 1e-4 * length) << r.out;
}

TEST_F(Cli, CsvMessagesNameTheColumnAndTheProblem) {
  write("dup.csv", "t,x,x\n0,1,2\n1,2,3\n2,3,4\n");
  const Result dup = run({"fit", "dup.csv", "-o", "p.yaml"});
  EXPECT_EQ(dup.code, 1);
  EXPECT_NE(dup.err.find("dup.csv:1: columns 2 and 3 are both named 'x'"), std::string::npos)
      << dup.err;
  write("tiny.csv", "t,x\n0,1\n1,1e-400\n2,3\n");
  const Result tiny = run({"fit", "tiny.csv", "-o", "p.yaml"});
  EXPECT_EQ(tiny.code, 1);
  EXPECT_NE(tiny.err.find("tiny.csv:3: column 2 (x): '1e-400' is out of the range of a double"),
            std::string::npos)
      << tiny.err;
  EXPECT_FALSE(fs::exists(at("p.yaml")));
}

// Issue 12: the default fit of a noisy recording smooths by itself and says what it chose;
// with smoothing off it warns and names the option.
TEST_F(Cli, NoisyRecordingIsSmoothedByDefaultAndOffWarns) {
  const Result automatic =
      run({"fit", kData + "/noisy/loops_noise05.csv", "-o", file("a.yaml"), "--no-assess"});
  ASSERT_EQ(automatic.code, 0) << automatic.err;
  EXPECT_NE(automatic.out.find("smoothing auto: sigma 28.8 ms"), std::string::npos)
      << automatic.out;
  EXPECT_EQ(automatic.err, "");
  const Result off = run({"fit", kData + "/noisy/loops_noise05.csv", "-o", file("b.yaml"),
                          "--no-assess", "--smooth", "0"});
  ASSERT_EQ(off.code, 0) << off.err;
  EXPECT_NE(off.out.find("smoothing sigma 0 (off)"), std::string::npos) << off.out;
  EXPECT_NE(off.err.find("aldmp fit: warning: "), std::string::npos) << off.err;
  EXPECT_NE(off.err.find("still inflates the path"), std::string::npos) << off.err;
  EXPECT_NE(off.err.find("--smooth"), std::string::npos) << off.err;
  const Result clean = run({"fit", kData + "/curve2d.csv", "-o", file("c.yaml"), "--no-assess"});
  EXPECT_NE(clean.out.find("smoothing auto: sigma 0 (off)"), std::string::npos) << clean.out;
  EXPECT_EQ(clean.err, "");
}

// Time stamps in milliseconds and DOFs in different units: a warning naming the option.
TEST_F(Cli, UnitsWarningsNameTheOption) {
  std::ifstream in(kData + "/curve2d.csv");
  std::string line;
  std::string ms = "t,q1,q2\n";
  std::string mixed = "t,q1,q2\n";
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 't') continue;
    std::istringstream cells(line);
    double t = 0, a = 0, b = 0;
    char comma = 0;
    cells >> t >> comma >> a >> comma >> b;
    ms += std::to_string(t * 1e3) + "," + std::to_string(a) + "," + std::to_string(b) + "\n";
    mixed += std::to_string(t) + "," + std::to_string(a) + "," + std::to_string(b * 1e3) + "\n";
  }
  write("ms.csv", ms);
  write("mixed.csv", mixed);
  const Result r = run({"fit", "ms.csv", "-o", "ms.yaml", "--no-assess"});
  EXPECT_NE(r.err.find("time stamps look like milliseconds"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--time-scale 1e-3"), std::string::npos) << r.err;
  const Result scaled =
      run({"fit", "ms.csv", "-o", "ms.yaml", "--no-assess", "--time-scale", "1e-3"});
  EXPECT_EQ(scaled.err.find("milliseconds"), std::string::npos) << scaled.err;
  const Result m = run({"fit", "mixed.csv", "-o", "mixed.yaml", "--no-assess"});
  EXPECT_NE(m.err.find("weigh them with --metric"), std::string::npos) << m.err;
  const Result weighed =
      run({"fit", "mixed.csv", "-o", "mixed.yaml", "--no-assess", "--metric", "1,1e-6"});
  EXPECT_EQ(weighed.err.find("--metric"), std::string::npos) << weighed.err;
}

// Extreme primitive files and rollouts are refused quickly, naming the file and what to change;
// nothing is written.
TEST_F(Cli, ExtremeRolloutsAreRefusedQuickly) {
  ASSERT_EQ(run({"fit", kData + "/curve2d.csv", "-o", file("p.yaml"), "--no-assess"}).code, 0);
  const auto start = std::chrono::steady_clock::now();
  const Result cap =
      run({"rollout", file("p.yaml"), "-o", file("r.csv"), "--rate", "10000", "--max-time", "1e5"});
  EXPECT_EQ(cap.code, 1);
  EXPECT_NE(cap.err.find("p.yaml: a rollout of up to 100000 s at 10000 Hz is 1e+09 samples"),
            std::string::npos)
      << cap.err;
  EXPECT_NE(cap.err.find("lower --rate or --max-time"), std::string::npos) << cap.err;
  std::string text = slurp(file("p.yaml"));
  text.replace(text.find("duration: "), std::string("duration: ").size(), "duration: 1e300 #");
  write("long.yaml", text);
  const Result duration = run({"rollout", file("long.yaml"), "-o", file("r.csv")});
  EXPECT_EQ(duration.code, 1);
  EXPECT_NE(duration.err.find("long.yaml:14: duration: 1e300 s is outside [0.001, 100000] s"),
            std::string::npos)
      << duration.err;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 1.0);
  EXPECT_FALSE(fs::exists(at("r.csv")));
}

// A batch killed with temporaries pending (SIGKILL) cannot remove them; the next batch into the
// folder removes those of processes that no longer run and keeps those of running ones.
TEST_F(Cli, BatchSweepsTemporariesOfKilledRuns) {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ::waitpid(child, nullptr, 0);  // a pid that no longer runs
  fs::create_directory(at("out"));
  const std::string stale = ".curve2d.yaml.aldmp-tmp-" + std::to_string(child) + "-AbCdEf";
  const std::string live = ".arm7.yaml.aldmp-tmp-" + std::to_string(::getpid()) + "-AbCdEf";
  write("out/" + stale, "partial");
  write("out/" + live, "partial");
  const Result r =
      run({"fit", kData + "/curve2d.csv", kData + "/arm7.csv", "--out-dir", file("out"), "-q"});
  ASSERT_EQ(r.code, 0) << r.err;
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(at("out")))
    names.insert(entry.path().filename().string());
  EXPECT_EQ(names, (std::set<std::string>{"curve2d.yaml", "arm7.yaml", live}));
}

// A real kill: SIGKILL while a batch of 300 fits runs (its temporaries are pending until all
// fits are done), then the same batch again: every output complete, no temporary left.
TEST_F(Cli, KilledBatchLeavesNothingAfterTheNextRun) {
  std::vector<std::string> arguments = {ALDMP_CLI, "fit"};
  fs::create_directory(at("in"));
  for (int i = 0; i < 300; ++i) {
    const std::string input = file("in/d" + std::to_string(i) + ".csv");
    fs::copy_file(kData + "/curve2d.csv", input);
    arguments.push_back(input);
  }
  arguments.insert(arguments.end(), {"--out-dir", file("out"), "-q", "--jobs", "2"});
  std::vector<char*> argv;
  for (auto& word : arguments) argv.push_back(word.data());
  argv.push_back(nullptr);
  pid_t child = 0;
  ASSERT_EQ(::posix_spawn(&child, argv[0], nullptr, nullptr, argv.data(), environ), 0);
  // Kill once temporaries exist (or after 5 s, if the batch was faster than the polling).
  const auto temporaries = [&] {
    int count = 0;
    std::error_code error;
    for (const auto& entry : fs::directory_iterator(at("out"), error)) {
      count += entry.path().filename().string().find(".aldmp-tmp-") != std::string::npos;
    }
    return count;
  };
  for (int poll = 0; poll < 5000 && temporaries() < 20; ++poll) ::usleep(1000);
  ::kill(child, SIGKILL);
  ::waitpid(child, nullptr, 0);
  RecordProperty("temporaries_left_by_the_kill", temporaries());
  std::vector<std::string> again(arguments.begin() + 1, arguments.end());
  const Result r = run(again);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(temporaries(), 0);
  int outputs = 0;
  for (const auto& entry : fs::directory_iterator(at("out"))) {
    outputs += entry.path().extension() == ".yaml";
    EXPECT_EQ(slurp(entry.path().string()).rfind("# aldmp movement primitive", 0), 0u)
        << entry.path();
  }
  EXPECT_EQ(outputs, 300);
}

// An outlier of 1e6 in a recording (one glitched cell) is refused naming the file, the sample
// and the value, nothing written. A recording in ms read as seconds
// (T = 2000 s) is assessed at a coarser rate, not for 13 s.
TEST_F(Cli, ImplausibleFitIsRefusedAndLongOnesStayQuick) {
  std::string text = slurp(kData + "/noisy/hook_noise05.csv");
  const auto row = text.find("\n2.372972973,");
  ASSERT_NE(row, std::string::npos);
  const auto comma = text.find(',', row + 1);
  text.replace(comma + 1, text.find(',', comma + 1) - comma - 1, "1e6");
  write("outlier.csv", text);
  const Result r = run({"fit", "outlier.csv", "-o", "o.yaml"});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("outlier.csv: sample "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("= 1e+06: a spike against its neighbours"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(at("o.yaml")));
  const auto start = std::chrono::steady_clock::now();
  const Result slow = run({"fit", kData + "/curve2d.csv", "-o", "s.yaml", "--time-scale", "1000"});
  EXPECT_EQ(slow.code, 0) << slow.err;
  EXPECT_NE(slow.out.find("(rollout at 50 Hz)"), std::string::npos) << slow.out;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 3.0);
}

// A CSV file as its header and rows of numbers (comment lines dropped).
struct Table {
  std::string header;
  std::vector<std::vector<double>> rows;
};

Table read_csv_table(const std::string& path) {
  Table table;
  std::istringstream lines(slurp(path));
  std::string line;
  while (std::getline(lines, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (table.header.empty()) {
      table.header = line;
      continue;
    }
    std::vector<double> row;
    for (const auto& cell : split(line, ',')) row.push_back(std::strtod(cell.c_str(), nullptr));
    table.rows.push_back(std::move(row));
  }
  return table;
}

std::string csv_text(const Table& table) {
  std::string text = table.header + "\n";
  char cell[40];
  for (const auto& row : table.rows) {
    for (std::size_t c = 0; c < row.size(); ++c) {
      std::snprintf(cell, sizeof cell, "%s%.17g", c > 0 ? "," : "", row[c]);
      text += cell;
    }
    text += "\n";
  }
  return text;
}

// Issue 24, part 5: fit writes only what load accepts. Mutated recordings (the bundled noisy
// hook and curve2d, scaled, offset, re-timed, widened, thinned, glitched, or fitted without
// smoothing or with extreme options): either `aldmp fit` refuses in one line that names the
// input, and writes nothing, or `aldmp inspect` (the loader and the plausibility check aldmpd
// runs at load) accepts what it wrote. The issue's cases are refused, naming the bound.
TEST_F(Cli, FitWritesOnlyWhatLoadAccepts) {
  const Table hook = read_csv_table(kData + "/noisy/hook_noise05.csv");
  const Table curve = read_csv_table(kData + "/curve2d.csv");
  struct Mutation {
    std::string label;
    Table table;
    std::vector<std::string> options;
    const char* refusal = nullptr;  // must be refused with this in the message (else either way)
  };
  const auto mapped = [](Table table, const std::function<void(std::vector<double>&)>& change) {
    for (auto& row : table.rows) change(row);
    return table;
  };
  std::vector<Mutation> mutations = {
      {"positions 1e150", mapped(hook, [](auto& r) { r[1] *= 1e150; }), {}, "is beyond +-1e+06"},
      {"offset 2e6", mapped(hook, [](auto& r) { r[1] += 2e6; }), {}, "is beyond +-1e+06"},
      {"offset 9e5", mapped(curve, [](auto& r) { r[1] += 9e5; }), {}},
      {"microseconds", mapped(hook, [](auto& r) { r[0] *= 1e6; }), {}, "outside [0.001, 100000] s"},
      {"milliseconds", mapped(curve, [](auto& r) { r[0] *= 1e3; }), {}},
      {"0.1 ms long", mapped(hook, [](auto& r) { r[0] *= 1e-4; }), {}, "outside [0.001, 100000]"},
      {"noise, smoothing off", hook, {"--smooth", "0"}},
      {"q1 x 1e5", mapped(curve, [](auto& r) { r[1] *= 1e5; }), {}},
      {"constant q2", mapped(curve, [](auto& r) { r[2] = 0.25; }), {}},
      {"basis 500", curve, {"--basis", "500"}},
      {"stiff gains", curve, {"--alpha-z", "10000", "--beta-z", "2500"}},
      {"fast phase", hook, {"--alpha-x", "50"}},
      {"arc-phase timing", hook, {"--timing", "arc-phase"}},
      {"dmp", hook, {"--kind", "dmp", "--smooth", "0"}},
  };
  Table wide;  // 5 rows of 9,999 columns: refused before the rows are read
  wide.header = "t";
  for (int c = 1; c < 10000; ++c) wide.header += ",c" + std::to_string(c);
  for (int k = 0; k < 5; ++k) {
    wide.rows.emplace_back(10000, 0.001 * k * k);
    wide.rows.back()[0] = 0.1 * k;
  }
  mutations.push_back({"9999 columns", wide, {}, "at most 64"});
  Table thin = curve;  // every 100th row
  thin.rows.clear();
  for (std::size_t k = 0; k < curve.rows.size(); k += 100) thin.rows.push_back(curve.rows[k]);
  mutations.push_back({"every 100th row", thin, {}});
  std::mt19937 generator(24);
  for (int glitch = 0; glitch < 6; ++glitch) {
    Table glitched = hook;
    const std::size_t row = generator() % glitched.rows.size();
    glitched.rows[row][1 + generator() % 2] *= std::pow(10.0, 1 + generator() % 8);
    mutations.push_back({"glitch " + std::to_string(glitch), glitched, {}});
  }
  int refused = 0;
  for (const Mutation& m : mutations) {
    write("m.csv", csv_text(m.table));
    fs::remove(at("m.yaml"));
    std::vector<std::string> arguments = {"fit", "m.csv", "-o", "m.yaml"};
    arguments.insert(arguments.end(), m.options.begin(), m.options.end());
    const auto start = std::chrono::steady_clock::now();
    const Result r = run(arguments);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (r.code == 0) {
      EXPECT_EQ(m.refusal, nullptr) << m.label << ": fitted, not refused";
      const Result inspected = run({"inspect", "m.yaml"});
      EXPECT_EQ(inspected.code, 0) << m.label << ": fit wrote what load refuses: " << inspected.err;
      continue;
    }
    ++refused;
    EXPECT_EQ(r.code, 1) << m.label << ": " << r.err;
    EXPECT_EQ(r.err.rfind("aldmp fit: m.csv", 0), 0u) << m.label << ": " << r.err;
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << m.label << ": one line: " << r.err;
    EXPECT_FALSE(fs::exists(at("m.yaml"))) << m.label;
    if (m.refusal) {
      EXPECT_NE(r.err.find(m.refusal), std::string::npos) << m.label << ": " << r.err;
      // Before the work: 0.09 s release (the 9,999-column fit took 7.6 s), 1.3 s under ASan.
#if defined(__SANITIZE_ADDRESS__)
      constexpr double kRefusedWithin = 5.0;
#else
      constexpr double kRefusedWithin = 1.0;
#endif
      EXPECT_LT(seconds, kRefusedWithin) << m.label << ": refused before the work";
    }
    std::printf("%-22s refused in %.2f s: %s", m.label.c_str(), seconds, r.err.c_str());
  }
  RecordProperty("refused", refused);
}

}  // namespace

// Poses (issue 15): pose CSVs in fit (detected from the columns, or --pose), pose files in
// inspect, rollout and plot.
namespace {

// A pose recording t,x,y,z,qw,qx,qy,qz (rest to rest in 2 s, about 0.56 m and 100 degrees),
// with the quaternion's sign flipped on every seventh row as some sensors do.
std::string pose_csv(const std::string& header = "t,x,y,z,qw,qx,qy,qz") {
  std::string out = header + "\n";
  for (int k = 0; k <= 400; ++k) {
    const double t = 0.005 * k, u = t / 2.0, s = u * u * u * (10 - 15 * u + 6 * u * u);
    const Eigen::Quaterniond q =
        Eigen::Quaterniond(Eigen::AngleAxisd(1.2 * s, Eigen::Vector3d::UnitZ())) *
        Eigen::AngleAxisd(0.6 * std::sin(M_PI * s), Eigen::Vector3d::UnitX()) *
        Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 1, 0).normalized());
    const double sign = k % 7 == 3 ? -1.0 : 1.0;
    char line[300];
    std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", t,
                  0.4 * s, 0.15 * std::sin(M_PI * s), 0.1 * (1 - std::cos(M_PI * s)), sign * q.w(),
                  sign * q.x(), sign * q.y(), sign * q.z());
    out += line;
  }
  return out;
}

}  // namespace

TEST_F(Cli, PoseFitIsDetectedReproducesAndRollsOut) {
  write("pose.csv", pose_csv());
  Result r = run({"fit", "pose.csv", "-o", "pose.yaml"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("pose al-dmp, 401 samples"), std::string::npos) << r.out;
  // Spatial RMS: position < 0.01 % of the path length (measured 0.0008 %), angle < 0.01 deg
  // (0.0009); temporal < 0.1 % and 0.1 deg (0.002 %, 0.0025 deg).
  const std::string spatial = r.out.substr(r.out.find("spatial"));
  EXPECT_LT(number_after(spatial, "spatial "), 0.01) << r.out;
  EXPECT_LT(number_after(spatial, "length and "), 0.01) << r.out;
  const std::string temporal = r.out.substr(r.out.find("temporal"));
  EXPECT_LT(number_after(temporal, "temporal "), 0.1) << r.out;
  EXPECT_LT(number_after(temporal, "and "), 0.1) << r.out;
  const aldmp::PosePrimitive primitive = aldmp::load_pose_primitive(file("pose.yaml"));
  EXPECT_EQ(primitive.timing(), aldmp::Timing::kTimePhase);
  EXPECT_EQ(primitive.angular_scale(), aldmp::kDefaultAngularScale);

  r = run({"inspect", "pose.yaml"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("space:     pose"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("rotation:  68.75 deg"), std::string::npos) << r.out;

  r = run({"rollout", "pose.yaml", "-o", "run.csv"});
  ASSERT_EQ(r.code, 0) << r.err;
  std::string header;
  const auto rows = read_table(at("run.csv"), &header);
  EXPECT_EQ(header, "t,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,ax,ay,az,awx,awy,awz,phase,s,sdot");
  ASSERT_GT(rows.size(), 2000u);
  for (const auto& row : rows) {
    ASSERT_EQ(row.size(), 23u);
    ASSERT_NEAR(std::sqrt(row[4] * row[4] + row[5] * row[5] + row[6] * row[6] + row[7] * row[7]),
                1.0, 1e-12);
  }
  const auto& last = rows.back();
  const aldmp::Pose& goal = primitive.data().goal;
  EXPECT_LT((Eigen::Vector3d(last[1], last[2], last[3]) - goal.position).norm(), 1e-6);
  EXPECT_LT(
      std::abs(std::abs(Eigen::Vector4d(last[4], last[5], last[6], last[7])
                            .dot(Eigen::Vector4d(goal.orientation.w(), goal.orientation.x(),
                                                 goal.orientation.y(), goal.orientation.z()))) -
               1.0),
      1e-10);
  // The rollout's own columns read back as a pose recording.
  r = run({"fit", "run.csv", "-o", "again.yaml", "--no-assess"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("pose al-dmp"), std::string::npos) << r.out;
}

TEST_F(Cli, PoseOptionsColumnsAndRefusals) {
  write("renamed.csv", pose_csv("time,px,py,pz,w,i,j,k"));
  Result r = run({"fit", "renamed.csv", "-o", "p.yaml", "--pose", "--columns",
                  "time,px,py,pz,w,i,j,k", "--angular-scale", "0.25", "--kind", "dmp"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("pose dmp"), std::string::npos) << r.out;
  EXPECT_EQ(aldmp::load_pose_primitive(file("p.yaml")).kind(), aldmp::Kind::kDmp);
  r = run({"fit", "renamed.csv", "-o", "q.yaml", "--pose", "--columns", "time,px,py,pz,w,i,j",
           "--no-assess"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("8 names"), std::string::npos) << r.err;
  write("pose.csv", pose_csv());
  r = run({"fit", "pose.csv", "-o", "q.yaml", "--metric", "1,1,1"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--metric"), std::string::npos) << r.err;
  r = run({"fit", "pose.csv", "-o", "q.yaml", "--columns", "x,y,z", "--angular-scale", "0.2"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--angular-scale"), std::string::npos) << r.err;
  // A quaternion far from unit norm: refused with file, line, columns and value; nothing written.
  std::string text = pose_csv();
  const auto row = text.find("\n0.10000000000000001,");
  ASSERT_NE(row, std::string::npos);
  const auto qw =
      text.find(',', text.find(',', text.find(',', text.find(',', row + 1) + 1) + 1) + 1);
  text.insert(qw + 1, "3");
  write("bad.csv", text);
  r = run({"fit", "bad.csv", "-o", "bad.yaml"});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("bad.csv:22: columns qw..qz: quaternion norm"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(at("bad.yaml")));
  // Rollout goals of a pose are 7 values.
  ASSERT_EQ(run({"fit", "pose.csv", "-o", "pose.yaml", "--no-assess"}).code, 0);
  r = run({"rollout", "pose.yaml", "-o", "run.csv", "--goal", "0.4,0,0.2"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("7 values"), std::string::npos) << r.err;
  r = run({"rollout", "pose.yaml", "-o", "run.csv", "--goal", "0.3,0.1,0.2,0,0,0,1"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("finished"), std::string::npos) << r.out;
}

TEST_F(Cli, PosePlotWritesAPng) {
  write("pose.csv", pose_csv());
  ASSERT_EQ(run({"fit", "pose.csv", "-o", "pose.yaml", "--no-assess"}).code, 0);
  const Result r = run({"plot", "pose.csv", "pose.yaml", "-o", "fig.png"});
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string png = slurp(at("fig.png"));
  ASSERT_GT(png.size(), 10000u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(listing(), (std::set<std::string>{"pose.csv", "pose.yaml", "fig.png"}));
}
