#pragma once
// CHORUS_CHECK: internal invariants only. Bad input is a returned Status, never a CHECK.

#include <sstream>
#include <string>

#include "chorus/common/status.h"

#define CHORUS_CHECK(cond)                                                  \
  do {                                                                      \
    if (!(cond)) ::chorus::FailCheck(__FILE__, __LINE__, #cond, std::string()); \
  } while (0)

#define CHORUS_CHECK_MSG(cond, msg)                                        \
  do {                                                                     \
    if (!(cond)) {                                                         \
      std::ostringstream _chorus_os;                                       \
      _chorus_os << msg;                                                   \
      ::chorus::FailCheck(__FILE__, __LINE__, #cond, _chorus_os.str());    \
    }                                                                      \
  } while (0)
