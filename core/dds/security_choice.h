// Secure by default (docs/SECURITY.md): which processes may join a DDS domain without DDS
// Security, and what they are told. A light header (no Fast DDS), for the commands.
#pragma once

#include <string>

#include "core/config/service_def.h"

namespace ddq::dds {

// Throws ConfigError, saying how to make the files, when `def` names no dds.security_dir and
// does not say dds.allow_insecure; with allow_insecure it logs a warning that names what is
// left open. `who` names the process ("ddq learner").
void CheckSecurityChoice(const DdsDef& def, const std::string& who);

}  // namespace ddq::dds
