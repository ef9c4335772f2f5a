#pragma once
// Counters, gauges and histograms in the Prometheus text exposition format, for /metrics.

#include <array>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace semmap::server {

/// Thread-safe; one per server.
class Metrics {
 public:
  /// Adds `v` to counter `name` with label set `labels` (e.g. `route="/v1/sessions"`).
  void add(const std::string& name, const std::string& labels, double v = 1.0);
  /// Sets gauge `name`.
  void set(const std::string& name, const std::string& labels, double v);
  /// Records one observation (seconds) in histogram `name`.
  void observe(const std::string& name, const std::string& labels, double seconds);
  /// Declares a metric's help text and type ("counter", "gauge", "histogram").
  void describe(const std::string& name, const std::string& type, const std::string& help);

  /// Everything, in the text format.
  std::string render() const;

  /// Histogram bucket bounds (s): 0.25 ms to 10 s.
  static const std::vector<double>& buckets();

 private:
  struct Histogram {
    std::vector<std::uint64_t> counts;  // per bucket, not cumulative
    std::uint64_t count = 0;
    double sum = 0.0;
  };
  struct Family {
    std::string type = "counter";
    std::string help;
    std::map<std::string, double> values;         // labels -> value
    std::map<std::string, Histogram> histograms;  // labels -> histogram
  };
  mutable std::mutex mutex_;
  std::map<std::string, Family> families_;
};

/// Escapes a label value (backslash, quote, newline).
std::string labelValue(const std::string& v);

}  // namespace semmap::server
