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

// The robots' ROS 2 domain follows the robots (most run ROS 2 without SROS2), so it is not
// refused: a start on it without dds.security_dir logs a warning naming what that leaves open.
void WarnIfRobotsDomainOpen(const DdsDef& ros, const std::string& who);

// The robots' ROS 2 domain `ros_domain` (ROS_DOMAIN_ID) for `who`, with `training`'s transport,
// following ROS 2's own security switches, so that the bridge and the twin join secured and
// unsecured robots alike:
//   - ROS_SECURITY_ENABLE=true: the SROS2 enclave ROS_SECURITY_ENCLAVE_OVERRIDE (default
//     `enclave`, e.g. "/ddq/bridge") of the keystore ROS_SECURITY_KEYSTORE. A keystore or an
//     enclave file that is missing throws ConfigError with ROS_SECURITY_STRATEGY=Enforce, and
//     is warned about (and no security used) otherwise, as ROS 2 does;
//   - otherwise: `training`'s dds.security_dir (this project's PKI) when `own_pki` and set,
//     else no security, warned about (WarnIfRobotsDomainOpen). `own_pki` is false for a process
//     that is also on the training domain (`ddq bridge --live`): its dds.security_dir is the
//     training run's, which says nothing of the robots.
DdsDef RobotsDomainDds(const DdsDef& training, int ros_domain, const std::string& enclave,
                       const std::string& who, bool own_pki = true);

}  // namespace ddq::dds
