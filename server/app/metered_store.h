#pragma once
// A SessionStore that counts what the store underneath it does for /metrics: the errors of
// every call, by operation, and the time of each frame's commit. Everything else is passed on.

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "metrics.h"
#include "store/session_store.h"

namespace semmap::server {

/// Wraps `store`; `metrics` must outlive it.
std::unique_ptr<SessionStore> meteredStore(std::unique_ptr<SessionStore> store, Metrics& metrics);

/// Declares the metrics meteredStore fills.
void describeStoreMetrics(Metrics& metrics);

}  // namespace semmap::server
