// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// LISN's one error type. Every error LISN throws for bad input — a parameter out of range
/// (ParamError), a task or scene file that does not validate (TaskError), a record the metrics
/// cannot score (MetricsError), a bad command line (UsageError), a costmap entity, region or
/// grid that cannot be — is a lisn::Error whose message says what, where and what was
/// expected. One catch block takes them all. It is a std::invalid_argument, so code that
/// caught that before still does.

#include <stdexcept>

namespace lisn {

class Error : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

}  // namespace lisn
