#pragma once
// A minimal SVG line plot with shaded bands (no third-party plotting library in Debian's C++ world
// that fits; this is ~100 lines). Used by `compare --out`; the workspace maps use its helpers.
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace cdpr {

struct PlotSeries {
  std::string label;
  std::vector<double> x, y, lo, hi;  // lo/hi: band (may be empty); NaN points are skipped
};

/// A number as SVG text writes it (printf format `f`).
std::string svg_number(double v, const char* f = "%.1f");
/// Text with <, >, & escaped for SVG.
std::string svg_escape(const std::string& s);

/// log_y: a logarithmic y axis (every plotted value must be > 0). y_range: fixed ends of the y axis
/// (e.g. [0, 1] for a fraction) instead of the data's.
std::string svg_line_plot(const std::vector<PlotSeries>& series, const std::string& title, const std::string& xlabel,
                          const std::string& ylabel, bool log_y,
                          std::optional<std::pair<double, double>> y_range = std::nullopt);

}  // namespace cdpr
