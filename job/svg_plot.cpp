#include "job/svg_plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace cdpr {

namespace {

const char* kColors[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                         "#bcbd22", "#17becf", "#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173", "#000000"};

}  // namespace

std::string svg_number(double v, const char* f) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::string svg_escape(const std::string& s) {
  std::string o;
  for (char c : s) o += c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '&' ? "&amp;" : std::string(1, c);
  return o;
}

std::string svg_line_plot(const std::vector<PlotSeries>& series, const std::string& title, const std::string& xlabel,
                          const std::string& ylabel, bool log_y, std::optional<std::pair<double, double>> y_range) {
  const double W = 1000, H = 560, left = 90, right = 230, top = 40, bottom = 60;
  const double pw = W - left - right, ph = H - top - bottom;
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  for (const auto& s : series)
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      for (double v : {s.y[i], s.lo.empty() ? s.y[i] : s.lo[i], s.hi.empty() ? s.y[i] : s.hi[i]}) {
        if (!std::isfinite(v) || (log_y && v <= 0)) continue;
        y0 = std::min(y0, v), y1 = std::max(y1, v);
        x0 = std::min(x0, s.x[i]), x1 = std::max(x1, s.x[i]);
      }
    }
  if (!std::isfinite(y0)) y0 = 0, y1 = 1, x0 = 0, x1 = 1;
  // Whole decades when the data span them; otherwise zoom to the data (costs that differ by percents).
  const bool decades = log_y && std::log10(y1 / y0) >= 2.0;
  if (decades) y0 = std::pow(10, std::floor(std::log10(y0))), y1 = std::pow(10, std::ceil(std::log10(y1)));
  else if (log_y) {
    const double pad = 0.05 * std::max(std::log10(y1 / y0), 1e-6);
    y0 = std::pow(10, std::log10(y0) - pad), y1 = std::pow(10, std::log10(y1) + pad);
  }
  if (y_range) std::tie(y0, y1) = *y_range;
  if (y1 <= y0) y1 = y0 + 1;
  if (x1 <= x0) x1 = x0 + 1;
  auto X = [&](double v) { return left + (v - x0) / (x1 - x0) * pw; };
  auto Y = [&](double v) {
    const double f = log_y ? (std::log10(std::max(v, y0)) - std::log10(y0)) / (std::log10(y1) - std::log10(y0))
                           : (v - y0) / (y1 - y0);
    return top + ph - f * ph;
  };
  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << left + pw / 2 << "\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">" << svg_escape(title) << "</text>\n"
    << "<rect x=\"" << left << "\" y=\"" << top << "\" width=\"" << pw << "\" height=\"" << ph
    << "\" fill=\"none\" stroke=\"#444\"/>\n";
  if (log_y && !decades) {
    for (int i = 0; i <= 5; ++i) {
      const double v = std::pow(10, std::log10(y0) + (std::log10(y1) - std::log10(y0)) * i / 5), y = Y(v);
      o << "<line x1=\"" << left << "\" x2=\"" << left + pw << "\" y1=\"" << svg_number(y) << "\" y2=\"" << svg_number(y)
        << "\" stroke=\"#ddd\"/><text x=\"" << left - 6 << "\" y=\"" << svg_number(y + 4) << "\" text-anchor=\"end\">"
        << svg_number(v, "%.4g") << "</text>\n";
    }
  } else if (log_y) {
    const int a = static_cast<int>(std::round(std::log10(y0))), b = static_cast<int>(std::round(std::log10(y1)));
    const int step = std::max(1, (b - a) / 8);
    for (int e = a; e <= b; e += step) {
      const double y = Y(std::pow(10, e));
      o << "<line x1=\"" << left << "\" x2=\"" << left + pw << "\" y1=\"" << svg_number(y) << "\" y2=\"" << svg_number(y)
        << "\" stroke=\"#ddd\"/><text x=\"" << left - 6 << "\" y=\"" << svg_number(y + 4) << "\" text-anchor=\"end\">1e"
        << e << "</text>\n";
    }
  } else {
    for (int i = 0; i <= 5; ++i) {
      const double v = y0 + (y1 - y0) * i / 5, y = Y(v);
      o << "<line x1=\"" << left << "\" x2=\"" << left + pw << "\" y1=\"" << svg_number(y) << "\" y2=\"" << svg_number(y)
        << "\" stroke=\"#ddd\"/><text x=\"" << left - 6 << "\" y=\"" << svg_number(y + 4) << "\" text-anchor=\"end\">"
        << svg_number(v, "%.3g") << "</text>\n";
    }
  }
  for (int i = 0; i <= 5; ++i) {
    const double v = x0 + (x1 - x0) * i / 5, x = X(v);
    o << "<text x=\"" << svg_number(x) << "\" y=\"" << top + ph + 18 << "\" text-anchor=\"middle\">" << svg_number(v, "%.4g") << "</text>\n";
  }
  o << "<text x=\"" << left + pw / 2 << "\" y=\"" << H - 15 << "\" text-anchor=\"middle\">" << svg_escape(xlabel) << "</text>\n"
    << "<text x=\"18\" y=\"" << top + ph / 2 << "\" text-anchor=\"middle\" transform=\"rotate(-90 18 " << top + ph / 2
    << ")\">" << svg_escape(ylabel) << "</text>\n";
  for (std::size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    const char* color = kColors[k % (sizeof kColors / sizeof *kColors)];
    auto ok = [&](double v) { return std::isfinite(v) && (!log_y || v > 0); };
    if (!s.lo.empty()) {
      std::string pts;
      for (std::size_t i = 0; i < s.x.size(); ++i)
        if (ok(s.hi[i]) && ok(s.lo[i])) pts += svg_number(X(s.x[i])) + "," + svg_number(Y(s.hi[i])) + " ";
      for (std::size_t i = s.x.size(); i-- > 0;)
        if (ok(s.hi[i]) && ok(s.lo[i])) pts += svg_number(X(s.x[i])) + "," + svg_number(Y(s.lo[i])) + " ";
      o << "<polygon points=\"" << pts << "\" fill=\"" << color << "\" fill-opacity=\"0.15\" stroke=\"none\"/>\n";
    }
    std::string pts;
    for (std::size_t i = 0; i < s.x.size(); ++i)
      if (ok(s.y[i])) pts += svg_number(X(s.x[i])) + "," + svg_number(Y(s.y[i])) + " ";
    o << "<polyline points=\"" << pts << "\" fill=\"none\" stroke=\"" << color << "\" stroke-width=\"1.8\"/>\n";
    const double ly = top + 14 + 18 * k;
    o << "<line x1=\"" << left + pw + 12 << "\" x2=\"" << left + pw + 36 << "\" y1=\"" << ly << "\" y2=\"" << ly
      << "\" stroke=\"" << color << "\" stroke-width=\"3\"/><text x=\"" << left + pw + 42 << "\" y=\"" << ly + 4 << "\">"
      << svg_escape(s.label) << "</text>\n";
  }
  o << "</svg>\n";
  return o.str();
}

}  // namespace cdpr
