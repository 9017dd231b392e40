#pragma once
// YAML <-> distributed::BackendOptions for the apps (the library never parses config files).
// Every key is optional (the struct's defaults apply); unknown keys, wrong types and invalid
// values are all reported at once.

#include <string>

#include "chorus/common/status.h"
#include "chorus/distributed/options.h"

namespace chorus::app {

// Reads a YAML file into `options` (starting from its current values).
Status LoadBackendOptions(const std::string& path, distributed::BackendOptions* options);
// Parses YAML text; `source` names it in messages.
Status ParseBackendOptions(const std::string& yaml, const std::string& source,
                           distributed::BackendOptions* options);
// The effective settings as YAML (what --print-config shows).
std::string BackendOptionsToYaml(const distributed::BackendOptions& options);

}  // namespace chorus::app
