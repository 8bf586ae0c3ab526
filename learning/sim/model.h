#pragma once

#include <mujoco/mujoco.h>

#include <memory>
#include <string>
#include <vector>

namespace evb::sim {

/// A compiled MuJoCo model, immutable once loaded and shared by every environment instance of
/// that kind (MuJoCo's threading rule: one const mjModel, one mjData per thread). The deleter
/// calls mj_deleteModel.
using ModelPtr = std::shared_ptr<const mjModel>;

/// The file name of a bundled model ("hopper.xml", "walker2d.xml", "half_cheetah.xml") for an
/// environment name ("Hopper", "Walker2d", "HalfCheetah"); throws evb::InputError naming the
/// valid names otherwise.
std::string ModelFileName(const std::string& env_name);

/// The text of a bundled model as compiled into the library from sim/models/ at build time, so
/// binaries do not depend on the source tree at run time.
std::string ModelXml(const std::string& env_name);

/// Compiles MJCF text (through an in-memory MuJoCo VFS, no file on disk). `label` names the
/// model in errors. Throws std::runtime_error with MuJoCo's compiler message on failure.
ModelPtr CompileModelXml(const std::string& xml, const std::string& label);

/// Compiles an MJCF file from disk (for experiments with edited models).
ModelPtr LoadModelFile(const std::string& path);

/// The shared model of a bundled environment: compiled from the embedded text on first use
/// (thread-safe), then the same pointer for the life of the process.
ModelPtr SharedModel(const std::string& env_name);

/// Installs process-wide MuJoCo callbacks once, unless the program installed its own: errors
/// (mju_error) throw std::runtime_error instead of MuJoCo's default "press Enter, exit(1)", and
/// warnings are not printed or written to MUJOCO_LOG.TXT, because the environments read them from
/// mjData::warning after every step and throw (see MujocoEnvironment). Called by every loader.
void InstallMujocoHandlers();

/// MuJoCo's enum name for a warning index, e.g. "mjWARN_BADQACC".
std::string WarningName(int warning);

}  // namespace evb::sim
