// Prints how the fit's preprocessing copes with sensor noise (issue 12; docs/design.md, "Noise"):
// for each stroke of data/noisy (data/generate.py), AL-DMPs (N = 30, 1 kHz rollouts) fitted to
// the clean stroke and to the stroke with white noise, with the default (automatic) smoothing and
// with smoothing off, measured against the clean demonstration.
// Usage: noise_report DIR [NOISE_TAG ...]: every DIR/<shape>_clean.csv with
// DIR/<shape>_noise<TAG>.csv (default tags 01 and 05: 0.1 % and 0.5 % of L).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>
#include <vector>

#include <aldmp/aldmp.hpp>

namespace {

double relative(const Eigen::MatrixXd& a, const Eigen::MatrixXd& reference) {
  return (a - reference).norm() / reference.norm();
}

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

struct Row {
  double spatial = 0, temporal = 0, weights = 0, end_weights = 0, inner_weights = 0, path = 0;
};

// RMS distance between the paths of two AL-DMPs at 50 equal arc-length fractions, over L of the
// reference: the path as a feature vector (evaluate_path, Eqs. 9-11 in the arc-length domain).
double path_difference(const aldmp::Primitive& a, const aldmp::Primitive& reference) {
  const Eigen::MatrixXd p = aldmp::evaluate_path(a, 50).position;
  const Eigen::MatrixXd q = aldmp::evaluate_path(reference, 50).position;
  return std::sqrt((p - q).rowwise().squaredNorm().mean()) / reference.length();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s DATA_DIR [NOISE_TAG ...]\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  std::vector<std::string> tags;
  for (int i = 2; i < argc; ++i) tags.emplace_back(argv[i]);
  if (tags.empty()) tags = {"01", "05"};
  // Every <shape>_clean.csv of the folder, in name order.
  std::vector<std::string> shapes;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    const std::string suffix = "_clean.csv";
    if (name.size() > suffix.size() &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
      shapes.push_back(name.substr(0, name.size() - suffix.size()));
    }
  }
  std::sort(shapes.begin(), shapes.end());
  try {
    std::printf(
        "| stroke | input | smoothing | sigma [ms] | delta / L | spatial / L | temporal / L | "
        "weights | last 2 weights | other weights | path (50 points) / L |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
    std::vector<std::string> labels;
    std::vector<std::vector<Row>> columns;
    for (const std::string& shape : shapes) {
      const aldmp::Demonstration clean = aldmp::read_csv(dir + "/" + shape + "_clean.csv");
      aldmp::FitOptions off;
      off.smoothing = 0.0;
      const aldmp::Primitive reference = aldmp::fit(clean, off);
      const Eigen::MatrixXd& w0 = reference.data().weights;
      const int n = static_cast<int>(w0.cols());
      std::vector<std::string> inputs = {"clean"};
      for (const auto& tag : tags) inputs.push_back("noise" + tag);
      int column = 0;
      for (const std::string& input : inputs) {
        const aldmp::Demonstration demo =
            input == "clean" ? clean : aldmp::read_csv(dir + "/" + shape + "_" + input + ".csv");
        for (const bool automatic : {true, false}) {
          aldmp::FitOptions options;
          if (!automatic) options.smoothing = 0.0;
          const aldmp::Preprocessed pre =
              aldmp::preprocess(demo, {options.smoothing, options.min_arc_step, {}});
          const aldmp::Primitive primitive = aldmp::fit(demo, options);
          const aldmp::Reproduction r = aldmp::assess(primitive, clean);
          const Eigen::MatrixXd& w = primitive.data().weights;
          Row row;
          row.spatial = r.spatial_rms / r.length;
          row.temporal = r.temporal_rms / r.length;
          row.weights = relative(w, w0);
          row.end_weights = relative(w.rightCols(2), w0.rightCols(2));
          row.inner_weights = relative(w.leftCols(n - 2), w0.leftCols(n - 2));
          row.path = path_difference(primitive, reference);
          const std::string label = input + (automatic ? " auto" : " off");
          if (static_cast<int>(columns.size()) <= column) {
            columns.emplace_back();
            labels.push_back(label);
          }
          columns[column++].push_back(row);
          std::printf(
              "| %s | %s | %s | %.1f | %.2g | %.3f %% | %.3f %% | %.2f %% | %.2f %% | %.2f %% | "
              "%.3f %% |\n",
              shape.c_str(), input.c_str(), automatic ? "auto (default)" : "0 (off)",
              1e3 * pre.smoothing, pre.min_arc_step.value_or(1e-3 * pre.length) / pre.length,
              100 * row.spatial, 100 * row.temporal, 100 * row.weights, 100 * row.end_weights,
              100 * row.inner_weights, 100 * row.path);
          for (const auto& warning : pre.warnings)
            std::fprintf(stderr, "warning: %s\n", warning.c_str());
        }
      }
    }
    std::printf(
        "\n| input | median spatial / L | worst spatial / L | median temporal / L | worst temporal "
        "/ L | median weights | median last 2 | median others | median path / L |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|\n");
    for (std::size_t c = 0; c < columns.size(); ++c) {
      std::vector<double> s, t, w, e, o, p;
      for (const Row& row : columns[c]) {
        s.push_back(row.spatial);
        t.push_back(row.temporal);
        w.push_back(row.weights);
        e.push_back(row.end_weights);
        o.push_back(row.inner_weights);
        p.push_back(row.path);
      }
      std::printf(
          "| %s | %.3f %% | %.3f %% | %.3f %% | %.3f %% | %.2f %% | %.2f %% | %.2f %% | %.3f %% "
          "|\n",
          labels[c].c_str(), 100 * median(s), 100 * *std::max_element(s.begin(), s.end()),
          100 * median(t), 100 * *std::max_element(t.begin(), t.end()), 100 * median(w),
          100 * median(e), 100 * median(o), 100 * median(p));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "noise_report: %s\n", e.what());
    return 1;
  }
  return 0;
}
