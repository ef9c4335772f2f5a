#include "metrics.h"

#include <cmath>
#include <sstream>

namespace semmap::server {

const std::vector<double>& Metrics::buckets() {
  static const std::vector<double> b = {0.00025, 0.0005, 0.001, 0.002, 0.005, 0.01, 0.02,
                                        0.05,    0.1,    0.2,   0.5,   1.0,   2.0,  10.0};
  return b;
}

void Metrics::describe(const std::string& name, const std::string& type, const std::string& help) {
  std::lock_guard lock(mutex_);
  Family& f = families_[name];
  f.type = type;
  f.help = help;
}

void Metrics::add(const std::string& name, const std::string& labels, double v) {
  std::lock_guard lock(mutex_);
  families_[name].values[labels] += v;
}

void Metrics::set(const std::string& name, const std::string& labels, double v) {
  std::lock_guard lock(mutex_);
  Family& f = families_[name];
  f.type = "gauge";
  f.values[labels] = v;
}

void Metrics::observe(const std::string& name, const std::string& labels, double seconds) {
  std::lock_guard lock(mutex_);
  Family& f = families_[name];
  f.type = "histogram";
  Histogram& h = f.histograms[labels];
  const auto& b = buckets();
  if (h.counts.empty()) h.counts.assign(b.size(), 0);
  for (std::size_t i = 0; i < b.size(); ++i) {
    if (seconds <= b[i]) {
      ++h.counts[i];
      break;
    }
  }
  ++h.count;
  h.sum += seconds;
}

namespace {

std::string withLabels(const std::string& labels, const std::string& extra) {
  if (labels.empty() && extra.empty()) return "";
  if (labels.empty()) return "{" + extra + "}";
  if (extra.empty()) return "{" + labels + "}";
  return "{" + labels + "," + extra + "}";
}

std::string number(double v) {
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  // Exact for counters up to 2^53 and round-trip exact for any double.
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

}  // namespace

std::string Metrics::render() const {
  std::lock_guard lock(mutex_);
  std::ostringstream out;
  const auto& b = buckets();
  for (const auto& [name, f] : families_) {
    if (!f.help.empty()) out << "# HELP " << name << ' ' << f.help << '\n';
    out << "# TYPE " << name << ' ' << f.type << '\n';
    for (const auto& [labels, v] : f.values) {
      out << name << withLabels(labels, "") << ' ' << number(v) << '\n';
    }
    for (const auto& [labels, h] : f.histograms) {
      std::uint64_t cumulative = 0;
      for (std::size_t i = 0; i < b.size(); ++i) {
        cumulative += h.counts[i];
        out << name << "_bucket" << withLabels(labels, "le=\"" + number(b[i]) + "\"") << ' '
            << cumulative << '\n';
      }
      out << name << "_bucket" << withLabels(labels, "le=\"+Inf\"") << ' ' << h.count << '\n';
      out << name << "_sum" << withLabels(labels, "") << ' ' << number(h.sum) << '\n';
      out << name << "_count" << withLabels(labels, "") << ' ' << h.count << '\n';
    }
  }
  return out.str();
}

std::string labelValue(const std::string& v) {
  std::string out;
  for (char c : v) {
    if (c == '\\' || c == '"') {
      out += '\\';
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out;
}

}  // namespace semmap::server
