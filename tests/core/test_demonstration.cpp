// Reading demonstrations from CSV: every bad input names file, line and column.
#include "aldmp/demonstration.hpp"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "aldmp/error.hpp"
#include "aldmp/fit.hpp"
#include "aldmp/plausibility.hpp"
#include "test_util.hpp"

namespace aldmp {
namespace {

std::string write_temp(const std::string& contents) {
  char pattern[] = "/tmp/aldmp-csv-XXXXXX";
  const int fd = ::mkstemp(pattern);
  EXPECT_GE(fd, 0);
  ::close(fd);
  std::ofstream(pattern) << contents;
  return pattern;
}

std::string error_of(const std::string& contents, const CsvOptions& options = {}) {
  const std::string path = write_temp(contents);
  std::string message;
  try {
    read_csv(path, options);
  } catch (const Error& e) {
    message = e.what();
  }
  std::remove(path.c_str());
  return message;
}

TEST(Csv, ReadsBundledData) {
  const Demonstration demo = read_csv(test::data_file("arm7.csv"));
  EXPECT_EQ(demo.samples(), 3001);
  EXPECT_EQ(demo.dofs(), 7);
  EXPECT_EQ(demo.names.front(), "joint1");
  EXPECT_DOUBLE_EQ(demo.time[3000], 3.0);
}

TEST(Csv, CommentsColumnsAndTimeScale) {
  const std::string path =
      write_temp("# recorded by hand\nms,a,b,c\n0,1,2,3\n\n# gap\n10,1.5,2.5,3.5\n20,2,3,4\n");
  CsvOptions options;
  options.time_scale = 1e-3;
  options.columns = {"c", "a"};
  const Demonstration demo = read_csv(path, options);
  std::remove(path.c_str());
  ASSERT_EQ(demo.samples(), 3);
  ASSERT_EQ(demo.dofs(), 2);
  EXPECT_DOUBLE_EQ(demo.time[2], 0.02);
  EXPECT_DOUBLE_EQ(demo.positions(1, 0), 3.5);
  EXPECT_DOUBLE_EQ(demo.positions(1, 1), 1.5);
  EXPECT_EQ(demo.names[0], "c");
}

TEST(Csv, BadInputs) {
  const std::string header = "t,x,y\n";
  EXPECT_NE(error_of("").find("no header row"), std::string::npos);
  EXPECT_NE(error_of("0,1,2\n1,2,3\n").find(":1: the first row must be a header"),
            std::string::npos);
  EXPECT_NE(error_of(header + "0,1,2\n0.1,abc,3\n0.2,1,1\n")
                .find(":3: column 2 (x): 'abc' is not a number"),
            std::string::npos);
  EXPECT_NE(error_of(header + "0,1,2\n0.1,nan,3\n0.2,1,1\n")
                .find(":3: column 2 (x): 'nan' is not finite"),
            std::string::npos);
  EXPECT_NE(error_of(header + "0,1,2\n0.1,1\n0.2,1,1\n").find(":3: 2 columns, the header has 3"),
            std::string::npos);
  EXPECT_NE(error_of(header + "0,1,2\n0.1,1,2\n0.1,1,1\n")
                .find(":4: column 1 (t): time 0.1 does not increase"),
            std::string::npos);
  EXPECT_NE(error_of(header + "0,1,2\n0.1,1,2\n").find("2 data rows, at least 3"),
            std::string::npos);
  // Found by the fuzz target: a stamp of 1.7e174 made the preprocessing's estimates infinite.
  EXPECT_NE(error_of(header + "0,1,2\n0.1,1,2\n1.7e174,1,1\n")
                .find("the time stamps span 1.7e+174 s (more than 1e12)"),
            std::string::npos);
  CsvOptions unknown;
  unknown.columns = {"z"};
  EXPECT_NE(error_of(header + "0,1,2\n0.1,1,2\n0.2,1,2\n", unknown).find(":1: no column named 'z'"),
            std::string::npos);
  EXPECT_NE(error_of("t\n0\n1\n2\n").find("no position column"), std::string::npos);
  try {
    read_csv("/nonexistent/demo.csv");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/demo.csv: cannot open"), std::string::npos);
  }
}

// Issue 24, part 5: what loading a primitive refuses (plausibility.hpp) is refused when the
// demonstration is read, with the line, the column, the value and the bound, and by fit().
TEST(Csv, PlausibilityBoundsOfAPrimitive) {
  const std::string header = "t,x,y\n";
  EXPECT_NE(error_of(header + "0,1,2\n0.1,-1e150,3\n0.2,1,1\n")
                .find(":3: column 2 (x): -1e+150 is beyond +-1e+06, the bound of a primitive's"),
            std::string::npos);
  EXPECT_NE(error_of(header + "0,1,2\n1e5,1,3\n2e5,1,1\n")
                .find(":4: column 1 (t): the time stamps span 2e+05 s (from 0 to 2e+05), "
                      "outside [0.001, 100000] s"),
            std::string::npos);
  EXPECT_NE(error_of(header + "0,1,2\n0.0001,1,3\n0.0002,1,1\n")
                .find("outside [0.001, 100000] s, the bound of a primitive's duration"),
            std::string::npos);
  std::string wide = "t";
  for (int c = 0; c <= kMaxDofs; ++c) wide += ",c" + std::to_string(c);
  EXPECT_NE(error_of(wide + "\n0,not read\n")
                .find(":1: 65 degrees of freedom (position columns), at most 64"),
            std::string::npos);
  // 64 are read; the bounds hold at the edge.
  std::string widest = "t";
  std::string row;
  for (int c = 0; c < kMaxDofs; ++c) {
    widest += ",c" + std::to_string(c);
    row += ",1e6";
  }
  const std::string path =
      write_temp(widest + "\n0" + row + "\n0.001" + row + "\n1e5" + row + "\n");
  EXPECT_EQ(read_csv(path).dofs(), kMaxDofs);
  std::remove(path.c_str());
  // The library's fit() refuses the same, naming the sample and the degree of freedom.
  Demonstration demo = read_csv(test::data_file("curve2d.csv"));
  demo.positions(7, 1) = 2e6;
  try {
    fit(demo);
    FAIL() << "fitted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(": sample 7, degree of freedom 1 (q2): 2e+06 is beyond "
                                         "+-1e+06"),
              std::string::npos)
        << e.what();
  }
  demo = read_csv(test::data_file("curve2d.csv"));
  demo.time *= 1e6;
  EXPECT_THROW(fit(demo), Error);
}

TEST(Smoothing, KeepsLinesAndEndPoints) {
  Demonstration line;
  line.time = Eigen::VectorXd::LinSpaced(101, 0.0, 1.0);
  line.positions = (3.0 * line.time.array() - 1.0).matrix();
  const Demonstration smoothed = smooth(line, 0.05);
  EXPECT_LE((smoothed.positions - line.positions).cwiseAbs().maxCoeff(), 1e-12);
  const Demonstration noisy = test::with_noise(line, 0.01, 7);
  const Demonstration denoised = smooth(noisy, 0.05);
  EXPECT_LT((denoised.positions - line.positions).norm(),
            0.4 * (noisy.positions - line.positions).norm());
}

}  // namespace
}  // namespace aldmp
