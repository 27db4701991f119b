// Primitive files: bit-exact round trip, atomic writes, errors naming file, line and key.
#include "aldmp/primitive_io.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "aldmp/error.hpp"
#include "aldmp/fit.hpp"
#include "aldmp/rollout.hpp"
#include "test_util.hpp"

namespace aldmp {
namespace {

namespace fs = std::filesystem;

class PrimitiveFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    char pattern[] = "/tmp/aldmp-io-XXXXXX";
    ASSERT_NE(::mkdtemp(pattern), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

Primitive fitted(Kind kind, ForcingScaling scaling = ForcingScaling::kFixed) {
  FitOptions options;
  options.kind = kind;
  options.scaling = scaling;
  options.name = "curve \"2d\": test";
  return fit(read_csv(test::data_file("curve2d.csv")), options);
}

TEST_F(PrimitiveFiles, RoundTripIsBitExact) {
  for (Kind kind : {Kind::kAlDmp, Kind::kDmp}) {
    for (ForcingScaling scaling : {ForcingScaling::kFixed, ForcingScaling::kGoalOffset}) {
      const Primitive original = fitted(kind, scaling);
      save_primitive(original, path("p.yaml"));
      const Primitive loaded = load_primitive(path("p.yaml"));
      EXPECT_TRUE(loaded == original) << to_string(kind) << " " << to_string(scaling);
      EXPECT_EQ(to_yaml(loaded), to_yaml(original));
    }
  }
}

// The schema's required keys are there for tools outside the project.
TEST_F(PrimitiveFiles, RequiredKeysArePresent) {
  const std::string text = to_yaml(fitted(Kind::kAlDmp));
  for (const char* key : {"format: aldmp-primitive/2", "\nkind: al-dmp", "\ntiming: time-phase",
                          "\ndofs: 2", "\nbasis:", "  count: 30", "  centers: [", "  widths: [",
                          "\ngains: {alpha_z: ", "\nscaling: fixed", "\nstart: [", "\ngoal: [",
                          "\nduration: ", "\nweights:\n  - [", "\nlength: ", "\nspeed_weights: [",
                          "\naccel_weights: ["}) {
    EXPECT_NE(text.find(key), std::string::npos) << key;
  }
}

TEST_F(PrimitiveFiles, WritesAtomicallyAndLeavesNothingOnFailure) {
  const Primitive primitive = fitted(Kind::kAlDmp);
  save_primitive(primitive, path("p.yaml"));
  const std::string before = to_yaml(primitive);
  // A folder that does not exist: an error naming the path, nothing created.
  EXPECT_THROW(save_primitive(primitive, path("missing/p.yaml")), Error);
  // A read-only folder (root ignores permissions, so only checked for other users).
  if (::geteuid() != 0) {
    fs::create_directory(path("ro"));
    ::chmod(path("ro").c_str(), 0555);
    EXPECT_THROW(save_primitive(primitive, path("ro/p.yaml")), Error);
    ::chmod(path("ro").c_str(), 0755);
  }
  std::size_t files = 0;
  for (const auto& entry : fs::directory_iterator(dir_)) {
    if (entry.is_regular_file()) ++files;
  }
  EXPECT_EQ(files, 1u);  // no temporary left
  std::ifstream in(path("p.yaml"));
  const std::string after((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(after, before);
}

// Replacing one line of a valid file must give an error naming the file, the line and the key.
struct Corruption {
  std::string prefix;       // the line to replace starts with this
  std::string replacement;  // the new line ("" removes it)
  std::string message;      // expected fragment of the error
};

std::string replace_line(const std::string& text, const std::string& prefix,
                         const std::string& line) {
  std::istringstream in(text);
  std::string out;
  std::string current;
  while (std::getline(in, current)) {
    if (current.rfind(prefix, 0) == 0) {
      if (!line.empty()) out += line + "\n";
    } else {
      out += current + "\n";
    }
  }
  return out;
}

TEST_F(PrimitiveFiles, BadFilesNameFileLineAndKey) {
  const Primitive primitive = fitted(Kind::kAlDmp);
  const std::string good = to_yaml(primitive);
  // Two speed weights make a valid timing basis; the accel weights then disagree with it.
  const std::string accel_mismatch =
      "accel_weights: " + std::to_string(primitive.timing_basis_count()) + " values, expected 2";
  const std::vector<Corruption> cases = {
      {"format: ", "format: aldmp-primitive/3", ":2: format: 'aldmp-primitive/3' is not supported"},
      {"timing: ", "", "timing: missing (required key)"},
      {"timing: ", "timing: sometimes", "timing: 'sometimes' is not time-phase or arc-phase"},
      {"format: ", "format: aldmp-primitive/1", "timing: not a key of aldmp-primitive/1"},
      {"kind: ", "kind: spline", ":4: kind: 'spline' is not al-dmp or dmp"},
      {"dofs: ", "dofs: 3", "start: 2 values, expected 3"},
      {"dofs: ", "dofs: 65", ":5: dofs: 65 is outside [1, 64]"},  // plausibility.hpp, kMaxDofs
      {"  count: ", "  count: 29", "basis.centers: 30 values, expected 29"},
      {"duration: ", "duration: -1", "bad.yaml:14: duration: -1 s is outside [0.001, 100000] s"},
      {"duration: ", "duration: abc", ":14: duration: 'abc' is not a number"},
      {"duration: ", "duration: .nan", "duration: '.nan' is not finite"},
      {"length: ", "", "length: missing (required key)"},
      {"scaling: ", "scaling: sideways",
       "scaling: 'sideways' is not fixed, goal-offset or similarity"},
      {"goal: ", "goal: [1, 2, 3]", ":13: goal: 3 values, expected 2"},
      {"speed_weights: ", "speed_weights: [1]",
       "speed_weights: expected a list of 2..500 numbers (the timing basis count)"},
      {"speed_weights: ", "speed_weights: [1, 2]", accel_mismatch},
      {"gains: ", "gains: {alpha_z: 48, beta_z: 12}", "gains.alpha_x: missing"},
      {"metric: ", "metric: [1, 0]", "metric must be positive"},
      {"name: ", "name: x\ncolour: red", "colour: unknown key"},
      {"start: ", "start: [1, 2", "not valid YAML"},
  };
  for (const Corruption& c : cases) {
    const std::string text = replace_line(good, c.prefix, c.replacement);
    ASSERT_NE(text, good) << c.prefix;
    {
      std::ofstream out(path("bad.yaml"));
      out << text;
    }
    try {
      load_primitive(path("bad.yaml"));
      ADD_FAILURE() << "no error for " << c.replacement;
    } catch (const Error& e) {
      const std::string message = e.what();
      EXPECT_EQ(message.rfind(path("bad.yaml"), 0), 0u) << message;  // starts with the file
      EXPECT_NE(message.find(c.message), std::string::npos)
          << "expected '" << c.message << "' in: " << message;
    }
  }
  EXPECT_THROW(load_primitive(path("does-not-exist.yaml")), Error);
}

// Format 1 (written before issue 11) has no timing key: such a file loads as arc-phase timing,
// the timing it was fitted for, and runs exactly as the same primitive written as format 2.
TEST_F(PrimitiveFiles, VersionOneFilesLoadWithArcPhaseTiming) {
  FitOptions options;
  options.timing = Timing::kArcPhase;
  options.name = "curve";
  const Primitive original = fit(read_csv(test::data_file("curve2d.csv")), options);
  const std::string v2 = to_yaml(original);
  std::string v1 = replace_line(v2, "format: ", "format: aldmp-primitive/1");
  v1 = replace_line(v1, "timing: ", "");
  ASSERT_EQ(v1.find("timing"), std::string::npos);
  const Primitive loaded = primitive_from_yaml(v1, "old.yaml");
  EXPECT_EQ(loaded.timing(), Timing::kArcPhase);
  EXPECT_TRUE(loaded == original);
  EXPECT_EQ(to_yaml(loaded), v2);  // migration = load and save
  const Trajectory a = rollout(original);
  const Trajectory b = rollout(loaded);
  ASSERT_EQ(a.samples(), b.samples());
  EXPECT_EQ((a.position - b.position).cwiseAbs().maxCoeff(), 0.0);
  // Time-phase primitives round-trip too, with their key.
  options.timing = Timing::kTimePhase;
  const Primitive timed = fit(read_csv(test::data_file("curve2d.csv")), options);
  EXPECT_EQ(timed.timing(), Timing::kTimePhase);
  EXPECT_TRUE(primitive_from_yaml(to_yaml(timed)) == timed);
}

}  // namespace
}  // namespace aldmp
