// Generalization over demonstrations (Section V-A): local linear regression of the primitive
// parameters over the query space.
#include "aldmp/generalize.hpp"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "aldmp/error.hpp"
#include "aldmp/fit.hpp"
#include "aldmp/path.hpp"
#include "aldmp/primitive_io.hpp"
#include "test_util.hpp"

namespace aldmp {
namespace {

// A family of planar rest-to-rest paths whose shape depends smoothly on the query (a, b), all
// with the same timing. Their parameters are not linear in the query (L grows like sqrt(1 + b^2)),
// so a held-out member is recovered approximately: clearly better than its nearest neighbour.
Eigen::VectorXd family(double u, double a, double b) {
  Eigen::VectorXd y(2);
  y << u + a * std::sin(M_PI * u), b * std::sin(2 * M_PI * u) + 0.3 * u * u;
  return y;
}
Demonstration member(double a, double b, double duration = 1.5) {
  return test::sample([&](double u) { return family(u, a, b); },
                      [&](double t) { return test::minimum_jerk(t / duration); }, duration, 500.0);
}

std::vector<LibraryEntry> grid(Kind kind) {
  std::vector<LibraryEntry> entries;
  FitOptions options;
  options.kind = kind;
  for (double a : {0.1, 0.2, 0.3}) {
    for (double b : {0.0, 0.1, 0.2}) {
      entries.push_back(
          {fit(member(a, b), options), Eigen::Vector2d(a, b), "a" + std::to_string(a)});
    }
  }
  return entries;
}

TEST(Generalizer, RecoversAHeldOutMemberOfALinearFamily) {
  const Generalizer generalizer(grid(Kind::kAlDmp));
  const Primitive truth = fit(member(0.15, 0.05), {});
  const Primitive guess = generalizer.generalize(Eigen::Vector2d(0.15, 0.05), "guess");
  const PathSamples reference = evaluate_path(truth, 501);
  const auto path_error = [&](const Primitive& p) {
    return std::sqrt(
        (evaluate_path(p, 501).position - reference.position).rowwise().squaredNorm().mean());
  };
  const double error = path_error(guess);
  double nearest = INFINITY;  // the best single demonstration of the library
  for (const LibraryEntry& e : generalizer.entries())
    nearest = std::min(nearest, path_error(e.primitive));
  EXPECT_LE(error, 0.01 * truth.length());
  EXPECT_LE(error, 0.5 * nearest);
  EXPECT_NEAR(guess.length(), truth.length(), 0.03 * truth.length());
  EXPECT_EQ(guess.name(), "guess");
  EXPECT_GT(generalizer.width(), 0.0);
}

// Entries fitted with different timing basis counts (automatic N_t differs per demonstration)
// are projected onto the largest: the library builds, and each entry's speed profile is kept.
TEST(Generalizer, ProjectsDifferentTimingBasesOntoTheLargest) {
  std::vector<LibraryEntry> entries = grid(Kind::kAlDmp);
  FitOptions finer;
  finer.timing_basis_count = 61;
  entries[4].primitive = fit(member(0.2, 0.1), finer);
  const Primitive coarse = entries[0].primitive;
  ASSERT_LT(coarse.timing_basis_count(), 61);
  const Generalizer generalizer(entries);
  for (const LibraryEntry& e : generalizer.entries())
    EXPECT_EQ(e.primitive.timing_basis_count(), 61);
  const Primitive& projected = generalizer.entries()[0].primitive;
  double worst = 0.0;
  for (int i = 0; i <= 200; ++i) {
    const double x_t = std::exp(-coarse.gains().alpha_x * i / 200.0);
    worst = std::max(worst, std::abs(projected.speed_at(x_t) - coarse.speed_at(x_t)));
  }
  EXPECT_LE(worst, 1e-3 * coarse.data().speed_reference)
      << "the projection changed the speed profile";
  EXPECT_EQ(generalizer.generalize(Eigen::Vector2d(0.15, 0.05)).timing_basis_count(), 61);
}

TEST(Generalizer, StandardDmpToo) {
  const Generalizer generalizer(grid(Kind::kDmp));
  const Primitive guess = generalizer.generalize(Eigen::Vector2d(0.25, 0.15));
  EXPECT_EQ(guess.kind(), Kind::kDmp);
  const Primitive truth = fit(member(0.25, 0.15), [] {
    FitOptions o;
    o.kind = Kind::kDmp;
    return o;
  }());
  EXPECT_LE((guess.data().goal - truth.data().goal).norm(), 1e-3);
}

// The paper's choice for the AL-DMP: the speed profile of one demonstration.
TEST(Generalizer, SpeedProfileFromOneDemonstration) {
  std::vector<LibraryEntry> entries;
  int k = 0;
  for (double a : {0.1, 0.3}) {
    for (double b : {0.0, 0.2}) {
      entries.push_back({fit(member(a, b, 1.0 + 0.5 * k++), {}), Eigen::Vector2d(a, b), ""});
    }
  }
  GeneralizerOptions options;
  options.speed_from = 2;
  const Generalizer generalizer(entries, options);
  const Primitive guess = generalizer.generalize(Eigen::Vector2d(0.2, 0.1));
  // The library's entry (its profile projected onto the library's timing basis when the
  // entries' automatic timing bases differ).
  const PrimitiveData& source = generalizer.entries()[2].primitive.data();
  EXPECT_EQ(guess.data().speed_weights, source.speed_weights);
  EXPECT_DOUBLE_EQ(guess.data().speed_reference, source.speed_reference);
  EXPECT_NEAR(guess.duration(), source.duration * guess.length() / source.length, 1e-12);
  // Generalized instead, the duration is in between the demonstrations'.
  const Primitive averaged = Generalizer(entries).generalize(Eigen::Vector2d(0.2, 0.1));
  EXPECT_GT(averaged.duration(), 1.0);
  EXPECT_LT(averaged.duration(), 2.5);
}

TEST(Generalizer, RefusesExtrapolationUnlessAllowed) {
  const auto entries = grid(Kind::kAlDmp);
  const Generalizer strict(entries);
  EXPECT_TRUE(strict.in_span(Eigen::Vector2d(0.3, 0.2)));
  EXPECT_TRUE(strict.in_span(Eigen::Vector2d(0.305, 0.2)));  // within the 5 % margin
  EXPECT_FALSE(strict.in_span(Eigen::Vector2d(0.5, 0.1)));
  try {
    strict.generalize(Eigen::Vector2d(0.5, 0.1));
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("outside the library's span"), std::string::npos)
        << e.what();
  }
  GeneralizerOptions loose;
  loose.allow_extrapolation = true;
  EXPECT_NO_THROW(Generalizer(entries, loose).generalize(Eigen::Vector2d(0.35, 0.1)));
  EXPECT_THROW(strict.generalize(Eigen::Vector3d(0.1, 0.1, 0.1)), Error);
  EXPECT_THROW(strict.generalize(Eigen::Vector2d(NAN, 0.1)), Error);
}

TEST(Generalizer, RefusesMixedLibraries) {
  const auto message = [](std::vector<LibraryEntry> entries, GeneralizerOptions options = {}) {
    try {
      Generalizer g(std::move(entries), options);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  auto entries = grid(Kind::kAlDmp);
  auto mixed_kind = entries;
  mixed_kind[3] = grid(Kind::kDmp)[3];
  EXPECT_NE(message(mixed_kind).find("kind dmp differs"), std::string::npos);
  auto mixed_basis = entries;
  FitOptions twenty;
  twenty.basis_count = 20;
  mixed_basis[1].primitive = fit(member(0.1, 0.1), twenty);
  EXPECT_NE(message(mixed_basis).find("basis of 20 functions differs"), std::string::npos);
  auto mixed_dofs = entries;
  mixed_dofs[2].primitive = fit(read_csv(test::data_file("viapoint3d.csv")), {});
  EXPECT_NE(message(mixed_dofs).find("3 degrees of freedom"), std::string::npos);
  auto mixed_query = entries;
  mixed_query[4].query = Eigen::Vector3d(0.1, 0.1, 0.1);
  EXPECT_NE(message(mixed_query).find("query has 3 values"), std::string::npos);
  EXPECT_NE(message({entries.front()}).find("at least 2"), std::string::npos);
  GeneralizerOptions bad_speed;
  bad_speed.speed_from = 42;
  EXPECT_NE(message(entries, bad_speed).find("speed_from 42"), std::string::npos);
}

TEST(Library, FileRoundTrip) {
  char pattern[] = "/tmp/aldmp-library-XXXXXX";
  ASSERT_NE(::mkdtemp(pattern), nullptr);
  const std::string dir = pattern;
  const auto entries = grid(Kind::kAlDmp);
  std::vector<std::string> files;
  std::vector<Eigen::VectorXd> queries;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    files.push_back("p" + std::to_string(i) + ".yaml");
    save_primitive(entries[i].primitive, dir + "/" + files.back());
    queries.push_back(entries[i].query);
  }
  save_library(dir + "/library.yaml", files, queries);
  const auto loaded = load_library(dir + "/library.yaml");
  ASSERT_EQ(loaded.size(), entries.size());
  for (std::size_t i = 0; i < entries.size(); ++i) {
    EXPECT_TRUE(loaded[i].primitive == entries[i].primitive);
    EXPECT_EQ(loaded[i].query, entries[i].query);
  }
  std::ofstream(dir + "/bad.yaml")
      << "format: aldmp-library/1\nentries:\n  - {primitive: p0.yaml, query: [0.1, x]}\n";
  try {
    load_library(dir + "/bad.yaml");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.yaml:3: entries[0].query[1]: 'x' is not a number"),
              std::string::npos)
        << e.what();
  }
  std::ofstream(dir + "/missing.yaml")
      << "format: aldmp-library/1\nentries:\n  - {primitive: nope.yaml, query: [1]}\n";
  EXPECT_THROW(load_library(dir + "/missing.yaml"), Error);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace aldmp
