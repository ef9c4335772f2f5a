#pragma once
// An error about a phrase (GET .../query, goal?q=): the error, and what it says about the
// phrase's words or the part of its parse that found nothing.

#include <optional>
#include <utility>

#include "semmap/core/result.h"
#include "semmap/proto/language.h"

namespace semmap::server {

struct PhraseFailure {
  Error error;
  std::optional<proto::PhraseProblem> problem;

  PhraseFailure(Error e) : error(std::move(e)) {}  // NOLINT(google-explicit-constructor)
  PhraseFailure(Error e, proto::PhraseProblem p) : error(std::move(e)), problem(std::move(p)) {}
};

}  // namespace semmap::server
